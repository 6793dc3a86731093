/* Stage 5 of Algorithm 1 (avm_fit.h): the final projection of every non-polyline node onto
 * its target surface along its mesh normal, after rounds of tangential relaxation, and the
 * local repairs that follow it (inverted quads, small angles, corners tangled against the node
 * directions). Every repair move is to a point on the target surface, so every non-polyline node
 * ends on it; the quads left inverted are marked for stage 6 (s->unresolved). Over 600 lines: the
 * corner barrier's surface reach (settle_off_surface, reach_surfaces) shares the repairs' candidate
 * search and projection, which a split would have to export. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "avm_fit_internal.h"
#include "avm_quad_metrics.h"
#include "avm_internal.h"
#include "avm_parallel.h"
#include "avm_vec3.h"

/* ---- settings of the repairs, each with its reason ---- */
/* Scaled Jacobian below which the fold repair works on a quad: a margin above 0 (inverted). */
static const double kRepairQuality = 0.1;
/* Corner angle below which the angle repair works on a quad: the quality goal is a minimum
 * angle >= 30 degrees (Verdict), with one degree of margin. */
static const double kAngleTarget = 31.0;
/* Angle above which the angle repair stops counting a raise as a gain (no trade of a far
 * quad's corner for one that already is fine). */
static const double kAngleCap = 45.0;
/* The angle repair scores a valid quad by min(smallest angle, asin(repair quality) +
 * kAngleSlack) degrees, so that it cannot buy small-angle gains with nearly straight or
 * warped corners (for a planar quad a largest angle of 165 degrees counts as a smallest of
 * 30; a scaled Jacobian below sin 15 degrees as below 30). */
static const double kAngleSlack = 15.0;
/* Corner margin (sine about the node directions) below which the tangle repair works on a
 * quad: what a solid offset along those directions needs to stay unfolded. */
static const double kTangleTarget = 0.05;
/* Gauss-Seidel passes of one repair: it stops earlier when no quad fails or no move helps. */
enum { kRepairPasses = 30 };
/* Passes of the last resort (surface points towards stage 4) and of its neighbour search: each
 * pass only handles what the one before could not. */
enum { kStepBackPasses = 4, kSettleNeighbourPasses = 3 };
/* Smoothing passes of the reference normals (a quad folded in stage 4 is judged against
 * its neighbourhood) and of the node directions (as the solid offset smooths them). */
enum { kRefSmoothing = 2, kDirSmoothing = 4 };
/* Candidates of the local search (search_node): steps a towards a neighbour mean, and
 * tangential radii as fractions of the node's mean edge: small ones for a repair, a wider
 * and finer set for the last resort of the fold repair. */
static const double kAlpha[4] = {0.25, 0.5, 0.75, 1.0};
static const double kRadius[3] = {0.1, 0.25, 0.5};
static const double kWideRadius[8] = {0.03, 0.06, 0.1, 0.17, 0.25, 0.35, 0.5, 0.7};

/* Projection of p (a node of component c) onto S_c along the line p + t n: the hit with
 * the smallest |t|, when it is not much farther than the closest point (|t| <= 2 d + 0.5
 * mm, d the closest-point distance); otherwise, and when the line misses (near the
 * surface's border), the closest point. The result lies on S_c either way. Returns 1 for
 * a line hit, 0 for the closest-point fallback. */
static int project_point(const AvmFitState* s, int c, const double p[3], const double n[3], double out[3]) {
  double cp[3];
  if (n[0] != 0 || n[1] != 0 || n[2] != 0) {
    /* a hit within 0.5 mm is always accepted (0.5 <= 2 d + 0.5); only a farther one needs d */
    double t = avm_bvh_line_hit(s->bvh[c], p, n, 0.5, out, NULL);
    if (isfinite(t)) return 1;
    double dist = avm_bvh_closest(s->bvh[c], p, cp, NULL);
    t = avm_bvh_line_hit(s->bvh[c], p, n, 2.0 * dist + 0.5, out, NULL);
    if (isfinite(t)) return 1;
  } else {
    avm_bvh_closest(s->bvh[c], p, cp, NULL);
  }
  memcpy(out, cp, sizeof cp);
  return 0;
}

/* Quality of quad q at x for the repair: the smaller of Verdict's scaled Jacobian (corner
 * sines about the quad's own diagonal normal) and the corner sines about the quad's
 * reference normal ref_n (negative for a quad flipped over as a whole; continuous, so that
 * the repair sees progress while unfolding it). A quad inverted by Verdict's measure scores
 * its scaled Jacobian - 2, below every valid one, so that no repair move trades a valid
 * quad for a better corner elsewhere. */
static double quad_repair_quality(const double* x, const int32_t* quad, const double* ref_n) {
  double n[3];
  avm_quad_diagonal_normal(x, quad, n);
  double own = avm_quad_min_corner_sine(x, quad, n), ref = avm_quad_min_corner_sine(x, quad, ref_n);
  if (own <= 0) return own - 2.0; /* Verdict-inverted: below every quad that is only tilted */
  return own < ref ? own : ref;
}

