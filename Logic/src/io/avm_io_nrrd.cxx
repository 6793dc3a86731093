// NRRD volumes (.nrrd, .nhdr) through vtkNrrdReader (avm_io.h): the geometry from "space",
// "space directions" and "space origin" parsed here; the header, the data file and gzip data
// checked first (VTK 9.1's reader crashes or hangs on some malformed files).
#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <set>
#include <string>
#include <vector>

#include <zlib.h>

#include <sys/stat.h>

#include <vtkAbstractArray.h>
#include <vtkInformation.h>
#include <vtkNew.h>
#include <vtkNrrdReader.h>
#include <vtkObjectFactory.h>
#include <vtkStreamingDemandDrivenPipeline.h>

#include "avm_io_volume_internal.h"
#include "avm_vec3.h"

namespace avm_volume_io {

struct NrrdHeader {
  long long dimension = -1;  // -1: the header has no "dimension" field
  std::vector<long long> sizes;
  std::string space;
  bool has_directions = false;
  std::vector<std::vector<double>> directions;  // empty vector: "none"
  std::vector<double> origin;
  std::vector<double> spacings;
  std::vector<std::string> kinds;
  std::string data_file;
  std::string encoding;
};

// "space directions: none (1,0,0) (0,1,0) (0,0,2.5)": one vector or "none" per axis.
static std::vector<std::vector<double>> parse_directions(const std::string& text) {
  std::vector<std::vector<double>> dirs;
  size_t p = 0;
  while ((p = text.find_first_not_of(" \t", p)) != std::string::npos) {
    if (text.compare(p, 4, "none") == 0) {
      dirs.emplace_back();
      p += 4;
      continue;
    }
    size_t close = text.find(')', p);
    if (text[p] != '(' || close == std::string::npos) {
      dirs.push_back({std::nan("")});  // malformed: rejected by the geometry check
      break;
    }
    dirs.push_back(parse_numbers(text.substr(p, close - p + 1)));
    p = close + 1;
  }
  return dirs;
}

static std::vector<std::string> split_words(const std::string& text) {
  std::vector<std::string> words;
  size_t p = 0;
  while ((p = text.find_first_not_of(" \t", p)) != std::string::npos) {
    size_t e = text.find_first_of(" \t", p);
    words.push_back(text.substr(p, e == std::string::npos ? std::string::npos : e - p));
    p = e;
  }
  return words;
}

static void apply_nrrd_field(const std::string& field, const std::string& value, NrrdHeader& h) {
  if (field == "sizes") {  // clamped so that absurd sizes reach the limit check intact
    for (double x : parse_numbers(value)) h.sizes.push_back((long long)std::max(-1.0, std::min(x, 1e15)));
  } else if (field == "space") {
    h.space = value;
  } else if (field == "space directions") {
    h.has_directions = true;
    h.directions = parse_directions(value);
  } else if (field == "space origin") {
    h.origin = parse_numbers(value);
  } else if (field == "spacings") {
    h.spacings = parse_numbers(value);
  } else if (field == "kinds") {
    h.kinds = split_words(value);
  } else if (field == "dimension") {
    char* end = nullptr;
    h.dimension = strtoll(value.c_str(), &end, 10);
    if (!end || *end) h.dimension = -2;
  } else if (field == "encoding") {
    h.encoding = value;
  } else if (field == "data file" || field == "datafile") {
    h.data_file = value;
  }
}

// VTK 9.1's NRRD reader loops forever on a header holding a NUL or other binary bytes, or on
// attached data with no blank line before it (both found by fuzz_volume): the header must be
// text and, when the data is attached, end with a blank line.
static AvmStatus check_nrrd_header_text(AvmContext* ctx, const char* path, bool attached) {
  FILE* f = fopen(path, "rb");
  if (!f) return avm_fail(ctx, AVM_ERR_IO, "%s: cannot open: %s", path, strerror(errno));
  std::string head(1 << 20, '\0');
  head.resize(fread(&head[0], 1, head.size(), f));
  fclose(f);
  size_t end = head.find("\n\n");
  size_t end_crlf = head.find("\n\r\n");
  if (end_crlf < end) end = end_crlf;
  if (end == std::string::npos) {
    if (attached)
      return avm_fail(ctx, AVM_ERR_FORMAT, "%s: the NRRD header has no blank line before its data (and no data file)", path);
    end = head.size();
  }
  for (size_t i = 0; i < end; ++i) {
    unsigned char c = (unsigned char)head[i];
    if (c < 0x20 && c != '\n' && c != '\r' && c != '\t')
      return avm_fail(ctx, AVM_ERR_FORMAT, "%s: the NRRD header holds a binary byte (0x%02x) at offset %zu", path, c, i);
  }
  return AVM_OK;
}

static AvmStatus parse_nrrd_header(AvmContext* ctx, const char* path, NrrdHeader& h) {
  std::vector<std::string> lines;
  AvmStatus st = read_header_lines(ctx, path, nullptr, lines);
  if (st != AVM_OK) return st;
  if (lines.empty() || lines[0].compare(0, 4, "NRRD") != 0)
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: not a NRRD file (it does not start with \"NRRD\")", path);
  // vtkNrrdReader parses a field it cannot read its own way: "sizes: ;4 64 64" with binary
  // bytes around it made it copy past its buffer (heap overflow, found by fuzz_volume). So
  // each line must be a comment, a "key:=value" pair or one "field: value" of ASCII text,
  // each field once, and the sizes whole numbers only.
  std::set<std::string> fields;
  for (size_t i = 1; i < lines.size(); ++i) {
    if (lines[i].empty() || lines[i][0] == '#') continue;
    if (h.data_file.rfind("LIST", 0) == 0) break;  // the file names that follow are not fields
    for (unsigned char c : lines[i])
      if (c >= 0x80 || (c < 0x20 && c != '\t'))
        return avm_fail(ctx, AVM_ERR_FORMAT, "%s: NRRD header line %zu holds a non-ASCII byte (0x%02x)", path, i + 1, c);
    size_t colon = lines[i].find(": ");
    size_t pair = lines[i].find(":=");
    if (pair != std::string::npos && (colon == std::string::npos || pair < colon)) continue;  // key:=value pairs
    if (colon == std::string::npos)
      return avm_fail(ctx, AVM_ERR_FORMAT, "%s: NRRD header line %zu '%.40s' is not 'field: value'", path, i + 1,
                      lines[i].c_str());
    std::string field = lines[i].substr(0, colon), value = trim(lines[i].substr(colon + 2));
    if (!fields.insert(field).second)
      return avm_fail(ctx, AVM_ERR_FORMAT, "%s: NRRD field '%.40s' appears twice", path, field.c_str());
    if (field == "sizes")
      for (char c : value)
        if (!isdigit((unsigned char)c) && c != ' ' && c != '\t' && c != '-')
          return avm_fail(ctx, AVM_ERR_FORMAT, "%s: NRRD sizes '%.40s' are not whole numbers", path, value.c_str());
    apply_nrrd_field(field, value, h);
  }
  // vtkNrrdReader crashes when the dimension is missing or disagrees with the sizes (fuzz_volume).
  if (h.dimension < 1 || h.dimension > 4 || (long long)h.sizes.size() != h.dimension)
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: the NRRD header's dimension (%s) and sizes (%zu values) disagree or are missing",
                    path, h.dimension >= 0 ? std::to_string(h.dimension).c_str() : "none", h.sizes.size());
  return check_nrrd_header_text(ctx, path, h.data_file.empty());
}

