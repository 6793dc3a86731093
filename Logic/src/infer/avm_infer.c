/* Network inference around OpenCV dnn: model loading and checks, localisation, crop, node
 * sampling and the mapping back to LPS (conventions in avm_infer.h). UNet-GCN's graph part is
 * avm_gcn.c. */
#define _POSIX_C_SOURCE 200809L /* clock_gettime */
#include "avm/avm_infer.h"

#include <cjson/cJSON.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "avm_dnn_bridge.h"
#include "avm_gcn.h"
#include "avm_infer_domain_internal.h"
#include "avm_infer_frame.h"
#include "avm_internal.h"
#include "avm_localise.h"
#include "avm_resample.h"

enum { ARCH_UNETDISP, ARCH_UNETGCN };

struct AvmInferModel {
  int arch;
  AvmDnnNet* unet; /* UNet-Disp, or UNet-GCN's CNN */
  AvmLocaliser* loc; /* NULL when the sidecar names no localiser */
  int32_t crop;
  double spacing, hu_min, hu_max, hu_outside;
  size_t n_nodes;
  float* nodes;  /* N x 3 crop-normalised initial template */
  float* field;  /* 3 x S^3 scratch */
  float* crop_buf;
  AvmQuadMesh* templ;
  /* UNet-GCN only */
  AvmGcnSpec spec;
  AvmGcn* gcn;
  const char* feat_names[AVM_GCN_MAX_FEATURES];
  float* feat[AVM_GCN_MAX_FEATURES]; /* the CNN's feature maps */
  size_t feat_count[AVM_GCN_MAX_FEATURES];
  float* u; /* N x 3 nodes after the last block */
  double last_cnn_s, last_rest_s; /* avm_infer_last_step_times */
  AvmDomainRanges domain_ranges;   /* the sidecar's training data (avm_infer_domain.c) */
  AvmInferDomain domain;           /* the last run's CT against it */
  AvmInferModel* first;            /* a frame model's first pass (sidecar crop_frame), else NULL */
  int32_t frame_passes;            /* crop_frame "passes": the frame model's runs, each in its last frame */
  int32_t recentre_passes;         /* sidecar "recentre_passes": crops re-centred on the predicted valve */
  double last_centre[3], last_R[9], last_localised[3]; /* avm_infer_last_crop */
};

const AvmInferDomain* avm_infer_last_domain(const AvmInferModel* m) { return m ? &m->domain : NULL; }

AvmInferModel** avm_infer_first_pass_slot(AvmInferModel* m) { return m && m->first ? &m->first : NULL; }

AvmLocaliserFit avm_infer_localiser_fit(const AvmInferModel* m, const AvmVolume* ct, double* extent_mm, double* trained_mm) {
  if (m && m->first) return avm_infer_localiser_fit(m->first, ct, extent_mm, trained_mm);
  double lo[3], hi[3], extent = 0, trained = 0;
  if (ct) {
    avm_resample_cell_box(ct, lo, hi);
    for (int a = 0; a < 3; ++a) extent = fmax(extent, hi[a] - lo[a]);
  }
  if (m && m->domain_ranges.known)
    for (int a = 0; a < 3; ++a) trained = fmax(trained, m->domain_ranges.fov_max[a]);
  if (extent_mm) *extent_mm = extent;
  if (trained_mm) *trained_mm = trained;
  if (!m || !ct || !m->loc) return AVM_LOCALISER_FIT_UNKNOWN;
  if (avm_localiser_any_extent(m->loc)) return AVM_LOCALISER_FIT_ANY;
  if (!m->domain_ranges.known) return AVM_LOCALISER_FIT_UNKNOWN;
  return extent > trained * (1.0 + AVM_DOMAIN_RANGE_SLACK) ? AVM_LOCALISER_FIT_OUTSIDE : AVM_LOCALISER_FIT_INSIDE;
}

