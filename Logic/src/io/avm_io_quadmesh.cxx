// Structured quad meshes to and from VTK XML polydata (.vtp), legacy VTK (.vtk) and VTK XML
// unstructured grids (.vtu), with the template's component grids, node sets and landmarks
// stored as field data so that node and cell ids survive ParaView and Slicer round trips.
//
// Arrays (names are the file format; readers of other tools may rely on them):
//   point data NodeId (int32, 0..n-1)         cell data ComponentId (int32)
//   field ComponentNames (string, one per distinct component id present, ascending ids)
//   field ComponentGrids (int32 x 6: component, first_node, first_cell, nu, nv, periodic_u)
//   field NodeSetNames (string), NodeSetOffsets (int32, n_sets+1 prefix offsets), NodeSetIds (int32)
//   field LandmarkNames (string), LandmarkNodeIds (int32)
#include <cmath>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include <vtkCellArray.h>
#include <vtkCellData.h>
#include <vtkCellType.h>
#include <vtkCellTypes.h>
#include <vtkDataArray.h>
#include <vtkDataSet.h>
#include <vtkFieldData.h>
#include <vtkIdList.h>
#include <vtkIntArray.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkPolyDataWriter.h>
#include <vtkStringArray.h>
#include <vtkUnstructuredGrid.h>
#include <vtkXMLPolyDataReader.h>
#include <vtkXMLPolyDataWriter.h>
#include <vtkXMLReader.h>
#include <vtkXMLUnstructuredGridReader.h>
#include <vtkXMLUnstructuredGridWriter.h>

#include "avm/avm_io.h"
#include "avm_vtk_legacy.h"
#include "avm_io_vtk_util.h"
#include "avm_io_legacy.h"
#include "avm_io_xml_check.h"

