// Triangle surfaces from and to STL, OBJ, PLY, legacy VTK and VTK XML polydata, through
// VTK's readers and writers (see avm_io.h for the contract).
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include <vtkAlgorithm.h>
#include <vtkCellArray.h>
#include <vtkCellArrayIterator.h>
#include <vtkIdList.h>
#include <vtkIdTypeArray.h>
#include <vtkNew.h>
#include <vtkOBJReader.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkPolyDataWriter.h>
#include <vtkSTLReader.h>
#include <vtkSTLWriter.h>
#include <vtkTriangleFilter.h>
#include <vtkXMLPolyDataReader.h>
#include <vtkXMLPolyDataWriter.h>

#include "avm/avm_io.h"
#include "avm_ply.h"
#include "avm_vtk_legacy.h"
#include "avm_io_vtk_util.h"
#include "avm_io_legacy.h"
#include "avm_io_xml_check.h"

namespace {

using avm_vtk::VtkMessages;

enum class SurfaceFormat { Stl, Obj, Ply, LegacyVtk, Vtp, Unknown };

SurfaceFormat surface_format(const char* path) {
  if (avm_path_has_suffix(path, ".stl")) return SurfaceFormat::Stl;
  if (avm_path_has_suffix(path, ".obj")) return SurfaceFormat::Obj;
  if (avm_path_has_suffix(path, ".ply")) return SurfaceFormat::Ply;
  if (avm_path_has_suffix(path, ".vtk")) return SurfaceFormat::LegacyVtk;
  if (avm_path_has_suffix(path, ".vtp")) return SurfaceFormat::Vtp;
  return SurfaceFormat::Unknown;
}

// Runs a polydata reader; returns its output or nullptr when VTK reported an error.
template <class Reader>
vtkSmartPointer<vtkPolyData> run_reader(const char* path, VtkMessages& messages) {
  vtkNew<Reader> reader;
  messages.watch(reader);
  reader->SetFileName(path);
  reader->Update();
  if (messages.has_error()) return nullptr;
  return vtkSmartPointer<vtkPolyData>(reader->GetOutput());
}

// Legacy .vtk files are parsed by the library itself (avm_io_legacy.h), never by VTK's
// legacy readers; only POLYDATA is a surface (other dataset types are refused by name).
AvmStatus read_legacy_polydata(AvmContext* ctx, const char* path, vtkSmartPointer<vtkPolyData>& poly) {
  vtkSmartPointer<vtkDataSet> ds;
  AvmStatus st = avm_vtk::read_legacy_dataset(ctx, path, AVM_LEGACY_POLYDATA, ds);
  if (st != AVM_OK) return st;
  poly = vtkPolyData::SafeDownCast(ds);
  if (!poly) return avm_fail(ctx, AVM_ERR_INTERNAL, "%s: legacy VTK file did not give polydata", path);
  return AVM_OK;
}

// PLY files are parsed by the library itself (avm_ply.h), never by vtkPLYReader: its faces
// become the polygons of a vtkPolyData.
AvmStatus read_ply(AvmContext* ctx, const char* path, vtkSmartPointer<vtkPolyData>& poly) {
  AvmPlyMesh m;
  std::unique_ptr<AvmPlyMesh, void (*)(AvmPlyMesh*)> guard(&m, avm_ply_free);
  AvmStatus st = avm_ply_read(ctx, path, &m);
  if (st != AVM_OK) return st;
  vtkNew<vtkPoints> points;
  points->SetDataTypeToDouble();
  points->SetNumberOfPoints((vtkIdType)m.n_vertices);
  for (uint64_t i = 0; i < m.n_vertices; ++i) points->SetPoint((vtkIdType)i, &m.xyz[3 * i]);
  vtkNew<vtkCellArray> polys;
  if (m.n_faces) {
    vtkNew<vtkIdTypeArray> offsets, conn;
    offsets->SetNumberOfValues((vtkIdType)m.n_faces + 1);
    for (uint64_t f = 0; f <= m.n_faces; ++f) offsets->SetValue((vtkIdType)f, (vtkIdType)m.offsets[f]);
    conn->SetNumberOfValues((vtkIdType)m.offsets[m.n_faces]);
    for (int64_t k = 0; k < m.offsets[m.n_faces]; ++k) conn->SetValue((vtkIdType)k, (vtkIdType)m.conn[k]);
    polys->SetData(offsets, conn);
  }
  poly = vtkSmartPointer<vtkPolyData>::New();
  poly->SetPoints(points);
  poly->SetPolys(polys);
  return AVM_OK;
}

AvmStatus read_polydata(AvmContext* ctx, const char* path, SurfaceFormat format, VtkMessages& messages,
                        vtkSmartPointer<vtkPolyData>& poly) {
  switch (format) {
    case SurfaceFormat::Stl: poly = run_reader<vtkSTLReader>(path, messages); break;
    case SurfaceFormat::Obj: poly = run_reader<vtkOBJReader>(path, messages); break;
    case SurfaceFormat::Ply: return read_ply(ctx, path, poly);
    case SurfaceFormat::Vtp: poly = run_reader<vtkXMLPolyDataReader>(path, messages); break;
    case SurfaceFormat::LegacyVtk: return read_legacy_polydata(ctx, path, poly);
    case SurfaceFormat::Unknown: break;
  }
  if (!poly)
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: %s", path, messages.describe("the file could not be read").c_str());
  return AVM_OK;
}

// Polygons and strips become triangles; lines and vertices are dropped (not a surface). Only the
// geometry goes through (a surface is points and triangles): vtkOBJReader 9.1 gives a file with
// lines and faces a GroupIds cell array of one value per face, while the cells are numbered lines
// first, and vtkTriangleFilter copies cell data unchecked (a heap over-read valgrind found reading
// a face and a line in test_io_surface).
vtkSmartPointer<vtkPolyData> triangulate(vtkPolyData* poly) {
  vtkNew<vtkPolyData> geometry;
  geometry->SetPoints(poly->GetPoints());
  if (poly->GetPolys()) geometry->SetPolys(poly->GetPolys());
  if (poly->GetStrips()) geometry->SetStrips(poly->GetStrips());
  vtkNew<vtkTriangleFilter> filter;
  filter->SetInputData(geometry);
  filter->PassLinesOff();
  filter->PassVertsOff();
  filter->Update();
  return vtkSmartPointer<vtkPolyData>(filter->GetOutput());
}

AvmStatus to_surface(AvmContext* ctx, const char* path, vtkPolyData* tri, AvmSurface** out) {
  const vtkIdType n_points = tri->GetNumberOfPoints();
  vtkCellArray* polys = tri->GetPolys();
  const vtkIdType n_tris = polys ? polys->GetNumberOfCells() : 0;
  if (n_points == 0 || n_tris == 0)
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: contains no triangles (%lld points, %lld triangles)", path,
                    (long long)n_points, (long long)n_tris);
  AvmLimits lim = avm_context_limits(ctx);
  if ((uint64_t)n_points > lim.max_mesh_points || (uint64_t)n_tris > lim.max_mesh_cells)
    return avm_fail(ctx, AVM_ERR_LIMIT,
                    "%s: %lld points and %lld triangles exceed the limits of %llu points and %llu cells "
                    "(raise AvmLimits.max_mesh_points / max_mesh_cells)",
                    path, (long long)n_points, (long long)n_tris, (unsigned long long)lim.max_mesh_points,
                    (unsigned long long)lim.max_mesh_cells);
  std::vector<double> xyz(3 * (size_t)n_points);
  for (vtkIdType i = 0; i < n_points; ++i) tri->GetPoint(i, &xyz[3 * (size_t)i]);
  std::vector<int32_t> ids;
  ids.reserve(3 * (size_t)n_tris);
  vtkNew<vtkIdList> cell;
  polys->InitTraversal();
  while (polys->GetNextCell(cell)) {
    if (cell->GetNumberOfIds() != 3) continue;  // the triangle filter leaves none, but be safe
    for (int k = 0; k < 3; ++k) ids.push_back((int32_t)cell->GetId(k));
  }
  *out = avm_surface_create(ctx, (size_t)n_points, xyz.data(), ids.size() / 3, ids.data());
  return *out ? AVM_OK : avm_vtk::prefix_with_path(ctx, path);
}

