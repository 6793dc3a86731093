/* UNet-GCN's graph part in C: sidecar spec, safetensors weights, quad-edge adjacency, and the
 * driver of the feature sampling and graph convolutions (definitions in avm_gcn.h; the numeric
 * kernels and their SIMD paths in avm_gcn_kernels.c). Activations are row-major
 * [node][channel] float32. A graph convolution x W0 + mean_j(x_j) W1 + b is computed as one
 * product Y = x [W0 | W1] (N x 2 Cout, register-blocked kernels) and an epilogue per node
 * y_i = Y0_i + b + mean_j Y1_j (+ residual, activation): M(x) W1 = M(x W1), so the neighbour mean
 * runs over Cout columns, never Cin (as Resources/Training/avm_gcn.py does when Cout < Cin).
 * The template's neighbours are within a band (|i - j| <= 144 for the shipped one), so Y is made
 * in tiles of rows just ahead of the epilogue, into a small ring buffer that stays in cache.
 * Node ranges run in parallel on OpenCV's thread pool (avm_dnn_parallel_for), each task with its
 * own ring (recomputing the band's rows at its edges). */
#define _DEFAULT_SOURCE /* posix_memalign, madvise */
#include "avm_gcn.h"

#include <cjson/cJSON.h>
#include <sys/mman.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "avm_dnn_bridge.h"
#include "avm_gcn_kernels.h"
#include "avm_safetensors.h"

#define AVM_GCN_ROW_ALIGN 8 /* rows are padded to a multiple of every kernel's row block (8, 4) */
#define AVM_GCN_TILE 64     /* rows of Y made at a time (a multiple of AVM_GCN_ROW_ALIGN) */
#define AVM_GCN_MAX_TASKS 4 /* parallel tasks (each with a ring) */

typedef struct GcnConv {
  int cin, cout, ldw; /* ldw: 2 cout rounded up to 8 */
  float* w;           /* [cin][ldw]: row q is W0[q][:], W1[q][:], zeros */
  float* b; /* [cout] */
} GcnConv;

typedef struct GcnBlock {
  int cin; /* 3 + the block's feature channels */
  GcnConv in, out;
  GcnConv res[2 * AVM_GCN_MAX_RESIDUAL]; /* a, b per residual unit */
} GcnBlock;

struct AvmGcn {
  AvmGcnSpec spec;
  size_t n, np; /* nodes, rows padded to AVM_GCN_ROW_ALIGN (pad rows: finite values, results unused) */
  int32_t *nbr_start, *nbr; /* CSR adjacency: neighbours of i are nbr[nbr_start[i] .. nbr_start[i + 1]) */
  float* inv_deg;
  size_t band;              /* max |i - j| over the edges */
  size_t ring_rows, ring_ld; /* rows of a ring (a power of two >= 2 band + 2 tile), floats per row */
  GcnBlock blocks[AVM_GCN_MAX_BLOCKS];
  /* All scratch in one arena, zeroed (and so faulted in) when the model is made. */
  float* arena;
  float* maps[AVM_GCN_MAX_FEATURES]; /* channel-last copies [S][S][S][C] */
  float *x, *h, *r; /* np x cin_max, np x hidden_max twice */
  float* ring[AVM_GCN_MAX_TASKS]; /* ring_rows x ring_ld each: the rows of Y = x [W0 | W1] in use */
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
      if (row[k] != (int32_t)i && (k == 0 || row[k] != row[k - 1])) {
        size_t d = (size_t)(row[k] > (int32_t)i ? row[k] - (int32_t)i : (int32_t)i - row[k]);
        if (d > g->band) g->band = d;
        g->nbr[w++] = row[k];
      }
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
  c->ldw = (2 * cout + 7) / 8 * 8;
  c->w = calloc((size_t)cin * c->ldw, sizeof(float));
  c->b = malloc((size_t)cout * sizeof(float));
  if (!c->w || !c->b) return avm_fail(ctx, AVM_ERR_NO_MEMORY, "infer: out of memory");
  for (int q = 0; q < cin; ++q) {
    memcpy(c->w + (size_t)q * c->ldw, w0 + (size_t)q * cout, (size_t)cout * sizeof(float));
    memcpy(c->w + (size_t)q * c->ldw + cout, w1 + (size_t)q * cout, (size_t)cout * sizeof(float));
  }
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
  size_t off[AVM_GCN_MAX_FEATURES], total = 0;
  for (int f = 0; f < g->spec.n_features; ++f) {
    size_t sz = (size_t)g->spec.features[f].size;
    off[f] = total;
    total += up16(sz * sz * sz * (size_t)g->spec.features[f].channels);
  }
  size_t ox = total, oh = ox + up16(g->np * (size_t)cin_max), orr = oh + up16(g->np * (size_t)hid_max);
  size_t oring = orr + up16(g->np * (size_t)hid_max);
  g->ring_rows = AVM_GCN_TILE;
  while (g->ring_rows < 2 * g->band + 2 * AVM_GCN_TILE) g->ring_rows *= 2;
  g->ring_ld = up16(2 * (size_t)hid_max); /* >= every conv's ldw */
  total = oring + AVM_GCN_MAX_TASKS * g->ring_rows * g->ring_ld;
  const size_t huge = (size_t)2 << 20;
  size_t bytes = (total * sizeof(float) + huge - 1) / huge * huge;
  void* p = NULL;
  if (posix_memalign(&p, huge, bytes) != 0) return avm_fail(ctx, AVM_ERR_NO_MEMORY, "infer: out of memory");
#ifdef MADV_HUGEPAGE
  (void)madvise(p, bytes, MADV_HUGEPAGE); /* a hint; without it the arena is ordinary pages */
#endif
  memset(p, 0, bytes); /* the pad rows must be finite; faults the pages in now, not in the first run */
  g->arena = p;
  for (int f = 0; f < g->spec.n_features; ++f) g->maps[f] = g->arena + off[f];
  g->x = g->arena + ox;
  for (int t = 0; t < AVM_GCN_MAX_TASKS; ++t) g->ring[t] = g->arena + oring + (size_t)t * g->ring_rows * g->ring_ld;
  g->h = g->arena + oh;
  g->r = g->arena + orr;
  return AVM_OK;
}

