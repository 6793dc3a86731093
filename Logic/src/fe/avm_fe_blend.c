/* Step 3 of the solid offset: the directions at the scale of the thickness, blended from the
 * cone-centre directions (see avm_fe_blend_directions in avm_fe_offset.h). */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "avm_fe_offset.h"
#include "avm_quad_metrics.h"
#include "avm_vec3.h"

/* The smooth normal of node i: the sum of the vector areas of the quads of its component whose
 * centre lies within R = radius + (farthest incident quad centre) of x_i, reached through shared
 * nodes, weighted by the compact kernel (1 - (r / R)^2)^2. The solid's far face x + t n sees the
 * surface at the scale t: a crease narrower than the thickness is averaged over, so the columns
 * on its concave side turn gradually instead of crossing. Returns 0 when the sum vanishes. */
static int smooth_normal(const AvmFeOffset* s, size_t i, double radius, const double* centre, const double* area,
                         int32_t* stamp, int32_t* queue, double n[3]) {
  const double* xi = s->x + 3 * i;
  double reach = 0.0;
  int32_t head = 0, tail = 0;
  for (int32_t a = s->inc_start[i]; a < s->inc_start[i + 1]; ++a) {
    const int32_t c = s->inc[a] >> 2;
    reach = fmax(reach, avm_dist3(centre + 3 * c, xi));
    if (stamp[c] != (int32_t)i) {
      stamp[c] = (int32_t)i;
      queue[tail++] = c;
    }
  }
  const double R = radius + reach * (1.0 + 1e-9);
  n[0] = n[1] = n[2] = 0.0;
  while (head < tail) {
    const int32_t c = queue[head++];
    const double r = avm_dist3(centre + 3 * c, xi) / R;
    const double w = (1.0 - r * r) * (1.0 - r * r);
    for (int d = 0; d < 3; ++d) n[d] += w * area[3 * c + d];
    const int32_t* v = s->q + 4 * c;
    for (int k = 0; k < 4; ++k)
      for (int32_t a = s->inc_start[v[k]]; a < s->inc_start[v[k] + 1]; ++a) {
        const int32_t nb = s->inc[a] >> 2;
        if (stamp[nb] == (int32_t)i) continue;
        stamp[nb] = (int32_t)i;
        if (avm_dist3(centre + 3 * nb, xi) < R && tail < (int32_t)s->nq) queue[tail++] = nb;
      }
  }
  return avm_fe_unit3(n);
}

/* Counts node i's corners whose sine about its smooth normal n is not positive: seen at the scale
 * of the thickness (the scale the solid's far face sees) the surface doubles back there, so no
 * direction field smooth at that scale grows a valid column from that corner, and the thickness
 * must give way. The worst corner's cell is kept for the messages. */
static void doubled_back(const AvmFeOffset* s, size_t i, const double n[3], AvmFeSolidReport* rep) {
  for (int32_t a = s->inc_start[i]; a < s->inc_start[i + 1]; ++a) {
    const double m = avm_quad_corner_sine(s->x, s->q + 4 * (s->inc[a] >> 2), s->inc[a] & 3, n);
    if (m > 0.0) continue;
    if (rep->doubled_back_corners++ == 0 || m < rep->doubled_back_sine) {
      rep->doubled_back_sine = m;
      rep->doubled_back_cell = s->inc[a] >> 2;
    }
  }
}

/* Direction between the safe direction d0 (weight 1 - alpha) and the smooth normal ns. */
static int blend(const double* d0, const double* ns, double alpha, double out[3]) {
  for (int d = 0; d < 3; ++d) out[d] = (1.0 - alpha) * d0[d] + alpha * ns[d];
  return avm_fe_unit3(out);
}

/* The largest alpha in [0, hi] whose blend keeps node i's corner margin at least need: the
 * smallest corner sine min_j c_j . v / |v| of v = (1 - alpha) d0 + alpha ns is the minimum of
 * linear functions minus need |v| (convex), so the alphas that keep it are an interval from 0
 * and bisection finds its end. */
