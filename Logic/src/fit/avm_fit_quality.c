/* The guarantees of a fitted mesh (avm_fit.h, avm_fit_quality). The corner measures are
 * core/avm_quad_metrics' (the same the fit's repairs use); the aspect ratio is Verdict's
 * through the library's quality API (avm_quality.h). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "avm/avm_fit.h"
#include "avm/avm_quality.h"
#include "avm/avm_template.h"
#include "avm_bvh.h"
#include "avm_closest_point.h"
#include "avm_internal.h"
#include "avm_quad_metrics.h"
#include "avm_vec3.h"

const char* avm_fit_issue_name(int reason) {
  static const char* const names[AVM_FIT_ISSUE_COUNT] = {"inverted", "folded", "angle", "off_surface", "off_curve"};
  return reason >= 0 && reason < AVM_FIT_ISSUE_COUNT ? names[reason] : NULL;
}

/* Node normals of the fold definition (avm_quad_node_normal: the unit sum of the diagonal
 * cross products of the node's quads, in quad order, as the fit's quality stage takes them). */
static int node_directions(const double* x, size_t n, const int32_t* quads, size_t nq, double* dirs) {
  int32_t* off = (int32_t*)calloc(n + 1, sizeof(int32_t));
  int32_t* list = (int32_t*)malloc(4 * nq * sizeof(int32_t) + 1);
  if (!off || !list) {
    free(off), free(list);
    return 0;
  }
  for (size_t q = 0; q < 4 * nq; ++q) ++off[quads[q] + 1];
  for (size_t i = 0; i < n; ++i) off[i + 1] += off[i];
  int32_t* fill = (int32_t*)malloc((n + 1) * sizeof(int32_t));
  if (!fill) {
    free(off), free(list);
    return 0;
  }
  memcpy(fill, off, (n + 1) * sizeof(int32_t));
  for (size_t q = 0; q < nq; ++q)
    for (int k = 0; k < 4; ++k) list[fill[quads[4 * q + k]]++] = (int32_t)q;
  for (size_t i = 0; i < n; ++i) avm_quad_node_normal(x, quads, list + off[i], off[i + 1] - off[i], dirs + 3 * i);
  free(off), free(list), free(fill);
  return 1;
}

/* The corner of quad q with the smallest value of a per-corner measure. */
static int32_t worst_corner_node(const double* x, const int32_t* q, const double* dirs, const double* own_n) {
  int best = 0;
  double worst = 2;
  for (int k = 0; k < 4; ++k) {
    double v = avm_quad_corner_sine(x, q, k, dirs ? dirs + 3 * q[k] : own_n);
    if (v < worst) worst = v, best = k;
  }
  return q[best];
}

static void add_issue(AvmFitQuality* out, const AvmQuadMesh* m, int reason, size_t q, int32_t node, double value,
                      const double* x) {
  /* keep the worst per reason: a full list is replaced entry by entry from the mildest */
  size_t at = out->issue_count;
  if (at == AVM_FIT_QUALITY_MAX_ISSUES) {
    /* full: a lesser reason makes room first, else the mildest entry of this reason */
    size_t mild = AVM_FIT_QUALITY_MAX_ISSUES;
    for (size_t k = 0; k < out->issue_count && mild == AVM_FIT_QUALITY_MAX_ISSUES; ++k)
      if (out->issues[k].reason > reason) mild = k;
    for (size_t k = 0; k < out->issue_count && mild == AVM_FIT_QUALITY_MAX_ISSUES; ++k)
      if (out->issues[k].reason == reason && out->issues[k].value > value) mild = k;
    if (mild == AVM_FIT_QUALITY_MAX_ISSUES) return;
    at = mild;
  } else {
    ++out->issue_count;
  }
  AvmFitIssue* is = out->issues + at;
  const int32_t* comp = avm_quadmesh_components(m);
  is->reason = reason, is->quad = (int32_t)q, is->node = node, is->component = comp ? comp[q] : 0;
  is->row = is->column = -1;
  const AvmComponentGrid* g = avm_quadmesh_find_grid(m, is->component);
  if (g && (int64_t)q >= g->first_cell) {
    const int32_t per_row = g->periodic_u ? g->nu : g->nu - 1, local = (int32_t)q - g->first_cell;
    if (per_row > 0 && local / per_row < g->nv - 1) is->row = local / per_row, is->column = local % per_row;
  }
  memcpy(is->position, x + 3 * node, sizeof is->position);
  is->value = value;
}