static double now_s(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

void avm_infer_model_destroy(AvmInferModel* m) {
  if (!m) return;
  avm_dnn_destroy(m->unet);
  avm_localiser_destroy(m->loc);
  free(m->nodes);
  free(m->field);
  free(m->crop_buf);
  avm_quadmesh_destroy(m->templ);
  avm_gcn_destroy(m->gcn);
  for (int f = 0; f < AVM_GCN_MAX_FEATURES; ++f) free(m->feat[f]);
  free(m->u);
  avm_infer_model_destroy(m->first);
  free(m);
}

int32_t avm_infer_crop_size(const AvmInferModel* m) { return m ? m->crop : 0; }
const char* avm_infer_architecture(const AvmInferModel* m) {
  return !m ? "" : (m->arch == ARCH_UNETGCN ? "unet-gcn" : "unet-disp");
}
double avm_infer_crop_spacing(const AvmInferModel* m) { return m ? m->spacing : 0.0; }


/* The network must map [1,1,n,n,n] to [1,c,m,m,m]. */
static AvmStatus check_net(AvmContext* ctx, AvmDnnNet* net, const char* path, int n, int c, int m) {
  int in[5] = {1, 1, n, n, n}, out[8], nd = 0;
  if (avm_dnn_output_shape(ctx, net, in, 5, out, &nd) != AVM_OK) return avm_context_status(ctx);
  if (nd != 5 || out[0] != 1 || out[1] != c || out[2] != m || out[3] != m || out[4] != m) {
    char got[128] = "";
    for (int i = 0; i < nd && i < 8; ++i) snprintf(got + strlen(got), sizeof got - strlen(got), "%s%d", i ? "," : "", out[i]);
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: the network maps [1,1,%d,%d,%d] to [%s], the model's sidecar needs "
                    "[1,%d,%d,%d,%d]", path, n, n, n, got, c, m, m, m);
  }
  return AVM_OK;
}

/* UNet-GCN's CNN must map [1,1,S,S,S] to the sidecar's feature maps [1,C,s,s,s] (named outputs). */
static AvmStatus check_feature_net(AvmContext* ctx, AvmInferModel* m, const char* path) {
  int in[5] = {1, 1, m->crop, m->crop, m->crop}, shapes[8 * AVM_GCN_MAX_FEATURES], nd[AVM_GCN_MAX_FEATURES];
  for (int f = 0; f < m->spec.n_features; ++f) m->feat_names[f] = m->spec.features[f].name;
  AvmStatus st = avm_dnn_named_output_shapes(ctx, m->unet, in, 5, m->feat_names, m->spec.n_features, shapes, nd);
  for (int f = 0; st == AVM_OK && f < m->spec.n_features; ++f) {
    const AvmGcnFeature* ft = &m->spec.features[f];
    const int* o = shapes + 8 * f;
    if (nd[f] != 5 || o[0] != 1 || o[1] != ft->channels || o[2] != ft->size || o[3] != ft->size || o[4] != ft->size) {
      char got[128] = "";
      for (int i = 0; i < nd[f] && i < 8; ++i) snprintf(got + strlen(got), sizeof got - strlen(got), "%s%d", i ? "," : "", o[i]);
      return avm_fail(ctx, AVM_ERR_FORMAT, "%s: output \"%s\" is [%s] for the input [1,1,%d,%d,%d], the model's sidecar "
                      "needs [1,%d,%d,%d,%d]", path, ft->name, got, m->crop, m->crop, m->crop, ft->channels, ft->size,
                      ft->size, ft->size);
    }
    m->feat_count[f] = (size_t)ft->channels * ft->size * ft->size * ft->size;
    if (!(m->feat[f] = malloc(m->feat_count[f] * sizeof(float))))
      return avm_fail(ctx, AVM_ERR_NO_MEMORY, "infer: out of memory");
  }
  return st;
}

