/* UNet-GCN's numeric kernels (contracts in avm_gcn_kernels.h): trilinear feature sampling, the
 * register-blocked product Y = X W and the graph convolution's epilogue, each in a baseline and
 * an x86-64-v3 (and for the product an x86-64-v4) variant. This file alone is compiled with
 * -ffp-contract=fast (Logic/CMakeLists.txt): ISO C mode leaves a * b + c unfused otherwise. */
#include "avm_gcn_kernels.h"

#include <math.h>
#include <string.h>

/* x86-64 with GCC: each kernel also in x86-64-v3 (AVX2 + FMA) code, the product also in
 * x86-64-v4 (AVX-512), with register blocking sized for each. */
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && !defined(__SANITIZE_ADDRESS__)
#define AVM_GCN_X86 1
#else
#define AVM_GCN_X86 0
#endif

/* ------------------------------------------------------------------------------ paths */

int avm_gcn_path_available(AvmGcnPath path) {
  if (path == AVM_GCN_PATH_BASE) return 1;
#if AVM_GCN_X86
  __builtin_cpu_init();
  if (path == AVM_GCN_PATH_AVX2) return __builtin_cpu_supports("x86-64-v3") != 0;
  if (path == AVM_GCN_PATH_AVX512) return __builtin_cpu_supports("x86-64-v4") != 0;
#endif
  return 0;
}

AvmGcnPath avm_gcn_best_path(void) {
  if (avm_gcn_path_available(AVM_GCN_PATH_AVX512)) return AVM_GCN_PATH_AVX512;
  if (avm_gcn_path_available(AVM_GCN_PATH_AVX2)) return AVM_GCN_PATH_AVX2;
  return AVM_GCN_PATH_BASE;
}

const char* avm_gcn_path_name(AvmGcnPath path) {
  static const char* const names[AVM_GCN_PATH_COUNT] = {"base", "avx2", "avx512"};
  return path >= 0 && path < AVM_GCN_PATH_COUNT ? names[path] : "?";
}

/* ------------------------------------------------------------------------------ sampling */

/* Source index of normalised coordinate x on an s-voxel axis, align_corners=True, border clamp
 * (as torch grid_sample, in float). */
static inline float grid_index(float x, int s) {
  float i = ((x + 1.0f) / 2.0f) * (float)(s - 1);
  return fminf((float)(s - 1), fmaxf(i, 0.0f));
}

/* Trilinear sample of the channel-last map (c channels, s^3) at nodes [i0, i1) of u into the
 * first c columns of dst rows (stride ld); weights and summation order as torch's 3D grid sampler. */
#define GCN_SAMPLE_FN(NAME, ATTR)                                                                            \
  ATTR static void NAME(const float* map, int c, int s, const float* u, size_t i0, size_t i1, float* dst, size_t ld) \
{                                                                                                                \
  for (size_t i = i0; i < i1; ++i) {                                                                             \
    float gx = grid_index(u[3 * i], s), gy = grid_index(u[3 * i + 1], s), gz = grid_index(u[3 * i + 2], s);      \
    float fx = floorf(gx), fy = floorf(gy), fz = floorf(gz);                                                     \
    int x0 = (int)fx, y0 = (int)fy, z0 = (int)fz;                                                                \
    int x1 = x0 + 1 < s ? x0 + 1 : s - 1, y1 = y0 + 1 < s ? y0 + 1 : s - 1, z1 = z0 + 1 < s ? z0 + 1 : s - 1;    \
    float ex = fx + 1.0f - gx, ey = fy + 1.0f - gy, ez = fz + 1.0f - gz; /* weights of the low corners */        \
    float wx = gx - fx, wy = gy - fy, wz = gz - fz;                                                              \
    const float w[8] = {ex * ey * ez, wx * ey * ez, ex * wy * ez, wx * wy * ez,                                  \
                        ex * ey * wz, wx * ey * wz, ex * wy * wz, wx * wy * wz};                                 \
    const int xs[2] = {x0, x1}, ys[2] = {y0, y1}, zs[2] = {z0, z1};                                              \
    const float* p[8];                                                                                           \
    for (int k = 0; k < 8; ++k) p[k] = map + (((size_t)zs[k >> 2] * s + ys[(k >> 1) & 1]) * s + xs[k & 1]) * c;  \
    float* d = dst + i * ld;                                                                                     \
    for (int ch = 0; ch < c; ++ch)                                                                               \
      d[ch] = p[0][ch] * w[0] + p[1][ch] * w[1] + p[2][ch] * w[2] + p[3][ch] * w[3] + p[4][ch] * w[4] +          \
              p[5][ch] * w[5] + p[6][ch] * w[6] + p[7][ch] * w[7];                                               \
  }                                                                                                              \
}
#if AVM_GCN_X86
GCN_SAMPLE_FN(sample_rows_v3, __attribute__((target("arch=x86-64-v3"))))
#endif
GCN_SAMPLE_FN(sample_rows_base, )

