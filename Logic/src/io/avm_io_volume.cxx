// CT volumes from NIfTI, NRRD, MetaImage and DICOM series, and to NIfTI, through VTK's image
// readers and writers (see avm_io.h for the contract): the entry points and what the format
// files (avm_io_nifti.cxx, avm_io_nrrd.cxx, avm_io_metaimage.cxx, avm_io_dicom.cxx) share.
//
// VTK's image readers give voxels but mostly not orientation: vtkImageData of VTK 9.1
// readers has spacing and origin only. So the geometry (LPS, as ITK and Slicer define it)
// is taken from each format's own header fields:
//   NIfTI  the raw header (sform if sform_code > 0, else qform, else pixdim), RAS -> LPS;
//   NRRD   "space directions", "space origin" and "space", parsed from the header text;
//   MHA    "TransformMatrix" parsed from the header text, Offset and spacing from VTK;
//   DICOM  ImageOrientationPatient and the ImagePositionPatient of the first and last slice.
// Where a VTK reader reorders voxels (NIfTI with qfac -1 reverses slices, DICOM flips rows)
// the copy into the AvmVolume undoes it, so that voxel (i,j,k) is the file's voxel (i,j,k).
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include <sys/stat.h>

#include <vtkDataArray.h>
#include <vtkInformation.h>
#include <vtkPointData.h>
#include <vtkStreamingDemandDrivenPipeline.h>
#include <vtkType.h>

#include "avm_io_volume_internal.h"

namespace avm_volume_io {

// ------------------------------------------------------------ limits and voxels

AvmStatus check_dims(AvmContext* ctx, const char* path, const long long dims[3]) {
  AvmLimits lim = avm_context_limits(ctx);
  for (int k = 0; k < 3; ++k)
    if (dims[k] <= 0)
      return avm_fail(ctx, AVM_ERR_FORMAT, "%s: image dimensions %lld x %lld x %lld: the image has no voxels", path,
                      dims[0], dims[1], dims[2]);
  bool too_wide = dims[0] > lim.max_image_dimension || dims[1] > lim.max_image_dimension ||
                  dims[2] > lim.max_image_dimension;
  // Past the width test each dimension is below 2^31, so dims[0] * dims[1] fits 64 bits; the
  // third factor is checked by division so that the product never overflows.
  if (too_wide || (uint64_t)dims[0] * (uint64_t)dims[1] > lim.max_image_voxels / (uint64_t)dims[2])
    return avm_fail(ctx, AVM_ERR_LIMIT,
                    "%s: image of %lld x %lld x %lld voxels exceeds the limits (%d per axis, %llu voxels); "
                    "raise AvmLimits.max_image_dimension / max_image_voxels with avm_context_set_limits() "
                    "to read it",
                    path, dims[0], dims[1], dims[2], lim.max_image_dimension,
                    (unsigned long long)lim.max_image_voxels);
  return AVM_OK;
}

AvmStatus check_extent(AvmContext* ctx, const char* path, const int extent[6]) {
  long long dims[3];
  for (int k = 0; k < 3; ++k) dims[k] = (long long)extent[2 * k + 1] - extent[2 * k] + 1;
  return check_dims(ctx, path, dims);
}

template <class T>
static void convert_voxels(const T* src, const int32_t dims[3], const VoxelMapping& map, float* dst) {
  const size_t nx = (size_t)dims[0], ny = (size_t)dims[1], nz = (size_t)dims[2];
  for (size_t k = 0; k < nz; ++k)
    for (size_t j = 0; j < ny; ++j) {
      size_t sk = map.reverse_k ? nz - 1 - k : k, sj = map.reverse_j ? ny - 1 - j : j;
      const T* row = src + (sk * ny + sj) * nx;
      float* out = dst + (k * ny + j) * nx;
      for (size_t i = 0; i < nx; ++i) out[i] = (float)((double)row[i] * map.slope + map.intercept);
    }
}

// Copies VTK's scalars (any numeric type, one value per voxel) into float voxels.
static AvmStatus copy_voxels(AvmContext* ctx, const char* path, vtkImageData* image, const VoxelMapping& map,
                      AvmVolume* volume) {
  vtkDataArray* scalars = image ? image->GetPointData()->GetScalars() : nullptr;
  int32_t dims[3];
  avm_volume_dims(volume, dims);
  const size_t n = (size_t)dims[0] * (size_t)dims[1] * (size_t)dims[2];
  if (!scalars) return avm_fail(ctx, AVM_ERR_FORMAT, "%s: the reader produced no voxel data", path);
  if ((size_t)scalars->GetNumberOfValues() != n)
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: %lld voxel values were read, %zu expected (%d x %d x %d)", path,
                    (long long)scalars->GetNumberOfValues(), n, dims[0], dims[1], dims[2]);
  float* dst = avm_volume_voxels(volume);
  switch (scalars->GetDataType()) {
    vtkTemplateMacro(convert_voxels(static_cast<const VTK_TT*>(scalars->GetVoidPointer(0)), dims, map, dst));
    default:
      return avm_fail(ctx, AVM_ERR_FORMAT, "%s: unsupported voxel type %s", path, scalars->GetDataTypeAsString());
  }
  for (size_t v = 0; v < n; ++v)
    if (!std::isfinite(dst[v]))
      return avm_fail(ctx, AVM_ERR_NUMERIC, "%s: voxel (%zu, %zu, %zu) is NaN or infinite", path, v % (size_t)dims[0],
                      (v / (size_t)dims[0]) % (size_t)dims[1], v / ((size_t)dims[0] * (size_t)dims[1]));
  return AVM_OK;
}