/* The UNet-GCN parts of the sidecar j: spec, quad count, weights (after the common checks). */
static AvmStatus load_gcn_parts(AvmContext* ctx, AvmInferModel* m, const char* side, const char* dir, const cJSON* j,
                                const AvmQuadMesh* templ) {
  char path[4096];
  double quads = 0;
  AvmStatus st = avm_gcn_parse_spec(ctx, side, j, m->crop, &m->spec);
  if (st == AVM_OK) st = avm_sidecar_number(ctx, side, j, "quad_count", 1, 1e8, &quads);
  if (st == AVM_OK && (size_t)quads != avm_quadmesh_quad_count(templ))
    st = avm_fail(ctx, AVM_ERR_FORMAT, "%s: the model's graph has %zu quads but the template has %zu: model and "
                  "template do not match", side, (size_t)quads, avm_quadmesh_quad_count(templ));
  if (st == AVM_OK) st = avm_sidecar_file(ctx, side, dir, j, "gcn_weights", path, sizeof path);
  if (st == AVM_OK) st = avm_gcn_create(ctx, &m->spec, path, templ, &m->gcn);
  if (st == AVM_OK && !(m->u = malloc(3 * m->n_nodes * sizeof(float))))
    st = avm_fail(ctx, AVM_ERR_NO_MEMORY, "infer: out of memory");
  return st;
}

/* A frame model (sidecar "crop_frame": {"kind": "valve", "first_pass": FILE.onnx}): its first pass,
 * a plain model whose localiser and nodes give the crop's centre and frame. */
static AvmStatus model_load(AvmContext* ctx, const char* onnx_path, const AvmQuadMesh* templ, int is_first_pass,
                            AvmInferModel** out);

static AvmStatus load_first_pass(AvmContext* ctx, AvmInferModel* m, const char* side, const char* dir,
                                 const cJSON* frame, const AvmQuadMesh* templ, int is_first_pass) {
  if (is_first_pass) /* refused before loading further: a chain (or a loop) of frame models */
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: a first pass that is itself a frame model (\"crop_frame\")", side);
  char path[4096];
  const cJSON* kind = cJSON_GetObjectItemCaseSensitive(frame, "kind");
  if (!cJSON_IsObject(frame) || !cJSON_IsString(kind) || strcmp(kind->valuestring, "valve") != 0)
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: \"crop_frame\" is not an object with \"kind\": \"valve\"", side);
  if (m->arch != ARCH_UNETDISP)
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: \"crop_frame\" is for UNet-Disp models only", side);
  double R[9], c[3];
  AvmStatus st = avm_infer_frame_from_nodes(ctx, templ, avm_quadmesh_points(templ), c, R);
  if (st != AVM_OK) return st;
  double passes = 1;
  if (cJSON_GetObjectItemCaseSensitive(frame, "passes")) st = avm_sidecar_number(ctx, side, frame, "passes", 1, 4, &passes);
  if (st != AVM_OK) return st;
  m->frame_passes = (int32_t)passes;
  if (m->frame_passes != passes) return avm_fail(ctx, AVM_ERR_FORMAT, "%s: crop_frame \"passes\" is not a whole number", side);
  st = avm_sidecar_file(ctx, side, dir, frame, "first_pass", path, sizeof path);
  if (st == AVM_OK) st = model_load(ctx, path, templ, 1, &m->first);
  return st;
}

AvmStatus avm_infer_model_load(AvmContext* ctx, const char* onnx_path, const AvmQuadMesh* templ, AvmInferModel** out) {
  return model_load(ctx, onnx_path, templ, 0, out);
}

