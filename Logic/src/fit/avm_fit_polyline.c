/* The fit's working copy of a polyline (avm_fit_internal.h): points, cumulative arc length,
 * evaluation by arc length, the closest point's arc length, the centroid; and the mean
 * distance of a target curve to its surface. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "avm/avm_template.h"
#include "avm_fit_internal.h"
#include "avm_closest_point.h"
#include "avm_internal.h"

#include "avm_vec3.h"

void avm_fit_curve_free(AvmFitCurve* c) {
  free(c->p);
  free(c->cum);
  memset(c, 0, sizeof *c);
}

void avm_fit_curve_measure(AvmFitCurve* c) {
  c->cum[0] = 0;
  for (size_t i = 1; i < c->n; ++i) c->cum[i] = c->cum[i - 1] + avm_dist3(c->p + 3 * (i - 1), c->p + 3 * i);
  c->length = c->cum[c->n - 1];
}

/* Copy n points (dropping consecutive duplicates); closed appends the first point. */
int avm_fit_curve_from_points(AvmFitCurve* c, size_t n, const double* xyz, int closed) {
  memset(c, 0, sizeof *c);
  c->p = (double*)malloc(3 * (n + 1) * sizeof(double));
  c->cum = (double*)malloc((n + 1) * sizeof(double));
  if (!c->p || !c->cum) {
    avm_fit_curve_free(c);
    return 0;
  }
  size_t m = 0;
  for (size_t i = 0; i < n; ++i) {
    if (m > 0 && avm_dist3(c->p + 3 * (m - 1), xyz + 3 * i) < 1e-9) continue;
    memcpy(c->p + 3 * m++, xyz + 3 * i, 3 * sizeof(double));
  }
  if (closed && m > 1 && avm_dist3(c->p, c->p + 3 * (m - 1)) < 1e-9) --m; /* already closed by hand */
  if (closed && m > 0) {
    memcpy(c->p + 3 * m, c->p, 3 * sizeof(double));
    ++m;
  }
  c->n = m;
  c->closed = closed;
  if (m >= 2) avm_fit_curve_measure(c);
  return 1;
}

void avm_fit_curve_reverse(AvmFitCurve* c) {
  for (size_t i = 0, j = c->n - 1; i < j; ++i, --j)
    for (int d = 0; d < 3; ++d) {
      double t = c->p[3 * i + d];
      c->p[3 * i + d] = c->p[3 * j + d];
      c->p[3 * j + d] = t;
    }
  avm_fit_curve_measure(c);
}

/* Index lo of the polyline segment [lo, lo + 1] holding arc length s (0 <= s <= length). */
size_t avm_fit_curve_segment_at(const AvmFitCurve* c, double s) {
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
void avm_fit_curve_eval(const AvmFitCurve* c, double s, double out[3]) {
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
  size_t lo = avm_fit_curve_segment_at(c, s), hi = lo + 1 < c->n ? lo + 1 : lo;
  double seg = c->cum[hi] - c->cum[lo];
  double f = seg > 0 ? (s - c->cum[lo]) / seg : 0;
  for (int d = 0; d < 3; ++d) out[d] = c->p[3 * lo + d] + f * (c->p[3 * hi + d] - c->p[3 * lo + d]);
}

/* Arc length of the point of the curve closest to q. */
double avm_fit_curve_param_of_point(const AvmFitCurve* c, const double q[3]) {
  double best = INFINITY, best_s = 0;
  for (size_t i = 0; i + 1 < c->n; ++i) {
    const double *a = c->p + 3 * i, *b = c->p + 3 * (i + 1);
    double pt[3];
    const double f = avm_closest_point_on_segment(q, a, b, pt);
    double d = avm_dist3(pt, q);
    if (d < best) {
      best = d;
      best_s = c->cum[i] + f * (c->cum[i + 1] - c->cum[i]);
    }
  }
  return best_s;
}

void avm_fit_curve_centroid(const AvmFitCurve* c, double out[3]) {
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

double avm_fit_curve_surface_distance(const AvmPolyline* curve, const AvmBvh* bvh) {
  AvmFitCurve c;
  if (!avm_fit_curve_from_points(&c, curve->n_points, curve->points, curve->closed) || c.n < 2) {
    avm_fit_curve_free(&c);
    return INFINITY;
  }
  double sum = 0;
  const int samples = 200;
  for (int i = 0; i < samples; ++i) {
    double p[3];
    avm_fit_curve_eval(&c, c.length * (i + 0.5) / samples, p);
    sum += avm_bvh_closest(bvh, p, NULL, NULL);
  }
  avm_fit_curve_free(&c);
  return sum / samples;
}
