/* UNet-GCN's graph part in C: sidecar spec, safetensors weights, quad-edge adjacency, feature
 * sampling and graph convolutions (definitions in avm_gcn.h). Activations are row-major
 * [node][channel] float32; a graph convolution's input rows have room for the neighbour mean
 * next to the features ([x_i | mean_j x_j], 2 Cin wide), so it is one product with the stacked
 * weights [W0; W1] (2 Cin x Cout). */
#define _DEFAULT_SOURCE /* posix_memalign, madvise */
#include "avm_gcn.h"

#include <cjson/cJSON.h>
#include <sys/mman.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "avm_safetensors.h"

/* The dense kernels get an AVX2+FMA clone picked at load time where GCC can make one. */
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && !defined(__SANITIZE_ADDRESS__)
#define AVM_GCN_CLONES __attribute__((target_clones("arch=x86-64-v3", "default")))
#else
#define AVM_GCN_CLONES
#endif
#define AVM_GCN_INLINE static inline __attribute__((always_inline))

typedef struct GcnConv {
  int cin, cout;
  float* w; /* [2 cin][cout]: W0 rows then W1 rows */
  float* b; /* [cout] */
} GcnConv;

typedef struct GcnBlock {
  int cin; /* 3 + the block's feature channels */
  GcnConv in, out;
  GcnConv res[2 * AVM_GCN_MAX_RESIDUAL]; /* a, b per residual unit */
} GcnBlock;

struct AvmGcn {
  AvmGcnSpec spec;
  size_t n;
  int32_t *nbr_start, *nbr; /* CSR adjacency: neighbours of i are nbr[nbr_start[i] .. nbr_start[i + 1]) */
  float* inv_deg;
  GcnBlock blocks[AVM_GCN_MAX_BLOCKS];
  /* All scratch in one arena (few page faults: transparent huge pages where the kernel has them). */
  float* arena;
  float* maps[AVM_GCN_MAX_FEATURES]; /* channel-last copies [S][S][S][C] */
  float *x, *h, *r, *o; /* N x 2 cin_max, N x 2 hidden_max, r = x (x is dead once h is made), N x 3 */
};

/* ------------------------------------------------------------------------------ spec (sidecar) */

static AvmStatus json_int(AvmContext* ctx, const char* side, const cJSON* o, const char* where, const char* key, int lo,
                          int hi, int* out) {
  const cJSON* v = cJSON_GetObjectItemCaseSensitive(o, key);
  if (!cJSON_IsNumber(v) || v->valuedouble != floor(v->valuedouble) || v->valuedouble < lo || v->valuedouble > hi)
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: %s\"%s\" missing or not an integer in [%d, %d]", side, where, key, lo, hi);
  *out = (int)v->valuedouble;
  return AVM_OK;
}

static AvmStatus json_is(AvmContext* ctx, const char* side, const cJSON* o, const char* key, const char* want) {
  const cJSON* v = cJSON_GetObjectItemCaseSensitive(o, key);
  if (!cJSON_IsString(v) || strcmp(v->valuestring, want) != 0)
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: \"%s\" is not \"%s\" (the only kind this avm runs)", side, key, want);
  return AVM_OK;
}

static AvmStatus parse_features(AvmContext* ctx, const char* side, const cJSON* fo, int crop, AvmGcnSpec* s) {
  if (!cJSON_IsArray(fo) || cJSON_GetArraySize(fo) < 1 || cJSON_GetArraySize(fo) > AVM_GCN_MAX_FEATURES)
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: \"feature_outputs\" is not an array of 1..%d outputs", side,
                    AVM_GCN_MAX_FEATURES);
  s->n_features = 0;
  for (const cJSON* f = fo->child; f; f = f->next) {
    AvmGcnFeature* g = &s->features[s->n_features];
    const cJSON* name = cJSON_GetObjectItemCaseSensitive(f, "name");
    if (!cJSON_IsString(name) || !name->valuestring[0] || strlen(name->valuestring) >= sizeof g->name)
      return avm_fail(ctx, AVM_ERR_FORMAT, "%s: a \"feature_outputs\" entry has no \"name\"", side);
    snprintf(g->name, sizeof g->name, "%s", name->valuestring);
    for (int k = 0; k < s->n_features; ++k)
      if (strcmp(s->features[k].name, g->name) == 0)
        return avm_fail(ctx, AVM_ERR_FORMAT, "%s: feature output \"%s\" listed twice", side, g->name);
    AvmStatus st = json_int(ctx, side, f, "feature_outputs: ", "channels", 1, AVM_GCN_MAX_CHANNELS, &g->channels);
    if (st == AVM_OK) st = json_int(ctx, side, f, "feature_outputs: ", "size", 2, crop, &g->size);
    if (st != AVM_OK) return st;
    s->n_features++;
  }
  return AVM_OK;
}

