// OpenCV dnn bridge: the only C++ around the networks (see avm_dnn_bridge.h).
#include "avm_dnn_bridge.h"

#include <opencv2/core.hpp>
#include <opencv2/dnn.hpp>

#include <atomic>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

struct AvmDnnNet {
  cv::dnn::Net net;
  std::string path;
};

/* 0: the default (2, one per core of the target machine, unless OpenCV's own OPENCV_FOR_THREADS_NUM
 * is set: then OpenCV's choice stands). */
static std::atomic<int> g_threads{0};

static void apply_threads() {
  int n = g_threads.load();
  if (n > 0) cv::setNumThreads(n);
  else if (!std::getenv("OPENCV_FOR_THREADS_NUM")) cv::setNumThreads(2);
}

extern "C" void avm_dnn_set_threads(int n) {
  g_threads.store(n > 0 ? n : 0);
  try {
    apply_threads();
  } catch (...) {
  }
}

extern "C" int avm_dnn_threads(void) {
  try {
    return cv::getNumThreads();
  } catch (...) {
    return 1;
  }
}

extern "C" void avm_dnn_parallel_for(int n, void (*fn)(void* arg, int begin, int end), void* arg) {
  if (n <= 0) return;
  bool done = false;
  try {
    cv::parallel_for_(cv::Range(0, n), [&](const cv::Range& r) { fn(arg, r.start, r.end); }, n);
    done = true;
  } catch (...) {
  }
  if (!done) fn(arg, 0, n); /* only if the pool could not start: fn has not run */
}

extern "C" AvmDnnNet* avm_dnn_load(AvmContext* ctx, const char* path) {
  try {
    apply_threads();
    // Owned until returned: readNetFromONNX throws on a file that is not a model (the
    // net leaked on that path: found by fuzz_model_meta).
    std::unique_ptr<AvmDnnNet> n(new AvmDnnNet);
    n->path = path;
    n->net = cv::dnn::readNetFromONNX(path);
    if (n->net.empty()) {
      avm_fail(ctx, AVM_ERR_FORMAT, "%s: OpenCV dnn read no network from this ONNX file", path);
      return nullptr;
    }
    n->net.setPreferableBackend(cv::dnn::DNN_BACKEND_OPENCV);
    n->net.setPreferableTarget(cv::dnn::DNN_TARGET_CPU);
    return n.release();
  } catch (const cv::Exception& e) {
    avm_fail(ctx, AVM_ERR_FORMAT, "%s: not an ONNX network OpenCV dnn can run: %s", path, e.what());
  } catch (const std::exception& e) {
    avm_fail(ctx, AVM_ERR_FORMAT, "%s: cannot load the network: %s", path, e.what());
  }
  return nullptr;
}

extern "C" void avm_dnn_destroy(AvmDnnNet* net) { delete net; }

extern "C" AvmStatus avm_dnn_output_shape(AvmContext* ctx, AvmDnnNet* n, const int* in_shape, int in_ndim,
                                          int* out_shape, int* out_ndim) {
  try {
    cv::dnn::MatShape in(in_shape, in_shape + in_ndim);
    std::vector<int> ids = n->net.getUnconnectedOutLayers();
    if (ids.size() != 1) return avm_fail(ctx, AVM_ERR_FORMAT, "%s: the network has %zu outputs, expected 1",
                                         n->path.c_str(), ids.size());
    std::vector<cv::dnn::MatShape> ins, outs;
    n->net.getLayerShapes(in, ids[0], ins, outs);
    if (outs.size() != 1 || outs[0].size() > 8)
      return avm_fail(ctx, AVM_ERR_FORMAT, "%s: unexpected output layout", n->path.c_str());
    *out_ndim = (int)outs[0].size();
    for (size_t i = 0; i < outs[0].size(); ++i) out_shape[i] = outs[0][i];
    return AVM_OK;
  } catch (const cv::Exception& e) {
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: the network does not accept the expected input: %s", n->path.c_str(),
                    e.what());
  }
}

