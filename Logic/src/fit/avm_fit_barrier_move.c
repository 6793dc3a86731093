/* Stage 6 (avm_fit_barrier.c): one Gauss-Seidel step of one node (avm_fit_barrier.h). An interior
 * node (and, with quality_boundary, a leaflet side-column node) moves in the tangent plane of its
 * target surface and back onto it (closest point); a boundary node slides along its target curve
 * (avm_fit_slide.c), so a node that moves lies on its curve exactly. Either move is a line search
 * along the measure's descent direction, accepted by avm_barrier_keeps_valid. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "avm_fit_barrier.h"
#include "avm_internal.h"
#include "avm_quad_metrics.h"
#include "avm_vec3.h"

/* A node takes part in a sweep when a corner of its neighbourhood is invalid or has a sine
 * below 0.5 (an angle outside [30, 150] degrees, the angle bar); this only chooses where to work
 * (every accepted move lowers the measure wherever it is made). Working everywhere would also
 * move nodes whose corners are fine, at a cost in time and in the layout stages 3-4 made. */
static const double kActiveSine = 0.5;
/* Line search: first step as a fraction of the node's mean edge, halved up to kHalvings times. */
static const double kFirstStep = 0.3;
enum { kHalvings = 6 };

int avm_barrier_how_moves(const AvmBarrier* b, size_t i) {
  const uint8_t role = b->s->role[i];
  if (role == AVM_NODE_INTERIOR) return AVM_BARRIER_ON_SURFACE;
  if (!b->slide.node_curve) return AVM_BARRIER_STAYS;
  if (role == AVM_NODE_SIDE) return AVM_BARRIER_ON_SURFACE;
  return role == AVM_NODE_POLYLINE && b->slide.node_curve[i] >= 0 ? AVM_BARRIER_ALONG_CURVE : AVM_BARRIER_STAYS;
}

int avm_barrier_target_normal(const AvmFitState* s, int c, const double p[3], double n[3]) {
  size_t tri = 0;
  double cp[3];
  if (!isfinite(avm_bvh_closest(s->bvh[c], p, cp, &tri))) return 0;
  const double* pts = avm_surface_points(s->surface[c]);
  const int32_t* t = avm_surface_triangles(s->surface[c]) + 3 * tri;
  double e1[3], e2[3];
  avm_sub3(pts + 3 * t[1], pts + 3 * t[0], e1);
  avm_sub3(pts + 3 * t[2], pts + 3 * t[0], e2);
  avm_cross3(e1, e2, n);
  return avm_normalize3(n) > 0;
}

/* Two unit vectors t1, t2 with (t1, t2, n) orthonormal, n unit. */
static void tangent_frame(const double n[3], double t1[3], double t2[3]) {
  const double a[3] = {fabs(n[0]) < 0.6 ? 1.0 : 0.0, fabs(n[0]) < 0.6 ? 0.0 : 1.0, 0.0};
  avm_cross3(n, a, t1);
  avm_normalize3(t1);
  avm_cross3(n, t1, t2);
}

/* b->tn at node i for its current position: its target's normal there, oriented like the mesh. */
static void update_tn(AvmBarrier* b, int32_t i) {
  if (!b->tn) return;
  const int c = b->s->node_component[i];
  double n[3];
  if (!avm_barrier_target_normal(b->s, c, b->s->x + 3 * i, n)) return;
  for (int d = 0; d < 3; ++d) b->tn[3 * i + d] = b->tn_sign[c] * n[d];
}

/* What both moves start from: node i's neighbourhood, its position (and target normal) before the
 * move, and the neighbourhood's evaluation there with the delta the move uses (the untangling one
 * where a corner is invalid or inside a patch). */
typedef struct Trial {
  int32_t ring[AVM_BARRIER_MAX_RING];
  int n;
  double keep[3], tn_keep[3];
  double delta;
  AvmBarrierHood h0, h1;
} Trial;

static int trial_begin(const AvmBarrier* b, int32_t i, int free_move, Trial* t) {
  t->n = avm_barrier_ring(b, i, t->ring);
  if (t->n < 0) return 0;
  memcpy(t->keep, b->s->x + 3 * i, sizeof t->keep);
  memset(t->tn_keep, 0, sizeof t->tn_keep);
  if (b->tn) memcpy(t->tn_keep, b->tn + 3 * i, sizeof t->tn_keep);
  if (!avm_barrier_evaluate(b, t->ring, t->n, AVM_BARRIER_DELTA_VALID, &t->h0)) return 0;
  t->delta = t->h0.invalid || free_move ? AVM_BARRIER_DELTA_UNTANGLE : AVM_BARRIER_DELTA_VALID;
  if (t->delta != AVM_BARRIER_DELTA_VALID) avm_barrier_evaluate(b, t->ring, t->n, t->delta, &t->h0);
  return 1;
}