static AvmStatus model_load(AvmContext* ctx, const char* onnx_path, const AvmQuadMesh* templ, int is_first_pass,
                            AvmInferModel** out) {
  if (!onnx_path || !templ || !out) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "infer: NULL argument");
  *out = NULL;
  size_t len = strlen(onnx_path);
  if (len < 6 || strcmp(onnx_path + len - 5, ".onnx") != 0)
    return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "%s: a model is an .onnx file with a .json sidecar", onnx_path);
  char side[4096], dir[4096], path[4096];
  if (len + 1 > sizeof side) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "%s: path too long", onnx_path);
  snprintf(side, sizeof side, "%.*s.json", (int)(len - 5), onnx_path);
  snprintf(dir, sizeof dir, "%s", onnx_path);
  char* slash = strrchr(dir, '/');
  if (slash) slash[1] = '\0'; else dir[0] = '\0';

  char* text = NULL;
  size_t size = 0;
  AvmStatus st = avm_read_file(ctx, side, 1u << 20, &text, &size);
  if (st != AVM_OK) {
    char why[512];
    snprintf(why, sizeof why, "%s", avm_context_message(ctx));
    return avm_fail(ctx, st, "model sidecar missing or unreadable: %s", why);
  }
  cJSON* j = cJSON_ParseWithLength(text, size);
  free(text);
  if (!j) return avm_fail(ctx, AVM_ERR_FORMAT, "%s: not JSON", side);
  AvmInferModel* m = calloc(1, sizeof *m);
  double crop = 0, nodes = 0;
  const cJSON* fmt = cJSON_GetObjectItemCaseSensitive(j, "format");
  const cJSON* inten = cJSON_GetObjectItemCaseSensitive(j, "intensity");
  const cJSON* loc = cJSON_GetObjectItemCaseSensitive(j, "localiser");
  const cJSON* frame = cJSON_GetObjectItemCaseSensitive(j, "crop_frame");
  if (!m) st = avm_fail(ctx, AVM_ERR_NO_MEMORY, "infer: out of memory");
  else if (!cJSON_IsString(fmt) ||
           (strcmp(fmt->valuestring, "avm-unetdisp") != 0 && strcmp(fmt->valuestring, "avm-unetgcn") != 0))
    st = avm_fail(ctx, AVM_ERR_FORMAT, "%s: \"format\" is neither \"avm-unetdisp\" nor \"avm-unetgcn\"", side);
  else if (!cJSON_IsObject(inten)) st = avm_fail(ctx, AVM_ERR_FORMAT, "%s: \"intensity\" missing", side);
  if (st == AVM_OK) m->arch = strcmp(fmt->valuestring, "avm-unetgcn") == 0 ? ARCH_UNETGCN : ARCH_UNETDISP;
  if (st == AVM_OK) st = avm_sidecar_number(ctx, side, j, "crop_size", 8, 256, &crop);
  if (st == AVM_OK) st = avm_sidecar_number(ctx, side, j, "spacing_mm", 1e-3, 100, &m->spacing);
  if (st == AVM_OK) st = avm_sidecar_number(ctx, side, j, "node_count", 1, 1e8, &nodes);
  if (st == AVM_OK) st = avm_sidecar_number(ctx, side, inten, "hu_min", -1e5, 1e5, &m->hu_min);
  if (st == AVM_OK) st = avm_sidecar_number(ctx, side, inten, "hu_max", -1e5, 1e5, &m->hu_max);
  if (st == AVM_OK) st = avm_sidecar_number(ctx, side, inten, "hu_outside", -1e5, 1e5, &m->hu_outside);
  if (st == AVM_OK && !(m->hu_max > m->hu_min)) st = avm_fail(ctx, AVM_ERR_FORMAT, "%s: hu_max <= hu_min", side);
  if (st == AVM_OK) {
    m->crop = (int32_t)crop;
    m->n_nodes = (size_t)nodes;
    if (m->crop != crop || m->crop % 8 != 0)
      st = avm_fail(ctx, AVM_ERR_FORMAT, "%s: crop_size %g is not a multiple of 8", side, crop);
    else if (m->n_nodes != avm_quadmesh_point_count(templ))
      st = avm_fail(ctx, AVM_ERR_FORMAT, "%s: the model predicts %zu nodes but the template has %zu: model and "
                    "template do not match", side, m->n_nodes, avm_quadmesh_point_count(templ));
  }
  if (st == AVM_OK) st = avm_sidecar_file(ctx, side, dir, j, "nodes_file", path, sizeof path);
  if (st == AVM_OK) { /* N x 3 float32 little-endian */
    char* raw = NULL;
    size_t n = 0;
    st = avm_read_file(ctx, path, (size_t)1 << 30, &raw, &n);
    if (st == AVM_OK && n != m->n_nodes * 3 * sizeof(float))
      st = avm_fail(ctx, AVM_ERR_FORMAT, "%s: %zu bytes, expected %zu (node_count %zu x 3 float32)", path, n,
                    m->n_nodes * 3 * sizeof(float), m->n_nodes);
    if (st == AVM_OK && (m->nodes = malloc(n))) memcpy(m->nodes, raw, n);
    else if (st == AVM_OK) st = avm_fail(ctx, AVM_ERR_NO_MEMORY, "infer: out of memory");
    free(raw);
    for (size_t i = 0; st == AVM_OK && i < m->n_nodes * 3; ++i)
      if (!isfinite(m->nodes[i])) st = avm_fail(ctx, AVM_ERR_FORMAT, "%s: non-finite node coordinate", path);
  }
  if (st == AVM_OK) st = avm_domain_parse(ctx, side, j, &m->domain_ranges);
  if (st == AVM_OK && m->arch == ARCH_UNETGCN) st = load_gcn_parts(ctx, m, side, dir, j, templ);
  if (st == AVM_OK && !(m->unet = avm_dnn_load(ctx, onnx_path))) st = avm_context_status(ctx);
  if (st == AVM_OK && m->arch == ARCH_UNETDISP) st = check_net(ctx, m->unet, onnx_path, m->crop, 3, m->crop);
  if (st == AVM_OK && m->arch == ARCH_UNETGCN) st = check_feature_net(ctx, m, onnx_path);
  if (st == AVM_OK && frame) st = load_first_pass(ctx, m, side, dir, frame, templ, is_first_pass);
  if (st == AVM_OK && cJSON_GetObjectItemCaseSensitive(j, "recentre_passes")) {
    double passes = 0;
    st = avm_sidecar_number(ctx, side, j, "recentre_passes", 0, 4, &passes);
    m->recentre_passes = (int32_t)passes;
    if (st == AVM_OK && m->recentre_passes != passes)
      st = avm_fail(ctx, AVM_ERR_FORMAT, "%s: \"recentre_passes\" is not a whole number", side);
    if (st == AVM_OK && m->recentre_passes > 0 && frame)
      st = avm_fail(ctx, AVM_ERR_FORMAT, "%s: \"recentre_passes\" and \"crop_frame\" together (a frame model's crop "
                    "is centred by its first pass)", side);
  }
  if (st == AVM_OK && loc) {
    const AvmIntensity in = {m->hu_min, m->hu_max, m->hu_outside};
    st = avm_localiser_load(ctx, side, dir, loc, &in, &m->loc);
  }
  cJSON_Delete(j);
  if (st == AVM_OK) {
    size_t s3 = (size_t)m->crop * m->crop * m->crop;
    m->field = malloc((m->arch == ARCH_UNETDISP ? 3 * s3 : 1) * sizeof(float));
    m->crop_buf = malloc(s3 * sizeof(float));
    m->templ = avm_quadmesh_clone(ctx, templ);
    if (!m->field || !m->crop_buf)
      st = avm_fail(ctx, AVM_ERR_NO_MEMORY, "infer: out of memory");
    else if (!m->templ) st = avm_context_status(ctx);
  }
  if (st != AVM_OK) {
    avm_infer_model_destroy(m);
    return st;
  }
  *out = m;
  return AVM_OK;
}