namespace {

using avm_vtk::VtkMessages;

// ------------------------------------------------------------------ writing

vtkSmartPointer<vtkIntArray> int_array(const char* name, int components, const std::vector<int32_t>& values) {
  auto a = vtkSmartPointer<vtkIntArray>::New();
  a->SetName(name);
  a->SetNumberOfComponents(components);
  a->SetNumberOfTuples((vtkIdType)(values.size() / (size_t)components));
  for (size_t i = 0; i < values.size(); ++i) a->SetValue((vtkIdType)i, values[i]);
  return a;
}

vtkSmartPointer<vtkStringArray> string_array(const char* name, const std::vector<std::string>& values) {
  auto a = vtkSmartPointer<vtkStringArray>::New();
  a->SetName(name);
  a->SetNumberOfValues((vtkIdType)values.size());
  for (size_t i = 0; i < values.size(); ++i) a->SetValue((vtkIdType)i, values[i]);
  return a;
}

std::string component_label(int32_t id) {
  const char* name = avm_component_name(id);
  return name ? std::string(name) : "component" + std::to_string(id);
}

std::set<int32_t> distinct_components(const int32_t* component, size_t n) {
  return std::set<int32_t>(component, component + n);
}

void add_point_and_cell_arrays(vtkDataSet* ds, const AvmQuadMesh* mesh) {
  const size_t n_points = avm_quadmesh_point_count(mesh), n_quads = avm_quadmesh_quad_count(mesh);
  std::vector<int32_t> node_ids(n_points);
  for (size_t i = 0; i < n_points; ++i) node_ids[i] = (int32_t)i;
  const int32_t* comp = avm_quadmesh_components(mesh);
  ds->GetPointData()->AddArray(int_array("NodeId", 1, node_ids));
  ds->GetCellData()->AddArray(int_array("ComponentId", 1, std::vector<int32_t>(comp, comp + n_quads)));
}

void add_component_arrays(vtkFieldData* fd, const AvmQuadMesh* mesh) {
  std::vector<std::string> names;
  for (int32_t id : distinct_components(avm_quadmesh_components(mesh), avm_quadmesh_quad_count(mesh)))
    names.push_back(component_label(id));
  fd->AddArray(string_array("ComponentNames", names));
  if (avm_quadmesh_grid_count(mesh) == 0) return;  // empty arrays are left out: not every reader keeps them
  std::vector<int32_t> grids;
  for (size_t g = 0; g < avm_quadmesh_grid_count(mesh); ++g) {
    const AvmComponentGrid* grid = avm_quadmesh_grid(mesh, g);
    grids.insert(grids.end(), {grid->component, grid->first_node, grid->first_cell, grid->nu, grid->nv, grid->periodic_u});
  }
  fd->AddArray(int_array("ComponentGrids", 6, grids));
}

void add_node_set_arrays(vtkFieldData* fd, const AvmQuadMesh* mesh) {
  if (avm_quadmesh_node_set_count(mesh) == 0) return;
  std::vector<std::string> names;
  std::vector<int32_t> offsets{0}, ids;
  for (size_t s = 0; s < avm_quadmesh_node_set_count(mesh); ++s) {
    size_t count = 0;
    const int32_t* set_ids = nullptr;
    names.push_back(avm_quadmesh_node_set(mesh, s, &count, &set_ids));
    ids.insert(ids.end(), set_ids, set_ids + count);
    offsets.push_back((int32_t)ids.size());
  }
  fd->AddArray(string_array("NodeSetNames", names));
  fd->AddArray(int_array("NodeSetOffsets", 1, offsets));
  fd->AddArray(int_array("NodeSetIds", 1, ids));
}

void add_landmark_arrays(vtkFieldData* fd, const AvmQuadMesh* mesh) {
  if (avm_quadmesh_landmark_count(mesh) == 0) return;
  std::vector<std::string> names;
  std::vector<int32_t> nodes;
  for (size_t l = 0; l < avm_quadmesh_landmark_count(mesh); ++l) {
    int32_t node = -1;
    names.push_back(avm_quadmesh_landmark(mesh, l, &node));
    nodes.push_back(node);
  }
  fd->AddArray(string_array("LandmarkNames", names));
  fd->AddArray(int_array("LandmarkNodeIds", 1, nodes));
}

vtkSmartPointer<vtkPoints> mesh_points(const AvmQuadMesh* mesh) {
  const size_t n = avm_quadmesh_point_count(mesh);
  const double* xyz = avm_quadmesh_points(mesh);
  auto points = vtkSmartPointer<vtkPoints>::New();
  points->SetDataTypeToDouble();
  points->SetNumberOfPoints((vtkIdType)n);
  for (size_t i = 0; i < n; ++i) points->SetPoint((vtkIdType)i, xyz + 3 * i);
  return points;
}

vtkSmartPointer<vtkCellArray> mesh_quads(const AvmQuadMesh* mesh) {
  const size_t n = avm_quadmesh_quad_count(mesh);
  const int32_t* quads = avm_quadmesh_quads(mesh);
  auto cells = vtkSmartPointer<vtkCellArray>::New();
  cells->AllocateExact((vtkIdType)n, (vtkIdType)(4 * n));
  for (size_t c = 0; c < n; ++c) {
    vtkIdType ids[4] = {quads[4 * c], quads[4 * c + 1], quads[4 * c + 2], quads[4 * c + 3]};
    cells->InsertNextCell(4, ids);
  }
  return cells;
}

void add_mesh_arrays(vtkDataSet* ds, const AvmQuadMesh* mesh) {
  add_point_and_cell_arrays(ds, mesh);
  add_component_arrays(ds->GetFieldData(), mesh);
  add_node_set_arrays(ds->GetFieldData(), mesh);
  add_landmark_arrays(ds->GetFieldData(), mesh);
}

vtkSmartPointer<vtkPolyData> to_polydata(const AvmQuadMesh* mesh) {
  auto poly = vtkSmartPointer<vtkPolyData>::New();
  poly->SetPoints(mesh_points(mesh));
  poly->SetPolys(mesh_quads(mesh));
  add_mesh_arrays(poly, mesh);
  return poly;
}

vtkSmartPointer<vtkUnstructuredGrid> to_unstructured_grid(const AvmQuadMesh* mesh) {
  auto grid = vtkSmartPointer<vtkUnstructuredGrid>::New();
  grid->SetPoints(mesh_points(mesh));
  grid->SetCells(VTK_QUAD, mesh_quads(mesh));
  add_mesh_arrays(grid, mesh);
  return grid;
}

// XML writers: raw appended binary, zlib. Nothing in VTK's XML output depends on time or
// addresses, so the same mesh gives the same bytes.
template <class Writer>
void configure_xml_writer(Writer* writer) {
  writer->SetDataModeToAppended();
  writer->EncodeAppendedDataOff();
  writer->SetCompressorTypeToZLib();
  writer->SetHeaderTypeToUInt64();
}

AvmStatus write_quadmesh(AvmContext* ctx, const AvmQuadMesh* mesh, const char* path) {
  if (!mesh) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "%s: NULL quad mesh", path);
  VtkMessages messages;
  if (avm_path_has_suffix(path, ".vtp")) {
    vtkNew<vtkXMLPolyDataWriter> writer;
    messages.watch(writer);
    configure_xml_writer(writer.Get());
    writer->SetInputData(to_polydata(mesh));
    return avm_vtk::write_atomically(ctx, path, writer.Get(), messages);
  }
  if (avm_path_has_suffix(path, ".vtu")) {
    vtkNew<vtkXMLUnstructuredGridWriter> writer;
    messages.watch(writer);
    configure_xml_writer(writer.Get());
    writer->SetInputData(to_unstructured_grid(mesh));
    return avm_vtk::write_atomically(ctx, path, writer.Get(), messages);
  }
  if (avm_path_has_suffix(path, ".vtk")) {
    vtkNew<vtkPolyDataWriter> writer;
    messages.watch(writer);
    writer->SetFileTypeToBinary();  // binary keeps doubles exact
    writer->SetInputData(to_polydata(mesh));
    return avm_vtk::write_atomically(ctx, path, writer.Get(), messages);
  }
  return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "%s: unsupported output format (expected .vtp .vtk or .vtu)", path);
}

