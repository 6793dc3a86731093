/* Stage 6's boundary curves (avm_fit_slide.h): which node slides along which target curve, and
 * the 1-D arc-length parametrisation of the curve as given, so that a node moved along it lies on
 * the curve exactly (distance 0, inside the fit's curve bar by construction). */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "avm/avm_template.h"
#include "avm_fit_slide.h"
#include "avm_internal.h"
#include "avm_vec3.h"

/* Curve c from polyline pl (NULL or fewer than 2 points: an empty curve, no sliding nodes; a curve
 * without length is emptied too). Returns 0 when out of memory. */
static int curve_make(AvmFitCurve* c, const AvmPolyline* pl, int closed) {
  memset(c, 0, sizeof *c);
  const size_t n = pl ? avm_polyline_point_count(pl) : 0;
  if (n < 2) return 1;
  if (!avm_fit_curve_from_points(c, n, avm_polyline_points(pl), closed)) return 0;
  if (c->n < 2 || !(c->length > 0)) c->n = 0;
  return 1;
}

/* The curve in a canonical order, so that the slides do not depend on how the curve was drawn
 * (direction, and a loop's first point): running from near node a towards node b of its template
 * node set (a, b at positions pa, pb); a loop starts at its point nearest to pa. The points are the
 * same, so the arc lengths come out bit for bit the same whichever way the curve was given. */
static void curve_canonical(AvmFitCurve* c, const double pa[3], const double pb[3]) {
  if (c->n < 3) return;
  const size_t m = c->closed ? c->n - 1 : c->n; /* distinct points */
  size_t start = 0;
  int reverse = 0;
  if (c->closed) {
    double best = INFINITY;
    for (size_t i = 0; i < m; ++i) {
      const double d = avm_dist3(c->p + 3 * i, pa);
      if (d < best) best = d, start = i;
    }
    double t[3], ab[3];
    avm_sub3(c->p + 3 * ((start + 1) % m), c->p + 3 * ((start + m - 1) % m), t);
    avm_sub3(pb, pa, ab);
    reverse = avm_dot3(t, ab) < 0;
  } else {
    reverse = avm_dist3(c->p, pa) + avm_dist3(c->p + 3 * (m - 1), pb) >
              avm_dist3(c->p, pb) + avm_dist3(c->p + 3 * (m - 1), pa);
    if (reverse) start = m - 1;
  }
  double* q = (double*)malloc(3 * c->n * sizeof(double));
  if (!q) return; /* keeps the given order: the slides stay valid, only not direction-independent */
  for (size_t k = 0; k < m; ++k) {
    const size_t i = reverse ? (start + m - k) % m : (start + k) % m;
    memcpy(q + 3 * k, c->p + 3 * i, 3 * sizeof(double));
  }
  if (c->closed) memcpy(q + 3 * m, q, 3 * sizeof(double));
  free(c->p);
  c->p = q;
  avm_fit_curve_measure(c);
}

void avm_fit_slide_free(AvmFitSlide* sl) {
  for (int k = 0; k < AVM_FIT_CURVE_COUNT; ++k) avm_fit_curve_free(&sl->curve[k]);
  free(sl->node_curve);
  memset(sl, 0, sizeof *sl);
}

AvmStatus avm_fit_slide_init(AvmFitSlide* sl, AvmContext* ctx, size_t n_nodes, const double* x,
                             const AvmQuadMesh* templ, const AvmFitTargets* t) {
  memset(sl, 0, sizeof *sl);
  sl->node_curve = (int8_t*)malloc(n_nodes + 1);
  uint8_t* sets = (uint8_t*)calloc(n_nodes + 1, 1); /* how many curve node sets hold the node */
  int ok = sl->node_curve && sets;
  for (int k = 0; k < AVM_FIT_CURVE_COUNT && ok; ++k)
    ok = curve_make(&sl->curve[k], t ? t->curves[k] : NULL,
                    k == AVM_FIT_CURVE_WALL_INFLOW || k == AVM_FIT_CURVE_WALL_OUTFLOW);
  if (!ok) {
    free(sets);
    avm_fit_slide_free(sl);
    return avm_fail(ctx, AVM_ERR_NO_MEMORY, "fit: out of memory in the quality stage");
  }
  memset(sl->node_curve, -1, n_nodes + 1);
  int oriented[AVM_FIT_CURVE_COUNT] = {0};
  for (size_t k = 0; k < avm_quadmesh_node_set_count(templ); ++k) {
    size_t count;
    const int32_t* ids;
    const char* name = avm_quadmesh_node_set(templ, k, &count, &ids);
    const int curve = avm_fit_curve_index(avm_template_target_curve(name));
    if (curve < 0 || !ids) continue;
    const int loop = curve == AVM_FIT_CURVE_WALL_INFLOW || curve == AVM_FIT_CURVE_WALL_OUTFLOW;
    /* the curve's order from the first set naming it (a leaflet's and the wall's attachment sets
     * run the same way, commissure to commissure) */
    if (!oriented[curve] && count >= 2 && ids[0] >= 0 && (size_t)ids[0] < n_nodes && ids[1] >= 0 &&
        (size_t)ids[1] < n_nodes && ids[count - 1] >= 0 && (size_t)ids[count - 1] < n_nodes) {
      curve_canonical(&sl->curve[curve], x + 3 * ids[0], x + 3 * (loop ? ids[1] : ids[count - 1]));
      oriented[curve] = 1;
    }
    for (size_t i = 0; i < count; ++i) {
      const int32_t v = ids[i];
      if (v < 0 || (size_t)v >= n_nodes) continue;
      if (sets[v] < 255) ++sets[v];
      const int end = !loop && (i == 0 || i + 1 == count);
      sl->node_curve[v] = end || sets[v] > 1 || sl->curve[curve].n < 2 ? (int8_t)-2 : (int8_t)curve;
    }
  }
  for (size_t v = 0; v < n_nodes; ++v)
    if (sl->node_curve[v] == -2) sl->node_curve[v] = -1;
  for (int k = 0; k < AVM_VALVE_LANDMARK_COUNT; ++k) {
    const int32_t v = avm_quadmesh_find_landmark(templ, avm_valve_landmark_label(k));
    if (v >= 0 && (size_t)v < n_nodes) sl->node_curve[v] = -1;
  }
  free(sets);
  return AVM_OK;
}
