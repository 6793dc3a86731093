/* Stage 6 of the fit (avm_fit.h): the quality stage. Local Gauss-Seidel node moves that lower a
 * per-corner shape measure with a barrier on the corner's validity margin, and that never make a
 * valid corner invalid. The measure is Knupp's condition number of the corner's 2-D Jacobian
 * (P. M. Knupp, "Algebraic mesh quality metrics", SIAM J. Sci. Comput. 23, 2001) written with the
 * sine about the node normal; invalid corners are untangled with the regularised area of Escobar,
 * Rodriguez, Montenegro, Montero and Gonzalez-Yuste ("Simultaneous untangling and smoothing of
 * tetrahedral meshes", Comput. Methods Appl. Mech. Engrg. 192, 2003),
 * h(t) = (t + sqrt(t^2 + 4 delta^2)) / 2, so the measure stays finite where a corner is folded.
 *
 * Validity is core/avm_quad_metrics' fold definition: a corner is valid when
 * avm_quad_corner_margin (its sine about its node's area-weighted normal and about its quad's own
 * normal, the smaller) is at least AVM_QUAD_FOLD_MARGIN. A move of node i changes the corners of
 * every node of i's quads (their normals and edges) and no other, so each move is checked on
 * exactly that set: accepted only when the set's measure drops and every corner of it that was
 * valid stays valid. Hence the count of invalid corners never grows, and a mesh that enters the
 * stage valid leaves it valid: a guarantee by construction, not by a tuned constant. The fit's angle
 * bar is kept the same way: no move takes a corner angle out of [AVM_FIT_ANGLE_MIN, AVM_FIT_ANGLE_MAX]
 * (except a node's step back onto its surface), so the stage never lowers the share of quads whose
 * angles are all in range. Interior nodes (and, with quality_boundary, leaflet side-column nodes)
 * move in the tangent plane of their target surface and back onto it (closest point); boundary
 * nodes slide along their target curves (avm_fit_slide.c); landmarks, open-curve ends and nodes on
 * two curves stay where stages 3-5 put them. Where corners are still invalid after the sweeps, the
 * patch untangling below (quality_untangle) moves whole patches jointly, judged as a patch.
 * One file of about 700 lines: the sweeps and the patch untangling share the neighbourhood
 * evaluation, the acceptance rule and the node moves, which are static here. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "avm_fit_internal.h"
#include "avm_fit_slide.h"
#include "avm_internal.h"
#include "avm_parallel.h"
#include "avm_quad_metrics.h"
#include "avm_vec3.h"

/* The largest number of quads around a node and of nodes in one neighbourhood that the stage
 * handles; a node beyond them (not in a quad template) is left where it is. */
enum { kMaxValence = 8, kMaxRing = 32, kMaxCorners = kMaxRing * kMaxValence };
/* Regularisation delta of h(t) where the neighbourhood holds an invalid corner (Escobar et al.
 * take delta of the order of the most negative area; the margins here lie in [-1.05, 0.95]) and
 * where it does not (then h(t) ~ t: the pure barrier). */
static const double kDeltaUntangle = 0.05, kDeltaValid = 1e-4;
/* A node takes part in a sweep when a corner of its neighbourhood is invalid or has a sine
 * below 0.5 (an angle outside [30, 150] degrees, the angle bar); this only chooses where to work
 * (every accepted move lowers the measure wherever it is made). Working everywhere would also
 * move nodes whose corners are fine, at a cost in time and in the layout stages 3-4 made. */
static const double kActiveSine = 0.5;
/* Line search: first step as a fraction of the node's mean edge, halved up to kHalvings times. */
static const double kFirstStep = 0.3;
enum { kHalvings = 6 };

typedef struct Barrier {
  AvmFitState* s;
  const int32_t *nq_off, *nq; /* node -> quads */
  uint8_t* active;            /* node takes part in the next sweep */
  AvmFitSlide slide;          /* boundary nodes' curves (node_curve NULL: boundary nodes stay) */
  double* tn;                 /* per node: unit normal of its target surface there (3n), or NULL */
  double tn_sign[AVM_COMPONENT_COUNT]; /* +-1: the target's winding against the mesh's, per component */
} Barrier;

/* How node i moves: 1 on its surface (interior nodes; leaflet side-column nodes when boundary
 * nodes move too), 2 along its curve (AvmFitSlide), 0 not at all (landmarks, curve ends, nodes on
 * two curves, and every non-interior node when params->quality_boundary is 0). */
enum { kStays = 0, kOnSurface = 1, kAlongCurve = 2 };
static int how_moves(const Barrier* b, size_t i) {
  const uint8_t role = b->s->role[i];
  if (role == AVM_NODE_INTERIOR) return kOnSurface;
  if (!b->slide.node_curve) return kStays;
  if (role == AVM_NODE_SIDE) return kOnSurface;
  return role == AVM_NODE_POLYLINE && b->slide.node_curve[i] >= 0 ? kAlongCurve : kStays;
}

