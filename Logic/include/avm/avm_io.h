/* AorticValveMesher file IO. Readers and writers for the ecosystem's formats, through
 * VTK's readers and writers (surfaces, meshes, images) and cJSON (Slicer markups).
 *
 * Readers reject bad input (missing file, truncated or corrupt content, NaN/Inf
 * coordinates, empty meshes, dimensions beyond the context's AvmLimits) with a
 * message that names the file and the fault. Writers write a temporary file beside
 * the destination and rename it into place, so a destination is either the old file,
 * the complete new one, or absent; never half-written.
 * The format is chosen by the file name's extension (case-insensitive).
 */
#ifndef AVM_IO_H
#define AVM_IO_H

#include "avm_geometry.h"
#include "avm_volume.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Read a triangle surface from .stl .obj .ply .vtk (legacy polydata) or .vtp.
 * Polygons with more than 3 corners are triangulated; lines and vertices are ignored. */
AVM_API AvmStatus avm_surface_read(AvmContext* ctx, const char* path, AvmSurface** out);

/* Write a triangle surface to .vtp, .vtk or .stl. */
AVM_API AvmStatus avm_surface_write(AvmContext* ctx, const AvmSurface* surface, const char* path);

/* Read a quad mesh (.vtp, .vtk or .vtu) written by avm_quadmesh_write(), with its arrays:
 * cell data ComponentId, field data ComponentGrids, NodeSetNames/NodeSetOffsets/NodeSetIds,
 * LandmarkNames/LandmarkNodeIds. Meshes without them read with defaults (component 0).
 * Every cell must be a quad; a point data NodeId that is not 0..n-1 (points reordered by
 * some filter) is refused, since every stored node id would then be wrong. */
AVM_API AvmStatus avm_quadmesh_read(AvmContext* ctx, const char* path, AvmQuadMesh** out);

/* Write a quad mesh with all its arrays to .vtp (binary, zlib), .vtk (legacy) or
 * .vtu (unstructured grid). The .vtp output is deterministic: the same mesh gives
 * the same bytes. Point data "NodeId" and cell data "ComponentId" help ParaView users. */
AVM_API AvmStatus avm_quadmesh_write(AvmContext* ctx, const AvmQuadMesh* mesh, const char* path);

/* Read a scalar volume from .nii/.nii.gz, .nrrd/.nhdr, .mha/.mhd or a directory holding one
 * DICOM series. Geometry becomes LPS (NIfTI's RAS sform/qform is converted as ITK does);
 * voxels become float, calibrated (NIfTI scl_slope/scl_inter, DICOM rescale) to HU.
 * Dimensions beyond the context's AvmLimits are refused before any voxel is allocated. */
AVM_API AvmStatus avm_volume_read(AvmContext* ctx, const char* path, AvmVolume** out);

/* Write a volume to .nii.gz/.nii (sform and qform in RAS, as NIfTI requires), storing voxels
 * as voxel_type (values are rounded and clamped for integer types). .nrrd is refused with
 * AVM_ERR_INVALID_ARGUMENT: VTK 9.1 has no NRRD writer. */
AVM_API AvmStatus avm_volume_write(AvmContext* ctx, const AvmVolume* volume, const char* path,
                                   AvmVoxelType voxel_type);

#ifdef __cplusplus
}
#endif
#endif /* AVM_IO_H */
