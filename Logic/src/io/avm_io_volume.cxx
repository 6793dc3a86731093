// CT volumes from NIfTI, NRRD, MetaImage and DICOM series, and to NIfTI, through VTK's image
// readers and writers (see avm_io.h for the contract).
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
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <set>
#include <string>
#include <vector>

#include <zlib.h>

#include <sys/stat.h>

#include <DICOMAppHelper.h>
#include <vtkDICOMImageReader.h>
#include <vtkDataArray.h>
#include <vtkImageData.h>
#include <vtkInformation.h>
#include <vtkMatrix4x4.h>
#include <vtkMetaImageReader.h>
#include <vtkNIFTIImageHeader.h>
#include <vtkNIFTIImageReader.h>
#include <vtkNIFTIImageWriter.h>
#include <vtkNew.h>
#include <vtkNrrdReader.h>
#include <vtkObjectFactory.h>
#include <vtkPointData.h>
#include <vtkStreamingDemandDrivenPipeline.h>
#include <vtkType.h>

#include "avm/avm_io.h"
#include "avm_io_vtk_util.h"

namespace {

using avm_vtk::VtkMessages;

// Geometry of a volume in LPS: voxel (i,j,k) centre = origin + D diag(spacing) (i,j,k).
struct Geometry {
  int32_t dims[3] = {1, 1, 1};
  double spacing[3] = {1, 1, 1};
  double origin[3] = {0, 0, 0};
  double direction[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
};

// How the voxels VTK produced map onto file order, and the value calibration.
struct VoxelMapping {
  bool reverse_j = false;  // VTK row j holds the file's row ny-1-j (DICOM)
  bool reverse_k = false;  // VTK slice k holds the file's slice nz-1-k (NIfTI qfac -1)
  double slope = 1.0, intercept = 0.0;
};

// Sets the geometry from an affine A (3x3, row-major, columns = index axes scaled by the
// spacing) and a translation, both in LPS. Columns of zero length make the matrix singular,
// which avm_volume_create reports.
void geometry_from_affine(const double a[9], const double t[3], Geometry& g) {
  for (int c = 0; c < 3; ++c) {
    double len = std::sqrt(a[c] * a[c] + a[3 + c] * a[3 + c] + a[6 + c] * a[6 + c]);
    g.spacing[c] = len > 0 ? len : 1.0;
    for (int r = 0; r < 3; ++r) g.direction[3 * r + c] = len > 0 ? a[3 * r + c] / len : 0.0;
  }
  for (int r = 0; r < 3; ++r) g.origin[r] = t[r];
}

// RAS and LPS differ by the sign of the first two axes; the map is its own inverse.
void flip_ras_lps(double a[9], double t[3]) {
  for (int r = 0; r < 2; ++r) {
    for (int c = 0; c < 3; ++c) a[3 * r + c] = -a[3 * r + c];
    t[r] = -t[r];
  }
}

void cross(const double a[3], const double b[3], double out[3]) {
  out[0] = a[1] * b[2] - a[2] * b[1];
  out[1] = a[2] * b[0] - a[0] * b[2];
  out[2] = a[0] * b[1] - a[1] * b[0];
}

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
void convert_voxels(const T* src, const int32_t dims[3], const VoxelMapping& map, float* dst) {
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
AvmStatus copy_voxels(AvmContext* ctx, const char* path, vtkImageData* image, const VoxelMapping& map,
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

// ------------------------------------------------------------------ NIfTI

// The NIfTI affine (RAS, file voxel order) per the standard: sform when sform_code > 0,
// else the qform quaternion with qfac, else plain pixdim scaling ("method 1").
void nifti_affine(vtkNIFTIImageHeader* h, double a[9], double t[3]) {
  if (h->GetSFormCode() > 0) {
    double rows[3][4];
    h->GetSRowX(rows[0]);
    h->GetSRowY(rows[1]);
    h->GetSRowZ(rows[2]);
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) a[3 * r + c] = rows[r][c];
      t[r] = rows[r][3];
    }
    return;
  }
  double px[3] = {h->GetPixDim(1), h->GetPixDim(2), h->GetPixDim(3)};
  if (h->GetQFormCode() > 0) {
    double b = h->GetQuaternB(), c = h->GetQuaternC(), d = h->GetQuaternD();
    double a2 = 1.0 - (b * b + c * c + d * d);
    double qa = a2 > 1e-7 ? std::sqrt(a2) : 0.0;
    if (qa == 0.0) {  // a 180-degree rotation: (b, c, d) is a unit axis
      double len = std::sqrt(b * b + c * c + d * d);
      b /= len, c /= len, d /= len;
    }
    double qfac = h->GetPixDim(0) < 0 ? -1.0 : 1.0;
    const double rot[9] = {qa * qa + b * b - c * c - d * d, 2 * (b * c - qa * d), 2 * (b * d + qa * c),
                           2 * (b * c + qa * d), qa * qa + c * c - b * b - d * d, 2 * (c * d - qa * b),
                           2 * (b * d - qa * c), 2 * (c * d + qa * b), qa * qa + d * d - c * c - b * b};
    const double scale[3] = {px[0], px[1], qfac * px[2]};
    for (int r = 0; r < 3; ++r)
      for (int col = 0; col < 3; ++col) a[3 * r + col] = rot[3 * r + col] * scale[col];
    t[0] = h->GetQOffsetX(), t[1] = h->GetQOffsetY(), t[2] = h->GetQOffsetZ();
    return;
  }
  for (int i = 0; i < 9; ++i) a[i] = 0.0;
  for (int k = 0; k < 3; ++k) a[4 * k] = px[k] != 0.0 ? std::fabs(px[k]) : 1.0, t[k] = 0.0;
}

AvmStatus check_nifti_scalar(AvmContext* ctx, const char* path, vtkNIFTIImageHeader* h) {
  long long frames = h->GetDim(0) >= 4 ? h->GetDim(4) : 1, components = h->GetDim(0) >= 5 ? h->GetDim(5) : 1;
  if (frames > 1)
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: is a 4D image of %lld frames; a single 3D volume is expected", path, frames);
  if (components > 1)
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: has %lld values per voxel; a scalar volume is expected", path, components);
  return AVM_OK;
}

// What vtkNIFTIImageReader lets through: a header without NIfTI magic is read as Analyze 7.5
// (no orientation at all), an uncompressed header of the wrong size as whatever its bytes
// say, and negative voxel sizes as their absolute values. A lying header is refused instead.
AvmStatus check_nifti_header(AvmContext* ctx, const char* path, vtkNIFTIImageHeader* h) {
  if (!avm_path_has_suffix(path, ".gz")) {
    FILE* f = fopen(path, "rb");
    unsigned char b[4] = {0, 0, 0, 0};
    size_t got = f ? fread(b, 1, 4, f) : 0;
    if (f) fclose(f);
    uint32_t le = (uint32_t)b[0] | (uint32_t)b[1] << 8 | (uint32_t)b[2] << 16 | (uint32_t)b[3] << 24;
    uint32_t be = (uint32_t)b[3] | (uint32_t)b[2] << 8 | (uint32_t)b[1] << 16 | (uint32_t)b[0] << 24;
    if (got == 4 && le != 348 && be != 348 && le != 540 && be != 540)
      return avm_fail(ctx, AVM_ERR_FORMAT, "%s: sizeof_hdr is %u, not 348 (NIfTI-1) or 540 (NIfTI-2): not a NIfTI header",
                      path, le);
  }
  const char* magic = h->GetMagic();
  if (!magic || (strcmp(magic, "n+1") != 0 && strcmp(magic, "ni1") != 0 && strcmp(magic, "n+2") != 0 &&
                 strcmp(magic, "ni2") != 0))
    return avm_fail(ctx, AVM_ERR_FORMAT,
                    "%s: no NIfTI magic (\"n+1\" or \"ni1\"): an Analyze 7.5 header has no orientation, so it is "
                    "refused", path);
  if (h->GetSFormCode() <= 0)
    for (int k = 1; k <= 3; ++k)
      if (!(h->GetPixDim(k) > 0) || !std::isfinite(h->GetPixDim(k)))
        return avm_fail(ctx, AVM_ERR_FORMAT, "%s: pixdim[%d] is %g: voxel sizes must be positive and finite", path, k,
                        h->GetPixDim(k));
  return AVM_OK;
}

// The raw NIfTI-1 / NIfTI-2 header, read before vtkNIFTIImageReader sees it: its
// RequestInformation crashes (SIGBUS) on some datatype codes it does not know (found by
// fuzz_volume), so the datatype and bitpix must be a scalar type this library reads, the
// dimensions within the limits (refused here before anything is allocated) and the data
// offset inside the file.
AvmStatus check_nifti_raw(AvmContext* ctx, const char* path) {
  unsigned char b[540];
  int got = 0;
  long long file_size = -1;
  if (avm_path_has_suffix(path, ".gz")) {
    gzFile gz = gzopen(path, "rb");
    if (!gz) return avm_fail(ctx, AVM_ERR_IO, "%s: cannot open: %s", path, strerror(errno));
    got = gzread(gz, b, sizeof b);
    gzclose(gz);
    if (got < 0) got = 0;
  } else {
    FILE* f = fopen(path, "rb");
    if (!f) return avm_fail(ctx, AVM_ERR_IO, "%s: cannot open: %s", path, strerror(errno));
    got = (int)fread(b, 1, sizeof b, f);
    fseek(f, 0, SEEK_END);
    file_size = ftell(f);
    fclose(f);
  }
  if (got < 4) return AVM_OK;  // vtkNIFTIImageReader says it is too short
  auto u32 = [&](int at, bool swap) {
    uint32_t v = 0;
    for (int i = 0; i < 4; ++i) v |= (uint32_t)b[at + (swap ? 3 - i : i)] << (8 * i);
    return v;
  };
  bool swap = false, v2 = false;
  if (u32(0, false) == 348) swap = false;
  else if (u32(0, true) == 348) swap = true;
  else if (u32(0, false) == 540) v2 = true;
  else if (u32(0, true) == 540) v2 = true, swap = true;
  else return AVM_OK;  // check_nifti_header names the wrong sizeof_hdr
  const int header_size = v2 ? 540 : 348;
  if (got < header_size)
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: the NIfTI header is truncated (%d of %d bytes)", path, got, header_size);
  auto i16 = [&](int at) { return (int16_t)(swap ? (b[at] << 8 | b[at + 1]) : (b[at] | b[at + 1] << 8)); };
  auto i64 = [&](int at) {
    uint64_t v = 0;
    for (int i = 0; i < 8; ++i) v |= (uint64_t)b[at + (swap ? 7 - i : i)] << (8 * i);
    return (long long)v;
  };
  long long dim[8];
  for (int k = 0; k < 8; ++k) dim[k] = v2 ? i64(16 + 8 * k) : i16(40 + 2 * k);
  const int datatype = v2 ? i16(12) : i16(70), bitpix = v2 ? i16(14) : i16(72);
  double vox_offset;
  if (v2) {
    vox_offset = (double)i64(168);
  } else {
    uint32_t raw = u32(108, swap);
    float f;
    memcpy(&f, &raw, 4);
    vox_offset = f;
  }
  static const struct { int code, bits; const char* name; } types[] = {
      {2, 8, "uint8"},    {4, 16, "int16"},   {8, 32, "int32"},   {16, 32, "float32"}, {64, 64, "float64"},
      {256, 8, "int8"},   {512, 16, "uint16"}, {768, 32, "uint32"}, {1024, 64, "int64"}, {1280, 64, "uint64"}};
  int bits = 0;
  for (const auto& t : types)
    if (t.code == datatype) bits = t.bits;
  if (!bits)
    return avm_fail(ctx, AVM_ERR_FORMAT,
                    "%s: NIfTI datatype %d is not a scalar type this reader supports (uint8, int8, int16, uint16, "
                    "int32, uint32, int64, uint64, float32, float64)", path, datatype);
  if (bitpix != bits)
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: NIfTI bitpix is %d but datatype %d has %d bits per voxel", path, bitpix,
                    datatype, bits);
  if (dim[0] < 1 || dim[0] > 7)
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: NIfTI dim[0] is %lld (the number of dimensions must be 1..7)", path,
                    dim[0]);
  long long dims[3] = {dim[1], dim[0] >= 2 ? dim[2] : 1, dim[0] >= 3 ? dim[3] : 1};
  AvmStatus st = check_dims(ctx, path, dims);
  if (st != AVM_OK) return st;
  for (int k = 4; k <= dim[0]; ++k)
    if (dim[k] < 1 || dim[k] > 1) {
      if (dim[k] < 1)
        return avm_fail(ctx, AVM_ERR_FORMAT, "%s: NIfTI dim[%d] is %lld: the image has no voxels", path, k, dim[k]);
      break;  // more than one frame or component: check_nifti_scalar names it
    }
  if (!(vox_offset >= header_size) || (file_size >= 0 && vox_offset > (double)file_size))
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: NIfTI vox_offset %g is not inside the file (header %d bytes, file %lld)",
                    path, vox_offset, header_size, file_size);
  return AVM_OK;
}