/* One neighbourhood's state: the measure and the validity of each of its corners, in a fixed
 * order (so that two evaluations of the same node compare corner by corner). */
typedef struct Hood {
  double measure;
  double worst;  /* smallest corner margin minus the fold margin */
  double ratio;  /* largest edge-length ratio at a corner */
  int corners;
  int invalid;
  uint8_t valid[kMaxCorners];
  double margin[kMaxCorners];
  uint8_t upright[kMaxCorners]; /* sine about the quad's own normal > 0 (not Verdict-inverted) */
  uint8_t in_range[kMaxCorners]; /* corner angle within [AVM_FIT_ANGLE_MIN, AVM_FIT_ANGLE_MAX] degrees */
  uint8_t in_range_clear[kMaxCorners]; /* the same, kAngleClearance inside the bounds */
} Hood;

static int corner_of(const int32_t* quad, int32_t v) {
  for (int k = 0; k < 4; ++k)
    if (quad[k] == v) return k;
  return -1;
}

/* The nodes of node i's quads (i first), at most kMaxRing; -1 when i has too many. */
static int ring_of(const Barrier* b, int32_t i, int32_t* ring) {
  const int32_t* q = b->s->quads;
  int n = 0;
  ring[n++] = i;
  if (b->nq_off[i + 1] - b->nq_off[i] > kMaxValence) return -1;
  for (int32_t a = b->nq_off[i]; a < b->nq_off[i + 1]; ++a)
    for (int k = 0; k < 4; ++k) {
      const int32_t v = q[4 * b->nq[a] + k];
      int seen = 0;
      for (int m = 0; m < n && !seen; ++m) seen = ring[m] == v;
      if (seen) continue;
      if (n == kMaxRing) return -1;
      ring[n++] = v;
    }
  return n;
}

/* Knupp's condition number of a corner with edges a, b and signed sine sigma about its node
 * normal: (|a|^2 + |b|^2) / (2 |a| |b| sigma) = ((r + 1/r) / 2) / sigma with r = |a| / |b|;
 * 1 for a right-angled corner of equal edges. sigma is replaced by Escobar's h of the margin
 * t = sigma - fold margin, so the measure is infinite (delta -> 0) where the corner turns invalid
 * and finite (delta > 0) where it already is. */
static double corner_measure(double ratio_term, double t, double delta) {
  const double h = 0.5 * (t + sqrt(t * t + 4.0 * delta * delta));
  return ratio_term / h;
}

static const double* own_normal(const double* x, const int32_t* quad, double n[3]) {
  avm_quad_diagonal_normal(x, quad, n);
  return n;
}

/* A corner the stage keeps in the angle bar is kept this far inside it (degrees): at the bound itself the
 * quality report's acos and Verdict's own angle may round to opposite sides. */
static const double kAngleClearance = 0.01;

/* Whether corner k's angle (between its two edges, lengths la and lb) lies within the fit's angle bar
 * narrowed by clearance degrees at both ends. */
static int angle_in_range(const double* x, const int32_t* quad, int k, double la, double lb, double clearance) {
  if (!(la > 0 && lb > 0)) return 0;
  double ea[3], eb[3];
  avm_sub3(x + 3 * quad[(k + 1) & 3], x + 3 * quad[k], ea);
  avm_sub3(x + 3 * quad[(k + 3) & 3], x + 3 * quad[k], eb);
  const double c = avm_dot3(ea, eb) / (la * lb);
  return c <= cos((AVM_FIT_ANGLE_MIN + clearance) / AVM_DEG) && c >= cos((AVM_FIT_ANGLE_MAX - clearance) / AVM_DEG);
}