// ------------------------------------------------------------------ reading

AvmStatus read_dataset(AvmContext* ctx, const char* path, VtkMessages& messages, vtkSmartPointer<vtkDataSet>& ds) {
  vtkSmartPointer<vtkDataObject> data;
  if (avm_path_has_suffix(path, ".vtp") || avm_path_has_suffix(path, ".vtu")) {
    vtkSmartPointer<vtkXMLReader> reader;
    if (avm_path_has_suffix(path, ".vtp")) reader = vtkSmartPointer<vtkXMLPolyDataReader>::New();
    else reader = vtkSmartPointer<vtkXMLUnstructuredGridReader>::New();
    messages.watch(reader);
    reader->SetFileName(path);
    reader->Update();
    data = reader->GetOutputDataObject(0);
  } else {  // legacy .vtk: parsed by the library itself, never by VTK's legacy readers
    AvmStatus st = avm_vtk::read_legacy_dataset(ctx, path, AVM_LEGACY_POLYDATA | AVM_LEGACY_UNSTRUCTURED_GRID, ds);
    if (st != AVM_OK) return st;
    data = ds;
  }
  if (messages.has_error())
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: %s", path, messages.describe("the file could not be read").c_str());
  ds = vtkDataSet::SafeDownCast(data);
  if (!vtkPolyData::SafeDownCast(ds) && !vtkUnstructuredGrid::SafeDownCast(ds))
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: holds %s, not polydata or an unstructured grid", path,
                    data ? data->GetClassName() : "no dataset");
  if (ds->GetNumberOfPoints() == 0 || ds->GetNumberOfCells() == 0)
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: the mesh is empty (%lld points, %lld cells)", path,
                    (long long)ds->GetNumberOfPoints(), (long long)ds->GetNumberOfCells());
  return AVM_OK;
}

AvmStatus check_size(AvmContext* ctx, const char* path, vtkDataSet* ds) {
  AvmLimits lim = avm_context_limits(ctx);
  if ((uint64_t)ds->GetNumberOfPoints() > lim.max_mesh_points || (uint64_t)ds->GetNumberOfCells() > lim.max_mesh_cells)
    return avm_fail(ctx, AVM_ERR_LIMIT,
                    "%s: %lld points and %lld cells exceed the limits of %llu points and %llu cells "
                    "(raise AvmLimits.max_mesh_points / max_mesh_cells)",
                    path, (long long)ds->GetNumberOfPoints(), (long long)ds->GetNumberOfCells(),
                    (unsigned long long)lim.max_mesh_points, (unsigned long long)lim.max_mesh_cells);
  return AVM_OK;
}

AvmStatus extract_quads(AvmContext* ctx, const char* path, vtkDataSet* ds, std::vector<int32_t>& quads) {
  const vtkIdType n = ds->GetNumberOfCells();
  quads.resize(4 * (size_t)n);
  vtkNew<vtkIdList> ids;
  for (vtkIdType c = 0; c < n; ++c) {
    int type = ds->GetCellType(c);
    if (type != VTK_QUAD)
      return avm_fail(ctx, AVM_ERR_FORMAT, "%s: cell %lld is a %s, but a quad mesh may hold only quads", path,
                      (long long)c, vtkCellTypes::GetClassNameFromTypeId(type));
    ds->GetCellPoints(c, ids);
    for (int k = 0; k < 4; ++k) quads[4 * (size_t)c + k] = (int32_t)ids->GetId(k);
  }
  return AVM_OK;
}

