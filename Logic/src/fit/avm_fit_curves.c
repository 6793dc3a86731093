/* Target curves for the fit: landmark anchors (given or derived), curve orientation and
 * the anchored arc-length correspondence of template boundary node sets (avm_fit.h). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "avm/avm_template.h"
#include "avm_fit_internal.h"
#include "avm_internal.h"

#include "avm_vec3.h"

/* A working copy of a polyline: points (closed loops repeat the first point at the end)
 * and cumulative arc length. */
typedef struct FitCurve {
  size_t n;
  double* p;
  double* cum;
  int closed;
  double length;
} FitCurve;

static void curve_free(FitCurve* c) {
  free(c->p);
  free(c->cum);
  memset(c, 0, sizeof *c);
}

static double dist3(const double* a, const double* b) {
  double dx = a[0] - b[0], dy = a[1] - b[1], dz = a[2] - b[2];
  return sqrt(dx * dx + dy * dy + dz * dz);
}

/* Closest point pt to q on segment ab; returns its parameter in [0, 1]. */
static double closest_on_segment(const double* a, const double* b, const double* q, double pt[3]) {
  double ab[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, aq[3] = {q[0] - a[0], q[1] - a[1], q[2] - a[2]};
  double l2 = ab[0] * ab[0] + ab[1] * ab[1] + ab[2] * ab[2];
  double f = l2 > 0 ? (ab[0] * aq[0] + ab[1] * aq[1] + ab[2] * aq[2]) / l2 : 0;
  f = f < 0 ? 0 : f > 1 ? 1 : f;
  for (int d = 0; d < 3; ++d) pt[d] = a[d] + f * ab[d];
  return f;
}

static void curve_measure(FitCurve* c) {
  c->cum[0] = 0;
  for (size_t i = 1; i < c->n; ++i) c->cum[i] = c->cum[i - 1] + dist3(c->p + 3 * (i - 1), c->p + 3 * i);
  c->length = c->cum[c->n - 1];
}

/* Copy n points (dropping consecutive duplicates); closed appends the first point. */
static int curve_from_points(FitCurve* c, size_t n, const double* xyz, int closed) {
  memset(c, 0, sizeof *c);
  c->p = (double*)malloc(3 * (n + 1) * sizeof(double));
  c->cum = (double*)malloc((n + 1) * sizeof(double));
  if (!c->p || !c->cum) {
    curve_free(c);
    return 0;
  }
  size_t m = 0;
  for (size_t i = 0; i < n; ++i) {
    if (m > 0 && dist3(c->p + 3 * (m - 1), xyz + 3 * i) < 1e-9) continue;
    memcpy(c->p + 3 * m++, xyz + 3 * i, 3 * sizeof(double));
  }
  if (closed && m > 1 && dist3(c->p, c->p + 3 * (m - 1)) < 1e-9) --m; /* already closed by hand */
  if (closed && m > 0) {
    memcpy(c->p + 3 * m, c->p, 3 * sizeof(double));
    ++m;
  }
  c->n = m;
  c->closed = closed;
  if (m >= 2) curve_measure(c);
  return 1;
}

static void curve_reverse(FitCurve* c) {
  for (size_t i = 0, j = c->n - 1; i < j; ++i, --j)
    for (int d = 0; d < 3; ++d) {
      double t = c->p[3 * i + d];
      c->p[3 * i + d] = c->p[3 * j + d];
      c->p[3 * j + d] = t;
    }
  curve_measure(c);
}

/* Index lo of the polyline segment [lo, lo + 1] holding arc length s (0 <= s <= length). */
static size_t segment_at(const FitCurve* c, double s) {
  size_t lo = 0, hi = c->n - 1;
  while (hi - lo > 1) {
    size_t mid = (lo + hi) / 2;
    if (c->cum[mid] <= s)
      lo = mid;
    else
      hi = mid;
  }
  return lo;
}

/* Point at arc length s (clamped for open curves, wrapped for loops). */
static void curve_eval(const FitCurve* c, double s, double out[3]) {
  if (c->closed) {
    s = fmod(s, c->length);
    if (s < 0) s += c->length;
  }
  if (s <= 0) {
    memcpy(out, c->p, 3 * sizeof(double));
    return;
  }
  if (s >= c->length) {
    memcpy(out, c->p + 3 * (c->n - 1), 3 * sizeof(double));
    return;
  }
  size_t lo = segment_at(c, s), hi = lo + 1 < c->n ? lo + 1 : lo;
  double seg = c->cum[hi] - c->cum[lo];
  double f = seg > 0 ? (s - c->cum[lo]) / seg : 0;
  for (int d = 0; d < 3; ++d) out[d] = c->p[3 * lo + d] + f * (c->p[3 * hi + d] - c->p[3 * lo + d]);
}

/* Arc length of the point of the curve closest to q. */
static double curve_param_of_point(const FitCurve* c, const double q[3]) {
  double best = INFINITY, best_s = 0;
  for (size_t i = 0; i + 1 < c->n; ++i) {
    const double *a = c->p + 3 * i, *b = c->p + 3 * (i + 1);
    double pt[3];
    const double f = closest_on_segment(a, b, q, pt);
    double d = dist3(pt, q);
    if (d < best) {
      best = d;
      best_s = c->cum[i] + f * (c->cum[i + 1] - c->cum[i]);
    }
  }
  return best_s;
}

/* ------------------------------------------------------------ drawn curves
 *
 * Target curves as users draw them (a few clicks joined by geodesics along the surface's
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

typedef struct DrawnCurve {
  FitCurve raw;    /* the polyline as given (duplicates dropped; loops closed) */
  FitCurve sm;     /* smoothed copy, on which arc-length correspondence runs (a copy of raw
                    * when raw does not zig-zag) */
  double* sm_raw;  /* arc length on raw of each point of sm (before smoothing) */
  int drawn;       /* raw zig-zags (is_zigzag): sm smoothed, partners by drawn_eval */
} DrawnCurve;

