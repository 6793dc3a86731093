/* Patient-space resampling (private: infer/avm_resample.c) against exact answers: trilinear
 * samples reproduce a linear field on an oblique, anisotropic CT; the same voxels stored with
 * the axes permuted and flipped give the same samples; the cell means of a coarse grid are the
 * means of the voxel centres in each box, the trilinear sample where a box holds none. */
#include <stdlib.h>

#include "avm/avm_volume.h"
#include "avm_resample.h"
#include "avm_test.h"

static const double kGrad[3] = {2.5, -1.25, 0.75}; /* HU per mm */

static double linear(const double p[3]) { return 40.0 + kGrad[0] * p[0] + kGrad[1] * p[1] + kGrad[2] * p[2]; }

/* A CT holding linear() at its voxel centres. */
static AvmVolume* linear_ct(AvmContext* ctx, const int32_t dims[3], const double spacing[3], const double origin[3],
                            const double direction[9]) {
  AvmVolume* v = avm_volume_create(ctx, dims, spacing, origin, direction);
  if (!v) return NULL;
  float* x = avm_volume_voxels(v);
  for (int32_t k = 0; k < dims[2]; ++k)
    for (int32_t j = 0; j < dims[1]; ++j)
      for (int32_t i = 0; i < dims[0]; ++i) {
        double ijk[3] = {i, j, k}, p[3];
        avm_volume_index_to_lps(v, ijk, p);
        x[i + dims[0] * (j + dims[1] * k)] = (float)linear(p);
      }
  return v;
}

static float halve(const void* arg, double hu) { return (float)(hu * *(const double*)arg); }

static void test_linear_oblique(AvmContext* ctx) {
  const double c = cos(0.3), s = sin(0.3);
  const double dir[9] = {c, -s, 0, s * 0.8, c * 0.8, -0.6, s * 0.6, c * 0.6, 0.8}; /* rotation, row-major */
  const int32_t dims[3] = {21, 17, 13};
  const double spacing[3] = {0.7, 0.9, 1.6}, origin[3] = {-5, 3, 12};
  AvmVolume* ct = linear_ct(ctx, dims, spacing, origin, dir);
  AVM_CHECK(ct != NULL);
  if (!ct) return;
  double lo[3], hi[3];
  avm_resample_cell_box(ct, lo, hi);
  /* a grid around the centre, well inside the oblique voxel grid: the middle fifth of its box */
  const int32_t n[3] = {5, 4, 3};
  double g0[3], step[3];
  for (int a = 0; a < 3; ++a) {
    g0[a] = lo[a] + 0.4 * (hi[a] - lo[a]);
    step[a] = 0.2 * (hi[a] - lo[a]) / (double)(n[a] - 1);
  }
  float out[60], mapped[60];
  avm_resample_grid(ct, g0, step, n, -1000.0f, NULL, NULL, out);
  double half = 0.5;
  avm_resample_grid(ct, g0, step, n, -1000.0f, halve, &half, mapped);
  double worst = 0;
  for (int cc = 0; cc < n[2]; ++cc)
    for (int b = 0; b < n[1]; ++b)
      for (int a = 0; a < n[0]; ++a) {
        double p[3] = {g0[0] + step[0] * a, g0[1] + step[1] * b, g0[2] + step[2] * cc};
        size_t t = (size_t)a + (size_t)n[0] * ((size_t)b + (size_t)n[1] * (size_t)cc);
        double e = fabs(out[t] - linear(p));
        if (e > worst) worst = e;
        AVM_CHECK_NEAR(mapped[t], 0.5 * out[t], 1e-4);
      }
  AVM_CHECK_MSG(worst < 2e-3, "trilinear samples of a linear field off by %.3g HU", worst);
  /* outside the CT: the outside value */
  double far[3] = {hi[0] + 50, hi[1] + 50, hi[2] + 50};
  const int32_t one[3] = {1, 1, 1};
  float o;
  avm_resample_grid(ct, far, step, one, -1000.0f, NULL, NULL, &o);
  AVM_CHECK(o == -1000.0f);
  avm_volume_destroy(ct);
}