static AvmStatus parse_block(AvmContext* ctx, const char* side, const cJSON* b, int index, AvmGcnSpec* s) {
  AvmGcnBlockSpec* k = &s->blocks[index];
  char where[64];
  snprintf(where, sizeof where, "gcn block %d: ", index);
  const cJSON* feats = cJSON_GetObjectItemCaseSensitive(b, "features");
  if (!cJSON_IsArray(feats) || cJSON_GetArraySize(feats) < 1 || cJSON_GetArraySize(feats) > AVM_GCN_MAX_FEATURES)
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: %s\"features\" is not an array of feature output names", side, where);
  k->n_feat = 0;
  int cin = 3;
  for (const cJSON* f = feats->child; f; f = f->next) {
    int found = -1;
    for (int i = 0; cJSON_IsString(f) && i < s->n_features; ++i)
      if (strcmp(s->features[i].name, f->valuestring) == 0) found = i;
    if (found < 0)
      return avm_fail(ctx, AVM_ERR_FORMAT, "%s: %sfeature %s is not one of \"feature_outputs\"", side, where,
                      cJSON_IsString(f) ? f->valuestring : "(not a string)");
    k->feat[k->n_feat++] = found;
    cin += s->features[found].channels;
  }
  if (cin > AVM_GCN_MAX_CHANNELS)
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: %s%d input channels, more than %d", side, where, cin, AVM_GCN_MAX_CHANNELS);
  AvmStatus st = json_int(ctx, side, b, where, "hidden", 1, AVM_GCN_MAX_CHANNELS, &k->hidden);
  if (st == AVM_OK) st = json_int(ctx, side, b, where, "residual_units", 0, AVM_GCN_MAX_RESIDUAL, &k->residual);
  return st;
}

AvmStatus avm_gcn_parse_spec(AvmContext* ctx, const char* side, const cJSON* j, int crop, AvmGcnSpec* s) {
  memset(s, 0, sizeof *s);
  const cJSON* gcn = cJSON_GetObjectItemCaseSensitive(j, "gcn");
  int version = 0;
  AvmStatus st = json_int(ctx, side, j, "", "format_version", 0, 1 << 20, &version);
  if (st == AVM_OK && version != 1)
    st = avm_fail(ctx, AVM_ERR_FORMAT, "%s: \"format_version\" %d of avm-unetgcn, this avm reads version 1", side,
                  version);
  if (st == AVM_OK) st = json_is(ctx, side, j, "architecture", "unet-gcn");
  if (st == AVM_OK) st = json_is(ctx, side, j, "adjacency", "template_quad_edges");
  if (st == AVM_OK) st = parse_features(ctx, side, cJSON_GetObjectItemCaseSensitive(j, "feature_outputs"), crop, s);
  if (st == AVM_OK && !cJSON_IsObject(gcn)) st = avm_fail(ctx, AVM_ERR_FORMAT, "%s: \"gcn\" missing", side);
  if (st == AVM_OK) st = json_is(ctx, side, gcn, "activation", "leaky_relu");
  const cJSON* slope = gcn ? cJSON_GetObjectItemCaseSensitive(gcn, "negative_slope") : NULL;
  const cJSON* scale = gcn ? cJSON_GetObjectItemCaseSensitive(gcn, "disp_scale") : NULL;
  const cJSON* blocks = gcn ? cJSON_GetObjectItemCaseSensitive(gcn, "blocks") : NULL;
  if (st == AVM_OK && (!cJSON_IsNumber(slope) || !(slope->valuedouble >= 0 && slope->valuedouble <= 1)))
    st = avm_fail(ctx, AVM_ERR_FORMAT, "%s: gcn \"negative_slope\" missing or not a number in [0, 1]", side);
  if (st == AVM_OK && (!cJSON_IsNumber(scale) || !(scale->valuedouble > 0 && scale->valuedouble <= 100)))
    st = avm_fail(ctx, AVM_ERR_FORMAT, "%s: gcn \"disp_scale\" missing or not a number in (0, 100]", side);
  if (st == AVM_OK && (!cJSON_IsArray(blocks) || cJSON_GetArraySize(blocks) < 1 ||
                       cJSON_GetArraySize(blocks) > AVM_GCN_MAX_BLOCKS))
    st = avm_fail(ctx, AVM_ERR_FORMAT, "%s: gcn \"blocks\" is not an array of 1..%d blocks", side, AVM_GCN_MAX_BLOCKS);
  if (st != AVM_OK) return st;
  s->slope = (float)slope->valuedouble;
  s->disp_scale = (float)scale->valuedouble;
  for (const cJSON* b = blocks->child; b && st == AVM_OK; b = b->next) st = parse_block(ctx, side, b, s->n_blocks++, s);
  return st;
}

