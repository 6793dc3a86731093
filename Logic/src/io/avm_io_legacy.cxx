// Legacy VTK (.vtk) files into vtkPolyData / vtkUnstructuredGrid through the library's own
// parser (avm_vtk_legacy.c): VTK's legacy readers never see the file. See avm_vtk_legacy.h
// for why (VTK 9.1's vtkDataReader reads on after failed reads and dereferences NULL; pre-checks
// added one rule per fuzz finding never let a fuzz run finish clean, Testing/Fuzz/README.md).
#include "avm_io_legacy.h"

#include <vtkAbstractArray.h>
#include <vtkCellArray.h>
#include <vtkCellData.h>
#include <vtkDataArray.h>
#include <vtkDataSetAttributes.h>
#include <vtkFieldData.h>
#include <vtkIdTypeArray.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkStringArray.h>
#include <vtkType.h>
#include <vtkUnsignedCharArray.h>
#include <vtkUnstructuredGrid.h>

#include <memory>

#include "avm_vtk_legacy.h"

namespace avm_vtk {
namespace {

int vtk_type(AvmLegacyType t) {
  switch (t) {
    case AVM_LEGACY_BIT: return VTK_BIT;
    case AVM_LEGACY_CHAR: return VTK_CHAR;
    case AVM_LEGACY_SIGNED_CHAR: return VTK_SIGNED_CHAR;
    case AVM_LEGACY_UNSIGNED_CHAR: return VTK_UNSIGNED_CHAR;
    case AVM_LEGACY_SHORT: return VTK_SHORT;
    case AVM_LEGACY_UNSIGNED_SHORT: return VTK_UNSIGNED_SHORT;
    case AVM_LEGACY_INT: return VTK_INT;
    case AVM_LEGACY_UNSIGNED_INT: return VTK_UNSIGNED_INT;
    case AVM_LEGACY_LONG: return VTK_LONG;
    case AVM_LEGACY_UNSIGNED_LONG: return VTK_UNSIGNED_LONG;
    case AVM_LEGACY_INT64: return VTK_TYPE_INT64;
    case AVM_LEGACY_UINT64: return VTK_TYPE_UINT64;
    case AVM_LEGACY_FLOAT: return VTK_FLOAT;
    case AVM_LEGACY_DOUBLE: return VTK_DOUBLE;
    case AVM_LEGACY_ID_TYPE: return VTK_ID_TYPE;
    case AVM_LEGACY_STRING: return VTK_STRING;
  }
  return VTK_DOUBLE;
}

vtkSmartPointer<vtkAbstractArray> make_array(const AvmLegacyArray& a) {
  const vtkIdType n = (vtkIdType)a.tuples * a.components;
  if (a.type == AVM_LEGACY_STRING) {
    auto s = vtkSmartPointer<vtkStringArray>::New();
    s->SetNumberOfComponents(a.components);
    s->SetNumberOfValues(n);
    for (vtkIdType i = 0; i < n; ++i) s->SetValue(i, a.strings[i]);
    s->SetName(a.name);
    return s;
  }
  vtkSmartPointer<vtkDataArray> d = vtkSmartPointer<vtkDataArray>::Take(vtkDataArray::CreateDataArray(vtk_type(a.type)));
  d->SetNumberOfComponents(a.components);
  d->SetNumberOfTuples((vtkIdType)a.tuples);
  for (vtkIdType i = 0; i < n; ++i) d->SetComponent(i / a.components, (int)(i % a.components), a.values[i]);
  d->SetName(a.name);
  return d;
}

void add_arrays(const AvmLegacyArrays& list, vtkFieldData* fd, vtkDataSetAttributes* dsa) {
  for (size_t i = 0; i < list.count; ++i) {
    const AvmLegacyArray& a = list.items[i];
    vtkSmartPointer<vtkAbstractArray> array = make_array(a);
    int attribute = -1;
    switch (a.attribute) {
      case AVM_LEGACY_ATTR_SCALARS: attribute = vtkDataSetAttributes::SCALARS; break;
      case AVM_LEGACY_ATTR_VECTORS: attribute = vtkDataSetAttributes::VECTORS; break;
      case AVM_LEGACY_ATTR_NORMALS: attribute = vtkDataSetAttributes::NORMALS; break;
      case AVM_LEGACY_ATTR_TCOORDS: attribute = vtkDataSetAttributes::TCOORDS; break;
      case AVM_LEGACY_ATTR_TENSORS: attribute = vtkDataSetAttributes::TENSORS; break;
      case AVM_LEGACY_ATTR_GLOBAL_IDS: attribute = vtkDataSetAttributes::GLOBALIDS; break;
      case AVM_LEGACY_ATTR_PEDIGREE_IDS: attribute = vtkDataSetAttributes::PEDIGREEIDS; break;
      case AVM_LEGACY_ATTR_EDGE_FLAGS: attribute = vtkDataSetAttributes::EDGEFLAG; break;
      case AVM_LEGACY_ATTR_NONE: break;
    }
    // As vtkDataReader: the first array of each attribute kind becomes that attribute.
    if (dsa && attribute >= 0 && !dsa->GetAbstractAttribute(attribute) &&
        dsa->SetAttribute(array, attribute) >= 0)
      continue;
    fd->AddArray(array);
  }
}

vtkSmartPointer<vtkCellArray> make_cells(const AvmLegacyCells& c) {
  auto cells = vtkSmartPointer<vtkCellArray>::New();
  if (!c.n_cells) return cells;
  vtkNew<vtkIdTypeArray> offsets, conn;
  const uint64_t n_conn = (uint64_t)c.offsets[c.n_cells];
  offsets->SetNumberOfValues((vtkIdType)c.n_cells + 1);
  conn->SetNumberOfValues((vtkIdType)n_conn);
  for (uint64_t i = 0; i <= c.n_cells; ++i) offsets->SetValue((vtkIdType)i, (vtkIdType)c.offsets[i]);
  for (uint64_t i = 0; i < n_conn; ++i) conn->SetValue((vtkIdType)i, (vtkIdType)c.conn[i]);
  cells->SetData(offsets, conn);
  return cells;
}

}  // namespace

AvmStatus read_legacy_dataset(AvmContext* ctx, const char* path, int accept, vtkSmartPointer<vtkDataSet>& out) {
  AvmLegacyData d;
  std::unique_ptr<AvmLegacyData, void (*)(AvmLegacyData*)> guard(&d, avm_vtk_legacy_free);
  AvmStatus st = avm_vtk_legacy_read(ctx, path, accept, &d);
  if (st != AVM_OK) return st;
  vtkNew<vtkPoints> points;
  points->SetDataTypeToDouble();
  points->SetNumberOfPoints((vtkIdType)d.n_points);
  for (uint64_t i = 0; i < d.n_points; ++i)
    points->SetPoint((vtkIdType)i, d.points[3 * i], d.points[3 * i + 1], d.points[3 * i + 2]);
  vtkSmartPointer<vtkDataSet> ds;
  if (d.kind == AVM_LEGACY_POLYDATA) {
    auto poly = vtkSmartPointer<vtkPolyData>::New();
    poly->SetPoints(points);
    if (d.verts.present) poly->SetVerts(make_cells(d.verts));
    if (d.lines.present) poly->SetLines(make_cells(d.lines));
    if (d.polys.present) poly->SetPolys(make_cells(d.polys));
    if (d.strips.present) poly->SetStrips(make_cells(d.strips));
    ds = poly;
  } else {
    auto grid = vtkSmartPointer<vtkUnstructuredGrid>::New();
    grid->SetPoints(points);
    if (d.cells.present) {
      vtkNew<vtkUnsignedCharArray> types;
      types->SetNumberOfValues((vtkIdType)d.n_cell_types);
      for (uint64_t i = 0; i < d.n_cell_types; ++i) types->SetValue((vtkIdType)i, (unsigned char)d.cell_types[i]);
      grid->SetCells(types, make_cells(d.cells));
    }
    ds = grid;
  }
  add_arrays(d.field, ds->GetFieldData(), nullptr);
  add_arrays(d.point_data, ds->GetPointData(), ds->GetPointData());
  add_arrays(d.cell_data, ds->GetCellData(), ds->GetCellData());
  out = ds;
  return AVM_OK;
}

}  // namespace avm_vtk
