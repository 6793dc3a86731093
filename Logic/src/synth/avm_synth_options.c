/* Synthetic cohort: options, splits and names (below every other synth unit: the surfaces
 * validate options, truth.json names cases, labels and meshers). */
#include "avm_synth_internal.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "avm_internal.h"

/* ================================================================== options */

void avm_synth_options_default(AvmSynthOptions* o) {
  if (!o) return;
  memset(o, 0, sizeof *o);
  o->seed = 1;
  o->count = 172;
  o->surface_noise_mm = 0.2;
  o->target_triangles = 100000;
  o->write_ct = 1;
  o->family = 1;
  o->mesher = AVM_SYNTH_MESHER_AUTO;
}

const char* avm_synth_mesher_name(int mesher) {
  static const char* const names[3] = {"auto", "delaunay", "segmentation"};
  return mesher >= 0 && mesher < 3 ? names[mesher] : NULL;
}

AvmStatus avm_synth_options_validate(AvmContext* ctx, const AvmSynthOptions* o) {
  if (!o) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "synth: NULL options");
  if (o->count < 1 || o->count > 100000)
    return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "synth: count %d out of range 1..100000", o->count);
  if (!isfinite(o->surface_noise_mm) || o->surface_noise_mm < 0 || o->surface_noise_mm > 2)
    return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "synth: surface noise %g mm out of range 0..2", o->surface_noise_mm);
  if (o->target_triangles < 2000 || o->target_triangles > 4000000)
    return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "synth: target triangles %d out of range 2000..4000000",
                    o->target_triangles);
  if (o->family != 1 && o->family != 2)
    return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "synth: family %d is not 1 or 2", o->family);
  if (o->mesher < AVM_SYNTH_MESHER_AUTO || o->mesher > AVM_SYNTH_MESHER_SEGMENTATION)
    return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "synth: mesher %d is not 0 (auto), 1 (delaunay) or 2 (segmentation)",
                    o->mesher);
  return AVM_OK;
}

/* ================================================================== splits and names */

void avm_synth_split_counts(int count, int* n_train, int* n_val, int* n_test) {
  long n = count > 0 ? count : 0;
  long train = (n * 121 + 86) / 172; /* round(n * 121/172), halves up */
  long val = (n * 19 + 86) / 172;
  if (train > n) train = n;
  if (val > n - train) val = n - train;
  *n_train = (int)train;
  *n_val = (int)val;
  *n_test = (int)(n - train - val);
}

AvmStatus avm_synth_assign_splits(AvmContext* ctx, uint64_t seed, int count, int* split) {
  if (count < 1 || !split) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "synth: split of %d cases", count);
  int* order = (int*)malloc(sizeof(int) * (size_t)count);
  if (!order) return avm_fail(ctx, AVM_ERR_NO_MEMORY, "synth: out of memory for the split of %d cases", count);
  for (int i = 0; i < count; ++i) order[i] = i;
  AvmRng rng;
  avm_rng_init(&rng, seed, (uint64_t)count, AVM_STREAM_SPLIT);
  for (int i = count - 1; i > 0; --i) { /* Fisher-Yates */
    int j = avm_rng_int(&rng, 0, i);
    int t = order[i];
    order[i] = order[j];
    order[j] = t;
  }
  int n_train, n_val, n_test;
  avm_synth_split_counts(count, &n_train, &n_val, &n_test);
  for (int i = 0; i < count; ++i) split[order[i]] = i < n_train ? 0 : (i < n_train + n_val ? 1 : 2);
  free(order);
  return AVM_OK;
}

const char* avm_synth_split_name(int split) {
  static const char* const names[3] = {"train", "val", "test"};
  return split >= 0 && split < 3 ? names[split] : NULL;
}

const char* avm_synth_label_name(int label) {
  static const char* const names[AVM_SYNTH_LABEL_COUNT] = {"background", "wall",    "leaflet0", "leaflet1",
                                                           "leaflet2",   "blood_pool", "calcium", "myocardium"};
  return label >= 0 && label < AVM_SYNTH_LABEL_COUNT ? names[label] : NULL;
}

int avm_synth_case_name(int case_index, char* buffer, size_t capacity) {
  return snprintf(buffer, capacity, "case_%04d", case_index);
}