AvmStatus avm_fit_quality(AvmContext* ctx, const AvmQuadMesh* m, AvmFitQuality* out) {
  if (!m || !out) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "fit quality: NULL mesh or output");
  memset(out, 0, sizeof *out);
  const size_t n = avm_quadmesh_point_count(m), nq = avm_quadmesh_quad_count(m);
  if (nq == 0) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "fit quality: the mesh has no quads");
  const double* x = avm_quadmesh_points(m);
  const int32_t* quads = avm_quadmesh_quads(m);
  const int32_t* comp = avm_quadmesh_components(m);
  double* dirs = (double*)malloc(3 * n * sizeof(double) + 1);
  double* v = (double*)malloc(2 * nq * sizeof(double));
  if (!dirs || !v || !node_directions(x, n, quads, nq, dirs)) {
    free(dirs), free(v);
    return avm_fail(ctx, AVM_ERR_NO_MEMORY, "fit quality: out of memory");
  }
  out->quads = nq;
  out->scaled_jacobian_min = 1, out->fold_sine_min = 1;
  for (size_t q = 0; q < nq; ++q) {
    const int32_t* quad = quads + 4 * q;
    double own[3];
    avm_quad_diagonal_normal(x, quad, own);
    const double sj = avm_quad_min_corner_sine(x, quad, own), fold = avm_quad_min_corner_sine_nodes(x, quad, dirs);
    double lo, hi;
    avm_quad_angle_range(x, quad, &lo, &hi);
    if (sj < out->scaled_jacobian_min) out->scaled_jacobian_min = sj;
    if (fold < out->fold_sine_min) out->fold_sine_min = fold;
    const int inverted = !(sj > 0), folded = !(fold >= AVM_FIT_FOLD_MARGIN);
    const int angle = !(lo >= AVM_FIT_ANGLE_MIN && hi <= AVM_FIT_ANGLE_MAX);
    out->inverted += (size_t)inverted, out->folded += (size_t)folded, out->angle_outside += (size_t)angle;
    if (inverted)
      add_issue(out, m, AVM_FIT_ISSUE_INVERTED, q, worst_corner_node(x, quad, NULL, own), sj, x);
    else if (folded)
      add_issue(out, m, AVM_FIT_ISSUE_FOLDED, q, worst_corner_node(x, quad, dirs, NULL), fold, x);
    else if (angle)
      add_issue(out, m, AVM_FIT_ISSUE_ANGLE, q, quad[0], lo < AVM_FIT_ANGLE_MIN ? lo : hi, x);
  }
  out->angle_share = 1.0 - (double)out->angle_outside / (double)nq;
  AvmContext* scratch = avm_context_create();
  AvmStatus st = avm_quad_quality(scratch ? scratch : ctx, m, AVM_QUAD_ASPECT_RATIO, v);
  avm_context_destroy(scratch);
  int aspect_ok = st == AVM_OK;
  for (int c = 0; c < AVM_COMPONENT_COUNT && st == AVM_OK; ++c) {
    size_t k = 0;
    for (size_t q = 0; q < nq; ++q)
      if ((comp ? comp[q] : 0) == c) v[nq + k++] = v[q];
    out->aspect_median[c] = k ? avm_stats(v + nq, k).median : 0.0;
    aspect_ok &= out->aspect_median[c] <= AVM_FIT_ASPECT_MEDIAN;
  }
  free(dirs), free(v);
  if (st != AVM_OK) return avm_fail(ctx, st, "fit quality: Verdict's aspect ratio failed");
  out->meets = out->inverted == 0 && out->folded == 0 && out->angle_share >= AVM_FIT_ANGLE_SHARE && aspect_ok;
  return AVM_OK;
}