/* Node i back where the trial began. */
static void trial_restore(AvmBarrier* b, int32_t i, const Trial* t) {
  memcpy(b->s->x + 3 * i, t->keep, sizeof t->keep);
  if (b->tn) memcpy(b->tn + 3 * i, t->tn_keep, sizeof t->tn_keep);
}

/* Node i's current position judged against the trial's start: the measure drops (unless
 * no_drop_needed) and the acceptance test passes. Accepted, the neighbourhood joins the next sweep. */
static int trial_accept(AvmBarrier* b, Trial* t, int no_drop_needed, int onto_surface, int free_move) {
  if (!avm_barrier_evaluate(b, t->ring, t->n, t->delta, &t->h1)) return 0;
  if (!(no_drop_needed || t->h1.measure < t->h0.measure - 1e-12 * fabs(t->h0.measure))) return 0;
  if (!avm_barrier_keeps_valid(&t->h0, &t->h1, onto_surface, free_move)) return 0;
  for (int r = 0; r < t->n; ++r) b->active[t->ring[r]] = 1;
  return 1;
}

/* Mean length of node i's edges with i at p. */
static double mean_edge(const AvmFitState* s, int32_t i, const double p[3]) {
  double len = 0;
  const int32_t nb = s->nbr_offset[i], ne = s->nbr_offset[i + 1];
  for (int32_t j = nb; j < ne; ++j) len += avm_dist3(s->x + 3 * s->nbr[j], p) / (double)(ne - nb);
  return len;
}

/* The sampled search of a node on its surface where the line search found nothing: points of the
 * surface around centre (kRings rings of kDirections points in the target's tangent plane there, at
 * kRingRadius[r] of the node's mean edge, each put back on the surface by its closest point), judged
 * by the acceptance test against the trial's start. reach (a node off its surface): any point that
 * passes goes, the one with the largest smallest margin (then the lowest measure); otherwise
 * (untangling: the neighbourhood has an invalid corner) only a point that raises the smallest margin,
 * the largest rise: Knupp's and Escobar's untangling as a max-min of the corners' signed areas in the
 * tangent plane, under the same guarantee. Returns 1 when the node moved (and leaves it there). */
enum { kDirections = 8, kRings = 4 };
static const double kRingRadius[kRings] = {0.0625, 0.125, 0.25, 0.5};

static int sampled_move(AvmBarrier* b, int32_t i, Trial* t, const double centre[3], int reach, int free_move) {
  AvmFitState* s = b->s;
  const int c = s->node_component[i];
  double* xi = s->x + 3 * i;
  double nrm[3], t1[3], t2[3];
  if (!avm_barrier_target_normal(s, c, centre, nrm)) return 0;
  tangent_frame(nrm, t1, t2);
  const double len = mean_edge(s, i, t->keep);
  if (!(len > 0)) return 0;
  double best[3], best_tn[3] = {0, 0, 0}, best_worst = reach ? -INFINITY : t->h0.worst, best_measure = INFINITY;
  int found = 0;
  for (int r = reach ? -1 : 0; r < kRings; ++r)
    for (int k = 0; k < (r < 0 ? 1 : kDirections); ++k) {
      double p[3];
      const double a = (k + 0.5 * (r & 1)) * (2.0 * AVM_PI / kDirections), rad = r < 0 ? 0.0 : kRingRadius[r] * len;
      for (int d = 0; d < 3; ++d) p[d] = centre[d] + rad * (cos(a) * t1[d] + sin(a) * t2[d]);
      avm_bvh_closest(s->bvh[c], p, xi, NULL);
      update_tn(b, i);
      if (!avm_barrier_evaluate(b, t->ring, t->n, t->delta, &t->h1)) continue;
      if (!avm_barrier_keeps_valid(&t->h0, &t->h1, reach, free_move)) continue;
      const int better = t->h1.worst > best_worst + 1e-12 ||
                         (reach && t->h1.worst >= best_worst - 1e-12 && t->h1.measure < best_measure);
      if (!better) continue;
      found = 1, best_worst = t->h1.worst, best_measure = t->h1.measure;
      memcpy(best, xi, sizeof best);
      if (b->tn) memcpy(best_tn, b->tn + 3 * i, sizeof best_tn);
    }
  if (!found) {
    trial_restore(b, i, t);
    return 0;
  }
  memcpy(xi, best, sizeof best);
  if (b->tn) memcpy(b->tn + 3 * i, best_tn, sizeof best_tn);
  for (int r = 0; r < t->n; ++r) b->active[t->ring[r]] = 1;
  return 1;
}