extern "C" AvmStatus avm_dnn_forward(AvmContext* ctx, AvmDnnNet* n, const float* in, const int* in_shape, int in_ndim,
                                     float* out, size_t out_count) {
  try {
    cv::Mat blob(in_ndim, in_shape, CV_32F, const_cast<float*>(in));
    n->net.setInput(blob);
    cv::Mat y = n->net.forward();
    if (y.type() != CV_32F || y.total() != out_count)
      return avm_fail(ctx, AVM_ERR_FORMAT, "%s: the network gave %zu values, expected %zu", n->path.c_str(),
                      (size_t)y.total(), out_count);
    cv::Mat c = y.isContinuous() ? y : y.clone();
    const float* p = c.ptr<float>();
    std::copy(p, p + out_count, out);
    return AVM_OK;
  } catch (const cv::Exception& e) {
    return avm_fail(ctx, AVM_ERR_INTERNAL, "%s: OpenCV dnn forward failed: %s", n->path.c_str(), e.what());
  }
}

extern "C" AvmStatus avm_dnn_named_output_shapes(AvmContext* ctx, AvmDnnNet* n, const int* in_shape, int in_ndim,
                                                 const char* const* names, int count, int* out_shapes,
                                                 int* out_ndims) {
  try {
    cv::dnn::MatShape in(in_shape, in_shape + in_ndim);
    for (int i = 0; i < count; ++i) {
      int id = n->net.getLayerId(names[i]);
      if (id < 0)
        return avm_fail(ctx, AVM_ERR_FORMAT, "%s: the network has no output \"%s\"", n->path.c_str(), names[i]);
      std::vector<cv::dnn::MatShape> ins, outs;
      n->net.getLayerShapes(in, id, ins, outs);
      if (outs.size() != 1 || outs[0].size() > 8)
        return avm_fail(ctx, AVM_ERR_FORMAT, "%s: unexpected layout of output \"%s\"", n->path.c_str(), names[i]);
      out_ndims[i] = (int)outs[0].size();
      for (size_t k = 0; k < outs[0].size(); ++k) out_shapes[8 * i + (int)k] = outs[0][k];
    }
    return AVM_OK;
  } catch (const cv::Exception& e) {
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: the network does not accept the expected input: %s", n->path.c_str(),
                    e.what());
  }
}

extern "C" AvmStatus avm_dnn_forward_named(AvmContext* ctx, AvmDnnNet* n, const float* in, const int* in_shape,
                                           int in_ndim, const char* const* names, int count, float* const* outs,
                                           const size_t* counts) {
  try {
    cv::Mat blob(in_ndim, in_shape, CV_32F, const_cast<float*>(in));
    n->net.setInput(blob);
    std::vector<cv::String> want(names, names + count);
    std::vector<cv::Mat> ys;
    n->net.forward(ys, want);
    if ((int)ys.size() != count)
      return avm_fail(ctx, AVM_ERR_FORMAT, "%s: the network gave %zu outputs, expected %d", n->path.c_str(), ys.size(),
                      count);
    for (int i = 0; i < count; ++i) {
      if (ys[i].type() != CV_32F || ys[i].total() != counts[i])
        return avm_fail(ctx, AVM_ERR_FORMAT, "%s: output \"%s\" has %zu values, expected %zu", n->path.c_str(),
                        names[i], (size_t)ys[i].total(), counts[i]);
      cv::Mat c = ys[i].isContinuous() ? ys[i] : ys[i].clone();
      const float* p = c.ptr<float>();
      std::copy(p, p + counts[i], outs[i]);
    }
    return AVM_OK;
  } catch (const cv::Exception& e) {
    return avm_fail(ctx, AVM_ERR_INTERNAL, "%s: OpenCV dnn forward failed: %s", n->path.c_str(), e.what());
  }
}
