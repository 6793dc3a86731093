/* JSON form of an AvmEvaluation (cJSON), written atomically. Keys in avm/avm_evaluate.h. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include <cjson/cJSON.h>

#include "avm_evaluate_internal.h"
#include "avm_internal.h"

/* A number, or null when not finite (not applicable). Returns 0 when out of memory. */
static int add_num(cJSON* obj, const char* key, double v) {
  return (isfinite(v) ? cJSON_AddNumberToObject(obj, key, v) : cJSON_AddNullToObject(obj, key)) != NULL;
}

static int add_vec(cJSON* obj, const char* key, const double v[3], int present) {
  if (!present) return cJSON_AddNullToObject(obj, key) != NULL;
  cJSON* a = cJSON_CreateDoubleArray(v, 3);
  return a && cJSON_AddItemToObject(obj, key, a);
}

static cJSON* quality_json(const AvmRegionEval* r) {
  cJSON* q = cJSON_CreateObject();
  if (!q) return NULL;
  for (int m = 0; m < AVM_QUAD_METRIC_COUNT; ++m) {
    const AvmMetricSummary* s = &r->quality[m];
    cJSON* o = cJSON_AddObjectToObject(q, avm_quad_metric_name((AvmQuadMetric)m));
    double range[2] = {s->acceptable_lo, s->acceptable_hi};
    cJSON* a = cJSON_CreateDoubleArray(range, 2);
    int ok = o && a && cJSON_AddItemToObject(o, "acceptable", a);
    if (!ok) cJSON_Delete(a);
    ok = ok && cJSON_AddNumberToObject(o, "count", (double)s->stats.count) && add_num(o, "min", s->stats.min) &&
         add_num(o, "p01", s->stats.p01) && add_num(o, "median", s->stats.median) &&
         add_num(o, "mean", s->stats.mean) && add_num(o, "max", s->stats.max) && add_num(o, "p99", s->stats.p99) &&
         add_num(o, "std", s->stats.std) && add_num(o, "fraction_acceptable", s->fraction_acceptable);
    if (!ok) {
      cJSON_Delete(q);
      return NULL;
    }
  }
  return q;
}

static cJSON* region_json(const AvmRegionEval* r) {
  cJSON* o = cJSON_CreateObject();
  if (!o) return NULL;
  int ok = cJSON_AddBoolToObject(o, "available", r->available) &&
           cJSON_AddNumberToObject(o, "pred_nodes", (double)r->pred_nodes) &&
           cJSON_AddNumberToObject(o, "ref_points", (double)r->ref_points) &&
           cJSON_AddNumberToObject(o, "cells", (double)r->cells) && add_num(o, "appd", r->appd) &&
           add_num(o, "appd_max", r->appd_max) && add_num(o, "appd_rms", r->appd_rms) &&
           add_num(o, "chamfer", r->chamfer) && add_num(o, "hausdorff", r->hausdorff) &&
           add_num(o, "chamfer_squared", r->chamfer_squared) && add_num(o, "pred_to_ref_mean", r->pred_to_ref_mean) &&
           add_num(o, "pred_to_ref_max", r->pred_to_ref_max) && add_num(o, "ref_to_pred_mean", r->ref_to_pred_mean) &&
           add_num(o, "ref_to_pred_max", r->ref_to_pred_max);
  if (ok && r->has_quality) {
    ok = cJSON_AddNumberToObject(o, "inverted_cells", (double)r->inverted_cells) != NULL;
    cJSON* q = ok ? quality_json(r) : NULL;
    ok = q && cJSON_AddItemToObject(o, "quality", q);
    if (!ok) cJSON_Delete(q);
  } else if (ok) {
    ok = cJSON_AddNullToObject(o, "quality") != NULL;
  }
  if (!ok) {
    cJSON_Delete(o);
    return NULL;
  }
  return o;
}