/* ------------------------------------------------------------------------------- construction */

void avm_gcn_destroy(AvmGcn* g) {
  if (!g) return;
  for (int b = 0; b < AVM_GCN_MAX_BLOCKS; ++b) {
    GcnBlock* k = &g->blocks[b];
    free(k->in.w), free(k->in.b), free(k->out.w), free(k->out.b);
    for (int r = 0; r < 2 * AVM_GCN_MAX_RESIDUAL; ++r) free(k->res[r].w), free(k->res[r].b);
  }
  free(g->nbr_start), free(g->nbr), free(g->inv_deg);
  free(g->arena);
  free(g);
}

static int cmp_i32(const void* a, const void* b) {
  int32_t x = *(const int32_t*)a, y = *(const int32_t*)b;
  return (x > y) - (x < y);
}

/* Unique undirected quad edges -> CSR neighbour lists (sorted) and 1 / degree. */
static AvmStatus build_adjacency(AvmContext* ctx, AvmGcn* g, const AvmQuadMesh* templ) {
  size_t n = g->n, nq = avm_quadmesh_quad_count(templ);
  const int32_t* q = avm_quadmesh_quads(templ);
  int32_t* cnt = calloc(n + 1, sizeof *cnt);
  g->nbr_start = calloc(n + 1, sizeof *g->nbr_start);
  g->nbr = malloc((8 * nq + 1) * sizeof *g->nbr);
  g->inv_deg = malloc((n ? n : 1) * sizeof *g->inv_deg);
  if (!cnt || !g->nbr_start || !g->nbr || !g->inv_deg) {
    free(cnt);
    return avm_fail(ctx, AVM_ERR_NO_MEMORY, "infer: out of memory");
  }
  for (size_t i = 0; i < 4 * nq; ++i) cnt[q[i] + 1] += 2; /* each corner: two edges in its quad */
  for (size_t i = 0; i < n; ++i) cnt[i + 1] += cnt[i];
  int32_t* fill = g->nbr_start; /* reused as the fill cursor, then rebuilt deduplicated */
  memcpy(fill, cnt, (n + 1) * sizeof *fill);
  for (size_t f = 0; f < nq; ++f)
    for (int c = 0; c < 4; ++c) {
      int32_t a = q[4 * f + c], b = q[4 * f + (c + 1) % 4];
      g->nbr[fill[a]++] = b;
      g->nbr[fill[b]++] = a;
    }
  size_t w = 0;
  for (size_t i = 0; i < n; ++i) {
    int32_t* row = g->nbr + cnt[i];
    size_t len = (size_t)(cnt[i + 1] - cnt[i]), start = w;
    qsort(row, len, sizeof *row, cmp_i32);
    for (size_t k = 0; k < len; ++k)
      if (row[k] != (int32_t)i && (k == 0 || row[k] != row[k - 1])) g->nbr[w++] = row[k];
    g->nbr_start[i] = (int32_t)start;
    if (w == start) {
      free(cnt);
      return avm_fail(ctx, AVM_ERR_FORMAT, "template node %zu is in no quad: UNet-GCN needs every node to have a "
                      "neighbour", i);
    }
    g->inv_deg[i] = 1.0f / (float)(w - start);
  }
  g->nbr_start[n] = (int32_t)w;
  free(cnt);
  return AVM_OK;
}