// Sign of LPS x and y per NRRD "space"; the scanner and 3D spaces have no anatomical
// meaning, and are taken as LPS as ITK does.
static AvmStatus nrrd_space_signs(AvmContext* ctx, const char* path, const std::string& space, double signs[2]) {
  std::string s = space;
  std::transform(s.begin(), s.end(), s.begin(), ::tolower);
  signs[0] = signs[1] = 1.0;
  if (s == "right-anterior-superior" || s == "ras") signs[0] = signs[1] = -1.0;
  else if (s == "left-anterior-superior" || s == "las") signs[1] = -1.0;
  else if (!(s.empty() || s == "left-posterior-superior" || s == "lps" || s == "scanner-xyz" ||
             s == "3d-right-handed" || s == "3d-left-handed"))
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: unsupported NRRD space \"%s\" (expected LPS, RAS, LAS or a 3D space)",
                    path, space.c_str());
  return AVM_OK;
}

static bool is_spatial_axis(const NrrdHeader& h, size_t axis) {
  if (h.has_directions) return axis < h.directions.size() && !h.directions[axis].empty();
  if (axis < h.kinds.size()) {  // "time", "list", "vector", colours...: not an axis of space
    const std::string& k = h.kinds[axis];
    return k == "domain" || k == "space" || k == "???" || k == "none";
  }
  return true;
}

