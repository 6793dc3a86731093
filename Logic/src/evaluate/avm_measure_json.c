/* Output of the valve measurements: JSON (cJSON) and the readable table. */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cjson/cJSON.h>

#include "avm/avm_measure.h"

/* A number, or null when it is not a measurement (NaN). */
static cJSON* number(double v) { return isfinite(v) ? cJSON_CreateNumber(v) : cJSON_CreateNull(); }

static void add_number(cJSON* obj, const char* name, double v) { cJSON_AddItemToObject(obj, name, number(v)); }

static void add_triple(cJSON* obj, const char* name, const double* v) {
  cJSON* a = cJSON_AddArrayToObject(obj, name);
  for (int k = 0; k < 3 && a; ++k) cJSON_AddItemToArray(a, number(v[k]));
}

AvmStatus avm_measure_write_json(AvmContext* ctx, const AvmValveMeasures* m, const char* path) {
  if (!m || !path) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "measure json: NULL measures or path");
  cJSON* root = cJSON_CreateObject();
  if (!root) return avm_fail(ctx, AVM_ERR_NO_MEMORY, "%s: out of memory", path);
  cJSON_AddStringToObject(root, "units", "mm (areas mm^2)");
  add_number(root, "annulus_min_diameter", m->annulus_min_diameter);
  add_number(root, "annulus_max_diameter", m->annulus_max_diameter);
  add_number(root, "annulus_area", m->annulus_area);
  add_number(root, "annulus_area_diameter", m->annulus_area_diameter);
  add_number(root, "annulus_perimeter", m->annulus_perimeter);
  add_number(root, "annulus_perimeter_diameter", m->annulus_perimeter_diameter);
  add_number(root, "sinus_diameter", m->sinus_diameter);
  add_triple(root, "sinus_diameters", m->sinus_diameters);
  add_number(root, "stj_diameter", m->stj_diameter);
  add_triple(root, "commissure_height", m->commissure_height);
  cJSON_AddStringToObject(root, "commissure_order", "C01 C12 C20");
  add_triple(root, "intercommissural_distance", m->intercommissural_distance);
  cJSON_AddStringToObject(root, "intercommissural_order", "C01-C12 C12-C20 C20-C01");
  add_triple(root, "geometric_height", m->geometric_height);
  add_triple(root, "free_edge_length", m->free_edge_length);
  add_triple(root, "effective_height", m->effective_height);
  add_triple(root, "coaptation_height", m->coaptation_height);
  add_number(root, "orifice_area", m->orifice_area);
  add_number(root, "orifice_opening", m->orifice_opening);
  cJSON_AddBoolToObject(root, "closed", m->closed != 0);
  cJSON_AddNumberToObject(root, "closed_max_opening", AVM_MEASURE_CLOSED_MAX_OPENING_MM);
  add_number(root, "contact_distance", m->contact_distance);
  add_triple(root, "hinge_plane_point", m->hinge_plane_point);
  add_triple(root, "axis", m->axis);
  cJSON* rim = cJSON_AddObjectToObject(root, "rim_continuation");
  cJSON_AddNumberToObject(rim, "annulus_columns", m->annulus_extrapolated_columns);
  cJSON_AddNumberToObject(rim, "annulus_longest", m->annulus_extrapolation);
  cJSON_AddNumberToObject(rim, "stj_columns", m->stj_extrapolated_columns);
  cJSON_AddNumberToObject(rim, "stj_longest", m->stj_extrapolation);
  cJSON* why = cJSON_AddObjectToObject(root, "not_measurable");
  for (int i = 0; i < AVM_MEASURE_ITEM_COUNT && why; ++i)
    if (m->not_measurable[i][0]) cJSON_AddStringToObject(why, avm_measure_item_name((AvmMeasureItem)i), m->not_measurable[i]);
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

/* Appends printf output to the table, counting what it needs even beyond the buffer. */
typedef struct Out {
  char* buf;
  size_t cap, len;
} Out;

