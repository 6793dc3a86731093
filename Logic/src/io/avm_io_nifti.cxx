// NIfTI-1 / NIfTI-2 volumes through vtkNIFTIImageReader and vtkNIFTIImageWriter (avm_io.h):
// the geometry from the header's sform, else qform, else pixdim (RAS -> LPS); the raw header is
// checked before VTK reads it.
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>

#include <zlib.h>

#include <vtkImageData.h>
#include <vtkMatrix4x4.h>
#include <vtkNIFTIImageHeader.h>
#include <vtkNIFTIImageReader.h>
#include <vtkNIFTIImageWriter.h>
#include <vtkNew.h>
#include <vtkSmartPointer.h>

#include "avm_io_volume_internal.h"
#include "avm_vec3.h"

namespace avm_volume_io {

// The NIfTI affine (RAS, file voxel order) per the standard: sform when sform_code > 0,
// else the qform quaternion with qfac, else plain pixdim scaling ("method 1").
static void nifti_affine(vtkNIFTIImageHeader* h, double a[9], double t[3]) {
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

static AvmStatus check_nifti_scalar(AvmContext* ctx, const char* path, vtkNIFTIImageHeader* h) {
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
static AvmStatus check_nifti_header(AvmContext* ctx, const char* path, vtkNIFTIImageHeader* h) {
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
static AvmStatus check_nifti_raw(AvmContext* ctx, const char* path) {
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

// Writing.

template <class T>
T round_clamp(float v, double lo, double hi) {
  double r = std::nearbyint((double)v);
  return (T)std::min(hi, std::max(lo, r));
}

// Fills VTK scalars of the chosen type; reverse_k stores slice k at nz-1-k.
template <class T>
static void fill_scalars(const float* src, const int32_t dims[3], bool reverse_k, T* dst, double lo, double hi,
                         bool integral) {
  const size_t plane = (size_t)dims[0] * (size_t)dims[1], nz = (size_t)dims[2];
  for (size_t k = 0; k < nz; ++k) {
    const float* in = src + k * plane;
    T* outp = dst + (reverse_k ? nz - 1 - k : k) * plane;
    for (size_t i = 0; i < plane; ++i) outp[i] = integral ? round_clamp<T>(in[i], lo, hi) : (T)in[i];
  }
}

static vtkSmartPointer<vtkImageData> to_image(const AvmVolume* volume, AvmVoxelType type, bool reverse_k) {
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
static vtkSmartPointer<vtkMatrix4x4> nifti_matrix(const AvmVolume* volume, bool reverse_k) {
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

AvmStatus write_nifti(AvmContext* ctx, const AvmVolume* volume, const char* path, AvmVoxelType type) {
  double d[9];
  avm_volume_direction(volume, d);
  const bool reverse_k = avm_det3x3(d) < 0;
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



}  // namespace avm_volume_io