/* A polyline zig-zags when more than kZigzagShare of its inner points (spikes removed)
 * turn by more than kZigzagTurn: the widget's geodesic paths on the GUI test's case turn
 * that much at 60-80% of their points, the case's own curves (sampled from the smooth
 * curves, 17-36 points) at 0-8%. Only zig-zag polylines get the smoothed correspondence;
 * the others keep their nodes exactly on the polyline by arc length. */
static const double kZigzagTurn = 30.0, kZigzagShare = 0.25;

static void drawn_free(DrawnCurve* d) {
  curve_free(&d->raw);
  curve_free(&d->sm);
  free(d->sm_raw);
  d->sm_raw = NULL;
}

/* Builds sm and sm_raw from raw. Returns 0 when out of memory. */
static int drawn_smooth(DrawnCurve* d) {
  const FitCurve* r = &d->raw;
  const size_t n = r->n;
  curve_free(&d->sm);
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
  for (size_t i = 1; i < m; ++i) total += dist3(r->p + 3 * keep[i - 1], r->p + 3 * keep[i]);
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
      double l = dist3(r->p + 3 * keep[seg], r->p + 3 * keep[seg + 1]);
      if (seg + 2 >= m || sj <= seg_start + l) break;
      seg_start += l, ++seg;
    }
    const double *a = r->p + 3 * keep[seg], *b = r->p + 3 * keep[seg + 1];
    double l = dist3(a, b), f = l > 0 ? (sj - seg_start) / l : 0;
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
  curve_measure(&d->sm);
  return 1;
}

/* The drawn curve from n points (loops: closed). Returns 0 when out of memory; a curve with
 * fewer than 2 distinct points leaves sm empty (n < 2). */
static int drawn_make(DrawnCurve* d, size_t n, const double* xyz, int closed) {
  memset(d, 0, sizeof *d);
  if (!curve_from_points(&d->raw, n, xyz, closed)) return 0;
  if (d->raw.n < 2) return 1;
  return drawn_smooth(d) != 0;
}

static int drawn_reverse(DrawnCurve* d) {
  curve_reverse(&d->raw);
  return drawn_smooth(d) != 0;
}

/* The point of raw where it crosses the plane through q normal to t, nearest to q, among
 * raw's segments that overlap raw arc lengths [lo, hi] (wrapped for loops); the point of
 * those segments nearest to q when none crosses. */
