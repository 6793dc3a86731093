/* AorticValveMesher: from a segmentation to the four surfaces the fit needs.
 *
 * A segmentation is read from a label map (.nii/.nii.gz, .nrrd/.nhdr, .mha/.mhd: one label
 * value per structure) or from a 3D Slicer segmentation (.seg.nrrd: segments named in the
 * header's Segment{N}_Name fields, stored as one or several binary-labelmap layers). It
 * yields one binary voxel mask per structure: the wall (the root's wall tissue, or its
 * lumen: either works, see below) and leaflets 0-2.
 *
 * avm_surfaces_extract turns the masks into what avm_fit takes:
 *   wall     the lumen boundary of the root: an open tube between two cut planes (the
 *            user's, or where the labelled root ends), smoothed, decimated, normals
 *            pointing out of the lumen;
 *   leaflet  the open mid-surface of the leaflet's slab (the label is a sheet 1-3 voxels
 *            thick, whose boundary is closed and two-sided): one sheet per leaflet, open at
 *            the free edge, normals consistent.
 * Every repair (stray islands dropped, voxel holes closed, surface holes filled) is counted
 * in an AvmSurfacesReport. Coordinates are patient LPS millimetres.
 */
#ifndef AVM_SURFACES_H
#define AVM_SURFACES_H

#include "avm_core.h"
#include "avm_geometry.h"

