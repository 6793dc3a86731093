/* Evaluation metrics (paper Table 1 and 2): APPD, Chamfer and Hausdorff distances per region,
 * landmark errors. Formulas in avm/avm_evaluate.h. Quality report in avm_evaluate_quality.c,
 * JSON in avm_evaluate_json.c. */
#include "avm/avm_evaluate.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "avm_bvh.h"
#include "avm_evaluate_internal.h"
#include "avm_internal.h"

static const char* const kRegionNames[AVM_REGION_COUNT] = {"leaflet0", "leaflet1", "leaflet2", "wall", "whole"};

const char* avm_eval_region_name(int region) {
  return (region >= 0 && region < AVM_REGION_COUNT) ? kRegionNames[region] : NULL;
}

int avm_eval_region_of_component(int component) {
  switch (component) {
    case AVM_COMPONENT_WALL: return AVM_REGION_WALL;
    case AVM_COMPONENT_LEAFLET0: return AVM_REGION_LEAFLET0;
    case AVM_COMPONENT_LEAFLET1: return AVM_REGION_LEAFLET1;
    case AVM_COMPONENT_LEAFLET2: return AVM_REGION_LEAFLET2;
    default: return -1;
  }
}

/* Component id of a (non-whole) region. */
static int component_of_region(int region) {
  static const int map[AVM_REGION_WHOLE] = {AVM_COMPONENT_LEAFLET0, AVM_COMPONENT_LEAFLET1, AVM_COMPONENT_LEAFLET2,
                                            AVM_COMPONENT_WALL};
  return map[region];
}

void avm_eval_options_default(AvmEvalOptions* options) {
  if (!options) return;
  memset(options, 0, sizeof *options);
  options->distance_mode = AVM_DISTANCE_POINT_TO_SURFACE;
  options->compute_quality = 1;
}

/* ------------------------------------------------------------ region selection */

void avm_eval_region_free(AvmEvalRegionSel* sel) {
  free(sel->nodes);
  free(sel->cells);
  memset(sel, 0, sizeof *sel);
}

AvmStatus avm_eval_region_select(AvmContext* ctx, const AvmQuadMesh* mesh, int region, AvmEvalRegionSel* sel) {
  memset(sel, 0, sizeof *sel);
  const size_t n_points = avm_quadmesh_point_count(mesh), n_quads = avm_quadmesh_quad_count(mesh);
  const int32_t* quads = avm_quadmesh_quads(mesh);
  const int32_t* comp = avm_quadmesh_components(mesh);
  unsigned char* used = (unsigned char*)calloc(n_points ? n_points : 1, 1);
  sel->cells = (int32_t*)malloc((n_quads ? n_quads : 1) * sizeof(int32_t));
  sel->nodes = (int32_t*)malloc((n_points ? n_points : 1) * sizeof(int32_t));
  if (!used || !sel->cells || !sel->nodes) {
    free(used);
    avm_eval_region_free(sel);
    return avm_fail(ctx, AVM_ERR_NO_MEMORY, "evaluate: out of memory selecting region %s", kRegionNames[region]);
  }
  int want = region == AVM_REGION_WHOLE ? -1 : component_of_region(region);
  for (size_t c = 0; c < n_quads; ++c) {
    if (want >= 0 && comp[c] != want) continue;
    sel->cells[sel->n_cells++] = (int32_t)c;
    for (int k = 0; k < 4; ++k) used[quads[4 * c + k]] = 1;
  }
  for (size_t i = 0; i < n_points; ++i)
    if (used[i]) sel->nodes[sel->n_nodes++] = (int32_t)i;
  free(used);
  return AVM_OK;
}

/* ------------------------------------------------------------ distance targets */

void avm_eval_target_free(AvmEvalTarget* t) {
  avm_bvh_destroy(t->bvh);
  free(t->xyz);
  free(t->tris);
  memset(t, 0, sizeof *t);
}