// Values of an integer-valued array of `components` components, refusing anything else.
AvmStatus int_values(AvmContext* ctx, const char* path, vtkAbstractArray* array, const char* name, int components,
                     std::vector<int32_t>& out) {
  vtkDataArray* a = vtkDataArray::SafeDownCast(array);
  if (!a || a->GetNumberOfComponents() != components)
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: array %s must be numeric with %d component%s", path, name, components,
                    components == 1 ? "" : "s");
  const vtkIdType n = a->GetNumberOfValues();
  out.resize((size_t)n);
  for (vtkIdType i = 0; i < n; ++i) {
    double v = a->GetComponent(i / components, (int)(i % components));
    if (!(v == std::floor(v)) || v < -2147483648.0 || v > 2147483647.0)
      return avm_fail(ctx, AVM_ERR_FORMAT, "%s: array %s value %lld (%g) is not a 32-bit integer", path, name,
                      (long long)i, v);
    out[(size_t)i] = (int32_t)v;
  }
  return AVM_OK;
}

AvmStatus string_values(AvmContext* ctx, const char* path, vtkAbstractArray* array, const char* name,
                        std::vector<std::string>& out) {
  vtkStringArray* a = vtkStringArray::SafeDownCast(array);
  if (!a) return avm_fail(ctx, AVM_ERR_FORMAT, "%s: array %s must be a string array", path, name);
  out.resize((size_t)a->GetNumberOfValues());
  for (vtkIdType i = 0; i < a->GetNumberOfValues(); ++i) out[(size_t)i] = a->GetValue(i);
  return AVM_OK;
}

// NodeId (when present) must still be 0..n-1: otherwise a filter reordered the points and
// every stored node id (sets, landmarks, grids) would point at the wrong node.
AvmStatus check_node_ids(AvmContext* ctx, const char* path, vtkDataSet* ds) {
  vtkAbstractArray* array = ds->GetPointData()->GetAbstractArray("NodeId");
  if (!array) return AVM_OK;
  std::vector<int32_t> ids;
  AvmStatus st = int_values(ctx, path, array, "NodeId", 1, ids);
  if (st != AVM_OK) return st;
  for (size_t i = 0; i < ids.size(); ++i)
    if (ids[i] != (int32_t)i)
      return avm_fail(ctx, AVM_ERR_FORMAT,
                      "%s: point %zu has NodeId %d: the points were reordered since the mesh was written", path, i,
                      ids[i]);
  return AVM_OK;
}

AvmStatus read_components(AvmContext* ctx, const char* path, vtkDataSet* ds, std::vector<int32_t>& component) {
  vtkAbstractArray* array = ds->GetCellData()->GetAbstractArray("ComponentId");
  if (!array) return AVM_OK;  // component 0 everywhere
  AvmStatus st = int_values(ctx, path, array, "ComponentId", 1, component);
  if (st != AVM_OK) return st;
  if (component.size() != (size_t)ds->GetNumberOfCells())
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: ComponentId has %zu values for %lld cells", path, component.size(),
                    (long long)ds->GetNumberOfCells());
  return AVM_OK;
}

// ComponentNames are labels for people; only their count is checked against the ids.
AvmStatus check_component_names(AvmContext* ctx, const char* path, vtkFieldData* fd, const AvmQuadMesh* mesh) {
  vtkAbstractArray* array = fd->GetAbstractArray("ComponentNames");
  if (!array) return AVM_OK;
  std::vector<std::string> names;
  AvmStatus st = string_values(ctx, path, array, "ComponentNames", names);
  if (st != AVM_OK) return st;
  size_t distinct = distinct_components(avm_quadmesh_components(mesh), avm_quadmesh_quad_count(mesh)).size();
  if (names.size() != distinct)
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: ComponentNames has %zu names but the cells use %zu component ids", path,
                    names.size(), distinct);
  return AVM_OK;
}