static AvmStatus load_conv(AvmContext* ctx, const AvmSafetensors* st, const char* prefix, int cin, int cout, GcnConv* c,
                           int* used) {
  char name[96];
  const float *w0, *w1, *b;
  int64_t wd[2] = {cin, cout}, bd[1] = {cout};
  AvmStatus s;
  snprintf(name, sizeof name, "%s.w0", prefix);
  if ((s = avm_st_get(ctx, st, name, 2, wd, &w0)) != AVM_OK) return s;
  snprintf(name, sizeof name, "%s.w1", prefix);
  if ((s = avm_st_get(ctx, st, name, 2, wd, &w1)) != AVM_OK) return s;
  snprintf(name, sizeof name, "%s.b", prefix);
  if ((s = avm_st_get(ctx, st, name, 1, bd, &b)) != AVM_OK) return s;
  c->cin = cin;
  c->cout = cout;
  c->w = malloc(2 * (size_t)cin * cout * sizeof(float));
  c->b = malloc((size_t)cout * sizeof(float));
  if (!c->w || !c->b) return avm_fail(ctx, AVM_ERR_NO_MEMORY, "infer: out of memory");
  memcpy(c->w, w0, (size_t)cin * cout * sizeof(float));
  memcpy(c->w + (size_t)cin * cout, w1, (size_t)cin * cout * sizeof(float));
  memcpy(c->b, b, (size_t)cout * sizeof(float));
  *used += 3;
  return AVM_OK;
}

static AvmStatus load_weights(AvmContext* ctx, AvmGcn* g, const char* path) {
  AvmSafetensors* st = NULL;
  AvmStatus s = avm_st_read(ctx, path, (size_t)1 << 30, &st);
  int used = 0;
  for (int b = 0; s == AVM_OK && b < g->spec.n_blocks; ++b) {
    const AvmGcnBlockSpec* k = &g->spec.blocks[b];
    GcnBlock* blk = &g->blocks[b];
    char p[64];
    blk->cin = 3;
    for (int f = 0; f < k->n_feat; ++f) blk->cin += g->spec.features[k->feat[f]].channels;
    snprintf(p, sizeof p, "block%d.in", b);
    s = load_conv(ctx, st, p, blk->cin, k->hidden, &blk->in, &used);
    for (int r = 0; s == AVM_OK && r < 2 * k->residual; ++r) {
      snprintf(p, sizeof p, "block%d.res%d.%c", b, r / 2, r % 2 ? 'b' : 'a');
      s = load_conv(ctx, st, p, k->hidden, k->hidden, &blk->res[r], &used);
    }
    snprintf(p, sizeof p, "block%d.out", b);
    if (s == AVM_OK) s = load_conv(ctx, st, p, k->hidden, 3, &blk->out, &used);
  }
  if (s == AVM_OK && (size_t)used != avm_st_count(st)) { /* name the first tensor the model does not use */
    const char* extra = NULL;
    for (size_t i = 0; i < avm_st_count(st) && !extra; ++i) {
      const char* nm = avm_st_name(st, i);
      int b = -1, r = -1, len = 0;
      char part[16] = "";
      if (sscanf(nm, "block%d.%15[a-z]%n", &b, part, &len) < 2 || b < 0 || b >= g->spec.n_blocks) extra = nm;
      else if (strcmp(part, "res") == 0 && (sscanf(nm + len, "%d", &r) != 1 || r >= g->spec.blocks[b].residual))
        extra = nm;
    }
    s = avm_fail(ctx, AVM_ERR_FORMAT, "%s: %zu tensors, the model's sidecar describes %d: tensor \"%s\" is not part "
                 "of it", path, avm_st_count(st), used, extra ? extra : "?");
  }
  avm_st_destroy(st);
  return s;
}