// VTK 9.1's vtkSTLReader reads a truncated binary STL without complaint (it returns the
// triangles it found) and allocates what its triangle count says, so the size is checked
// against the count first. vtkSTLReader picks binary or ASCII by the bytes, not by
// "solid": binary when at least 5% of the first 256 bytes are not text (vtksys
// DetectFileType), so the same rule is used here (a "solid" file with binary bytes in it
// was read as binary and asked for 6 GB: found by fuzz_surface).
AvmStatus check_binary_stl_size(AvmContext* ctx, const char* path) {
  FILE* f = fopen(path, "rb");
  if (!f) return avm_fail(ctx, AVM_ERR_IO, "%s: cannot open: %s", path, strerror(errno));
  unsigned char head[256];
  size_t got = fread(head, 1, sizeof head, f);
  fseek(f, 0, SEEK_END);
  long long size = ftell(f);
  fclose(f);
  size_t text = 0;
  for (size_t i = 0; i < got; ++i)
    text += (head[i] >= 0x20 && head[i] <= 0x7f) || head[i] == '\n' || head[i] == '\r' || head[i] == '\t';
  bool binary = got > 0 && (double)(got - text) / (double)got >= 0.05;
  if (!binary) return AVM_OK;  // read as ASCII
  if (got < 84)
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: too short (%lld bytes) to be a binary STL file", path, size);
  uint32_t count = (uint32_t)head[80] | (uint32_t)head[81] << 8 | (uint32_t)head[82] << 16 | (uint32_t)head[83] << 24;
  long long expected = 84 + 50 * (long long)count;
  if (size < expected)
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: binary STL of %u triangles needs %lld bytes but has %lld: it is truncated",
                    path, count, expected, size);
  AvmLimits lim = avm_context_limits(ctx);
  if ((uint64_t)count > lim.max_mesh_cells || 3 * (uint64_t)count > lim.max_mesh_points)
    return avm_fail(ctx, AVM_ERR_LIMIT,
                    "%s: binary STL of %u triangles (%llu points) exceeds the limits of %llu cells / %llu points "
                    "(raise AvmLimits.max_mesh_cells / max_mesh_points)",
                    path, count, 3 * (unsigned long long)count, (unsigned long long)lim.max_mesh_cells,
                    (unsigned long long)lim.max_mesh_points);
  return AVM_OK;
}


