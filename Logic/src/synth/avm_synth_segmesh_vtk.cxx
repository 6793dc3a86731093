// Thin bridge to VTK for the segmentation-style mesher (avm_synth_segmesh.c): isosurfaces of a
// binary mask (vtkDiscreteFlyingEdges3D, vtkWindowedSincPolyDataFilter, normals made consistent
// and outward by vtkPolyDataNormals), plane clips (vtkClipPolyData), decimation
// (vtkQuadricDecimation or vtkDecimatePro), smoothing and hole filling of an open sheet, and
// ray casts against a surface (vtkOBBTree) for the slab thickness.
#include "avm_synth_internal.h"

#include <vtkCallbackCommand.h>
#include <vtkCellArray.h>
#include <vtkClipPolyData.h>
#include <vtkCommand.h>
#include <vtkDecimatePro.h>
#include <vtkDiscreteFlyingEdges3D.h>
#include <vtkFillHolesFilter.h>
#include <vtkIdList.h>
#include <vtkImageData.h>
#include <vtkNew.h>
#include <vtkOBBTree.h>
#include <vtkPlane.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkPolyDataAlgorithm.h>
#include <vtkPolyDataNormals.h>
#include <vtkQuadricDecimation.h>
#include <vtkSmartPointer.h>
#include <vtkTriangleFilter.h>
#include <vtkCleanPolyData.h>
#include <vtkWindowedSincPolyDataFilter.h>

#include <cmath>
#include <cstring>
#include <new>
#include <string>
#include <vector>

namespace {

// VTK reports filter errors through events; catching them keeps the library silent and lets the
// message reach the caller's context.
struct ErrorCatcher {
  std::string message;
  vtkNew<vtkCallbackCommand> callback;
  ErrorCatcher() {
    callback->SetCallback(&ErrorCatcher::OnEvent);
    callback->SetClientData(this);
  }
  void Watch(vtkObject* o) {
    o->AddObserver(vtkCommand::ErrorEvent, callback);
    o->AddObserver(vtkCommand::WarningEvent, callback);
  }
  static void OnEvent(vtkObject*, unsigned long, void* client, void* call_data) {
    auto* self = static_cast<ErrorCatcher*>(client);
    if (self->message.empty() && call_data) self->message = static_cast<const char*>(call_data);
  }
};

vtkSmartPointer<vtkPolyData> ToPolyData(const AvmSurface* s) {
  auto pd = vtkSmartPointer<vtkPolyData>::New();
  vtkNew<vtkPoints> pts;
  pts->SetDataTypeToDouble();
  const size_t np = avm_surface_point_count(s), nt = avm_surface_triangle_count(s);
  const double* x = avm_surface_points(s);
  const int32_t* t = avm_surface_triangles(s);
  pts->SetNumberOfPoints(static_cast<vtkIdType>(np));
  for (size_t i = 0; i < np; ++i) pts->SetPoint(static_cast<vtkIdType>(i), x + 3 * i);
  vtkNew<vtkCellArray> polys;
  polys->AllocateExact(static_cast<vtkIdType>(nt), static_cast<vtkIdType>(3 * nt));
  for (size_t i = 0; i < nt; ++i) {
    vtkIdType ids[3] = {t[3 * i], t[3 * i + 1], t[3 * i + 2]};
    polys->InsertNextCell(3, ids);
  }
  pd->SetPoints(pts);
  pd->SetPolys(polys);
  return pd;
}

// Triangles of pd (other cells dropped) as a new AvmSurface; unused points are removed.
AvmStatus FromPolyData(AvmContext* ctx, vtkPolyData* pd, const char* what, AvmSurface** out) {
  vtkCellArray* polys = pd->GetPolys();
  const vtkIdType np = pd->GetNumberOfPoints();
  std::vector<int32_t> remap(static_cast<size_t>(np), -1);
  std::vector<int32_t> tris;
  std::vector<double> xyz;
  vtkNew<vtkIdList> cell;
  for (vtkIdType c = 0; c < polys->GetNumberOfCells(); ++c) {
    polys->GetCellAtId(c, cell);
    if (cell->GetNumberOfIds() != 3) continue;
    for (int k = 0; k < 3; ++k) {
      vtkIdType id = cell->GetId(k);
      if (remap[static_cast<size_t>(id)] < 0) {
        remap[static_cast<size_t>(id)] = static_cast<int32_t>(xyz.size() / 3);
        double p[3];
        pd->GetPoint(id, p);
        xyz.insert(xyz.end(), p, p + 3);
      }
      tris.push_back(remap[static_cast<size_t>(id)]);
    }
  }
  if (tris.empty()) return avm_fail(ctx, AVM_ERR_INTERNAL, "synth (segmentation mesher): the %s surface is empty", what);
  *out = avm_surface_create(ctx, xyz.size() / 3, xyz.data(), tris.size() / 3, tris.data());
  return *out ? AVM_OK : (avm_context_status(ctx) != AVM_OK ? avm_context_status(ctx) : AVM_ERR_NO_MEMORY);
}

AvmStatus Finish(AvmContext* ctx, ErrorCatcher& catcher, vtkPolyDataAlgorithm* last, const char* what, AvmSurface** out) {
  vtkNew<vtkTriangleFilter> tri;
  catcher.Watch(tri);
  tri->SetInputConnection(last->GetOutputPort());
  tri->PassLinesOff();
  tri->PassVertsOff();
  vtkNew<vtkCleanPolyData> clean;
  catcher.Watch(clean);
  clean->SetInputConnection(tri->GetOutputPort());
  clean->PointMergingOn();
  clean->SetTolerance(0.0);
  clean->Update();
  if (!catcher.message.empty())
    return avm_fail(ctx, AVM_ERR_INTERNAL, "synth (segmentation mesher, %s): %s", what, catcher.message.c_str());
  return FromPolyData(ctx, clean->GetOutput(), what, out);
}

template <typename F>
AvmStatus Guard(AvmContext* ctx, F&& body) {
  try {
    return body();
  } catch (const std::bad_alloc&) {
    return avm_fail(ctx, AVM_ERR_NO_MEMORY, "synth (segmentation mesher): out of memory");
  } catch (...) {
    return avm_fail(ctx, AVM_ERR_INTERNAL, "synth (segmentation mesher): unexpected exception");
  }
}

}  // namespace