AvmStatus avm_gcn_create(AvmContext* ctx, const AvmGcnSpec* spec, const char* weights_path, const AvmQuadMesh* templ,
                         AvmGcn** out) {
  *out = NULL;
  AvmGcn* g = calloc(1, sizeof *g);
  if (!g) return avm_fail(ctx, AVM_ERR_NO_MEMORY, "infer: out of memory");
  g->spec = *spec;
  g->n = avm_quadmesh_point_count(templ);
  g->np = (g->n + AVM_GCN_ROW_ALIGN - 1) / AVM_GCN_ROW_ALIGN * AVM_GCN_ROW_ALIGN;
  AvmStatus s = load_weights(ctx, g, weights_path);
  if (s == AVM_OK) s = build_adjacency(ctx, g, templ);
  int cin_max = 3, hid_max = 3;
  for (int b = 0; b < spec->n_blocks; ++b) {
    cin_max = g->blocks[b].cin > cin_max ? g->blocks[b].cin : cin_max;
    hid_max = spec->blocks[b].hidden > hid_max ? spec->blocks[b].hidden : hid_max;
  }
  if (s == AVM_OK && g->band > ((size_t)1 << 24))
    s = avm_fail(ctx, AVM_ERR_FORMAT, "template: neighbours %zu nodes apart, more than UNet-GCN's graph part allows",
                 g->band);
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

/* ------------------------------------------------------------------------- parallel node ranges */

enum { STEP_SAMPLE, STEP_CONV };

typedef struct GcnStep {
  AvmGcn* g;
  int kind;
  size_t chunk; /* nodes per task (STEP_CONV: a multiple of AVM_GCN_TILE) */
  /* STEP_SAMPLE */
  const float* u;
  int block;
  AvmGcnPath path; /* the kernels' SIMD path */
  /* STEP_CONV: out = act(x [W0 | W1] -> epilogue) */
  const float* x;
  const GcnConv* c;
  float* out;
  size_t ldo;
  int mode;
  float scale;
} GcnStep;

static void sample_nodes(const GcnStep* s, size_t i0, size_t i1) {
  AvmGcn* g = s->g;
  const AvmGcnBlockSpec* k = &g->spec.blocks[s->block];
  size_t ldx = (size_t)g->blocks[s->block].cin;
  for (size_t i = i0; i < i1; ++i) memcpy(g->x + i * ldx, s->u + 3 * i, 3 * sizeof(float));
  int col = 3;
  for (int f = 0; f < k->n_feat; ++f) {
    const AvmGcnFeature* ft = &g->spec.features[k->feat[f]];
    avm_gcn_sample_rows(s->path, g->maps[k->feat[f]], ft->channels, ft->size, s->u, i0, i1, g->x + col, ldx);
    col += ft->channels;
  }
}

/* Epilogue of nodes [e0, e1) (e0 a multiple of the tile), Y's rows made tile by tile just ahead
 * (band rows beyond the tile) into ring. The ring holds rows [next - ring_rows, next); the oldest
 * row an epilogue tile needs is its first row - band, the newest its last + band. */
static void conv_nodes(const GcnStep* s, size_t e0, size_t e1, float* ring) {
  const AvmGcn* g = s->g;
  const GcnConv* c = s->c;
  const size_t tile = AVM_GCN_TILE, ldx = (size_t)c->cin, mask = g->ring_rows - 1;
  size_t next = e0 > g->band ? (e0 - g->band) / tile * tile : 0;
  const AvmGcnGraph graph = {g->nbr_start, g->nbr, g->inv_deg};
  for (size_t i = e0; i < e1; i += tile) {
    size_t ie = i + tile < e1 ? i + tile : e1, need = ie + g->band < g->np ? ie + g->band : g->np;
    for (; next < need; next += tile) {
      size_t te = next + tile < g->np ? next + tile : g->np; /* np and tile: multiples of every row block */
      avm_gcn_gemm(s->path, 0, te - next, s->x + next * ldx, ldx, c->cin, c->w, c->ldw,
                   ring + (next & mask) * g->ring_ld, g->ring_ld);
    }
    avm_gcn_epilogue(s->path, &graph, i, ie, ring, mask, g->ring_ld, c->cout, c->b, s->out, s->ldo, s->mode,
                     g->spec.slope, s->scale);
  }
}

static void step_tasks(void* arg, int t0, int t1) {
  const GcnStep* s = (const GcnStep*)arg;
  for (int t = t0; t < t1; ++t) {
    size_t i0 = (size_t)t * s->chunk, i1 = i0 + s->chunk < s->g->n ? i0 + s->chunk : s->g->n;
    if (i0 >= i1) continue;
    if (s->kind == STEP_SAMPLE) sample_nodes(s, i0, i1);
    else conv_nodes(s, i0, i1, s->g->ring[t]);
  }
}

/* Runs step over the nodes in up to AVM_GCN_MAX_TASKS tasks (one per thread of OpenCV's pool). */
static void run_step(GcnStep* s, size_t align) {
  int threads = avm_dnn_threads();
  size_t tasks = threads > 1 ? (size_t)threads : 1, n = s->g->n;
  if (tasks > AVM_GCN_MAX_TASKS) tasks = AVM_GCN_MAX_TASKS;
  size_t chunk = (n + tasks - 1) / tasks;
  s->chunk = (chunk + align - 1) / align * align;
  int nt = (int)((n + s->chunk - 1) / s->chunk);
  if (nt <= 1) step_tasks(s, 0, 1);
  else avm_dnn_parallel_for(nt, step_tasks, s);
}

/* out = act(G(x)) for x rows of stride cin (np rows). */
static void graph_conv(AvmGcn* g, AvmGcnPath path, const float* x, const GcnConv* c, float* out, size_t ldo, int mode,
                       float scale) {
  GcnStep s = {0};
  s.g = g;
  s.kind = STEP_CONV;
  s.path = path;
  s.x = x;
  s.c = c;
  s.out = out;
  s.ldo = ldo;
  s.mode = mode;
  s.scale = scale;
  run_step(&s, AVM_GCN_TILE);
}

static void run_block(AvmGcn* g, AvmGcnPath path, int b, float* u) {
  const AvmGcnBlockSpec* k = &g->spec.blocks[b];
  const GcnBlock* blk = &g->blocks[b];
  size_t ldh = (size_t)k->hidden;
  GcnStep s = {0};
  s.g = g;
  s.kind = STEP_SAMPLE;
  s.u = u;
  s.block = b;
  s.path = path;
  run_step(&s, 1);
  graph_conv(g, path, g->x, &blk->in, g->h, ldh, AVM_GCN_EPI_LRELU, 0.0f);
  for (int r = 0; r < k->residual; ++r) {
    graph_conv(g, path, g->h, &blk->res[2 * r], g->r, ldh, AVM_GCN_EPI_LRELU, 0.0f);
    graph_conv(g, path, g->r, &blk->res[2 * r + 1], g->h, ldh, AVM_GCN_EPI_ADD_LRELU, 0.0f);
  }
  graph_conv(g, path, g->h, &blk->out, u, 3, AVM_GCN_EPI_DISP, g->spec.disp_scale);
}

AvmStatus avm_gcn_run(AvmContext* ctx, AvmGcn* g, const float* const* fmaps, const float* u0, float* u,
                      float* const* u_blocks) {
  if (!g || !fmaps || !u0 || !u) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "infer: NULL argument");
  for (int f = 0; f < g->spec.n_features; ++f)
    to_channels_last(fmaps[f], g->spec.features[f].channels, g->spec.features[f].size, g->maps[f]);
  memcpy(u, u0, 3 * g->n * sizeof(float));
  const AvmGcnPath path = avm_gcn_best_path();
  for (int b = 0; b < g->spec.n_blocks; ++b) {
    run_block(g, path, b, u);
    if (u_blocks && u_blocks[b]) memcpy(u_blocks[b], u, 3 * g->n * sizeof(float));
  }
  for (size_t i = 0; i < 3 * g->n; ++i)
    if (!isfinite(u[i])) return avm_fail(ctx, AVM_ERR_NUMERIC, "infer: UNet-GCN gave non-finite node positions");
  return AVM_OK;
}
