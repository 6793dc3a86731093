/* Test and benchmark helper (header-only): distance from a point to a polyline, for checking
 * that fitted boundary nodes sit on their curves (test_fit, test_fit_handdrawn, bench_fit). */
#ifndef AVM_TEST_POLYLINE_DISTANCE_H
#define AVM_TEST_POLYLINE_DISTANCE_H

#include <math.h>

#include "avm_internal.h" /* struct AvmPolyline */

static inline double point_segment_distance(const double* q, const double* a, const double* b) {
  double ab[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, aq[3] = {q[0] - a[0], q[1] - a[1], q[2] - a[2]};
  double l2 = ab[0] * ab[0] + ab[1] * ab[1] + ab[2] * ab[2];
  double f = l2 > 0 ? (ab[0] * aq[0] + ab[1] * aq[1] + ab[2] * aq[2]) / l2 : 0;
  f = f < 0 ? 0 : f > 1 ? 1 : f;
  double d[3] = {a[0] + f * ab[0] - q[0], a[1] + f * ab[1] - q[1], a[2] + f * ab[2] - q[2]};
  return sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
}

/* Distance from q to the polyline's segments (and the closing segment of a closed one). */
static inline double polyline_distance(const AvmPolyline* c, const double* q) {
  double best = INFINITY;
  size_t n = c->n_points;
  for (size_t i = 0; i + 1 < n + (c->closed ? 1 : 0); ++i) {
    double d = point_segment_distance(q, c->points + 3 * i, c->points + 3 * ((i + 1) % n));
    if (d < best) best = d;
  }
  return best;
}

#endif