/* A quad counts as inverted when Verdict's scaled Jacobian (about its own normal) is <= 0
 * or that normal has turned against its reference normal (flipped over as a whole). */
static int quad_valid(const double* x, const int32_t* quad, const double* ref_n) {
  double n[3];
  avm_quad_diagonal_normal(x, quad, n);
  return n[0] * ref_n[0] + n[1] * ref_n[1] + n[2] * ref_n[2] > 0 && avm_quad_min_corner_sine(x, quad, n) > 0;
}

/* Smallest corner angle of quad q at x, degrees (Verdict's quad minimum angle). */
static double quad_min_angle_deg(const double* x, const int32_t* q) {
  double lo, hi;
  avm_quad_angle_range(x, q, &lo, &hi);
  return lo;
}

/* What a local search of stage 5 raises: REPAIR_FOLDS the repair quality of a node's quads
 * (quad_repair_quality), REPAIR_ANGLES their smallest corner angle (with kAngleSlack,
 * capped at kAngleCap) while every one of them stays valid (quad_valid), REPAIR_TANGLES
 * their corner margin about the node directions while none falls under 30 degrees. */
typedef enum { REPAIR_FOLDS = 0, REPAIR_ANGLES = 1, REPAIR_TANGLES = 2 } RepairGoal;

static double quad_score(RepairGoal goal, const double* x, const int32_t* quad, const double* ref_n,
                         const double* dirs) {
  if (goal == REPAIR_FOLDS) return quad_repair_quality(x, quad, ref_n);
  if (!quad_valid(x, quad, ref_n)) return -1000.0;
  if (goal == REPAIR_TANGLES) { /* a quad falling under 30 degrees costs more than any margin gain */
    double m = avm_quad_min_corner_sine_nodes(x, quad, dirs);
    return (m < kTangleTarget ? m : kTangleTarget) - (quad_min_angle_deg(x, quad) < 30.0 ? 3.0 : 0.0);
  }
  double lo, hi, sj = quad_repair_quality(x, quad, ref_n);
  avm_quad_angle_range(x, quad, &lo, &hi);
  double a = asin(sj > 1 ? 1 : sj) * AVM_DEG + kAngleSlack;
  if (lo < a) a = lo;
  return a < kAngleCap ? a : kAngleCap;
}

/* The smallest quad_score of the quads of node i. */
static double node_score(const AvmFitState* s, RepairGoal goal, int32_t i, const double* ref_normal,
                         const int32_t* nq_off, const int32_t* nq) {
  double best = INFINITY;
  for (int32_t k = nq_off[i]; k < nq_off[i + 1]; ++k) {
    double v = quad_score(goal, s->x, s->quads + 4 * nq[k], ref_normal + 3 * nq[k], s->dirs);
    if (v < best) best = v;
  }
  return best;
}

/* One local search of stage 5 on movable node i: candidate positions on its surface are
 * the projections (line along the node's mesh normal mn_i, and closest point) of
 * x + a (m - x), m the mean of the node's neighbours or the position whose offsets to the
 * neighbours are the stage-4 ones on average, a in {0.25, 0.5, 0.75, 1}, and the line
 * projections of 8 tangential directions x 3 radii (fractions of the mean edge; wide: 16
 * directions x 8 radii up to 0.7); the node moves to the candidate with the highest node_score
 * when that beats its current one. Every candidate lies on the target surface. Returns 1 when
 * the node moved. */