static void raw_crossing_in(const FitCurve* c, const double q[3], const double t[3], double lo, double hi,
                            double out[3]) {
  double best = INFINITY, best_near = INFINITY, near[3] = {q[0], q[1], q[2]};
  for (size_t i = 0; i + 1 < c->n; ++i) {
    double s0 = c->cum[i], s1 = c->cum[i + 1];
    int in = s1 >= lo && s0 <= hi;
    if (c->closed) in = in || (s1 >= lo - c->length && s0 <= hi - c->length) || (s1 >= lo + c->length && s0 <= hi + c->length);
    if (!in) continue;
    const double *a = c->p + 3 * i, *b = c->p + 3 * (i + 1);
    double pt[3];
    closest_on_segment(a, b, q, pt);
    double dd = dist3(pt, q);
    if (dd < best_near) best_near = dd, memcpy(near, pt, sizeof pt);
    double da = (a[0] - q[0]) * t[0] + (a[1] - q[1]) * t[1] + (a[2] - q[2]) * t[2];
    double db = (b[0] - q[0]) * t[0] + (b[1] - q[1]) * t[1] + (b[2] - q[2]) * t[2];
    if (da * db > 0 || da == db) continue;
    double g = da / (da - db), x[3] = {a[0] + g * (b[0] - a[0]), a[1] + g * (b[1] - a[1]), a[2] + g * (b[2] - a[2])};
    double dx = dist3(x, q);
    if (dx < best) best = dx, memcpy(out, x, sizeof x);
  }
  if (!(best < INFINITY)) memcpy(out, near, sizeof near);
}

/* Boundary partner at arc length s of the smoothed copy: the point q there moved towards
 * the drawn polyline's crossing of q's normal plane until kDrawnTolerance from it. */
static void drawn_eval(const DrawnCurve* d, double s, double out[3]) {
  const FitCurve* c = &d->sm;
  double q[3], qa[3], qb[3], t[3];
  curve_eval(c, s, q);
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
  curve_eval(c, c->closed || s - delta > 0 ? s - delta : 0, qa);
  curve_eval(c, c->closed || s + delta < c->length ? s + delta : c->length, qb);
  for (int e = 0; e < 3; ++e) t[e] = qb[e] - qa[e];
  double tl = sqrt(t[0] * t[0] + t[1] * t[1] + t[2] * t[2]);
  for (int e = 0; e < 3; ++e) t[e] = tl > 0 ? t[e] / tl : 0;
  size_t lo = segment_at(c, s), hi = lo + 1 < c->n ? lo + 1 : lo;
  double seg = c->cum[hi] - c->cum[lo], f = seg > 0 ? (s - c->cum[lo]) / seg : 0;
  double r = d->sm_raw[lo] + f * (d->sm_raw[hi] - d->sm_raw[lo]);
  double near[3];
  raw_crossing_in(&d->raw, q, t, r - kDrawnWindow, r + kDrawnWindow, near);
  double gap = dist3(q, near), toward = gap > kDrawnTolerance ? kDrawnTolerance / gap : 1.0;
  for (int e = 0; e < 3; ++e) out[e] = near[e] + toward * (q[e] - near[e]);
}

/* A frame about the valve axis: e1, e2 orthonormal, perpendicular to axis. */
typedef struct AxisFrame {
  double centre[3], axis[3], e1[3], e2[3];
} AxisFrame;

static void frame_make(AxisFrame* f, const double centre[3], const double axis[3]) {
  memcpy(f->centre, centre, sizeof f->centre);
  memcpy(f->axis, axis, sizeof f->axis);
  double helper[3] = {1, 0, 0};
  if (fabs(axis[0]) > 0.8) helper[0] = 0, helper[1] = 1;
  double dot = helper[0] * axis[0] + helper[1] * axis[1] + helper[2] * axis[2];
  for (int d = 0; d < 3; ++d) f->e1[d] = helper[d] - dot * axis[d];
  double l = sqrt(f->e1[0] * f->e1[0] + f->e1[1] * f->e1[1] + f->e1[2] * f->e1[2]);
  for (int d = 0; d < 3; ++d) f->e1[d] /= l;
  f->e2[0] = axis[1] * f->e1[2] - axis[2] * f->e1[1];
  f->e2[1] = axis[2] * f->e1[0] - axis[0] * f->e1[2];
  f->e2[2] = axis[0] * f->e1[1] - axis[1] * f->e1[0];
}

