/* The loadable-module boundary: a versioned C plugin entry point.
 *
 * A host (the avm-viewer, or a 3D Slicer loadable module) does not link libavm_logic;
 * it opens the shared library at run time (dlopen / QLibrary), looks up the symbol
 * AVM_PLUGIN_ENTRY_SYMBOL and calls it with the interface version the host was compiled
 * against. The module answers with a table of function pointers (AvmPluginApi) when it
 * implements exactly that version, or NULL and a reason when it does not; the host then
 * refuses the module with that message instead of calling into an incompatible table.
 *
 * Versioning rule: AVM_PLUGIN_INTERFACE_VERSION changes whenever AvmPluginApi, or any
 * struct passed through it (AvmFitParams, AvmFitProgress, AvmEvaluation, ...), changes
 * layout or meaning. There is no partial compatibility: versions match or the module is
 * refused. The table's first two fields (interface_version, struct_size) never move, so a
 * host can always read them.
 *
 * The table's entries are the public functions of the headers named beside them; their
 * documentation is there.
 */
#ifndef AVM_PLUGIN_H
#define AVM_PLUGIN_H

#include "avm_core.h"
#include "avm_evaluate.h"
#include "avm_fe.h"
#include "avm_fit.h"
#include "avm_geometry.h"
#include "avm_infer.h"
#include "avm_infer_domain.h"
#include "avm_io.h"
#include "avm_markups.h"
#include "avm_measure.h"
#include "avm_refine.h"
#include "avm_quality.h"
#include "avm_surfaces.h"
#include "avm_template.h"
#include "avm_volume.h"

