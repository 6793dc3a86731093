/* Stage 6 (avm_fit_barrier.c): one node's neighbourhood, the measure the sweeps lower on it, the
 * validity of its corners and the acceptance test of a move (avm_fit_barrier.h). A corner is valid
 * by core/avm_quad_metrics' fold definition (its sine about its node's area-weighted normal and
 * about its quad's own normal, the smaller, at least AVM_QUAD_FOLD_MARGIN) and, with
 * quality_target_normal, about its target surface's normal too. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "avm_fit_barrier.h"
#include "avm_internal.h"
#include "avm_quad_metrics.h"
#include "avm_vec3.h"

static int corner_of(const int32_t* quad, int32_t v) {
  for (int k = 0; k < 4; ++k)
    if (quad[k] == v) return k;
  return -1;
}

int avm_barrier_ring(const AvmBarrier* b, int32_t i, int32_t* ring) {
  const int32_t* q = b->s->quads;
  int n = 0;
  ring[n++] = i;
  if (b->nq_off[i + 1] - b->nq_off[i] > AVM_BARRIER_MAX_VALENCE) return -1;
  for (int32_t a = b->nq_off[i]; a < b->nq_off[i + 1]; ++a)
    for (int k = 0; k < 4; ++k) {
      const int32_t v = q[4 * b->nq[a] + k];
      int seen = 0;
      for (int m = 0; m < n && !seen; ++m) seen = ring[m] == v;
      if (seen) continue;
      if (n == AVM_BARRIER_MAX_RING) return -1;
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

int avm_barrier_evaluate(const AvmBarrier* b, const int32_t* ring, int n, double delta, AvmBarrierHood* h) {
  const AvmFitState* s = b->s;
  h->measure = 0, h->worst = INFINITY, h->ratio = 1, h->corners = 0, h->invalid = 0;
  for (int r = 0; r < n; ++r) {
    const int32_t v = ring[r];
    const int32_t count = b->nq_off[v + 1] - b->nq_off[v];
    if (count > AVM_BARRIER_MAX_VALENCE) return 0;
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

int avm_barrier_keeps_valid(const AvmBarrierHood* before, const AvmBarrierHood* after, int onto_surface,
                            int free_move) {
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

void avm_barrier_node_corners(const AvmBarrier* b, int32_t v, AvmBarrierNodeCorners* out) {
  const AvmFitState* s = b->s;
  const int32_t count = b->nq_off[v + 1] - b->nq_off[v];
  out->valid = 0, out->invalid = 0;
  if (count > AVM_BARRIER_MAX_VALENCE) return;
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

int avm_barrier_quad_faults(const AvmBarrier* b, int32_t q) {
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