static double frame_azimuth(const AxisFrame* f, const double p[3]) {
  double v[3] = {p[0] - f->centre[0], p[1] - f->centre[1], p[2] - f->centre[2]};
  return atan2(v[0] * f->e2[0] + v[1] * f->e2[1] + v[2] * f->e2[2], v[0] * f->e1[0] + v[1] * f->e1[1] + v[2] * f->e1[2]);
}

static double wrap_pi(double a) {
  while (a > AVM_PI) a -= 2 * AVM_PI;
  while (a <= -AVM_PI) a += 2 * AVM_PI;
  return a;
}

/* Arc length on a loop where its azimuth equals that of q (the crossing nearest to q). */
static double curve_param_of_azimuth(const FitCurve* c, const AxisFrame* f, const double q[3]) {
  double target = frame_azimuth(f, q), best = INFINITY, best_s = curve_param_of_point(c, q);
  for (size_t i = 0; i + 1 < c->n; ++i) {
    double a0 = frame_azimuth(f, c->p + 3 * i), d = wrap_pi(frame_azimuth(f, c->p + 3 * (i + 1)) - a0);
    double t = wrap_pi(target - a0);
    if (d == 0 || t / d < 0 || t / d > 1) continue;
    double s = c->cum[i] + (t / d) * (c->cum[i + 1] - c->cum[i]), pt[3];
    curve_eval(c, s, pt);
    double dq = dist3(pt, q);
    if (dq < best) best = dq, best_s = s;
  }
  return best_s;
}

static void centroid(const FitCurve* c, double out[3]) {
  out[0] = out[1] = out[2] = 0;
  size_t n = c->closed ? c->n - 1 : c->n;
  /* Arc-length weighted, so uneven point density does not bias it. */
  double total = 0;
  for (size_t i = 0; i + 1 < c->n; ++i) {
    double w = c->cum[i + 1] - c->cum[i];
    for (int d = 0; d < 3; ++d) out[d] += w * 0.5 * (c->p[3 * i + d] + c->p[3 * (i + 1) + d]);
    total += w;
  }
  if (total > 0)
    for (int d = 0; d < 3; ++d) out[d] /= total;
  else if (n > 0)
    memcpy(out, c->p, 3 * sizeof(double));
}

/* ------------------------------------------------------------------ anchors */

static const char* const kCommissure[3] = {"C01", "C12", "C20"}; /* commissure c: leaflets c, c+1 */

