/* Stage 2 by placement (avm_fit_place.h, avm_fit.h place_template): the template's grid laid out
 * in a chart of each target surface, where it is valid by construction, and mapped onto the
 * surface through the chart (a bijection, avm_fit_place_chart.c).
 *
 * Leaflet: the chart is the unit square, the target's boundary loop on its four sides by arc
 * length between the partners of the grid's four corner nodes: the attachment line at the bottom,
 * the end side on the right, the free edge at the top, the start side on the left (each side bowed
 * out slightly, so that the boundary is strictly convex and Floater's theorem holds). Each grid
 * column is the straight chord from its attachment node's point to its free-edge node's point on
 * the chart; rows take the template's own fractions along each column. Chords whose ends follow
 * each other along the two sides do not cross, and then every cell between two chords is convex.
 * The chords' ends are tried four ways (place_leaflet says which) and the one with the fewest
 * invalid corners is kept.
 *
 * Wall: avm_fit_place_wall.c (the flat cylinder, and a second chart per band).
 *
 * Validity in 3-D is then checked with the library's fold definition (avm_quad_corner_margin
 * about the node normals): where the charts' distortion leaves corners invalid, a node goes back
 * to its old stage-2 position if that leaves fewer invalid corners round it; a component whose
 * placed layout is still worse than the old one, or whose target cannot be charted, keeps the
 * old layout, and the report says why. */
#define _POSIX_C_SOURCE 200809L /* clock_gettime */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "avm_fit_place.h"
#include "avm_internal.h"
#include "avm_quad_metrics.h"
#include "avm_vec3.h"