AvmStatus avm_eval_target_from_mesh(AvmContext* ctx, const AvmQuadMesh* mesh, const AvmEvalRegionSel* sel,
                                    AvmDistanceMode mode, AvmEvalTarget* t) {
  memset(t, 0, sizeof *t);
  const double* xyz = avm_quadmesh_points(mesh);
  if (mode == AVM_DISTANCE_POINT_TO_POINT) {
    t->xyz = (double*)malloc(3 * (sel->n_nodes ? sel->n_nodes : 1) * sizeof(double));
    if (!t->xyz) return avm_fail(ctx, AVM_ERR_NO_MEMORY, "evaluate: out of memory");
    for (size_t i = 0; i < sel->n_nodes; ++i) memcpy(t->xyz + 3 * i, xyz + 3 * (size_t)sel->nodes[i], 3 * sizeof(double));
    t->bvh = avm_bvh_build(ctx, t->xyz, sel->n_nodes, NULL, 0);
  } else {
    const int32_t* quads = avm_quadmesh_quads(mesh);
    t->tris = (int32_t*)malloc(6 * (sel->n_cells ? sel->n_cells : 1) * sizeof(int32_t));
    if (!t->tris) return avm_fail(ctx, AVM_ERR_NO_MEMORY, "evaluate: out of memory");
    for (size_t i = 0; i < sel->n_cells; ++i) {
      const int32_t* q = quads + 4 * (size_t)sel->cells[i];
      int32_t* o = t->tris + 6 * i; /* (a, b, c) and (a, c, d) */
      o[0] = q[0], o[1] = q[1], o[2] = q[2], o[3] = q[0], o[4] = q[2], o[5] = q[3];
    }
    t->bvh = avm_bvh_build(ctx, xyz, avm_quadmesh_point_count(mesh), t->tris, 2 * sel->n_cells);
  }
  if (!t->bvh) {
    avm_eval_target_free(t);
    return avm_context_status(ctx);
  }
  return AVM_OK;
}

AvmStatus avm_eval_target_from_surfaces(AvmContext* ctx, const AvmSurface* const* surfaces, size_t count,
                                        AvmDistanceMode mode, AvmEvalTarget* t) {
  memset(t, 0, sizeof *t);
  size_t np = 0, nt = 0;
  for (size_t s = 0; s < count; ++s) {
    np += avm_surface_point_count(surfaces[s]);
    nt += avm_surface_triangle_count(surfaces[s]);
  }
  t->xyz = (double*)malloc(3 * (np ? np : 1) * sizeof(double));
  t->tris = mode == AVM_DISTANCE_POINT_TO_POINT ? NULL : (int32_t*)malloc(3 * (nt ? nt : 1) * sizeof(int32_t));
  if (!t->xyz || (mode != AVM_DISTANCE_POINT_TO_POINT && !t->tris)) {
    avm_eval_target_free(t);
    return avm_fail(ctx, AVM_ERR_NO_MEMORY, "evaluate: out of memory for %zu surface points", np);
  }
  size_t po = 0, to = 0;
  for (size_t s = 0; s < count; ++s) {
    size_t n = avm_surface_point_count(surfaces[s]), m = avm_surface_triangle_count(surfaces[s]);
    memcpy(t->xyz + 3 * po, avm_surface_points(surfaces[s]), 3 * n * sizeof(double));
    if (t->tris) {
      const int32_t* tri = avm_surface_triangles(surfaces[s]);
      for (size_t i = 0; i < 3 * m; ++i) t->tris[3 * to + i] = tri[i] + (int32_t)po;
    }
    po += n;
    to += m;
  }
  t->bvh = t->tris ? avm_bvh_build(ctx, t->xyz, np, t->tris, nt) : avm_bvh_build(ctx, t->xyz, np, NULL, 0);
  if (!t->bvh) {
    avm_eval_target_free(t);
    return avm_context_status(ctx);
  }
  return AVM_OK;
}

void avm_eval_directed(const AvmEvalTarget* t, const double* xyz, const int32_t* ids, size_t n, double* mean,
                       double* max, double* mean_sq) {
  double sum = 0.0, sum_sq = 0.0, mx = 0.0;
  for (size_t i = 0; i < n; ++i) {
    const double* q = xyz + 3 * (ids ? (size_t)ids[i] : i);
    double d = avm_bvh_closest(t->bvh, q, NULL, NULL);
    sum += d;
    sum_sq += d * d;
    if (d > mx) mx = d;
  }
  *mean = n ? sum / (double)n : NAN;
  *max = n ? mx : NAN;
  *mean_sq = n ? sum_sq / (double)n : NAN;
}

