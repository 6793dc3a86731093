// The VTK side of segmentation -> surfaces: distance transforms (closing), Gaussian blur,
// iso-surfaces (discrete flying edges / flying edges), windowed-sinc smoothing, clipping,
// connectivity, hole filling, decimation and normals. Plain arrays in and out (AvmTriMesh).
#include "avm_surfaces_internal.h"

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <stdexcept>
#include <vector>

#include <vtkCellArray.h>
#include <vtkCleanPolyData.h>
#include <vtkClipPolyData.h>
#include <vtkDecimatePro.h>
#include <vtkDiscreteFlyingEdges3D.h>
#include <vtkDoubleArray.h>
#include <vtkFeatureEdges.h>
#include <vtkFillHolesFilter.h>
#include <vtkFlyingEdges3D.h>
#include <vtkFloatArray.h>
#include <vtkImageData.h>
#include <vtkImageEuclideanDistance.h>
#include <vtkImageGaussianSmooth.h>
#include <vtkMassProperties.h>
#include <vtkNew.h>
#include <vtkPlane.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkPolyDataConnectivityFilter.h>
#include <vtkPolyDataNormals.h>
#include <vtkSmartPointer.h>
#include <vtkTriangleFilter.h>
#include <vtkUnsignedCharArray.h>
#include <vtkWindowedSincPolyDataFilter.h>

#include "avm_io_vtk_util.h"

