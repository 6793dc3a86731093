/* Synthetic cohort: truth.json (every parameter, the pose, CT geometry and intensities, the
 * derived measures) and the JSON writer the cohort files share. */
#include "avm_synth_internal.h"

#include <cjson/cJSON.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "avm_internal.h"

static cJSON* json_vec(const double* v, int n) { return cJSON_CreateDoubleArray(v, n); }

static cJSON* json_mat3(const double m[9]) {
  cJSON* rows = cJSON_CreateArray();
  for (int i = 0; i < 3; ++i) cJSON_AddItemToArray(rows, json_vec(m + 3 * i, 3));
  return rows;
}

/* Seeds above 2^53 do not survive a JSON number; they are written as decimal strings. */
void avm_synth_json_add_seed(cJSON* obj, uint64_t seed) {
  if (seed <= (1ull << 53)) {
    cJSON_AddNumberToObject(obj, "seed", (double)seed);
  } else {
    char text[32];
    snprintf(text, sizeof text, "%llu", (unsigned long long)seed);
    cJSON_AddStringToObject(obj, "seed", text);
  }
}

static cJSON* json_shape(const AvmValveShape* s) {
  cJSON* o = cJSON_CreateObject();
  double deg[3];
  for (int k = 0; k < 3; ++k) deg[k] = s->commissure_angle[k] * 180.0 / AVM_SYNTH_PI;
  cJSON_AddNumberToObject(o, "annulus_radius_mm", s->annulus_radius);
  cJSON_AddNumberToObject(o, "stj_radius_mm", s->stj_radius);
  cJSON_AddNumberToObject(o, "sinus_bulge_mm", s->sinus_bulge);
  cJSON_AddNumberToObject(o, "commissure_height_mm", s->commissure_height);
  cJSON_AddItemToObject(o, "hinge_offset_mm", json_vec(s->hinge_offset, 3));
  cJSON_AddItemToObject(o, "commissure_angle_rad", json_vec(s->commissure_angle, 3));
  cJSON_AddItemToObject(o, "commissure_angle_deg", json_vec(deg, 3));
  cJSON_AddNumberToObject(o, "crown_exponent", s->crown_exponent);
  cJSON_AddNumberToObject(o, "lvot_length_mm", s->lvot_length);
  cJSON_AddNumberToObject(o, "aorta_length_mm", s->aorta_length);
  cJSON_AddNumberToObject(o, "opening", s->opening);
  cJSON_AddNumberToObject(o, "coaptation_depth_mm", s->coaptation_depth);
  cJSON_AddNumberToObject(o, "belly_sag_mm", s->belly_sag);
  cJSON_AddNumberToObject(o, "leaflet_thickness_mm", s->leaflet_thickness);
  cJSON_AddNumberToObject(o, "wall_thickness_mm", s->wall_thickness);
  return o;
}

static cJSON* json_pose(const AvmSynthCase* c) {
  cJSON* o = cJSON_CreateObject();
  cJSON_AddStringToObject(o, "convention", "lps = rotation * valve + translation; rotation columns are the valve x, y, z axes in LPS");
  cJSON_AddItemToObject(o, "rotation", json_mat3(c->rotation));
  cJSON_AddItemToObject(o, "translation_mm", json_vec(c->translation, 3));
  cJSON_AddNumberToObject(o, "tilt_deg", c->tilt_deg);
  cJSON_AddNumberToObject(o, "azimuth_deg", c->azimuth_deg);
  cJSON_AddNumberToObject(o, "twist_deg", c->twist_deg);
  return o;
}

static cJSON* json_coronaries(const AvmSynthCase* c) {
  static const char* names[AVM_SYNTH_CORONARY_COUNT] = {"left_main", "right"};
  cJSON* o = cJSON_CreateObject();
  for (int i = 0; i < AVM_SYNTH_CORONARY_COUNT; ++i) {
    const AvmSynthCoronary* a = &c->coronary[i];
    cJSON* e = cJSON_CreateObject();
    cJSON_AddNumberToObject(e, "sinus", a->sinus);
    cJSON_AddNumberToObject(e, "phi_deg", a->phi_deg);
    cJSON_AddNumberToObject(e, c->family == 2 ? "height_fraction_of_root_height" : "height_fraction_of_commissure_height",
                            a->height_fraction);
    cJSON_AddNumberToObject(e, "diameter_mm", a->diameter_mm);
    cJSON_AddNumberToObject(e, "rise_deg", a->rise_deg);
    cJSON_AddNumberToObject(e, "length_mm", a->length_mm);
    cJSON_AddItemToObject(o, names[i], e);
  }
  return o;
}