static double now_seconds(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* Chart of the target of component c (surface vertices and triangles). */
int avm_place_chart_of_target(AvmPlaceChart* ch, const AvmFitState* s, int c, char* why, size_t n) {
  const AvmSurface* surf = s->surface[c];
  if (!surf) {
    snprintf(why, n, "no target surface");
    return 0;
  }
  return avm_place_chart_init(ch, avm_surface_points(surf), (int32_t)avm_surface_point_count(surf),
                              avm_surface_triangles(surf), (int32_t)avm_surface_triangle_count(surf), why, n);
}

/* Loop of the chart nearest (mean distance) to the points ids' partners y, skipping loop skip. */
int32_t avm_place_nearest_loop(const AvmPlaceChart* ch, const double* y, const int32_t* ids, int32_t count,
                            int32_t skip, double* mean_out) {
  int32_t best = -1;
  double best_d = HUGE_VAL;
  for (int32_t k = 0; k < ch->n_loops; ++k) {
    if (k == skip) continue;
    double sum = 0;
    for (int32_t i = 0; i < count; ++i) {
      double d = HUGE_VAL;
      for (int32_t j = ch->loop_offset[k]; j < ch->loop_offset[k + 1]; ++j)
        d = fmin(d, avm_dist3(y + 3 * ids[i], ch->xyz + 3 * ch->loop[j]));
      sum += d;
    }
    if (sum / count < best_d) best_d = sum / count, best = k;
  }
  if (mean_out) *mean_out = best_d;
  return best;
}

/* Arc-length parameter on loop k (cum: its cumulative lengths, cum[count] the total) of the point
 * of the loop nearest p. */
double avm_place_loop_param(const AvmPlaceChart* ch, int32_t k, const double* cum, const double p[3]) {
  const int32_t b = ch->loop_offset[k], m = ch->loop_offset[k + 1] - b;
  double best = HUGE_VAL, at = 0;
  for (int32_t i = 0; i < m; ++i) {
    const double *a = ch->xyz + 3 * ch->loop[b + i], *e = ch->xyz + 3 * ch->loop[b + (i + 1) % m];
    double ab[3], ap[3];
    avm_sub3(e, a, ab);
    avm_sub3(p, a, ap);
    const double l2 = avm_dot3(ab, ab);
    double f = l2 > 0 ? avm_dot3(ab, ap) / l2 : 0;
    f = f < 0 ? 0 : f > 1 ? 1 : f;
    double q[3] = {a[0] + f * ab[0] - p[0], a[1] + f * ab[1] - p[1], a[2] + f * ab[2] - p[2]};
    const double d = avm_dot3(q, q);
    if (d < best) best = d, at = cum[i] + f * (cum[i + 1] - cum[i]);
  }
  return at;
}

double* avm_place_loop_lengths(const AvmPlaceChart* ch, int32_t k) {
  const int32_t b = ch->loop_offset[k], m = ch->loop_offset[k + 1] - b;
  double* cum = (double*)malloc(((size_t)m + 1) * sizeof(double));
  if (!cum) return NULL;
  cum[0] = 0;
  for (int32_t i = 0; i < m; ++i)
    cum[i + 1] = cum[i] + avm_dist3(ch->xyz + 3 * ch->loop[b + i], ch->xyz + 3 * ch->loop[b + (i + 1) % m]);
  return cum;
}

/* Fractions along column i of grid g of the template (x0) from row j0 to row j1, into f. */
void avm_place_template_fractions(const AvmFitState* s, const AvmComponentGrid* g, int32_t i, int32_t j0, int32_t j1,
                               double* f) {
  f[0] = 0;
  for (int32_t j = j0 + 1; j <= j1; ++j)
    f[j - j0] = f[j - j0 - 1] + avm_dist3(s->x0 + 3 * (g->first_node + j * g->nu + i),
                                          s->x0 + 3 * (g->first_node + (j - 1) * g->nu + i));
  const double total = f[j1 - j0];
  for (int32_t j = j0; j <= j1; ++j) f[j - j0] = total > 0 ? f[j - j0] / total : (double)(j - j0) / (j1 - j0);
}

/* Surface point of a partner p on component c's target, as a chart point. */
int avm_place_locate(const AvmFitState* s, const AvmPlaceChart* ch, int c, const double p[3], double uv[2]) {
  size_t t = 0;
  double q[3];
  if (!s->bvh[c] || !isfinite(avm_bvh_closest(s->bvh[c], p, q, &t))) return 0;
  return avm_place_chart_uv(ch, (int32_t)t, q, uv);
}

/* ------------------------------------------------------------------ leaflets */

/* Boundary point of the leaflet's chart at arc length a from the attachment line's start along the
 * target's boundary loop (length L): the attachment line [0, d1] on the bottom side of the unit
 * square, the end side [d1, d2] on the right, the free edge [d2, d3] on the top (backwards) and the
 * start side [d3, L] on the left, each by arc length. Each side bows outwards by kBow at its middle,
 * so that the boundary polygon is strictly convex (Floater's theorem then holds with no triangle
 * of three boundary vertices on one straight side collapsing). */
static const double kBow = 0.02;
/* Share of the partners' own arc-length fractions in a column's ends on the chart. */
static const double kCurveShare = 0.1;
static void rectangle_point(double a, double d1, double d2, double d3, double L, double uv[2]) {
  const double ends[5] = {0, d1, d2, d3, L};
  int side = 0;
  while (side < 3 && a > ends[side + 1]) ++side;
  const double len = ends[side + 1] - ends[side];
  double t = len > 0 ? (a - ends[side]) / len : 0.5;
  t = t < 0 ? 0 : t > 1 ? 1 : t;
  const double out = kBow * 4 * t * (1 - t);
  switch (side) {
    case 0: uv[0] = t, uv[1] = -out; break;
    case 1: uv[0] = 1 + out, uv[1] = t; break;
    case 2: uv[0] = 1 - t, uv[1] = 1 + out; break;
    default: uv[0] = -out, uv[1] = 1 - t; break;
  }
}

static size_t invalid_corners(const AvmFitState* s, const double* x, const int32_t* nq_off, const int32_t* nq,
                              const int32_t* list, size_t count);

static int place_leaflet(AvmFitState* s, const AvmComponentGrid* g, int c, const int32_t* nq_off, const int32_t* nq,
                         double* xnew, AvmFitPlaceReport* rep, char* why, size_t wn) {
  AvmPlaceChart ch;
  const int32_t nu = g->nu, nv = g->nv, first = g->first_node;
  int ok = avm_place_chart_of_target(&ch, s, c, why, wn);
  int32_t* ids = (int32_t*)malloc(2 * (size_t)nu * sizeof(int32_t));
  double* cum = NULL;
  double* f = (double*)malloc((size_t)nv * sizeof(double));
  uint8_t* fixed = NULL;
  if (ok && (!ids || !f)) ok = 0, snprintf(why, wn, "out of memory");
  int32_t outer = -1;
  if (ok) {
    for (int32_t i = 0; i < nu; ++i) ids[i] = first + i, ids[nu + i] = first + (nv - 1) * nu + i;
    outer = avm_place_nearest_loop(&ch, s->y, ids, 2 * nu, -1, NULL);
    if (outer < 0) ok = 0, snprintf(why, wn, "the target has no boundary loop (a closed surface)");
  }
  if (ok && !avm_place_chart_fill_holes(&ch, outer, -1)) ok = 0, snprintf(why, wn, "out of memory");
  if (ok && !(cum = avm_place_loop_lengths(&ch, outer))) ok = 0, snprintf(why, wn, "out of memory");
  double L = 0, d_side[4] = {0, 0, 0, 0}, pa0_keep = 0;
  int dir = 1;
  if (ok) {
    const int32_t m = ch.loop_offset[outer + 1] - ch.loop_offset[outer];
    L = cum[m];
    double pa0 = avm_place_loop_param(&ch, outer, cum, s->y + 3 * ids[0]), pa1 = avm_place_loop_param(&ch, outer, cum, s->y + 3 * ids[nu - 1]);
    double pf0 = avm_place_loop_param(&ch, outer, cum, s->y + 3 * ids[nu]), pf1 = avm_place_loop_param(&ch, outer, cum, s->y + 3 * ids[2 * nu - 1]);
    for (int attempt = 0; attempt < 2; ++attempt) {
      const double d1 = fmod(dir * (pa1 - pa0) + 2 * L, L), d2 = fmod(dir * (pf1 - pa0) + 2 * L, L), d3 = fmod(dir * (pf0 - pa0) + 2 * L, L);
      if (d1 < d2 && d2 < d3) break;
      dir = -dir;
      if (attempt == 1) ok = 0, snprintf(why, wn, "the attachment line and free edge do not follow each other round the target's boundary");
    }
    if (ok) {
      fixed = (uint8_t*)calloc((size_t)ch.n_surface_vertices + 1, 1);
      ch.uv = (double*)calloc(2 * (size_t)ch.nv + 1, sizeof(double));
      if (!fixed || !ch.uv) ok = 0, snprintf(why, wn, "out of memory");
      /* the four sides between the corner partners, in order from the attachment line's start */
      const double d1 = fmod(dir * (pa1 - pa0) + 2 * L, L), d2 = fmod(dir * (pf1 - pa0) + 2 * L, L),
                   d3 = fmod(dir * (pf0 - pa0) + 2 * L, L);
      d_side[1] = d1, d_side[2] = d2, d_side[3] = d3, pa0_keep = pa0;
      for (int32_t j = 0; ok && j < m; ++j) {
        const int32_t v = ch.loop[ch.loop_offset[outer] + j];
        rectangle_point(fmod(dir * (cum[j] - pa0) + 2 * L, L), d1, d2, d3, L, ch.uv + 2 * v);
        fixed[v] = 1;
      }
    }
  }
  if (ok) ok = avm_place_chart_solve(s->ctx, &ch, fixed, why, wn);
  if (ok && ch.flipped) ok = 0, snprintf(why, wn, "%d triangles turned over in the chart", ch.flipped);

  /* column i: the chord from its attachment partner's point (bottom side of the chart) to its
   * free-edge partner's point (top side). Where those points are, four ways: (0) the chart point of
   * the partner's closest point on the target, right where the surface reaches past its curve;
   * (1) on the chart's side at the partner's arc-length fraction along its row, so that the
   * columns follow each other in order and no two meet where the curve runs past the surface's end
   * (closest points there pile up); (2) on the chart's side where the partner's nearest point on
   * the boundary loop is, kept increasing along the row; (3) (0) kept increasing along the row.
   * (2) and (3) are blended with (1) by kCurveShare so that no two columns meet. The way with the
   * fewest invalid corners (fold definition) is kept. */
  enum { kWays = 4 };
  double* ends = ok ? (double*)malloc(2 * kWays * 2 * (size_t)nu * sizeof(double)) : NULL; /* way, row, node, uv */
  double* best = ok ? (double*)malloc(3 * s->comp_node_count[c] * sizeof(double) + 1) : NULL;
  if (ok && (!ends || !best)) ok = 0, snprintf(why, wn, "out of memory");
  for (int r = 0; ok && r < 2; ++r) {
    const double lo = r ? d_side[2] : 0, hi = r ? d_side[3] : d_side[1];
    double total = 0, acc = 0, loop_max = 0, near_max = 0;
    for (int32_t i = 1; i < nu; ++i) total += avm_dist3(s->y + 3 * ids[r * nu + i], s->y + 3 * ids[r * nu + i - 1]);
    for (int32_t i = 0; ok && i < nu; ++i) {
      double* e[kWays];
      for (int w = 0; w < kWays; ++w) e[w] = ends + 2 * ((size_t)(w * 2 + r) * nu + i);
      if (!avm_place_locate(s, &ch, c, s->y + 3 * ids[r * nu + i], e[0])) {
        ok = 0, snprintf(why, wn, "the partner of node %d is off the chart", ids[r * nu + i]);
        break;
      }
      if (i) acc += avm_dist3(s->y + 3 * ids[r * nu + i], s->y + 3 * ids[r * nu + i - 1]);
      const double fc = total > 0 ? acc / total : (double)i / (nu - 1);
      double a = fmod(dir * (avm_place_loop_param(&ch, outer, cum, s->y + 3 * ids[r * nu + i]) - pa0_keep) + 2 * L, L);
      if (a > 0.5 * (d_side[3] + L)) a -= L; /* just before the attachment line's start */
      double t = hi > lo ? (a - lo) / (hi - lo) : 0;
      t = t < 0 ? 0 : t > 1 ? 1 : t;
      if (r) t = 1 - t; /* the top side runs backwards */
      loop_max = i ? fmax(loop_max, t) : t;
      near_max = i ? fmax(near_max, e[0][0]) : e[0][0];
      const double tl = (1 - kCurveShare) * loop_max + kCurveShare * fc;
      e[1][0] = fc, e[1][1] = r ? 1 + kBow * 4 * fc * (1 - fc) : -kBow * 4 * fc * (1 - fc);
      e[2][0] = tl, e[2][1] = r ? 1 + kBow * 4 * tl * (1 - tl) : -kBow * 4 * tl * (1 - tl);
      e[3][0] = (1 - kCurveShare) * near_max + kCurveShare * fc, e[3][1] = (1 - kCurveShare) * e[0][1] + kCurveShare * e[1][1];
    }
  }
  size_t best_bad = (size_t)-1;
  for (int way = 0; ok && way < kWays; ++way) {
    for (int32_t i = 0; ok && i < nu; ++i) {
      const double *l = ends + 2 * ((size_t)(way * 2) * nu + i), *u = ends + 2 * ((size_t)(way * 2 + 1) * nu + i);
      avm_place_template_fractions(s, g, i, 0, nv - 1, f);
      for (int32_t j = 0; j < nv; ++j) {
        const int32_t id = first + j * nu + i;
        if (s->role[id] == AVM_NODE_POLYLINE) continue;
        const double p[2] = {l[0] + f[j] * (u[0] - l[0]), l[1] + f[j] * (u[1] - l[1])};
        if (avm_place_chart_point(&ch, p[0], p[1], xnew + 3 * id) < 0) {
          ok = 0, snprintf(why, wn, "node %d falls outside the chart", id);
          break;
        }
      }
    }
    if (!ok) break;
    const size_t bad = invalid_corners(s, xnew, nq_off, nq, s->comp_quads[c], s->comp_quad_count[c]);
    if (bad < best_bad) {
      best_bad = bad;
      for (size_t k = 0; k < s->comp_node_count[c]; ++k) memcpy(best + 3 * k, xnew + 3 * s->comp_nodes[c][k], 3 * sizeof(double));
    }
  }
  if (ok)
    for (size_t k = 0; k < s->comp_node_count[c]; ++k) memcpy(xnew + 3 * s->comp_nodes[c][k], best + 3 * k, 3 * sizeof(double));
  free(best);
  if (rep) rep->holes_filled[c] = ch.holes_filled, rep->island_triangles[c] = ch.island_triangles;
  free(ids), free(cum), free(f), free(fixed), free(ends);
  avm_place_chart_free(&ch);
  return ok;
}

/* ------------------------------------------------------------------ checking */

/* Invalid corners (fold definition) of the quads in list[0..count). */
static size_t invalid_corners(const AvmFitState* s, const double* x, const int32_t* nq_off, const int32_t* nq,
                              const int32_t* list, size_t count) {
  size_t bad = 0;
  for (size_t k = 0; k < count; ++k) {
    const int32_t* q = s->quads + 4 * list[k];
    for (int j = 0; j < 4; ++j) {
      double n[3];
      avm_quad_node_normal(x, s->quads, nq + nq_off[q[j]], nq_off[q[j] + 1] - nq_off[q[j]], n);
      bad += !(avm_quad_corner_margin(x, q, j, n) >= AVM_QUAD_FOLD_MARGIN);
    }
  }
  return bad;
}

/* Quads whose corners depend on node v's position: those round the nodes of v's quads. */
static size_t affected_quads(const AvmFitState* s, const int32_t* nq_off, const int32_t* nq, int32_t v, int32_t* out,
                             size_t cap) {
  size_t n = 0;
  for (int32_t a = nq_off[v]; a < nq_off[v + 1]; ++a) {
    const int32_t* q = s->quads + 4 * nq[a];
    for (int j = 0; j < 4; ++j)
      for (int32_t b = nq_off[q[j]]; b < nq_off[q[j] + 1]; ++b) {
        int seen = 0;
        for (size_t k = 0; k < n && !seen; ++k) seen = out[k] == nq[b];
        if (!seen && n < cap) out[n++] = nq[b];
      }
  }
  return n;
}

AvmStatus avm_fit_place(AvmFitState* s, const AvmQuadMesh* templ, const double* x_old, AvmFitPlaceReport* rep) {
  const double t0 = now_seconds();
  AvmFitPlaceReport local;
  if (!rep) rep = &local;
  memset(rep, 0, sizeof *rep);
  int32_t *nq_off = NULL, *nq = NULL;
  AvmStatus st = avm_fit_node_quads(s, &nq_off, &nq);
  double* xnew = (double*)malloc(3 * s->n_nodes * sizeof(double) + 1);
  if (st == AVM_OK && !xnew) st = avm_fail(s->ctx, AVM_ERR_NO_MEMORY, "fit: out of memory");
  if (st != AVM_OK) {
    free(nq_off), free(nq), free(xnew);
    return st;
  }
  memcpy(xnew, x_old, 3 * s->n_nodes * sizeof(double));
  for (int c = 0; c < AVM_COMPONENT_COUNT; ++c) {
    const AvmComponentGrid* g = avm_quadmesh_find_grid(templ, c);
    char* why = rep->reason[c];
    const size_t wn = sizeof rep->reason[c];
    int ok = g && g->first_node >= 0 && g->nu >= 3 && g->nv >= 3 &&
             (size_t)g->first_node + (size_t)g->nu * (size_t)g->nv <= s->n_nodes && (c == AVM_COMPONENT_WALL) == !!g->periodic_u;
    if (!ok) snprintf(why, wn, "the template has no grid of the expected kind for this component");
    if (ok && c == AVM_COMPONENT_WALL) {
      const int32_t crown = avm_fit_wall_crown_row(templ, g);
      ok = crown > 0;
      if (!ok) snprintf(why, wn, "the template's wall has no attachment row");
      if (ok) ok = avm_place_wall(s, g, crown, xnew, rep, why, wn);
    } else if (ok) {
      ok = place_leaflet(s, g, c, nq_off, nq, xnew, rep, why, wn);
    }
    const int32_t* list = s->comp_quads[c];
    const size_t count = s->comp_quad_count[c];
    rep->invalid_corners_old[c] = invalid_corners(s, x_old, nq_off, nq, list, count);
    if (!ok) { /* the old stage 2 for this component */
      for (size_t k = 0; k < s->comp_node_count[c]; ++k) {
        const int32_t i = s->comp_nodes[c][k];
        memcpy(xnew + 3 * i, x_old + 3 * i, 3 * sizeof(double));
      }
      rep->invalid_corners[c] = rep->invalid_corners_old[c];
      continue;
    }
    rep->placed[c] = 1;
    why[0] = '\0';
    /* node by node back to the old layout where that leaves fewer invalid corners round it (bad:
     * per quad, has an invalid corner now; kept up to date, so only nodes near one are tried) */
    int32_t around[256];
    uint8_t* bad = (uint8_t*)calloc(s->n_quads + 1, 1);
    if (!bad) {
      free(nq_off), free(nq), free(xnew);
      return avm_fail(s->ctx, AVM_ERR_NO_MEMORY, "fit: out of memory");
    }
    for (size_t k = 0; k < count; ++k) bad[list[k]] = invalid_corners(s, xnew, nq_off, nq, list + k, 1) > 0;
    for (int pass = 0; pass < 3; ++pass) {
      size_t changed = 0;
      for (size_t k = 0; k < s->comp_node_count[c]; ++k) {
        const int32_t v = s->comp_nodes[c][k];
        if (s->role[v] == AVM_NODE_POLYLINE || avm_dist3(xnew + 3 * v, x_old + 3 * v) == 0) continue;
        const size_t na = affected_quads(s, nq_off, nq, v, around, 256);
        int near_bad = 0;
        for (size_t a = 0; a < na && !near_bad; ++a) near_bad = bad[around[a]];
        if (!near_bad) continue;
        const size_t before = invalid_corners(s, xnew, nq_off, nq, around, na);
        double keep[3];
        memcpy(keep, xnew + 3 * v, sizeof keep);
        memcpy(xnew + 3 * v, x_old + 3 * v, sizeof keep);
        if (invalid_corners(s, xnew, nq_off, nq, around, na) < before) {
          ++changed, ++rep->fallback_nodes[c];
          for (size_t a = 0; a < na; ++a) bad[around[a]] = invalid_corners(s, xnew, nq_off, nq, around + a, 1) > 0;
        } else {
          memcpy(xnew + 3 * v, keep, sizeof keep);
        }
      }
      if (!changed) break;
    }
    free(bad);
    rep->invalid_corners[c] = invalid_corners(s, xnew, nq_off, nq, list, count);
    if (rep->invalid_corners[c] > rep->invalid_corners_old[c]) {
      snprintf(why, wn, "the placed layout left %zu invalid corners, the old stage 2 %zu: the old one kept",
               rep->invalid_corners[c], rep->invalid_corners_old[c]);
      rep->placed[c] = 0;
      for (size_t k = 0; k < s->comp_node_count[c]; ++k) {
        const int32_t i = s->comp_nodes[c][k];
        memcpy(xnew + 3 * i, x_old + 3 * i, 3 * sizeof(double));
      }
      rep->invalid_corners[c] = rep->invalid_corners_old[c];
      rep->fallback_nodes[c] = 0;
    }
  }
  for (size_t i = 0; i < s->n_nodes; ++i) {
    memcpy(s->x + 3 * i, xnew + 3 * i, 3 * sizeof(double));
    if (s->role[i] == AVM_NODE_SIDE) memcpy(s->y + 3 * i, xnew + 3 * i, 3 * sizeof(double));
  }
  free(nq_off), free(nq), free(xnew);
  rep->seconds = now_seconds() - t0;
  return AVM_OK;
}