static inline float norm_hu(const AvmInferModel* m, double hu) {
  double t = (hu - m->hu_min) / (m->hu_max - m->hu_min);
  t = t < 0 ? 0 : (t > 1 ? 1 : t);
  return (float)(t * 2.0 - 1.0);
}

static const double kIdentity[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};

AvmStatus avm_infer_crop_frame(AvmContext* ctx, const AvmInferModel* m, const AvmVolume* ct, const double c[3],
                               const double* R, float* crop) {
  if (!m || !ct || !c || !crop) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "infer: NULL argument");
  if (!R) R = kIdentity;
  int32_t s = m->crop;
  double h = 0.5 * (s - 1);
  size_t idx = 0;
  for (int32_t k = 0; k < s; ++k)
    for (int32_t b = 0; b < s; ++b)
      for (int32_t a = 0; a < s; ++a) {
        const double v[3] = {m->spacing * (a - h), m->spacing * (b - h), m->spacing * (k - h)};
        double p[3];
        for (int r = 0; r < 3; ++r) p[r] = c[r] + R[3 * r] * v[0] + R[3 * r + 1] * v[1] + R[3 * r + 2] * v[2];
        crop[idx++] = norm_hu(m, avm_volume_sample_lps(ct, p, (float)m->hu_outside));
      }
  return AVM_OK;
}

