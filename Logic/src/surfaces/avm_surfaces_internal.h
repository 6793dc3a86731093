/* Private: the segmentation-to-surfaces area (avm_surfaces.h). Not installed. */
#ifndef AVM_SURFACES_INTERNAL_H
#define AVM_SURFACES_INTERNAL_H

#include <stddef.h>
#include <stdint.h>

#include "avm/avm_surfaces.h"
#include "avm_internal.h"

#ifdef __cplusplus
extern "C" {
#endif

#define AVM_SEG_SOURCE_CAPACITY 192

struct AvmSegmentation {
  int32_t dims[3];
  double spacing[3], origin[3], direction[9];
  uint8_t* mask[AVM_SEG_STRUCTURE_COUNT]; /* 1 inside, 0 outside; index i + nx (j + ny k) */
  size_t count[AVM_SEG_STRUCTURE_COUNT];
  char source[AVM_SEG_STRUCTURE_COUNT][AVM_SEG_SOURCE_CAPACITY];
};

/* A segmentation with the given grid and zeroed masks (sources empty). */
AvmSegmentation* avm_seg_alloc(AvmContext* ctx, const char* path, const int32_t dims[3], const double spacing[3],
                               const double origin[3], const double direction[9]);

/* Read a 3D Slicer .seg.nrrd into the four masks (avm_seg_nrrd.c). */
AvmStatus avm_seg_nrrd_read(AvmContext* ctx, const char* path, const AvmSegMap* map, AvmSegmentation** out);

/* Voxel index (continuous) -> LPS with the segmentation's geometry. */
void avm_seg_index_to_lps(const AvmSegmentation* seg, const double ijk[3], double lps[3]);
/* LPS -> continuous voxel index. */
void avm_seg_lps_to_index(const AvmSegmentation* seg, const double lps[3], double ijk[3]);

/* Keep the largest 26-connected component of mask (n voxels on dims); returns the number
 * of other components and their voxels. Fails only on out of memory. */
AvmStatus avm_mask_keep_largest(AvmContext* ctx, uint8_t* mask, const int32_t dims[3], size_t* islands,
                                size_t* island_voxels);

/* ---- the masks' geometry and the wall's lumen (avm_surfaces_lumen.c) ---- */

/* Voxels of the segmentation's grid. */
size_t avm_seg_n_voxels(const AvmSegmentation* seg);
/* Nearest voxel's value of mask m at an LPS point (0 outside the grid). */
int avm_seg_mask_at(const AvmSegmentation* seg, const uint8_t* m, const double lps[3]);
/* LPS centroid of the voxels set in m (the origin when none is). */
void avm_seg_mask_centroid(const AvmSegmentation* seg, const uint8_t* m, double c[3]);
/* The ends of the labelled root along the axis through c: *lo and *hi (mm along axis from c),
 * the last cross-sections in which the wall label closes all the way round, one voxel inside. */
AvmStatus avm_lumen_find_ends(AvmContext* ctx, const AvmSegmentation* seg, const uint8_t* wall, const double c[3],
                              const double axis[3], double* lo, double* hi);
/* The lumen between the two cut planes (a mask on the grid, *lumen_voxels set), flood-filled
 * from the leaflets and the axis with the wall as barrier (avm_surfaces_lumen.c). */
AvmStatus avm_lumen_flood(AvmContext* ctx, const AvmSegmentation* seg, const uint8_t* wall,
                          const uint8_t* const leaflets[3], const AvmCutPlane planes[2], const double c[3],
                          const double axis[3], uint8_t* lumen, size_t* lumen_voxels);

/* ---- the VTK bridge (avm_surfaces_vtk.cxx) ---- */

/* Morphological closing of mask with a ball of radius_mm (Euclidean distance transforms,
 * anisotropic spacing honoured); *added receives the voxels it set. */
AvmStatus avm_vtk_mask_close(AvmContext* ctx, uint8_t* mask, const int32_t dims[3], const double spacing[3],
                             double radius_mm, size_t* added);

/* Gaussian blur of a 0/1 mask into a float field (sigma in voxels along each axis). */
AvmStatus avm_vtk_mask_blur(AvmContext* ctx, const uint8_t* mask, const int32_t dims[3], double sigma_voxels,
                            float* field);

/* A triangle mesh in a plain form the C side works on (malloc'ed arrays). */
typedef struct AvmTriMesh {
  size_t n_points, n_triangles;
  double* xyz;     /* 3 per point */
  double* normal;  /* 3 per point, may be NULL */
  int32_t* tri;    /* 3 per triangle */
} AvmTriMesh;
void avm_trimesh_free(AvmTriMesh* m);

/* Iso-surface of a uint8 mask (discrete flying edges, value 1) or of a float field at
 * level (flying edges) in scaled-index space (spacing applied, origin 0), then to LPS with
 * the segmentation's origin and direction; smoothed by windowed sinc (iterations, pass
 * band); point normals computed (consistent, pointing out of the region). */
AvmStatus avm_vtk_isosurface(AvmContext* ctx, const AvmSegmentation* seg, const uint8_t* mask, const float* field,
                             double level, int iterations, double passband, AvmTriMesh* out);

/* Finishing of an extracted surface (LPS): clip by planes (n_planes, keep the normal's side),
 * keep the largest connected piece, fill holes up to max_hole_mm, smooth (iterations, 0:
 * none), decimate to target_triangles (0: none), consistent normals. Counts in report. */
AvmStatus avm_vtk_finish_surface(AvmContext* ctx, const AvmTriMesh* in, const AvmCutPlane* planes, int n_planes,
                                 double max_hole_mm, int iterations, double passband, int target_triangles,
                                 AvmTriMesh* out, AvmSurfaceReport* report);

/* ---- the leaflet mid-surface (avm_surfaces_sheet.c) ---- */

/* From the closed iso-surface (point normals outward) of a slab whose blurred field is
 * field (same grid as seg) at level: the open mid-surface sheet, one side of the slab moved
 * to the middle. *thickness_mm and *paired_fraction describe the slab. */
AvmStatus avm_sheet_midsurface(AvmContext* ctx, const AvmSegmentation* seg, const float* field, double level,
                               const AvmTriMesh* closed, AvmTriMesh* sheet, double* thickness_mm,
                               double* paired_fraction);

#ifdef __cplusplus
}
#endif
#endif