void avm_gcn_sample_rows(AvmGcnPath path, const float* map, int c, int s, const float* u, size_t i0, size_t i1,
                         float* dst, size_t ld) {
#if AVM_GCN_X86
  if (path != AVM_GCN_PATH_BASE) {
    sample_rows_v3(map, c, s, u, i0, i1, dst, ld);
    return;
  }
#endif
  sample_rows_base(map, c, s, u, i0, i1, dst, ld);
}

/* ------------------------------------------------------------------- product Y = X W (rows padded)
 * Rows [i0, i1) (multiples of MR) of Y (stride ldy) = X (stride ldx, k columns) times W (k x m,
 * row-major, m a multiple of 8: the weights are stored zero-padded). Register blocks of MR rows x
 * NV vectors of VW floats (GCC/Clang vector types: the auto-vectoriser did this badly for AVX2),
 * the columns left over in blocks of 8. */
typedef float GcnV8 __attribute__((vector_size(32)));
typedef int32_t GcnI8 __attribute__((vector_size(32)));
typedef float GcnV16 __attribute__((vector_size(64)));
/* Unaligned loads and stores (macros: functions passing vectors by value draw GCC's ABI note). */
#define GCN_LD(v, p) memcpy(&(v), (p), sizeof(v))
#define GCN_ST(p, v) memcpy((p), &(v), sizeof(v))
#define GCN_LD8(v, p) GCN_LD(v, p)
#define GCN_ST8(p, v) GCN_ST(p, v)

#define GCN_GEMM_BLOCK(VT, VW, MR, NV)                                         \
  do {                                                                         \
    VT acc[MR][NV], wv[NV], xv;                                                \
    const VT zero = {0};                                                       \
    for (int r = 0; r < (MR); ++r)                                             \
      for (int v = 0; v < (NV); ++v) acc[r][v] = zero;                         \
    for (int q = 0; q < k; ++q) {                                              \
      const float* wq = w + (size_t)q * m + j0;                                \
      for (int v = 0; v < (NV); ++v) GCN_LD(wv[v], wq + (VW) * v);             \
      for (int r = 0; r < (MR); ++r) {                                         \
        xv = zero + xi[r * ldx + q];                                           \
        for (int v = 0; v < (NV); ++v) acc[r][v] += xv * wv[v];                \
      }                                                                        \
    }                                                                          \
    for (int r = 0; r < (MR); ++r)                                             \
      for (int v = 0; v < (NV); ++v) GCN_ST(y + (i + r) * ldy + j0 + (VW) * v, acc[r][v]); \
  } while (0)

#define GCN_GEMM_KERNEL(NAME, VT, VW, MR, NV, ATTR)                                                          \
  ATTR static void NAME(size_t i0, size_t i1, const float* x, size_t ldx, int k, const float* w, int m, float* y, \
                        size_t ldy) {                                                                         \
    const int nc = (VW) * (NV), mb = m / nc * nc;                                                            \
    for (size_t i = i0; i < i1; i += (MR)) {                                                                 \
      const float* xi = x + i * ldx;                                                                         \
      for (int j0 = 0; j0 < mb; j0 += nc) GCN_GEMM_BLOCK(VT, VW, MR, NV);                                    \
      for (int j0 = mb; j0 < m; j0 += 8) GCN_GEMM_BLOCK(GcnV8, 8, MR, 1);                                    \
    }                                                                                                        \
  }

#if AVM_GCN_X86
GCN_GEMM_KERNEL(gemm_avx512, GcnV16, 16, 8, 2, __attribute__((target("arch=x86-64-v4")))) /* 16 of 32 zmm */
GCN_GEMM_KERNEL(gemm_avx2, GcnV8, 8, 4, 2, __attribute__((target("arch=x86-64-v3"))))     /* 8 of 16 ymm */
#endif
GCN_GEMM_KERNEL(gemm_base, GcnV8, 8, 4, 1, ) /* SSE2: 8 of 16 xmm */