AvmStatus avm_infer_crop(AvmContext* ctx, const AvmInferModel* m, const AvmVolume* ct, const double c[3], float* crop) {
  return avm_infer_crop_frame(ctx, m, ct, c, NULL, crop);
}

AvmStatus avm_infer_valve_frame(AvmContext* ctx, AvmInferModel* m, const AvmVolume* ct, const double* centre_or_null,
                                double centre[3], double R[9]) {
  if (!m || !ct || !centre || !R) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "infer: NULL argument");
  if (!m->first) {
    memcpy(R, kIdentity, sizeof kIdentity);
    if (centre_or_null) {
      memcpy(centre, centre_or_null, 3 * sizeof(double));
      return AVM_OK;
    }
    return avm_infer_localise(ctx, m, ct, centre);
  }
  AvmQuadMesh* first = NULL;
  double bbox_centre[3];
  AvmStatus st = AVM_OK;
  if (centre_or_null) memcpy(centre, centre_or_null, 3 * sizeof(double));
  else st = avm_infer_localise(ctx, m->first, ct, centre);
  if (st == AVM_OK) st = avm_infer_run(ctx, m->first, ct, centre, &first, NULL);
  if (st == AVM_OK) st = avm_infer_frame_from_nodes(ctx, m->templ, avm_quadmesh_points(first), bbox_centre, R);
  avm_quadmesh_destroy(first);
  return st;
}

AvmStatus avm_infer_localise(AvmContext* ctx, AvmInferModel* m, const AvmVolume* ct, double centre[3]) {
  if (!m || !ct || !centre) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "infer: NULL argument");
  if (m->first) return avm_infer_localise(ctx, m->first, ct, centre);
  if (!m->loc) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "infer: the model has no localiser; give the centre");
  return avm_localiser_run(ctx, m->loc, ct, centre);
}

/* Trilinear sample of the 3-channel field at crop-normalised u (x -> a, y -> b, z -> k),
 * align_corners=True with border clamping, as torch grid_sample(padding_mode="border"). */
static void sample_field(const float* f, int32_t s, const float u[3], double out[3]) {
  double g[3];
  int i0[3], i1[3];
  double w[3];
  for (int a = 0; a < 3; ++a) {
    g[a] = ((double)u[a] + 1.0) * 0.5 * (s - 1);
    if (!(g[a] >= 0)) g[a] = 0;
    if (g[a] > s - 1) g[a] = s - 1;
    i0[a] = (int)floor(g[a]);
    if (i0[a] > s - 1) i0[a] = s - 1;
    i1[a] = i0[a] + 1 < s ? i0[a] + 1 : s - 1;
    w[a] = g[a] - i0[a];
  }
  size_t s3 = (size_t)s * s * s;
  for (int c = 0; c < 3; ++c) {
    const float* p = f + c * s3;
    double v = 0;
    for (int dz = 0; dz < 2; ++dz)
      for (int dy = 0; dy < 2; ++dy)
        for (int dx = 0; dx < 2; ++dx) {
          double ww = (dx ? w[0] : 1 - w[0]) * (dy ? w[1] : 1 - w[1]) * (dz ? w[2] : 1 - w[2]);
          size_t q = ((size_t)(dz ? i1[2] : i0[2]) * s + (dy ? i1[1] : i0[1])) * s + (dx ? i1[0] : i0[0]);
          v += ww * p[q];
        }
    out[c] = v;
  }
}

void avm_infer_set_threads(int n) { avm_dnn_set_threads(n); }

