/* Patient-space resampling of a CT onto LPS-aligned grids (definitions in avm_resample.h). */
#include "avm_resample.h"

#include <math.h>
#include <stdlib.h>

#include "avm_internal.h"
#include "avm_trilinear.h"

void avm_resample_cell_box(const AvmVolume* ct, double lo[3], double hi[3]) {
  for (int a = 0; a < 3; ++a) lo[a] = INFINITY, hi[a] = -INFINITY;
  for (int corner = 0; corner < 8; ++corner) {
    double ijk[3], p[3];
    for (int a = 0; a < 3; ++a) ijk[a] = (corner >> a & 1) ? ct->dims[a] - 0.5 : -0.5;
    avm_volume_index_to_lps(ct, ijk, p);
    for (int a = 0; a < 3; ++a) {
      if (p[a] < lo[a]) lo[a] = p[a];
      if (p[a] > hi[a]) hi[a] = p[a];
    }
  }
}

void avm_resample_grid(const AvmVolume* ct, const double origin[3], const double step[3], const int32_t n[3],
                       float outside_value, float (*map)(const void* arg, double hu), const void* map_arg,
                       float* out) {
  size_t idx = 0;
  for (int32_t c = 0; c < n[2]; ++c)
    for (int32_t b = 0; b < n[1]; ++b)
      for (int32_t a = 0; a < n[0]; ++a) {
        /* Each point from its own LPS position (no accumulated increments), so a grid point has
         * the same value whatever grid it belongs to. */
        double p[3] = {origin[0] + step[0] * a, origin[1] + step[1] * b, origin[2] + step[2] * c}, ijk[3];
        avm_volume_lps_to_index(ct, p, ijk);
        double hu = avm_trilinear_at_index(ct, ijk, outside_value);
        out[idx++] = map ? map(map_arg, hu) : (float)hu;
      }
}

AvmStatus avm_resample_grid_mean(AvmContext* ctx, const AvmVolume* ct, const double origin[3], const double step[3],
                                 const int32_t n[3], float outside_value, float* out) {
  size_t cells = (size_t)n[0] * n[1] * n[2];
  double* sum = calloc(cells, sizeof *sum);
  int32_t* count = calloc(cells, sizeof *count);
  if (!sum || !count) {
    free(sum);
    free(count);
    return avm_fail(ctx, AVM_ERR_NO_MEMORY, "infer: out of memory for a %d x %d x %d grid", n[0], n[1], n[2]);
  }
  /* LPS of voxel (i, j, k) = o + i ci + j cj + k ck (c* = direction column * spacing); the cell
   * coordinate is linear in it, so it is accumulated along i and recomputed per row. */
  double col[3][3], o[3];
  for (int a = 0; a < 3; ++a)
    for (int r = 0; r < 3; ++r) col[a][r] = ct->direction[3 * r + a] * ct->spacing[a] / step[r];
  for (int r = 0; r < 3; ++r) o[r] = (ct->origin[r] - origin[r]) / step[r] + 0.5;
  const float* vox = ct->voxels;
  for (int32_t k = 0; k < ct->dims[2]; ++k)
    for (int32_t j = 0; j < ct->dims[1]; ++j) {
      double g[3];
      for (int r = 0; r < 3; ++r) g[r] = o[r] + j * col[1][r] + k * col[2][r];
      const float* row = vox + ((size_t)k * ct->dims[1] + j) * ct->dims[0];
      for (int32_t i = 0; i < ct->dims[0]; ++i) {
        double x = g[0] + i * col[0][0], y = g[1] + i * col[0][1], z = g[2] + i * col[0][2];
        if (!(x >= 0 && y >= 0 && z >= 0 && x < n[0] && y < n[1] && z < n[2])) continue;
        size_t q = ((size_t)(int32_t)z * n[1] + (int32_t)y) * n[0] + (int32_t)x;
        sum[q] += row[i];
        count[q]++;
      }
    }
  size_t idx = 0;
  for (int32_t c = 0; c < n[2]; ++c)
    for (int32_t b = 0; b < n[1]; ++b)
      for (int32_t a = 0; a < n[0]; ++a, ++idx) {
        if (count[idx]) {
          out[idx] = (float)(sum[idx] / count[idx]);
          continue;
        }
        double p[3] = {origin[0] + step[0] * a, origin[1] + step[1] * b, origin[2] + step[2] * c}, ijk[3];
        avm_volume_lps_to_index(ct, p, ijk);
        out[idx] = (float)avm_trilinear_at_index(ct, ijk, outside_value);
      }
  free(sum);
  free(count);
  return AVM_OK;
}