int avm_fit_quality_describe(const AvmFitQuality* q, char* buf, size_t cap) {
  static const char* const comp_names[AVM_COMPONENT_COUNT] = {"wall", "leaflet0", "leaflet1", "leaflet2"};
  size_t len = 0;
  char none[1];
  if (!buf || cap == 0) buf = none, cap = 1;
#define PUT(...)                                                               \
  do {                                                                         \
    int w = snprintf(buf + (len < cap ? len : cap - 1), len < cap ? cap - len : 1, __VA_ARGS__); \
    if (w > 0) len += (size_t)w;                                               \
  } while (0)
  if (q->meets) {
    PUT("a valid FE surface: no inverted or folded quad, %.2f %% of quads with angles in [%g, %g] degrees, "
        "median aspect ratio %.2f/%.2f/%.2f/%.2f",
        100 * q->angle_share, AVM_FIT_ANGLE_MIN, AVM_FIT_ANGLE_MAX, q->aspect_median[0], q->aspect_median[1],
        q->aspect_median[2], q->aspect_median[3]);
    return (int)len;
  }
  PUT("not a valid FE surface:");
  if (q->inverted) PUT(" %zu inverted quads (scaled Jacobian min %.3f);", q->inverted, q->scaled_jacobian_min);
  if (q->folded)
    PUT(" %zu folded quads (corner sine about the node normals min %.3f, margin %g);", q->folded, q->fold_sine_min,
        AVM_FIT_FOLD_MARGIN);
  if (q->angle_share < AVM_FIT_ANGLE_SHARE)
    PUT(" %.2f %% of quads with every angle in [%g, %g] degrees (needs %g %%);", 100 * q->angle_share,
        AVM_FIT_ANGLE_MIN, AVM_FIT_ANGLE_MAX, 100 * AVM_FIT_ANGLE_SHARE);
  for (int c = 0; c < AVM_COMPONENT_COUNT; ++c)
    if (q->aspect_median[c] > AVM_FIT_ASPECT_MEDIAN)
      PUT(" %s median aspect ratio %.3f (needs <= %g);", comp_names[c], q->aspect_median[c], AVM_FIT_ASPECT_MEDIAN);
  if (q->off_surface)
    PUT(" %zu interior nodes off their surface (up to %.3f mm, tolerance %g);", q->off_surface, q->surface_max,
        AVM_FIT_SURFACE_TOLERANCE);
  if (q->off_curve)
    PUT(" %zu boundary nodes off their curves (up to %.3f mm, tolerance %g);", q->off_curve, q->curve_max,
        AVM_FIT_CURVE_TOLERANCE);
  if (q->issue_count) PUT(" worst:");
  /* the node issues first (there are few), then the quads */
  for (size_t k = 0, shown = 0; k < q->issue_count && shown < 4; ++k) {
    const AvmFitIssue* is = q->issues + k;
    if (is->quad >= 0) continue;
    ++shown;
    PUT(" node %d (%s) %s, LPS (%.1f, %.1f, %.1f) mm, %.3f mm away;", is->node,
        is->component >= 0 && is->component < AVM_COMPONENT_COUNT ? comp_names[is->component] : "?",
        is->reason == AVM_FIT_ISSUE_OFF_SURFACE ? "off its surface" : "off its curve", is->position[0], is->position[1],
        is->position[2], is->value);
  }
  for (size_t k = 0, shown = 0; k < q->issue_count && shown < 8; ++k) {
    const AvmFitIssue* is = q->issues + k;
    if (is->quad < 0) continue;
    ++shown;
    PUT(" %s quad %d (%s row %d column %d) at node %d, LPS (%.1f, %.1f, %.1f) mm, %s %.3g;", avm_fit_issue_name(is->reason),
        is->quad, is->component >= 0 && is->component < AVM_COMPONENT_COUNT ? comp_names[is->component] : "?", is->row,
        is->column, is->node, is->position[0], is->position[1], is->position[2],
        is->reason == AVM_FIT_ISSUE_ANGLE ? "angle" : "corner sine", is->value);
  }
#undef PUT
  return (int)len;
}

/* A node beyond a placement tolerance. A full list makes room by dropping an angle issue (the
 * mildest kind), else the nearest node of this reason. */
static void add_node_issue(AvmFitQuality* out, int reason, int32_t node, int32_t component, double dist,
                           const double* x) {
  size_t at = out->issue_count;
  if (at == AVM_FIT_QUALITY_MAX_ISSUES) {
    size_t mild = AVM_FIT_QUALITY_MAX_ISSUES;
    for (size_t k = out->issue_count; k-- > 0 && mild == AVM_FIT_QUALITY_MAX_ISSUES;)
      if (out->issues[k].reason == AVM_FIT_ISSUE_ANGLE) mild = k;
    for (size_t k = 0; k < out->issue_count && mild == AVM_FIT_QUALITY_MAX_ISSUES; ++k)
      if (out->issues[k].reason == reason && out->issues[k].value < dist) mild = k;
    if (mild == AVM_FIT_QUALITY_MAX_ISSUES) return;
    at = mild;
  } else {
    ++out->issue_count;
  }
  AvmFitIssue* is = out->issues + at;
  is->reason = reason, is->quad = -1, is->node = node, is->component = component, is->row = is->column = -1;
  memcpy(is->position, x + 3 * node, sizeof is->position);
  is->value = dist;
}

