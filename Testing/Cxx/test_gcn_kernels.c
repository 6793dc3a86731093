/* UNet-GCN's numeric kernels (infer/avm_gcn_kernels.c) on every SIMD path this machine runs,
 * each picked explicitly, against a scalar reference written here: the product Y = X W (every
 * register-block remainder), the trilinear feature sampling (inside, on and beyond the border)
 * and the graph-convolution epilogue (every specialised width and the generic one, all three
 * modes). The baseline path sums in the reference's order and must agree bit for bit; the FMA
 * paths round differently and must agree to 1e-5 of the terms' magnitude. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "avm_gcn_kernels.h"
#include "avm_test.h"

static unsigned g_seed = 99u;

static float frand(float lo, float hi) {
  g_seed = g_seed * 1103515245u + 12345u;
  return lo + (hi - lo) * (float)((g_seed >> 8) % 65536u) / 65536.0f;
}

/* |got - want| within tol * scale, exactly equal when tol is 0 (also counts NaNs as bad). */
static int differs(float got, float want, float scale, float tol) {
  if (tol == 0.0f) return memcmp(&got, &want, sizeof got) != 0;
  return !(fabsf(got - want) <= tol * (scale > 1.0f ? scale : 1.0f));
}

static void test_gemm(AvmGcnPath path, float tol) {
  const int ks[3] = {3, 17, 64}, ms[5] = {8, 24, 40, 72, 136}; /* 24, 40, 72, 136: block remainders */
  const size_t rows = 24, ldx = 70;
  int bad = 0, cases = 0;
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 5; ++b) {
      int k = ks[a], m = ms[b];
      size_t ldy = (size_t)m + 8;
      float* x = (float*)malloc(rows * ldx * sizeof(float));
      float* w = (float*)malloc((size_t)k * (size_t)m * sizeof(float));
      float* y = (float*)malloc(rows * ldy * sizeof(float));
      for (size_t i = 0; i < rows * ldx; ++i) x[i] = frand(-2, 2);
      for (int i = 0; i < k * m; ++i) w[i] = frand(-1, 1);
      for (size_t i = 0; i < rows * ldy; ++i) y[i] = -777.0f;
      avm_gcn_gemm(path, 8, rows, x, ldx, k, w, m, y, ldy); /* rows 0..7 left alone */
      for (size_t i = 0; i < rows; ++i)
        for (int j = 0; j < m; ++j) {
          float ref = 0.0f, mag = 0.0f;
          for (int q = 0; q < k; ++q) {
            float t = x[i * ldx + (size_t)q] * w[(size_t)q * (size_t)m + (size_t)j];
            ref = ref + t;
            mag += fabsf(t);
          }
          float got = y[i * ldy + (size_t)j];
          if (i < 8 ? got != -777.0f : differs(got, ref, mag, tol)) ++bad;
        }
      for (size_t i = 0; i < rows; ++i) /* the padding beyond m is not written */
        for (size_t j = (size_t)m; j < ldy; ++j) bad += y[i * ldy + j] != -777.0f;
      ++cases;
      free(x), free(w), free(y);
    }
  AVM_CHECK_MSG(bad == 0, "%s: %d product entries wrong over %d shapes", avm_gcn_path_name(path), bad, cases);
}

/* The reference sampler: torch's grid_sample (align_corners=True, border clamp) in the same
 * float operations as documented. */
static float ref_index(float x, int s) {
  float i = ((x + 1.0f) / 2.0f) * (float)(s - 1);
  return fminf((float)(s - 1), fmaxf(i, 0.0f));
}

static void test_sample(AvmGcnPath path, float tol) {
  const int c = 5, s = 7;
  const size_t n = 200, ld = 9;
  float* map = (float*)malloc((size_t)s * s * s * c * sizeof(float));
  float* u = (float*)malloc(3 * n * sizeof(float));
  float* dst = (float*)malloc(n * ld * sizeof(float));
  for (size_t i = 0; i < (size_t)s * s * s * c; ++i) map[i] = frand(-3, 3);
  for (size_t i = 0; i < 3 * n; ++i) u[i] = frand(-1.3f, 1.3f); /* some beyond the border */
  u[0] = u[1] = u[2] = -1.0f, u[3] = u[4] = u[5] = 1.0f;        /* exactly on the corners */
  for (size_t i = 0; i < n * ld; ++i) dst[i] = -777.0f;
  avm_gcn_sample_rows(path, map, c, s, u, 0, n, dst, ld);
  int bad = 0;
  for (size_t i = 0; i < n; ++i) {
    float g[3], f[3], e[3], wv[3];
    int lo[3], hi[3];
    for (int d = 0; d < 3; ++d) {
      g[d] = ref_index(u[3 * i + (size_t)d], s);
      f[d] = floorf(g[d]);
      lo[d] = (int)f[d];
      hi[d] = lo[d] + 1 < s ? lo[d] + 1 : s - 1;
      e[d] = f[d] + 1.0f - g[d];
      wv[d] = g[d] - f[d];
    }
    for (int ch = 0; ch < c; ++ch) {
      float ref = 0.0f, mag = 0.0f;
      for (int k = 0; k < 8; ++k) {
        int xi = k & 1 ? hi[0] : lo[0], yi = (k >> 1) & 1 ? hi[1] : lo[1], zi = k >> 2 ? hi[2] : lo[2];
        float wk = (k & 1 ? wv[0] : e[0]) * ((k >> 1) & 1 ? wv[1] : e[1]) * (k >> 2 ? wv[2] : e[2]);
        float t = map[(((size_t)zi * s + (size_t)yi) * s + (size_t)xi) * c + (size_t)ch] * wk;
        ref = k ? ref + t : t;
        mag += fabsf(t);
      }
      if (differs(dst[i * ld + (size_t)ch], ref, mag, tol)) ++bad;
    }
    for (size_t j = (size_t)c; j < ld; ++j) bad += dst[i * ld + j] != -777.0f;
  }
  /* the corners sample the map's corner voxels exactly */
  for (int ch = 0; ch < c; ++ch) {
    bad += dst[(size_t)ch] != map[(size_t)ch];
    bad += dst[ld + (size_t)ch] != map[((size_t)s * s * s - 1) * c + (size_t)ch];
  }
  AVM_CHECK_MSG(bad == 0, "%s: %d sampled values wrong", avm_gcn_path_name(path), bad);
  free(map), free(u), free(dst);
}