AvmStatus avm_fit_target_anchors(AvmContext* ctx, const AvmFitTargets* t, AvmFitAnchors* a) {
  memset(a, 0, sizeof *a);
  FitCurve in, out_rim;
  const AvmPolyline* pin = t->curves[AVM_FIT_CURVE_WALL_INFLOW];
  const AvmPolyline* pout = t->curves[AVM_FIT_CURVE_WALL_OUTFLOW];
  if (!curve_from_points(&in, pin->n_points, pin->points, 1) ||
      !curve_from_points(&out_rim, pout->n_points, pout->points, 1)) {
    curve_free(&in);
    return avm_fail(ctx, AVM_ERR_NO_MEMORY, "fit: out of memory");
  }
  double cin[3], cout[3];
  centroid(&in, cin);
  centroid(&out_rim, cout);
  curve_free(&in);
  curve_free(&out_rim);
  double ax[3] = {cout[0] - cin[0], cout[1] - cin[1], cout[2] - cin[2]};
  double l = sqrt(ax[0] * ax[0] + ax[1] * ax[1] + ax[2] * ax[2]);
  if (!(l > 1.0))
    return avm_fail(ctx, AVM_ERR_FORMAT,
                    "fit: %s: inflow and outflow rims are %.3g mm apart; cannot find the valve axis", t->source, l);
  for (int d = 0; d < 3; ++d) a->axis[d] = ax[d] / l, a->centre[d] = cin[d];

  /* Given landmarks first. */
  for (int i = 0; i < AVM_VALVE_LANDMARK_COUNT; ++i)
    if (t->landmarks && avm_landmarks_find(t->landmarks, avm_valve_landmark_label(i), a->point[i])) a->given[i] = 1;

  /* Commissure c = nearest pair of endpoints of attachment curves c and c+1. */
  for (int c = 0; c < 3; ++c) {
    if (a->given[3 + c]) continue;
    const AvmPolyline *p = t->curves[AVM_FIT_CURVE_ATTACHMENT0 + c], *q = t->curves[AVM_FIT_CURVE_ATTACHMENT0 + (c + 1) % 3];
    const double* pe[2] = {p->points, p->points + 3 * (p->n_points - 1)};
    const double* qe[2] = {q->points, q->points + 3 * (q->n_points - 1)};
    double best = INFINITY;
    for (int i = 0; i < 2; ++i)
      for (int j = 0; j < 2; ++j) {
        double d = dist3(pe[i], qe[j]);
        if (d < best) {
          best = d;
          for (int k = 0; k < 3; ++k) a->point[3 + c][k] = 0.5 * (pe[i][k] + qe[j][k]);
        }
      }
  }
  /* Hinge k = lowest point of attachment curve k along the axis. */
  for (int k = 0; k < 3; ++k) {
    if (a->given[k]) continue;
    FitCurve att;
    const AvmPolyline* p = t->curves[AVM_FIT_CURVE_ATTACHMENT0 + k];
    if (!curve_from_points(&att, p->n_points, p->points, 0)) return avm_fail(ctx, AVM_ERR_NO_MEMORY, "fit: out of memory");
    double low = INFINITY;
    for (int i = 0; i <= 1000; ++i) {
      double pt[3];
      curve_eval(&att, att.length * i / 1000.0, pt);
      double h = (pt[0] - cin[0]) * a->axis[0] + (pt[1] - cin[1]) * a->axis[1] + (pt[2] - cin[2]) * a->axis[2];
      if (h < low) low = h, memcpy(a->point[k], pt, sizeof pt);
    }
    curve_free(&att);
  }
  return AVM_OK;
}

/* ------------------------------------------------------- correspondences */

/* Piecewise-linear map u -> s through anchor pairs (U[i], S[i]), i < count, U increasing. */
static double map_anchored(double u, const double* U, const double* S, int count) {
  int i = 0;
  while (i + 2 < count && u > U[i + 1]) ++i;
  double du = U[i + 1] - U[i];
  return S[i] + (du > 0 ? (u - U[i]) / du : 0) * (S[i + 1] - S[i]);
}

static AvmStatus find_set(AvmContext* ctx, const AvmQuadMesh* templ, const char* name, size_t* count, const int32_t** ids) {
  *ids = avm_quadmesh_find_node_set(templ, name, count);
  if (!*ids || *count < 2) return avm_fail(ctx, AVM_ERR_FORMAT, "fit: template has no node set '%s'", name);
  return AVM_OK;
}

static AvmStatus template_landmark(AvmContext* ctx, const AvmQuadMesh* templ, const char* name, int32_t* node) {
  *node = avm_quadmesh_find_landmark(templ, name);
  if (*node < 0 || (size_t)*node >= templ->n_points)
    return avm_fail(ctx, AVM_ERR_FORMAT, "fit: template has no landmark '%s'", name);
  return AVM_OK;
}

/* An open node set from commissure cs to commissure ce (and through hinge h when h >= 0):
 * template polyline = [C_s, nodes..., C_e]; the target curve oriented from C_s to C_e. */