void avm_gcn_gemm(AvmGcnPath path, size_t i0, size_t i1, const float* x, size_t ldx, int k, const float* w, int m,
                  float* y, size_t ldy) {
#if AVM_GCN_X86
  if (path == AVM_GCN_PATH_AVX512) {
    gemm_avx512(i0, i1, x, ldx, k, w, m, y, ldy);
    return;
  }
  if (path == AVM_GCN_PATH_AVX2) {
    gemm_avx2(i0, i1, x, ldx, k, w, m, y, ldy);
    return;
  }
#endif
  gemm_base(i0, i1, x, ldx, k, w, m, y, ldy);
}

/* --------------------------------------------------------------------------- graph-conv epilogue */

#define EPI_LRELU AVM_GCN_EPI_LRELU
#define EPI_ADD_LRELU AVM_GCN_EPI_ADD_LRELU
#define EPI_DISP AVM_GCN_EPI_DISP

/* Nodes [i0, i1): v = Y0_i + b + (1/deg_i) sum_{j in N(i)} Y1_j (row j of Y [Y0 | Y1], 2 M wide, at
 * y + (j & mask) ldy: a ring); then
 * EPI_LRELU out_i = lrelu(v), EPI_ADD_LRELU out_i = lrelu(out_i + v), EPI_DISP out_i += scale v.
 * M and MODE are compile-time constants in the instances below, so the accumulators stay in
 * registers and the channel loops vectorise. */
#define GCN_EPI_BODY(M, MODE)                                                                 \
  do {                                                                                        \
    for (size_t i = i0; i < i1; ++i) {                                                        \
      float acc[M];                                                                           \
      for (int ch = 0; ch < (M); ++ch) acc[ch] = 0.0f;                                        \
      for (int32_t e = g->nbr_start[i]; e < g->nbr_start[i + 1]; ++e) {                       \
        const float* yj = y + ((size_t)g->nbr[e] & mask) * ldy + (M);                         \
        for (int ch = 0; ch < (M); ++ch) acc[ch] += yj[ch];                                   \
      }                                                                                       \
      const float* yi = y + (i & mask) * ldy;                                                 \
      const float inv = g->inv_deg[i];                                                        \
      float* o = out + i * ldo;                                                               \
      for (int ch = 0; ch < (M); ++ch) acc[ch] = yi[ch] + b[ch] + acc[ch] * inv;              \
      if ((MODE) == EPI_DISP) {                                                               \
        for (int ch = 0; ch < (M); ++ch) o[ch] += scale * acc[ch];                            \
      } else { /* in the local array first: no aliasing, so the select vectorises */          \
        if ((MODE) == EPI_ADD_LRELU)                                                          \
          for (int ch = 0; ch < (M); ++ch) acc[ch] = o[ch] + acc[ch];                         \
        for (int ch = 0; ch < (M); ++ch) acc[ch] = acc[ch] < 0.0f ? acc[ch] * slope : acc[ch]; \
        for (int ch = 0; ch < (M); ++ch) o[ch] = acc[ch];                                     \
      }                                                                                       \
    }                                                                                         \
  } while (0)

/* The same with GCC/Clang vector types for M a multiple of 8 (the accumulators in registers; a
 * plain array of them was kept on the stack by GCC 12). The select is done with bit masks (C
 * has no ?: on vectors): the same values as the scalar v < 0 ? v slope : v. */

#define GCN_EPI_BODY8(M, MODE)                                                                  \
  do {                                                                                          \
    enum { V = (M) / 8 };                                                                       \
    const GcnV8 zero = {0, 0, 0, 0, 0, 0, 0, 0}, vslope = zero + slope;                         \
    for (size_t i = i0; i < i1; ++i) {                                                          \
      GcnV8 acc[V], t, q;                                                                       \
      for (int v = 0; v < V; ++v) acc[v] = zero;                                                \
      for (int32_t e = g->nbr_start[i]; e < g->nbr_start[i + 1]; ++e) {                         \
        const float* yj = y + ((size_t)g->nbr[e] & mask) * ldy + (M);                           \
        for (int v = 0; v < V; ++v) {                                                           \
          GCN_LD8(q, yj + 8 * v);                                                               \
          acc[v] += q;                                                                          \
        }                                                                                       \
      }                                                                                         \
      const float* yi = y + (i & mask) * ldy;                                                   \
      const GcnV8 inv = zero + g->inv_deg[i];                                                   \
      float* o = out + i * ldo;                                                                 \
      for (int v = 0; v < V; ++v) {                                                             \
        GCN_LD8(t, yi + 8 * v);                                                                 \
        GCN_LD8(q, b + 8 * v);                                                                  \
        t = t + q + acc[v] * inv;                                                               \
        GCN_LD8(q, o + 8 * v);                                                                  \
        if ((MODE) == EPI_DISP) {                                                               \
          t = q + scale * t;                                                                    \
        } else {                                                                                \
          if ((MODE) == EPI_ADD_LRELU) t = q + t;                                               \
          GcnI8 neg = t < zero;                                                                 \
          t = (GcnV8)(((GcnI8)(t * vslope) & neg) | ((GcnI8)t & ~neg));                         \
        }                                                                                       \
        GCN_ST8(o + 8 * v, t);                                                                  \
      }                                                                                         \
    }                                                                                           \
  } while (0)

