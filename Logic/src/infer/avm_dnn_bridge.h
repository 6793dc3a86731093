/* Thin extern "C" interface to OpenCV dnn (avm_infer_dnn.cxx): load an ONNX network,
 * query its output shape for a given input shape, run it on one float tensor (one output, or
 * several named outputs, e.g. the UNet-GCN feature maps). */
#ifndef AVM_DNN_BRIDGE_H
#define AVM_DNN_BRIDGE_H
#include <stddef.h>
#include "avm/avm_core.h"
#ifdef __cplusplus
extern "C" {
#endif
typedef struct AvmDnnNet AvmDnnNet;
/* Threads of OpenCV's parallel loops (process-wide, as cv::setNumThreads): n > 0 exactly n,
 * 0 the default (2, unless the environment sets OPENCV_FOR_THREADS_NUM). Also applied by every
 * avm_dnn_load. */
void avm_dnn_set_threads(int n);
/* The thread count OpenCV's parallel loops use now (cv::getNumThreads). */
int avm_dnn_threads(void);
/* Calls fn(arg, begin, end) over disjoint ranges covering [0, n) on OpenCV's thread pool (one
 * range, in this thread, with one thread); returns when all are done. fn must not throw. */
void avm_dnn_parallel_for(int n, void (*fn)(void* arg, int begin, int end), void* arg);
/* NULL on failure, the reason in ctx (names path). */
AvmDnnNet* avm_dnn_load(AvmContext* ctx, const char* path);
void avm_dnn_destroy(AvmDnnNet* net);
/* Output shape for an input shape (ndim <= 8); *out_ndim and out_shape filled. */
AvmStatus avm_dnn_output_shape(AvmContext* ctx, AvmDnnNet* net, const int* in_shape, int in_ndim, int* out_shape,
                               int* out_ndim);
/* Forward: input of in_shape, output copied into out (out_count floats expected exactly). */
AvmStatus avm_dnn_forward(AvmContext* ctx, AvmDnnNet* net, const float* in, const int* in_shape, int in_ndim,
                          float* out, size_t out_count);
/* Shapes of the outputs called names[0..n) (ONNX tensor names) for an input shape: output i in
 * out_shapes[8 i .. 8 i + out_ndims[i]). Fails naming the network and the missing output. */
AvmStatus avm_dnn_named_output_shapes(AvmContext* ctx, AvmDnnNet* net, const int* in_shape, int in_ndim,
                                      const char* const* names, int n, int* out_shapes, int* out_ndims);
/* Forward computing the named outputs in one pass: output i copied into outs[i] (counts[i] floats
 * expected exactly). */
AvmStatus avm_dnn_forward_named(AvmContext* ctx, AvmDnnNet* net, const float* in, const int* in_shape, int in_ndim,
                                const char* const* names, int n, float* const* outs, const size_t* counts);
#ifdef __cplusplus
}
#endif
#endif