static size_t up16(size_t n) { return (n + 15) / 16 * 16; } /* floats, to 64 bytes */

static AvmStatus alloc_arena(AvmContext* ctx, AvmGcn* g, int cin_max, int hid_max) {
  size_t xr = g->n * 2 * (size_t)(cin_max > hid_max ? cin_max : hid_max), off[AVM_GCN_MAX_FEATURES], total = 0;
  for (int f = 0; f < g->spec.n_features; ++f) {
    size_t sz = (size_t)g->spec.features[f].size;
    off[f] = total;
    total += up16(sz * sz * sz * (size_t)g->spec.features[f].channels);
  }
  size_t ox = total, oh = ox + up16(xr), oo = oh + up16(g->n * 2 * (size_t)hid_max);
  total = oo + up16(g->n * 3);
  const size_t huge = (size_t)2 << 20;
  size_t bytes = (total * sizeof(float) + huge - 1) / huge * huge;
  void* p = NULL;
  if (posix_memalign(&p, huge, bytes) != 0) return avm_fail(ctx, AVM_ERR_NO_MEMORY, "infer: out of memory");
#ifdef MADV_HUGEPAGE
  (void)madvise(p, bytes, MADV_HUGEPAGE); /* a hint; without it the arena is ordinary pages */
#endif
  g->arena = p;
  for (int f = 0; f < g->spec.n_features; ++f) g->maps[f] = g->arena + off[f];
  g->x = g->r = g->arena + ox;
  g->h = g->arena + oh;
  g->o = g->arena + oo;
  return AVM_OK;
}

AvmStatus avm_gcn_create(AvmContext* ctx, const AvmGcnSpec* spec, const char* weights_path, const AvmQuadMesh* templ,
                         AvmGcn** out) {
  *out = NULL;
  AvmGcn* g = calloc(1, sizeof *g);
  if (!g) return avm_fail(ctx, AVM_ERR_NO_MEMORY, "infer: out of memory");
  g->spec = *spec;
  g->n = avm_quadmesh_point_count(templ);
  AvmStatus s = load_weights(ctx, g, weights_path);
  if (s == AVM_OK) s = build_adjacency(ctx, g, templ);
  int cin_max = 3, hid_max = 3;
  for (int b = 0; b < spec->n_blocks; ++b) {
    cin_max = g->blocks[b].cin > cin_max ? g->blocks[b].cin : cin_max;
    hid_max = spec->blocks[b].hidden > hid_max ? spec->blocks[b].hidden : hid_max;
  }
  if (s == AVM_OK) s = alloc_arena(ctx, g, cin_max, hid_max);
  if (s != AVM_OK) {
    avm_gcn_destroy(g);
    return s;
  }
  *out = g;
  return AVM_OK;
}

/* ------------------------------------------------------------------------------------- kernels */

/* [C][S^3] -> [S^3][C]. */
static void to_channels_last(const float* src, int c, int s, float* dst) {
  size_t s3 = (size_t)s * s * s;
  for (int ch = 0; ch < c; ++ch) {
    const float* p = src + (size_t)ch * s3;
    for (size_t v = 0; v < s3; ++v) dst[v * c + ch] = p[v];
  }
}

/* Source index of normalised coordinate x on an s-voxel axis, align_corners=True, border clamp
 * (as torch grid_sample, in float). */
static inline float grid_index(float x, int s) {
  float i = ((x + 1.0f) / 2.0f) * (float)(s - 1);
  return fminf((float)(s - 1), fmaxf(i, 0.0f));
}

/* Trilinear sample of the channel-last map (c channels, s^3) at the n nodes u into the first c
 * columns of dst rows (stride ld); weights and summation order as torch's 3D grid sampler. */
