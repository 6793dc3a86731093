/* Target curves as users draw them (avm_fit_internal.h): a smoothed copy for the arc-length
 * correspondence, and boundary partners near the drawn polyline. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "avm/avm_template.h"
#include "avm_fit_internal.h"
#include "avm_closest_point.h"
#include "avm_internal.h"

#include "avm_vec3.h"

/* Target curves as users draw them (a few clicks joined by geodesics along the surface's
 * edges, Widgets/CurveAnnotationWidget) zig-zag along triangle edges, double back at every
 * click (click point, its vertex, next path) and have uneven point spacing; their arc length
 * runs 15-30% longer than the curve's and unevenly so. Arc-length correspondence on such a
 * polyline puts boundary nodes unevenly and on the zig-zag's corners, which squeezes and
 * folds the boundary row of quads. So the correspondence runs on a smoothed copy (spikes
 * removed, resampled every kDrawnStep, Gaussian-averaged over kDrawnSigma of arc length,
 * open curves reflected through their end points, so those stay), and each node then goes
 * from its point q on the smoothed copy towards the point r where the drawn polyline
 * crosses the plane through q normal to the copy (the crossing nearest to q, searched
 * within kDrawnWindow of arc length around the corresponding place) until it
 * is kDrawnTolerance from r (or to q when q is closer): boundary nodes lie within 0.025 mm
 * of the drawn polyline, evenly spaced, without following its zig-zag (0.1-0.2 mm, the
 * size of the template's smallest cells at the commissures). Polylines that do not zig-zag
 * (kZigzagShare below: sampled from a smooth curve) keep the plain arc-length correspondence on
 * the polyline itself. */
static const double kDrawnSigma = 0.6, kDrawnStep = 0.1, kDrawnWindow = 2.0, kDrawnTolerance = 0.025;

/* A polyline zig-zags when more than kZigzagShare of its inner points (spikes removed)
 * turn by more than kZigzagTurn: the widget's geodesic paths on the GUI test's case turn
 * that much at 60-80% of their points, the case's own curves (sampled from the smooth
 * curves, 17-36 points) at 0-8%. Only zig-zag polylines get the smoothed correspondence;
 * the others keep their nodes exactly on the polyline by arc length. */
static const double kZigzagTurn = 30.0, kZigzagShare = 0.25;

void avm_fit_drawn_free(AvmFitDrawnCurve* d) {
  avm_fit_curve_free(&d->raw);
  avm_fit_curve_free(&d->sm);
  free(d->sm_raw);
  d->sm_raw = NULL;
}