static int search_node_to(AvmFitState* s, RepairGoal goal, int32_t i, const double* mn, const double* ref_normal,
                          const int32_t* nq_off, const int32_t* nq, int wide, int reach) {
  double* xi = s->x + 3 * i;
  const int c = s->node_component[i];
  double keep[3], best[3], best_score = reach ? -INFINITY : node_score(s, goal, i, ref_normal, nq_off, nq);
  memcpy(keep, xi, sizeof keep);
  memcpy(best, keep, sizeof best);
  for (int mode = 0; mode < 2 * reach; ++mode) { /* reach: the node's own projections too */
    double cand[3];
    if (mode == 0)
      project_point(s, c, keep, mn + 3 * i, cand);
    else
      avm_bvh_closest(s->bvh[c], keep, cand, NULL);
    memcpy(xi, cand, sizeof cand);
    if (!avm_fit_guard_move_ok(s, s->x, i)) continue;
    double score = node_score(s, goal, i, ref_normal, nq_off, nq);
    if (score > best_score + 1e-9) best_score = score, memcpy(best, cand, sizeof best);
  }
  double m[2][3] = {{0, 0, 0}, {0, 0, 0}};
  int32_t b = s->nbr_offset[i], e = s->nbr_offset[i + 1];
  if (e == b) return 0;
  for (int32_t j = b; j < e; ++j)
    for (int d = 0; d < 3; ++d) {
      const int32_t nj = s->nbr[j];
      m[0][d] += s->x[3 * nj + d] / (double)(e - b);
      m[1][d] += (s->x[3 * nj + d] + s->x_ref[3 * i + d] - s->x_ref[3 * nj + d]) / (double)(e - b);
    }
  for (int a = 0; a < 8; ++a)
    for (int mode = 0; mode < 2; ++mode) {
      double p[3], cand[3];
      const double* target = m[a / 4];
      for (int d = 0; d < 3; ++d) p[d] = keep[d] + kAlpha[a % 4] * (target[d] - keep[d]);
      if (mode == 0)
        project_point(s, c, p, mn + 3 * i, cand);
      else
        avm_bvh_closest(s->bvh[c], p, cand, NULL);
      memcpy(xi, cand, sizeof cand);
      if (!avm_fit_guard_move_ok(s, s->x, i)) continue; /* the corner barrier (a no-op without it) */
      double score = node_score(s, goal, i, ref_normal, nq_off, nq);
      if (score > best_score + 1e-9) best_score = score, memcpy(best, cand, sizeof best);
    }
  double h = 0, t1[3], t2[3];
  const double* nn = mn + 3 * i;
  for (int32_t j = b; j < e; ++j) {
    const double* xj = s->x + 3 * s->nbr[j];
    h += sqrt((xj[0] - keep[0]) * (xj[0] - keep[0]) + (xj[1] - keep[1]) * (xj[1] - keep[1]) +
              (xj[2] - keep[2]) * (xj[2] - keep[2])) / (double)(e - b);
  }
  int ax = fabs(nn[0]) < fabs(nn[1]) ? (fabs(nn[0]) < fabs(nn[2]) ? 0 : 2) : (fabs(nn[1]) < fabs(nn[2]) ? 1 : 2);
  double ea[3] = {0, 0, 0};
  ea[ax] = 1;
  avm_cross3(nn, ea, t1);
  double l1 = avm_norm3(t1);
  for (int d = 0; d < 3; ++d) t1[d] = l1 > 0 ? t1[d] / l1 : 0;
  avm_cross3(nn, t1, t2);
  const int n_radii = wide ? 8 : 3, n_dirs = wide ? 16 : 8;
  for (int rr = 0; rr < n_radii && h > 0 && l1 > 0; ++rr)
    for (int dir = 0; dir < n_dirs; ++dir) {
      double ang = dir * (2.0 * AVM_PI / n_dirs), p[3], cand[3];
      const double rad = wide ? kWideRadius[rr] : kRadius[rr];
      for (int d = 0; d < 3; ++d) p[d] = keep[d] + rad * h * (cos(ang) * t1[d] + sin(ang) * t2[d]);
      project_point(s, c, p, nn, cand);
      memcpy(xi, cand, sizeof cand);
      if (!avm_fit_guard_move_ok(s, s->x, i)) continue;
      double score = node_score(s, goal, i, ref_normal, nq_off, nq);
      if (score > best_score + 1e-9) best_score = score, memcpy(best, cand, sizeof best);
    }
  memcpy(xi, best, sizeof best);
  return best[0] != keep[0] || best[1] != keep[1] || best[2] != keep[2];
}

static int search_node(AvmFitState* s, RepairGoal goal, int32_t i, const double* mn, const double* ref_normal,
                       const int32_t* nq_off, const int32_t* nq, int wide) {
  return search_node_to(s, goal, i, mn, ref_normal, nq_off, nq, wide, 0);
}

static double guarded_step(AvmFitState* s, int32_t i, const double* target);

/* Passes of settle_off_surface: each handles what the one before left off. */
enum { kSettlePasses = 6 };

/* Under the corner barrier, before the search of reach_surfaces: the nodes left off their surface
 * try again, pass by pass, since neighbours that moved since may have made room. Each goes the rest
 * of the way along its projection as far as the barrier allows (guarded_step); one still off then
 * takes a guarded step in its tangent plane towards its neighbours' mean (the node off the surface
 * is most often one whose corners a curved surface would bend: centred among its neighbours, they
 * bend less) and is projected again from there, and keeps that only when it ends nearer its surface.
 * Stops after a pass in which no node got nearer. */