#ifdef __cplusplus
extern "C" {
#endif

/* The interface version this header describes.
 *   1  the first table (fit, evaluate, FE export; a NULL placeholder for inference)
 *   2  the placeholder replaced by CT inference (avm_infer.h) and valve measurements
 *      (avm_measure.h) entries at the end of the table
 *   3  AvmFitParams.grading_weight and AvmFitProgress.cost_grading (the grading term)
 *   4  AvmValveMeasures: orifice, open/closed by the orifice, rim continuation, per-group
 *      not-measurable reasons (NaN values)
 *   5  segmentation -> surfaces (avm_surfaces.h, and avm_surface_write), the inference domain check
 *      (avm_infer_domain.h), the fit quality check (avm_fit.h) and the measure group names,
 *      at the end of the table
 *   6  avm_fit_quality_targets (the placement guarantees against the targets)
 *   7  avm_infer_model_for_ct (the localiser for a CT's field of view)
 *   8  avm_surfaces_cut_planes_from_rims (the wall's cut planes from its rim curves)
 *   9  avm_refine_params_default and avm_infer_refine (test-time refinement, avm_refine.h)
 *  10  AvmFitParams.quality_aspect (the quality stage's aspect-ratio work) */
#define AVM_PLUGIN_INTERFACE_VERSION 10u

/* Name of the entry point a host looks up with dlsym(). */
#define AVM_PLUGIN_ENTRY_SYMBOL "avm_plugin_entry"

/* The module's functions, in table order: X(return type, name, (parameters)) for each, the
 * function being avm_<name> of the header the comment names. The table (AvmPluginApi) and the
 * module's instance of it (plugin/avm_plugin.c) are generated from this one list, so adding a
 * function is one line here (and a new AVM_PLUGIN_INTERFACE_VERSION). */
#define AVM_PLUGIN_FUNCTIONS(X) \
  /* avm_core.h */ \
  X(AvmContext*, context_create, (void)) \
  X(void, context_destroy, (AvmContext* ctx)) \
  X(const char*, context_message, (const AvmContext* ctx)) \
  X(AvmStatus, write_file_atomic, (AvmContext* ctx, const char* path, const void* data, size_t size)) \
  /* avm_geometry.h */ \
  X(void, surface_destroy, (AvmSurface* surface)) \
  X(size_t, surface_point_count, (const AvmSurface* surface)) \
  X(const double*, surface_points, (const AvmSurface* surface)) \
  X(size_t, surface_triangle_count, (const AvmSurface* surface)) \
  X(const int32_t*, surface_triangles, (const AvmSurface* surface)) \
  X(AvmQuadMesh*, quadmesh_clone, (AvmContext* ctx, const AvmQuadMesh* mesh)) \
  X(void, quadmesh_destroy, (AvmQuadMesh* mesh)) \
  X(size_t, quadmesh_point_count, (const AvmQuadMesh* mesh)) \
  X(const double*, quadmesh_points, (const AvmQuadMesh* mesh)) \
  X(AvmStatus, quadmesh_set_points, (AvmContext* ctx, AvmQuadMesh* mesh, const double* xyz)) \
  X(size_t, quadmesh_quad_count, (const AvmQuadMesh* mesh)) \
  X(const int32_t*, quadmesh_quads, (const AvmQuadMesh* mesh)) \
  X(const int32_t*, quadmesh_components, (const AvmQuadMesh* mesh)) \
  X(AvmPolyline*, polyline_create, (AvmContext* ctx, const char* name, size_t n_points, const double* xyz, int closed)) \
  X(void, polyline_destroy, (AvmPolyline* polyline)) \
  X(size_t, polyline_point_count, (const AvmPolyline* polyline)) \
  X(const double*, polyline_points, (const AvmPolyline* polyline)) \
  X(int, polyline_is_closed, (const AvmPolyline* polyline)) \
  X(AvmLandmarks*, landmarks_create, (AvmContext* ctx)) \
  X(void, landmarks_destroy, (AvmLandmarks* landmarks)) \
  X(AvmStatus, landmarks_set, (AvmContext* ctx, AvmLandmarks* landmarks, const char* label, const double xyz[3])) \
  X(size_t, landmarks_count, (const AvmLandmarks* landmarks)) \
  X(const char*, landmarks_get, (const AvmLandmarks* landmarks, size_t index, double xyz[3])) \
  X(const char*, valve_landmark_label, (int index)) \
  /* avm_io.h */ \
  X(AvmStatus, surface_read, (AvmContext* ctx, const char* path, AvmSurface** out)) \
  X(AvmStatus, quadmesh_read, (AvmContext* ctx, const char* path, AvmQuadMesh** out)) \
  X(AvmStatus, quadmesh_write, (AvmContext* ctx, const AvmQuadMesh* mesh, const char* path)) \
  X(AvmStatus, volume_read, (AvmContext* ctx, const char* path, AvmVolume** out)) \
  /* avm_volume.h */ \
  X(void, volume_destroy, (AvmVolume* volume)) \
  X(void, volume_dims, (const AvmVolume* volume, int32_t dims[3])) \
  X(void, volume_spacing, (const AvmVolume* volume, double spacing[3])) \
  X(void, volume_origin, (const AvmVolume* volume, double origin[3])) \
  X(void, volume_direction, (const AvmVolume* volume, double direction[9])) \
  X(const float*, volume_voxels_const, (const AvmVolume* volume)) \
  /* avm_markups.h */ \
  X(AvmStatus, markups_read_curve, (AvmContext* ctx, const char* path, AvmPolyline** out)) \
  X(AvmStatus, markups_write_curve, (AvmContext* ctx, const AvmPolyline* polyline, const char* path)) \
  X(AvmStatus, markups_read_landmarks, (AvmContext* ctx, const char* path, AvmLandmarks** out)) \
  X(AvmStatus, markups_write_landmarks, (AvmContext* ctx, const AvmLandmarks* landmarks, const char* name, const char* path)) \
  /* avm_fit.h */ \
  X(void, fit_params_default, (AvmFitParams* params)) \
  X(const char*, fit_curve_name, (int index)) \
  X(AvmFitTargets*, fit_targets_create, (AvmContext* ctx)) \
  X(void, fit_targets_destroy, (AvmFitTargets* targets)) \
  X(AvmStatus, fit_run, (AvmContext* ctx, const AvmQuadMesh* templ, const AvmFitTargets* targets, const AvmFitParams* params, AvmFitProgressFn progress, void* user, AvmQuadMesh** out)) \
  /* avm_quality.h, avm_evaluate.h */ \
  X(const char*, quad_metric_name, (AvmQuadMetric metric)) \
  X(AvmStatus, quad_quality, (AvmContext* ctx, const AvmQuadMesh* mesh, AvmQuadMetric metric, double* values)) \
  X(AvmStatus, distances_to_surface, (AvmContext* ctx, const AvmSurface* surface, size_t n, const double* xyz, double* out)) \
  X(const char*, eval_region_name, (int region)) \
  X(int, quad_metric_acceptable_range, (AvmQuadMetric metric, double* lo, double* hi)) \
  X(AvmStatus, evaluate_surfaces, (AvmContext* ctx, const AvmQuadMesh* pred, const AvmSurface* const surfaces[AVM_COMPONENT_COUNT], const AvmLandmarks* landmarks, const AvmEvalOptions* options, AvmEvaluation* out)) \
  /* avm_fe.h */ \
  X(void, fe_options_default, (AvmFeOptions* options)) \
  X(AvmStatus, fe_mesh_build, (AvmContext* ctx, const AvmQuadMesh* mesh, const AvmFeOptions* options, AvmFeMesh** out)) \
  X(void, fe_mesh_destroy, (AvmFeMesh* fe)) \
  X(AvmStatus, fe_write_inp, (AvmContext* ctx, const AvmFeMesh* fe, const AvmFeOptions* options, const char* path)) \
  X(AvmStatus, fe_write_feb, (AvmContext* ctx, const AvmFeMesh* fe, const AvmFeOptions* options, const char* path)) \
  X(AvmStatus, fe_write_vtu, (AvmContext* ctx, const AvmFeMesh* fe, const char* path)) \
  /* avm_infer.h (since version 2): CT -> localisation -> crop -> network -> quad mesh */ \
  X(AvmStatus, infer_model_load, (AvmContext* ctx, const char* onnx_path, const AvmQuadMesh* templ, AvmInferModel** out)) \
  X(void, infer_model_destroy, (AvmInferModel* model)) \
  X(int32_t, infer_crop_size, (const AvmInferModel* model)) \
  X(double, infer_crop_spacing, (const AvmInferModel* model)) \
  X(AvmStatus, infer_localise, (AvmContext* ctx, AvmInferModel* model, const AvmVolume* ct, double centre[3])) \
  X(AvmStatus, infer_run, (AvmContext* ctx, AvmInferModel* model, const AvmVolume* ct, const double* centre_or_null, AvmQuadMesh** out, AvmInferTimes* times)) \
  /* avm_measure.h (since version 2) */ \
  X(AvmStatus, measure_valve, (AvmContext* ctx, const AvmQuadMesh* mesh, double contact_distance, AvmValveMeasures* out)) \
  X(AvmStatus, measure_write_json, (AvmContext* ctx, const AvmValveMeasures* m, const char* path)) \
  X(size_t, measure_format_table, (const AvmValveMeasures* m, char* buf, size_t capacity)) \
  /* since version 5: avm_measure.h */ \
  X(const char*, measure_item_name, (AvmMeasureItem item)) \
  /* avm_io.h */ \
  X(AvmStatus, surface_write, (AvmContext* ctx, const AvmSurface* surface, const char* path)) \
  /* avm_surfaces.h */ \
  X(const char*, seg_structure_name, (int structure)) \
  X(void, seg_map_default, (AvmSegMap* map)) \
  X(AvmStatus, seg_map_parse, (AvmContext* ctx, const char* text, AvmSegMap* map)) \
  X(AvmStatus, segmentation_read, (AvmContext* ctx, const char* path, const AvmSegMap* map, AvmSegmentation** out)) \
  X(void, segmentation_destroy, (AvmSegmentation* seg)) \
  X(const char*, segmentation_source, (const AvmSegmentation* seg, int structure)) \
  X(void, surfaces_params_default, (AvmSurfacesParams* params)) \
  X(AvmStatus, surfaces_extract, (AvmContext* ctx, const AvmSegmentation* seg, const AvmSurfacesParams* params, AvmSurface* out[AVM_SEG_STRUCTURE_COUNT], AvmSurfacesReport* report)) \
  /* avm_infer_domain.h */ \
  X(const AvmInferDomain*, infer_last_domain, (const AvmInferModel* model)) \
  /* avm_fit.h: the FE-surface guarantees */ \
  X(AvmStatus, fit_quality, (AvmContext* ctx, const AvmQuadMesh* fitted, AvmFitQuality* out)) \
  X(int, fit_quality_describe, (const AvmFitQuality* q, char* buffer, size_t capacity)) \
  X(const char*, fit_issue_name, (int reason)) \
  /* since version 6 */ \
  X(AvmStatus, fit_quality_targets, (AvmContext* ctx, const AvmQuadMesh* fitted, const AvmFitTargets* targets, AvmFitQuality* out)) \
  /* since version 7 */ \
  X(AvmStatus, infer_model_for_ct, (AvmContext* ctx, AvmInferModel** model, const AvmQuadMesh* templ, const AvmVolume* ct, const char* anyfov_onnx, int* switched, char* summary, size_t capacity)) \
  /* since version 8: avm_surfaces.h */ \
  X(AvmStatus, surfaces_cut_planes_from_rims, (AvmContext* ctx, size_t n_inflow, const double* inflow, size_t n_outflow, const double* outflow, AvmCutPlane planes[2])) \
  /* since version 9: avm_refine.h */ \
  X(void, refine_params_default, (AvmRefineParams* params)) \
  X(AvmStatus, infer_refine, (AvmContext* ctx, const AvmVolume* ct, const AvmRefineParams* params, AvmQuadMesh* mesh, AvmRefineReport* report, AvmRefineProgress progress, void* user))

typedef struct AvmPluginApi {
  uint32_t interface_version; /* AVM_PLUGIN_INTERFACE_VERSION of the module */
  uint32_t struct_size;       /* sizeof(AvmPluginApi) in the module */
  const char* module_version; /* avm_version_string() */
#define AVM_PLUGIN_MEMBER(ret, name, params) ret(*name) params;
  AVM_PLUGIN_FUNCTIONS(AVM_PLUGIN_MEMBER)
#undef AVM_PLUGIN_MEMBER
} AvmPluginApi;

/* Type of the entry point, for hosts that look it up with dlsym(). */
typedef const AvmPluginApi* (*AvmPluginEntryFn)(uint32_t host_interface_version, char* reason,
                                                size_t reason_size);

/* The entry point. Returns the module's function table when host_interface_version equals
 * AVM_PLUGIN_INTERFACE_VERSION; otherwise NULL, and (when reason is not NULL and
 * reason_size > 0) writes a NUL-terminated message naming both versions into reason.
 * The table is constant and lives as long as the module stays loaded. */
AVM_API const AvmPluginApi* avm_plugin_entry(uint32_t host_interface_version, char* reason, size_t reason_size);

#ifdef __cplusplus
}
#endif
#endif /* AVM_PLUGIN_H */