static AvmStatus map_open_set(AvmFitState* s, const AvmQuadMesh* templ, const char* set_name, const AvmPolyline* target,
                              const AvmFitAnchors* a, int cs, int ce, int hinge) {
  size_t n;
  const int32_t* ids;
  AvmStatus st = find_set(s->ctx, templ, set_name, &n, &ids);
  int32_t ncs, nce, nh = -1;
  if (st == AVM_OK) st = template_landmark(s->ctx, templ, kCommissure[cs], &ncs);
  if (st == AVM_OK) st = template_landmark(s->ctx, templ, kCommissure[ce], &nce);
  if (st == AVM_OK && hinge >= 0) {
    char h[4] = {'H', (char)('0' + hinge), 0, 0};
    st = template_landmark(s->ctx, templ, h, &nh);
  }
  if (st != AVM_OK) return st;
  const double* x0 = s->x0;
  double* tp = (double*)malloc(3 * (n + 2) * sizeof(double));
  FitCurve tc = {0};
  DrawnCurve gc = {{0}, {0}, NULL, 0};
  if (!tp) return avm_fail(s->ctx, AVM_ERR_NO_MEMORY, "fit: out of memory");
  memcpy(tp, x0 + 3 * ncs, 3 * sizeof(double));
  for (size_t i = 0; i < n; ++i) memcpy(tp + 3 * (i + 1), x0 + 3 * ids[i], 3 * sizeof(double));
  memcpy(tp + 3 * (n + 1), x0 + 3 * nce, 3 * sizeof(double));
  /* Template parameters without dropping duplicates: node i is point i + 1. */
  double* u = (double*)malloc((n + 2) * sizeof(double));
  if (!u || !drawn_make(&gc, target->n_points, target->points, 0) || !curve_from_points(&tc, n + 2, tp, 0)) {
    free(tp), free(u), drawn_free(&gc), curve_free(&tc);
    return avm_fail(s->ctx, AVM_ERR_NO_MEMORY, "fit: out of memory");
  }
  u[0] = 0;
  for (size_t i = 1; i < n + 2; ++i) u[i] = u[i - 1] + dist3(tp + 3 * (i - 1), tp + 3 * i);
  /* Orientation: the target curve must run from commissure cs to commissure ce. */
  if (gc.sm.n < 2) {
    free(tp), free(u), drawn_free(&gc), curve_free(&tc);
    return avm_fail(s->ctx, AVM_ERR_FORMAT, "fit: curve %s is degenerate", target->name);
  }
  const double *g0 = gc.raw.p, *g1 = gc.raw.p + 3 * (gc.raw.n - 1);
  if (dist3(g0, a->point[3 + cs]) + dist3(g1, a->point[3 + ce]) > dist3(g0, a->point[3 + ce]) + dist3(g1, a->point[3 + cs]) &&
      !drawn_reverse(&gc)) {
    free(tp), free(u), drawn_free(&gc), curve_free(&tc);
    return avm_fail(s->ctx, AVM_ERR_NO_MEMORY, "fit: out of memory");
  }
  double U[3], S[3];
  int count = 2;
  U[0] = 0, S[0] = 0;
  if (hinge >= 0) {
    U[1] = curve_param_of_point(&tc, x0 + 3 * nh);
    S[1] = curve_param_of_point(&gc.sm, a->point[hinge]);
    count = 3;
  }
  U[count - 1] = u[n + 1], S[count - 1] = gc.sm.length;
  if (hinge >= 0 && !(S[1] > 0.05 * gc.sm.length && S[1] < 0.95 * gc.sm.length)) {
    st = avm_fail(s->ctx, AVM_ERR_FORMAT,
                  "fit: hinge H%d lies at %.0f%% of curve %s; expected it between the commissures", hinge, 100.0 * S[1] / gc.sm.length, target->name);
  }
  for (size_t i = 0; st == AVM_OK && i < n; ++i) {
    double sp = map_anchored(u[i + 1], U, S, count);
    drawn_eval(&gc, sp, s->y + 3 * ids[i]);
    s->role[ids[i]] = AVM_NODE_POLYLINE;
  }
  free(tp), free(u), drawn_free(&gc), curve_free(&tc);
  return st;
}