static cJSON* json_surfaces(const AvmSynthOptions* opt, const AvmSynthCase* c, AvmSurface* const surfaces[4],
                            const AvmPolyline* const curves[8], const int reversed[8], const AvmSynthSegmeshReport* mesher) {
  cJSON* o = cJSON_CreateObject();
  cJSON_AddNumberToObject(o, "noise_sd_mm", opt->surface_noise_mm);
  cJSON_AddNumberToObject(o, "smooth_noise_sd_mm", 0.8 * opt->surface_noise_mm);
  cJSON_AddNumberToObject(o, "white_noise_sd_mm", 0.6 * opt->surface_noise_mm);
  cJSON_AddNumberToObject(o, "target_triangles", opt->target_triangles);
  cJSON_AddStringToObject(o, "normals", "wall outward, leaflets towards the aorta");
  if (c->family == 2 || c->mesher != AVM_SYNTH_MESHER_DELAUNAY)
    cJSON_AddStringToObject(o, "mesher", avm_synth_mesher_name(c->mesher));
  if (mesher && mesher->valid) cJSON_AddItemToObject(o, "segmentation_mesher", avm_synth_json_segmesh(mesher));
  cJSON* tri = cJSON_AddObjectToObject(o, "triangles");
  cJSON* pts = cJSON_AddObjectToObject(o, "points");
  cJSON* dens = cJSON_AddObjectToObject(o, "density_factor");
  for (int k = 0; k < AVM_COMPONENT_COUNT; ++k) {
    cJSON_AddNumberToObject(tri, avm_component_name(k), (double)avm_surface_triangle_count(surfaces[k]));
    cJSON_AddNumberToObject(pts, avm_component_name(k), (double)avm_surface_point_count(surfaces[k]));
    cJSON_AddNumberToObject(dens, avm_component_name(k), c->density_factor[k]);
  }
  cJSON* cv = cJSON_AddObjectToObject(o, "curves");
  for (int i = 0; i < AVM_SYNTH_CURVE_COUNT; ++i) {
    cJSON* e = cJSON_AddObjectToObject(cv, avm_synth_curve_name(i));
    cJSON_AddNumberToObject(e, "points", (double)avm_polyline_point_count(curves[i]));
    cJSON_AddBoolToObject(e, "reversed", reversed[i]);
    cJSON_AddBoolToObject(e, "closed", avm_polyline_is_closed(curves[i]));
  }
  return o;
}

