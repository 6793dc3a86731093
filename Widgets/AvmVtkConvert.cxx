#include "AvmVtkConvert.h"

#include <vtkCellArray.h>
#include <vtkCellData.h>
#include <vtkDoubleArray.h>
#include <vtkFloatArray.h>
#include <vtkIntArray.h>
#include <vtkPointData.h>
#include <vtkPoints.h>

#include <cstring>

namespace avm {

vtkSmartPointer<vtkPoints> pointsFrom(const double* xyz, size_t n, bool asFloat) {
  auto points = vtkSmartPointer<vtkPoints>::New();
  if (asFloat) {
    points->SetDataTypeToFloat();
    points->SetNumberOfPoints(static_cast<vtkIdType>(n));
    float* dst = vtkFloatArray::SafeDownCast(points->GetData())->GetPointer(0);
    for (size_t i = 0; i < 3 * n; ++i) dst[i] = static_cast<float>(xyz[i]);
  } else {
    points->SetDataTypeToDouble();
    points->SetNumberOfPoints(static_cast<vtkIdType>(n));
    if (n > 0) std::memcpy(vtkDoubleArray::SafeDownCast(points->GetData())->GetPointer(0), xyz, 3 * n * sizeof(double));
  }
  return points;
}

vtkSmartPointer<vtkPolyData> surfaceToPolyData(const AvmPluginApi& api, const AvmSurface* surface) {
  auto pd = vtkSmartPointer<vtkPolyData>::New();
  const size_t n = api.surface_point_count(surface);
  pd->SetPoints(pointsFrom(api.surface_points(surface), n));
  const size_t nt = api.surface_triangle_count(surface);
  const int32_t* tri = api.surface_triangles(surface);
  auto cells = vtkSmartPointer<vtkCellArray>::New();
  cells->AllocateExact(static_cast<vtkIdType>(nt), static_cast<vtkIdType>(3 * nt));
  for (size_t t = 0; t < nt; ++t) {
    const vtkIdType ids[3] = {tri[3 * t], tri[3 * t + 1], tri[3 * t + 2]};
    cells->InsertNextCell(3, ids);
  }
  pd->SetPolys(cells);
  return pd;
}

vtkSmartPointer<vtkPolyData> quadMeshToPolyData(const AvmPluginApi& api, const AvmQuadMesh* mesh) {
  auto pd = vtkSmartPointer<vtkPolyData>::New();
  pd->SetPoints(pointsFrom(api.quadmesh_points(mesh), api.quadmesh_point_count(mesh)));
  const size_t nq = api.quadmesh_quad_count(mesh);
  const int32_t* quads = api.quadmesh_quads(mesh);
  const int32_t* comp = api.quadmesh_components(mesh);
  auto cells = vtkSmartPointer<vtkCellArray>::New();
  cells->AllocateExact(static_cast<vtkIdType>(nq), static_cast<vtkIdType>(4 * nq));
  auto compArray = vtkSmartPointer<vtkIntArray>::New();
  compArray->SetName("ComponentId");
  compArray->SetNumberOfValues(static_cast<vtkIdType>(nq));
  for (size_t q = 0; q < nq; ++q) {
    const vtkIdType ids[4] = {quads[4 * q], quads[4 * q + 1], quads[4 * q + 2], quads[4 * q + 3]};
    cells->InsertNextCell(4, ids);
    compArray->SetValue(static_cast<vtkIdType>(q), comp ? comp[q] : 0);
  }
  pd->SetPolys(cells);
  pd->GetCellData()->AddArray(compArray);
  return pd;
}

void setPolyDataPoints(vtkPolyData* pd, const double* xyz, size_t n) {
  if (!pd || !pd->GetPoints() || static_cast<size_t>(pd->GetNumberOfPoints()) != n) return;
  auto* data = vtkDoubleArray::SafeDownCast(pd->GetPoints()->GetData());
  if (data) {
    std::memcpy(data->GetPointer(0), xyz, 3 * n * sizeof(double));
    pd->GetPoints()->Modified();
  } else {
    pd->SetPoints(pointsFrom(xyz, n));
  }
  pd->Modified();
}

vtkSmartPointer<vtkImageData> volumeToImage(const AvmPluginApi& api, const AvmVolume* volume,
                                            vtkMatrix4x4* indexToWorld) {
  int32_t dims[3];
  double spacing[3], origin[3], dir[9];
  api.volume_dims(volume, dims);
  api.volume_spacing(volume, spacing);
  api.volume_origin(volume, origin);
  api.volume_direction(volume, dir);
  auto image = vtkSmartPointer<vtkImageData>::New();
  image->SetDimensions(dims[0], dims[1], dims[2]);
  image->SetSpacing(spacing);
  image->SetOrigin(0.0, 0.0, 0.0);
  auto values = vtkSmartPointer<vtkFloatArray>::New();
  const size_t n = static_cast<size_t>(dims[0]) * dims[1] * dims[2];
  values->SetNumberOfValues(static_cast<vtkIdType>(n));
  std::memcpy(values->GetPointer(0), api.volume_voxels_const(volume), n * sizeof(float));
  values->SetName("CT");
  image->GetPointData()->SetScalars(values);
  if (indexToWorld) {
    indexToWorld->Identity();
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) indexToWorld->SetElement(r, c, dir[3 * r + c]);
      indexToWorld->SetElement(r, 3, origin[r]);
    }
  }
  return image;
}

}  // namespace avm
