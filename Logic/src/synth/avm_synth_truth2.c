/* Synthetic cohort, family 2's part of truth.json: its shape parameters and its measures'
 * extra fields and definitions. */
#include "avm_synth_internal.h"

#include <cjson/cJSON.h>

static cJSON* vec(const double* v, int n) { return cJSON_CreateDoubleArray(v, n); }

cJSON* avm_synth2_json_shape(const AvmSynthShape2* s) {
  cJSON* o = cJSON_CreateObject();
  double deg[3];
  for (int k = 0; k < 3; ++k) deg[k] = s->commissure_angle[k] * AVM_DEG;
  cJSON_AddStringToObject(o, "model", "family 2: see AvmSynthShape2 in avm_synth.h for the formulas");
  cJSON_AddNumberToObject(o, "annulus_radius_mm", s->annulus_radius);
  cJSON_AddNumberToObject(o, "ellipticity", s->ellipticity);
  cJSON_AddNumberToObject(o, "ellipse_angle_rad", s->ellipse_angle);
  cJSON_AddNumberToObject(o, "lvot_radius_ratio", s->lvot_radius_ratio);
  cJSON_AddNumberToObject(o, "sinus_ratio", s->sinus_ratio);
  cJSON_AddNumberToObject(o, "stj_radius_mm", s->stj_radius);
  cJSON_AddNumberToObject(o, "root_height_mm", s->root_height);
  cJSON_AddNumberToObject(o, "inflow_depth_mm", s->inflow_depth);
  cJSON_AddNumberToObject(o, "outflow_extension_mm", s->outflow_extension);
  cJSON_AddNumberToObject(o, "wall_inflow_z_mm", avm_synth2_wall_z0(s));
  cJSON_AddNumberToObject(o, "wall_outflow_z_mm", avm_synth2_wall_z1(s));
  cJSON_AddNumberToObject(o, "aorta_taper", s->aorta_taper);
  cJSON_AddNumberToObject(o, "sinus_peak_fraction", s->sinus_peak_fraction);
  cJSON_AddItemToObject(o, "sinus_amplitude_mm", vec(s->sinus_amplitude, 3));
  cJSON_AddItemToObject(o, "sinus_exponent", vec(s->sinus_exponent, 3));
  cJSON_AddItemToObject(o, "lobe_cos_mm", vec(s->lobe_cos, 9));
  cJSON_AddItemToObject(o, "lobe_sin_mm", vec(s->lobe_sin, 9));
  cJSON_AddItemToObject(o, "commissure_angle_rad", vec(s->commissure_angle, 3));
  cJSON_AddItemToObject(o, "commissure_angle_deg", vec(deg, 3));
  cJSON_AddItemToObject(o, "commissure_height_mm", vec(s->commissure_height, 3));
  cJSON_AddItemToObject(o, "hinge_height_mm", vec(s->hinge_height, 3));
  cJSON_AddItemToObject(o, "hinge_angle_fraction", vec(s->hinge_angle_fraction, 3));
  cJSON_AddItemToObject(o, "scallop_sharpness", vec(s->scallop_sharpness, 3));
  cJSON_AddNumberToObject(o, "opening", s->opening);
  cJSON_AddNumberToObject(o, "open_radius_fraction", s->open_radius_fraction);
  cJSON_AddItemToObject(o, "triple_point_mm", vec(s->triple_point, 2));
  cJSON_AddItemToObject(o, "coaptation_depth_mm", vec(s->coaptation_depth, 3));
  cJSON_AddItemToObject(o, "leaflet_separation_mm", vec(s->leaflet_separation, 3));
  cJSON_AddItemToObject(o, "free_edge_slack_mm", vec(s->free_edge_slack, 3));
  cJSON_AddItemToObject(o, "belly_depth_mm", vec(s->belly_depth, 3));
  cJSON_AddItemToObject(o, "belly_exponent_s", vec(s->belly_exponent_s, 3));
  cJSON_AddItemToObject(o, "belly_exponent_t", vec(s->belly_exponent_t, 3));
  cJSON_AddItemToObject(o, "belly_skew", vec(s->belly_skew, 3));
  cJSON_AddItemToObject(o, "belly_tilt_rad", vec(s->belly_tilt, 3));
  cJSON_AddNumberToObject(o, "leaflet_thickness_mm", s->leaflet_thickness);
  cJSON_AddNumberToObject(o, "wall_thickness_mm", s->wall_thickness);
  return o;
}

void avm_synth_json_exact_measures(cJSON* o, const AvmSynthMeasures* m) {
  cJSON_AddNumberToObject(o, "annulus_area_mm2", m->annulus_area_mm2);
  cJSON_AddNumberToObject(o, "annulus_perimeter_mm", m->annulus_perimeter_mm);
  cJSON_AddNumberToObject(o, "annulus_area_diameter_mm", m->annulus_area_diameter_mm);
  cJSON_AddNumberToObject(o, "annulus_perimeter_diameter_mm", m->annulus_perimeter_diameter_mm);
  cJSON_AddNumberToObject(o, "annulus_min_diameter_mm", m->annulus_min_diameter_mm);
  cJSON_AddNumberToObject(o, "annulus_max_diameter_mm", m->annulus_max_diameter_mm);
  cJSON_AddItemToObject(o, "sinus_diameters_mm", vec(m->sinus_diameters_mm, 3));
  cJSON_AddItemToObject(o, "intercommissural_distance_mm", vec(m->intercommissural_distance_mm, 3));
  cJSON_AddBoolToObject(o, "closed", m->closed);
}

