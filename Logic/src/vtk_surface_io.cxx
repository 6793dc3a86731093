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
#include <vtkIdList.h>
#include <vtkNew.h>
#include <vtkOBJReader.h>
#include <vtkPLYReader.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkPolyDataWriter.h>
#include <vtkSTLReader.h>
#include <vtkSTLWriter.h>
#include <vtkTriangleFilter.h>
#include <vtkXMLPolyDataReader.h>
#include <vtkXMLPolyDataWriter.h>

#include "avm/avm_io.h"
#include "avm_vtk_legacy.h"
#include "vtk_io_util.h"
#include "vtk_legacy_io.h"
#include "vtk_xml_check.h"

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

// Legacy .vtk files are parsed by the library itself (vtk_legacy_io.h), never by VTK's
// legacy readers; only POLYDATA is a surface (other dataset types are refused by name).
AvmStatus read_legacy_polydata(AvmContext* ctx, const char* path, vtkSmartPointer<vtkPolyData>& poly) {
  vtkSmartPointer<vtkDataSet> ds;
  AvmStatus st = avm_vtk::read_legacy_dataset(ctx, path, AVM_LEGACY_POLYDATA, ds);
  if (st != AVM_OK) return st;
  poly = vtkPolyData::SafeDownCast(ds);
  if (!poly) return avm_fail(ctx, AVM_ERR_INTERNAL, "%s: legacy VTK file did not give polydata", path);
  return AVM_OK;
}

AvmStatus read_polydata(AvmContext* ctx, const char* path, SurfaceFormat format, VtkMessages& messages,
                        vtkSmartPointer<vtkPolyData>& poly) {
  switch (format) {
    case SurfaceFormat::Stl: poly = run_reader<vtkSTLReader>(path, messages); break;
    case SurfaceFormat::Obj: poly = run_reader<vtkOBJReader>(path, messages); break;
    case SurfaceFormat::Ply: poly = run_reader<vtkPLYReader>(path, messages); break;
    case SurfaceFormat::Vtp: poly = run_reader<vtkXMLPolyDataReader>(path, messages); break;
    case SurfaceFormat::LegacyVtk: return read_legacy_polydata(ctx, path, poly);
    case SurfaceFormat::Unknown: break;
  }
  if (!poly)
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: %s", path, messages.describe("the file could not be read").c_str());
  return AVM_OK;
}