// The scalar volume's axes: the spatial ones; any other axis must have a single sample.
static AvmStatus nrrd_spatial_axes(AvmContext* ctx, const char* path, const NrrdHeader& h, std::vector<size_t>& axes) {
  if (h.sizes.empty()) return avm_fail(ctx, AVM_ERR_FORMAT, "%s: NRRD header has no \"sizes\" field", path);
  for (size_t a = 0; a < h.sizes.size(); ++a) {
    if (is_spatial_axis(h, a)) axes.push_back(a);
    else if (h.sizes[a] != 1)
      return avm_fail(ctx, AVM_ERR_FORMAT, "%s: axis %zu holds %lld values per voxel; a scalar volume is expected",
                      path, a, h.sizes[a]);
  }
  if (axes.size() < 2 || axes.size() > 3)
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: %zu spatial axes; a 3D (or 2D) volume is expected", path, axes.size());
  return AVM_OK;
}

static AvmStatus nrrd_geometry(AvmContext* ctx, const char* path, const NrrdHeader& h, Geometry& g) {
  std::vector<size_t> axes;
  AvmStatus st = nrrd_spatial_axes(ctx, path, h, axes);
  if (st != AVM_OK) return st;
  double signs[2];
  if ((st = nrrd_space_signs(ctx, path, h.space, signs)) != AVM_OK) return st;
  long long dims[3] = {1, 1, 1};
  for (size_t k = 0; k < axes.size(); ++k) dims[k] = h.sizes[axes[k]];
  if ((st = check_dims(ctx, path, dims)) != AVM_OK) return st;  // before the sizes are narrowed
  double a[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1}, t[3] = {0, 0, 0};
  for (size_t k = 0; k < axes.size(); ++k) {
    g.dims[k] = (int32_t)dims[k];
    if (h.has_directions) {
      const std::vector<double>& d = h.directions[axes[k]];
      if (d.size() != 3 || !avm_all_finite(d.data(), 3))
        return avm_fail(ctx, AVM_ERR_FORMAT, "%s: space direction of axis %zu is not three finite numbers", path, axes[k]);
      for (int r = 0; r < 3; ++r) a[3 * r + k] = d[r];
    } else {
      double s = axes[k] < h.spacings.size() ? h.spacings[axes[k]] : 1.0;
      a[4 * k] = std::isfinite(s) && s > 0 ? s : 1.0;
    }
  }
  if (axes.size() == 2 && h.has_directions) {  // a single slice: its normal is the third axis
    double u[3] = {a[0], a[3], a[6]}, v[3] = {a[1], a[4], a[7]}, n[3];
    avm_cross3(u, v, n);
    double len = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    for (int r = 0; r < 3; ++r) a[3 * r + 2] = len > 0 ? n[r] / len : 0.0;
  }
  if (!h.origin.empty()) {
    if (h.origin.size() != 3 || !avm_all_finite(h.origin.data(), 3))
      return avm_fail(ctx, AVM_ERR_FORMAT, "%s: space origin is not three finite numbers", path);
    for (int r = 0; r < 3; ++r) t[r] = h.origin[r];
  }
  for (int r = 0; r < 2; ++r) {
    for (int c = 0; c < 3; ++c) a[3 * r + c] *= signs[r];
    t[r] *= signs[r];
  }
  geometry_from_affine(a, t, g);
  return AVM_OK;
}

// A detached header naming one data file that is missing is an IO fault, not a format one.
static AvmStatus check_nrrd_data_file(AvmContext* ctx, const char* path, const NrrdHeader& h) {
  if (h.data_file.empty() || h.data_file.rfind("LIST", 0) == 0 || split_words(h.data_file).size() >= 4) return AVM_OK;
  std::string file = h.data_file;
  if (file[0] != '/') {
    std::string dir = path;
    size_t slash = dir.rfind('/');
    file = (slash == std::string::npos ? std::string() : dir.substr(0, slash + 1)) + file;
  }
  struct stat sb;
  if (stat(file.c_str(), &sb) != 0)
    return avm_fail(ctx, AVM_ERR_IO, "%s: cannot open its data file %s: %s", path, file.c_str(), strerror(errno));
  if (S_ISDIR(sb.st_mode))
    return avm_fail(ctx, AVM_ERR_IO, "%s: its data file %s is a directory", path, file.c_str());
  return AVM_OK;
}

