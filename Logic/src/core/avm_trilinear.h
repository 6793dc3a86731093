/* Trilinear interpolation of a volume's voxels at a continuous voxel index: the one definition used by
 * avm_volume_sample_lps (core) and the patient-space resampler (infer), inline because both call it once
 * per output voxel. A coordinate outside [0, dims - 1] gives `outside`; a dimension of one voxel is
 * constant along its axis. */
#ifndef AVM_TRILINEAR_H
#define AVM_TRILINEAR_H

#include <math.h>
#include <stddef.h>

#include "avm_internal.h" /* struct AvmVolume */

static inline double avm_trilinear_at_index(const AvmVolume* v, const double ijk[3], double outside) {
  int base[3];
  double f[3];
  for (int k = 0; k < 3; ++k) {
    if (!(ijk[k] >= 0.0) || ijk[k] > (double)(v->dims[k] - 1)) return outside;
    base[k] = (int)floor(ijk[k]);
    if (base[k] >= v->dims[k] - 1) base[k] = v->dims[k] > 1 ? v->dims[k] - 2 : 0;
    f[k] = v->dims[k] > 1 ? ijk[k] - base[k] : 0.0;
  }
  size_t sy = (size_t)v->dims[0], sz = (size_t)v->dims[0] * (size_t)v->dims[1];
  size_t dx = v->dims[0] > 1 ? 1 : 0, dy = v->dims[1] > 1 ? sy : 0, dz = v->dims[2] > 1 ? sz : 0;
  const float* p = v->voxels + base[0] + base[1] * sy + base[2] * sz;
  double c00 = p[0] * (1 - f[0]) + p[dx] * f[0];
  double c10 = p[dy] * (1 - f[0]) + p[dy + dx] * f[0];
  double c01 = p[dz] * (1 - f[0]) + p[dz + dx] * f[0];
  double c11 = p[dz + dy] * (1 - f[0]) + p[dz + dy + dx] * f[0];
  double c0 = c00 * (1 - f[1]) + c10 * f[1];
  double c1 = c01 * (1 - f[1]) + c11 * f[1];
  return c0 * (1 - f[2]) + c1 * f[2];
}

#endif