void avm_eval_region_reset(AvmRegionEval* r) {
  memset(r, 0, sizeof *r);
  r->appd = r->appd_max = r->appd_rms = NAN;
  r->pred_to_ref_mean = r->pred_to_ref_max = r->ref_to_pred_mean = r->ref_to_pred_max = NAN;
  r->chamfer = r->hausdorff = r->chamfer_squared = NAN;
}

void avm_eval_combine(AvmRegionEval* r, double pg_mean, double pg_max, double pg_sq, double gp_mean, double gp_max,
                      double gp_sq) {
  r->pred_to_ref_mean = pg_mean;
  r->pred_to_ref_max = pg_max;
  r->ref_to_pred_mean = gp_mean;
  r->ref_to_pred_max = gp_max;
  r->chamfer = 0.5 * (pg_mean + gp_mean);
  r->hausdorff = pg_max > gp_max ? pg_max : gp_max;
  r->chamfer_squared = pg_sq + gp_sq;
  r->available = 1;
}

/* ------------------------------------------------------------ reference evaluation */

static AvmStatus check_same_template(AvmContext* ctx, const AvmQuadMesh* pred, const AvmQuadMesh* ref) {
  size_t np = avm_quadmesh_point_count(pred), nr = avm_quadmesh_point_count(ref);
  size_t qp = avm_quadmesh_quad_count(pred), qr = avm_quadmesh_quad_count(ref);
  if (np != nr)
    return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT,
                    "evaluate: the meshes are not of the same template: prediction has %zu nodes, reference %zu "
                    "(APPD and landmark errors need node-to-node correspondence)", np, nr);
  if (qp != qr)
    return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT,
                    "evaluate: the meshes are not of the same template: prediction has %zu quads, reference %zu", qp, qr);
  const int32_t *a = avm_quadmesh_quads(pred), *b = avm_quadmesh_quads(ref);
  for (size_t i = 0; i < 4 * qp; ++i)
    if (a[i] != b[i])
      return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT,
                      "evaluate: the meshes are not of the same template: quad %zu has nodes (%d %d %d %d) in the "
                      "prediction and (%d %d %d %d) in the reference", i / 4, a[i / 4 * 4], a[i / 4 * 4 + 1],
                      a[i / 4 * 4 + 2], a[i / 4 * 4 + 3], b[i / 4 * 4], b[i / 4 * 4 + 1], b[i / 4 * 4 + 2],
                      b[i / 4 * 4 + 3]);
  const int32_t *ca = avm_quadmesh_components(pred), *cb = avm_quadmesh_components(ref);
  for (size_t i = 0; i < qp; ++i)
    if (ca[i] != cb[i])
      return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT,
                      "evaluate: the meshes are not of the same template: quad %zu is component %d in the prediction "
                      "and %d in the reference", i, (int)ca[i], (int)cb[i]);
  return AVM_OK;
}