static double largest_alpha(const AvmFeOffset* s, size_t i, const double* d0, const double* ns, double need, double hi) {
  double v[3];
  if (blend(d0, ns, hi, v) && avm_fe_node_margin(s, i, v) >= need) return hi;
  double lo = 0.0;
  for (int it = 0; it < AVM_FE_BLEND_STEPS; ++it) {
    const double mid = 0.5 * (lo + hi);
    if (blend(d0, ns, mid, v) && avm_fe_node_margin(s, i, v) >= need)
      lo = mid;
    else
      hi = mid;
  }
  return lo;
}

/* The weights graded like the thickness: a node blends at most one unit of weight per
 * AVM_FE_BLEND_GRADE nominal thicknesses more than a neighbour, so the directions turn from a
 * node held at its safe direction to its neighbours' smooth normals over that length and not
 * across one edge (which folds the columns between them at a small thickness). Lowering a
 * weight keeps a node's corners valid (the valid weights are an interval from 0). */
static void grade_weights(const AvmFeOffset* s, double* alpha) {
  for (int pass = 0; pass < AVM_FE_GRADE_PASSES; ++pass) {
    int changed = 0;
    for (size_t c = 0; c < s->nq; ++c) {
      const int32_t* v = s->q + 4 * c;
      const double per_mm = 1.0 / (AVM_FE_BLEND_GRADE * s->nominal[s->node_comp[v[0]]]);
      for (int k = 0; k < 4; ++k) {
        const int32_t a = v[k], b = v[(k + 1) & 3];
        const double slack = per_mm * avm_dist3(s->x + 3 * a, s->x + 3 * b);
        if (alpha[a] > alpha[b] + slack) alpha[a] = alpha[b] + slack, changed = 1;
        if (alpha[b] > alpha[a] + slack) alpha[b] = alpha[a] + slack, changed = 1;
      }
    }
    if (!changed) break;
  }
}

AvmStatus avm_fe_blend_directions(AvmContext* ctx, AvmFeOffset* s, AvmFeSolidReport* rep) {
  const size_t nv = s->nv, nq = s->nq;
  double* centre = (double*)malloc(3 * nq * sizeof(double) + 1);
  double* area = (double*)malloc(3 * nq * sizeof(double) + 1);
  double* d0 = (double*)malloc(3 * nv * sizeof(double) + 1);
  double* ns = (double*)malloc(3 * nv * sizeof(double) + 1);
  double* alpha = (double*)malloc(nv * sizeof(double) + 1);
  double* thin0 = (double*)malloc(nq * sizeof(double) + 1);
  int32_t* stamp = (int32_t*)malloc(nq * sizeof(int32_t) + 1);
  int32_t* queue = (int32_t*)malloc(nq * sizeof(int32_t) + 1);
  if (!centre || !area || !d0 || !ns || !alpha || !thin0 || !stamp || !queue) {
    free(centre), free(area), free(d0), free(ns), free(alpha), free(thin0), free(stamp), free(queue);
    return avm_fail(ctx, AVM_ERR_NO_MEMORY, "fe: out of memory for the offset directions");
  }
  for (size_t c = 0; c < nq; ++c) {
    const int32_t* v = s->q + 4 * c;
    for (int d = 0; d < 3; ++d)
      centre[3 * c + d] = 0.25 * (s->x[3 * v[0] + d] + s->x[3 * v[1] + d] + s->x[3 * v[2] + d] + s->x[3 * v[3] + d]);
    avm_quad_diagonal_cross(s->x, v, area + 3 * c);
    stamp[c] = -1;
    thin0[c] = avm_fe_column_jacobian(s, c, AVM_FE_THIN_LIMIT_SCALE);
  }
  memcpy(d0, s->dir, 3 * nv * sizeof(double));
  /* Each node: as far towards its smooth normal as its own corners allow. */
  for (size_t i = 0; i < nv; ++i) {
    const double radius = AVM_FE_NORMAL_RADIUS * s->nominal[s->node_comp[i]];
    alpha[i] = 0.0;
    if (!smooth_normal(s, i, radius, centre, area, stamp, queue, ns + 3 * i)) {
      memcpy(ns + 3 * i, d0 + 3 * i, 3 * sizeof(double));
      continue;
    }
    doubled_back(s, i, ns + 3 * i, rep);
    const double need = fmin(AVM_FE_BLEND_FLOOR, 0.5 * avm_fe_node_margin(s, i, d0 + 3 * i));
    if (need > 0.0) alpha[i] = largest_alpha(s, i, d0 + 3 * i, ns + 3 * i, need, 1.0);
  }
  /* Columns: the thin limit at every solver point (the four directions together can twist a
   * column whose corners are each fine) at least min(AVM_FE_BLEND_FLOOR, half of what the
   * safe directions gave); where not, the column's nodes halve their weights, and the weights are graded again. */
  for (int round = 0; round <= AVM_FE_BLEND_ROUNDS; ++round) {
    grade_weights(s, alpha);
    for (size_t i = 0; i < nv; ++i) blend(d0 + 3 * i, ns + 3 * i, alpha[i], s->dir + 3 * i);
    size_t failing = 0;
    for (size_t c = 0; c < nq; ++c) {
      const double need = fmin(AVM_FE_BLEND_FLOOR, 0.5 * thin0[c]);
      if (avm_fe_column_jacobian(s, c, AVM_FE_THIN_LIMIT_SCALE) >= need) continue;
      ++failing;
      /* After the last round a failing column's nodes take their safe directions outright. */
      for (int k = 0; k < 4; ++k) {
        const int32_t v = s->q[4 * c + k];
        alpha[v] = round < AVM_FE_BLEND_ROUNDS ? 0.5 * alpha[v] : 0.0;
        if (round == AVM_FE_BLEND_ROUNDS) memcpy(s->dir + 3 * v, d0 + 3 * v, 3 * sizeof(double));
      }
    }
    if (!failing) break;
  }
  for (size_t i = 0; i < nv; ++i) rep->directions_limited += alpha[i] < 1.0;
  free(centre), free(area), free(d0), free(ns), free(alpha), free(thin0), free(stamp), free(queue);
  return AVM_OK;
}