// vtkOBJReader reads a coordinate it cannot parse ("nan", "1.0.0") as 0 without a word.
AvmStatus check_obj_vertices(AvmContext* ctx, const char* path) {
  FILE* f = fopen(path, "rb");
  if (!f) return avm_fail(ctx, AVM_ERR_IO, "%s: cannot open: %s", path, strerror(errno));
  char line[512];
  long long number = 0;
  AvmStatus st = AVM_OK;
  long long nv = 0, nt = 0, nn = 0;
  while (st == AVM_OK && fgets(line, sizeof line, f)) {
    ++number;
    if (line[0] == 'v' && line[1] == 't') ++nt;
    if (line[0] == 'v' && line[1] == 'n') ++nn;
    if (line[0] == 'f' && isspace((unsigned char)line[1])) {  // vtkOBJReader splits words at any isspace()
      // Each corner is v, v/t, v//n or v/t/n, the same form throughout the face, with ids
      // of what came before: vtkOBJReader crashed on "f 1/ 2 99" (found by fuzz_surface).
      int form = -1;
      for (char* t = strtok(line + 2, " \t\r\n\v\f"); t && st == AVM_OK; t = strtok(nullptr, " \t\r\n\v\f")) {
        const long long limit[3] = {nv, nt, nn};
        int parts = 0, this_form = 0;
        char* q = t;
        bool ok = true;
        for (; parts < 3; ++parts) {
          char* end = nullptr;
          long long v = strtoll(q, &end, 10);
          bool empty = end == q;
          if (!empty) {
            this_form |= 1 << parts;
            ok = ok && v != 0 && (v > 0 ? v <= limit[parts] : -v <= limit[parts]);
          } else if (parts != 1) {
            ok = false;  // only the texture index may be left out ("v//n")
          }
          q = end;
          if (*q != '/') break;
          ++q;
        }
        ok = ok && *q == '\0' && (this_form & 1) && (parts != 1 || (this_form & 2));
        if (ok && form >= 0 && this_form != form) ok = false;
        form = this_form;
        if (!ok)
          st = avm_fail(ctx, AVM_ERR_FORMAT,
                        "%s: line %lld: face corner '%.20s' is not v, v/t, v//n or v/t/n with ids in range "
                        "(%lld vertices, %lld texture and %lld normal coordinates so far), the same form each corner",
                        path, number, t, nv, nt, nn);
      }
      continue;
    }
    if (line[0] != 'v' || !isspace((unsigned char)line[1])) continue;
    ++nv;
    char* p = line + 2;
    for (int k = 0; k < 3 && st == AVM_OK; ++k) {
      char* end = nullptr;
      double x = strtod(p, &end);
      if (end == p || !std::isfinite(x) || (*end && !isspace((unsigned char)*end)))
        st = avm_fail(ctx, AVM_ERR_FORMAT, "%s: line %lld: vertex coordinate %d is not a finite number", path, number, k + 1);
      p = end;
    }
  }
  fclose(f);
  return st;
}

