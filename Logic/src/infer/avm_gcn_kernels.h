/* Private: UNet-GCN's numeric kernels (avm_gcn_kernels.c), the only code compiled with
 * -ffp-contract=fast (a * b + c fused where the target has FMA), and their SIMD paths. The
 * driver (avm_gcn.c) picks a path once per run with avm_gcn_best_path; the tests
 * (Testing/Cxx/test_gcn_kernels.c) run every available path against a scalar reference. */
#ifndef AVM_GCN_KERNELS_H
#define AVM_GCN_KERNELS_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* The kernels' instruction sets. BASE is the x86-64 baseline (SSE2; portable C elsewhere, and
 * the only path under clang or a sanitizer build); AVX2 is x86-64-v3 (AVX2 + FMA); AVX512 is
 * x86-64-v4 for the product (the sampling and the epilogue use their x86-64-v3 code there). */
typedef enum AvmGcnPath { AVM_GCN_PATH_BASE = 0, AVM_GCN_PATH_AVX2, AVM_GCN_PATH_AVX512, AVM_GCN_PATH_COUNT } AvmGcnPath;

/* 1 when path is compiled in and this CPU runs it (BASE always). */
int avm_gcn_path_available(AvmGcnPath path);
/* The fastest available path. */
AvmGcnPath avm_gcn_best_path(void);
/* "base", "avx2", "avx512". */
const char* avm_gcn_path_name(AvmGcnPath path);

/* Rows [i0, i1) of Y (stride ldy) = X (stride ldx, k columns) times W (k x m, row-major, m a
 * multiple of 8); i0 and i1 multiples of 8 (every path's row block divides 8). Each Y entry is
 * the sum over q = 0..k-1 in order of x_q w_q (fused where the path has FMA). */
void avm_gcn_gemm(AvmGcnPath path, size_t i0, size_t i1, const float* x, size_t ldx, int k, const float* w, int m,
                  float* y, size_t ldy);

/* Trilinear sample of a channel-last map (c channels, s^3 voxels) at the crop-normalised nodes
 * [i0, i1) of u (3 floats each; align_corners=True, border clamp, as torch's grid_sample) into
 * the first c columns of the rows of dst (stride ld). */
void avm_gcn_sample_rows(AvmGcnPath path, const float* map, int c, int s, const float* u, size_t i0, size_t i1,
                         float* dst, size_t ld);

/* The graph's neighbour lists (CSR: neighbours of i are nbr[nbr_start[i] .. nbr_start[i + 1]))
 * and 1 / degree per node. */
typedef struct AvmGcnGraph {
  const int32_t* nbr_start;
  const int32_t* nbr;
  const float* inv_deg;
} AvmGcnGraph;

/* What the epilogue does with v_i = Y0_i + b + inv_deg_i sum_{j in N(i)} Y1_j:
 * LRELU out_i = lrelu(v_i); ADD_LRELU out_i = lrelu(out_i + v_i); DISP out_i += scale v_i. */
enum { AVM_GCN_EPI_LRELU, AVM_GCN_EPI_ADD_LRELU, AVM_GCN_EPI_DISP };

/* The graph convolution's epilogue over nodes [i0, i1): row j of Y = [Y0 | Y1] (2 m floats) is
 * at y + (j & mask) ldy (a ring of rows; mask = all ones for a plain array), out has stride ldo,
 * lrelu has the negative slope `slope`. */
void avm_gcn_epilogue(AvmGcnPath path, const AvmGcnGraph* g, size_t i0, size_t i1, const float* y, size_t mask,
                      size_t ldy, int m, const float* b, float* out, size_t ldo, int mode, float slope, float scale);

#ifdef __cplusplus
}
#endif
#endif