AvmStatus make_volume(AvmContext* ctx, const char* path, const Geometry& g, vtkImageData* image,
                      const VoxelMapping& map, AvmVolume** out) {
  AvmVolume* volume = avm_volume_create(ctx, g.dims, g.spacing, g.origin, g.direction);
  if (!volume) return avm_vtk::prefix_with_path(ctx, path);
  AvmStatus st = copy_voxels(ctx, path, image, map, volume);
  if (st != AVM_OK) {
    avm_volume_destroy(volume);
    return st;
  }
  *out = volume;
  return AVM_OK;
}

// Runs a reader in two steps so that the header's dimensions are checked against the
// limits before VTK allocates the voxels.
AvmStatus run_image_reader(AvmContext* ctx, const char* path, vtkAlgorithm* reader, VtkMessages& messages) {
  reader->UpdateInformation();
  if (messages.has_error())
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: %s", path, messages.describe("unreadable image header").c_str());
  int extent[6];
  reader->GetOutputInformation(0)->Get(vtkStreamingDemandDrivenPipeline::WHOLE_EXTENT(), extent);
  AvmStatus st = check_extent(ctx, path, extent);
  if (st != AVM_OK) return st;
  reader->Update();
  if (messages.has_error())
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: %s", path, messages.describe("cannot read the voxels").c_str());
  return AVM_OK;
}

void dims_from_image(vtkImageData* image, Geometry& g) {
  int d[3];
  image->GetDimensions(d);
  for (int k = 0; k < 3; ++k) g.dims[k] = d[k];
}

// ------------------------------------------------------------------ header text

// Reads a text header line by line up to its blank line (NRRD with attached data), a line
// starting with last_key (MetaImage's ElementDataFile, after which data may follow) or the
// end of the file (detached headers), refusing anything too large to be a header.
AvmStatus read_header_lines(AvmContext* ctx, const char* path, const char* last_key, std::vector<std::string>& lines) {
  FILE* f = fopen(path, "rb");
  if (!f) return avm_fail(ctx, AVM_ERR_IO, "%s: cannot open: %s", path, strerror(errno));
  std::string line;
  size_t total = 0;
  int c;
  while ((c = fgetc(f)) != EOF) {
    if (c == '\0') break;  // binary data: no text header goes this far
    if (++total > (1u << 20)) {
      fclose(f);
      return avm_fail(ctx, AVM_ERR_FORMAT, "%s: no end of the header within its first megabyte", path);
    }
    if (c == '\n') {
      if (!line.empty() && line.back() == '\r') line.pop_back();
      if (line.empty()) break;  // the blank line that ends a NRRD header
      lines.push_back(line);
      bool last = last_key && line.rfind(last_key, 0) == 0;
      line.clear();  // so the tail below does not push the last line twice
      if (last) break;
    } else {
      line += (char)c;
    }
  }
  if (!line.empty() && c != '\0') lines.push_back(line);
  fclose(f);
  return AVM_OK;
}

std::string trim(const std::string& s) {
  size_t b = s.find_first_not_of(" \t"), e = s.find_last_not_of(" \t");
  return b == std::string::npos ? std::string() : s.substr(b, e - b + 1);
}

std::vector<double> parse_numbers(const std::string& text) {
  std::vector<double> v;
  const char* p = text.c_str();
  while (*p) {
    char* end = nullptr;
    double x = strtod(p, &end);
    if (end == p) {
      ++p;  // skip separators: spaces, commas, parentheses
      continue;
    }
    v.push_back(x);
    p = end;
  }
  return v;
}