// Whatever reader produced the polydata, no cell may use a point it does not have before a
// filter runs on it: vtkTriangleFilter reads the points of every cell unchecked (an OBJ face
// split at vertical tabs gave ids of no point: SEGV, found by fuzz_surface; Testing/Data/bad/surface).
AvmStatus check_cell_ids(AvmContext* ctx, const char* path, vtkPolyData* poly) {
  const vtkIdType n = poly->GetNumberOfPoints();
  vtkCellArray* lists[4] = {poly->GetVerts(), poly->GetLines(), poly->GetPolys(), poly->GetStrips()};
  for (vtkCellArray* cells : lists) {
    if (!cells) continue;
    auto it = vtk::TakeSmartPointer(cells->NewIterator());
    vtkIdType c = 0;
    for (it->GoToFirstCell(); !it->IsDoneWithTraversal(); it->GoToNextCell(), ++c) {
      vtkIdType npts = 0;
      const vtkIdType* pts = nullptr;
      it->GetCurrentCell(npts, pts);
      for (vtkIdType k = 0; k < npts; ++k)
        if (pts[k] < 0 || pts[k] >= n)
          return avm_fail(ctx, AVM_ERR_FORMAT, "%s: cell %lld uses point %lld but the file has %lld points", path,
                          (long long)c, (long long)pts[k], (long long)n);
    }
  }
  return AVM_OK;
}