static cJSON* json_ct(const AvmSynthOptions* opt, const AvmSynthCase* c) {
  cJSON* o = cJSON_CreateObject();
  int dims[3] = {c->ct_dims[0], c->ct_dims[1], c->ct_dims[2]};
  cJSON_AddBoolToObject(o, "written", opt->write_ct != 0);
  cJSON_AddItemToObject(o, "dims", cJSON_CreateIntArray(dims, 3));
  cJSON_AddItemToObject(o, "spacing_mm", json_vec(c->ct_spacing, 3));
  cJSON_AddItemToObject(o, "origin_lps_mm", json_vec(c->ct_origin, 3));
  cJSON_AddItemToObject(o, "direction", json_mat3(c->ct_direction));
  cJSON_AddStringToObject(o, "geometry", "voxel (i,j,k) centre = origin + direction * diag(spacing) * (i,j,k), LPS");
  cJSON_AddStringToObject(o, "rendered_from", "the clean (noise-free) shape; the surfaces and curves carry the annotation noise");
  if (c->family == 2) cJSON_AddItemToObject(o, "family2_appearance", avm_synth2_json_ct(&c->ct2));
  cJSON* hu = cJSON_AddObjectToObject(o, "hu");
  cJSON_AddNumberToObject(hu, "blood", c->hu_blood);
  cJSON_AddNumberToObject(hu, "wall", c->hu_wall);
  cJSON_AddNumberToObject(hu, "leaflet", c->hu_leaflet);
  cJSON_AddNumberToObject(hu, "myocardium", c->hu_myocardium);
  cJSON_AddNumberToObject(hu, "fat", c->hu_fat);
  cJSON_AddNumberToObject(o, "noise_sd_hu", c->noise_sd_hu);
  cJSON_AddNumberToObject(o, "blur_sigma_mm", c->blur_sigma_mm);
  cJSON_AddNumberToObject(o, "myocardium_thickness_mm", c->myocardium_thickness_mm);
  cJSON* ca = cJSON_AddArrayToObject(o, "calcium");
  for (int i = 0; i < c->calcium_count; ++i) {
    cJSON* n = cJSON_CreateObject();
    cJSON_AddNumberToObject(n, "leaflet", c->calcium[i].leaflet);
    cJSON_AddNumberToObject(n, "s", c->calcium[i].s);
    cJSON_AddNumberToObject(n, "t", c->calcium[i].t);
    cJSON_AddItemToObject(n, "centre_lps_mm", json_vec(c->calcium[i].centre_lps, 3));
    cJSON_AddNumberToObject(n, "radius_mm", c->calcium[i].radius_mm);
    cJSON_AddNumberToObject(n, "hu", c->calcium[i].hu);
    cJSON_AddItemToArray(ca, n);
  }
  cJSON* labels = cJSON_AddObjectToObject(o, "labels");
  for (int l = 0; l < AVM_SYNTH_LABEL_COUNT; ++l) {
    char key[8];
    snprintf(key, sizeof key, "%d", l);
    cJSON_AddStringToObject(labels, key, avm_synth_label_name(l));
  }
  return o;
}

static cJSON* json_measures(const AvmSynthCase* c) {
  AvmSynthMeasures m;
  avm_synth_measures(c, &m);
  cJSON* o = cJSON_CreateObject();
  cJSON_AddNumberToObject(o, "annulus_diameter_mm", m.annulus_diameter_mm);
  cJSON_AddNumberToObject(o, "hinge_ring_diameter_mm", m.hinge_ring_diameter_mm);
  cJSON_AddNumberToObject(o, "sinus_diameter_mm", m.sinus_diameter_mm);
  cJSON_AddNumberToObject(o, "stj_diameter_mm", m.stj_diameter_mm);
  cJSON_AddNumberToObject(o, "commissure_height_mm", m.mean_commissure_height_mm);
  cJSON_AddItemToObject(o, "commissure_heights_mm", json_vec(m.commissure_height_mm, 3));
  cJSON_AddItemToObject(o, "geometric_height_mm", json_vec(m.geometric_height_mm, 3));
  cJSON_AddItemToObject(o, "effective_height_mm", json_vec(m.effective_height_mm, 3));
  cJSON_AddItemToObject(o, "free_edge_length_mm", json_vec(m.free_edge_length_mm, 3));
  cJSON_AddItemToObject(o, "attachment_length_mm", json_vec(m.attachment_length_mm, 3));
  if (c->family == 2) {
    avm_synth2_json_measures(o, &m);
    return o;
  }
  avm_synth_json_exact_measures(o, &m);
  cJSON* d = cJSON_AddObjectToObject(o, "definitions");
  cJSON_AddStringToObject(d, "annulus_diameter_mm", "2 x wall radius at the hinge plane z = 0 of the valve frame");
  cJSON_AddStringToObject(d, "annulus_area_diameter_mm", "area-derived diameter 2 sqrt(A / pi) of the wall's exact section by the plane through H0 H1 H2 (virtual basal ring; avm_measure.h), likewise perimeter, min and max; sinus_diameters_mm and intercommissural_distance_mm by avm_measure.h's definitions");
  cJSON_AddStringToObject(d, "closed", "opening < 0.3 (the sampler draws 0-0.15 closed or 0.6-1 open)");
  cJSON_AddStringToObject(d, "hinge_ring_diameter_mm", "diameter of the circle through H0, H1, H2");
  cJSON_AddStringToObject(d, "sinus_diameter_mm", "2 x the largest wall radius on a mid-sinus line");
  cJSON_AddStringToObject(d, "stj_diameter_mm", "2 x wall radius at commissure height (circle through C01, C12, C20)");
  cJSON_AddStringToObject(d, "commissure_height_mm", "mean distance of C01, C12, C20 from the plane through H0, H1, H2 (per commissure in commissure_heights_mm)");
  cJSON_AddStringToObject(d, "geometric_height_mm", "per leaflet, arc length of the leaflet mid-line s = 0.5 from the hinge to the free edge");
  cJSON_AddStringToObject(d, "effective_height_mm", "per leaflet, distance of the free-edge centre above the hinge plane");
  return o;
}

