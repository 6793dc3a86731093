/* Step 1 of the solid offset: the offset directions (see avm_fe_offset.h and avm_fe.h). */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "avm_fe_offset.h"
#include "avm_quad_metrics.h"
#include "avm_vec3.h"

int avm_fe_unit3(double a[3]) {
  double l = avm_normalize3(a);
  return l > 1e-12 && isfinite(l);
}

double avm_fe_node_margin(const AvmFeOffset* s, size_t i, const double* dir) {
  double worst = 1.0;
  for (int32_t a = s->inc_start[i]; a < s->inc_start[i + 1]; ++a) {
    double m = avm_quad_corner_sine(s->x, s->q + 4 * (s->inc[a] >> 2), s->inc[a] & 3, dir);
    if (m < worst) worst = m;
  }
  return worst;
}

double avm_fe_local_margin(const AvmFeOffset* s, size_t i) {
  double worst = 1.0;
  for (int32_t a = s->inc_start[i]; a < s->inc_start[i + 1]; ++a) {
    const int32_t* v = s->q + 4 * (s->inc[a] >> 2);
    for (int k = 0; k < 4; ++k) worst = fmin(worst, avm_quad_corner_sine(s->x, v, k, s->dir + 3 * v[k]));
  }
  return worst;
}

/* Area-weighted node normals: sum of the adjacent quads' vector areas 0.5 (p2 - p0) x (p3 - p1). */
static void area_normals(const AvmFeOffset* s, double* n) {
  memset(n, 0, 3 * s->nv * sizeof(double));
  for (size_t c = 0; c < s->nq; ++c) {
    const int32_t* v = s->q + 4 * c;
    double a[3];
    avm_quad_diagonal_cross(s->x, v, a);
    for (int k = 0; k < 4; ++k)
      for (int d = 0; d < 3; ++d) n[3 * v[k] + d] += 0.5 * a[d];
  }
}

/* The direction that maximises node i's smallest corner sine, into best; returns that sine
 * (<= 0: no direction clears every corner, the surface folds at i). Each corner's sine about a
 * unit d is the linear function c . d with c = (e_next x e_prev) / (|e_next| |e_prev|), and
 * max over |d| <= 1 of min_j c_j . d equals the distance from the origin to the convex hull of
 * the c_j (minimax duality), reached at d = p / |p| for the hull's nearest point p. In 3-D p
 * lies on a face spanned by at most three c_j, so the faces are enumerated (a node has at most
 * kMaxCorners corners). */
enum { kMaxCorners = 8 };
static double best_direction(const AvmFeOffset* s, size_t i, double best[3]) {
  double c[kMaxCorners][3];
  int n = 0;
  for (int32_t a = s->inc_start[i]; a < s->inc_start[i + 1] && n < kMaxCorners; ++a) {
    const int32_t* v = s->q + 4 * (s->inc[a] >> 2);
    const int k = s->inc[a] & 3;
    double e1[3], e2[3];
    avm_sub3(s->x + 3 * v[(k + 1) & 3], s->x + 3 * v[k], e1);
    avm_sub3(s->x + 3 * v[(k + 3) & 3], s->x + 3 * v[k], e2);
    const double l = avm_norm3(e1) * avm_norm3(e2);
    if (!(l > 0)) return -1.0;
    avm_cross3(e1, e2, c[n]);
    avm_scale3(c[n], 1.0 / l, c[n]);
    ++n;
  }
  double p_best[3] = {0, 0, 0}, norm_best = INFINITY;
  for (int a = 0; a < n; ++a)
    for (int b = a; b < n; ++b)
      for (int d = b; d < n; ++d) {
        if (a == b && b != d) continue; /* subsets {a} (a = b = d), {a, b} (b = d), {a, b, d} */
        /* Nearest point to the origin on the affine hull of the subset, p = c_a + u (c_b - c_a)
         * + w (c_d - c_a): the 2x2 (or 1x1) normal equations. */
        double u1[3], u2[3], p[3], u = 0, w = 0;
        avm_sub3(c[b], c[a], u1);
        avm_sub3(c[d], c[a], u2);
        const double g11 = avm_dot3(u1, u1), g12 = avm_dot3(u1, u2), g22 = avm_dot3(u2, u2);
        const double r1 = -avm_dot3(c[a], u1), r2 = -avm_dot3(c[a], u2);
        if (a != b && b != d) {
          const double det = g11 * g22 - g12 * g12;
          if (!(fabs(det) > 1e-18)) continue;
          u = (r1 * g22 - r2 * g12) / det;
          w = (g11 * r2 - g12 * r1) / det;
        } else if (a != b) {
          if (!(g11 > 1e-18)) continue;
          u = r1 / g11;
        }
        if (u < -1e-12 || w < -1e-12 || u + w > 1.0 + 1e-12) continue;
        for (int k = 0; k < 3; ++k) p[k] = c[a][k] + u * u1[k] + w * u2[k];
        const double pn = avm_norm3(p);
        if (pn < norm_best) {
          norm_best = pn;
          memcpy(p_best, p, sizeof p_best);
        }
      }
  if (!(norm_best > 1e-12) || !isfinite(norm_best)) return -1.0;
  /* The nearest point of the hull sees every c_j at least as far along it as itself;
   * otherwise the origin is inside the hull (no direction clears every corner). */
  for (int j = 0; j < n; ++j)
    if (avm_dot3(c[j], p_best) < norm_best * norm_best * (1.0 - 1e-9)) return -1.0;
  avm_scale3(p_best, 1.0 / norm_best, best);
  return norm_best;
}

