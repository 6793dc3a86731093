/* Element quality through VTK's vtkMeshQuality (the Verdict library), and summary statistics.
 *
 * Quad metrics (Verdict definitions; acceptable ranges from the Verdict manual):
 *   aspect ratio    Lmax * sum(Li) / (4 * area)                       1 .. 1.3
 *   skew            |X1^ . X2^| of the unit principal axes             0 .. 0.5
 *   warpage         VTK: min(n0.n2, n1.n3)^3 of corner normals; 1 = planar
 *   scaled Jacobian min over corners of the corner Jacobian / (adjacent edge lengths)  0.3 .. 1
 *   minimum angle   smallest interior corner angle, degrees           45 .. 90
 *   maximum angle   largest interior corner angle, degrees            90 .. 135
 *   taper           |P0 - P1 + P2 - P3| / min(|X1|, |X2|)               0 .. 0.7
 *   stretch         sqrt(2) * Lmin / (longer diagonal)                0.25 .. 1
 * (L: edge lengths, X1, X2: principal axes; C. J. Stimpson et al., "The Verdict Geometric
 * Quality Library", Sandia report SAND2007-1751, 2007.)
 */
#ifndef AVM_QUALITY_H
#define AVM_QUALITY_H

#include "avm_geometry.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef enum AvmQuadMetric {
  AVM_QUAD_ASPECT_RATIO = 0,
  AVM_QUAD_SKEW,
  AVM_QUAD_WARPAGE,
  AVM_QUAD_SCALED_JACOBIAN,
  AVM_QUAD_MIN_ANGLE,
  AVM_QUAD_MAX_ANGLE,
  AVM_QUAD_TAPER,
  AVM_QUAD_STRETCH,
  AVM_QUAD_METRIC_COUNT
} AvmQuadMetric;

/* Short name of a metric ("aspect_ratio", "scaled_jacobian", ...), NULL when out of range. */
AVM_API const char* avm_quad_metric_name(AvmQuadMetric metric);

/* Compute one Verdict metric for every quad of mesh into values (quad_count doubles). */
AVM_API AvmStatus avm_quad_quality(AvmContext* ctx, const AvmQuadMesh* mesh, AvmQuadMetric metric, double* values);

/* Summary of a sample: minimum, maximum, mean, standard deviation, median and 1st/99th percentiles. */
typedef struct AvmStats {
  size_t count;
  double min, max, mean, std, median, p01, p99;
} AvmStats;

/* Statistics of n values (n may be 0: all fields zero). */
AVM_API AvmStats avm_stats(const double* values, size_t n);

/* Fraction of values v with v >= threshold. */
AVM_API double avm_fraction_at_least(const double* values, size_t n, double threshold);

#ifdef __cplusplus
}
#endif
#endif