/* A rim (closed) anchored at the azimuths of C20, C01, C12 (template columns 0, m, 2m). */
static AvmStatus map_rim(AvmFitState* s, const AvmQuadMesh* templ, const char* set_name, const AvmPolyline* target,
                         const AvmFitAnchors* a, const double tframe_centre[3], const double taxis[3]) {
  size_t n;
  const int32_t* ids;
  AvmStatus st = find_set(s->ctx, templ, set_name, &n, &ids);
  int32_t nc[3];
  for (int c = 0; c < 3 && st == AVM_OK; ++c) st = template_landmark(s->ctx, templ, kCommissure[c], &nc[c]);
  if (st != AVM_OK) return st;
  double* tp = (double*)malloc(3 * n * sizeof(double));
  FitCurve tc = {0};
  DrawnCurve gd = {{0}, {0}, NULL, 0};
  if (!tp) return avm_fail(s->ctx, AVM_ERR_NO_MEMORY, "fit: out of memory");
  for (size_t i = 0; i < n; ++i) memcpy(tp + 3 * i, s->x0 + 3 * ids[i], 3 * sizeof(double));
  if (!curve_from_points(&tc, n, tp, 1) || !drawn_make(&gd, target->n_points, target->points, 1)) {
    free(tp), curve_free(&tc), drawn_free(&gd);
    return avm_fail(s->ctx, AVM_ERR_NO_MEMORY, "fit: out of memory");
  }
  if (gd.sm.n < 2) {
    free(tp), curve_free(&tc), drawn_free(&gd);
    return avm_fail(s->ctx, AVM_ERR_FORMAT, "fit: curve %s is degenerate", target->name);
  }
  const FitCurve* gcp = &gd.sm;
  AxisFrame tf, gf;
  frame_make(&tf, tframe_centre, taxis);
  frame_make(&gf, a->centre, a->axis);
  /* Anchor order C20 (column 0), C01, C12 as template columns run. */
  static const int order[3] = {2, 0, 1};
  double U[4], S[4];
  for (int r = 0; r < 2; ++r) {
    for (int i = 0; i < 3; ++i) {
      U[i] = curve_param_of_azimuth(&tc, &tf, s->x0 + 3 * nc[order[i]]);
      S[i] = curve_param_of_azimuth(gcp, &gf, a->point[3 + order[i]]);
    }
    double d1 = fmod(S[1] - S[0] + 2 * gcp->length, gcp->length), d2 = fmod(S[2] - S[0] + 2 * gcp->length, gcp->length);
    if (d1 < d2) break;
    if (!drawn_reverse(&gd)) { /* drawn the other way round */
      free(tp), curve_free(&tc), drawn_free(&gd);
      return avm_fail(s->ctx, AVM_ERR_NO_MEMORY, "fit: out of memory");
    }
  }
  for (int i = 1; i < 3; ++i) {
    U[i] = U[0] + fmod(U[i] - U[0] + 2 * tc.length, tc.length);
    S[i] = S[0] + fmod(S[i] - S[0] + 2 * gcp->length, gcp->length);
  }
  U[3] = U[0] + tc.length, S[3] = S[0] + gcp->length;
  if (!(U[0] < U[1] && U[1] < U[2] && S[0] < S[1] && S[1] < S[2]))
    st = avm_fail(s->ctx, AVM_ERR_FORMAT, "fit: curve %s: commissures do not follow each other around the rim",
                  target->name);
  for (size_t i = 0; st == AVM_OK && i < n; ++i) {
    double ui = U[0] + fmod(tc.cum[i] - U[0] + 2 * tc.length, tc.length);
    drawn_eval(&gd, map_anchored(ui, U, S, 4), s->y + 3 * ids[i]);
    s->role[ids[i]] = AVM_NODE_POLYLINE;
  }
  free(tp), curve_free(&tc), drawn_free(&gd);
  return st;
}