// Polygons and strips become triangles; lines and vertices are dropped (not a surface).
vtkSmartPointer<vtkPolyData> triangulate(vtkPolyData* poly) {
  vtkNew<vtkTriangleFilter> filter;
  filter->SetInputData(poly);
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

// VTK 9.1's vtkPLYReader trusts the header: a binary file shorter than its element counts
// promise corrupts the heap, a header without end_header crashes it, and an absurd vertex
// count throws from an allocation. So the header is read here first: it must end, each
// element count must be within the limits, and a binary body must hold at least the bytes
// its fixed-size properties need (lists count as their length field only).
// Size in bytes of a PLY scalar type name, 0 when the name is not a PLY type.
unsigned type_size_known(const char* t) {
  static const struct { const char* name; unsigned size; } types[] = {
      {"char", 1},  {"uchar", 1},  {"int8", 1},  {"uint8", 1},  {"short", 2},   {"ushort", 2},  {"int16", 2},
      {"uint16", 2}, {"int", 4},   {"uint", 4},  {"int32", 4}, {"uint32", 4},  {"float", 4},   {"float32", 4},
      {"double", 8}, {"float64", 8}};
  for (const auto& ty : types)
    if (strcmp(t, ty.name) == 0) return ty.size;
  return 0;
}

// One PLY property as the body walk needs it: a list's length field type and item size.
struct PlyProperty {
  bool list = false;
  std::string count_type;  // lists only
  unsigned size = 0;       // scalar size, or a list item's size
};
struct PlyElement {
  std::string name;
  unsigned long long count = 0;
  std::vector<PlyProperty> props;
};

// Value of a binary PLY scalar of the given type (a list's length field).
double ply_binary_value(const unsigned char* b, const std::string& type, bool big_endian) {
  unsigned size = type_size_known(type.c_str());
  unsigned char v[8] = {0};
  for (unsigned i = 0; i < size; ++i) v[i] = big_endian ? b[size - 1 - i] : b[i];
  bool is_unsigned = type[0] == 'u';
  if (type == "float" || type == "float32") { float f; memcpy(&f, v, 4); return f; }
  if (type == "double" || type == "float64") { double d; memcpy(&d, v, 8); return d; }
  if (size == 1) return is_unsigned ? (double)v[0] : (double)(int8_t)v[0];
  if (size == 2) { uint16_t u; memcpy(&u, v, 2); return is_unsigned ? (double)u : (double)(int16_t)u; }
  uint32_t u; memcpy(&u, v, 4);
  return is_unsigned ? (double)u : (double)(int32_t)u;
}

// vtkPLYReader reads every list's items without looking at how many words or bytes are
// left: an ASCII line with fewer numbers than its properties need dereferences a NULL
// word (segfault, found by fuzz_surface), a negative or huge list length asks for a
// huge allocation, and an ASCII line longer than its 4096-byte buffer is cut silently.
// So the body is walked here first: every element item must be complete.
AvmStatus check_ply_body(AvmContext* ctx, const char* path, FILE* f, const std::vector<PlyElement>& elements,
                         bool binary, bool big_endian, long long size) {
  const uint64_t max_list = avm_context_limits(ctx).max_mesh_points;
  long long line_number = 0;
  char line[4096];
  char* buffer = nullptr;
  size_t capacity = 0;
  std::unique_ptr<char, void (*)(void*)> owner(nullptr, free);
  for (const PlyElement& e : elements) {
    bool has_list = false;
    unsigned long long fixed = 0;
    for (const PlyProperty& p : e.props) {
      has_list = has_list || p.list;
      fixed += p.list ? 0 : p.size;
    }
    for (unsigned long long item = 0; item < e.count; ++item) {
      if (binary) {
        if (!has_list) {  // fixed size: the byte count was checked against the file size
          if (fseek(f, (long)(fixed * (e.count - item)), SEEK_CUR) != 0) return AVM_OK;
          break;
        }
        for (const PlyProperty& p : e.props) {
          unsigned char b[8];
          unsigned n = p.list ? type_size_known(p.count_type.c_str()) : p.size;
          if (fread(b, 1, n, f) != n)
            return avm_fail(ctx, AVM_ERR_FORMAT, "%s: binary PLY ends inside %s %llu of %llu: it is truncated", path,
                            e.name.c_str(), item, e.count);
          if (!p.list) continue;
          double len = ply_binary_value(b, p.count_type, big_endian);
          long long left = size - ftell(f);
          if (!(len >= 0))
            return avm_fail(ctx, AVM_ERR_FORMAT, "%s: binary PLY %s %llu has a list length of %g", path,
                            e.name.c_str(), item, len);
          if (len > (double)max_list)
            return avm_fail(ctx, AVM_ERR_LIMIT,
                            "%s: binary PLY %s %llu has a list of %.0f items, more than the limit of %llu "
                            "(raise AvmLimits.max_mesh_points)",
                            path, e.name.c_str(), item, len, (unsigned long long)max_list);
          if (len * p.size > (double)left)
            return avm_fail(ctx, AVM_ERR_FORMAT,
                            "%s: binary PLY %s %llu has a list of %.0f items (%.0f bytes) but %lld bytes are left: "
                            "it is truncated",
                            path, e.name.c_str(), item, len, len * p.size, left);
          if (fseek(f, (long)(len * p.size), SEEK_CUR) != 0)
            return avm_fail(ctx, AVM_ERR_FORMAT, "%s: binary PLY is truncated", path);
        }
        continue;
      }
      ++line_number;
      ssize_t got = getline(&buffer, &capacity, f);
      owner.release();
      owner.reset(buffer);
      if (got < 0)
        return avm_fail(ctx, AVM_ERR_FORMAT, "%s: ASCII PLY ends after %llu of %llu %s items: it is truncated", path,
                        item, e.count, e.name.c_str());
      if (got > 4000)
        return avm_fail(ctx, AVM_ERR_FORMAT, "%s: ASCII PLY body line %lld is longer than 4000 characters", path,
                        line_number);
      if (memchr(buffer, 0, (size_t)got))
        return avm_fail(ctx, AVM_ERR_FORMAT, "%s: ASCII PLY body line %lld holds a NUL byte", path, line_number);
      memcpy(line, buffer, (size_t)got + 1);
      std::vector<const char*> words;
      for (char* t = strtok(line, " \t\r\n\v\f"); t; t = strtok(nullptr, " \t\r\n\v\f")) words.push_back(t);
      size_t need = 0;
      for (const PlyProperty& p : e.props) {
        if (!p.list) {
          ++need;
          continue;
        }
        if (need >= words.size()) break;
        char* end = nullptr;
        double len = strtod(words[need], &end);
        if (end == words[need] || !(len >= 0) || len > (double)max_list)
          return avm_fail(ctx, AVM_ERR_FORMAT, "%s: ASCII PLY body line %lld: list length '%.20s' is not a count", path,
                          line_number, words[need]);
        need += 1 + (size_t)len;
      }
      if (words.size() < need)
        return avm_fail(ctx, AVM_ERR_FORMAT, "%s: ASCII PLY body line %lld (%s %llu) has %zu numbers but needs %zu",
                        path, line_number, e.name.c_str(), item, words.size(), need);
      // Every value is a number (vtkPLY rewrites "vertex_index" to "vertex_indices" in every
      // line it reads, cutting a line that holds it short: segfault, found by fuzz_surface).
      for (size_t k = 0; k < need; ++k) {
        char* end = nullptr;
        (void)strtod(words[k], &end);
        if (end == words[k] || *end)
          return avm_fail(ctx, AVM_ERR_FORMAT, "%s: ASCII PLY body line %lld: '%.20s' is not a number", path,
                          line_number, words[k]);
      }
    }
  }
  return AVM_OK;
}

AvmStatus check_ply_header(AvmContext* ctx, const char* path) {
  FILE* f = fopen(path, "rb");
  if (!f) return avm_fail(ctx, AVM_ERR_IO, "%s: cannot open: %s", path, strerror(errno));
  std::unique_ptr<FILE, int (*)(FILE*)> closer(f, fclose);
  std::string header;
  int c;
  bool ended = false;
  while ((c = fgetc(f)) != EOF && header.size() < (1u << 16)) {
    header += (char)c;
    if (c == '\n' && header.size() >= 11 &&
        (header.compare(header.size() - 11, 11, "end_header\n") == 0 ||
         (header.size() >= 12 && header.compare(header.size() - 12, 12, "end_header\r\n") == 0))) {
      ended = true;
      break;
    }
  }
  const long body_start = ftell(f);
  fseek(f, 0, SEEK_END);
  long long size = ftell(f);
  if (header.compare(0, 3, "ply") != 0) return avm_fail(ctx, AVM_ERR_FORMAT, "%s: not a PLY file (it does not start with \"ply\")", path);
  if (!ended) return avm_fail(ctx, AVM_ERR_FORMAT, "%s: the PLY header has no end_header line", path);
  for (size_t i = 0; i < header.size(); ++i) {
    unsigned char ch = (unsigned char)header[i];
    if ((ch < 0x20 && ch != '\n' && ch != '\r' && ch != '\t') || ch >= 0x7f)  // vtkPLYReader crashes on these (fuzz_surface)
      return avm_fail(ctx, AVM_ERR_FORMAT, "%s: the PLY header holds a binary byte (0x%02x) at offset %zu", path, ch, i);
  }
  AvmLimits lim = avm_context_limits(ctx);
  bool binary = header.find("format binary") != std::string::npos;
  bool big_endian = header.find("format binary_big_endian") != std::string::npos;
  unsigned long long need = 0, count = 0, per_item = 0;
  auto type_size = [](const std::string& t) -> unsigned {
    if (t == "char" || t == "uchar" || t == "int8" || t == "uint8") return 1;
    if (t == "short" || t == "ushort" || t == "int16" || t == "uint16") return 2;
    if (t == "double" || t == "float64") return 8;
    return 4;
  };
  std::vector<PlyElement> elements;
  size_t pos = 0;
  bool seen_element = false, seen_vertex = false;
  while (pos < header.size()) {
    size_t eol = header.find('\n', pos);
    std::string line = header.substr(pos, eol - pos);
    pos = eol == std::string::npos ? header.size() : eol + 1;
    if (line.size() > 1000)  // vtkPLY's line buffer is 4096 bytes and its word fix-up writes past a full one
      return avm_fail(ctx, AVM_ERR_FORMAT, "%s: PLY header line of %zu characters (at most 1000)", path, line.size());
    char word[32] = "", a[32] = "", b[32] = "";
    if (sscanf(line.c_str(), "%31s %31s %31s", word, a, b) < 1) continue;
    // vtkPLYReader crashes on a header it cannot follow (e.g. properties of no element,
    // found by fuzz_surface), so only the keywords of the PLY format are accepted.
    static const char* const keywords[] = {"ply", "format", "comment", "obj_info", "element", "property", "end_header"};
    bool known = false;
    for (const char* k : keywords) known = known || strcmp(word, k) == 0;
    if (!known) return avm_fail(ctx, AVM_ERR_FORMAT, "%s: PLY header line '%.40s' is not a PLY keyword", path, line.c_str());
    if (strcmp(word, "property") == 0 && !seen_element)
      return avm_fail(ctx, AVM_ERR_FORMAT, "%s: PLY header has a property before any element", path);
    if (strcmp(word, "property") == 0) {
      // "property <type> <name>" or "property list <count type> <item type> <name>"
      char c4[32] = "", c5[32] = "";
      int words = sscanf(line.c_str(), "%*31s %*31s %*31s %31s %31s", c4, c5) + 3 - (b[0] ? 0 : 1);
      bool list = strcmp(a, "list") == 0;
      if ((list && (words < 5 || !c4[0] || !c5[0] || type_size_known(b) == 0 || type_size_known(c4) == 0)) ||
          (!list && (!b[0] || type_size_known(a) == 0)))
        return avm_fail(ctx, AVM_ERR_FORMAT, "%s: PLY property line '%.60s' is malformed", path, line.c_str());
      PlyProperty p;
      p.list = list;
      if (list) {
        p.count_type = b;
        p.size = type_size_known(c4);
      } else {
        p.size = type_size_known(a);
      }
      elements.back().props.push_back(p);
    }
    if (strcmp(word, "element") == 0) {
      seen_element = true;
      seen_vertex = seen_vertex || strcmp(a, "vertex") == 0;
      need += count * per_item;
      char* end = nullptr;
      errno = 0;
      unsigned long long n = strtoull(b, &end, 10);
      if (!*b || *end || errno || b[0] == '-')
        return avm_fail(ctx, AVM_ERR_FORMAT, "%s: PLY element %s has count '%s', not a number", path, a, b);
      uint64_t limit = strcmp(a, "vertex") == 0 ? lim.max_mesh_points : lim.max_mesh_cells;
      if (n > limit)
        return avm_fail(ctx, AVM_ERR_LIMIT,
                        "%s: PLY element %s has %llu items, more than the limit of %llu (raise AvmLimits.%s)", path,
                        a, n, (unsigned long long)limit, strcmp(a, "vertex") == 0 ? "max_mesh_points" : "max_mesh_cells");
      count = n;
      per_item = 0;
      PlyElement e;
      e.name = a;
      e.count = n;
      elements.push_back(e);
    } else if (strcmp(word, "property") == 0) {
      per_item += type_size(a);  // "property list uchar int name": the uchar length field
    }
  }
  if (!seen_vertex) return avm_fail(ctx, AVM_ERR_FORMAT, "%s: the PLY header declares no vertex element", path);
  // vtkPLYReader reads a face element without a vertex_indices list through an unset
  // pointer (segfault, found by fuzz_surface), so faces must have one; vertices need x y z.
  {
    bool in_face = false, face_ok = true, face_seen = false, in_vertex = false;
    int xyz = 0;
    size_t at = 0;
    while (at < header.size()) {
      size_t eol = header.find('\n', at);
      std::string line = header.substr(at, eol - at);
      at = eol == std::string::npos ? header.size() : eol + 1;
      char w0[32] = "", w1[32] = "", w2[32] = "", w3[32] = "", w4[48] = "";
      int n = sscanf(line.c_str(), "%31s %31s %31s %31s %47s", w0, w1, w2, w3, w4);
      if (n >= 2 && strcmp(w0, "element") == 0) {
        if (in_face && !face_ok) break;
        in_face = strcmp(w1, "face") == 0;
        in_vertex = strcmp(w1, "vertex") == 0;
        if (in_face) face_seen = true, face_ok = false;
      } else if (n >= 3 && strcmp(w0, "property") == 0) {
        if (in_face && n >= 5 && strcmp(w1, "list") == 0 &&
            (strcmp(w4, "vertex_indices") == 0 || strcmp(w4, "vertex_index") == 0))
          face_ok = true;
        if (in_vertex && strcmp(w1, "list") != 0 && (!strcmp(w2, "x") || !strcmp(w2, "y") || !strcmp(w2, "z"))) ++xyz;
      }
    }
    if (face_seen && !face_ok)
      return avm_fail(ctx, AVM_ERR_FORMAT, "%s: the PLY face element has no 'property list ... vertex_indices'", path);
    if (xyz < 3)
      return avm_fail(ctx, AVM_ERR_FORMAT, "%s: the PLY vertex element lacks x, y and z properties", path);
  }
  need += count * per_item;
  unsigned long long have = (unsigned long long)size - header.size();
  if (binary && have < need)
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: binary PLY needs at least %llu bytes after its header but has %llu: it is truncated",
                    path, need, have);
  if (fseek(f, body_start, SEEK_SET) != 0) return avm_fail(ctx, AVM_ERR_IO, "%s: cannot seek", path);
  return check_ply_body(ctx, path, f, elements, binary, big_endian, size);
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
    if (line[0] == 'f' && (line[1] == ' ' || line[1] == '\t')) {
      // Each corner is v, v/t, v//n or v/t/n, the same form throughout the face, with ids
      // of what came before: vtkOBJReader crashed on "f 1/ 2 99" (found by fuzz_surface).
      int form = -1;
      for (char* t = strtok(line + 2, " \t\r\n"); t && st == AVM_OK; t = strtok(nullptr, " \t\r\n")) {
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
    if (line[0] != 'v' || (line[1] != ' ' && line[1] != '\t')) continue;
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

AvmStatus read_surface(AvmContext* ctx, const char* path, AvmSurface** out) {
  SurfaceFormat format = surface_format(path);
  if (format == SurfaceFormat::Unknown)
    return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT,
                    "%s: unsupported surface format (expected .stl .obj .ply .vtk or .vtp)", path);
  AvmStatus st = avm_vtk::check_readable_file(ctx, path);
  if (st != AVM_OK) return st;
  if (format == SurfaceFormat::Stl && (st = check_binary_stl_size(ctx, path)) != AVM_OK) return st;
  if (format == SurfaceFormat::Ply && (st = check_ply_header(ctx, path)) != AVM_OK) return st;
  if (format == SurfaceFormat::Obj && (st = check_obj_vertices(ctx, path)) != AVM_OK) return st;
  if (format == SurfaceFormat::Vtp && (st = avm_vtk::check_vtk_xml(ctx, path)) != AVM_OK) return st;
  VtkMessages messages;
  vtkSmartPointer<vtkPolyData> poly;
  st = read_polydata(ctx, path, format, messages, poly);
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