/* Distance from p to a polyline (closed: with the closing segment). */
static double polyline_distance(const AvmPolyline* pl, const double p[3]) {
  const size_t n = avm_polyline_point_count(pl);
  const double* v = avm_polyline_points(pl);
  const size_t segs = avm_polyline_is_closed(pl) ? n : n - 1;
  double best = n ? avm_dist3(p, v) : INFINITY;
  for (size_t k = 0; k < segs; ++k) {
    double c[3];
    avm_closest_point_on_segment(p, v + 3 * k, v + 3 * ((k + 1) % n), c);
    const double d = avm_dist3(p, c);
    if (d < best) best = d;
  }
  return best;
}

AvmStatus avm_fit_quality_targets(AvmContext* ctx, const AvmQuadMesh* m, const AvmFitTargets* t, AvmFitQuality* out) {
  if (!t) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "fit quality: NULL targets");
  AvmStatus st = avm_fit_quality(ctx, m, out);
  if (st != AVM_OK) return st;
  const size_t n = avm_quadmesh_point_count(m), nq = avm_quadmesh_quad_count(m);
  const double* x = avm_quadmesh_points(m);
  const int32_t* quads = avm_quadmesh_quads(m);
  const int32_t* comp = avm_quadmesh_components(m);
  double* curve_d = (double*)malloc(n * sizeof(double) + 1);
  int32_t* node_comp = (int32_t*)malloc(n * sizeof(int32_t) + 1);
  if (!curve_d || !node_comp) {
    free(curve_d), free(node_comp);
    return avm_fail(ctx, AVM_ERR_NO_MEMORY, "fit quality: out of memory");
  }
  for (size_t i = 0; i < n; ++i) curve_d[i] = INFINITY, node_comp[i] = -1;
  for (size_t q = 0; q < nq; ++q)
    for (int k = 0; k < 4; ++k) node_comp[quads[4 * q + k]] = comp ? comp[q] : 0;
  for (size_t k = 0; k < avm_quadmesh_node_set_count(m) && st == AVM_OK; ++k) {
    size_t count;
    const int32_t* ids;
    const char* set = avm_quadmesh_node_set(m, k, &count, &ids);
    const char* curve = avm_template_target_curve(set);
    if (!curve) continue;
    const int index = avm_fit_curve_index(curve);
    const AvmPolyline* pl = index >= 0 ? t->curves[index] : NULL;
    if (!pl || avm_polyline_point_count(pl) == 0) {
      st = avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "fit quality: node set %s needs curve %s", set, curve);
      break;
    }
    for (size_t i = 0; i < count; ++i) {
      const double d = polyline_distance(pl, x + 3 * ids[i]);
      if (d < curve_d[ids[i]]) curve_d[ids[i]] = d;
    }
  }
  for (int c = 0; c < AVM_COMPONENT_COUNT && st == AVM_OK; ++c) {
    const AvmSurface* s = t->surfaces[c];
    int used = 0;
    for (size_t i = 0; i < n && !used; ++i) used = node_comp[i] == c && !isfinite(curve_d[i]);
    if (!used) continue;
    AvmBvh* bvh = s ? avm_bvh_build(ctx, avm_surface_points(s), avm_surface_point_count(s), avm_surface_triangles(s),
                                    avm_surface_triangle_count(s))
                    : NULL;
    if (!bvh) {
      st = s ? avm_fail(ctx, AVM_ERR_NO_MEMORY, "fit quality: out of memory")
             : avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "fit quality: no target surface for component %d", c);
      break;
    }
    for (size_t i = 0; i < n; ++i) {
      if (node_comp[i] != c || isfinite(curve_d[i])) continue;
      const double d = avm_bvh_closest(bvh, x + 3 * i, NULL, NULL);
      if (d > out->surface_max) out->surface_max = d;
      if (d > AVM_FIT_SURFACE_TOLERANCE) ++out->off_surface, add_node_issue(out, AVM_FIT_ISSUE_OFF_SURFACE, (int32_t)i, c, d, x);
    }
    avm_bvh_destroy(bvh);
  }
  for (size_t i = 0; i < n && st == AVM_OK; ++i) {
    if (!isfinite(curve_d[i])) continue;
    if (curve_d[i] > out->curve_max) out->curve_max = curve_d[i];
    if (curve_d[i] > AVM_FIT_CURVE_TOLERANCE)
      ++out->off_curve, add_node_issue(out, AVM_FIT_ISSUE_OFF_CURVE, (int32_t)i, node_comp[i], curve_d[i], x);
  }
  free(curve_d), free(node_comp);
  if (st != AVM_OK) return st;
  out->placement_checked = 1;
  out->meets = out->meets && out->off_surface == 0 && out->off_curve == 0;
  return AVM_OK;
}
