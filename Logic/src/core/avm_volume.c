/* CT volumes: storage, index <-> LPS geometry, trilinear sampling. */
#include "avm_internal.h"
#include "avm_trilinear.h"
#include "avm_vec3.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

AvmVolume* avm_volume_create(AvmContext* ctx, const int32_t dims[3], const double spacing[3], const double origin[3],
                             const double direction[9]) {
  static const double identity[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  AvmLimits lim = avm_context_limits(ctx);
  if (!dims || !spacing || !origin) {
    avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "volume_create: NULL geometry");
    return NULL;
  }
  uint64_t voxels = 1;
  for (int k = 0; k < 3; ++k) {
    if (dims[k] <= 0 || dims[k] > lim.max_image_dimension) {
      avm_fail(ctx, AVM_ERR_LIMIT, "image dimensions %d x %d x %d: each must be 1..%d (raise AvmLimits.max_image_dimension)",
               dims[0], dims[1], dims[2], lim.max_image_dimension);
      return NULL;
    }
    if (!(spacing[k] > 0.0) || !isfinite(spacing[k])) {
      avm_fail(ctx, AVM_ERR_FORMAT, "image spacing %g %g %g: each must be positive and finite", spacing[0], spacing[1], spacing[2]);
      return NULL;
    }
    voxels *= (uint64_t)dims[k];
  }
  if (voxels > lim.max_image_voxels) {
    avm_fail(ctx, AVM_ERR_LIMIT, "image of %d x %d x %d = %llu voxels exceeds the limit of %llu (raise AvmLimits.max_image_voxels)",
             dims[0], dims[1], dims[2], (unsigned long long)voxels, (unsigned long long)lim.max_image_voxels);
    return NULL;
  }
  const double* d = direction ? direction : identity;
  if (!avm_all_finite(origin, 3) || !avm_all_finite(d, 9) || fabs(avm_det3x3(d)) < 1e-6) {
    avm_fail(ctx, AVM_ERR_FORMAT, "image origin or direction is not finite or the direction matrix is singular");
    return NULL;
  }
  AvmVolume* v = (AvmVolume*)calloc(1, sizeof *v);
  if (v) v->voxels = (float*)calloc((size_t)voxels, sizeof(float));
  if (!v || !v->voxels) {
    free(v);
    avm_fail(ctx, AVM_ERR_NO_MEMORY, "out of memory for an image of %llu voxels", (unsigned long long)voxels);
    return NULL;
  }
  memcpy(v->dims, dims, sizeof v->dims);
  memcpy(v->spacing, spacing, sizeof v->spacing);
  memcpy(v->origin, origin, sizeof v->origin);
  memcpy(v->direction, d, sizeof v->direction);
  return v;
}

void avm_volume_destroy(AvmVolume* v) {
  if (!v) return;
  free(v->voxels);
  free(v);
}

void avm_volume_dims(const AvmVolume* v, int32_t dims[3]) { memcpy(dims, v->dims, sizeof v->dims); }
void avm_volume_spacing(const AvmVolume* v, double s[3]) { memcpy(s, v->spacing, sizeof v->spacing); }
void avm_volume_origin(const AvmVolume* v, double o[3]) { memcpy(o, v->origin, sizeof v->origin); }
void avm_volume_direction(const AvmVolume* v, double d[9]) { memcpy(d, v->direction, sizeof v->direction); }
float* avm_volume_voxels(AvmVolume* v) { return v ? v->voxels : NULL; }
const float* avm_volume_voxels_const(const AvmVolume* v) { return v ? v->voxels : NULL; }

void avm_volume_index_to_lps(const AvmVolume* v, const double ijk[3], double lps[3]) {
  double s[3] = {ijk[0] * v->spacing[0], ijk[1] * v->spacing[1], ijk[2] * v->spacing[2]};
  for (int r = 0; r < 3; ++r)
    lps[r] = v->origin[r] + v->direction[3 * r] * s[0] + v->direction[3 * r + 1] * s[1] + v->direction[3 * r + 2] * s[2];
}

void avm_volume_lps_to_index(const AvmVolume* v, const double lps[3], double ijk[3]) {
  const double* m = v->direction;
  double inv[9];
  avm_inverse3x3(m, inv);
  double d[3] = {lps[0] - v->origin[0], lps[1] - v->origin[1], lps[2] - v->origin[2]};
  for (int r = 0; r < 3; ++r) ijk[r] = (inv[3 * r] * d[0] + inv[3 * r + 1] * d[1] + inv[3 * r + 2] * d[2]) / v->spacing[r];
}

float avm_volume_sample_lps(const AvmVolume* v, const double lps[3], float outside) {
  double ijk[3];
  avm_volume_lps_to_index(v, lps, ijk);
  return (float)avm_trilinear_at_index(v, ijk, outside);
}
