// DICOM CT series (a folder) through vtkDICOMImageReader (avm_io.h): the geometry from
// ImageOrientationPatient and every slice's ImagePositionPatient (evenly spaced, one series).
#include <algorithm>
#include <array>
#include <cmath>
#include <string>
#include <vector>

#include <DICOMAppHelper.h>
#include <vtkDICOMImageReader.h>
#include <vtkImageData.h>
#include <vtkNew.h>
#include <vtkObjectFactory.h>

#include "avm_io_volume_internal.h"
#include "avm_vec3.h"

namespace avm_volume_io {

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
static AvmStatus dicom_position(AvmContext* ctx, const char* dir, const char* file, double position[3]) {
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

// The step between slices, checked to be the same (to 1 %, at least 0.01 mm) for every
// pair: a missing or duplicated slice would otherwise silently distort the volume.
static AvmStatus dicom_slice_step(AvmContext* ctx, const char* dir, const std::vector<std::array<double, 3>>& p,
                           double step[3]) {
  const size_t n = p.size();
  for (int r = 0; r < 3; ++r) step[r] = (p[n - 1][r] - p[0][r]) / (double)(n - 1);
  const double len = std::sqrt(avm_dot3(step, step)), tol = std::max(0.01, 0.01 * len);
  if (len < 1e-6) return avm_fail(ctx, AVM_ERR_FORMAT, "%s: the first and last slices are at the same position", dir);
  for (size_t i = 1; i < n; ++i) {
    double gap[3] = {p[i][0] - p[i - 1][0] - step[0], p[i][1] - p[i - 1][1] - step[1], p[i][2] - p[i - 1][2] - step[2]};
    if (std::sqrt(avm_dot3(gap, gap)) > tol)
      return avm_fail(ctx, AVM_ERR_FORMAT,
                      "%s: slices are not evenly spaced (slice %zu is %.4g mm off the %.4g mm step); "
                      "a slice may be missing or the series mixed",
                      dir, i, std::sqrt(avm_dot3(gap, gap)), len);
  }
  return AVM_OK;
}

// Columns: the row direction (i), the column direction (j) and the slice step (k), with
// slices ordered along the normal row x column (as ITK and Slicer order them; VTK 9.1
// sorts them the other way).
static AvmStatus dicom_geometry(AvmContext* ctx, const char* dir, SeriesDicomReader* reader, Geometry& g,
                                VoxelMapping& map) {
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
  avm_cross3(u, v, normal);
  const double* origin = positions[0].data();
  if (n > 1) {
    AvmStatus st = dicom_slice_step(ctx, dir, positions, w);
    if (st != AVM_OK) return st;
    if (avm_dot3(w, normal) < 0) {
      map.reverse_k = true;
      origin = positions[(size_t)n - 1].data();
      for (int r = 0; r < 3; ++r) w[r] = -w[r];
    }
  } else {
    double len = std::sqrt(avm_dot3(normal, normal));  // one slice: the normal, scaled by VTK's slice spacing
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

}  // namespace avm_volume_io