static void settle_off_surface(AvmFitState* s, double* mn) {
  for (int pass = 0; pass < kSettlePasses; ++pass) {
    size_t nearer = 0;
    avm_fit_mesh_normals(s, s->x, mn);
    for (size_t k = 0; k < s->n_nodes; ++k) {
      const int32_t i = (int32_t)k;
      if (s->role[i] == AVM_NODE_POLYLINE) continue;
      const int c = s->node_component[i];
      double* xi = s->x + 3 * i;
      const double d0 = avm_bvh_closest(s->bvh[c], xi, NULL, NULL);
      if (!(d0 > 1e-9)) continue;
      double target[3], keep[3];
      project_point(s, c, xi, mn + 3 * i, target);
      if (guarded_step(s, i, target) >= 1.0) {
        ++nearer;
        continue;
      }
      memcpy(keep, xi, sizeof keep);
      const double d1 = avm_bvh_closest(s->bvh[c], xi, NULL, NULL);
      const int32_t b = s->nbr_offset[i], e = s->nbr_offset[i + 1];
      if (e > b) {
        double mean[3] = {0, 0, 0}, t[3];
        for (int32_t j = b; j < e; ++j)
          for (int d = 0; d < 3; ++d) mean[d] += s->x[3 * s->nbr[j] + d] / (double)(e - b);
        avm_sub3(mean, xi, t);
        const double tn = avm_dot3(t, mn + 3 * i);
        for (int d = 0; d < 3; ++d) target[d] = xi[d] + 0.5 * (t[d] - tn * mn[3 * i + d]);
        if (guarded_step(s, i, target) > 0.0) {
          project_point(s, c, xi, mn + 3 * i, target);
          guarded_step(s, i, target);
        }
      }
      if (!(avm_bvh_closest(s->bvh[c], xi, NULL, NULL) < d1 - 1e-6))
        memcpy(xi, keep, sizeof keep); /* the barrier held there, and nothing else moved since */
      nearer += avm_bvh_closest(s->bvh[c], xi, NULL, NULL) < d0 - 1e-6;
    }
    if (!nearer) break;
  }
}

/* Under the corner barrier: every movable node off its surface (its projection was cut short) goes
 * to the candidate point on its surface (search_node's wide set and its own projections) that
 * keeps the barrier's corners valid with the best repair quality, better than its current one or
 * not (being on the surface comes first); it stays where none keeps them valid. Returns the nodes
 * still off their surface. */
static size_t reach_surfaces(AvmFitState* s, const double* ref_normal, const int32_t* nq_off, const int32_t* nq,
                             double* mn) {
  size_t off = 0;
  settle_off_surface(s, mn);
  avm_fit_mesh_normals(s, s->x, mn);
  for (size_t i = 0; i < s->n_nodes; ++i) {
    if (s->role[i] == AVM_NODE_POLYLINE) continue;
    if (!(avm_bvh_closest(s->bvh[s->node_component[i]], s->x + 3 * i, NULL, NULL) > 1e-9)) continue;
    search_node_to(s, REPAIR_FOLDS, (int32_t)i, mn, ref_normal, nq_off, nq, 1, 1);
    off += avm_bvh_closest(s->bvh[s->node_component[i]], s->x + 3 * i, NULL, NULL) > 1e-9;
  }
  return off;
}

/* Node directions as the solid offset takes them (avm_fe_normals.c): area-weighted node
 * normals (mesh_normals), then kDirSmoothing Jacobi passes n_i <- unit(sum over the quads
 * around i of their four nodes' directions). scratch: 3 doubles per node. */
static void node_directions(const AvmFitState* s, const double* x, double* dirs, double* scratch) {
  avm_fit_mesh_normals(s, x, dirs);
  for (int pass = 0; pass < kDirSmoothing; ++pass) {
    memcpy(scratch, dirs, 3 * s->n_nodes * sizeof(double));
    for (size_t q = 0; q < s->n_quads; ++q) {
      const int32_t* quad = s->quads + 4 * q;
      double sum[3] = {0, 0, 0};
      for (int j = 0; j < 4; ++j)
        for (int d = 0; d < 3; ++d) sum[d] += dirs[3 * quad[j] + d];
      for (int k = 0; k < 4; ++k)
        for (int d = 0; d < 3; ++d) scratch[3 * quad[k] + d] += sum[d];
    }
    for (size_t i = 0; i < s->n_nodes; ++i) {
      double* nn = scratch + 3 * i;
      double l = sqrt(nn[0] * nn[0] + nn[1] * nn[1] + nn[2] * nn[2]);
      if (l > 0)
        for (int d = 0; d < 3; ++d) dirs[3 * i + d] = nn[d] / l;
    }
  }
}

/* Gauss-Seidel repair passes shared by both repairs: mark the nodes of every quad that fails
 * the goal's test (REPAIR_FOLDS: quality about its stage-4 normal under kRepairQuality;
 * REPAIR_ANGLES: a corner under kAngleTarget), search the marked movable nodes, and repeat
 * (at most 30 passes) until no quad fails or no move helps. Returns the failing quads counted
 * at the start of the last pass. */
static size_t repair_passes(AvmFitState* s, RepairGoal goal, const double* ref_normal, const int32_t* nq_off,
                            const int32_t* nq, double* mn, uint8_t* mark) {
  const size_t n = s->n_nodes;
  size_t bad = 0;
  for (int pass = 0; pass < kRepairPasses; ++pass) {
    memset(mark, 0, n);
    bad = 0;
    if (goal == REPAIR_TANGLES) node_directions(s, s->x, s->dirs, mn);
    for (size_t q = 0; q < s->n_quads; ++q) {
      const int32_t* quad = s->quads + 4 * q;
      int fails = goal == REPAIR_FOLDS    ? quad_repair_quality(s->x, quad, ref_normal + 3 * q) < kRepairQuality
                  : goal == REPAIR_ANGLES ? quad_min_angle_deg(s->x, quad) < kAngleTarget
                                          : avm_quad_min_corner_sine_nodes(s->x, quad, s->dirs) < kTangleTarget;
      if (fails) {
        ++bad;
        for (int k = 0; k < 4; ++k) mark[quad[k]] = 1;
      }
    }
    if (!bad) break;
    avm_fit_mesh_normals(s, s->x, mn);
    size_t moved = 0;
    for (size_t i = 0; i < n; ++i)
      if (mark[i] && s->role[i] != AVM_NODE_POLYLINE)
        moved += (size_t)search_node(s, goal, (int32_t)i, mn, ref_normal, nq_off, nq, 0);
    if (!moved) break;
  }
  return bad;
}

