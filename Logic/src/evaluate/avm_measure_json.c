/* JSON output of the valve measurements (cJSON). */
#include <stdlib.h>
#include <string.h>

#include <cjson/cJSON.h>

#include "avm/avm_measure.h"

static void add_triple(cJSON* obj, const char* name, const double* v) {
  cJSON* a = cJSON_AddArrayToObject(obj, name);
  for (int k = 0; k < 3 && a; ++k) cJSON_AddItemToArray(a, cJSON_CreateNumber(v[k]));
}

AvmStatus avm_measure_write_json(AvmContext* ctx, const AvmValveMeasures* m, const char* path) {
  if (!m || !path) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "measure json: NULL measures or path");
  cJSON* root = cJSON_CreateObject();
  if (!root) return avm_fail(ctx, AVM_ERR_NO_MEMORY, "%s: out of memory", path);
  cJSON_AddStringToObject(root, "units", "mm (areas mm^2)");
  cJSON_AddNumberToObject(root, "annulus_min_diameter", m->annulus_min_diameter);
  cJSON_AddNumberToObject(root, "annulus_max_diameter", m->annulus_max_diameter);
  cJSON_AddNumberToObject(root, "annulus_area", m->annulus_area);
  cJSON_AddNumberToObject(root, "annulus_area_diameter", m->annulus_area_diameter);
  cJSON_AddNumberToObject(root, "annulus_perimeter", m->annulus_perimeter);
  cJSON_AddNumberToObject(root, "annulus_perimeter_diameter", m->annulus_perimeter_diameter);
  cJSON_AddNumberToObject(root, "sinus_diameter", m->sinus_diameter);
  add_triple(root, "sinus_diameters", m->sinus_diameters);
  cJSON_AddNumberToObject(root, "stj_diameter", m->stj_diameter);
  add_triple(root, "commissure_height", m->commissure_height);
  cJSON_AddStringToObject(root, "commissure_order", "C01 C12 C20");
  add_triple(root, "intercommissural_distance", m->intercommissural_distance);
  cJSON_AddStringToObject(root, "intercommissural_order", "C01-C12 C12-C20 C20-C01");
  add_triple(root, "geometric_height", m->geometric_height);
  add_triple(root, "free_edge_length", m->free_edge_length);
  add_triple(root, "effective_height", m->effective_height);
  add_triple(root, "coaptation_height", m->coaptation_height);
  cJSON_AddBoolToObject(root, "closed", m->closed != 0);
  cJSON_AddNumberToObject(root, "contact_distance", m->contact_distance);
  add_triple(root, "hinge_plane_point", m->hinge_plane_point);
  add_triple(root, "axis", m->axis);
  char* text = cJSON_Print(root);
  cJSON_Delete(root);
  if (!text) return avm_fail(ctx, AVM_ERR_NO_MEMORY, "%s: out of memory", path);
  size_t n = strlen(text);
  char* grown = (char*)realloc(text, n + 2);
  if (!grown) {
    free(text);
    return avm_fail(ctx, AVM_ERR_NO_MEMORY, "%s: out of memory", path);
  }
  grown[n] = '\n';
  AvmStatus st = avm_write_file_atomic(ctx, path, grown, n + 1);
  free(grown);
  return st;
}
