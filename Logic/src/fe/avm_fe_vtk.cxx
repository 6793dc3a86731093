// FE mesh bridges to VTK: the .vtu writer and Verdict scaled Jacobians (vtkMeshQuality).
#include <exception>
#include <string>
#include <vector>

#include <vtkCellArray.h>
#include <vtkCellData.h>
#include <vtkCellType.h>
#include <vtkDoubleArray.h>
#include <vtkIntArray.h>
#include <vtkMeshQuality.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkUnsignedCharArray.h>
#include <vtkUnstructuredGrid.h>
#include <vtkXMLUnstructuredGridWriter.h>

#include "avm_io_vtk_util.h"

extern "C" {
#include "avm_fe_internal.h"
}

namespace {

vtkSmartPointer<vtkUnstructuredGrid> to_grid(const AvmFeMesh* fe) {
  vtkNew<vtkPoints> points;
  points->SetDataTypeToDouble();
  points->SetNumberOfPoints(static_cast<vtkIdType>(fe->n_nodes));
  for (size_t i = 0; i < fe->n_nodes; ++i) points->SetPoint(static_cast<vtkIdType>(i), fe->xyz + 3 * i);
  auto grid = vtkSmartPointer<vtkUnstructuredGrid>::New();
  grid->SetPoints(points);
  const int npe = fe->nodes_per_element;
  grid->Allocate(static_cast<vtkIdType>(fe->n_elements));
  vtkIdType ids[8];
  for (size_t e = 0; e < fe->n_elements; ++e) {
    for (int k = 0; k < npe; ++k) ids[k] = fe->conn[static_cast<size_t>(npe) * e + k];
    grid->InsertNextCell(fe->solid ? VTK_HEXAHEDRON : VTK_QUAD, npe, ids);
  }
  return grid;
}

double scaled_jacobian_into(vtkUnstructuredGrid* grid, bool solid, std::vector<double>& out) {
  vtkNew<vtkMeshQuality> quality;
  quality->SetInputData(grid);
  if (solid)
    quality->SetHexQualityMeasureToScaledJacobian();
  else
    quality->SetQuadQualityMeasureToScaledJacobian();
  quality->Update();
  vtkDataArray* q = vtkDataSet::SafeDownCast(quality->GetOutput())->GetCellData()->GetArray("Quality");
  if (!q || q->GetNumberOfTuples() != grid->GetNumberOfCells()) return -1;
  out.resize(static_cast<size_t>(q->GetNumberOfTuples()));
  for (vtkIdType c = 0; c < q->GetNumberOfTuples(); ++c) out[static_cast<size_t>(c)] = q->GetTuple1(c);
  return 0;
}

}  // namespace

extern "C" AvmStatus avm_fe_scaled_jacobian(AvmContext* ctx, const AvmFeMesh* fe, double* values) {
  if (!fe || !values) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "fe quality: NULL mesh or output");
  try {
    avm_vtk::VtkMessages messages;
    vtkSmartPointer<vtkUnstructuredGrid> grid = to_grid(fe);
    std::vector<double> sj;
    if (scaled_jacobian_into(grid, fe->solid != 0, sj) != 0)
      return avm_fail(ctx, AVM_ERR_INTERNAL, "fe quality: vtkMeshQuality returned no Quality array");
    for (size_t e = 0; e < sj.size(); ++e) values[e] = sj[e];
    return AVM_OK;
  } catch (const std::exception& e) {
    return avm_fail(ctx, AVM_ERR_INTERNAL, "fe quality: %s", e.what());
  }
}

extern "C" AvmStatus avm_fe_write_vtu(AvmContext* ctx, const AvmFeMesh* fe, const char* path) {
  if (!fe || !path || !*path) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "vtu: NULL mesh or path");
  if (!avm_path_has_suffix(path, ".vtu"))
    return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "%s: the FE .vtu writer needs a .vtu file name", path);
  try {
    avm_vtk::VtkMessages messages;
    vtkSmartPointer<vtkUnstructuredGrid> grid = to_grid(fe);
    vtkNew<vtkIntArray> comp, node_id;
    vtkNew<vtkDoubleArray> thickness, sj;
    comp->SetName("ComponentId");
    thickness->SetName("Thickness");
    sj->SetName("ScaledJacobian");
    node_id->SetName("NodeId");
    std::vector<double> quality;
    if (scaled_jacobian_into(grid, fe->solid != 0, quality) != 0)
      return avm_fail(ctx, AVM_ERR_INTERNAL, "%s: vtkMeshQuality returned no Quality array", path);
    for (size_t e = 0; e < fe->n_elements; ++e) {
      comp->InsertNextValue(fe->component[e]);
      thickness->InsertNextValue(fe->thickness[fe->component[e]]);
      sj->InsertNextValue(quality[e]);
    }
    for (size_t i = 0; i < fe->n_nodes; ++i) node_id->InsertNextValue(static_cast<int>(i + 1));
    grid->GetCellData()->AddArray(comp);
    grid->GetCellData()->AddArray(thickness);
    grid->GetCellData()->AddArray(sj);
    grid->GetPointData()->AddArray(node_id);
    if (fe->node_thickness && fe->node_shift) {
      vtkNew<vtkDoubleArray> applied, shift;
      applied->SetName("OffsetThickness");
      shift->SetName("SurfaceShift");
      for (size_t i = 0; i < fe->n_nodes; ++i) {
        size_t v = i % fe->surface_nodes;
        applied->InsertNextValue(fe->node_thickness[v]);
        shift->InsertNextValue(fe->node_shift[v]);
      }
      grid->GetPointData()->AddArray(applied);
      grid->GetPointData()->AddArray(shift);
    }
    for (size_t s = 0; s < fe->n_sets; ++s) {
      vtkNew<vtkUnsignedCharArray> member;
      member->SetName(("set_" + std::string(fe->sets[s].name)).c_str());
      member->SetNumberOfValues(static_cast<vtkIdType>(fe->n_nodes));
      member->Fill(0);
      for (size_t i = 0; i < fe->sets[s].count; ++i) member->SetValue(fe->sets[s].ids[i], 1);
      grid->GetPointData()->AddArray(member);
    }
    vtkNew<vtkXMLUnstructuredGridWriter> writer;
    messages.watch(writer);
    writer->SetDataModeToAppended();
    writer->EncodeAppendedDataOff();
    writer->SetCompressorTypeToZLib();
    writer->SetHeaderTypeToUInt64();
    writer->SetInputData(grid);
    return avm_vtk::write_atomically(ctx, path, writer.Get(), messages);
  } catch (const std::exception& e) {
    return avm_fail(ctx, AVM_ERR_INTERNAL, "%s: %s", path, e.what());
  }
}