/* A node off its surface that no surface point may take yet: the largest step towards its closest
 * point cp (halved from the whole way) that passes the acceptance test, so that it gets nearer and its
 * neighbours, moving in later sweeps, may make room for the rest. Returns 1 when it moved. */
static int step_towards(AvmBarrier* b, int32_t i, Trial* t, const double cp[3], int free_move) {
  double* xi = b->s->x + 3 * i;
  double f = 0.5;
  for (int k = 0; k < kHalvings; ++k, f *= 0.5) {
    for (int d = 0; d < 3; ++d) xi[d] = t->keep[d] + f * (cp[d] - t->keep[d]);
    update_tn(b, i);
    if (trial_accept(b, t, 1, 0, free_move)) return 1;
  }
  trial_restore(b, i, t);
  return 0;
}

/* Node i on its surface: onto it when it is off it, then a line search along the measure's
 * descent direction in the target's tangent plane, each trial point put back on the surface
 * (closest point). */
static int move_on_surface(AvmBarrier* b, int32_t i, int free_move) {
  AvmFitState* s = b->s;
  Trial t;
  if (!trial_begin(b, i, free_move, &t)) return 0;
  const int c = s->node_component[i];
  double* xi = s->x + 3 * i;
  int moved = 0;
  double cp[3];
  /* A node off its surface (stage 5 leaves nodes off it where its corner barrier stopped them; the
   * leaflets' side-column nodes, placed by interpolation, need not be on it) goes onto it at a point of
   * its surface that passes the acceptance test, whatever the measure: the closest point, else a line
   * search point below, else the best of the sampled points around the closest one (sampled_move);
   * failing all, it steps as far towards the closest point as the test allows (step_towards). */
  int off = avm_bvh_closest(s->bvh[c], xi, cp, NULL) > 1e-9;
  if (off) {
    memcpy(xi, cp, sizeof cp);
    update_tn(b, i);
    if (avm_barrier_evaluate(b, t.ring, t.n, t.delta, &t.h1) && avm_barrier_keeps_valid(&t.h0, &t.h1, 1, free_move)) {
      t.h0 = t.h1, moved = 1, off = 0;
      memcpy(t.keep, xi, sizeof t.keep);
      if (b->tn) memcpy(t.tn_keep, b->tn + 3 * i, sizeof t.tn_keep);
    } else {
      trial_restore(b, i, &t);
    }
  }
  double nrm[3], t1[3], t2[3];
  if (!avm_barrier_target_normal(s, c, xi, nrm)) return moved;
  tangent_frame(nrm, t1, t2);
  const double len = mean_edge(s, i, t.keep);
  if (!(len > 0)) return moved;
  /* forward differences of the measure in the tangent plane (no projection: a gradient only) */
  const double fd = 1e-4 * len;
  double g[2];
  for (int axis = 0; axis < 2; ++axis) {
    const double* e = axis ? t2 : t1;
    for (int d = 0; d < 3; ++d) xi[d] = t.keep[d] + fd * e[d];
    update_tn(b, i);
    avm_barrier_evaluate(b, t.ring, t.n, t.delta, &t.h1);
    g[axis] = (t.h1.measure - t.h0.measure) / fd;
  }
  trial_restore(b, i, &t);
  const double gl = sqrt(g[0] * g[0] + g[1] * g[1]);
  if (gl > 0 && isfinite(gl)) {
    double dir[3];
    for (int d = 0; d < 3; ++d) dir[d] = -(g[0] * t1[d] + g[1] * t2[d]) / gl;
    double step = kFirstStep * len;
    for (int k = 0; k <= kHalvings; ++k, step *= 0.5) {
      double p[3];
      for (int d = 0; d < 3; ++d) p[d] = t.keep[d] + step * dir[d];
      avm_bvh_closest(s->bvh[c], p, xi, NULL);
      update_tn(b, i);
      if (trial_accept(b, &t, off, off, free_move)) return 1;
    }
    trial_restore(b, i, &t);
  }
  /* still off: another point of the surface around the closest one, else a step nearer; on it, with an
   * invalid corner in the neighbourhood that the descent could not help: the max-min search of its
   * smallest margin */
  if (off) return sampled_move(b, i, &t, cp, 1, free_move) || step_towards(b, i, &t, cp, free_move);
  if (!free_move && t.h0.invalid > 0 && sampled_move(b, i, &t, t.keep, 0, 0)) return 1;
  return moved;
}

