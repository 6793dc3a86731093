// MetaImage volumes (.mha, .mhd) through vtkMetaImageReader (avm_io.h): the direction from the
// header's TransformMatrix, the header and data file checked first.
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <set>
#include <string>
#include <vector>

#include <sys/stat.h>

#include <vtkAbstractArray.h>
#include <vtkImageData.h>
#include <vtkInformation.h>
#include <vtkMetaImageReader.h>
#include <vtkNew.h>
#include <vtkStreamingDemandDrivenPipeline.h>

#include "avm_io_volume_internal.h"
#include "avm_vec3.h"

namespace avm_volume_io {

// MetaImage's TransformMatrix lists the direction of each index axis in turn (ITK writes
// row ii = direction of axis ii), i.e. the transpose of our row-major direction matrix.
static AvmStatus metaimage_direction(AvmContext* ctx, const char* path, double direction[9]) {
  std::vector<std::string> lines;
  AvmStatus st = read_header_lines(ctx, path, "ElementDataFile", lines);
  if (st != AVM_OK) return st;
  for (const std::string& line : lines) {
    size_t eq = line.find('=');
    if (eq == std::string::npos) continue;
    std::string key = trim(line.substr(0, eq));
    if (key == "ElementDataFile") break;
    if (key != "TransformMatrix" && key != "Rotation" && key != "Orientation") continue;
    std::vector<double> m = parse_numbers(line.substr(eq + 1));
    if (m.size() != 9 || !avm_all_finite(m.data(), 9))
      return avm_fail(ctx, AVM_ERR_FORMAT, "%s: %s must hold 9 finite numbers for a 3D image", path, key.c_str());
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) direction[3 * r + c] = m[3 * c + r];
  }
  return AVM_OK;
}

// MetaIO reports a missing or short data file on std::cerr and goes on; check it first.
static AvmStatus check_metaimage_data(AvmContext* ctx, const char* path, vtkMetaImageReader* reader) {
  std::vector<std::string> lines;
  AvmStatus st = read_header_lines(ctx, path, "ElementDataFile", lines);
  if (st != AVM_OK) return st;
  std::string data_file;
  bool compressed = false;
  unsigned long long header_bytes = 0;
  // MetaIO reads a header it cannot follow and leaks what it allocated for it (found by
  // fuzz_volume: binary bytes and a repeated ObjectType), so the header must be text,
  // one "Key = Value" per line, each key once, ending with ElementDataFile.
  std::set<std::string> keys;
  for (size_t n = 0; n < lines.size(); ++n) {
    const std::string& line = lines[n];
    for (unsigned char ch : line)
      if ((ch < 0x20 && ch != '\t') || ch == 0x7f)
        return avm_fail(ctx, AVM_ERR_FORMAT, "%s: MetaImage header line %zu holds a binary byte (0x%02x)", path, n + 1,
                        ch);
    size_t eq = line.find('=');
    std::string key = trim(line.substr(0, eq == std::string::npos ? line.size() : eq));
    bool word = !key.empty();
    for (unsigned char ch : key) word = word && (isalnum(ch) || ch == '_');
    if (eq == std::string::npos || !word)
      return avm_fail(ctx, AVM_ERR_FORMAT, "%s: MetaImage header line %zu '%.40s' is not 'Key = Value'", path, n + 1,
                      line.c_str());
    if (!keys.insert(key).second)
      return avm_fail(ctx, AVM_ERR_FORMAT, "%s: MetaImage header key %.40s appears twice", path, key.c_str());
  }
  if (lines.empty() || trim(lines.back().substr(0, lines.back().find('='))) != "ElementDataFile")
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: the MetaImage header has no ElementDataFile line", path);
  for (const std::string& line : lines) {
    header_bytes += line.size() + 1;
    size_t eq = line.find('=');
    if (eq == std::string::npos) continue;
    std::string key = trim(line.substr(0, eq)), value = trim(line.substr(eq + 1));
    if (key == "CompressedData") compressed = value == "True" || value == "true";
    if (key == "ElementDataFile") data_file = value;
  }
  if (data_file.empty() || data_file == "LIST" || data_file.find('%') != std::string::npos) return AVM_OK;
  std::string file = path;
  unsigned long long offset = header_bytes;
  if (data_file != "LOCAL") {
    offset = 0;
    if (data_file[0] == '/') {
      file = data_file;
    } else {
      size_t slash = file.rfind('/');
      file = (slash == std::string::npos ? std::string() : file.substr(0, slash + 1)) + data_file;
    }
    struct stat sb;
    if (stat(file.c_str(), &sb) != 0)
      return avm_fail(ctx, AVM_ERR_IO, "%s: cannot open its data file %s: %s", path, file.c_str(), strerror(errno));
  }
  if (compressed) return AVM_OK;
  reader->UpdateInformation();
  int extent[6];
  reader->GetOutputInformation(0)->Get(vtkStreamingDemandDrivenPipeline::WHOLE_EXTENT(), extent);
  if ((st = check_extent(ctx, path, extent)) != AVM_OK) return st;
  unsigned long long voxels = 1;
  for (int k = 0; k < 3; ++k) voxels *= (unsigned long long)(extent[2 * k + 1] - extent[2 * k] + 1);
  return check_raw_data_size(ctx, path, file.c_str(), offset,
                             voxels * (unsigned long long)reader->GetNumberOfScalarComponents() *
                                 (unsigned long long)vtkAbstractArray::GetDataTypeSize(reader->GetDataScalarType()));
}

AvmStatus read_metaimage(AvmContext* ctx, const char* path, AvmVolume** out) {
  Geometry g;
  AvmStatus st = metaimage_direction(ctx, path, g.direction);
  if (st != AVM_OK) return st;
  VtkMessages messages;
  vtkNew<vtkMetaImageReader> reader;
  messages.watch(reader);
  reader->SetFileName(path);
  if ((st = check_metaimage_data(ctx, path, reader)) != AVM_OK) return st;
  if ((st = run_image_reader(ctx, path, reader, messages)) != AVM_OK) return st;
  vtkImageData* image = reader->GetOutput();
  if (image->GetNumberOfScalarComponents() != 1)
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: has %d values per voxel; a scalar volume is expected", path,
                    image->GetNumberOfScalarComponents());
  dims_from_image(image, g);
  image->GetSpacing(g.spacing);
  image->GetOrigin(g.origin);
  return make_volume(ctx, path, g, image, VoxelMapping(), out);
}

}  // namespace avm_volume_io