extern "C" AvmStatus avm_synth_vtk_isosurface(AvmContext* ctx, const uint8_t* mask, const int32_t dims[3], const double origin[3],
                                              const double spacing[3], int iterations, double passband, const char* what,
                                              AvmSurface** out) {
  *out = nullptr;
  return Guard(ctx, [&]() -> AvmStatus {
    vtkNew<vtkImageData> image;
    image->SetDimensions(dims[0], dims[1], dims[2]);
    image->SetOrigin(origin[0], origin[1], origin[2]);
    image->SetSpacing(spacing[0], spacing[1], spacing[2]);
    image->AllocateScalars(VTK_UNSIGNED_CHAR, 1);
    const size_t n = static_cast<size_t>(dims[0]) * static_cast<size_t>(dims[1]) * static_cast<size_t>(dims[2]);
    std::memcpy(image->GetScalarPointer(), mask, n);
    ErrorCatcher catcher;
    vtkNew<vtkDiscreteFlyingEdges3D> edges;
    catcher.Watch(edges);
    edges->SetInputData(image);
    edges->SetValue(0, 1.0);
    edges->ComputeNormalsOff();
    edges->ComputeGradientsOff();
    edges->ComputeScalarsOff();
    vtkNew<vtkWindowedSincPolyDataFilter> smooth;
    catcher.Watch(smooth);
    smooth->SetInputConnection(edges->GetOutputPort());
    smooth->SetNumberOfIterations(iterations);
    smooth->SetPassBand(passband);
    smooth->BoundarySmoothingOff();
    smooth->FeatureEdgeSmoothingOff();
    smooth->NonManifoldSmoothingOn();
    smooth->NormalizeCoordinatesOn();
    vtkNew<vtkPolyDataNormals> normals;  // consistent, outward triangle order (the surface is closed)
    catcher.Watch(normals);
    normals->SetInputConnection(smooth->GetOutputPort());
    normals->SplittingOff();
    normals->ConsistencyOn();
    normals->AutoOrientNormalsOn();
    normals->ComputePointNormalsOff();
    normals->ComputeCellNormalsOff();
    return Finish(ctx, catcher, normals, what, out);
  });
}

extern "C" AvmStatus avm_synth_vtk_clip(AvmContext* ctx, const AvmSurface* in, const double point[3], const double normal[3],
                                        const char* what, AvmSurface** out) {
  *out = nullptr;
  return Guard(ctx, [&]() -> AvmStatus {
    ErrorCatcher catcher;
    vtkNew<vtkPlane> plane;
    plane->SetOrigin(point[0], point[1], point[2]);
    plane->SetNormal(normal[0], normal[1], normal[2]);
    vtkNew<vtkClipPolyData> clip;  // keeps normal . (x - point) > 0
    catcher.Watch(clip);
    clip->SetInputData(ToPolyData(in));
    clip->SetClipFunction(plane);
    clip->SetValue(0.0);
    return Finish(ctx, catcher, clip, what, out);
  });
}