void avm_infer_last_step_times(const AvmInferModel* m, double* cnn_s, double* rest_s) {
  if (cnn_s) *cnn_s = m ? m->last_cnn_s : 0.0;
  if (rest_s) *rest_s = m ? m->last_rest_s : 0.0;
}

/* UNet-GCN: the CNN's feature maps, then the graph blocks from the initial nodes; u in m->u. */
static AvmStatus gcn_nodes(AvmContext* ctx, AvmInferModel* m, const float* crop) {
  int shape[5] = {1, 1, m->crop, m->crop, m->crop};
  double t0 = now_s();
  AvmStatus st = avm_dnn_forward_named(ctx, m->unet, crop, shape, 5, m->feat_names, m->spec.n_features, m->feat,
                                       m->feat_count);
  m->last_cnn_s = now_s() - t0;
  if (st != AVM_OK) return st;
  return avm_gcn_run(ctx, m->gcn, (const float* const*)m->feat, m->nodes, m->u, NULL);
}

AvmStatus avm_infer_nodes_from_crop(AvmContext* ctx, AvmInferModel* m, const float* crop, const double c[3], double* xyz) {
  return avm_infer_nodes_from_crop_frame(ctx, m, crop, c, NULL, xyz);
}

AvmStatus avm_infer_nodes_from_crop_frame(AvmContext* ctx, AvmInferModel* m, const float* crop, const double c[3],
                                          const double* R, double* xyz) {
  if (!m || !crop || !c || !xyz) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "infer: NULL argument");
  if (!R) R = kIdentity;
  int32_t s = m->crop;
  double h = m->spacing * 0.5 * (s - 1), t0 = now_s();
  m->last_cnn_s = m->last_rest_s = 0.0;
  if (m->arch == ARCH_UNETGCN) {
    AvmStatus st = gcn_nodes(ctx, m, crop);
    if (st != AVM_OK) return st;
    for (size_t i = 0; i < m->n_nodes; ++i)
      for (int r = 0; r < 3; ++r)
        xyz[3 * i + r] = c[r] + h * (R[3 * r] * m->u[3 * i] + R[3 * r + 1] * m->u[3 * i + 1] + R[3 * r + 2] * m->u[3 * i + 2]);
    m->last_rest_s = now_s() - t0 - m->last_cnn_s;
    return AVM_OK;
  }
  int shape[5] = {1, 1, s, s, s};
  AvmStatus st = avm_dnn_forward(ctx, m->unet, crop, shape, 5, m->field, 3 * (size_t)s * s * s);
  m->last_cnn_s = now_s() - t0;
  if (st != AVM_OK) return st;
  for (size_t i = 0; i < m->n_nodes; ++i) {
    double d[3];
    sample_field(m->field, s, m->nodes + 3 * i, d);
    for (int a = 0; a < 3; ++a) d[a] += (double)m->nodes[3 * i + a];
    for (int r = 0; r < 3; ++r) xyz[3 * i + r] = c[r] + h * (R[3 * r] * d[0] + R[3 * r + 1] * d[1] + R[3 * r + 2] * d[2]);
  }
  m->last_rest_s = now_s() - t0 - m->last_cnn_s;
  if (!avm_all_finite(xyz, 3 * m->n_nodes)) return avm_fail(ctx, AVM_ERR_NUMERIC, "infer: non-finite node positions");
  return AVM_OK;
}

int32_t avm_infer_recentre_passes(const AvmInferModel* m) { return m ? m->recentre_passes : 0; }

AvmStatus avm_infer_last_crop(AvmContext* ctx, const AvmInferModel* m, double centre[3], double R[9],
                              double localised[3]) {
  if (!m || !centre || !R || !localised) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "infer: NULL argument");
  memcpy(centre, m->last_centre, sizeof m->last_centre);
  memcpy(R, m->last_R, sizeof m->last_R);
  memcpy(localised, m->last_localised, sizeof m->last_localised);
  return AVM_OK;
}

