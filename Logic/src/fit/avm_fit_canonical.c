/* The target curves in a canonical order (avm_fit_internal.h), so that the fit does not depend on
 * the direction a curve was drawn in or on where a loop starts. Every stage works on these copies:
 * a curve given the other way round, or a loop given from another point, is the same point
 * sequence bit for bit, and so gives the same fit bit for bit. (Rounding alone was enough before:
 * a rim loop drawn backwards starts at its old last point, its arc lengths summed from there
 * differed by 1e-14 mm, stages 3-4 stop on tolerances and left 2e-5 mm, and stage 6's accept-or-
 * refuse decisions turned that into 0.04-0.12 mm.) The order is a function of the points alone: a
 * loop starts at its lexicographically smallest point (x, then y, then z) and runs towards the
 * smaller of that point's two neighbours; an open curve starts at the smaller of its two ends.
 * The fit orients the curves against the template itself afterwards (avm_fit_curves.c). */
#include <stdlib.h>
#include <string.h>

#include "avm_fit_internal.h"
#include "avm_internal.h"

static int lex_less(const double* a, const double* b) {
  for (int d = 0; d < 3; ++d)
    if (a[d] != b[d]) return a[d] < b[d];
  return 0;
}

static int same_point(const double* a, const double* b) { return a[0] == b[0] && a[1] == b[1] && a[2] == b[2]; }

/* The canonical copy of pl, or pl itself when it has too few distinct points to need one (the
 * target checks refuse it with their own message); NULL when out of memory. */
static AvmPolyline* canonical_copy(AvmContext* ctx, AvmPolyline* pl) {
  const size_t n = avm_polyline_point_count(pl);
  const double* p = avm_polyline_points(pl);
  const int closed = avm_polyline_is_closed(pl);
  double* q = (double*)malloc(3 * (n + 1) * sizeof(double));
  if (!q) return NULL;
  size_t m = n;
  if (closed) {
    /* a loop's points without consecutive repeats, cyclically (a loop closed by hand repeats its
     * first point at the end): the same cyclic sequence however the loop was given */
    m = 0;
    for (size_t i = 0; i < n; ++i)
      if (m == 0 || !same_point(q + 3 * (m - 1), p + 3 * i)) memcpy(q + 3 * m++, p + 3 * i, 3 * sizeof(double));
    while (m > 1 && same_point(q, q + 3 * (m - 1))) --m;
    if (m < 3) {
      free(q);
      return pl;
    }
    size_t start = 0;
    for (size_t i = 1; i < m; ++i)
      if (lex_less(q + 3 * i, q + 3 * start)) start = i;
    const int backwards = lex_less(q + 3 * ((start + m - 1) % m), q + 3 * ((start + 1) % m));
    double* r = (double*)malloc(3 * m * sizeof(double));
    if (!r) {
      free(q);
      return NULL;
    }
    for (size_t k = 0; k < m; ++k) {
      const size_t i = backwards ? (start + m - k) % m : (start + k) % m;
      memcpy(r + 3 * k, q + 3 * i, 3 * sizeof(double));
    }
    free(q);
    q = r;
  } else {
    const int backwards = lex_less(p + 3 * (n - 1), p);
    for (size_t k = 0; k < n; ++k) memcpy(q + 3 * k, p + 3 * (backwards ? n - 1 - k : k), 3 * sizeof(double));
  }
  AvmPolyline* out = avm_polyline_create(ctx, avm_polyline_name(pl), m, q, closed);
  free(q);
  return out;
}

AvmStatus avm_fit_canonical_targets(AvmContext* ctx, const AvmFitTargets* in, AvmFitTargets* out) {
  memcpy(out, in, sizeof *out);
  for (int k = 0; k < AVM_FIT_CURVE_COUNT; ++k) {
    out->curves[k] = in->curves[k] ? canonical_copy(ctx, in->curves[k]) : NULL;
    if (in->curves[k] && !out->curves[k]) {
      avm_fit_canonical_free(out, in);
      return avm_fail(ctx, AVM_ERR_NO_MEMORY, "fit: out of memory for the target curves");
    }
  }
  return AVM_OK;
}

void avm_fit_canonical_free(AvmFitTargets* t, const AvmFitTargets* in) {
  for (int k = 0; k < AVM_FIT_CURVE_COUNT; ++k) {
    if (t->curves[k] != in->curves[k]) avm_polyline_destroy(t->curves[k]);
    t->curves[k] = NULL;
  }
}