/* Fallback of the last resort of repair_inverted for node i, which no surface point of its own
 * makes valid: i goes to its closest point on the surface (it is there already, unless a caller
 * moved it off), then its movable neighbours are searched (search_node, REPAIR_FOLDS) in up to 3
 * passes; kept when every quad of i and of its neighbours is then valid, otherwise all of them
 * are put back. Returns 1 when kept. */
static int settle_with_neighbours(AvmFitState* s, int32_t i, const double* mn, const double* ref_normal,
                                  const int32_t* nq_off, const int32_t* nq) {
  const int32_t b = s->nbr_offset[i], e = s->nbr_offset[i + 1];
  double saved[3 * 9];
  if (e - b > 8) return 0;
  memcpy(saved, s->x + 3 * i, 3 * sizeof(double));
  for (int32_t j = b; j < e; ++j) memcpy(saved + 3 * (1 + j - b), s->x + 3 * s->nbr[j], 3 * sizeof(double));
  double cp[3];
  avm_bvh_closest(s->bvh[s->node_component[i]], s->x + 3 * i, cp, NULL);
  memcpy(s->x + 3 * i, cp, sizeof cp);
  int ok = 0;
  for (int pass = 0; pass < kSettleNeighbourPasses && !ok; ++pass) {
    for (int32_t j = b; j < e; ++j)
      if (s->role[s->nbr[j]] != AVM_NODE_POLYLINE) search_node(s, REPAIR_FOLDS, s->nbr[j], mn, ref_normal, nq_off, nq, 0);
    ok = 1;
    for (int32_t j = b - 1; j < e && ok; ++j) {
      const int32_t v = j < b ? i : s->nbr[j];
      for (int32_t k = nq_off[v]; k < nq_off[v + 1] && ok; ++k) ok = quad_valid(s->x, s->quads + 4 * nq[k], ref_normal + 3 * nq[k]);
      ok = ok && avm_fit_guard_move_ok(s, s->x, v); /* every node that moved keeps the barrier's corners */
    }
  }
  if (!ok) {
    memcpy(s->x + 3 * i, saved, 3 * sizeof(double));
    for (int32_t j = b; j < e; ++j) memcpy(s->x + 3 * s->nbr[j], saved + 3 * (1 + j - b), 3 * sizeof(double));
  }
  return ok;
}

/* Local repair after the projection: every quad whose quality (quad_repair_quality about
 * its stage-4 normal) is below kRepairQuality has its movable (non-polyline) nodes searched
 * (search_node, REPAIR_FOLDS); Gauss-Seidel passes until no quad is below the threshold or
 * no move helps. Candidates lie on the target surface, so the projection's exactness is
 * kept. Returns the number of quads still inverted (quality <= 0). */
