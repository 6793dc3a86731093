/* Private: the training-data ranges a sidecar records (avm_infer_domain.h). Not installed. */
#ifndef AVM_INFER_DOMAIN_INTERNAL_H
#define AVM_INFER_DOMAIN_INTERNAL_H

#include <cjson/cJSON.h>

#include "avm/avm_infer_domain.h"
#include "avm/avm_volume.h"

/* Spacing and field of view count as outside the training data when more than this share beyond it. */
#define AVM_DOMAIN_RANGE_SLACK 0.05

typedef struct AvmDomainRanges {
  int known;
  double spacing_min[3], spacing_max[3], fov_min[3], fov_max[3], pct_min[3], pct_max[3];
} AvmDomainRanges;

/* Read "training_data" of a sidecar (absent: known = 0). Fails naming the sidecar when it is
 * present but malformed. */
AvmStatus avm_domain_parse(AvmContext* ctx, const char* sidecar, const cJSON* root, AvmDomainRanges* out);

/* Compare a CT and its crop (n floats, normalised) with the ranges; fills *out. Allocates
 * nothing that outlives the call; on out of memory the percentiles are skipped. */
void avm_domain_check(const AvmDomainRanges* ranges, const AvmVolume* ct, const float* crop, size_t n,
                      AvmInferDomain* out);

#endif
