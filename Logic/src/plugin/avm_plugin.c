/* The versioned plugin entry point: one constant table of the library's functions. */
#include "avm/avm_plugin.h"

#include <stdio.h>

#define AVM_STR2(x) #x
#define AVM_STR(x) AVM_STR2(x)
#define AVM_VERSION_TEXT AVM_STR(AVM_VERSION_MAJOR) "." AVM_STR(AVM_VERSION_MINOR) "." AVM_STR(AVM_VERSION_PATCH)

static const AvmPluginApi avm_plugin_table = {
  AVM_PLUGIN_INTERFACE_VERSION,
  (uint32_t)sizeof(AvmPluginApi),
  AVM_VERSION_TEXT,
  avm_context_create, avm_context_destroy, avm_context_message, avm_write_file_atomic,
  avm_surface_destroy, avm_surface_point_count, avm_surface_points, avm_surface_triangle_count,
  avm_surface_triangles, avm_quadmesh_clone, avm_quadmesh_destroy, avm_quadmesh_point_count,
  avm_quadmesh_points, avm_quadmesh_set_points, avm_quadmesh_quad_count, avm_quadmesh_quads,
  avm_quadmesh_components, avm_polyline_create, avm_polyline_destroy, avm_polyline_point_count,
  avm_polyline_points, avm_polyline_is_closed, avm_landmarks_create, avm_landmarks_destroy,
  avm_landmarks_set, avm_landmarks_count, avm_landmarks_get, avm_valve_landmark_label,
  avm_surface_read, avm_quadmesh_read, avm_quadmesh_write, avm_volume_read,
  avm_volume_destroy, avm_volume_dims, avm_volume_spacing, avm_volume_origin, avm_volume_direction,
  avm_volume_voxels_const,
  avm_markups_read_curve, avm_markups_write_curve, avm_markups_read_landmarks, avm_markups_write_landmarks,
  avm_fit_params_default, avm_fit_curve_name, avm_fit_targets_create, avm_fit_targets_destroy, avm_fit_run,
  avm_quad_metric_name, avm_quad_quality, avm_distances_to_surface, avm_eval_region_name,
  avm_quad_metric_acceptable_range,
  avm_evaluate_surfaces,
  avm_fe_options_default, avm_fe_mesh_build, avm_fe_mesh_destroy, avm_fe_write_inp, avm_fe_write_feb,
  avm_fe_write_vtu,
  avm_infer_model_load, avm_infer_model_destroy, avm_infer_crop_size, avm_infer_crop_spacing,
  avm_infer_localise, avm_infer_run,
  avm_measure_valve, avm_measure_write_json, avm_measure_format_table,
};

const AvmPluginApi* avm_plugin_entry(uint32_t host_interface_version, char* reason, size_t reason_size) {
  if (host_interface_version != AVM_PLUGIN_INTERFACE_VERSION) {
    if (reason && reason_size > 0)
      snprintf(reason, reason_size,
               "libavm_logic %s implements plugin interface version %u, the host needs version %u",
               avm_version_string(), (unsigned)AVM_PLUGIN_INTERFACE_VERSION, (unsigned)host_interface_version);
    return NULL;
  }
  if (reason && reason_size > 0) reason[0] = '\0';
  return &avm_plugin_table;
}