static void test_epilogue(AvmGcnPath path, float tol) {
  const int widths[7] = {3, 8, 16, 32, 64, 128, 24}; /* 24: the generic epilogue */
  const size_t n = 40;
  /* a ring graph with a few chords: every node has 2-4 neighbours */
  int32_t start[41], nbr[160];
  float inv[40];
  size_t e = 0;
  for (size_t i = 0; i < n; ++i) {
    start[i] = (int32_t)e;
    nbr[e++] = (int32_t)((i + n - 1) % n);
    nbr[e++] = (int32_t)((i + 1) % n);
    if (i % 3 == 0) nbr[e++] = (int32_t)((i + 7) % n);
    if (i % 5 == 0) nbr[e++] = (int32_t)((i + 13) % n);
    inv[i] = 1.0f / (float)(e - (size_t)start[i]);
  }
  start[n] = (int32_t)e;
  const AvmGcnGraph graph = {start, nbr, inv};
  const float slope = 0.2f, scale = 0.7f;
  int bad = 0;
  for (int wi = 0; wi < 7; ++wi)
    for (int mode = AVM_GCN_EPI_LRELU; mode <= AVM_GCN_EPI_DISP; ++mode) {
      int m = widths[wi];
      size_t ldy = 2 * (size_t)m + 8, ldo = (size_t)m + 3;
      float* y = (float*)malloc(n * ldy * sizeof(float));
      float* b = (float*)malloc((size_t)m * sizeof(float));
      float* out = (float*)malloc(n * ldo * sizeof(float));
      float* before = (float*)malloc(n * ldo * sizeof(float));
      for (size_t i = 0; i < n * ldy; ++i) y[i] = frand(-2, 2);
      for (int i = 0; i < m; ++i) b[i] = frand(-0.5f, 0.5f);
      for (size_t i = 0; i < n * ldo; ++i) out[i] = before[i] = frand(-1, 1);
      avm_gcn_epilogue(path, &graph, 0, n, y, ~(size_t)0, ldy, m, b, out, ldo, mode, slope, scale);
      for (size_t i = 0; i < n; ++i) {
        for (int ch = 0; ch < m; ++ch) {
          float acc = 0.0f, mag = 0.0f;
          for (int32_t k = start[i]; k < start[i + 1]; ++k) {
            acc = acc + y[(size_t)nbr[k] * ldy + (size_t)m + (size_t)ch];
            mag += fabsf(y[(size_t)nbr[k] * ldy + (size_t)m + (size_t)ch]);
          }
          float v = y[i * ldy + (size_t)ch] + b[ch] + acc * inv[i];
          mag = fabsf(y[i * ldy + (size_t)ch]) + fabsf(b[ch]) + mag * inv[i];
          float o = before[i * ldo + (size_t)ch], ref;
          if (mode == AVM_GCN_EPI_DISP) {
            ref = o + scale * v;
            mag = fabsf(o) + scale * mag;
          } else {
            if (mode == AVM_GCN_EPI_ADD_LRELU) v = o + v, mag += fabsf(o);
            ref = v < 0.0f ? v * slope : v;
          }
          if (differs(out[i * ldo + (size_t)ch], ref, mag, tol)) ++bad;
        }
        for (size_t j = (size_t)m; j < ldo; ++j) bad += out[i * ldo + j] != before[i * ldo + j];
      }
      free(y), free(b), free(out), free(before);
    }
  AVM_CHECK_MSG(bad == 0, "%s: %d epilogue values wrong", avm_gcn_path_name(path), bad);
}

int main(void) {
  AVM_CHECK(avm_gcn_path_available(AVM_GCN_PATH_BASE));
  AVM_CHECK(avm_gcn_path_available(avm_gcn_best_path()));
  AVM_CHECK(!avm_gcn_path_available(AVM_GCN_PATH_COUNT));
  for (int p = 0; p < AVM_GCN_PATH_COUNT; ++p) {
    AvmGcnPath path = (AvmGcnPath)p;
    if (!avm_gcn_path_available(path)) {
      printf("path %s: not available on this machine or in this build\n", avm_gcn_path_name(path));
      continue;
    }
    printf("path %s: tested\n", avm_gcn_path_name(path));
    float tol = path == AVM_GCN_PATH_BASE ? 0.0f : 1e-5f;
    test_gemm(path, tol);
    test_sample(path, tol);
    test_epilogue(path, tol);
  }
  return AVM_TEST_EXIT_CODE();
}