namespace {

vtkSmartPointer<vtkImageData> make_image(const int32_t dims[3], const double spacing[3], int type) {
  auto img = vtkSmartPointer<vtkImageData>::New();
  img->SetDimensions(dims[0], dims[1], dims[2]);
  img->SetSpacing(spacing ? spacing[0] : 1.0, spacing ? spacing[1] : 1.0, spacing ? spacing[2] : 1.0);
  img->SetOrigin(0, 0, 0);
  img->AllocateScalars(type, 1);
  return img;
}

size_t voxel_count(const int32_t dims[3]) { return (size_t)dims[0] * (size_t)dims[1] * (size_t)dims[2]; }

// Squared distance (mm^2) of every voxel to the nearest voxel where zero_where is true.
vtkSmartPointer<vtkImageData> squared_distance(const std::vector<unsigned char>& zero_where, const int32_t dims[3],
                                               const double spacing[3]) {
  auto img = make_image(dims, spacing, VTK_FLOAT);
  float* p = static_cast<float*>(img->GetScalarPointer());
  for (size_t i = 0; i < zero_where.size(); ++i) p[i] = zero_where[i] ? 0.0f : 1.0f;
  vtkNew<vtkImageEuclideanDistance> edt;
  edt->SetInputData(img);
  edt->InitializeOn();
  edt->ConsiderAnisotropyOn();
  edt->SetAlgorithmToSaito();
  edt->SetDimensionality(3);
  edt->Update();
  auto out = vtkSmartPointer<vtkImageData>::New();
  out->ShallowCopy(edt->GetOutput());
  if (out->GetScalarType() != VTK_DOUBLE) throw std::runtime_error("the distance transform is not of doubles");
  return out;
}

vtkSmartPointer<vtkPolyData> to_polydata(const AvmTriMesh* m) {
  auto pd = vtkSmartPointer<vtkPolyData>::New();
  vtkNew<vtkPoints> pts;
  pts->SetDataTypeToDouble();
  pts->SetNumberOfPoints((vtkIdType)m->n_points);
  for (size_t i = 0; i < m->n_points; ++i) pts->SetPoint((vtkIdType)i, m->xyz + 3 * i);
  vtkNew<vtkCellArray> polys;
  for (size_t t = 0; t < m->n_triangles; ++t) {
    vtkIdType ids[3] = {m->tri[3 * t], m->tri[3 * t + 1], m->tri[3 * t + 2]};
    polys->InsertNextCell(3, ids);
  }
  pd->SetPoints(pts);
  pd->SetPolys(polys);
  return pd;
}

// Triangles of pd (with point normals when it has them) into a new AvmTriMesh.
AvmStatus from_polydata(AvmContext* ctx, vtkPolyData* pd, AvmTriMesh* out) {
  std::memset(out, 0, sizeof *out);
  size_t np = (size_t)pd->GetNumberOfPoints();
  vtkCellArray* polys = pd->GetPolys();
  size_t nt = 0;
  {
    vtkIdType n;
    const vtkIdType* ids;
    for (polys->InitTraversal(); polys->GetNextCell(n, ids);)
      if (n == 3) ++nt;
  }
  vtkDataArray* normals = pd->GetPointData()->GetNormals();
  out->xyz = (double*)std::malloc((np ? np : 1) * 3 * sizeof(double));
  out->tri = (int32_t*)std::malloc((nt ? nt : 1) * 3 * sizeof(int32_t));
  out->normal = normals ? (double*)std::malloc((np ? np : 1) * 3 * sizeof(double)) : nullptr;
  if (!out->xyz || !out->tri || (normals && !out->normal)) {
    avm_trimesh_free(out);
    return avm_fail(ctx, AVM_ERR_NO_MEMORY, "surfaces: out of memory for a mesh of %zu points", np);
  }
  for (size_t i = 0; i < np; ++i) {
    pd->GetPoint((vtkIdType)i, out->xyz + 3 * i);
    if (normals) normals->GetTuple((vtkIdType)i, out->normal + 3 * i);
  }
  size_t t = 0;
  vtkIdType n;
  const vtkIdType* ids;
  for (polys->InitTraversal(); polys->GetNextCell(n, ids);)
    if (n == 3) {
      for (int k = 0; k < 3; ++k) out->tri[3 * t + k] = (int32_t)ids[k];
      ++t;
    }
  out->n_points = np;
  out->n_triangles = nt;
  return AVM_OK;
}

vtkSmartPointer<vtkPolyData> smooth(vtkPolyData* in, int iterations, double passband, bool boundary) {
  vtkNew<vtkWindowedSincPolyDataFilter> s;
  s->SetInputData(in);
  s->SetNumberOfIterations(iterations);
  s->SetPassBand(passband);
  s->NormalizeCoordinatesOn();
  s->FeatureEdgeSmoothingOff();
  s->SetBoundarySmoothing(boundary ? 1 : 0);
  s->NonManifoldSmoothingOn();
  s->Update();
  auto out = vtkSmartPointer<vtkPolyData>::New();
  out->ShallowCopy(s->GetOutput());
  return out;
}

vtkSmartPointer<vtkPolyData> with_normals(vtkPolyData* in, bool auto_orient) {
  vtkNew<vtkPolyDataNormals> n;
  n->SetInputData(in);
  n->ComputePointNormalsOn();
  n->ComputeCellNormalsOff();
  n->SplittingOff();
  n->ConsistencyOn();
  n->SetAutoOrientNormals(auto_orient ? 1 : 0);
  n->Update();
  auto out = vtkSmartPointer<vtkPolyData>::New();
  out->ShallowCopy(n->GetOutput());
  return out;
}

size_t boundary_loops(vtkPolyData* pd) {
  vtkNew<vtkFeatureEdges> fe;
  fe->SetInputData(pd);
  fe->BoundaryEdgesOn();
  fe->FeatureEdgesOff();
  fe->NonManifoldEdgesOff();
  fe->ManifoldEdgesOff();
  fe->Update();
  if (fe->GetOutput()->GetNumberOfCells() == 0) return 0;
  vtkNew<vtkPolyDataConnectivityFilter> c;
  c->SetInputConnection(fe->GetOutputPort());
  c->SetExtractionModeToAllRegions();
  c->Update();
  return (size_t)c->GetNumberOfExtractedRegions();
}

}  // namespace

extern "C" void avm_trimesh_free(AvmTriMesh* m) {
  if (!m) return;
  std::free(m->xyz);
  std::free(m->normal);
  std::free(m->tri);
  std::memset(m, 0, sizeof *m);
}

extern "C" AvmStatus avm_vtk_mask_close(AvmContext* ctx, uint8_t* mask, const int32_t dims[3], const double spacing[3],
                                        double radius_mm, size_t* added) {
  *added = 0;
  if (!(radius_mm > 0)) return AVM_OK;
  try {
    avm_vtk::VtkMessages messages;
    size_t n = voxel_count(dims);
    const double r2 = radius_mm * radius_mm;
    std::vector<unsigned char> zero(n);
    for (size_t i = 0; i < n; ++i) zero[i] = mask[i] != 0;  // distance to the mask
    auto d1 = squared_distance(zero, dims, spacing);
    const double* a = static_cast<const double*>(d1->GetScalarPointer());
    for (size_t i = 0; i < n; ++i) zero[i] = !(a[i] <= r2);  // distance to outside the dilation
    auto d2 = squared_distance(zero, dims, spacing);
    const double* b = static_cast<const double*>(d2->GetScalarPointer());
    for (size_t i = 0; i < n; ++i)
      if (!mask[i] && b[i] > r2) {
        mask[i] = 1;
        ++*added;
      }
    if (messages.has_error())
      return avm_fail(ctx, AVM_ERR_INTERNAL, "surfaces: closing: %s", messages.describe("VTK failed").c_str());
    return AVM_OK;
  } catch (const std::exception& e) {
    return avm_fail(ctx, AVM_ERR_NO_MEMORY, "surfaces: closing: %s", e.what());
  }
}

