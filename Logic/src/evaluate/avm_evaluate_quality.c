/* Verdict quality report per region (through avm_quad_quality, i.e. vtkMeshQuality). */
#include <math.h>
#include <stdlib.h>

#include "avm_evaluate_internal.h"

/* Acceptable ranges from the Verdict manual (Stimpson et al., "The Verdict Geometric Quality
 * Library", SAND2007-1751), quadrilateral metrics:
 *   aspect ratio     1 .. 1.3      (unit square 1; a 2:1 rectangle 1.5)
 *   skew             0 .. 0.5      (square 0)
 *   warpage          0.3 .. 1      VTK 9 reports min(n0.n2, n1.n3)^3 of the unit corner normals,
 *                                  1 for a planar quad (see VTK issue 19644); the manual's range
 *                                  0 .. 0.7 is for the deviation 1 - that value.
 *   scaled Jacobian  0.3 .. 1      (square 1; <= 0 is an inverted corner)
 *   minimum angle    45 .. 90 deg
 *   maximum angle    90 .. 135 deg
 *   taper            0 .. 0.7
 *   stretch          0.25 .. 1 */
int avm_quad_metric_acceptable_range(AvmQuadMetric metric, double* lo, double* hi) {
  static const double range[AVM_QUAD_METRIC_COUNT][2] = {{1.0, 1.3}, {0.0, 0.5},  {0.3, 1.0},  {0.3, 1.0},
                                                         {45.0, 90.0}, {90.0, 135.0}, {0.0, 0.7}, {0.25, 1.0}};
  if (metric < 0 || metric >= AVM_QUAD_METRIC_COUNT) return 0;
  if (lo) *lo = range[metric][0];
  if (hi) *hi = range[metric][1];
  return 1;
}

AvmStatus avm_eval_quality_compute(AvmContext* ctx, const AvmQuadMesh* mesh, double** values) {
  size_t n = avm_quadmesh_quad_count(mesh);
  *values = (double*)malloc((size_t)AVM_QUAD_METRIC_COUNT * (n ? n : 1) * sizeof(double));
  if (!*values) return avm_fail(ctx, AVM_ERR_NO_MEMORY, "evaluate: out of memory for the quality of %zu quads", n);
  for (int m = 0; m < AVM_QUAD_METRIC_COUNT && n; ++m) {
    AvmStatus st = avm_quad_quality(ctx, mesh, (AvmQuadMetric)m, *values + (size_t)m * n);
    if (st != AVM_OK) {
      free(*values);
      *values = NULL;
      return st;
    }
  }
  return AVM_OK;
}

AvmStatus avm_eval_region_quality(AvmContext* ctx, const double* values, size_t quad_count,
                                  const AvmEvalRegionSel* sel, AvmRegionEval* r) {
  double* sample = (double*)malloc((sel->n_cells ? sel->n_cells : 1) * sizeof(double));
  if (!sample) return avm_fail(ctx, AVM_ERR_NO_MEMORY, "evaluate: out of memory");
  r->inverted_cells = 0;
  for (int m = 0; m < AVM_QUAD_METRIC_COUNT; ++m) {
    AvmMetricSummary* q = &r->quality[m];
    const double* v = values + (size_t)m * quad_count;
    size_t n = 0, inside = 0;
    avm_quad_metric_acceptable_range((AvmQuadMetric)m, &q->acceptable_lo, &q->acceptable_hi);
    for (size_t i = 0; i < sel->n_cells; ++i) {
      double x = v[sel->cells[i]];
      if (m == AVM_QUAD_SCALED_JACOBIAN && !(x > 0.0)) ++r->inverted_cells; /* NaN counts as inverted */
      if (!isfinite(x)) continue;
      sample[n++] = x;
      if (x >= q->acceptable_lo && x <= q->acceptable_hi) ++inside;
    }
    q->stats = avm_stats(sample, n);
    q->fraction_acceptable = sel->n_cells ? (double)inside / (double)sel->n_cells : NAN;
  }
  free(sample);
  r->has_quality = sel->n_cells > 0;
  return AVM_OK;
}