#ifdef __cplusplus
extern "C" {
#endif

/* The structures a segmentation provides, in the template's component order. */
typedef enum AvmSegStructure {
  AVM_SEG_WALL = 0,
  AVM_SEG_LEAFLET0 = 1,
  AVM_SEG_LEAFLET1 = 2,
  AVM_SEG_LEAFLET2 = 3,
  AVM_SEG_STRUCTURE_COUNT = 4
} AvmSegStructure;

/* Name of a structure ("wall", "leaflet0", ...), NULL when out of range. */
AVM_API const char* avm_seg_structure_name(int structure);

/* Which label (label maps) or segment (.seg.nrrd) each structure is. For a label map,
 * label[s] is the voxel value (default wall=1, leaflet0..2=2..4, the values avm synth
 * writes). For a .seg.nrrd, segment[s] names a segment by its Name or ID; an empty
 * string lets the reader match by name (wall/root/aorta; leaflet/cusp, ordered by the
 * number in the name or, without numbers, by their order in the file). */
typedef struct AvmSegMap {
  int32_t label[AVM_SEG_STRUCTURE_COUNT];
  char segment[AVM_SEG_STRUCTURE_COUNT][64];
} AvmSegMap;

/* The default map (labels 1-4, segments matched by name). */
AVM_API void avm_seg_map_default(AvmSegMap* map);

/* Parse "wall=1,leaflet0=2,..." (any subset; a value that is not a whole number names a
 * segment) over *map. Fails naming the entry that is not structure=value. */
AVM_API AvmStatus avm_seg_map_parse(AvmContext* ctx, const char* text, AvmSegMap* map);

/* A segmentation: four binary masks on one voxel grid (ITK/Slicer geometry, LPS). */
typedef struct AvmSegmentation AvmSegmentation;

/* Read a label map or a .seg.nrrd (chosen by the file name). map may be NULL (default).
 * Fails naming the file, and the label or segment, when a structure is missing or empty,
 * when two structures are the same label, or when the file is not a valid volume. */
AVM_API AvmStatus avm_segmentation_read(AvmContext* ctx, const char* path, const AvmSegMap* map,
                                        AvmSegmentation** out);
/* Destroy a segmentation; NULL is allowed. */
AVM_API void avm_segmentation_destroy(AvmSegmentation* seg);
/* Voxel grid of the masks: dims, spacing (mm), origin (LPS), direction (row-major 3x3). */
AVM_API void avm_segmentation_geometry(const AvmSegmentation* seg, int32_t dims[3], double spacing[3],
                                       double origin[3], double direction[9]);
/* Number of voxels of a structure's mask. */
AVM_API size_t avm_segmentation_voxel_count(const AvmSegmentation* seg, int structure);
/* What a structure was read from: "label 3" or "segment 'Cusp L' (Segment2, layer 1)". */
AVM_API const char* avm_segmentation_source(const AvmSegmentation* seg, int structure);

/* A cut plane: keep the side the normal points to. */
typedef struct AvmCutPlane {
  double point[3], normal[3];
} AvmCutPlane;

/* The wall's two cut planes from its rim curves, as `avm surfaces --cut-curves` and the viewer
 * make them: inflow and outflow are closed curves of n_inflow and n_outflow points (xyz triples,
 * LPS mm; the last point joins the first). planes[k] passes through rim k's centroid (the mean
 * of its points) along its Newell normal (the polygon's area vector normalised: the best plane's
 * normal of a closed curve, Newell's method), turned so that the inflow plane keeps the side
 * towards the outflow rim's centroid and the outflow plane the side towards the inflow rim's:
 * the tube between them. Fails with AVM_ERR_INVALID_ARGUMENT on NULL arguments, and with
 * AVM_ERR_FORMAT (the message beginning "inflow rim" or "outflow rim") when a rim spans no plane
 * (fewer than 3 points, all on one line, or non-finite); planes is then left unchanged. */
AVM_API AvmStatus avm_surfaces_cut_planes_from_rims(AvmContext* ctx, size_t n_inflow, const double* inflow,
                                                    size_t n_outflow, const double* outflow, AvmCutPlane planes[2]);

/* Extraction settings. */
typedef struct AvmSurfacesParams {
  /* Cut planes of the wall tube (0, 1 or 2); where fewer than two are given, the ends of
   * the labelled root are found (the last cross-section where the wall label closes all
   * the way round) and used. */
  int n_planes;
  AvmCutPlane planes[2];
  double wall_closing_mm;        /* closes holes in the wall label up to about twice this (ostia); 0: off */
  int smoothing_iterations;      /* windowed-sinc iterations (surfaces) */
  double smoothing_passband;     /* windowed-sinc pass band (0..2, smaller is smoother) */
  int wall_target_triangles;     /* decimation target of the wall; 0: no decimation */
  int leaflet_target_triangles;  /* decimation target of each leaflet; 0: no decimation */
  double max_hole_mm;            /* surface holes whose boundary loop fits in a sphere of this radius are filled */
  /* Progress: fraction 0..1 and the stage; return non-zero to cancel (AVM_ERR_CANCELLED). */
  int (*progress)(void* user, double fraction, const char* stage);
  void* progress_user;
} AvmSurfacesParams;

/* Defaults: no planes, closing 3 mm, 20 iterations at pass band 0.05, wall 40000 and
 * leaflets 8000 triangles, holes up to 2 mm filled. */
AVM_API void avm_surfaces_params_default(AvmSurfacesParams* params);

/* What was done to one structure. */
typedef struct AvmSurfaceReport {
  size_t voxels;              /* voxels of the mask as read */
  size_t islands_removed;     /* 26-connected components other than the largest, dropped */
  size_t island_voxels;       /* their voxels */
  size_t voxels_filled;       /* voxels added by closing holes in the mask */
  size_t surface_holes_filled;
  size_t pieces_removed;      /* surface pieces other than the largest, dropped */
  size_t triangles, points;
  size_t boundary_loops;      /* open boundaries of the result (wall: 2 rims; leaflet: 1) */
  double area_mm2;
  double thickness_mm;        /* leaflets: median slab thickness measured across the sheet */
  double paired_fraction;     /* leaflets: share of the slab's surface whose opposite side was found */
} AvmSurfaceReport;

typedef struct AvmSurfacesReport {
  AvmSurfaceReport structure[AVM_SEG_STRUCTURE_COUNT];
  AvmCutPlane planes[2];      /* the wall's cut planes used (given or found) */
  int planes_found;           /* how many of them were found from the label (not given) */
  double seconds;
} AvmSurfacesReport;

/* Extract the four surfaces. out[s] receives a new surface per structure (the caller
 * destroys them); on failure none is returned. params may be NULL (defaults); report may
 * be NULL. */
AVM_API AvmStatus avm_surfaces_extract(AvmContext* ctx, const AvmSegmentation* seg, const AvmSurfacesParams* params,
                                       AvmSurface* out[AVM_SEG_STRUCTURE_COUNT], AvmSurfacesReport* report);

/* The report as a JSON object (malloc'ed string, caller frees), NULL on out of memory. */
AVM_API char* avm_surfaces_report_json(const AvmSurfacesReport* report, const AvmSegmentation* seg);

#ifdef __cplusplus
}
#endif
#endif /* AVM_SURFACES_H */