AvmStatus read_nifti(AvmContext* ctx, const char* path, AvmVolume** out) {
  VtkMessages messages;
  AvmStatus raw = check_nifti_raw(ctx, path);
  if (raw != AVM_OK) return raw;
  vtkNew<vtkNIFTIImageReader> reader;
  messages.watch(reader);
  reader->SetFileName(path);
  reader->UpdateInformation();
  vtkNIFTIImageHeader* h = reader->GetNIFTIHeader();
  if (!messages.has_error() && h) {
    AvmStatus st = check_nifti_header(ctx, path, h);
    if (st == AVM_OK) st = check_nifti_scalar(ctx, path, h);
    if (st != AVM_OK) return st;
  }
  AvmStatus st = run_image_reader(ctx, path, reader, messages);
  if (st != AVM_OK) return st;
  h = reader->GetNIFTIHeader();
  Geometry g;
  dims_from_image(reader->GetOutput(), g);
  double a[9], t[3];
  nifti_affine(h, a, t);
  flip_ras_lps(a, t);
  geometry_from_affine(a, t, g);
  VoxelMapping map;
  map.reverse_k = reader->GetQFac() < 0;  // the reader stored the file's slices in reverse
  // scl_slope 0 (or not finite) means "no scaling" in the NIfTI standard.
  double slope = h->GetSclSlope(), inter = h->GetSclInter();
  if (slope != 0.0 && std::isfinite(slope)) map.slope = slope, map.intercept = std::isfinite(inter) ? inter : 0.0;
  return make_volume(ctx, path, g, reader->GetOutput(), map, out);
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

// ------------------------------------------------------------------ NRRD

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
std::vector<std::vector<double>> parse_directions(const std::string& text) {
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

std::vector<std::string> split_words(const std::string& text) {
  std::vector<std::string> words;
  size_t p = 0;
  while ((p = text.find_first_not_of(" \t", p)) != std::string::npos) {
    size_t e = text.find_first_of(" \t", p);
    words.push_back(text.substr(p, e == std::string::npos ? std::string::npos : e - p));
    p = e;
  }
  return words;
}

void apply_nrrd_field(const std::string& field, const std::string& value, NrrdHeader& h) {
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
AvmStatus check_nrrd_header_text(AvmContext* ctx, const char* path, bool attached) {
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

AvmStatus parse_nrrd_header(AvmContext* ctx, const char* path, NrrdHeader& h) {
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
AvmStatus nrrd_space_signs(AvmContext* ctx, const char* path, const std::string& space, double signs[2]) {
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

bool is_spatial_axis(const NrrdHeader& h, size_t axis) {
  if (h.has_directions) return axis < h.directions.size() && !h.directions[axis].empty();
  if (axis < h.kinds.size()) {  // "time", "list", "vector", colours...: not an axis of space
    const std::string& k = h.kinds[axis];
    return k == "domain" || k == "space" || k == "???" || k == "none";
  }
  return true;
}

// The scalar volume's axes: the spatial ones; any other axis must have a single sample.
AvmStatus nrrd_spatial_axes(AvmContext* ctx, const char* path, const NrrdHeader& h, std::vector<size_t>& axes) {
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

AvmStatus nrrd_geometry(AvmContext* ctx, const char* path, const NrrdHeader& h, Geometry& g) {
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
    cross(u, v, n);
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
AvmStatus check_nrrd_data_file(AvmContext* ctx, const char* path, const NrrdHeader& h) {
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
AvmStatus check_gzip_data(AvmContext* ctx, const char* path, unsigned long long offset) {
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

// ------------------------------------------------------------------ MetaImage

// MetaImage's TransformMatrix lists the direction of each index axis in turn (ITK writes
// row ii = direction of axis ii), i.e. the transpose of our row-major direction matrix.
AvmStatus metaimage_direction(AvmContext* ctx, const char* path, double direction[9]) {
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
AvmStatus check_metaimage_data(AvmContext* ctx, const char* path, vtkMetaImageReader* reader) {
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

// ------------------------------------------------------------------ DICOM

// vtkDICOMImageReader sorts the series' files by position along the slice normal, but
// keeps the sorted list protected; the geometry needs its first and last file.
class SeriesDicomReader : public vtkDICOMImageReader {
 public:
  vtkTypeMacro(SeriesDicomReader, vtkDICOMImageReader);
  static SeriesDicomReader* New();
  using vtkDICOMImageReader::GetDICOMFileName;
  using vtkDICOMImageReader::GetNumberOfDICOMFileNames;
  // Series instance UIDs the reader saw in the folder (it silently keeps only one).
  std::vector<std::string> SeriesUIDs() {
    std::vector<std::string> uids;
    if (this->AppHelper) this->AppHelper->GetSeriesUIDs(uids);
    return uids;
  }

 protected:
  SeriesDicomReader() = default;
};
vtkStandardNewMacro(SeriesDicomReader);

// ImagePositionPatient of one file of the series (LPS, as DICOM defines it).
AvmStatus dicom_position(AvmContext* ctx, const char* dir, const char* file, double position[3]) {
  VtkMessages messages;
  vtkNew<vtkDICOMImageReader> reader;
  messages.watch(reader);
  reader->SetFileName(file);
  reader->UpdateInformation();
  if (messages.has_error())
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: %s: %s", dir, file, messages.describe("unreadable DICOM header").c_str());
  const float* p = reader->GetImagePositionPatient();
  for (int k = 0; k < 3; ++k) position[k] = p[k];
  return AVM_OK;
}

double dot(const double a[3], const double b[3]) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

// The step between slices, checked to be the same (to 1 %, at least 0.01 mm) for every
// pair: a missing or duplicated slice would otherwise silently distort the volume.
AvmStatus dicom_slice_step(AvmContext* ctx, const char* dir, const std::vector<std::array<double, 3>>& p,
                           double step[3]) {
  const size_t n = p.size();
  for (int r = 0; r < 3; ++r) step[r] = (p[n - 1][r] - p[0][r]) / (double)(n - 1);
  const double len = std::sqrt(dot(step, step)), tol = std::max(0.01, 0.01 * len);
  if (len < 1e-6) return avm_fail(ctx, AVM_ERR_FORMAT, "%s: the first and last slices are at the same position", dir);
  for (size_t i = 1; i < n; ++i) {
    double gap[3] = {p[i][0] - p[i - 1][0] - step[0], p[i][1] - p[i - 1][1] - step[1], p[i][2] - p[i - 1][2] - step[2]};
    if (std::sqrt(dot(gap, gap)) > tol)
      return avm_fail(ctx, AVM_ERR_FORMAT,
                      "%s: slices are not evenly spaced (slice %zu is %.4g mm off the %.4g mm step); "
                      "a slice may be missing or the series mixed",
                      dir, i, std::sqrt(dot(gap, gap)), len);
  }
  return AVM_OK;
}

// Columns: the row direction (i), the column direction (j) and the slice step (k), with
// slices ordered along the normal row x column (as ITK and Slicer order them; VTK 9.1
// sorts them the other way).
AvmStatus dicom_geometry(AvmContext* ctx, const char* dir, SeriesDicomReader* reader, Geometry& g, VoxelMapping& map) {
  const float* o = reader->GetImageOrientationPatient();
  const double* px = reader->GetDataSpacing();
  const int n = reader->GetNumberOfDICOMFileNames();
  std::vector<std::array<double, 3>> positions((size_t)n);
  for (int i = 0; i < n; ++i) {
    AvmStatus st = dicom_position(ctx, dir, reader->GetDICOMFileName(i), positions[(size_t)i].data());
    if (st != AVM_OK) return st;
  }
  const double u[3] = {o[0], o[1], o[2]}, v[3] = {o[3], o[4], o[5]};
  double normal[3], w[3];
  cross(u, v, normal);
  const double* origin = positions[0].data();
  if (n > 1) {
    AvmStatus st = dicom_slice_step(ctx, dir, positions, w);
    if (st != AVM_OK) return st;
    if (dot(w, normal) < 0) {
      map.reverse_k = true;
      origin = positions[(size_t)n - 1].data();
      for (int r = 0; r < 3; ++r) w[r] = -w[r];
    }
  } else {
    double len = std::sqrt(dot(normal, normal));  // one slice: the normal, scaled by VTK's slice spacing
    for (int r = 0; r < 3; ++r) w[r] = len > 0 ? normal[r] / len * (px[2] > 0 ? px[2] : 1.0) : 0.0;
  }
  // DICOM Pixel Spacing is "row spacing \ column spacing": j first, then i. VTK 9.1's reader
  // puts the first value in its x spacing (measured), so the two are swapped back here.
  double a[9];
  for (int r = 0; r < 3; ++r) a[3 * r] = u[r] * px[1], a[3 * r + 1] = v[r] * px[0], a[3 * r + 2] = w[r];
  geometry_from_affine(a, origin, g);
  return AVM_OK;
}

AvmStatus read_dicom_series(AvmContext* ctx, const char* dir, AvmVolume** out) {
  VtkMessages messages;
  vtkNew<SeriesDicomReader> reader;
  messages.watch(reader);
  reader->SetDirectoryName(dir);
  reader->UpdateInformation();
  if (reader->GetNumberOfDICOMFileNames() == 0)
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: the directory holds no DICOM files (a DICOM series was expected)", dir);
  std::vector<std::string> uids = reader->SeriesUIDs();
  if (uids.size() > 1)
    return avm_fail(ctx, AVM_ERR_FORMAT,
                    "%s: the directory mixes %zu DICOM series (SeriesInstanceUID %s and %s%s); put one series per "
                    "folder", dir, uids.size(), uids[0].c_str(), uids[1].c_str(), uids.size() > 2 ? ", ..." : "");
  AvmStatus st = run_image_reader(ctx, dir, reader, messages);
  if (st != AVM_OK) return st;
  vtkImageData* image = reader->GetOutput();
  if (image->GetNumberOfScalarComponents() != 1)
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: has %d values per pixel; a grey-scale CT series is expected", dir,
                    image->GetNumberOfScalarComponents());
  Geometry g;
  dims_from_image(image, g);
  VoxelMapping map;
  map.reverse_j = true;  // the reader stores DICOM's top row last; the slope is already applied
  if ((st = dicom_geometry(ctx, dir, reader, g, map)) != AVM_OK) return st;
  return make_volume(ctx, dir, g, image, map, out);
}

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

double det3(const double m[9]) {
  return m[0] * (m[4] * m[8] - m[5] * m[7]) - m[1] * (m[3] * m[8] - m[5] * m[6]) + m[2] * (m[3] * m[7] - m[4] * m[6]);
}

template <class T>
T round_clamp(float v, double lo, double hi) {
  double r = std::nearbyint((double)v);
  return (T)std::min(hi, std::max(lo, r));
}

// Fills VTK scalars of the chosen type; reverse_k stores slice k at nz-1-k.
template <class T>
void fill_scalars(const float* src, const int32_t dims[3], bool reverse_k, T* dst, double lo, double hi, bool integral) {
  const size_t plane = (size_t)dims[0] * (size_t)dims[1], nz = (size_t)dims[2];
  for (size_t k = 0; k < nz; ++k) {
    const float* in = src + k * plane;
    T* outp = dst + (reverse_k ? nz - 1 - k : k) * plane;
    for (size_t i = 0; i < plane; ++i) outp[i] = integral ? round_clamp<T>(in[i], lo, hi) : (T)in[i];
  }
}

vtkSmartPointer<vtkImageData> to_image(const AvmVolume* volume, AvmVoxelType type, bool reverse_k) {
  int32_t dims[3];
  double spacing[3];
  avm_volume_dims(volume, dims);
  avm_volume_spacing(volume, spacing);
  auto image = vtkSmartPointer<vtkImageData>::New();
  image->SetDimensions(dims[0], dims[1], dims[2]);
  image->SetSpacing(spacing);
  image->SetOrigin(0, 0, 0);  // the offset lives in the qform/sform
  const float* src = avm_volume_voxels_const(volume);
  if (type == AVM_VOXEL_INT16) {
    image->AllocateScalars(VTK_SHORT, 1);
    fill_scalars(src, dims, reverse_k, static_cast<short*>(image->GetScalarPointer()), -32768.0, 32767.0, true);
  } else if (type == AVM_VOXEL_UINT8) {
    image->AllocateScalars(VTK_UNSIGNED_CHAR, 1);
    fill_scalars(src, dims, reverse_k, static_cast<unsigned char*>(image->GetScalarPointer()), 0.0, 255.0, true);
  } else {
    image->AllocateScalars(VTK_FLOAT, 1);
    fill_scalars(src, dims, reverse_k, static_cast<float*>(image->GetScalarPointer()), 0.0, 0.0, false);
  }
  return image;
}

// The RAS matrix from VTK data coordinates (index * spacing) to NIfTI world coordinates.
// A qform must be a rotation, so a direction with negative determinant (a left-handed
// index frame) is written as its mirror with slices reversed and qfac -1: the writer then
// puts the slices back in order and records the flip in pixdim[0].
vtkSmartPointer<vtkMatrix4x4> nifti_matrix(const AvmVolume* volume, bool reverse_k) {
  double d[9], origin[3], spacing[3];
  int32_t dims[3];
  avm_volume_direction(volume, d);
  avm_volume_origin(volume, origin);
  avm_volume_spacing(volume, spacing);
  avm_volume_dims(volume, dims);
  if (reverse_k) {
    for (int r = 0; r < 3; ++r) {
      origin[r] += d[3 * r + 2] * spacing[2] * (dims[2] - 1);  // the first stored slice is the last one
      d[3 * r + 2] = -d[3 * r + 2];
    }
  }
  flip_ras_lps(d, origin);
  auto m = vtkSmartPointer<vtkMatrix4x4>::New();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) m->SetElement(r, c, d[3 * r + c]);
    m->SetElement(r, 3, origin[r]);
  }
  return m;
}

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

AvmStatus write_nifti(AvmContext* ctx, const AvmVolume* volume, const char* path, AvmVoxelType type) {
  double d[9];
  avm_volume_direction(volume, d);
  const bool reverse_k = det3(d) < 0;
  VtkMessages messages;
  vtkNew<vtkNIFTIImageWriter> writer;
  messages.watch(writer);
  writer->SetInputData(to_image(volume, type, reverse_k));
  vtkSmartPointer<vtkMatrix4x4> m = nifti_matrix(volume, reverse_k);
  writer->SetQFac(reverse_k ? -1.0 : 1.0);
  writer->SetQFormMatrix(m);  // qform_code 1 (scanner)
  writer->SetSFormMatrix(m);  // sform_code 2 (aligned): the same affine, exact for any direction
  writer->SetDescription("AorticValveMesher");
  return avm_vtk::write_atomically(ctx, path, writer.Get(), messages);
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