static size_t repair_inverted(AvmFitState* s, const double* ref_normal, const int32_t* nq_off, const int32_t* nq,
                              double* mn, uint8_t* mark) {
  const size_t n = s->n_nodes;
  repair_passes(s, REPAIR_FOLDS, ref_normal, nq_off, nq, mn, mark);
  /* Last resort, for quads still inverted: each movable node of theirs is tried at the surface
   * points under its path back to its stage-4 position (where every quad was valid): the closest
   * points and the line projections of x + f (x_ref - x), f in 1/32 .. 1. The node takes the
   * first that leaves all its quads valid, or else the one with the best worst quality, so it
   * ends on its surface either way; when none makes its quads valid, the wide search follows
   * (search_node), then a search of its neighbours around it (settle_with_neighbours). */
  for (int pass = 0; pass < kStepBackPasses; ++pass) {
    memset(mark, 0, n);
    size_t bad = 0;
    for (size_t q = 0; q < s->n_quads; ++q)
      if (!quad_valid(s->x, s->quads + 4 * q, ref_normal + 3 * q)) {
        ++bad;
        for (int k = 0; k < 4; ++k) mark[s->quads[4 * q + k]] = 1;
      }
    if (!bad) break;
    avm_fit_mesh_normals(s, s->x, mn);
    for (size_t i = 0; i < n; ++i) {
      if (!mark[i] || s->role[i] == AVM_NODE_POLYLINE) continue;
      double* xi = s->x + 3 * i;
      const int c = s->node_component[i];
      double keep[3], best[3];
      memcpy(keep, xi, sizeof keep);
      memcpy(best, keep, sizeof best);
      double best_q = node_score(s, REPAIR_FOLDS, (int32_t)i, ref_normal, nq_off, nq);
      int found = 0;
      for (double f = 1.0 / 32; f <= 1.0 && !found; f *= 2)
        for (int mode = 0; mode < 2 && !found; ++mode) {
          double p[3], cand[3];
          for (int d = 0; d < 3; ++d) p[d] = keep[d] + f * (s->x_ref[3 * i + d] - keep[d]);
          if (mode == 0)
            avm_bvh_closest(s->bvh[c], p, cand, NULL);
          else
            project_point(s, c, p, mn + 3 * i, cand);
          memcpy(xi, cand, sizeof cand);
          if (!avm_fit_guard_move_ok(s, s->x, (int32_t)i)) continue;
          int ok = 1;
          for (int32_t k = nq_off[i]; k < nq_off[i + 1] && ok; ++k) ok = quad_valid(s->x, s->quads + 4 * nq[k], ref_normal + 3 * nq[k]);
          const double qv = node_score(s, REPAIR_FOLDS, (int32_t)i, ref_normal, nq_off, nq);
          if (ok) found = 1, memcpy(best, cand, sizeof best);
          else if (qv > best_q + 1e-12) best_q = qv, memcpy(best, cand, sizeof best);
        }
      memcpy(xi, best, sizeof best);
      if (found) continue;
      search_node(s, REPAIR_FOLDS, (int32_t)i, mn, ref_normal, nq_off, nq, 1);
      int ok = 1;
      for (int32_t k = nq_off[i]; k < nq_off[i + 1] && ok; ++k) ok = quad_valid(s->x, s->quads + 4 * nq[k], ref_normal + 3 * nq[k]);
      if (!ok) settle_with_neighbours(s, (int32_t)i, mn, ref_normal, nq_off, nq);
    }
  }
  size_t inverted = 0;
  for (size_t q = 0; q < s->n_quads; ++q)
    inverted += !quad_valid(s->x, s->quads + 4 * q, ref_normal + 3 * q);
  return inverted;
}


/* Angle repair after the fold repair: the movable nodes of every quad whose smallest corner
 * angle is below kAngleTarget are searched (search_node, REPAIR_ANGLES: raise the smallest
 * angle of their quads, never invalidating one); Gauss-Seidel passes until no such quad is
 * left or no move helps. Nodes stay on the target surface. Returns the quads still below. */
static size_t repair_angles(AvmFitState* s, const double* ref_normal, const int32_t* nq_off, const int32_t* nq,
                            double* mn, uint8_t* mark) {
  return repair_passes(s, REPAIR_ANGLES, ref_normal, nq_off, nq, mn, mark);
}

/* Reference normal per quad for stage 5: its stage-4 (x_ref) diagonal normal averaged with
 * those of the quads around it (kRefSmoothing passes quad -> nodes -> quad, unit normals),
 * so that a quad already folded in stage 4 is judged against its neighbourhood's
 * orientation rather than its own (folded) one. scratch: 3 doubles per node. */
static void reference_normals(const AvmFitState* s, double* ref_normal, double* scratch) {
  for (size_t q = 0; q < s->n_quads; ++q) avm_quad_diagonal_normal(s->x_ref, s->quads + 4 * q, ref_normal + 3 * q);
  for (int pass = 0; pass < kRefSmoothing; ++pass) {
    memset(scratch, 0, 3 * s->n_nodes * sizeof(double));
    for (size_t q = 0; q < s->n_quads; ++q)
      for (int k = 0; k < 4; ++k)
        for (int d = 0; d < 3; ++d) scratch[3 * s->quads[4 * q + k] + d] += ref_normal[3 * q + d];
    for (size_t q = 0; q < s->n_quads; ++q) {
      double* n = ref_normal + 3 * q;
      n[0] = n[1] = n[2] = 0;
      for (int k = 0; k < 4; ++k)
        for (int d = 0; d < 3; ++d) n[d] += scratch[3 * s->quads[4 * q + k] + d];
      double l = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
      for (int d = 0; d < 3; ++d) n[d] = l > 0 ? n[d] / l : 0.0;
    }
  }
}

/* The projection of stage 5 over a range of nodes (avm_parallel_halves): every
 * non-polyline node onto its surface along its mesh normal; moved[part] sums the distances
 * moved / n. Nodes are independent here, so the split does not change the result. */
typedef struct ProjectJob {
  AvmFitState* s;
  const double* mn;
  const double* from; /* the points projected (3n; s->x, or the relaxed points under the barrier) */
  double* to;         /* their projections (s->x, or the barrier's targets) */
  double moved[2];
} ProjectJob;