// AVM_ERR_FORMAT unless data_path holds at least offset + needed bytes (raw voxel data).
AvmStatus check_raw_data_size(AvmContext* ctx, const char* path, const char* data_path, unsigned long long offset,
                              unsigned long long needed) {
  struct stat sb;
  if (stat(data_path, &sb) != 0)
    return avm_fail(ctx, AVM_ERR_IO, "%s: cannot open its data file %s: %s", path, data_path, strerror(errno));
  unsigned long long have = (unsigned long long)sb.st_size > offset ? (unsigned long long)sb.st_size - offset : 0;
  if (have < needed)
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: the header promises %llu bytes of voxel data but %s holds %llu: it is truncated",
                    path, needed, strcmp(path, data_path) == 0 ? "the file" : data_path, have);
  return AVM_OK;
}

namespace {

// ------------------------------------------------------------------ reading

AvmStatus read_volume(AvmContext* ctx, const char* path, AvmVolume** out) {
  struct stat sb;
  if (stat(path, &sb) != 0) return avm_fail(ctx, AVM_ERR_IO, "%s: cannot open: %s", path, strerror(errno));
  if (S_ISDIR(sb.st_mode)) return read_dicom_series(ctx, path, out);
  bool nifti = avm_path_has_suffix(path, ".nii") || avm_path_has_suffix(path, ".nii.gz");
  bool nrrd = avm_path_has_suffix(path, ".nrrd") || avm_path_has_suffix(path, ".nhdr");
  bool meta = avm_path_has_suffix(path, ".mha") || avm_path_has_suffix(path, ".mhd");
  if (!nifti && !nrrd && !meta)
    return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT,
                    "%s: unsupported volume format (expected .nii .nii.gz .nrrd .nhdr .mha .mhd or a DICOM directory)",
                    path);
  AvmStatus st = avm_vtk::check_readable_file(ctx, path);
  if (st != AVM_OK) return st;
  if (sb.st_size == 0) return avm_fail(ctx, AVM_ERR_FORMAT, "%s: the file is empty", path);
  if (nifti) return read_nifti(ctx, path, out);
  if (nrrd) return read_nrrd(ctx, path, out);
  return read_metaimage(ctx, path, out);
}

// ------------------------------------------------------------------ writing

AvmStatus check_finite_voxels(AvmContext* ctx, const char* path, const AvmVolume* volume) {
  int32_t dims[3];
  avm_volume_dims(volume, dims);
  const size_t n = (size_t)dims[0] * (size_t)dims[1] * (size_t)dims[2];
  const float* v = avm_volume_voxels_const(volume);
  for (size_t i = 0; i < n; ++i)
    if (!std::isfinite(v[i]))
      return avm_fail(ctx, AVM_ERR_NUMERIC, "%s: voxel %zu is NaN or infinite; refusing to write it", path, i);
  return AVM_OK;
}

AvmStatus write_volume(AvmContext* ctx, const AvmVolume* volume, const char* path, AvmVoxelType type) {
  if (!volume) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "%s: NULL volume", path);
  if (type != AVM_VOXEL_FLOAT32 && type != AVM_VOXEL_INT16 && type != AVM_VOXEL_UINT8)
    return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "%s: unknown voxel type %d", path, (int)type);
  if (!avm_path_has_suffix(path, ".nii") && !avm_path_has_suffix(path, ".nii.gz"))
    return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT,
                    "%s: unsupported output format (expected .nii or .nii.gz; VTK 9.1 has no NRRD writer)", path);
  AvmStatus st = check_finite_voxels(ctx, path, volume);
  if (st != AVM_OK) return st;
  return write_nifti(ctx, volume, path, type);
}

}  // namespace
}  // namespace avm_volume_io

using avm_volume_io::read_volume;
using avm_volume_io::write_volume;

extern "C" AvmStatus avm_volume_read(AvmContext* ctx, const char* path, AvmVolume** out) {
  if (!out) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "volume_read: NULL output pointer");
  *out = nullptr;
  if (!path || !*path) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "volume_read: no path given");
  return avm_vtk::guarded(ctx, path, [&] { return read_volume(ctx, path, out); }, true);
}

extern "C" AvmStatus avm_volume_write(AvmContext* ctx, const AvmVolume* volume, const char* path,
                                      AvmVoxelType voxel_type) {
  if (!path || !*path) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "volume_write: no path given");
  return avm_vtk::guarded(ctx, path, [&] { return write_volume(ctx, volume, path, voxel_type); });
}
