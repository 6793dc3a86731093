/* Private: a strict reader of safetensors files holding float32 tensors
 * (https://github.com/huggingface/safetensors: u64 little-endian header length n, n bytes of
 * JSON {name: {"dtype", "shape", "data_offsets": [begin, end]}, "__metadata__": {str: str}},
 * then the data; offsets are relative to the end of the header).
 *
 * Reading validates the whole file and refuses, naming the file and the fault: a file shorter
 * than its header, a header that is not a JSON object, a tensor whose dtype is not F32, whose
 * shape is not an array of non-negative integers, whose offsets are not two integers inside the
 * data or do not span exactly 4 x prod(shape) bytes, tensors that overlap, data bytes no tensor
 * covers, and a "__metadata__" that is not a string map. */
#ifndef AVM_SAFETENSORS_H
#define AVM_SAFETENSORS_H

#include <stddef.h>
#include <stdint.h>

#include "avm/avm_core.h"

#ifdef __cplusplus
extern "C" {
#endif

#define AVM_ST_MAX_DIMS 8

typedef struct AvmSafetensors AvmSafetensors;

/* Read and validate path (at most max_bytes); *out owns copies of the tensors (host floats). */
AvmStatus avm_st_read(AvmContext* ctx, const char* path, size_t max_bytes, AvmSafetensors** out);
/* Destroy; NULL is allowed. */
void avm_st_destroy(AvmSafetensors* st);
/* Number of tensors, and the name of tensor i (sorted by name). */
size_t avm_st_count(const AvmSafetensors* st);
const char* avm_st_name(const AvmSafetensors* st, size_t i);
/* Tensor name with exactly the shape dims[0..ndim): its floats in *data (owned by st); fails
 * naming the file, the tensor and both shapes when it is missing or shaped otherwise. */
AvmStatus avm_st_get(AvmContext* ctx, const AvmSafetensors* st, const char* name, int ndim, const int64_t* dims,
                     const float** data);
/* Metadata string for key, or NULL. */
const char* avm_st_metadata(const AvmSafetensors* st, const char* key);

#ifdef __cplusplus
}
#endif
#endif