/* Builds sm and sm_raw from raw. Returns 0 when out of memory. */
static int drawn_smooth(AvmFitDrawnCurve* d) {
  const AvmFitCurve* r = &d->raw;
  const size_t n = r->n;
  avm_fit_curve_free(&d->sm);
  free(d->sm_raw);
  d->sm_raw = NULL;
  /* 1. Spikes: drop interior points where the polyline turns back (turn > 143 degrees),
   * repeatedly; keep[] indexes raw points. Loops keep their closing point. */
  size_t* keep = (size_t*)malloc((n + 1) * sizeof(size_t));
  if (!keep) return 0;
  size_t m = 0;
  for (size_t i = 0; i < n; ++i) keep[m++] = i;
  for (int pass = 0, changed = 1; changed && pass < 8; ++pass) {
    changed = 0;
    size_t w = 0;
    for (size_t i = 0; i < m; ++i) {
      if (i > 0 && i + 1 < m && w > 0) {
        const double *a = r->p + 3 * keep[w - 1], *b = r->p + 3 * keep[i], *c = r->p + 3 * keep[i + 1];
        double u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, v[3] = {c[0] - b[0], c[1] - b[1], c[2] - b[2]};
        double lu = sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]), lv = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
        if (lu == 0 || lv == 0 || u[0] * v[0] + u[1] * v[1] + u[2] * v[2] < -0.8 * lu * lv) {
          changed = 1;
          continue;
        }
      }
      keep[w++] = keep[i];
    }
    m = w;
  }
  size_t turns = 0;
  const double cos_turn = cos(kZigzagTurn * AVM_PI / 180.0);
  for (size_t i = 1; i + 1 < m; ++i) {
    const double *a = r->p + 3 * keep[i - 1], *b = r->p + 3 * keep[i], *c = r->p + 3 * keep[i + 1];
    double u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, v[3] = {c[0] - b[0], c[1] - b[1], c[2] - b[2]};
    double lu = sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]), lv = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    turns += lu > 0 && lv > 0 && u[0] * v[0] + u[1] * v[1] + u[2] * v[2] < cos_turn * lu * lv;
  }
  d->drawn = m >= 3 && (double)turns > kZigzagShare * (double)(m - 2);
  if (!d->drawn) { /* correspondence on raw itself */
    free(keep);
    d->sm.p = (double*)malloc(3 * n * sizeof(double));
    d->sm.cum = (double*)malloc(n * sizeof(double));
    d->sm_raw = (double*)malloc(n * sizeof(double));
    if (!d->sm.p || !d->sm.cum || !d->sm_raw) return 0;
    memcpy(d->sm.p, r->p, 3 * n * sizeof(double));
    memcpy(d->sm.cum, r->cum, n * sizeof(double));
    memcpy(d->sm_raw, r->cum, n * sizeof(double));
    d->sm.n = n, d->sm.closed = r->closed, d->sm.length = r->length;
    return 1;
  }
  /* 2. Resample the despiked polyline evenly (its own arc length), remembering raw's. */
  double total = 0;
  for (size_t i = 1; i < m; ++i) total += avm_dist3(r->p + 3 * keep[i - 1], r->p + 3 * keep[i]);
  size_t k = total > 0 ? (size_t)ceil(total / kDrawnStep) : 1;
  if (k < 2) k = 2;
  if (k > 200000) k = 200000;
  double* q = (double*)malloc(3 * (k + 1) * sizeof(double));
  double* qr = (double*)malloc((k + 1) * sizeof(double));
  double* out = (double*)malloc(3 * (k + 1) * sizeof(double));
  if (!q || !qr || !out || m < 2) {
    free(keep), free(q), free(qr), free(out);
    return q && qr && out ? -1 : 0;
  }
  size_t seg = 0;
  double seg_start = 0;
  for (size_t j = 0; j <= k; ++j) {
    double sj = total * (double)j / (double)k;
    for (;;) {
      double l = avm_dist3(r->p + 3 * keep[seg], r->p + 3 * keep[seg + 1]);
      if (seg + 2 >= m || sj <= seg_start + l) break;
      seg_start += l, ++seg;
    }
    const double *a = r->p + 3 * keep[seg], *b = r->p + 3 * keep[seg + 1];
    double l = avm_dist3(a, b), f = l > 0 ? (sj - seg_start) / l : 0;
    f = f < 0 ? 0 : f > 1 ? 1 : f;
    for (int e = 0; e < 3; ++e) q[3 * j + e] = a[e] + f * (b[e] - a[e]);
    qr[j] = r->cum[keep[seg]] + f * (r->cum[keep[seg + 1]] - r->cum[keep[seg]]);
  }
  free(keep);
  /* 3. Gaussian average over kDrawnSigma of arc length: loops periodically (points 0..k-1,
   * point k = point 0), open curves with the window shrunk symmetrically at the ends (end
   * points stay). */
  const double h = total / (double)k;
  const double sig = h > 0 ? kDrawnSigma / h : 0;
  const long half = (long)ceil(3 * sig);
  const long kk = (long)k;
  for (long j = 0; j <= kk; ++j) {
    double acc[3] = {0, 0, 0}, wsum = 0;
    for (long o = -half; o <= half; ++o) {
      long idx = j + o;
      double w = sig > 0 ? exp(-0.5 * (double)(o * o) / (sig * sig)) : (o == 0), pt[3];
      if (d->raw.closed) {
        idx = ((idx % kk) + kk) % kk;
        memcpy(pt, q + 3 * idx, sizeof pt);
      } else {
        /* beyond an end: the point reflection of the curve through that end point, which
         * keeps the end point and the curve's direction there */
        const double* end = idx < 0 ? q : idx > kk ? q + 3 * kk : NULL;
        long mi = idx < 0 ? -idx : idx > kk ? 2 * kk - idx : idx;
        mi = mi < 0 ? 0 : mi > kk ? kk : mi;
        for (int e = 0; e < 3; ++e) pt[e] = end ? 2 * end[e] - q[3 * mi + e] : q[3 * mi + e];
      }
      for (int e = 0; e < 3; ++e) acc[e] += w * pt[e];
      wsum += w;
    }
    for (int e = 0; e < 3; ++e) out[3 * j + e] = wsum > 0 ? acc[e] / wsum : q[3 * j + e];
  }
  if (d->raw.closed) memcpy(out + 3 * k, out, 3 * sizeof(double));
  free(q);
  d->sm.p = out;
  d->sm.n = k + 1;
  d->sm.closed = d->raw.closed;
  d->sm.cum = (double*)malloc((k + 1) * sizeof(double));
  d->sm_raw = qr;
  if (!d->sm.cum) return 0;
  avm_fit_curve_measure(&d->sm);
  return 1;
}

