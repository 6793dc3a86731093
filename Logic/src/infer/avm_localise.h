/* Private: the valve localiser (avm_localise.c): patient-space resampling, one or two networks,
 * soft-argmax. Conventions in avm_infer.h ("localiser"). */
#ifndef AVM_LOCALISE_H
#define AVM_LOCALISE_H

#include <cjson/cJSON.h>

#include "avm/avm_core.h"
#include "avm/avm_volume.h"

typedef struct AvmLocaliser AvmLocaliser;

/* The CT intensity normalisation the networks share (avm_infer.h "intensity"). */
typedef struct AvmIntensity {
  double hu_min, hu_max, hu_outside;
} AvmIntensity;

/* Normalised intensity of one HU value (arg: const AvmIntensity*). */
float avm_intensity_normalise(const void* intensity, double hu);

/* Sidecar helpers (shared with avm_infer.c): a number in [lo, hi] under key, and a file name next
 * to the sidecar (no '/') joined to dir; both fail naming the sidecar path and the key. */
AvmStatus avm_sidecar_number(AvmContext* ctx, const char* path, const cJSON* o, const char* key, double lo, double hi,
                             double* out);
AvmStatus avm_sidecar_file(AvmContext* ctx, const char* path, const char* dir, const cJSON* o, const char* key,
                           char* out, size_t cap);

/* Parse the sidecar's "localiser" object loc (sidecar path side, its folder dir with a trailing
 * '/' or "") and load its network(s), checking their shapes. */
AvmStatus avm_localiser_load(AvmContext* ctx, const char* side, const char* dir, const cJSON* loc,
                             const AvmIntensity* intensity, AvmLocaliser** out);
/* Destroy; NULL is allowed. */
void avm_localiser_destroy(AvmLocaliser* loc);
/* 1 when the localiser sees any field of view by construction (a coarse pass over the whole CT,
 * then windows of fixed LPS size), 0 when its one network sees the CT's whole cell box. */
int avm_localiser_any_extent(const AvmLocaliser* loc);
/* The valve centre (LPS mm) of ct. */
AvmStatus avm_localiser_run(AvmContext* ctx, AvmLocaliser* loc, const AvmVolume* ct, double centre[3]);

#endif /* AVM_LOCALISE_H */