static AvmStatus eval_reference_region(AvmContext* ctx, const AvmQuadMesh* pred, const AvmQuadMesh* ref, int region,
                                       AvmDistanceMode mode, AvmRegionEval* r, AvmEvalRegionSel* sel) {
  AvmStatus st = avm_eval_region_select(ctx, pred, region, sel);
  if (st != AVM_OK) return st;
  r->pred_nodes = r->ref_points = sel->n_nodes;
  r->cells = sel->n_cells;
  if (sel->n_cells == 0) return AVM_OK;
  const double *p = avm_quadmesh_points(pred), *g = avm_quadmesh_points(ref);
  double sum = 0.0, sum_sq = 0.0, mx = 0.0;
  for (size_t i = 0; i < sel->n_nodes; ++i) {
    size_t n = (size_t)sel->nodes[i];
    double dx = p[3 * n] - g[3 * n], dy = p[3 * n + 1] - g[3 * n + 1], dz = p[3 * n + 2] - g[3 * n + 2];
    double d2 = dx * dx + dy * dy + dz * dz, d = sqrt(d2);
    sum += d;
    sum_sq += d2;
    if (d > mx) mx = d;
  }
  r->appd = sum / (double)sel->n_nodes;
  r->appd_max = mx;
  r->appd_rms = sqrt(sum_sq / (double)sel->n_nodes);
  AvmEvalTarget tp, tg;
  if ((st = avm_eval_target_from_mesh(ctx, ref, sel, mode, &tg)) != AVM_OK) return st;
  if ((st = avm_eval_target_from_mesh(ctx, pred, sel, mode, &tp)) != AVM_OK) {
    avm_eval_target_free(&tg);
    return st;
  }
  double pg[3], gp[3];
  avm_eval_directed(&tg, p, sel->nodes, sel->n_nodes, &pg[0], &pg[1], &pg[2]);
  avm_eval_directed(&tp, g, sel->nodes, sel->n_nodes, &gp[0], &gp[1], &gp[2]);
  avm_eval_combine(r, pg[0], pg[1], pg[2], gp[0], gp[1], gp[2]);
  avm_eval_target_free(&tg);
  avm_eval_target_free(&tp);
  return AVM_OK;
}

AvmStatus avm_evaluate_reference(AvmContext* ctx, const AvmQuadMesh* pred, const AvmQuadMesh* ref,
                                 const AvmLandmarks* landmarks, const AvmEvalOptions* options, AvmEvaluation* out) {
  if (!pred || !ref || !out) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "evaluate: NULL mesh or result");
  AvmEvalOptions opt;
  if (options) opt = *options;
  else avm_eval_options_default(&opt);
  if (opt.distance_mode != AVM_DISTANCE_POINT_TO_SURFACE && opt.distance_mode != AVM_DISTANCE_POINT_TO_POINT)
    return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "evaluate: unknown distance mode %d", (int)opt.distance_mode);
  AvmStatus st = check_same_template(ctx, pred, ref);
  if (st != AVM_OK) return st;
  memset(out, 0, sizeof *out);
  out->kind = AVM_EVAL_REFERENCE;
  out->distance_mode = opt.distance_mode;
  out->pred_nodes = avm_quadmesh_point_count(pred);
  out->pred_cells = avm_quadmesh_quad_count(pred);
  double* quality = NULL;
  if (opt.compute_quality && (st = avm_eval_quality_compute(ctx, pred, &quality)) != AVM_OK) return st;
  for (int r = 0; r < AVM_REGION_COUNT && st == AVM_OK; ++r) {
    AvmEvalRegionSel sel;
    avm_eval_region_reset(&out->region[r]);
    st = eval_reference_region(ctx, pred, ref, r, opt.distance_mode, &out->region[r], &sel);
    if (st == AVM_OK && quality) st = avm_eval_region_quality(ctx, quality, out->pred_cells, &sel, &out->region[r]);
    avm_eval_region_free(&sel);
  }
  free(quality);
  if (st != AVM_OK) return st;
  avm_eval_landmarks(pred, ref, landmarks, out);
  return AVM_OK;
}

/* ------------------------------------------------------------ surface evaluation */