static void project_range(void* user, int part, size_t begin, size_t end) {
  ProjectJob* job = (ProjectJob*)user;
  AvmFitState* s = job->s;
  double sum = 0;
  for (size_t i = begin; i < end; ++i) {
    if (s->role[i] == AVM_NODE_POLYLINE) continue;
    double p[3];
    const double* out = job->to + 3 * i;
    memcpy(p, job->from + 3 * i, sizeof p);
    project_point(s, s->node_component[i], p, job->mn + 3 * i, job->to + 3 * i);
    sum += sqrt((p[0] - out[0]) * (p[0] - out[0]) + (p[1] - out[1]) * (p[1] - out[1]) + (p[2] - out[2]) * (p[2] - out[2])) /
           (double)s->n_nodes;
  }
  job->moved[part] = sum;
}

/* Bisections of a node's step under the corner barrier: the step is cut to within 2^-10 of the
 * farthest fraction that keeps the barrier's corners valid. */
enum { kBisections = 10 };

/* Under the corner barrier: node i moves from where it is towards target, all the way when that
 * keeps every corner the barrier covers valid, else by bisection as far as it does (possibly not
 * at all). Returns the fraction of the step taken. */
static double guarded_step(AvmFitState* s, int32_t i, const double* target) {
  double* xi = s->x + 3 * i;
  double start[3], d[3];
  memcpy(start, xi, sizeof start);
  avm_sub3(target, start, d);
  memcpy(xi, target, sizeof start);
  if (avm_fit_guard_move_ok(s, s->x, i)) return 1.0;
  double lo = 0.0, hi = 1.0;
  for (int h = 0; h < kBisections; ++h) {
    const double f = 0.5 * (lo + hi);
    for (int k = 0; k < 3; ++k) xi[k] = start[k] + f * d[k];
    if (avm_fit_guard_move_ok(s, s->x, i))
      lo = f;
    else
      hi = f;
  }
  if (lo == 0.0)
    memcpy(xi, start, sizeof start);
  else
    for (int k = 0; k < 3; ++k) xi[k] = start[k] + lo * d[k];
  return lo;
}

/* Stage 5: rounds of a tangential relaxation that restores the stage-4 layout
 * (x_i += lambda * P_t [L(x)_i - L(x_ref)_i], L the umbrella operator, P_t the projection
 * onto the tangent plane of the mesh normal) followed by the projection of every
 * non-polyline node onto S_c along its mesh normal (project_point: nodes move only across
 * the surface, so their tangential order, which the closest point on a rough surface does
 * not keep, is kept), then the local repair of inverted quads (repair_inverted). Every
 * operation that ends the stage leaves the nodes on their surfaces.
 * With the corner barrier (params->corner_barrier) the stage keeps every corner that was valid when
 * it started valid: each round's targets (relaxed, then projected) are computed for all nodes from
 * the same positions, and each node then moves towards its target, in node order, only as far as
 * the barrier allows (guarded_step); every repair candidate is taken only when it keeps them valid
 * too. A node that this leaves off its surface is marked in s->unreached (stage 6 moves it onto
 * the surface as far as validity allows, and the fit's report lists what stays off). */
