/* Private: patient-space resampling of a CT onto LPS-aligned grids (avm_resample.c).
 *
 * Every grid here is defined in patient LPS millimetres, never by the CT's voxel grid, so the
 * same physical image stored in any voxel order, slice order, direction matrix or spacing gives
 * the same samples: for storage orders that only permute or flip the voxel axes the trilinear
 * samples are identical (trilinear interpolation is symmetric under axis flips and
 * permutations); an oblique direction changes only what the stored voxels themselves hold.
 *
 * A grid is n[0] x n[1] x n[2] points at origin + step * (a, b, c) (a along L, b along P, c
 * along S); values are written in [c][b][a] order (the networks' tensor order).
 */
#ifndef AVM_RESAMPLE_H
#define AVM_RESAMPLE_H

#include "avm/avm_core.h"
#include "avm/avm_volume.h"

/* The LPS-aligned bounding box [lo, hi] of the CT's voxel cells (voxel (i, j, k) is the cell of
 * its spacing around its centre, i.e. continuous index -0.5 .. dims - 0.5 on each axis). */
void avm_resample_cell_box(const AvmVolume* ct, double lo[3], double hi[3]);

/* Trilinear samples (avm_volume_sample_lps's definition; outside_value outside the voxel
 * centres' box) of the CT at the grid, mapped through map(hu) when map is not NULL. */
void avm_resample_grid(const AvmVolume* ct, const double origin[3], const double step[3], const int32_t n[3],
                       float outside_value, float (*map)(const void* arg, double hu), const void* map_arg,
                       float* out);

/* Cell means: grid point t stands for the LPS box origin + step * (t - 0.5 .. t + 0.5); its value
 * is the mean of the CT voxels whose centres lie in that box (an anti-aliased coarse grid), or,
 * for a box holding no voxel centre, the trilinear sample at the point (outside_value outside
 * the CT). Every voxel is visited once (O(voxels)); fails only when out of memory. */
AvmStatus avm_resample_grid_mean(AvmContext* ctx, const AvmVolume* ct, const double origin[3], const double step[3],
                                 const int32_t n[3], float outside_value, float* out);

#endif /* AVM_RESAMPLE_H */