/* Evaluate the neighbourhood of node i (ring, n nodes) at the current positions. */
static int evaluate(const Barrier* b, const int32_t* ring, int n, double delta, Hood* h) {
  const AvmFitState* s = b->s;
  h->measure = 0, h->worst = INFINITY, h->ratio = 1, h->corners = 0, h->invalid = 0;
  for (int r = 0; r < n; ++r) {
    const int32_t v = ring[r];
    const int32_t count = b->nq_off[v + 1] - b->nq_off[v];
    if (count > kMaxValence) return 0;
    double nn[3];
    avm_quad_node_normal(s->x, s->quads, b->nq + b->nq_off[v], count, nn);
    for (int32_t a = b->nq_off[v]; a < b->nq_off[v + 1]; ++a) {
      const int32_t* quad = s->quads + 4 * b->nq[a];
      const int k = corner_of(quad, v);
      double on[3];
      const double* o = s->x + 3 * v;
      const double la = avm_dist3(s->x + 3 * quad[(k + 1) & 3], o), lb = avm_dist3(s->x + 3 * quad[(k + 3) & 3], o);
      const double tm = avm_quad_corner_margin(s->x, quad, k, nn) - AVM_QUAD_FOLD_MARGIN;
      const double tt = b->tn ? avm_quad_corner_sine(s->x, quad, k, b->tn + 3 * v) - AVM_QUAD_FOLD_MARGIN : tm;
      const double t = tm < tt ? tm : tt;
      const double ratio = la > 0 && lb > 0 ? (la > lb ? la / lb : lb / la) : INFINITY;
      const double term = isfinite(ratio) ? 0.5 * (ratio + 1.0 / ratio) : 1e6;
      const int bits = (tm >= 0) | (tt >= 0) << 1, ok = bits == 3;
      h->margin[h->corners] = t;
      h->upright[h->corners] = avm_quad_corner_sine(s->x, quad, k, own_normal(s->x, quad, on)) > 0;
      h->in_range[h->corners] = angle_in_range(s->x, quad, k, la, lb, 0.0);
      h->in_range_clear[h->corners] = angle_in_range(s->x, quad, k, la, lb, kAngleClearance);
      h->valid[h->corners++] = (uint8_t)bits;
      h->invalid += !ok;
      if (t < h->worst) h->worst = t;
      if (ratio > h->ratio) h->ratio = ratio;
      h->measure += corner_measure(term, t, delta);
    }
  }
  return 1;
}