AvmStatus avm_fit_boundary_partners(AvmFitState* s, const AvmQuadMesh* templ, const AvmFitTargets* t,
                                    const AvmFitAnchors* a) {
  char name[64];
  AvmStatus st = AVM_OK;
  for (int k = 0; k < 3 && st == AVM_OK; ++k) {
    int cs = (k + 2) % 3, ce = k; /* leaflet k runs from commissure k-1,k to commissure k,k+1 */
    snprintf(name, sizeof name, "leaflet%d_attachment", k);
    st = map_open_set(s, templ, name, t->curves[AVM_FIT_CURVE_ATTACHMENT0 + k], a, cs, ce, k);
    if (st == AVM_OK) {
      snprintf(name, sizeof name, "wall_attachment%d", k);
      st = map_open_set(s, templ, name, t->curves[AVM_FIT_CURVE_ATTACHMENT0 + k], a, cs, ce, k);
    }
    if (st == AVM_OK) {
      snprintf(name, sizeof name, "leaflet%d_free_edge", k);
      st = map_open_set(s, templ, name, t->curves[AVM_FIT_CURVE_FREE_EDGE0 + k], a, cs, ce, -1);
    }
  }
  if (st != AVM_OK) return st;
  /* Template axis from its own rims. */
  size_t nin, nout;
  const int32_t *in, *out;
  if ((st = find_set(s->ctx, templ, "wall_inflow", &nin, &in)) != AVM_OK) return st;
  if ((st = find_set(s->ctx, templ, "wall_outflow", &nout, &out)) != AVM_OK) return st;
  double cin[3] = {0, 0, 0}, cout[3] = {0, 0, 0}, ax[3];
  for (size_t i = 0; i < nin; ++i)
    for (int d = 0; d < 3; ++d) cin[d] += s->x0[3 * in[i] + d] / (double)nin;
  for (size_t i = 0; i < nout; ++i)
    for (int d = 0; d < 3; ++d) cout[d] += s->x0[3 * out[i] + d] / (double)nout;
  for (int d = 0; d < 3; ++d) ax[d] = cout[d] - cin[d];
  double l = sqrt(ax[0] * ax[0] + ax[1] * ax[1] + ax[2] * ax[2]);
  if (!(l > 0)) return avm_fail(s->ctx, AVM_ERR_FORMAT, "fit: template rims coincide");
  for (int d = 0; d < 3; ++d) ax[d] /= l;
  st = map_rim(s, templ, "wall_inflow", t->curves[AVM_FIT_CURVE_WALL_INFLOW], a, cin, ax);
  if (st == AVM_OK) st = map_rim(s, templ, "wall_outflow", t->curves[AVM_FIT_CURVE_WALL_OUTFLOW], a, cin, ax);
  return st;
}

void avm_fit_place_sides(AvmFitState* s, const AvmQuadMesh* templ, const double* xa) {
  char name[64];
  for (int k = 0; k < 3; ++k)
    for (int side = 0; side < 2; ++side) {
      snprintf(name, sizeof name, side ? "leaflet%d_side_end" : "leaflet%d_side_start", k);
      size_t n;
      const int32_t* ids = avm_quadmesh_find_node_set(templ, name, &n);
      if (!ids || n < 3) continue;
      int32_t a = ids[0], b = ids[n - 1];
      double total = 0, run = 0;
      for (size_t i = 1; i < n; ++i) total += dist3(s->x0 + 3 * ids[i - 1], s->x0 + 3 * ids[i]);
      for (size_t i = 1; i + 1 < n; ++i) {
        run += dist3(s->x0 + 3 * ids[i - 1], s->x0 + 3 * ids[i]);
        double f = total > 0 ? run / total : 0, p[3];
        int32_t id = ids[i];
        for (int d = 0; d < 3; ++d) {
          double da = s->y[3 * a + d] - xa[3 * a + d], db = s->y[3 * b + d] - xa[3 * b + d];
          p[d] = xa[3 * id + d] + (1 - f) * da + f * db;
        }
        if (s->bvh[AVM_COMPONENT_LEAFLET0 + k])
          avm_bvh_closest(s->bvh[AVM_COMPONENT_LEAFLET0 + k], p, s->y + 3 * id, NULL);
        else
          memcpy(s->y + 3 * id, p, sizeof p);
        memcpy(s->x + 3 * id, s->y + 3 * id, 3 * sizeof(double));
        s->role[id] = AVM_NODE_SIDE;
      }
    }
}

double avm_fit_curve_surface_distance(const AvmPolyline* curve, const AvmBvh* bvh) {
  FitCurve c;
  if (!curve_from_points(&c, curve->n_points, curve->points, curve->closed) || c.n < 2) {
    curve_free(&c);
    return INFINITY;
  }
  double sum = 0;
  const int samples = 200;
  for (int i = 0; i < samples; ++i) {
    double p[3];
    curve_eval(&c, c.length * (i + 0.5) / samples, p);
    sum += avm_bvh_closest(bvh, p, NULL, NULL);
  }
  curve_free(&c);
  return sum / samples;
}