AVM_GCN_CLONES static void sample_rows(const float* map, int c, int s, const float* u, size_t n, float* dst, size_t ld) {
  for (size_t i = 0; i < n; ++i) {
    float gx = grid_index(u[3 * i], s), gy = grid_index(u[3 * i + 1], s), gz = grid_index(u[3 * i + 2], s);
    float fx = floorf(gx), fy = floorf(gy), fz = floorf(gz);
    int x0 = (int)fx, y0 = (int)fy, z0 = (int)fz;
    int x1 = x0 + 1 < s ? x0 + 1 : s - 1, y1 = y0 + 1 < s ? y0 + 1 : s - 1, z1 = z0 + 1 < s ? z0 + 1 : s - 1;
    float ex = fx + 1.0f - gx, ey = fy + 1.0f - gy, ez = fz + 1.0f - gz; /* weights of the low corners */
    float wx = gx - fx, wy = gy - fy, wz = gz - fz;
    const float w[8] = {ex * ey * ez, wx * ey * ez, ex * wy * ez, wx * wy * ez,
                        ex * ey * wz, wx * ey * wz, ex * wy * wz, wx * wy * wz};
    const int xs[2] = {x0, x1}, ys[2] = {y0, y1}, zs[2] = {z0, z1};
    const float* p[8];
    for (int k = 0; k < 8; ++k) p[k] = map + (((size_t)zs[k >> 2] * s + ys[(k >> 1) & 1]) * s + xs[k & 1]) * c;
    float* d = dst + i * ld;
    for (int ch = 0; ch < c; ++ch)
      d[ch] = p[0][ch] * w[0] + p[1][ch] * w[1] + p[2][ch] * w[2] + p[3][ch] * w[3] + p[4][ch] * w[4] +
              p[5][ch] * w[5] + p[6][ch] * w[6] + p[7][ch] * w[7];
  }
}

/* Columns [c, 2c) of each row of x (stride ld) = the mean of columns [0, c) over its neighbours. */
AVM_GCN_CLONES static void neighbour_mean(const AvmGcn* g, float* x, size_t ld, int c) {
  for (size_t i = 0; i < g->n; ++i) {
    float* m = x + i * ld + c;
    for (int ch = 0; ch < c; ++ch) m[ch] = 0.0f;
    for (int32_t e = g->nbr_start[i]; e < g->nbr_start[i + 1]; ++e) {
      const float* xj = x + (size_t)g->nbr[e] * ld;
      for (int ch = 0; ch < c; ++ch) m[ch] += xj[ch];
    }
    for (int ch = 0; ch < c; ++ch) m[ch] *= g->inv_deg[i];
  }
}

enum { GEMM_PLAIN, GEMM_LRELU, GEMM_ADD_LRELU };

/* Rows [i0, i1): y_i = act(b + x_i W) (GEMM_ADD_LRELU: act(y_i + b + x_i W)), W k x m row-major.
 * m is a compile-time constant in the specialised callers, so the accumulators stay in registers. */
AVM_GCN_INLINE void gemm_rows(size_t i0, size_t i1, const float* x, size_t ldx, int k, const float* w, const int m,
                              const float* b, float* y, size_t ldy, int mode, float slope) {
  float acc[2][AVM_GCN_MAX_CHANNELS];
  size_t i = i0;
  for (; i + 2 <= i1; i += 2) { /* two rows share every weight load */
    const float *xa = x + i * ldx, *xb = xa + ldx;
    for (int j = 0; j < m; ++j) acc[0][j] = acc[1][j] = b[j];
    for (int q = 0; q < k; ++q) {
      const float va = xa[q], vb = xb[q], *wq = w + (size_t)q * m;
      for (int j = 0; j < m; ++j) {
        acc[0][j] += va * wq[j];
        acc[1][j] += vb * wq[j];
      }
    }
    for (int r = 0; r < 2; ++r) {
      float* yr = y + (i + r) * ldy;
      for (int j = 0; j < m; ++j) {
        float v = mode == GEMM_ADD_LRELU ? yr[j] + acc[r][j] : acc[r][j];
        yr[j] = mode == GEMM_PLAIN ? v : (v < 0.0f ? v * slope : v);
      }
    }
  }
  for (; i < i1; ++i) {
    const float* xa = x + i * ldx;
    for (int j = 0; j < m; ++j) acc[0][j] = b[j];
    for (int q = 0; q < k; ++q)
      for (int j = 0; j < m; ++j) acc[0][j] += xa[q] * w[(size_t)q * m + j];
    float* yr = y + i * ldy;
    for (int j = 0; j < m; ++j) {
      float v = mode == GEMM_ADD_LRELU ? yr[j] + acc[0][j] : acc[0][j];
      yr[j] = mode == GEMM_PLAIN ? v : (v < 0.0f ? v * slope : v);
    }
  }
}