AvmStatus read_surface(AvmContext* ctx, const char* path, AvmSurface** out) {
  SurfaceFormat format = surface_format(path);
  if (format == SurfaceFormat::Unknown)
    return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT,
                    "%s: unsupported surface format (expected .stl .obj .ply .vtk or .vtp)", path);
  AvmStatus st = avm_vtk::check_readable_file(ctx, path);
  if (st != AVM_OK) return st;
  if (format == SurfaceFormat::Stl && (st = check_binary_stl_size(ctx, path)) != AVM_OK) return st;
  if (format == SurfaceFormat::Obj && (st = check_obj_vertices(ctx, path)) != AVM_OK) return st;
  if (format == SurfaceFormat::Vtp && (st = avm_vtk::check_vtk_xml(ctx, path)) != AVM_OK) return st;
  VtkMessages messages;
  vtkSmartPointer<vtkPolyData> poly;
  st = read_polydata(ctx, path, format, messages, poly);
  if (st == AVM_OK) st = check_cell_ids(ctx, path, poly);
  if (st != AVM_OK) return st;
  vtkSmartPointer<vtkPolyData> tri = triangulate(poly);
  if (messages.has_error())
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: %s", path, messages.describe("cannot triangulate").c_str());
  return to_surface(ctx, path, tri, out);
}

vtkSmartPointer<vtkPolyData> to_polydata(const AvmSurface* surface) {
  const size_t n_points = avm_surface_point_count(surface), n_tris = avm_surface_triangle_count(surface);
  const double* xyz = avm_surface_points(surface);
  const int32_t* tris = avm_surface_triangles(surface);
  vtkNew<vtkPoints> points;
  points->SetDataTypeToDouble();
  points->SetNumberOfPoints((vtkIdType)n_points);
  for (size_t i = 0; i < n_points; ++i) points->SetPoint((vtkIdType)i, xyz + 3 * i);
  vtkNew<vtkCellArray> cells;
  cells->AllocateExact((vtkIdType)n_tris, (vtkIdType)(3 * n_tris));
  for (size_t t = 0; t < n_tris; ++t) {
    vtkIdType ids[3] = {tris[3 * t], tris[3 * t + 1], tris[3 * t + 2]};
    cells->InsertNextCell(3, ids);
  }
  auto poly = vtkSmartPointer<vtkPolyData>::New();
  poly->SetPoints(points);
  poly->SetPolys(cells);
  return poly;
}

AvmStatus write_surface(AvmContext* ctx, const AvmSurface* surface, const char* path) {
  if (!surface) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "%s: NULL surface", path);
  VtkMessages messages;
  vtkSmartPointer<vtkPolyData> poly = to_polydata(surface);
  if (avm_path_has_suffix(path, ".vtp")) {
    vtkNew<vtkXMLPolyDataWriter> writer;
    messages.watch(writer);
    writer->SetInputData(poly);
    writer->SetDataModeToAppended();
    writer->EncodeAppendedDataOff();  // raw binary: smaller and faster than base64
    writer->SetCompressorTypeToZLib();
    return avm_vtk::write_atomically(ctx, path, writer.Get(), messages);
  }
  if (avm_path_has_suffix(path, ".vtk")) {
    vtkNew<vtkPolyDataWriter> writer;
    messages.watch(writer);
    writer->SetInputData(poly);
    writer->SetFileTypeToBinary();
    return avm_vtk::write_atomically(ctx, path, writer.Get(), messages);
  }
  if (avm_path_has_suffix(path, ".stl")) {
    vtkNew<vtkSTLWriter> writer;
    messages.watch(writer);
    writer->SetInputData(poly);
    writer->SetFileTypeToBinary();
    return avm_vtk::write_atomically(ctx, path, writer.Get(), messages);
  }
  return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "%s: unsupported output format (expected .vtp .vtk or .stl)", path);
}

}  // namespace

extern "C" AvmStatus avm_surface_read(AvmContext* ctx, const char* path, AvmSurface** out) {
  if (!out) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "surface_read: NULL output pointer");
  *out = nullptr;
  if (!path || !*path) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "surface_read: no path given");
  return avm_vtk::guarded(ctx, path, [&] { return read_surface(ctx, path, out); }, true);
}

extern "C" AvmStatus avm_surface_write(AvmContext* ctx, const AvmSurface* surface, const char* path) {
  if (!path || !*path) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "surface_write: no path given");
  return avm_vtk::guarded(ctx, path, [&] { return write_surface(ctx, surface, path); });
}