/* Boundary node i along its curve c (1-D, arc length u): the measure's central difference in u
 * gives the direction, then a line search of points on the curve itself. */
static int move_along_curve(AvmBarrier* b, int32_t i, const AvmFitCurve* c, int free_move) {
  AvmFitState* s = b->s;
  Trial t;
  if (!trial_begin(b, i, free_move, &t)) return 0;
  double* xi = s->x + 3 * i;
  const double len = mean_edge(s, i, t.keep);
  if (!(len > 0)) return 0;
  const double u0 = avm_fit_curve_param_of_point(c, t.keep), fd = 1e-4 * len;
  double m[2];
  for (int side = 0; side < 2; ++side) {
    avm_fit_curve_eval(c, u0 + (side ? fd : -fd), xi);
    update_tn(b, i);
    avm_barrier_evaluate(b, t.ring, t.n, t.delta, &t.h1);
    m[side] = t.h1.measure;
  }
  trial_restore(b, i, &t);
  if (!(m[0] != m[1]) || !isfinite(m[0] - m[1])) return 0;
  const double dir = m[1] < m[0] ? 1.0 : -1.0;
  double step = kFirstStep * len;
  for (int k = 0; k <= kHalvings; ++k, step *= 0.5) {
    avm_fit_curve_eval(c, u0 + dir * step, xi);
    update_tn(b, i);
    if (trial_accept(b, &t, 0, 0, free_move)) return 1;
  }
  trial_restore(b, i, &t);
  return 0;
}

int avm_barrier_move(AvmBarrier* b, int32_t i, int how, int free_move) {
  if (how == AVM_BARRIER_ON_SURFACE) return move_on_surface(b, i, free_move);
  if (how == AVM_BARRIER_ALONG_CURVE) return move_along_curve(b, i, &b->slide.curve[b->slide.node_curve[i]], free_move);
  return 0;
}

/* Aspect ratio of a quad as Verdict defines it, Lmax (L0 + L1 + L2 + L3) / (4 A), with A the area
 * of the planar quad spanned by the diagonals (half their cross product): 1 for a square,
 * (r + 1) / 2 for a rectangle of side ratio r (the bar's 1.5 at r = 2). It only chooses where the
 * sweeps work, so the planar area is close enough for a non-planar quad. */
static double quad_aspect(const double* x, const int32_t* q) {
  double lmax = 0, sum = 0, d[3];
  for (int k = 0; k < 4; ++k) {
    const double l = avm_dist3(x + 3 * q[k], x + 3 * q[(k + 1) & 3]);
    sum += l, lmax = l > lmax ? l : lmax;
  }
  avm_quad_diagonal_cross(x, q, d);
  const double area = 0.5 * avm_norm3(d);
  return area > 0 ? lmax * sum / (4.0 * area) : INFINITY;
}

int avm_barrier_needs_work(const AvmBarrier* b, int32_t i) {
  int32_t ring[AVM_BARRIER_MAX_RING];
  const int n = avm_barrier_ring(b, i, ring);
  AvmBarrierHood h;
  if (n < 0 || !avm_barrier_evaluate(b, ring, n, AVM_BARRIER_DELTA_VALID, &h)) return 0;
  const AvmFitState* s = b->s;
  if (avm_barrier_how_moves(b, (size_t)i) == AVM_BARRIER_ON_SURFACE &&
      avm_bvh_closest(s->bvh[s->node_component[i]], s->x + 3 * i, NULL, NULL) > 1e-9)
    return 1;
  if (h.invalid > 0 || h.worst < kActiveSine - AVM_QUAD_FOLD_MARGIN) return 1;
  if (!s->params->quality_aspect) return 0;
  for (int32_t a = b->nq_off[i]; a < b->nq_off[i + 1]; ++a)
    if (quad_aspect(s->x, s->quads + 4 * b->nq[a]) > AVM_FIT_ASPECT_MEDIAN) return 1;
  return 0;
}