#define GCN_EPI_FN(M, SUFFIX, ATTR, BODY)                                                                       \
  ATTR static void epilogue_##M##SUFFIX(const AvmGcnGraph* g, size_t i0, size_t i1, const float* y, size_t mask, \
                                        size_t ldy, const float* b, float* out, size_t ldo, int mode,         \
                                        float slope, float scale) {                                           \
    if (mode == EPI_LRELU) BODY(M, EPI_LRELU);                                                                \
    else if (mode == EPI_ADD_LRELU) BODY(M, EPI_ADD_LRELU);                                                   \
    else BODY(M, EPI_DISP);                                                                                   \
  }
#define GCN_EPI_FNS(SUFFIX, ATTR)                \
  GCN_EPI_FN(3, SUFFIX, ATTR, GCN_EPI_BODY)      \
  GCN_EPI_FN(8, SUFFIX, ATTR, GCN_EPI_BODY8)     \
  GCN_EPI_FN(16, SUFFIX, ATTR, GCN_EPI_BODY8)    \
  GCN_EPI_FN(32, SUFFIX, ATTR, GCN_EPI_BODY8)    \
  GCN_EPI_FN(64, SUFFIX, ATTR, GCN_EPI_BODY8)    \
  GCN_EPI_FN(128, SUFFIX, ATTR, GCN_EPI_BODY8)
#if AVM_GCN_X86
GCN_EPI_FNS(_v3, __attribute__((target("arch=x86-64-v3"))))
#endif
GCN_EPI_FNS(_base, )

static void epilogue_any(const AvmGcnGraph* g, size_t i0, size_t i1, const float* y, size_t mask, size_t ldy, int m,
                         const float* b, float* out, size_t ldo, int mode, float slope, float scale) {
  if (mode == EPI_LRELU) GCN_EPI_BODY(m, EPI_LRELU);
  else if (mode == EPI_ADD_LRELU) GCN_EPI_BODY(m, EPI_ADD_LRELU);
  else GCN_EPI_BODY(m, EPI_DISP);
}

#define GCN_EPI_SWITCH(SUFFIX)                                                               \
  switch (m) {                                                                               \
    case 3: epilogue_3##SUFFIX(g, i0, i1, y, mask, ldy, b, out, ldo, mode, slope, scale); break;     \
    case 8: epilogue_8##SUFFIX(g, i0, i1, y, mask, ldy, b, out, ldo, mode, slope, scale); break;     \
    case 16: epilogue_16##SUFFIX(g, i0, i1, y, mask, ldy, b, out, ldo, mode, slope, scale); break;   \
    case 32: epilogue_32##SUFFIX(g, i0, i1, y, mask, ldy, b, out, ldo, mode, slope, scale); break;   \
    case 64: epilogue_64##SUFFIX(g, i0, i1, y, mask, ldy, b, out, ldo, mode, slope, scale); break;   \
    case 128: epilogue_128##SUFFIX(g, i0, i1, y, mask, ldy, b, out, ldo, mode, slope, scale); break; \
    default: epilogue_any(g, i0, i1, y, mask, ldy, m, b, out, ldo, mode, slope, scale); break;      \
  }

void avm_gcn_epilogue(AvmGcnPath path, const AvmGcnGraph* g, size_t i0, size_t i1, const float* y, size_t mask,
                      size_t ldy, int m, const float* b, float* out, size_t ldo, int mode, float slope, float scale) {
#if AVM_GCN_X86
  if (path != AVM_GCN_PATH_BASE) {
    GCN_EPI_SWITCH(_v3)
    return;
  }
#endif
  GCN_EPI_SWITCH(_base)
}
