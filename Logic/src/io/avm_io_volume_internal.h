// Private: the CT volume readers and writer of the io area (avm_io.h), one file per format:
// avm_io_nifti.cxx, avm_io_nrrd.cxx, avm_io_metaimage.cxx, avm_io_dicom.cxx; the pieces they
// share (geometry, limits, voxel copy, header text) in avm_io_volume.cxx. C++17, not installed.
#ifndef AVM_IO_VOLUME_INTERNAL_H
#define AVM_IO_VOLUME_INTERNAL_H

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include <vtkAlgorithm.h>
#include <vtkImageData.h>

#include "avm/avm_io.h"
#include "avm_io_vtk_util.h"

namespace avm_volume_io {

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
inline void geometry_from_affine(const double a[9], const double t[3], Geometry& g) {
  for (int c = 0; c < 3; ++c) {
    double len = std::sqrt(a[c] * a[c] + a[3 + c] * a[3 + c] + a[6 + c] * a[6 + c]);
    g.spacing[c] = len > 0 ? len : 1.0;
    for (int r = 0; r < 3; ++r) g.direction[3 * r + c] = len > 0 ? a[3 * r + c] / len : 0.0;
  }
  for (int r = 0; r < 3; ++r) g.origin[r] = t[r];
}

// RAS and LPS differ by the sign of the first two axes; the map is its own inverse.
inline void flip_ras_lps(double a[9], double t[3]) {
  for (int r = 0; r < 2; ++r) {
    for (int c = 0; c < 3; ++c) a[3 * r + c] = -a[3 * r + c];
    t[r] = -t[r];
  }
}


// AVM_ERR_LIMIT (or AVM_ERR_FORMAT for an empty image) unless dims fit the context's limits.
AvmStatus check_dims(AvmContext* ctx, const char* path, const long long dims[3]);
// check_dims of a VTK whole extent.
AvmStatus check_extent(AvmContext* ctx, const char* path, const int extent[6]);
// A new volume of geometry g holding the image's voxels (any numeric type) mapped by map.
AvmStatus make_volume(AvmContext* ctx, const char* path, const Geometry& g, vtkImageData* image,
                      const VoxelMapping& map, AvmVolume** out);
// Runs a reader in two steps so that the header's dimensions are checked against the limits
// before VTK allocates the voxels.
AvmStatus run_image_reader(AvmContext* ctx, const char* path, vtkAlgorithm* reader, VtkMessages& messages);
// g.dims from the image VTK read.
void dims_from_image(vtkImageData* image, Geometry& g);
// A text header's lines (see avm_io_volume.cxx); trim and the numbers in a field's value.
AvmStatus read_header_lines(AvmContext* ctx, const char* path, const char* last_key, std::vector<std::string>& lines);
std::string trim(const std::string& s);
std::vector<double> parse_numbers(const std::string& text);
// AVM_ERR_FORMAT unless data_path holds at least offset + needed bytes (raw voxel data).
AvmStatus check_raw_data_size(AvmContext* ctx, const char* path, const char* data_path, unsigned long long offset,
                              unsigned long long needed);

// The readers, by format (path checked readable and non-empty by avm_volume_read), and the writer.
AvmStatus read_nifti(AvmContext* ctx, const char* path, AvmVolume** out);
AvmStatus read_nrrd(AvmContext* ctx, const char* path, AvmVolume** out);
AvmStatus read_metaimage(AvmContext* ctx, const char* path, AvmVolume** out);
AvmStatus read_dicom_series(AvmContext* ctx, const char* dir, AvmVolume** out);
AvmStatus write_nifti(AvmContext* ctx, const AvmVolume* volume, const char* path, AvmVoxelType type);

}  // namespace avm_volume_io

#endif