static void put(Out* o, const char* fmt, ...) __attribute__((format(printf, 2, 3)));
static void put(Out* o, const char* fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  char* dst = o->len < o->cap ? o->buf + o->len : NULL;
  int n = vsnprintf(dst, dst ? o->cap - o->len : 0, fmt, ap);
  va_end(ap);
  if (n > 0) o->len += (size_t)n;
}

/* One row: a group's reason instead of its numbers when it is not measurable. */
static int reason_row(Out* o, const AvmValveMeasures* m, AvmMeasureItem item, const char* label) {
  if (!m->not_measurable[item][0]) return 0;
  put(o, "%-33s not measurable here: %s\n", label, m->not_measurable[item]);
  return 1;
}

size_t avm_measure_format_table(const AvmValveMeasures* m, char* buf, size_t cap) {
  char scratch[1];
  Out o = {buf && cap ? buf : scratch, buf && cap ? cap : 0, 0};
  if (buf && cap) buf[0] = '\0';
  put(&o, "measure                          value (mm)\n");
  if (!reason_row(&o, m, AVM_MEASURE_ANNULUS, "annulus")) {
    put(&o, "annulus diameter min / max       %7.2f / %7.2f\n", m->annulus_min_diameter, m->annulus_max_diameter);
    put(&o, "annulus diameter area / perim.   %7.2f / %7.2f   (area %.1f mm^2, perimeter %.2f mm)\n",
        m->annulus_area_diameter, m->annulus_perimeter_diameter, m->annulus_area, m->annulus_perimeter);
    if (m->annulus_extrapolated_columns)
      put(&o, "                                 (%d wall columns continued past the inflow rim, up to %.2f mm)\n",
          m->annulus_extrapolated_columns, m->annulus_extrapolation);
  }
  if (!reason_row(&o, m, AVM_MEASURE_SINUS, "sinus diameter"))
    put(&o, "sinus diameter (mean)            %7.2f   (sinus 0/1/2: %.2f %.2f %.2f)\n", m->sinus_diameter,
        m->sinus_diameters[0], m->sinus_diameters[1], m->sinus_diameters[2]);
  if (!reason_row(&o, m, AVM_MEASURE_STJ, "STJ diameter")) {
    put(&o, "STJ diameter (commissure level)  %7.2f\n", m->stj_diameter);
    if (m->stj_extrapolated_columns)
      put(&o, "                                 (%d wall columns continued past the outflow rim, up to %.2f mm)\n",
          m->stj_extrapolated_columns, m->stj_extrapolation);
  }
  put(&o, "                                 C01     C12     C20\n");
  put(&o, "commissure height             %7.2f %7.2f %7.2f\n", m->commissure_height[0], m->commissure_height[1],
      m->commissure_height[2]);
  put(&o, "intercommissural distance     %7.2f %7.2f %7.2f   (C01-C12, C12-C20, C20-C01)\n",
      m->intercommissural_distance[0], m->intercommissural_distance[1], m->intercommissural_distance[2]);
  put(&o, "                              leaflet0 leaflet1 leaflet2\n");
  put(&o, "geometric height              %7.2f %7.2f %7.2f\n", m->geometric_height[0], m->geometric_height[1],
      m->geometric_height[2]);
  put(&o, "free-edge length              %7.2f %7.2f %7.2f\n", m->free_edge_length[0], m->free_edge_length[1],
      m->free_edge_length[2]);
  put(&o, "effective height              %7.2f %7.2f %7.2f\n", m->effective_height[0], m->effective_height[1],
      m->effective_height[2]);
  if (!reason_row(&o, m, AVM_MEASURE_COAPTATION, "coaptation height"))
    put(&o, "coaptation height             %7.2f %7.2f %7.2f   (contact <= %.2f mm)\n", m->coaptation_height[0],
        m->coaptation_height[1], m->coaptation_height[2], m->contact_distance);
  put(&o, "valve                         %s   (widest axial passage %.2f mm, closed below %.1f mm; orifice %.1f mm^2)\n",
      m->closed ? "closed" : "open", m->orifice_opening, AVM_MEASURE_CLOSED_MAX_OPENING_MM, m->orifice_area);
  return o.len;
}