extern "C" AvmStatus avm_vtk_mask_blur(AvmContext* ctx, const uint8_t* mask, const int32_t dims[3], double sigma_voxels,
                                       float* field) {
  try {
    avm_vtk::VtkMessages messages;
    size_t n = voxel_count(dims);
    auto img = make_image(dims, nullptr, VTK_FLOAT);
    float* p = static_cast<float*>(img->GetScalarPointer());
    for (size_t i = 0; i < n; ++i) p[i] = mask[i] ? 1.0f : 0.0f;
    vtkNew<vtkImageGaussianSmooth> g;
    g->SetInputData(img);
    g->SetDimensionality(3);
    g->SetStandardDeviations(sigma_voxels, sigma_voxels, sigma_voxels);
    g->SetRadiusFactors(3.0, 3.0, 3.0);
    g->Update();
    const float* q = static_cast<const float*>(g->GetOutput()->GetScalarPointer());
    std::memcpy(field, q, n * sizeof(float));
    if (messages.has_error())
      return avm_fail(ctx, AVM_ERR_INTERNAL, "surfaces: blur: %s", messages.describe("VTK failed").c_str());
    return AVM_OK;
  } catch (const std::exception& e) {
    return avm_fail(ctx, AVM_ERR_NO_MEMORY, "surfaces: blur: %s", e.what());
  }
}

extern "C" AvmStatus avm_vtk_isosurface(AvmContext* ctx, const AvmSegmentation* seg, const uint8_t* mask,
                                        const float* field, double level, int iterations, double passband,
                                        AvmTriMesh* out) {
  std::memset(out, 0, sizeof *out);
  try {
    avm_vtk::VtkMessages messages;
    size_t n = voxel_count(seg->dims);
    vtkSmartPointer<vtkPolyData> surf = vtkSmartPointer<vtkPolyData>::New();
    if (mask) {
      auto img = make_image(seg->dims, seg->spacing, VTK_UNSIGNED_CHAR);
      std::memcpy(img->GetScalarPointer(), mask, n);
      vtkNew<vtkDiscreteFlyingEdges3D> fe;
      fe->SetInputData(img);
      fe->SetValue(0, 1);
      fe->ComputeNormalsOff();
      fe->ComputeGradientsOff();
      fe->ComputeScalarsOff();
      fe->Update();
      surf->ShallowCopy(fe->GetOutput());
    } else {
      auto img = make_image(seg->dims, seg->spacing, VTK_FLOAT);
      std::memcpy(img->GetScalarPointer(), field, n * sizeof(float));
      vtkNew<vtkFlyingEdges3D> fe;
      fe->SetInputData(img);
      fe->SetValue(0, level);
      fe->ComputeNormalsOff();
      fe->ComputeGradientsOff();
      fe->ComputeScalarsOff();
      fe->Update();
      surf->ShallowCopy(fe->GetOutput());
    }
    if (surf->GetNumberOfPolys() == 0)
      return avm_fail(ctx, AVM_ERR_FORMAT, "surfaces: the iso-surface is empty");
    // scaled index space -> LPS: origin + D p (D the direction; spacing is already in p)
    vtkPoints* pts = surf->GetPoints();
    vtkNew<vtkPoints> lps;
    lps->SetDataTypeToDouble();
    lps->SetNumberOfPoints(pts->GetNumberOfPoints());
    for (vtkIdType i = 0; i < pts->GetNumberOfPoints(); ++i) {
      double p[3], q[3];
      pts->GetPoint(i, p);
      for (int r = 0; r < 3; ++r)
        q[r] = seg->origin[r] + seg->direction[3 * r] * p[0] + seg->direction[3 * r + 1] * p[1] +
               seg->direction[3 * r + 2] * p[2];
      lps->SetPoint(i, q);
    }
    surf->SetPoints(lps);
    vtkSmartPointer<vtkPolyData> s = iterations > 0 ? smooth(surf, iterations, passband, true) : surf;
    auto withn = with_normals(s, true);
    if (messages.has_error())
      return avm_fail(ctx, AVM_ERR_INTERNAL, "surfaces: iso-surface: %s", messages.describe("VTK failed").c_str());
    return from_polydata(ctx, withn, out);
  } catch (const std::exception& e) {
    return avm_fail(ctx, AVM_ERR_NO_MEMORY, "surfaces: iso-surface: %s", e.what());
  }
}