/* Node i's direction where its corners fall below target: the point nearest the current
 * direction on the arc towards best_direction's optimum that reaches target (bisection; the
 * smallest corner sine grows along that arc), or the optimum itself when target is out of
 * reach. Keeps the current direction when the optimum is no better. */
static void turn_direction(const AvmFeOffset* s, size_t i, double target) {
  double* d = s->dir + 3 * i;
  double opt[3];
  const double best = best_direction(s, i, opt);
  const double now = avm_fe_node_margin(s, i, d);
  if (!(best > now)) return;
  if (best <= target) {
    memcpy(d, opt, sizeof opt);
    return;
  }
  double lo = 0.0, hi = 1.0, cand[3];
  for (int it = 0; it < AVM_FE_TURN_STEPS; ++it) {
    const double mid = 0.5 * (lo + hi);
    for (int k = 0; k < 3; ++k) cand[k] = (1.0 - mid) * d[k] + mid * opt[k];
    if (avm_fe_unit3(cand) && avm_fe_node_margin(s, i, cand) >= target)
      hi = mid;
    else
      lo = mid;
  }
  for (int k = 0; k < 3; ++k) cand[k] = (1.0 - hi) * d[k] + hi * opt[k];
  if (avm_fe_unit3(cand)) memcpy(d, cand, sizeof cand);
}

/* Turns the directions of quad v's nodes a step towards the quad's normal (bilinear axes
 * a1 x a2): the Gauss points of a column whose directions splay apart see a twisted column.
 * Each node keeps the step only if its corner margins stay above min(before, floor). */
static void untwist_column(AvmFeOffset* s, const int32_t* v, double floor) {
  double a1[3], a2[3], n[3];
  for (int d = 0; d < 3; ++d) {
    a1[d] = s->x[3 * v[1] + d] + s->x[3 * v[2] + d] - s->x[3 * v[0] + d] - s->x[3 * v[3] + d];
    a2[d] = s->x[3 * v[2] + d] + s->x[3 * v[3] + d] - s->x[3 * v[0] + d] - s->x[3 * v[1] + d];
  }
  avm_cross3(a1, a2, n);
  if (!avm_fe_unit3(n)) return;
  for (int k = 0; k < 4; ++k) {
    double* d = s->dir + 3 * v[k];
    double cand[3];
    for (int j = 0; j < 3; ++j) cand[j] = d[j] + AVM_FE_UNTWIST_STEP * n[j];
    if (!avm_fe_unit3(cand)) continue;
    if (avm_fe_node_margin(s, (size_t)v[k], cand) >= fmin(avm_fe_node_margin(s, (size_t)v[k], d), floor))
      memcpy(d, cand, sizeof cand);
  }
}

size_t avm_fe_mark_thin_failures(const AvmFeOffset* s, double floor, unsigned char* mark) {
  size_t bad = 0;
  if (mark) memset(mark, 0, s->nv);
  for (size_t c = 0; c < s->nq; ++c)
    if (avm_fe_column_jacobian(s, c, AVM_FE_THIN_LIMIT_SCALE) < floor) {
      ++bad;
      if (mark)
        for (int k = 0; k < 4; ++k) mark[s->q[4 * c + k]] = 1;
    }
  return bad;
}

void avm_fe_repair_directions(AvmFeOffset* s, double floor, unsigned char* mark) {
  for (size_t i = 0; i < s->nv; ++i)
    if (mark[i] && avm_fe_node_margin(s, i, s->dir + 3 * i) < floor) turn_direction(s, i, floor + AVM_FE_TURN_MARGIN);
  for (size_t c = 0; c < s->nq; ++c)
    if (avm_fe_column_jacobian(s, c, AVM_FE_THIN_LIMIT_SCALE) < floor) untwist_column(s, s->q + 4 * c, floor);
}

/* Columns around node i become unknown (state 0) after its direction changed. */
static void invalidate(const AvmFeOffset* s, size_t i, unsigned char* state) {
  for (int32_t a = s->inc_start[i]; a < s->inc_start[i + 1]; ++a) state[s->inc[a] >> 2] = 0;
}

/* Column c below floor in the thin limit, from its cached state (1 valid, 2 below) or evaluated
 * when unknown (0). */