AvmStatus read_grids(AvmContext* ctx, const char* path, vtkFieldData* fd, AvmQuadMesh* mesh) {
  vtkAbstractArray* array = fd->GetAbstractArray("ComponentGrids");
  if (!array) return AVM_OK;
  std::vector<int32_t> v;
  AvmStatus st = int_values(ctx, path, array, "ComponentGrids", 6, v);
  if (st != AVM_OK) return st;
  for (size_t g = 0; g + 6 <= v.size(); g += 6) {
    AvmComponentGrid grid = {v[g], v[g + 1], v[g + 2], v[g + 3], v[g + 4], v[g + 5]};
    if (avm_quadmesh_find_grid(mesh, grid.component))
      return avm_fail(ctx, AVM_ERR_FORMAT, "%s: ComponentGrids describes component %d twice", path, grid.component);
    if (avm_quadmesh_set_grid(ctx, mesh, &grid) != AVM_OK) return avm_vtk::prefix_with_path(ctx, path);
  }
  return AVM_OK;
}

// Names, offsets and ids come together or not at all: one without the others is a damaged file.
AvmStatus require_all_or_none(AvmContext* ctx, const char* path, vtkFieldData* fd, std::initializer_list<const char*> names,
                              bool& present) {
  int found = 0;
  for (const char* n : names) found += fd->GetAbstractArray(n) != nullptr;
  present = found > 0;
  if (found == 0 || found == (int)names.size()) return AVM_OK;
  std::string list;
  for (const char* n : names) list += (list.empty() ? "" : ", ") + std::string(n);
  return avm_fail(ctx, AVM_ERR_FORMAT, "%s: field data must hold all of %s or none of them", path, list.c_str());
}

AvmStatus check_offsets(AvmContext* ctx, const char* path, const std::vector<int32_t>& offsets, size_t n_sets,
                        size_t n_ids) {
  if (offsets.size() != n_sets + 1)
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: NodeSetOffsets has %zu values for %zu node sets (expected %zu)", path,
                    offsets.size(), n_sets, n_sets + 1);
  if (offsets[0] != 0 || (size_t)offsets[n_sets] != n_ids)
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: NodeSetOffsets must run from 0 to %zu (the NodeSetIds count), not %d to %d",
                    path, n_ids, offsets[0], offsets[n_sets]);
  for (size_t s = 0; s < n_sets; ++s)
    if (offsets[s + 1] < offsets[s])
      return avm_fail(ctx, AVM_ERR_FORMAT, "%s: NodeSetOffsets decrease at node set %zu (%d then %d)", path, s,
                      offsets[s], offsets[s + 1]);
  return AVM_OK;
}

AvmStatus read_node_sets(AvmContext* ctx, const char* path, vtkFieldData* fd, AvmQuadMesh* mesh) {
  bool present = false;
  AvmStatus st = require_all_or_none(ctx, path, fd, {"NodeSetNames", "NodeSetOffsets", "NodeSetIds"}, present);
  if (st != AVM_OK || !present) return st;
  std::vector<std::string> names;
  std::vector<int32_t> offsets, ids;
  if ((st = string_values(ctx, path, fd->GetAbstractArray("NodeSetNames"), "NodeSetNames", names)) != AVM_OK) return st;
  if ((st = int_values(ctx, path, fd->GetAbstractArray("NodeSetOffsets"), "NodeSetOffsets", 1, offsets)) != AVM_OK) return st;
  if ((st = int_values(ctx, path, fd->GetAbstractArray("NodeSetIds"), "NodeSetIds", 1, ids)) != AVM_OK) return st;
  if ((st = check_offsets(ctx, path, offsets, names.size(), ids.size())) != AVM_OK) return st;
  for (size_t s = 0; s < names.size(); ++s) {
    if (avm_quadmesh_find_node_set(mesh, names[s].c_str(), nullptr))
      return avm_fail(ctx, AVM_ERR_FORMAT, "%s: node set %s appears twice", path, names[s].c_str());
    size_t count = (size_t)(offsets[s + 1] - offsets[s]);
    if (avm_quadmesh_add_node_set(ctx, mesh, names[s].c_str(), count, ids.data() + offsets[s]) != AVM_OK)
      return avm_vtk::prefix_with_path(ctx, path);
  }
  return AVM_OK;
}