/* Smallest scaled Jacobian at the solver points of the columns around node i, at their applied
 * thickness. */
static double around(const AvmFeOffset* s, size_t i) {
  double worst = INFINITY;
  for (int32_t a = s->inc_start[i]; a < s->inc_start[i + 1]; ++a)
    worst = fmin(worst, avm_fe_column_jacobian(s, (size_t)(s->inc[a] >> 2), 1.0));
  return worst;
}

void avm_fe_search_directions(AvmFeOffset* s, const unsigned char* mark) {
  static const double kStep[] = {0.35, 0.17, 0.09, 0.04, 0.02}; /* tangent of the tilt tried */
  for (int sweep = 0; sweep < AVM_FE_SEARCH_SWEEPS; ++sweep)
    for (size_t i = 0; i < s->nv; ++i) {
      if (!mark[i]) continue;
      double* d = s->dir + 3 * i;
      double best = around(s, i);
      for (size_t k = 0; k < sizeof kStep / sizeof kStep[0]; ++k)
        for (int moved = 1, tries = 0; moved && tries < 4; ++tries) {
          moved = 0;
          double t1[3], t2[3], a[3] = {1, 0, 0};
          if (fabs(d[0]) > 0.8) a[0] = 0, a[1] = 1;
          avm_cross3(d, a, t1);
          avm_normalize3(t1);
          avm_cross3(d, t1, t2);
          const double keep[3] = {d[0], d[1], d[2]};
          for (int c = 0; c < 4 && !moved; ++c) {
            const double* t = c < 2 ? t1 : t2;
            const double sign = (c & 1) ? -1.0 : 1.0;
            for (int j = 0; j < 3; ++j) d[j] = keep[j] + sign * kStep[k] * t[j];
            if (avm_fe_unit3(d) && avm_fe_node_margin(s, i, d) >= AVM_FE_SEARCH_FLOOR) {
              const double now = around(s, i);
              if (now > best + 1e-9) {
                best = now;
                moved = 1;
                continue;
              }
            }
            memcpy(d, keep, sizeof keep);
          }
        }
    }
}