/* Unit normal of the target triangle nearest to p on surface c, or 0 when there is none. */
static int target_normal(const AvmFitState* s, int c, const double p[3], double n[3]) {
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
static void update_tn(Barrier* b, int32_t i) {
  if (!b->tn) return;
  const int c = b->s->node_component[i];
  double n[3];
  if (!target_normal(b->s, c, b->s->x + 3 * i, n)) return;
  for (int d = 0; d < 3; ++d) b->tn[3 * i + d] = b->tn_sign[c] * n[d];
}

/* Accept: every corner valid in before is valid in after, no corner turns over against its
 * quad's own normal, no corner angle leaves the fit's angle bar, and (unless onto_surface: a node getting back onto its surface) the smallest
 * margin of a neighbourhood with invalid corners does not drop. */
static int keeps_valid(const Hood* before, const Hood* after, int onto_surface, int free_move) {
  if (before->corners != after->corners) return 0;
  if (free_move) return 1; /* inside an untangled patch: the patch as a whole is judged */
  for (int k = 0; k < before->corners; ++k) {
    if (before->valid[k] & ~after->valid[k]) return 0;
    if (before->upright[k] && !after->upright[k]) return 0;
    /* the angle bar is kept like validity, so the share of quads with every angle in range never drops
     * (a node getting back onto its surface is exempt: being on the surface comes first) */
    if (!onto_surface && before->in_range[k] && !after->in_range_clear[k]) return 0;
  }
  return onto_surface || before->invalid == 0 || after->worst >= before->worst;
}

/* One Gauss-Seidel step of movable node i: onto its surface when it is off it, then a
 * line search along the measure's descent direction in the target's tangent plane, each trial
 * point put back on the surface (closest point). Returns 1 when the node moved. */
static int move_node(Barrier* b, int32_t i, int free_move) {
  AvmFitState* s = b->s;
  int32_t ring[kMaxRing];
  const int n = ring_of(b, i, ring);
  if (n < 0) return 0;
  const int c = s->node_component[i];
  double* xi = s->x + 3 * i;
  double keep[3], tn_keep[3] = {0, 0, 0};
  memcpy(keep, xi, sizeof keep);
  if (b->tn) memcpy(tn_keep, b->tn + 3 * i, sizeof tn_keep);
  Hood h0, h1;
  if (!evaluate(b, ring, n, kDeltaValid, &h0)) return 0;
  const double delta = h0.invalid || free_move ? kDeltaUntangle : kDeltaValid;
  if (delta != kDeltaValid) evaluate(b, ring, n, delta, &h0);
  int moved = 0;
  double cp[3];
  /* A node off its surface (stage 5 ends every interior node on it; the leaflets' side-column nodes,
   * placed by interpolation, need not be) goes onto it at the first point of
   * its surface that keeps validity, whatever the measure: the closest point, else a line search
   * point below. */
  int off = avm_bvh_closest(s->bvh[c], xi, cp, NULL) > 1e-9;
  if (off) {
    memcpy(xi, cp, sizeof cp);
    update_tn(b, i);
    if (evaluate(b, ring, n, delta, &h1) && keeps_valid(&h0, &h1, 1, free_move))
      h0 = h1, memcpy(keep, xi, sizeof keep), moved = 1, off = 0;
    else
      memcpy(xi, keep, sizeof keep);
    if (b->tn) {
      if (moved)
        memcpy(tn_keep, b->tn + 3 * i, sizeof tn_keep);
      else
        memcpy(b->tn + 3 * i, tn_keep, sizeof tn_keep);
    }
  }
  double nrm[3], t1[3], t2[3];
  if (!target_normal(s, c, xi, nrm)) return moved;
  tangent_frame(nrm, t1, t2);
  double len = 0;
  const int32_t nb = s->nbr_offset[i], ne = s->nbr_offset[i + 1];
  for (int32_t j = nb; j < ne; ++j) len += avm_dist3(s->x + 3 * s->nbr[j], keep) / (double)(ne - nb);
  if (!(len > 0)) return moved;
  /* forward differences of the measure in the tangent plane (no projection: a gradient only) */
  const double fd = 1e-4 * len;
  double g[2];
  for (int axis = 0; axis < 2; ++axis) {
    const double* t = axis ? t2 : t1;
    for (int d = 0; d < 3; ++d) xi[d] = keep[d] + fd * t[d];
    update_tn(b, i);
    evaluate(b, ring, n, delta, &h1);
    g[axis] = (h1.measure - h0.measure) / fd;
  }
  memcpy(xi, keep, sizeof keep);
  if (b->tn) memcpy(b->tn + 3 * i, tn_keep, sizeof tn_keep);
  const double gl = sqrt(g[0] * g[0] + g[1] * g[1]);
  if (!(gl > 0) || !isfinite(gl)) return moved;
  double dir[3];
  for (int d = 0; d < 3; ++d) dir[d] = -(g[0] * t1[d] + g[1] * t2[d]) / gl;
  double step = kFirstStep * len;
  for (int k = 0; k <= kHalvings; ++k, step *= 0.5) {
    double p[3];
    for (int d = 0; d < 3; ++d) p[d] = keep[d] + step * dir[d];
    avm_bvh_closest(s->bvh[c], p, xi, NULL);
    update_tn(b, i);
    if (evaluate(b, ring, n, delta, &h1) && (off || h1.measure < h0.measure - 1e-12 * fabs(h0.measure)) &&
        keeps_valid(&h0, &h1, off, free_move)) {
      for (int r = 0; r < n; ++r) b->active[ring[r]] = 1;
      return 1;
    }
  }
  memcpy(xi, keep, sizeof keep);
  if (b->tn) memcpy(b->tn + 3 * i, tn_keep, sizeof tn_keep);
  return moved;
}

/* One Gauss-Seidel step of boundary node i along its curve c (1-D, arc length u): the measure's
 * central difference in u gives the direction, then a line search of points on the curve itself,
 * accepted by the same rule as a surface move. A node that moves lies on the curve exactly. */
static int move_curve_node(Barrier* b, int32_t i, const AvmSlideCurve* c, int free_move) {
  AvmFitState* s = b->s;
  int32_t ring[kMaxRing];
  const int n = ring_of(b, i, ring);
  if (n < 0) return 0;
  double* xi = s->x + 3 * i;
  double keep[3], tn_keep[3] = {0, 0, 0};
  memcpy(keep, xi, sizeof keep);
  if (b->tn) memcpy(tn_keep, b->tn + 3 * i, sizeof tn_keep);
  Hood h0, h1;
  if (!evaluate(b, ring, n, kDeltaValid, &h0)) return 0;
  const double delta = h0.invalid || free_move ? kDeltaUntangle : kDeltaValid;
  if (delta != kDeltaValid) evaluate(b, ring, n, delta, &h0);
  double len = 0;
  const int32_t nb = s->nbr_offset[i], ne = s->nbr_offset[i + 1];
  for (int32_t j = nb; j < ne; ++j) len += avm_dist3(s->x + 3 * s->nbr[j], keep) / (double)(ne - nb);
  if (!(len > 0)) return 0;
  const double u0 = avm_fit_slide_param(c, keep), fd = 1e-4 * len;
  double m[2];
  for (int side = 0; side < 2; ++side) {
    avm_fit_slide_point(c, u0 + (side ? fd : -fd), xi);
    update_tn(b, i);
    evaluate(b, ring, n, delta, &h1);
    m[side] = h1.measure;
  }
  memcpy(xi, keep, sizeof keep);
  if (b->tn) memcpy(b->tn + 3 * i, tn_keep, sizeof tn_keep);
  if (!(m[0] != m[1]) || !isfinite(m[0] - m[1])) return 0;
  const double dir = m[1] < m[0] ? 1.0 : -1.0;
  double step = kFirstStep * len;
  for (int k = 0; k <= kHalvings; ++k, step *= 0.5) {
    avm_fit_slide_point(c, u0 + dir * step, xi);
    update_tn(b, i);
    if (evaluate(b, ring, n, delta, &h1) && h1.measure < h0.measure - 1e-12 * fabs(h0.measure) &&
        keeps_valid(&h0, &h1, 0, free_move)) {
      for (int r = 0; r < n; ++r) b->active[ring[r]] = 1;
      return 1;
    }
  }
  memcpy(xi, keep, sizeof keep);
  if (b->tn) memcpy(b->tn + 3 * i, tn_keep, sizeof tn_keep);
  return 0;
}

static int move_any(Barrier* b, int32_t i, int how, int free_move) {
  if (how == kOnSurface) return move_node(b, i, free_move);
  if (how == kAlongCurve) return move_curve_node(b, i, &b->slide.curve[b->slide.node_curve[i]], free_move);
  return 0;
}

/* Whether node i needs work: off its surface, or its neighbourhood has an invalid corner or one
 * below kActiveSine. */
static int needs_work(const Barrier* b, int32_t i) {
  int32_t ring[kMaxRing];
  const int n = ring_of(b, i, ring);
  Hood h;
  if (n < 0 || !evaluate(b, ring, n, kDeltaValid, &h)) return 0;
  const AvmFitState* s = b->s;
  if (how_moves(b, (size_t)i) == kOnSurface &&
      avm_bvh_closest(s->bvh[s->node_component[i]], s->x + 3 * i, NULL, NULL) > 1e-9)
    return 1;
  return h.invalid > 0 || h.worst < kActiveSine - AVM_QUAD_FOLD_MARGIN;
}

/* ------------------------------------------------------------------ patch untangling
 *
 * Single-node moves that may never invalidate a valid corner cannot undo a fold whose repair
 * passes through worse states. So, where a node has an invalid corner, the free nodes of a patch
 * around it (all nodes within kPatchRings[r] quad rings) minimise the patch's regularised measure
 * jointly (block Gauss-Seidel: each node in turn, its move accepted when the measure drops, with
 * no validity rule), and the patch result is kept only when it has fewer invalid corners than
 * before, no corner of the patch or of the ring around it (every corner the moves can change)
 * that was valid turned invalid, and no more inverted or out-of-angle-bar quads; otherwise the
 * patch goes back. The per-corner guarantee of the stage therefore still holds. */
static const int kPatchRings[] = {2, 4};
enum { kPatchPasses = 12, kMaxPatch = 1024 };

/* The corners at node v: bits 2a and 2a + 1 of valid set when v's corner in its a-th quad is valid
 * by the fold definition and about the target's normal (b->tn; always set without it). */
typedef struct NodeCorners {
  uint16_t valid;
  uint8_t invalid;
} NodeCorners;

static void node_corners(const Barrier* b, int32_t v, NodeCorners* out) {
  const AvmFitState* s = b->s;
  const int32_t count = b->nq_off[v + 1] - b->nq_off[v];
  out->valid = 0, out->invalid = 0;
  if (count > kMaxValence) return;
  double nn[3];
  avm_quad_node_normal(s->x, s->quads, b->nq + b->nq_off[v], count, nn);
  for (int32_t a = 0; a < count; ++a) {
    const int32_t* quad = s->quads + 4 * b->nq[b->nq_off[v] + a];
    const int k = corner_of(quad, v);
    const int ok_m = avm_quad_corner_margin(s->x, quad, k, nn) >= AVM_QUAD_FOLD_MARGIN;
    const int ok_t = !b->tn || avm_quad_corner_sine(s->x, quad, k, b->tn + 3 * v) >= AVM_QUAD_FOLD_MARGIN;
    out->valid |= (uint16_t)((ok_m | ok_t << 1) << (2 * a));
    out->invalid += !(ok_m && ok_t);
  }
}

/* Quad q: bit 0 inverted (a corner turned over against the quad's own normal), bit 1 a corner angle
 * outside the angle bar, bit 2 a corner invalid (node_corners' definition). */
static int quad_faults(const Barrier* b, int32_t q) {
  const AvmFitState* s = b->s;
  const int32_t* quad = s->quads + 4 * q;
  double on[3];
  own_normal(s->x, quad, on);
  int f = 0;
  for (int k = 0; k < 4; ++k) {
    const int32_t v = quad[k];
    const double* o = s->x + 3 * v;
    const double la = avm_dist3(s->x + 3 * quad[(k + 1) & 3], o), lb = avm_dist3(s->x + 3 * quad[(k + 3) & 3], o);
    if (!(avm_quad_corner_sine(s->x, quad, k, on) > 0)) f |= 1;
    if (!angle_in_range(s->x, quad, k, la, lb, 0.0)) f |= 2;
    const int32_t count = b->nq_off[v + 1] - b->nq_off[v];
    double nn[3];
    avm_quad_node_normal(s->x, s->quads, b->nq + b->nq_off[v], count, nn);
    if (avm_quad_corner_margin(s->x, quad, k, nn) < AVM_QUAD_FOLD_MARGIN ||
        (b->tn && avm_quad_corner_sine(s->x, quad, k, b->tn + 3 * v) < AVM_QUAD_FOLD_MARGIN))
      f |= 4;
  }
  return f;
}

/* Per-part scratch of the untangling (components are disjoint, so the halves never share an
 * entry of the node and quad stamps). */
typedef struct Patch {
  int32_t* nodes;  /* the patch (BFS order), then the ring around it: n_all in all */
  NodeCorners* before;
  double* keep;    /* positions of the patch nodes */
  double* keep_tn; /* and their target normals (when b->tn) */
  int32_t* quads;  /* quads of the patch and ring nodes */
  int n_patch, n_all, n_quads;
} Patch;

typedef struct Untangle {
  Barrier* b;
  uint8_t* seeded; /* node lies in a patch already tried in this round (not a seed again) */
  int32_t *node_stamp, *quad_stamp; /* n_nodes and n_quads entries */
  int32_t stamp[2];
  Patch patch[2];
  size_t tried[2], kept[2], fixed[2]; /* patches tried, kept, invalid corners removed */
} Untangle;

/* Gathers the patch of rings quad rings around seed and the ring around it. Returns 0 when the
 * patch would exceed kMaxPatch nodes. */
static int gather(Untangle* u, int part, int32_t seed, int rings) {
  Barrier* b = u->b;
  Patch* p = &u->patch[part];
  const int32_t stamp = u->stamp[part] += 2; /* even stamps part 0, odd part 1 */
  int n = 0, level_begin = 0;
  p->nodes[n++] = seed, u->node_stamp[seed] = stamp;
  for (int r = 0; r <= rings; ++r) {
    const int level_end = n;
    if (r == rings) p->n_patch = n;
    for (int k = level_begin; k < level_end; ++k) {
      const int32_t v = p->nodes[k];
      for (int32_t a = b->nq_off[v]; a < b->nq_off[v + 1]; ++a)
        for (int c = 0; c < 4; ++c) {
          const int32_t w = b->s->quads[4 * b->nq[a] + c];
          if (u->node_stamp[w] == stamp) continue;
          if (n == kMaxPatch) return 0;
          u->node_stamp[w] = stamp, p->nodes[n++] = w;
        }
    }
    level_begin = level_end;
  }
  p->n_all = n;
  p->n_quads = 0;
  for (int k = 0; k < n; ++k) {
    const int32_t v = p->nodes[k];
    for (int32_t a = b->nq_off[v]; a < b->nq_off[v + 1]; ++a) {
      const int32_t q = b->nq[a];
      if (u->quad_stamp[q] == stamp) continue;
      if (p->n_quads == kMaxPatch * kMaxValence) return 0;
      u->quad_stamp[q] = stamp, p->quads[p->n_quads++] = q;
    }
  }
  return 1;
}

/* Quads of the patch and its ring that are inverted, and that fail the angle bar. */
static void patch_faults(const Barrier* b, const Patch* p, int* inverted, int* failing) {
  *inverted = 0, *failing = 0;
  for (int k = 0; k < p->n_quads; ++k) {
    const int f = quad_faults(b, p->quads[k]);
    *inverted += f & 1, *failing += (f & 2) != 0;
  }
}

/* Untangles the patch around seed; returns the number of invalid corners it removed (0 when the
 * patch went back). */
static int untangle_patch(Untangle* u, int part, int32_t seed, int rings) {
  Barrier* b = u->b;
  AvmFitState* s = b->s;
  Patch* p = &u->patch[part];
  if (!gather(u, part, seed, rings)) return 0;
  for (int k = 0; k < p->n_patch; ++k) u->seeded[p->nodes[k]] = 1;
  int invalid0 = 0, inverted0, angle0;
  for (int k = 0; k < p->n_all; ++k) {
    node_corners(b, p->nodes[k], &p->before[k]);
    invalid0 += p->before[k].invalid;
  }
  if (!invalid0) return 0;
  patch_faults(b, p, &inverted0, &angle0);
  for (int k = 0; k < p->n_patch; ++k) {
    memcpy(p->keep + 3 * k, s->x + 3 * p->nodes[k], 3 * sizeof(double));
    if (b->tn) memcpy(p->keep_tn + 3 * k, b->tn + 3 * p->nodes[k], 3 * sizeof(double));
  }
  ++u->tried[part];
  for (int pass = 0; pass < kPatchPasses; ++pass) {
    int moved = 0;
    for (int k = 0; k < p->n_patch; ++k) {
      const int32_t v = p->nodes[k];
      moved += move_any(b, v, how_moves(b, (size_t)v), 1);
    }
    if (!moved) break;
  }
  int invalid1 = 0, inverted1, angle1, lost = 0;
  for (int k = 0; k < p->n_all && !lost; ++k) {
    NodeCorners now;
    node_corners(b, p->nodes[k], &now);
    invalid1 += now.invalid;
    lost = (p->before[k].valid & ~now.valid) != 0;
  }
  patch_faults(b, p, &inverted1, &angle1);
  if (!lost && invalid1 < invalid0 && inverted1 <= inverted0 && angle1 <= angle0) {
    ++u->kept[part];
    for (int k = 0; k < p->n_all; ++k) b->active[p->nodes[k]] = 1;
    return invalid0 - invalid1;
  }
  for (int k = 0; k < p->n_patch; ++k) {
    memcpy(s->x + 3 * p->nodes[k], p->keep + 3 * k, 3 * sizeof(double));
    if (b->tn) memcpy(b->tn + 3 * p->nodes[k], p->keep_tn + 3 * k, 3 * sizeof(double));
  }
  return 0;
}

static void untangle_part(void* user, int part, size_t begin, size_t end) {
  (void)begin, (void)end;
  Untangle* u = (Untangle*)user;
  const AvmFitState* s = u->b->s;
  for (size_t r = 0; r < sizeof kPatchRings / sizeof kPatchRings[0]; ++r) {
    for (size_t i = 0; i < s->n_nodes; ++i)
      if ((s->node_component[i] == AVM_COMPONENT_WALL) == (part == 0)) u->seeded[i] = 0;
    for (size_t i = 0; i < s->n_nodes; ++i) {
      if ((s->node_component[i] == AVM_COMPONENT_WALL) != (part == 0) || u->seeded[i]) continue;
      NodeCorners c;
      node_corners(u->b, (int32_t)i, &c);
      if (c.invalid) u->fixed[part] += (size_t)untangle_patch(u, part, (int32_t)i, kPatchRings[r]);
    }
  }
}

/* Runs the patch untangling over the whole mesh (the wall and the leaflets side by side). */
static AvmStatus untangle(Barrier* b) {
  const AvmFitState* s = b->s;
  Untangle u;
  memset(&u, 0, sizeof u);
  u.b = b, u.stamp[1] = 1;
  u.node_stamp = (int32_t*)calloc(s->n_nodes + 1, sizeof(int32_t));
  u.quad_stamp = (int32_t*)calloc(s->n_quads + 1, sizeof(int32_t));
  u.seeded = (uint8_t*)calloc(s->n_nodes + 1, 1);
  int ok = u.node_stamp && u.quad_stamp && u.seeded;
  for (int part = 0; part < 2 && ok; ++part) {
    Patch* p = &u.patch[part];
    p->nodes = (int32_t*)malloc(kMaxPatch * sizeof(int32_t));
    p->before = (NodeCorners*)malloc(kMaxPatch * sizeof(NodeCorners));
    p->keep = (double*)malloc(3 * kMaxPatch * sizeof(double));
    p->keep_tn = (double*)malloc(3 * kMaxPatch * sizeof(double));
    p->quads = (int32_t*)malloc(kMaxPatch * kMaxValence * sizeof(int32_t));
    ok = p->nodes && p->before && p->keep && p->keep_tn && p->quads;
  }
  if (ok) avm_parallel_halves(s->params->num_threads, 2, untangle_part, &u);
  for (int part = 0; part < 2; ++part)
    free(u.patch[part].nodes), free(u.patch[part].before), free(u.patch[part].keep), free(u.patch[part].keep_tn),
        free(u.patch[part].quads);
  free(u.node_stamp), free(u.quad_stamp), free(u.seeded);
  return ok ? AVM_OK : avm_fail(s->ctx, AVM_ERR_NO_MEMORY, "fit: out of memory in the quality stage");
}

/* One sweep's work split by component (avm_parallel_halves with n = 2): part 0 the wall, part 1
 * the leaflets. A node's neighbourhood lies in its own component and components share no node,
 * so the halves touch disjoint data and the result does not depend on the split. Phase 0 moves the
 * nodes marked in now; phase 1 keeps a mark in b->active only where the node needs work. */
typedef struct SweepJob {
  Barrier* b;
  const uint8_t* now;
  int phase;
  size_t moved[2], tried[2];
} SweepJob;

static void sweep_part(void* user, int part, size_t begin, size_t end) {
  (void)begin, (void)end;
  SweepJob* job = (SweepJob*)user;
  Barrier* b = job->b;
  const AvmFitState* s = b->s;
  size_t moved = 0, tried = 0;
  for (size_t i = 0; i < s->n_nodes; ++i) {
    if ((s->node_component[i] == AVM_COMPONENT_WALL) != (part == 0)) continue;
    const int how = how_moves(b, i);
    if (job->phase == 0) {
      if (!job->now[i] || how == kStays) continue;
      ++tried;
      moved += (size_t)move_any(b, (int32_t)i, how, 0);
    } else if (b->active[i]) {
      b->active[i] = how != kStays && needs_work(b, (int32_t)i);
    }
  }
  job->moved[part] = moved, job->tried[part] = tried;
}

/* Sweeps from the nodes marked in job->b->active until one moves no node (at most quality_sweeps),
 * reporting progress over [from, to] of the stage's share. */
static AvmStatus run_sweeps(SweepJob* job, double from, double to) {
  Barrier* b = job->b;
  AvmFitState* s = b->s;
  const size_t n = s->n_nodes;
  uint8_t* now = (uint8_t*)job->now;
  const int sweeps = s->params->quality_sweeps;
  for (int sweep = 0; sweep < sweeps; ++sweep) {
    memcpy(now, b->active, n);
    memset(b->active, 0, n);
    job->phase = 0;
    avm_parallel_halves(s->params->num_threads, 2, sweep_part, job);
    const size_t moved = job->moved[0] + job->moved[1], tried = job->tried[0] + job->tried[1];
    job->phase = 1; /* a moved node's neighbours join only when they need work */
    avm_parallel_halves(s->params->num_threads, 2, sweep_part, job);
    const double f = from + (to - from) * (sweep + 1) / (double)sweeps;
    if (avm_fit_report(s, AVM_FIT_STAGE_QUALITY, -1, NULL, -1.0,
                       avm_fit_stage_start(AVM_FIT_STAGE_QUALITY) + avm_fit_stage_share(AVM_FIT_STAGE_QUALITY) * f))
      return avm_fail(s->ctx, AVM_ERR_CANCELLED, "fit: cancelled in the quality stage");
    if (!moved || !tried) break;
  }
  return AVM_OK;
}

AvmStatus avm_fit_stage_quality(AvmFitState* s, const AvmQuadMesh* templ, const AvmFitTargets* targets) {
  const size_t n = s->n_nodes;
  if (s->params->quality_sweeps <= 0) return AVM_OK;
  Barrier b;
  memset(&b, 0, sizeof b);
  b.s = s;
  int32_t *nq_off = NULL, *nq = NULL;
  AvmStatus st = s->params->quality_boundary ? avm_fit_slide_init(&b.slide, s->ctx, n, s->x, templ, targets) : AVM_OK;
  if (st == AVM_OK) st = avm_fit_node_quads(s, &nq_off, &nq);
  if (st != AVM_OK) {
    avm_fit_slide_free(&b.slide);
    return st;
  }
  b.nq_off = nq_off, b.nq = nq;
  b.active = (uint8_t*)calloc(n + 1, 1);
  uint8_t* now = (uint8_t*)calloc(n + 1, 1);
  if (!b.active || !now) {
    free(nq_off), free(nq), free(b.active), free(now);
    avm_fit_slide_free(&b.slide);
    return avm_fail(s->ctx, AVM_ERR_NO_MEMORY, "fit: out of memory in the quality stage");
  }
  if (s->params->quality_target_normal && (b.tn = (double*)malloc(3 * n * sizeof(double) + 1)) != NULL) {
    /* each target's winding against the mesh's, by the majority of nodes */
    double agree[AVM_COMPONENT_COUNT] = {0};
    for (size_t v = 0; v < n; ++v) {
      double nn[3], t[3] = {0, 0, 0};
      const int c = s->node_component[v];
      target_normal(s, c, s->x + 3 * v, t);
      memcpy(b.tn + 3 * v, t, sizeof t);
      const int32_t count = nq_off[v + 1] - nq_off[v];
      avm_quad_node_normal(s->x, s->quads, nq + nq_off[v], count, nn);
      if (c >= 0 && c < AVM_COMPONENT_COUNT) agree[c] += avm_dot3(nn, t) >= 0 ? 1 : -1;
    }
    for (int c = 0; c < AVM_COMPONENT_COUNT; ++c) b.tn_sign[c] = agree[c] >= 0 ? 1.0 : -1.0;
    for (size_t v = 0; v < n; ++v)
      for (int d = 0; d < 3; ++d) b.tn[3 * v + d] *= b.tn_sign[s->node_component[v]];
  }
  SweepJob job = {&b, now, 1, {0, 0}, {0, 0}};
  memset(b.active, 1, n);
  avm_parallel_halves(s->params->num_threads, 2, sweep_part, &job);
  s->stage_iteration = 0;
  /* sweeps, then (when a corner is still invalid) the patch untangling and sweeps again from the
   * nodes of the patches it kept */
  const int untangling = s->params->quality_untangle;
  st = run_sweeps(&job, 0.0, untangling ? 0.5 : 1.0);
  if (st == AVM_OK && untangling) {
    st = untangle(&b);
    if (st == AVM_OK) st = run_sweeps(&job, 0.5, 1.0);
  }
  free(nq_off), free(nq), free(b.active), free(now), free(b.tn);
  avm_fit_slide_free(&b.slide);
  return st;
}