// vtkNrrdReader flips rows for "left-anterior-superior" and "3D-left-handed" spaces (its
// FileLowerLeft off), for raw encoding only; we keep the file's order for every space,
// since the geometry above is the file's.
class FileOrderNrrdReader : public vtkNrrdReader {
 public:
  vtkTypeMacro(FileOrderNrrdReader, vtkNrrdReader);
  static FileOrderNrrdReader* New();

 protected:
  FileOrderNrrdReader() = default;
  int ReadHeader(vtkCharArray* header) override {
    int ok = this->vtkNrrdReader::ReadHeader(header);
    this->FileLowerLeft = 1;
    return ok;
  }
};
vtkStandardNewMacro(FileOrderNrrdReader);

// VTK 9.1's NRRD reader loops forever on attached gzip data that is not a gzip stream (found
// by fuzz_volume), so the stream is inflated here first and must end cleanly.
static AvmStatus check_gzip_data(AvmContext* ctx, const char* path, unsigned long long offset) {
  FILE* f = fopen(path, "rb");
  if (!f) return avm_fail(ctx, AVM_ERR_IO, "%s: cannot open: %s", path, strerror(errno));
  if (fseek(f, (long)offset, SEEK_SET) != 0) {
    fclose(f);
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: the gzip data starts past the end of the file", path);
  }
  z_stream z{};
  if (inflateInit2(&z, 16 + MAX_WBITS) != Z_OK) {
    fclose(f);
    return avm_fail(ctx, AVM_ERR_NO_MEMORY, "%s: cannot start gzip decompression", path);
  }
  std::vector<unsigned char> in(1 << 16), out(1 << 16);
  int rc = Z_OK;
  while (rc == Z_OK) {
    if (z.avail_in == 0) {
      z.avail_in = (uInt)fread(in.data(), 1, in.size(), f);
      z.next_in = in.data();
      if (z.avail_in == 0) break;  // file ended before the stream did
    }
    z.next_out = out.data();
    z.avail_out = (uInt)out.size();
    rc = inflate(&z, Z_NO_FLUSH);
  }
  inflateEnd(&z);
  fclose(f);
  if (rc != Z_STREAM_END)
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: the gzip-encoded voxel data is %s", path,
                    rc == Z_OK || rc == Z_BUF_ERROR ? "truncated" : "corrupt (not a valid gzip stream)");
  return AVM_OK;
}

AvmStatus read_nrrd(AvmContext* ctx, const char* path, AvmVolume** out) {
  NrrdHeader h;
  AvmStatus st = parse_nrrd_header(ctx, path, h);
  if (st != AVM_OK) return st;
  Geometry g;
  if ((st = nrrd_geometry(ctx, path, h, g)) != AVM_OK) return st;
  if ((st = check_nrrd_data_file(ctx, path, h)) != AVM_OK) return st;
  VtkMessages messages;
  vtkNew<FileOrderNrrdReader> reader;
  messages.watch(reader);
  reader->SetFileName(path);
  reader->UpdateInformation();
  if (!messages.has_error() && h.data_file.empty() && (h.encoding == "raw" || h.encoding.empty())) {
    // VTK 9.1 reads attached raw data that is too short without complaint.
    int extent[6];
    reader->GetOutputInformation(0)->Get(vtkStreamingDemandDrivenPipeline::WHOLE_EXTENT(), extent);
    if ((st = check_extent(ctx, path, extent)) != AVM_OK) return st;
    unsigned long long voxels = 1;
    for (int k = 0; k < 3; ++k) voxels *= (unsigned long long)(extent[2 * k + 1] - extent[2 * k] + 1);
    st = check_raw_data_size(ctx, path, path, (unsigned long long)reader->GetHeaderSize(),
                             voxels * (unsigned long long)reader->GetNumberOfScalarComponents() *
                                 (unsigned long long)vtkAbstractArray::GetDataTypeSize(reader->GetDataScalarType()));
    if (st != AVM_OK) return st;
  }
  if (!messages.has_error() && h.data_file.empty() && (h.encoding == "gzip" || h.encoding == "gz") &&
      (st = check_gzip_data(ctx, path, (unsigned long long)reader->GetHeaderSize())) != AVM_OK)
    return st;
  if ((st = run_image_reader(ctx, path, reader, messages)) != AVM_OK) return st;
  // vtkNrrdReader may take a short first axis for vector components; the values are in
  // file order either way, and the header's sizes say how they form the volume.
  return make_volume(ctx, path, g, reader->GetOutput(), VoxelMapping(), out);
}

}  // namespace avm_volume_io