AvmStatus read_landmarks(AvmContext* ctx, const char* path, vtkFieldData* fd, AvmQuadMesh* mesh) {
  bool present = false;
  AvmStatus st = require_all_or_none(ctx, path, fd, {"LandmarkNames", "LandmarkNodeIds"}, present);
  if (st != AVM_OK || !present) return st;
  std::vector<std::string> names;
  std::vector<int32_t> nodes;
  if ((st = string_values(ctx, path, fd->GetAbstractArray("LandmarkNames"), "LandmarkNames", names)) != AVM_OK) return st;
  if ((st = int_values(ctx, path, fd->GetAbstractArray("LandmarkNodeIds"), "LandmarkNodeIds", 1, nodes)) != AVM_OK) return st;
  if (names.size() != nodes.size())
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: %zu LandmarkNames but %zu LandmarkNodeIds", path, names.size(), nodes.size());
  for (size_t l = 0; l < names.size(); ++l) {
    if (avm_quadmesh_find_landmark(mesh, names[l].c_str()) >= 0)
      return avm_fail(ctx, AVM_ERR_FORMAT, "%s: landmark %s appears twice", path, names[l].c_str());
    if (avm_quadmesh_set_landmark(ctx, mesh, names[l].c_str(), nodes[l]) != AVM_OK)
      return avm_vtk::prefix_with_path(ctx, path);
  }
  return AVM_OK;
}

AvmStatus create_mesh(AvmContext* ctx, const char* path, vtkDataSet* ds, AvmQuadMesh** mesh) {
  std::vector<int32_t> quads, component;
  AvmStatus st = extract_quads(ctx, path, ds, quads);
  if (st == AVM_OK) st = read_components(ctx, path, ds, component);
  if (st == AVM_OK) st = check_node_ids(ctx, path, ds);
  if (st != AVM_OK) return st;
  const vtkIdType n_points = ds->GetNumberOfPoints();
  std::vector<double> xyz(3 * (size_t)n_points);
  for (vtkIdType i = 0; i < n_points; ++i) ds->GetPoint(i, &xyz[3 * (size_t)i]);
  *mesh = avm_quadmesh_create(ctx, (size_t)n_points, xyz.data(), quads.size() / 4, quads.data(),
                              component.empty() ? nullptr : component.data());
  return *mesh ? AVM_OK : avm_vtk::prefix_with_path(ctx, path);
}

AvmStatus read_quadmesh(AvmContext* ctx, const char* path, AvmQuadMesh** out) {
  if (!avm_path_has_suffix(path, ".vtp") && !avm_path_has_suffix(path, ".vtk") && !avm_path_has_suffix(path, ".vtu"))
    return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "%s: unsupported quad mesh format (expected .vtp .vtk or .vtu)", path);
  AvmStatus st = avm_vtk::check_readable_file(ctx, path);
  if (st != AVM_OK) return st;
  // Sizes the file declares are checked against the limits before VTK allocates them.
  if (!avm_path_has_suffix(path, ".vtk") && (st = avm_vtk::check_vtk_xml(ctx, path)) != AVM_OK) return st;
  VtkMessages messages;
  vtkSmartPointer<vtkDataSet> ds;
  if ((st = read_dataset(ctx, path, messages, ds)) != AVM_OK) return st;
  if ((st = check_size(ctx, path, ds)) != AVM_OK) return st;
  AvmQuadMesh* created = nullptr;
  if ((st = create_mesh(ctx, path, ds, &created)) != AVM_OK) return st;
  std::unique_ptr<AvmQuadMesh, void (*)(AvmQuadMesh*)> mesh(created, avm_quadmesh_destroy);
  vtkFieldData* fd = ds->GetFieldData();
  if ((st = check_component_names(ctx, path, fd, mesh.get())) != AVM_OK) return st;
  if ((st = read_grids(ctx, path, fd, mesh.get())) != AVM_OK) return st;
  if ((st = read_node_sets(ctx, path, fd, mesh.get())) != AVM_OK) return st;
  if ((st = read_landmarks(ctx, path, fd, mesh.get())) != AVM_OK) return st;
  *out = mesh.release();
  return AVM_OK;
}

}  // namespace

extern "C" AvmStatus avm_quadmesh_read(AvmContext* ctx, const char* path, AvmQuadMesh** out) {
  if (!out) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "quadmesh_read: NULL output pointer");
  *out = nullptr;
  if (!path || !*path) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "quadmesh_read: no path given");
  return avm_vtk::guarded(ctx, path, [&] { return read_quadmesh(ctx, path, out); }, true);
}

extern "C" AvmStatus avm_quadmesh_write(AvmContext* ctx, const AvmQuadMesh* mesh, const char* path) {
  if (!path || !*path) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "quadmesh_write: no path given");
  return avm_vtk::guarded(ctx, path, [&] { return write_quadmesh(ctx, mesh, path); });
}