AVM_GCN_CLONES static void gemm(size_t n, const float* x, size_t ldx, int k, const float* w, int m, const float* b,
                                float* y, size_t ldy, int mode, float slope) {
  switch (m) {
    case 3: gemm_rows(0, n, x, ldx, k, w, 3, b, y, ldy, mode, slope); break;
    case 8: gemm_rows(0, n, x, ldx, k, w, 8, b, y, ldy, mode, slope); break;
    case 16: gemm_rows(0, n, x, ldx, k, w, 16, b, y, ldy, mode, slope); break;
    case 32: gemm_rows(0, n, x, ldx, k, w, 32, b, y, ldy, mode, slope); break;
    case 64: gemm_rows(0, n, x, ldx, k, w, 64, b, y, ldy, mode, slope); break;
    case 128: gemm_rows(0, n, x, ldx, k, w, 128, b, y, ldy, mode, slope); break;
    default: gemm_rows(0, n, x, ldx, k, w, m, b, y, ldy, mode, slope); break;
  }
}

/* y = act(G(x)) for x rows of stride 2 cin (the right half is overwritten by the neighbour mean). */
static void graph_conv(const AvmGcn* g, float* x, const GcnConv* c, float* y, size_t ldy, int mode) {
  size_t ld = 2 * (size_t)c->cin;
  neighbour_mean(g, x, ld, c->cin);
  gemm(g->n, x, ld, 2 * c->cin, c->w, c->cout, c->b, y, ldy, mode, g->spec.slope);
}

static void run_block(AvmGcn* g, int b, float* u) {
  const AvmGcnBlockSpec* k = &g->spec.blocks[b];
  const GcnBlock* blk = &g->blocks[b];
  size_t ldx = 2 * (size_t)blk->cin, ldh = 2 * (size_t)k->hidden;
  for (size_t i = 0; i < g->n; ++i) memcpy(g->x + i * ldx, u + 3 * i, 3 * sizeof(float));
  int col = 3;
  for (int f = 0; f < k->n_feat; ++f) {
    const AvmGcnFeature* ft = &g->spec.features[k->feat[f]];
    sample_rows(g->maps[k->feat[f]], ft->channels, ft->size, u, g->n, g->x + col, ldx);
    col += ft->channels;
  }
  graph_conv(g, g->x, &blk->in, g->h, ldh, GEMM_LRELU);
  for (int r = 0; r < k->residual; ++r) {
    graph_conv(g, g->h, &blk->res[2 * r], g->r, ldh, GEMM_LRELU);
    graph_conv(g, g->r, &blk->res[2 * r + 1], g->h, ldh, GEMM_ADD_LRELU);
  }
  graph_conv(g, g->h, &blk->out, g->o, 3, GEMM_PLAIN);
  for (size_t i = 0; i < 3 * g->n; ++i) u[i] += g->spec.disp_scale * g->o[i];
}

AvmStatus avm_gcn_run(AvmContext* ctx, AvmGcn* g, const float* const* fmaps, const float* u0, float* u,
                      float* const* u_blocks) {
  if (!g || !fmaps || !u0 || !u) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "infer: NULL argument");
  for (int f = 0; f < g->spec.n_features; ++f)
    to_channels_last(fmaps[f], g->spec.features[f].channels, g->spec.features[f].size, g->maps[f]);
  memcpy(u, u0, 3 * g->n * sizeof(float));
  for (int b = 0; b < g->spec.n_blocks; ++b) {
    run_block(g, b, u);
    if (u_blocks && u_blocks[b]) memcpy(u_blocks[b], u, 3 * g->n * sizeof(float));
  }
  for (size_t i = 0; i < 3 * g->n; ++i)
    if (!isfinite(u[i])) return avm_fail(ctx, AVM_ERR_NUMERIC, "infer: UNet-GCN gave non-finite node positions");
  return AVM_OK;
}