static AvmStatus eval_surface_region(AvmContext* ctx, const AvmQuadMesh* pred,
                                     const AvmSurface* const surfaces[AVM_COMPONENT_COUNT], int region,
                                     AvmDistanceMode mode, AvmRegionEval* r, AvmEvalRegionSel* sel) {
  const AvmSurface* chosen[AVM_COMPONENT_COUNT];
  size_t n_chosen = 0;
  AvmStatus st;
  if (region == AVM_REGION_WHOLE) {
    /* whole: only the cells of components that have a target surface */
    AvmEvalRegionSel parts[AVM_COMPONENT_COUNT];
    memset(sel, 0, sizeof *sel);
    size_t nn = 0, nc = 0;
    for (int c = 0; c < AVM_COMPONENT_COUNT; ++c) {
      memset(&parts[c], 0, sizeof parts[c]);
      if (!surfaces[c]) continue;
      chosen[n_chosen++] = surfaces[c];
      if ((st = avm_eval_region_select(ctx, pred, avm_eval_region_of_component(c), &parts[c])) != AVM_OK) {
        for (int k = 0; k < c; ++k) avm_eval_region_free(&parts[k]);
        return st;
      }
      nn += parts[c].n_nodes;
      nc += parts[c].n_cells;
    }
    sel->nodes = (int32_t*)malloc((nn ? nn : 1) * sizeof(int32_t));
    sel->cells = (int32_t*)malloc((nc ? nc : 1) * sizeof(int32_t));
    for (int c = 0; c < AVM_COMPONENT_COUNT; ++c) {
      if (sel->nodes && sel->cells && parts[c].nodes) {
        memcpy(sel->nodes + sel->n_nodes, parts[c].nodes, parts[c].n_nodes * sizeof(int32_t));
        memcpy(sel->cells + sel->n_cells, parts[c].cells, parts[c].n_cells * sizeof(int32_t));
        sel->n_nodes += parts[c].n_nodes;
        sel->n_cells += parts[c].n_cells;
      }
      avm_eval_region_free(&parts[c]);
    }
    if (!sel->nodes || !sel->cells) {
      avm_eval_region_free(sel);
      return avm_fail(ctx, AVM_ERR_NO_MEMORY, "evaluate: out of memory");
    }
  } else {
    int c = component_of_region(region);
    if ((st = avm_eval_region_select(ctx, pred, region, sel)) != AVM_OK) return st;
    if (surfaces[c]) chosen[n_chosen++] = surfaces[c];
  }
  r->pred_nodes = sel->n_nodes;
  r->cells = sel->n_cells;
  for (size_t s = 0; s < n_chosen; ++s) r->ref_points += avm_surface_point_count(chosen[s]);
  if (n_chosen == 0 || sel->n_cells == 0) return AVM_OK;
  AvmEvalTarget ts, tp;
  if ((st = avm_eval_target_from_surfaces(ctx, chosen, n_chosen, mode, &ts)) != AVM_OK) return st;
  if ((st = avm_eval_target_from_mesh(ctx, pred, sel, mode, &tp)) != AVM_OK) {
    avm_eval_target_free(&ts);
    return st;
  }
  double pg[3], gp[3];
  avm_eval_directed(&ts, avm_quadmesh_points(pred), sel->nodes, sel->n_nodes, &pg[0], &pg[1], &pg[2]);
  avm_eval_directed(&tp, ts.xyz, NULL, r->ref_points, &gp[0], &gp[1], &gp[2]);
  avm_eval_combine(r, pg[0], pg[1], pg[2], gp[0], gp[1], gp[2]);
  avm_eval_target_free(&ts);
  avm_eval_target_free(&tp);
  return AVM_OK;
}

AvmStatus avm_evaluate_surfaces(AvmContext* ctx, const AvmQuadMesh* pred,
                                const AvmSurface* const surfaces[AVM_COMPONENT_COUNT], const AvmLandmarks* landmarks,
                                const AvmEvalOptions* options, AvmEvaluation* out) {
  if (!pred || !surfaces || !out) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "evaluate: NULL mesh, surfaces or result");
  AvmEvalOptions opt;
  if (options) opt = *options;
  else avm_eval_options_default(&opt);
  if (opt.distance_mode != AVM_DISTANCE_POINT_TO_SURFACE && opt.distance_mode != AVM_DISTANCE_POINT_TO_POINT)
    return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "evaluate: unknown distance mode %d", (int)opt.distance_mode);
  int any = 0;
  for (int c = 0; c < AVM_COMPONENT_COUNT; ++c) any |= surfaces[c] != NULL;
  if (!any) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "evaluate: no target surface given");
  memset(out, 0, sizeof *out);
  out->kind = AVM_EVAL_SURFACES;
  out->distance_mode = opt.distance_mode;
  out->pred_nodes = avm_quadmesh_point_count(pred);
  out->pred_cells = avm_quadmesh_quad_count(pred);
  AvmStatus st = AVM_OK;
  double* quality = NULL;
  if (opt.compute_quality && (st = avm_eval_quality_compute(ctx, pred, &quality)) != AVM_OK) return st;
  for (int r = 0; r < AVM_REGION_COUNT && st == AVM_OK; ++r) {
    AvmEvalRegionSel sel;
    avm_eval_region_reset(&out->region[r]);
    st = eval_surface_region(ctx, pred, surfaces, r, opt.distance_mode, &out->region[r], &sel);
    if (st == AVM_OK && quality) st = avm_eval_region_quality(ctx, quality, out->pred_cells, &sel, &out->region[r]);
    avm_eval_region_free(&sel);
  }
  free(quality);
  if (st != AVM_OK) return st;
  avm_eval_landmarks(pred, NULL, landmarks, out);
  return AVM_OK;
}