/* The same voxels with axis i reversed and axes j, k swapped: the same image. */
static void test_storage_order(AvmContext* ctx) {
  const int32_t dims[3] = {9, 7, 5};
  const double spacing[3] = {1.0, 1.5, 2.0}, origin[3] = {0, 0, 0};
  AvmVolume* a = avm_volume_create(ctx, dims, spacing, origin, NULL);
  const int32_t pd[3] = {9, 5, 7};
  const double ps[3] = {1.0, 2.0, 1.5}, po[3] = {8.0, 0, 0};
  const double pdir[9] = {-1, 0, 0, 0, 0, 1, 0, 1, 0}; /* i' = -i, j' along S, k' along P */
  AvmVolume* b = avm_volume_create(ctx, pd, ps, po, pdir);
  AVM_CHECK(a && b);
  if (!a || !b) return;
  float* xa = avm_volume_voxels(a);
  float* xb = avm_volume_voxels(b);
  unsigned state = 12345u;
  for (int32_t k = 0; k < dims[2]; ++k)
    for (int32_t j = 0; j < dims[1]; ++j)
      for (int32_t i = 0; i < dims[0]; ++i) {
        state = state * 1103515245u + 12345u;
        float v = (float)(state >> 16) / 65536.0f * 2000.0f - 1000.0f;
        xa[i + dims[0] * (j + dims[1] * k)] = v;
        int32_t ib = dims[0] - 1 - i, jb = k, kb = j;
        xb[ib + pd[0] * (jb + pd[1] * kb)] = v;
      }
  const int32_t n[3] = {11, 9, 7};
  const double g0[3] = {0.3, 0.2, 0.1}, step[3] = {0.71, 0.93, 1.13};
  float sa[693], sb[693];
  avm_resample_grid(a, g0, step, n, -1000.0f, NULL, NULL, sa);
  avm_resample_grid(b, g0, step, n, -1000.0f, NULL, NULL, sb);
  double worst = 0;
  for (size_t t = 0; t < 693; ++t) worst = fmax(worst, fabs(sa[t] - sb[t]));
  AVM_CHECK_MSG(worst < 1e-3, "permuted and flipped storage differs by %.3g HU", worst);
  avm_volume_destroy(a);
  avm_volume_destroy(b);
}

static void test_cell_means(AvmContext* ctx) {
  const int32_t dims[3] = {8, 6, 4};
  const double spacing[3] = {1, 1, 1}, origin[3] = {0, 0, 0};
  AvmVolume* ct = avm_volume_create(ctx, dims, spacing, origin, NULL);
  AVM_CHECK(ct != NULL);
  if (!ct) return;
  float* x = avm_volume_voxels(ct);
  for (int32_t k = 0; k < dims[2]; ++k)
    for (int32_t j = 0; j < dims[1]; ++j)
      for (int32_t i = 0; i < dims[0]; ++i) x[i + dims[0] * (j + dims[1] * k)] = (float)(i + 10 * j + 100 * k);
  double lo[3], hi[3];
  avm_resample_cell_box(ct, lo, hi);
  for (int a = 0; a < 3; ++a) {
    AVM_CHECK_NEAR(lo[a], -0.5, 1e-12);
    AVM_CHECK_NEAR(hi[a], dims[a] - 0.5, 1e-12);
  }
  /* boxes of 2 x 2 x 2 voxel centres: point t at 2t + 0.5 stands for [2t - 0.5, 2t + 1.5] */
  const int32_t n[3] = {4, 3, 2};
  const double g0[3] = {0.5, 0.5, 0.5}, step[3] = {2, 2, 2};
  float out[24];
  AVM_CHECK_STATUS(avm_resample_grid_mean(ctx, ct, g0, step, n, -1000.0f, out), AVM_OK);
  for (int c = 0; c < n[2]; ++c)
    for (int b = 0; b < n[1]; ++b)
      for (int a = 0; a < n[0]; ++a)
        AVM_CHECK_NEAR(out[a + n[0] * (b + n[1] * c)], (2 * a + 0.5) + 10 * (2 * b + 0.5) + 100 * (2 * c + 0.5), 1e-4);
  /* boxes smaller than a voxel, between centres: the trilinear sample */
  const int32_t m[3] = {3, 1, 1};
  const double h0[3] = {1.5, 2.5, 1.5}, hstep[3] = {0.25, 0.25, 0.25};
  float fine[3];
  AVM_CHECK_STATUS(avm_resample_grid_mean(ctx, ct, h0, hstep, m, -1000.0f, fine), AVM_OK);
  for (int a = 0; a < 3; ++a) {
    double p[3] = {h0[0] + hstep[0] * a, h0[1], h0[2]};
    AVM_CHECK_NEAR(fine[a], avm_volume_sample_lps(ct, p, -1000.0f), 1e-5);
  }
  avm_volume_destroy(ct);
}

int main(void) {
  AvmContext* ctx = avm_context_create();
  test_linear_oblique(ctx);
  test_storage_order(ctx);
  test_cell_means(ctx);
  avm_context_destroy(ctx);
  return AVM_TEST_EXIT_CODE();
}
