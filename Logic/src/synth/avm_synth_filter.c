/* Synthetic cohort: the CT phantoms' point spread, a separable Gaussian blur (both families). */
#include "avm_synth_internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "avm_internal.h"

/* Gaussian kernel of sigma voxels, radius ceil(3 sigma), normalised. Returns the radius. */
static int gaussian_kernel(double sigma, float* w, int max_radius) {
  int radius = (int)ceil(3.0 * sigma);
  if (radius > max_radius) radius = max_radius;
  double sum = 0;
  for (int t = -radius; t <= radius; ++t) sum += exp(-0.5 * t * t / (sigma * sigma));
  for (int t = -radius; t <= radius; ++t) w[t + radius] = (float)(exp(-0.5 * t * t / (sigma * sigma)) / sum);
  return radius;
}

/* One separable pass along axis (0, 1, 2) from src into dst; edges replicate. The innermost loop
 * always runs along contiguous x so the strided axes stay cache-friendly. */
static void blur_axis(const float* src, float* dst, const int32_t n[3], int axis, const float* w, int radius) {
  size_t nx = (size_t)n[0], nxy = nx * (size_t)n[1];
  for (int k = 0; k < n[2]; ++k)
    for (int j = 0; j < n[1]; ++j) {
      float* out = dst + (size_t)k * nxy + (size_t)j * nx;
      if (axis == 0) {
        const float* in = src + (size_t)k * nxy + (size_t)j * nx;
        for (int i = 0; i < n[0]; ++i) {
          float acc = 0;
          for (int t = -radius; t <= radius; ++t) {
            int q = i + t;
            q = q < 0 ? 0 : (q >= n[0] ? n[0] - 1 : q);
            acc += w[t + radius] * in[q];
          }
          out[i] = acc;
        }
        continue;
      }
      for (int i = 0; i < n[0]; ++i) out[i] = 0;
      for (int t = -radius; t <= radius; ++t) {
        int jj = axis == 1 ? j + t : j, kk = axis == 2 ? k + t : k;
        jj = jj < 0 ? 0 : (jj >= n[1] ? n[1] - 1 : jj);
        kk = kk < 0 ? 0 : (kk >= n[2] ? n[2] - 1 : kk);
        const float* in = src + (size_t)kk * nxy + (size_t)jj * nx;
        float wt = w[t + radius];
        for (int i = 0; i < n[0]; ++i) out[i] += wt * in[i];
      }
    }
}

AvmStatus avm_synth_blur(AvmContext* ctx, float* hu, const int32_t dims[3], const double spacing[3], double sigma_mm) {
  size_t n = (size_t)dims[0] * (size_t)dims[1] * (size_t)dims[2];
  float* tmp = (float*)malloc(sizeof(float) * n);
  if (!tmp) return avm_fail(ctx, AVM_ERR_NO_MEMORY, "synth: out of memory for the blur");
  float w[65];
  for (int axis = 0; axis < 3; ++axis) {
    int radius = gaussian_kernel(sigma_mm / spacing[axis], w, 32);
    blur_axis(hu, tmp, dims, axis, w, radius);
    memcpy(hu, tmp, sizeof(float) * n);
  }
  free(tmp);
  return AVM_OK;
}