/* ------------------------------------------------------------ landmarks */

void avm_eval_landmarks(const AvmQuadMesh* pred, const AvmQuadMesh* ref, const AvmLandmarks* points, AvmEvaluation* out) {
  const double* p = avm_quadmesh_points(pred);
  size_t n_points = avm_quadmesh_point_count(pred);
  double hinge = 0.0, comm = 0.0;
  int n_hinge = 0, n_comm = 0;
  for (int k = 0; k < AVM_VALVE_LANDMARK_COUNT; ++k) {
    AvmLandmarkEval* e = &out->landmark[k];
    const char* label = avm_valve_landmark_label(k);
    memset(e, 0, sizeof *e);
    strncpy(e->label, label, sizeof e->label - 1);
    e->error = e->error_to_point = NAN;
    int32_t ref_node = ref ? avm_quadmesh_find_landmark(ref, label) : -1;
    e->node = avm_quadmesh_find_landmark(pred, label);
    if (e->node < 0) e->node = ref_node; /* same template: the reference's landmark node */
    if (e->node < 0 || (size_t)e->node >= n_points) {
      e->node = -1;
      continue;
    }
    memcpy(e->pred, p + 3 * (size_t)e->node, sizeof e->pred);
    if (ref_node >= 0 && (size_t)ref_node < avm_quadmesh_point_count(ref)) {
      memcpy(e->ref, avm_quadmesh_points(ref) + 3 * (size_t)ref_node, sizeof e->ref);
      e->has_reference = 1;
      e->error = sqrt((e->pred[0] - e->ref[0]) * (e->pred[0] - e->ref[0]) + (e->pred[1] - e->ref[1]) * (e->pred[1] - e->ref[1]) +
                      (e->pred[2] - e->ref[2]) * (e->pred[2] - e->ref[2]));
      if (k < 3) hinge += e->error, ++n_hinge;
      else comm += e->error, ++n_comm;
    }
    if (points && avm_landmarks_find(points, label, e->point)) {
      e->has_point = 1;
      e->error_to_point = sqrt((e->pred[0] - e->point[0]) * (e->pred[0] - e->point[0]) +
                               (e->pred[1] - e->point[1]) * (e->pred[1] - e->point[1]) +
                               (e->pred[2] - e->point[2]) * (e->pred[2] - e->point[2]));
    }
  }
  out->hinge_error_mean = n_hinge ? hinge / n_hinge : NAN;
  out->commissure_error_mean = n_comm ? comm / n_comm : NAN;
}

/* ------------------------------------------------------------ public helper */

AvmStatus avm_distances_to_surface(AvmContext* ctx, const AvmSurface* surface, size_t n, const double* xyz, double* out) {
  if (!surface || (n && (!xyz || !out)))
    return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "distances to surface: NULL surface, points or output");
  AvmBvh* bvh = avm_bvh_build(ctx, avm_surface_points(surface), avm_surface_point_count(surface),
                              avm_surface_triangles(surface), avm_surface_triangle_count(surface));
  if (!bvh) return avm_context_status(ctx);
  for (size_t i = 0; i < n; ++i) out[i] = avm_bvh_closest(bvh, xyz + 3 * i, NULL, NULL);
  avm_bvh_destroy(bvh);
  return AVM_OK;
}