AvmStatus avm_fit_stage_projection(AvmFitState* s) {
  const size_t n = s->n_nodes;
  const double lambda = s->params->projection_relaxation;
  memcpy(s->x_ref, s->x, 3 * n * sizeof(double));
  double* step = (double*)calloc(3 * n, sizeof(double));
  double* mn = (double*)malloc(3 * n * sizeof(double));
  double* ref_normal = (double*)malloc(3 * s->n_quads * sizeof(double) + 1);
  uint8_t* mark = (uint8_t*)malloc(n + 1);
  int32_t *nq_off = NULL, *nq = NULL;
  double *relaxed = NULL, *target = NULL; /* under the corner barrier: relaxed points and their projections */
  AvmStatus st = !step || !mn || !ref_normal || !mark ? avm_fail(s->ctx, AVM_ERR_NO_MEMORY, "fit: out of memory")
                                                     : avm_fit_node_quads(s, &nq_off, &nq);
  if (st == AVM_OK) st = avm_fit_guard_begin(s, AVM_FIT_STAGE_PROJECTION);
  if (st == AVM_OK && s->guard.enforced) {
    relaxed = (double*)malloc(3 * n * sizeof(double) + 1);
    target = (double*)malloc(3 * n * sizeof(double) + 1);
    if (!relaxed || !target) st = avm_fail(s->ctx, AVM_ERR_NO_MEMORY, "fit: out of memory");
  }
  if (st != AVM_OK) goto done;
  if (avm_fit_report_corners(s, AVM_FIT_STAGE_PROJECTION, avm_fit_stage_start(AVM_FIT_STAGE_PROJECTION))) {
    st = avm_fail(s->ctx, AVM_ERR_CANCELLED, "fit: cancelled in stage 5");
    goto done;
  }
  reference_normals(s, ref_normal, step);
  s->stage_iteration = 0;
  const int rounds = s->params->projection_rounds;
  for (int r = 0; r <= rounds; ++r) {
    avm_fit_mesh_normals(s, s->x, mn);
    if (r > 0) {
      for (size_t i = 0; i < n; ++i) {
        if (s->role[i] != AVM_NODE_INTERIOR) continue;
        int32_t b = s->nbr_offset[i], e = s->nbr_offset[i + 1];
        double delta[3] = {0, 0, 0};
        for (int32_t j = b; j < e; ++j)
          for (int d = 0; d < 3; ++d)
            delta[d] += (s->x[3 * s->nbr[j] + d] - s->x[3 * i + d]) - (s->x_ref[3 * s->nbr[j] + d] - s->x_ref[3 * i + d]);
        const double* nn = mn + 3 * i;
        double dn = (delta[0] * nn[0] + delta[1] * nn[1] + delta[2] * nn[2]);
        for (int d = 0; d < 3; ++d) step[3 * i + d] = lambda * (delta[d] - dn * nn[d]) / (double)(e > b ? e - b : 1);
      }
      double* moved = relaxed ? relaxed : s->x;
      if (relaxed) memcpy(relaxed, s->x, 3 * n * sizeof(double));
      for (size_t i = 0; i < n; ++i)
        if (s->role[i] == AVM_NODE_INTERIOR)
          for (int d = 0; d < 3; ++d) moved[3 * i + d] += step[3 * i + d];
    } else if (relaxed) {
      memcpy(relaxed, s->x, 3 * n * sizeof(double));
    }
    ProjectJob job = {s, mn, relaxed ? relaxed : s->x, relaxed ? target : s->x, {0, 0}};
    avm_parallel_halves(s->params->num_threads, n, project_range, &job);
    if (relaxed) /* the barrier: each node as far towards its target as its corners allow */
      for (size_t i = 0; i < n; ++i)
        if (s->role[i] != AVM_NODE_POLYLINE) guarded_step(s, (int32_t)i, target + 3 * i);
    const double mean = job.moved[0] + job.moved[1];
    if (r == rounds) {
      if (relaxed) reach_surfaces(s, ref_normal, nq_off, nq, mn);
      repair_inverted(s, ref_normal, nq_off, nq, mn, mark);
      repair_angles(s, ref_normal, nq_off, nq, mn, mark);
      /* corners tangled against the node normal (what a solid offset cannot survive) */
      s->dirs = (double*)malloc(3 * n * sizeof(double) + 1);
      if (!s->dirs) {
        st = avm_fail(s->ctx, AVM_ERR_NO_MEMORY, "fit: out of memory for the tangle repair of stage 5");
        goto done;
      }
      repair_passes(s, REPAIR_TANGLES, ref_normal, nq_off, nq, mn, mark);
      free(s->dirs);
      s->dirs = NULL;
      if (relaxed) reach_surfaces(s, ref_normal, nq_off, nq, mn); /* the repairs may have made room */
      /* what stage 5 could not make valid, for stage 6 and the report */
      free(s->unresolved);
      s->unresolved = (uint8_t*)calloc(s->n_quads + 1, 1);
      if (!s->unresolved) {
        st = avm_fail(s->ctx, AVM_ERR_NO_MEMORY, "fit: out of memory for the report of stage 5");
        goto done;
      }
      s->unresolved_count = 0;
      for (size_t q = 0; q < s->n_quads; ++q)
        if (!quad_valid(s->x, s->quads + 4 * q, ref_normal + 3 * q)) s->unresolved[q] = 1, ++s->unresolved_count;
      /* nodes the barrier kept off their surface (none without it: every move is onto the surface) */
      free(s->unreached);
      s->unreached = (uint8_t*)calloc(n + 1, 1);
      if (!s->unreached) {
        st = avm_fail(s->ctx, AVM_ERR_NO_MEMORY, "fit: out of memory for the report of stage 5");
        goto done;
      }
      s->unreached_count = 0;
      for (size_t i = 0; i < n && s->guard.enforced; ++i)
        if (s->role[i] != AVM_NODE_POLYLINE && avm_bvh_closest(s->bvh[s->node_component[i]], s->x + 3 * i, NULL, NULL) > 1e-9)
          s->unreached[i] = 1, ++s->unreached_count;
      avm_fit_guard_end(s, AVM_FIT_STAGE_PROJECTION);
      s->corner_stats[AVM_FIT_STAGE_PROJECTION].unreached = (int64_t)s->unreached_count;
      s->report_stats = s->corner_stats + AVM_FIT_STAGE_PROJECTION;
    }
    if (avm_fit_report(s, AVM_FIT_STAGE_PROJECTION, -1, NULL, mean,
                       avm_fit_stage_start(AVM_FIT_STAGE_PROJECTION) + avm_fit_stage_share(AVM_FIT_STAGE_PROJECTION) * (r + 1) / (double)(rounds + 1))) {
      st = avm_fail(s->ctx, AVM_ERR_CANCELLED, "fit: cancelled in stage 5");
      goto done;
    }
  }
done:
  s->report_stats = NULL;
  s->guard.enforced = 0;
  free(relaxed);
  free(target);
  free(step);
  free(mn);
  free(ref_normal);
  free(mark);
  free(nq_off);
  free(nq);
  return st;
}
