// Thin bridge to vtkDelaunay2D for the synthetic cohort's irregular surfaces.
#include "avm_synth_internal.h"

#include <vtkCallbackCommand.h>
#include <vtkCellArray.h>
#include <vtkCommand.h>
#include <vtkDelaunay2D.h>
#include <vtkIdList.h>
#include <vtkNew.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkSmartPointer.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <new>
#include <string>
#include <vector>

namespace {

// VTK reports filter errors through events; catching them keeps the library silent
// (no output window) and lets the message reach the caller's context.
struct ErrorCatcher {
  std::string message;
  static void OnEvent(vtkObject*, unsigned long, void* client, void* call_data) {
    auto* self = static_cast<ErrorCatcher*>(client);
    if (self->message.empty() && call_data) self->message = static_cast<const char*>(call_data);
  }
};

// vtkDelaunay2D locates each new point by walking from the last triangle it made, so the
// insertion order decides the cost: random order is O(n^1.5) (3.8 s for 30k points here),
// a boustrophedon sweep over rows about two spacings high keeps walks short (0.2 s).
std::vector<size_t> SweepOrder(size_t n, const double* xy) {
  double lo[2] = {xy[0], xy[1]}, hi[2] = {xy[0], xy[1]};
  for (size_t i = 1; i < n; ++i)
    for (int d = 0; d < 2; ++d) {
      lo[d] = std::min(lo[d], xy[2 * i + d]);
      hi[d] = std::max(hi[d], xy[2 * i + d]);
    }
  double area = std::max((hi[0] - lo[0]) * (hi[1] - lo[1]), 1e-12);
  double row = 2.0 * std::sqrt(area / static_cast<double>(n));
  std::vector<long> rows(n);
  for (size_t i = 0; i < n; ++i) rows[i] = static_cast<long>((xy[2 * i + 1] - lo[1]) / row);
  std::vector<size_t> order(n);
  for (size_t i = 0; i < n; ++i) order[i] = i;
  std::sort(order.begin(), order.end(), [&](size_t a, size_t b) {
    if (rows[a] != rows[b]) return rows[a] < rows[b];
    double xa = xy[2 * a], xb = xy[2 * b];
    if (xa != xb) return (rows[a] % 2 == 0) ? xa < xb : xa > xb;
    return a < b;  // total order: the result never depends on the sort's tie handling
  });
  return order;
}

}  // namespace

extern "C" AvmStatus avm_synth_triangulate_2d(AvmContext* ctx, size_t n_points, const double* xy,
                                              int32_t** triangles, size_t* n_triangles) {
  *triangles = nullptr;
  *n_triangles = 0;
  if (n_points < 3 || !xy) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "triangulate: need at least 3 points");
  try {
    const std::vector<size_t> order = SweepOrder(n_points, xy);
    vtkNew<vtkPoints> points;
    points->SetDataTypeToDouble();
    points->SetNumberOfPoints(static_cast<vtkIdType>(n_points));
    for (size_t i = 0; i < n_points; ++i)
      points->SetPoint(static_cast<vtkIdType>(i), xy[2 * order[i]], xy[2 * order[i] + 1], 0.0);
    vtkNew<vtkPolyData> input;
    input->SetPoints(points);

    ErrorCatcher catcher;
    vtkNew<vtkCallbackCommand> callback;
    callback->SetCallback(&ErrorCatcher::OnEvent);
    callback->SetClientData(&catcher);
    vtkNew<vtkDelaunay2D> delaunay;
    delaunay->AddObserver(vtkCommand::ErrorEvent, callback);
    delaunay->AddObserver(vtkCommand::WarningEvent, callback);
    delaunay->SetInputData(input);
    delaunay->SetTolerance(1e-9);  // our points keep a minimum spacing; merge only true duplicates
    delaunay->Update();
    if (!catcher.message.empty())
      return avm_fail(ctx, AVM_ERR_INTERNAL, "vtkDelaunay2D: %s", catcher.message.c_str());

    vtkPolyData* output = delaunay->GetOutput();
    vtkCellArray* polys = output->GetPolys();
    const vtkIdType n_cells = polys->GetNumberOfCells();
    int32_t* ids = static_cast<int32_t*>(std::malloc(sizeof(int32_t) * 3 * static_cast<size_t>(n_cells > 0 ? n_cells : 1)));
    if (!ids) return avm_fail(ctx, AVM_ERR_NO_MEMORY, "triangulate: out of memory for %lld triangles", (long long)n_cells);
    size_t count = 0;
    vtkNew<vtkIdList> cell;
    for (vtkIdType c = 0; c < n_cells; ++c) {
      polys->GetCellAtId(c, cell);
      if (cell->GetNumberOfIds() != 3) continue;
      for (int k = 0; k < 3; ++k) ids[3 * count + k] = static_cast<int32_t>(order[static_cast<size_t>(cell->GetId(k))]);
      ++count;
    }
    *triangles = ids;
    *n_triangles = count;
    return AVM_OK;
  } catch (const std::bad_alloc&) {
    return avm_fail(ctx, AVM_ERR_NO_MEMORY, "triangulate: out of memory for %zu points", n_points);
  } catch (...) {
    return avm_fail(ctx, AVM_ERR_INTERNAL, "triangulate: unexpected exception");
  }
}