extern "C" AvmStatus avm_synth_vtk_decimate(AvmContext* ctx, const AvmSurface* in, long target, int pro, const char* what,
                                            AvmSurface** out) {
  *out = nullptr;
  return Guard(ctx, [&]() -> AvmStatus {
    ErrorCatcher catcher;
    const double n = static_cast<double>(avm_surface_triangle_count(in));
    const double reduction = n > static_cast<double>(target) ? 1.0 - static_cast<double>(target) / n : 0.0;
    vtkSmartPointer<vtkPolyDataAlgorithm> filter;
    if (pro) {
      auto d = vtkSmartPointer<vtkDecimatePro>::New();
      d->SetTargetReduction(reduction);
      d->PreserveTopologyOn();
      d->BoundaryVertexDeletionOff();
      d->SplittingOff();
      filter = d;
    } else {
      auto d = vtkSmartPointer<vtkQuadricDecimation>::New();
      d->SetTargetReduction(reduction);
      d->VolumePreservationOn();
      filter = d;
    }
    catcher.Watch(filter);
    filter->SetInputData(ToPolyData(in));
    return Finish(ctx, catcher, filter, what, out);
  });
}

extern "C" AvmStatus avm_synth_vtk_smooth_sheet(AvmContext* ctx, const AvmSurface* in, int iterations, double passband,
                                                double hole_size, const char* what, AvmSurface** out) {
  *out = nullptr;
  return Guard(ctx, [&]() -> AvmStatus {
    ErrorCatcher catcher;
    vtkNew<vtkFillHolesFilter> fill;  // small holes only: the sheet's outer boundary is far larger
    catcher.Watch(fill);
    fill->SetInputData(ToPolyData(in));
    fill->SetHoleSize(hole_size);
    vtkNew<vtkPolyDataNormals> normals;  // the filled patches take the sheet's orientation
    catcher.Watch(normals);
    normals->SetInputConnection(fill->GetOutputPort());
    normals->SplittingOff();
    normals->ConsistencyOn();
    normals->AutoOrientNormalsOff();
    normals->ComputePointNormalsOff();
    normals->ComputeCellNormalsOff();
    vtkNew<vtkWindowedSincPolyDataFilter> smooth;
    catcher.Watch(smooth);
    smooth->SetInputConnection(normals->GetOutputPort());
    smooth->SetNumberOfIterations(iterations);
    smooth->SetPassBand(passband);
    smooth->BoundarySmoothingOn();
    smooth->FeatureEdgeSmoothingOff();
    smooth->NonManifoldSmoothingOn();
    smooth->NormalizeCoordinatesOn();
    return Finish(ctx, catcher, smooth, what, out);
  });
}

extern "C" AvmStatus avm_synth_vtk_ray_distances(AvmContext* ctx, const AvmSurface* s, size_t n, const double* origins,
                                                 const double* dirs, const int32_t* skip_cell, double max_length,
                                                 double* out, int32_t* hit_cell) {
  return Guard(ctx, [&]() -> AvmStatus {
    auto pd = ToPolyData(s);
    vtkNew<vtkOBBTree> tree;
    tree->SetDataSet(pd);
    tree->SetTolerance(1e-9);
    tree->BuildLocator();
    vtkNew<vtkPoints> hits;
    vtkNew<vtkIdList> cells;
    for (size_t i = 0; i < n; ++i) {
      const double* o = origins + 3 * i;
      double end[3] = {o[0] + max_length * dirs[3 * i], o[1] + max_length * dirs[3 * i + 1], o[2] + max_length * dirs[3 * i + 2]};
      out[i] = INFINITY;
      if (hit_cell) hit_cell[i] = -1;
      if (tree->IntersectWithLine(o, end, hits, cells) == 0) continue;
      for (vtkIdType h = 0; h < hits->GetNumberOfPoints(); ++h) {  // the nearest hit that is not the start's own cell
        if (skip_cell && cells->GetId(h) == skip_cell[i]) continue;
        double p[3];
        hits->GetPoint(h, p);
        double d = std::sqrt((p[0] - o[0]) * (p[0] - o[0]) + (p[1] - o[1]) * (p[1] - o[1]) + (p[2] - o[2]) * (p[2] - o[2]));
        if (d >= 1e-6 && d < out[i]) {
          out[i] = d;
          if (hit_cell) hit_cell[i] = static_cast<int32_t>(cells->GetId(h));
        }
      }
    }
    return AVM_OK;
  });
}