/* The drawn curve from n points (loops: closed). Returns 0 when out of memory; a curve with
 * fewer than 2 distinct points leaves sm empty (n < 2). */
int avm_fit_drawn_make(AvmFitDrawnCurve* d, size_t n, const double* xyz, int closed) {
  memset(d, 0, sizeof *d);
  if (!avm_fit_curve_from_points(&d->raw, n, xyz, closed)) return 0;
  if (d->raw.n < 2) return 1;
  return drawn_smooth(d) != 0;
}

int avm_fit_drawn_reverse(AvmFitDrawnCurve* d) {
  avm_fit_curve_reverse(&d->raw);
  return drawn_smooth(d) != 0;
}

/* The point of raw where it crosses the plane through q normal to t, nearest to q, among
 * raw's segments that overlap raw arc lengths [lo, hi] (wrapped for loops); the point of
 * those segments nearest to q when none crosses. */
static void raw_crossing_in(const AvmFitCurve* c, const double q[3], const double t[3], double lo, double hi,
                            double out[3]) {
  double best = INFINITY, best_near = INFINITY, near[3] = {q[0], q[1], q[2]};
  for (size_t i = 0; i + 1 < c->n; ++i) {
    double s0 = c->cum[i], s1 = c->cum[i + 1];
    int in = s1 >= lo && s0 <= hi;
    if (c->closed) in = in || (s1 >= lo - c->length && s0 <= hi - c->length) || (s1 >= lo + c->length && s0 <= hi + c->length);
    if (!in) continue;
    const double *a = c->p + 3 * i, *b = c->p + 3 * (i + 1);
    double pt[3];
    avm_closest_point_on_segment(q, a, b, pt);
    double dd = avm_dist3(pt, q);
    if (dd < best_near) best_near = dd, memcpy(near, pt, sizeof pt);
    double da = (a[0] - q[0]) * t[0] + (a[1] - q[1]) * t[1] + (a[2] - q[2]) * t[2];
    double db = (b[0] - q[0]) * t[0] + (b[1] - q[1]) * t[1] + (b[2] - q[2]) * t[2];
    if (da * db > 0 || da == db) continue;
    double g = da / (da - db), x[3] = {a[0] + g * (b[0] - a[0]), a[1] + g * (b[1] - a[1]), a[2] + g * (b[2] - a[2])};
    double dx = avm_dist3(x, q);
    if (dx < best) best = dx, memcpy(out, x, sizeof x);
  }
  if (!(best < INFINITY)) memcpy(out, near, sizeof near);
}

/* Boundary partner at arc length s of the smoothed copy: the point q there moved towards
 * the drawn polyline's crossing of q's normal plane until kDrawnTolerance from it. */
void avm_fit_drawn_eval(const AvmFitDrawnCurve* d, double s, double out[3]) {
  const AvmFitCurve* c = &d->sm;
  double q[3], qa[3], qb[3], t[3];
  avm_fit_curve_eval(c, s, q);
  if (!d->drawn) {
    memcpy(out, q, sizeof q);
    return;
  }
  if (c->closed) {
    s = fmod(s, c->length);
    if (s < 0) s += c->length;
  }
  s = s < 0 ? 0 : s > c->length ? c->length : s;
  const double delta = 2 * kDrawnStep;
  avm_fit_curve_eval(c, c->closed || s - delta > 0 ? s - delta : 0, qa);
  avm_fit_curve_eval(c, c->closed || s + delta < c->length ? s + delta : c->length, qb);
  for (int e = 0; e < 3; ++e) t[e] = qb[e] - qa[e];
  double tl = sqrt(t[0] * t[0] + t[1] * t[1] + t[2] * t[2]);
  for (int e = 0; e < 3; ++e) t[e] = tl > 0 ? t[e] / tl : 0;
  size_t lo = avm_fit_curve_segment_at(c, s), hi = lo + 1 < c->n ? lo + 1 : lo;
  double seg = c->cum[hi] - c->cum[lo], f = seg > 0 ? (s - c->cum[lo]) / seg : 0;
  double r = d->sm_raw[lo] + f * (d->sm_raw[hi] - d->sm_raw[lo]);
  double near[3];
  raw_crossing_in(&d->raw, q, t, r - kDrawnWindow, r + kDrawnWindow, near);
  double gap = avm_dist3(q, near), toward = gap > kDrawnTolerance ? kDrawnTolerance / gap : 1.0;
  for (int e = 0; e < 3; ++e) out[e] = near[e] + toward * (q[e] - near[e]);
}