static cJSON* landmark_json(const AvmLandmarkEval* e) {
  cJSON* o = cJSON_CreateObject();
  if (!o) return NULL;
  int ok = (e->node >= 0 ? cJSON_AddNumberToObject(o, "node", e->node) : cJSON_AddNullToObject(o, "node")) &&
           add_num(o, "error", e->error) && add_num(o, "error_to_point", e->error_to_point) &&
           add_vec(o, "pred", e->pred, e->node >= 0) && add_vec(o, "ref", e->ref, e->has_reference) &&
           add_vec(o, "point", e->point, e->has_point);
  if (!ok) {
    cJSON_Delete(o);
    return NULL;
  }
  return o;
}

static cJSON* evaluation_json(const AvmEvaluation* ev) {
  cJSON* root = cJSON_CreateObject();
  if (!root) return NULL;
  int ok = cJSON_AddStringToObject(root, "kind", ev->kind == AVM_EVAL_REFERENCE ? "reference" : "surfaces") &&
           cJSON_AddStringToObject(root, "distance_mode", ev->distance_mode == AVM_DISTANCE_POINT_TO_POINT
                                                              ? "point_to_point" : "point_to_surface") &&
           cJSON_AddStringToObject(root, "units", "mm") && cJSON_AddNumberToObject(root, "nodes", (double)ev->pred_nodes) &&
           cJSON_AddNumberToObject(root, "cells", (double)ev->pred_cells);
  cJSON* regions = ok ? cJSON_AddObjectToObject(root, "regions") : NULL;
  ok = ok && regions;
  for (int r = 0; ok && r < AVM_REGION_COUNT; ++r) {
    const AvmRegionEval* re = &ev->region[r];
    if (!re->available && !re->has_quality) {
      ok = cJSON_AddNullToObject(regions, avm_eval_region_name(r)) != NULL;
      continue;
    }
    cJSON* o = region_json(re);
    ok = o && cJSON_AddItemToObject(regions, avm_eval_region_name(r), o);
    if (!ok) cJSON_Delete(o);
  }
  cJSON* marks = ok ? cJSON_AddObjectToObject(root, "landmarks") : NULL;
  ok = ok && marks;
  for (int k = 0; ok && k < AVM_VALVE_LANDMARK_COUNT; ++k) {
    cJSON* o = landmark_json(&ev->landmark[k]);
    ok = o && cJSON_AddItemToObject(marks, avm_valve_landmark_label(k), o);
    if (!ok) cJSON_Delete(o);
  }
  ok = ok && add_num(root, "hinge_error_mean", ev->hinge_error_mean) &&
       add_num(root, "commissure_error_mean", ev->commissure_error_mean);
  if (!ok) {
    cJSON_Delete(root);
    return NULL;
  }
  return root;
}

AvmStatus avm_evaluation_to_json(AvmContext* ctx, const AvmEvaluation* eval, char** json) {
  if (!eval || !json) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "evaluation JSON: NULL evaluation or output");
  *json = NULL;
  cJSON* root = evaluation_json(eval);
  char* text = root ? cJSON_Print(root) : NULL;
  cJSON_Delete(root);
  if (!text) return avm_fail(ctx, AVM_ERR_NO_MEMORY, "evaluation JSON: out of memory");
  /* cJSON allocates with malloc by default; copy so the caller's free() is always right. */
  size_t n = strlen(text);
  *json = (char*)malloc(n + 2);
  if (*json) {
    memcpy(*json, text, n);
    (*json)[n] = '\n';
    (*json)[n + 1] = '\0';
  }
  cJSON_free(text);
  return *json ? AVM_OK : avm_fail(ctx, AVM_ERR_NO_MEMORY, "evaluation JSON: out of memory");
}

AvmStatus avm_evaluation_write_json(AvmContext* ctx, const AvmEvaluation* eval, const char* path) {
  if (!path || !*path) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "evaluation JSON: no output path");
  char* text = NULL;
  AvmStatus st = avm_evaluation_to_json(ctx, eval, &text);
  if (st != AVM_OK) return st;
  st = avm_write_file_atomic(ctx, path, text, strlen(text));
  free(text);
  return st;
}