AvmStatus avm_infer_run(AvmContext* ctx, AvmInferModel* m, const AvmVolume* ct, const double* centre_or_null,
                        AvmQuadMesh** out, AvmInferTimes* times) {
  if (!m || !ct || !out) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "infer: NULL argument");
  *out = NULL;
  AvmInferTimes t = {0, 0, 0}, t_first = {0, 0, 0};
  double c[3], R[9], t0 = now_s(), t_loc = 0.0;
  AvmStatus st = AVM_OK;
  memcpy(R, kIdentity, sizeof R);
  if (m->first) { /* the first pass's centre (localised or given) and the frame of its nodes */
    AvmQuadMesh* first = NULL;
    double bbox_centre[3];
    if (centre_or_null) memcpy(c, centre_or_null, sizeof c);
    else st = avm_infer_localise(ctx, m->first, ct, c);
    t_loc = now_s() - t0;
    if (st == AVM_OK) st = avm_infer_run(ctx, m->first, ct, c, &first, &t_first);
    if (st == AVM_OK) st = avm_infer_frame_from_nodes(ctx, m->templ, avm_quadmesh_points(first), bbox_centre, R);
    avm_quadmesh_destroy(first);
  } else if (centre_or_null) memcpy(c, centre_or_null, sizeof c);
  else st = avm_infer_localise(ctx, m, ct, c);
  t.localise = centre_or_null ? 0.0 : (m->first ? t_loc : now_s() - t0);
  double t1 = now_s();
  if (st == AVM_OK) st = avm_infer_crop_frame(ctx, m, ct, c, R, m->crop_buf);
  if (st == AVM_OK) avm_domain_check(&m->domain_ranges, ct, m->crop_buf, (size_t)m->crop * m->crop * m->crop, &m->domain);
  t.crop = now_s() - t1 + t_first.crop;
  double* xyz = st == AVM_OK ? malloc(3 * m->n_nodes * sizeof(double)) : NULL;
  if (st == AVM_OK && !xyz) st = avm_fail(ctx, AVM_ERR_NO_MEMORY, "infer: out of memory");
  double t2 = now_s();
  if (st == AVM_OK) st = avm_infer_nodes_from_crop_frame(ctx, m, m->crop_buf, c, R, xyz);
  memcpy(m->last_localised, c, sizeof c);
  /* Re-centring: the crop again around the predicted nodes' bounding-box centre, the centre the network's training
   * crops had (up to their jitter), so the result stops depending on where the localiser put the first crop. Only
   * a localised centre is moved: a given one is the caller's. */
  for (int32_t pass = 0; st == AVM_OK && !centre_or_null && pass < m->recentre_passes; ++pass) {
    avm_infer_bbox_centre(xyz, m->n_nodes, c);
    st = avm_infer_crop_frame(ctx, m, ct, c, R, m->crop_buf);
    if (st == AVM_OK) st = avm_infer_nodes_from_crop_frame(ctx, m, m->crop_buf, c, R, xyz);
  }
  for (int32_t pass = 1; st == AVM_OK && pass < m->frame_passes; ++pass) { /* the frame again, from its own nodes */
    double bbox_centre[3];
    st = avm_infer_frame_from_nodes(ctx, m->templ, xyz, bbox_centre, R);
    if (st == AVM_OK) st = avm_infer_crop_frame(ctx, m, ct, c, R, m->crop_buf);
    if (st == AVM_OK) st = avm_infer_nodes_from_crop_frame(ctx, m, m->crop_buf, c, R, xyz);
  }
  t.unet = now_s() - t2 + t_first.unet;
  if (st == AVM_OK) {
    memcpy(m->last_centre, c, sizeof c);
    memcpy(m->last_R, R, sizeof R);
  }
  AvmQuadMesh* mesh = NULL;
  if (st == AVM_OK && !(mesh = avm_quadmesh_clone(ctx, m->templ))) st = avm_context_status(ctx);
  if (st == AVM_OK) st = avm_quadmesh_set_points(ctx, mesh, xyz);
  free(xyz);
  if (st != AVM_OK) {
    avm_quadmesh_destroy(mesh);
    return st;
  }
  if (times) *times = t;
  *out = mesh;
  return AVM_OK;
}