static int column_below(const AvmFeOffset* s, size_t c, double floor, unsigned char* state) {
  if (!state[c]) state[c] = avm_fe_column_jacobian(s, c, AVM_FE_THIN_LIMIT_SCALE) < floor ? 2 : 1;
  return state[c] == 2;
}

/* Step 1's repair rounds (AVM_FE_REPAIR_ROUNDS of avm_fe_mark_thin_failures then
 * avm_fe_repair_directions at AVM_FE_DIRECTION_FLOOR), with every column's thin-limit verdict
 * cached and recomputed only after one of its nodes' directions changed: the same moves in the
 * same order, so the same directions, at the cost of the columns near the failing ones instead
 * of every column twice a round. Stops early when a round changes nothing (a fixed point).
 * Returns 0 when out of memory. */
static int repair_rounds(AvmFeOffset* s, unsigned char* mark) {
  unsigned char* state = (unsigned char*)calloc(s->nq + 1, 1);
  if (!state) return 0;
  const double floor = AVM_FE_DIRECTION_FLOOR;
  for (int round = 0; round < AVM_FE_REPAIR_ROUNDS; ++round) {
    memset(mark, 0, s->nv);
    size_t below = 0;
    for (size_t c = 0; c < s->nq; ++c)
      if (column_below(s, c, floor, state)) {
        ++below;
        for (int k = 0; k < 4; ++k) mark[s->q[4 * c + k]] = 1;
      }
    if (below == 0) break;
    int changed = 0;
    for (size_t i = 0; i < s->nv; ++i) {
      if (!mark[i] || !(avm_fe_node_margin(s, i, s->dir + 3 * i) < floor)) continue;
      const double keep[3] = {s->dir[3 * i], s->dir[3 * i + 1], s->dir[3 * i + 2]};
      turn_direction(s, i, floor + AVM_FE_TURN_MARGIN);
      if (memcmp(keep, s->dir + 3 * i, sizeof keep) != 0) invalidate(s, i, state), changed = 1;
    }
    for (size_t c = 0; c < s->nq; ++c) {
      if (!column_below(s, c, floor, state)) continue;
      const int32_t* v = s->q + 4 * c;
      double keep[12];
      for (int k = 0; k < 4; ++k) memcpy(keep + 3 * k, s->dir + 3 * v[k], 3 * sizeof(double));
      untwist_column(s, v, floor);
      for (int k = 0; k < 4; ++k)
        if (memcmp(keep + 3 * k, s->dir + 3 * v[k], 3 * sizeof(double)) != 0) invalidate(s, (size_t)v[k], state), changed = 1;
    }
    if (!changed) break;
  }
  free(state);
  return 1;
}

AvmStatus avm_fe_offset_directions(AvmContext* ctx, AvmFeOffset* s, AvmFeSolidReport* rep, double* scratch,
                                   unsigned char* mark) {
  area_normals(s, s->dir);
  for (size_t i = 0; i < s->nv; ++i)
    if (!avm_fe_unit3(s->dir + 3 * i))
      return avm_fail(ctx, AVM_ERR_NUMERIC,
                      "fe: surface node %zu (%s) has no normal: its quads are degenerate (collapsed to a line or a "
                      "point) or it is unused; the fitted surface is not valid there",
                      i, avm_component_name(s->node_comp[i]));
  /* Corners already folded against the plain area normals: the surface's own defects. */
  for (size_t c = 0; c < s->nq; ++c)
    for (int k = 0; k < 4; ++k) {
      const int32_t* v = s->q + 4 * c;
      rep->tangled_corners += avm_quad_corner_sine(s->x, v, k, s->dir + 3 * v[k]) <= 0.0;
    }
  /* Every node starts at its cone centre, the direction farthest from folding any of its
   * corners (best_direction); where its corners admit none (a fold) the area normal stays. */
  for (size_t i = 0; i < s->nv; ++i) {
    double best[3];
    if (best_direction(s, i, best) > 0.0) memcpy(s->dir + 3 * i, best, sizeof best);
  }
  memcpy(scratch, s->dir, 3 * s->nv * sizeof(double));
  if (!repair_rounds(s, mark))
    return avm_fail(ctx, AVM_ERR_NO_MEMORY, "fe: out of memory for the offset directions");
  for (size_t i = 0; i < s->nv; ++i)
    rep->directions_turned += memcmp(scratch + 3 * i, s->dir + 3 * i, 3 * sizeof(double)) != 0;
  return AVM_OK;
}

double avm_fe_offset_max_tilt_deg(const AvmFeOffset* s, double* scratch) {
  area_normals(s, scratch);
  double worst_cos = 1.0;
  for (size_t i = 0; i < s->nv; ++i)
    if (avm_fe_unit3(scratch + 3 * i)) worst_cos = fmin(worst_cos, avm_dot3(scratch + 3 * i, s->dir + 3 * i));
  return acos(fmax(-1.0, fmin(1.0, worst_cos))) * AVM_DEG;
}

