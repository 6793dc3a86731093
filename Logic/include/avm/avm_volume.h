/* AorticValveMesher CT volumes: a float voxel grid with its patient geometry.
 *
 * Voxel (i, j, k) is stored at index i + dims[0]*(j + dims[1]*k). Its centre in
 * patient LPS millimetres is  origin + D * diag(spacing) * (i, j, k)^T  where D is the
 * 3x3 direction matrix (row-major; columns are the unit directions of i, j, k in LPS),
 * exactly as ITK and Slicer define image geometry.
 */
#ifndef AVM_VOLUME_H
#define AVM_VOLUME_H

#include "avm_core.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct AvmVolume AvmVolume;

/* How voxels are stored when a volume is written. */
typedef enum AvmVoxelType { AVM_VOXEL_FLOAT32 = 0, AVM_VOXEL_INT16 = 1, AVM_VOXEL_UINT8 = 2 } AvmVoxelType;

/* Create a zero-filled volume. direction may be NULL (identity). Fails on non-positive
 * or absurd dimensions (see AvmLimits), non-positive spacing or a singular direction. */
AVM_API AvmVolume* avm_volume_create(AvmContext* ctx, const int32_t dims[3], const double spacing[3],
                                     const double origin[3], const double direction[9]);
/* Destroy a volume; NULL is allowed. */
AVM_API void avm_volume_destroy(AvmVolume* volume);
/* Dimensions (voxels along i, j, k). */
AVM_API void avm_volume_dims(const AvmVolume* volume, int32_t dims[3]);
/* Voxel spacing in mm along i, j, k. */
AVM_API void avm_volume_spacing(const AvmVolume* volume, double spacing[3]);
/* LPS position of voxel (0,0,0)'s centre. */
AVM_API void avm_volume_origin(const AvmVolume* volume, double origin[3]);
/* Direction matrix, row-major 3x3 (columns: i, j, k axes in LPS). */
AVM_API void avm_volume_direction(const AvmVolume* volume, double direction[9]);
/* Voxel values (dims[0]*dims[1]*dims[2] floats), writable. */
AVM_API float* avm_volume_voxels(AvmVolume* volume);
/* Voxel values, read-only. */
AVM_API const float* avm_volume_voxels_const(const AvmVolume* volume);
/* Continuous index (i, j, k) to LPS mm. */
AVM_API void avm_volume_index_to_lps(const AvmVolume* volume, const double ijk[3], double lps[3]);
/* LPS mm to continuous index (i, j, k). */
AVM_API void avm_volume_lps_to_index(const AvmVolume* volume, const double lps[3], double ijk[3]);
/* Trilinear value at an LPS point; outside the grid returns outside_value. */
AVM_API float avm_volume_sample_lps(const AvmVolume* volume, const double lps[3], float outside_value);

#ifdef __cplusplus
}
#endif
#endif /* AVM_VOLUME_H */
