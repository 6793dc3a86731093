// Verdict quad metrics through vtkMeshQuality, and summary statistics.
#include <algorithm>
#include <cmath>
#include <vector>

#include <vtkCellArray.h>
#include <vtkCellData.h>
#include <vtkDoubleArray.h>
#include <vtkMeshQuality.h>
#include <vtkNew.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>

extern "C" {
#include "avm/avm_quality.h"
}

namespace {

const char* const kMetricNames[AVM_QUAD_METRIC_COUNT] = {"aspect_ratio",    "skew",      "warpage",
                                                          "scaled_jacobian", "min_angle", "max_angle",
                                                          "taper",           "stretch"};

void select_metric(vtkMeshQuality* quality, AvmQuadMetric metric) {
  switch (metric) {
    case AVM_QUAD_ASPECT_RATIO: quality->SetQuadQualityMeasureToAspectRatio(); break;
    case AVM_QUAD_SKEW: quality->SetQuadQualityMeasureToSkew(); break;
    case AVM_QUAD_WARPAGE: quality->SetQuadQualityMeasureToWarpage(); break;
    case AVM_QUAD_SCALED_JACOBIAN: quality->SetQuadQualityMeasureToScaledJacobian(); break;
    case AVM_QUAD_MIN_ANGLE: quality->SetQuadQualityMeasureToMinAngle(); break;
    case AVM_QUAD_MAX_ANGLE: quality->SetQuadQualityMeasureToMaxAngle(); break;
    case AVM_QUAD_TAPER: quality->SetQuadQualityMeasureToTaper(); break;
    case AVM_QUAD_STRETCH: quality->SetQuadQualityMeasureToStretch(); break;
    default: break;
  }
}

vtkSmartPointer<vtkPolyData> to_polydata(const AvmQuadMesh* mesh) {
  const size_t n_points = avm_quadmesh_point_count(mesh), n_quads = avm_quadmesh_quad_count(mesh);
  const double* xyz = avm_quadmesh_points(mesh);
  const int32_t* quads = avm_quadmesh_quads(mesh);
  vtkNew<vtkPoints> points;
  points->SetDataTypeToDouble();
  points->SetNumberOfPoints(static_cast<vtkIdType>(n_points));
  for (size_t i = 0; i < n_points; ++i) points->SetPoint(static_cast<vtkIdType>(i), xyz + 3 * i);
  vtkNew<vtkCellArray> cells;
  cells->AllocateExact(static_cast<vtkIdType>(n_quads), static_cast<vtkIdType>(4 * n_quads));
  for (size_t c = 0; c < n_quads; ++c) {
    vtkIdType ids[4] = {quads[4 * c], quads[4 * c + 1], quads[4 * c + 2], quads[4 * c + 3]};
    cells->InsertNextCell(4, ids);
  }
  auto poly = vtkSmartPointer<vtkPolyData>::New();
  poly->SetPoints(points);
  poly->SetPolys(cells);
  return poly;
}

}  // namespace

extern "C" const char* avm_quad_metric_name(AvmQuadMetric metric) {
  return (metric >= 0 && metric < AVM_QUAD_METRIC_COUNT) ? kMetricNames[metric] : nullptr;
}

extern "C" AvmStatus avm_quad_quality(AvmContext* ctx, const AvmQuadMesh* mesh, AvmQuadMetric metric, double* values) {
  if (!mesh || !values) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "quad quality: NULL mesh or output");
  if (metric < 0 || metric >= AVM_QUAD_METRIC_COUNT)
    return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "quad quality: unknown metric %d", static_cast<int>(metric));
  try {
    vtkSmartPointer<vtkPolyData> poly = to_polydata(mesh);
    vtkNew<vtkMeshQuality> quality;
    quality->SetInputData(poly);
    select_metric(quality, metric);
    quality->Update();
    vtkDataArray* result = vtkDataSet::SafeDownCast(quality->GetOutput())->GetCellData()->GetArray("Quality");
    const size_t n = avm_quadmesh_quad_count(mesh);
    if (!result || static_cast<size_t>(result->GetNumberOfTuples()) != n)
      return avm_fail(ctx, AVM_ERR_INTERNAL, "quad quality: vtkMeshQuality returned no Quality array");
    for (size_t c = 0; c < n; ++c) values[c] = result->GetTuple1(static_cast<vtkIdType>(c));
    return AVM_OK;
  } catch (const std::exception& e) {
    return avm_fail(ctx, AVM_ERR_INTERNAL, "quad quality: %s", e.what());
  }
}

extern "C" AvmStats avm_stats(const double* values, size_t n) {
  AvmStats s{};
  if (!values || n == 0) return s;
  std::vector<double> sorted(values, values + n);
  std::sort(sorted.begin(), sorted.end());
  double sum = 0.0, sq = 0.0;
  for (double v : sorted) sum += v;
  s.count = n;
  s.mean = sum / static_cast<double>(n);
  for (double v : sorted) sq += (v - s.mean) * (v - s.mean);
  s.std = std::sqrt(sq / static_cast<double>(n));
  s.min = sorted.front();
  s.max = sorted.back();
  auto quantile = [&](double q) {
    double pos = q * static_cast<double>(n - 1);
    size_t lo = static_cast<size_t>(std::floor(pos));
    size_t hi = std::min(lo + 1, n - 1);
    return sorted[lo] + (pos - static_cast<double>(lo)) * (sorted[hi] - sorted[lo]);
  };
  s.median = quantile(0.5);
  s.p01 = quantile(0.01);
  s.p99 = quantile(0.99);
  return s;
}

extern "C" double avm_fraction_at_least(const double* values, size_t n, double threshold) {
  if (!values || n == 0) return 0.0;
  size_t count = 0;
  for (size_t i = 0; i < n; ++i)
    if (values[i] >= threshold) ++count;
  return static_cast<double>(count) / static_cast<double>(n);
}