static cJSON* json_landmarks(const AvmSynthCase* c) {
  double xyz[AVM_VALVE_LANDMARK_COUNT][3];
  avm_synth_case_landmarks_clean(c, xyz);
  cJSON* o = cJSON_CreateObject();
  for (int i = 0; i < AVM_VALVE_LANDMARK_COUNT; ++i) cJSON_AddItemToObject(o, avm_valve_landmark_label(i), json_vec(xyz[i], 3));
  return o;
}

AvmStatus avm_synth_write_json(AvmContext* ctx, cJSON* root, const char* path) {
  if (!root) return avm_fail(ctx, AVM_ERR_NO_MEMORY, "%s: out of memory building the JSON", path);
  char* text = cJSON_Print(root);
  cJSON_Delete(root);
  if (!text) return avm_fail(ctx, AVM_ERR_NO_MEMORY, "%s: out of memory printing the JSON", path);
  size_t n = strlen(text);
  char* buffer = (char*)malloc(n + 2);
  if (!buffer) {
    cJSON_free(text);
    return avm_fail(ctx, AVM_ERR_NO_MEMORY, "%s: out of memory", path);
  }
  memcpy(buffer, text, n);
  buffer[n] = '\n';
  cJSON_free(text);
  AvmStatus st = avm_write_file_atomic(ctx, path, buffer, n + 1);
  free(buffer);
  return st;
}

AvmStatus avm_synth_write_truth(AvmContext* ctx, const AvmSynthOptions* opt, const AvmSynthCase* c, const char* split,
                             AvmSurface* const surfaces[4], const AvmPolyline* const curves[8], const int reversed[8],
                             const AvmSynthSegmeshReport* mesher, const char* path) {
  char name[32];
  avm_synth_case_name(c->case_index, name, sizeof name);
  cJSON* root = cJSON_CreateObject();
  cJSON_AddStringToObject(root, "generator", "AorticValveMesher avm_synth");
  cJSON_AddStringToObject(root, "generator_version", avm_version_string());
  cJSON_AddNumberToObject(root, "format_version", 1);
  if (c->family == 2) {
    cJSON_AddNumberToObject(root, "family", 2);
    cJSON_AddStringToObject(root, "family_generator", AVM_SYNTH2_GENERATOR);
  }
  avm_synth_json_add_seed(root, c->seed);
  cJSON_AddNumberToObject(root, "case_index", c->case_index);
  cJSON_AddStringToObject(root, "case", name);
  cJSON_AddStringToObject(root, "split", split);
  cJSON_AddStringToObject(root, "sex", c->male ? "male" : "female");
  cJSON_AddStringToObject(root, "coordinates", "patient LPS, millimetres");
  cJSON* sd = cJSON_AddObjectToObject(root, "sampled_diameters_mm");
  cJSON_AddNumberToObject(sd, "annulus", c->annulus_diameter_mm);
  cJSON_AddNumberToObject(sd, "sinus", c->sinus_diameter_mm);
  cJSON_AddNumberToObject(sd, "stj", c->stj_diameter_mm);
  cJSON_AddItemToObject(root, "valve_shape", c->family == 2 ? avm_synth2_json_shape(&c->shape2) : json_shape(&c->shape));
  cJSON_AddItemToObject(root, "pose", json_pose(c));
  cJSON_AddItemToObject(root, "coronary_arteries", json_coronaries(c));
  cJSON_AddItemToObject(root, "landmarks_lps_mm", json_landmarks(c));
  cJSON_AddItemToObject(root, "surfaces", json_surfaces(opt, c, surfaces, curves, reversed, mesher));
  cJSON_AddItemToObject(root, "ct", json_ct(opt, c));
  cJSON_AddItemToObject(root, "measures", json_measures(c));
  return avm_synth_write_json(ctx, root, path);
}