void avm_synth2_json_measures(cJSON* o, const AvmSynthMeasures* m) {
  avm_synth_json_exact_measures(o, m);
  cJSON* d = cJSON_AddObjectToObject(o, "definitions");
  cJSON_AddStringToObject(d, "frame", "hinge plane through the centroid of H0 H1 H2, normal n towards the commissures; heights along n; "
                                      "evaluated on the exact clean geometry (avm_measure.h's definitions, not a mesh)");
  cJSON_AddStringToObject(d, "annulus_diameter_mm", "area-derived diameter 2 sqrt(A / pi) of the wall's section by the hinge plane (virtual basal ring)");
  cJSON_AddStringToObject(d, "annulus_min_diameter_mm", "shortest chord of that section through its area centroid (longest: annulus_max_diameter_mm)");
  cJSON_AddStringToObject(d, "hinge_ring_diameter_mm", "diameter of the circle through H0, H1, H2");
  cJSON_AddStringToObject(d, "sinus_diameter_mm", "mean over the sinuses of 2 x the largest distance from the axis (through the annulus centroid along n) of a wall point of the sinus between the hinge plane and the mean commissure height");
  cJSON_AddStringToObject(d, "stj_diameter_mm", "area-derived diameter of the wall's section by the plane through C01, C12, C20");
  cJSON_AddStringToObject(d, "commissure_height_mm", "mean height of C01, C12, C20 above the hinge plane (per commissure in commissure_heights_mm)");
  cJSON_AddStringToObject(d, "geometric_height_mm", "per leaflet, arc length of the leaflet's line s = 0.5 from the hinge to the free edge's arc-length midpoint");
  cJSON_AddStringToObject(d, "effective_height_mm", "per leaflet, height of the free edge's arc-length midpoint above the hinge plane");
  cJSON_AddStringToObject(d, "free_edge_length_mm", "per leaflet, arc length of the free edge from commissure to commissure");
  cJSON_AddStringToObject(d, "closed", "opening < 0.3 (the free edges meet near the axis)");
}

cJSON* avm_synth_json_segmesh(const AvmSynthSegmeshReport* r) {
  cJSON* o = cJSON_CreateObject();
  cJSON_AddStringToObject(o, "pipeline", "label map (lumen, leaflet slabs) -> vtkDiscreteFlyingEdges3D -> vtkWindowedSincPolyDataFilter -> "
                                         "wall cut at its rim planes; leaflet mid-surface from the slab's aortic side moved back half "
                                         "its ray-measured thickness -> vtkQuadricDecimation or vtkDecimatePro -> manifold repair");
  cJSON_AddNumberToObject(o, "voxel_mm", r->settings.voxel_mm);
  cJSON_AddNumberToObject(o, "smoothing_iterations", r->settings.smoothing_iterations);
  cJSON_AddNumberToObject(o, "passband", r->settings.passband);
  cJSON_AddStringToObject(o, "decimation", r->settings.decimate_pro ? "vtkDecimatePro" : "vtkQuadricDecimation");
  cJSON_AddNumberToObject(o, "target_triangles", (double)r->settings.total_triangles);
  cJSON_AddNumberToObject(o, "leaflet_slab_thickness_mm", r->slab_thickness_mm);
  cJSON* e = cJSON_AddObjectToObject(o, "error_vs_exact_mm");
  cJSON_AddItemToObject(e, "sheet_mean", vec(r->sheet_mean_mm, 3));
  cJSON_AddItemToObject(e, "sheet_p95", vec(r->sheet_p95_mm, 3));
  cJSON_AddItemToObject(e, "sheet_max", vec(r->sheet_max_mm, 3));
  cJSON_AddItemToObject(e, "sheet_uncovered_max", vec(r->sheet_uncovered_max_mm, 3));
  cJSON_AddNumberToObject(e, "wall_radial_mean", r->wall_mean_mm);
  cJSON_AddNumberToObject(e, "wall_radial_max", r->wall_max_mm);
  cJSON_AddStringToObject(e, "definitions", "sheet_*: leaflet mid-surface vertices to the exact sheet; sheet_uncovered_max: the exact "
                                           "sheet's farthest point from the mid-surface (the boundary's shortfall); wall_radial_*: wall "
                                           "vertices to the exact wall along the radius");
  return o;
}

cJSON* avm_synth2_json_ct(const AvmSynthCt2* e) {
  cJSON* o = cJSON_CreateObject();
  cJSON_AddNumberToObject(o, "blood_gradient_per_50mm", e->blood_gradient);
  cJSON_AddNumberToObject(o, "hu_tissue", e->hu_tissue);
  cJSON_AddNumberToObject(o, "fat_layer_mm", e->fat_layer_mm);
  cJSON_AddItemToObject(o, "chamber_centre_lps_mm", vec(e->chamber_centre_lps, 3));
  cJSON_AddItemToObject(o, "chamber_radii_mm", vec(e->chamber_radii_mm, 3));
  cJSON_AddNumberToObject(o, "chamber_hu", e->chamber_hu);
  cJSON_AddStringToObject(o, "chamber_label", "background (a neighbouring chamber, not part of the valve)");
  cJSON_AddNumberToObject(o, "correlated_noise_share", e->correlated_noise);
  cJSON_AddNumberToObject(o, "noise_correlation_mm", e->noise_correlation_mm);
  return o;
}