extern "C" AvmStatus avm_vtk_finish_surface(AvmContext* ctx, const AvmTriMesh* in, const AvmCutPlane* planes,
                                            int n_planes, double max_hole_mm, int iterations, double passband,
                                            int target_triangles, AvmTriMesh* out, AvmSurfaceReport* report) {
  std::memset(out, 0, sizeof *out);
  try {
    avm_vtk::VtkMessages messages;
    vtkSmartPointer<vtkPolyData> pd = to_polydata(in);
    for (int k = 0; k < n_planes; ++k) {
      vtkNew<vtkPlane> plane;
      plane->SetOrigin(planes[k].point[0], planes[k].point[1], planes[k].point[2]);
      plane->SetNormal(planes[k].normal[0], planes[k].normal[1], planes[k].normal[2]);
      vtkNew<vtkClipPolyData> clip;
      clip->SetInputData(pd);
      clip->SetClipFunction(plane);
      clip->SetValue(0.0);
      clip->Update();
      pd = vtkSmartPointer<vtkPolyData>::New();
      pd->ShallowCopy(clip->GetOutput());
    }
    {
      vtkNew<vtkTriangleFilter> tf;
      tf->SetInputData(pd);
      vtkNew<vtkCleanPolyData> clean;
      clean->SetInputConnection(tf->GetOutputPort());
      clean->PointMergingOn();
      clean->SetTolerance(0.0);
      clean->Update();
      pd = vtkSmartPointer<vtkPolyData>::New();
      pd->ShallowCopy(clean->GetOutput());
    }
    if (pd->GetNumberOfPolys() == 0) return avm_fail(ctx, AVM_ERR_FORMAT, "nothing is left between the cut planes");
    {
      vtkNew<vtkPolyDataConnectivityFilter> conn;
      conn->SetInputData(pd);
      conn->SetExtractionModeToAllRegions();
      conn->Update();
      int regions = conn->GetNumberOfExtractedRegions();
      report->pieces_removed = regions > 1 ? (size_t)(regions - 1) : 0;
      vtkNew<vtkPolyDataConnectivityFilter> largest;
      largest->SetInputData(pd);
      largest->SetExtractionModeToLargestRegion();
      vtkNew<vtkCleanPolyData> clean;
      clean->SetInputConnection(largest->GetOutputPort());
      clean->Update();
      pd = vtkSmartPointer<vtkPolyData>::New();
      pd->ShallowCopy(clean->GetOutput());
    }
    if (max_hole_mm > 0) {
      size_t before = boundary_loops(pd);
      vtkNew<vtkFillHolesFilter> fill;
      fill->SetInputData(pd);
      fill->SetHoleSize(max_hole_mm);
      vtkNew<vtkTriangleFilter> tf;
      tf->SetInputConnection(fill->GetOutputPort());
      tf->Update();
      pd = vtkSmartPointer<vtkPolyData>::New();
      pd->ShallowCopy(tf->GetOutput());
      size_t after = boundary_loops(pd);
      report->surface_holes_filled = before > after ? before - after : 0;
    }
    if (iterations > 0) pd = smooth(pd, iterations, passband, true);
    vtkIdType cells = pd->GetNumberOfPolys();
    if (target_triangles > 0 && cells > target_triangles) {
      vtkNew<vtkDecimatePro> dec;
      dec->SetInputData(pd);
      dec->SetTargetReduction(1.0 - (double)target_triangles / (double)cells);
      dec->PreserveTopologyOn();
      dec->BoundaryVertexDeletionOff();
      dec->SplittingOff();
      dec->Update();
      pd = vtkSmartPointer<vtkPolyData>::New();
      pd->ShallowCopy(dec->GetOutput());
    }
    pd = with_normals(pd, false);
    report->boundary_loops = boundary_loops(pd);
    vtkNew<vtkMassProperties> mass;
    mass->SetInputData(pd);
    mass->Update();
    report->area_mm2 = mass->GetSurfaceArea();
    if (messages.has_error())
      return avm_fail(ctx, AVM_ERR_INTERNAL, "surfaces: %s", messages.describe("VTK failed").c_str());
    AvmStatus st = from_polydata(ctx, pd, out);
    report->points = out->n_points;
    report->triangles = out->n_triangles;
    return st;
  } catch (const std::exception& e) {
    return avm_fail(ctx, AVM_ERR_NO_MEMORY, "surfaces: %s", e.what());
  }
}
