/* 3D Slicer markups JSON (.mrk.json) writing with cJSON (avm_markups.h): a document Slicer 5
 * reads as one it saved itself (its schema id, default display block and identity orientation;
 * numbers printed exactly, whatever the locale), written atomically. */
#include "avm_markups_internal.h"

#include <cjson/cJSON.h>
#include <locale.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Slicer's default markups display properties (what Slicer 5 writes for a new node), so a
 * written file looks in Slicer like one Slicer saved itself. */
static const char* const SLICER_DEFAULT_DISPLAY =
    "{\"visibility\": true, \"opacity\": 1.0, \"color\": [0.4, 1.0, 1.0],"
    " \"selectedColor\": [1.0, 0.5000076295109483, 0.5000076295109483], \"activeColor\": [0.4, 1.0, 0.0],"
    " \"propertiesLabelVisibility\": false, \"pointLabelsVisibility\": true, \"textScale\": 3.0,"
    " \"glyphType\": \"Sphere3D\", \"glyphScale\": 3.0, \"glyphSize\": 5.0, \"useGlyphScale\": true,"
    " \"sliceProjection\": false, \"sliceProjectionUseFiducialColor\": true,"
    " \"sliceProjectionOutlinedBehindSlicePlane\": false, \"sliceProjectionColor\": [1.0, 1.0, 1.0],"
    " \"sliceProjectionOpacity\": 0.6, \"lineThickness\": 0.2, \"lineColorFadingStart\": 1.0,"
    " \"lineColorFadingEnd\": 10.0, \"lineColorFadingSaturation\": 1.0, \"lineColorFadingHueOffset\": 0.0,"
    " \"handlesInteractive\": false, \"translationHandleVisibility\": true, \"rotationHandleVisibility\": true,"
    " \"scaleHandleVisibility\": false, \"interactionHandleScale\": 3.0, \"snapMode\": \"toVisibleSurface\"}";

/* Identity orientation in LPS exactly as Slicer writes it (its RAS identity with the first
 * six entries negated). */
static const double SLICER_LPS_ORIENTATION[9] = {-1.0, -0.0, -0.0, -0.0, -1.0, -0.0, 0.0, 0.0, 1.0};

/* Shortest of %.15g..%.17g that reads back to the same double, with a '.' whatever the
 * locale (a Qt host may set LC_NUMERIC) and a ".0" on integers as Slicer writes them.
 * Printing ourselves (as a cJSON raw item) also keeps the sign of -0.0. */
static void format_double(double value, char* out, size_t capacity) {
  for (int precision = 15; precision <= 17; ++precision) {
    snprintf(out, capacity, "%.*g", precision, value);
    if (strtod(out, NULL) == value) break;
  }
  const char* point = localeconv()->decimal_point;
  if (point && point[0] && point[0] != '.')
    for (char* p = out; *p; ++p)
      if (*p == point[0]) *p = '.';
  if (!strpbrk(out, ".eE")) {
    size_t len = strlen(out);
    if (len + 2 < capacity) memcpy(out + len, ".0", 3);
  }
}

/* A JSON array of n numbers, printed exactly; NULL when out of memory. */
static cJSON* exact_number_array(const double* values, size_t n) {
  char text[9 * 32 + 8] = "[";
  for (size_t i = 0; i < n && i < 9; ++i) {
    char number[32];
    format_double(values[i], number, sizeof number);
    size_t used = strlen(text);
    snprintf(text + used, sizeof text - used, "%s%s", i ? ", " : "", number);
  }
  size_t used = strlen(text);
  snprintf(text + used, sizeof text - used, "]");
  return cJSON_CreateRaw(text);
}

/* Re-prints every number of a tree exactly, as format_double() does (cJSON alone would
 * print 1.0 as 1 and 0.5000076295109483 with 17 digits). Returns 0 when out of memory. */
static int use_exact_numbers(cJSON* node) {
  for (cJSON* child = node ? node->child : NULL; child;) {
    cJSON* next = child->next;
    if (cJSON_IsNumber(child)) {
      char text[40];
      format_double(child->valuedouble, text, sizeof text);
      cJSON* raw = cJSON_CreateRaw(text);
      int replaced = raw && (cJSON_IsObject(node) ? cJSON_ReplaceItemInObjectCaseSensitive(node, child->string, raw)
                                                  : cJSON_ReplaceItemViaPointer(node, child, raw));
      if (!replaced) {
        cJSON_Delete(raw);
        return 0;
      }
    } else if (child->child && !use_exact_numbers(child)) {
      return 0;
    }
    child = next;
  }
  return 1;
}

/* Slicer's default display block, numbers printed as Slicer prints them; NULL when out of memory. */
static cJSON* default_display_json(void) {
  cJSON* display = cJSON_Parse(SLICER_DEFAULT_DISPLAY);
  if (display && !use_exact_numbers(display)) {
    cJSON_Delete(display);
    return NULL;
  }
  return display;
}

/* Adds item to object; records failure (out of memory) in *ok and frees item then. */
static void add_item(cJSON* object, const char* key, cJSON* item, int* ok) {
  if (!item || !cJSON_AddItemToObject(object, key, item)) {
    cJSON_Delete(item);
    *ok = 0;
  }
}

static cJSON* control_point_json(size_t index, const char* label, const double xyz[3]) {
  cJSON* cp = cJSON_CreateObject();
  if (!cp) return NULL;
  int ok = 1;
  char id[32];
  snprintf(id, sizeof id, "%zu", index + 1);
  add_item(cp, "id", cJSON_CreateString(id), &ok);
  add_item(cp, "label", cJSON_CreateString(label), &ok);
  add_item(cp, "description", cJSON_CreateString(""), &ok);
  add_item(cp, "associatedNodeID", cJSON_CreateString(""), &ok);
  add_item(cp, "position", exact_number_array(xyz, 3), &ok);
  add_item(cp, "orientation", exact_number_array(SLICER_LPS_ORIENTATION, 9), &ok);
  add_item(cp, "selected", cJSON_CreateTrue(), &ok);
  add_item(cp, "locked", cJSON_CreateFalse(), &ok);
  add_item(cp, "visibility", cJSON_CreateTrue(), &ok);
  add_item(cp, "positionStatus", cJSON_CreateString("defined"), &ok);
  if (!ok) {
    cJSON_Delete(cp);
    return NULL;
  }
  return cp;
}

/* The markup object without control points, keys in the order Slicer writes them
 * ("name" is in the schema and read by Slicer, though Slicer does not write it). */
static cJSON* markup_json(const char* type, const char* name, size_t n_points, cJSON** points_array) {
  cJSON* markup = cJSON_CreateObject();
  if (!markup) return NULL;
  int ok = 1;
  add_item(markup, "type", cJSON_CreateString(type), &ok);
  if (name && *name) add_item(markup, "name", cJSON_CreateString(name), &ok);
  add_item(markup, "coordinateSystem", cJSON_CreateString("LPS"), &ok);
  add_item(markup, "coordinateUnits", cJSON_CreateString("mm"), &ok);
  add_item(markup, "locked", cJSON_CreateFalse(), &ok);
  add_item(markup, "fixedNumberOfControlPoints", cJSON_CreateFalse(), &ok);
  add_item(markup, "labelFormat", cJSON_CreateString("%N-%d"), &ok);
  add_item(markup, "lastUsedControlPointNumber", cJSON_CreateNumber((double)n_points), &ok);
  *points_array = cJSON_CreateArray();
  add_item(markup, "controlPoints", *points_array, &ok);
  add_item(markup, "measurements", cJSON_CreateArray(), &ok);
  add_item(markup, "display", default_display_json(), &ok);
  if (!ok) {
    cJSON_Delete(markup);
    return NULL;
  }
  return markup;
}

static cJSON* document_json(cJSON* markup) {
  cJSON* root = cJSON_CreateObject();
  cJSON* list = cJSON_CreateArray();
  int ok = root != NULL;
  add_item(root, "@schema", cJSON_CreateString(AVM_SLICER_MARKUPS_SCHEMA), &ok);
  add_item(root, "markups", list, &ok);
  if (ok && cJSON_AddItemToArray(list, markup)) return root;
  cJSON_Delete(root);
  return NULL;
}

/* Prints and writes atomically; takes ownership of root. */
static AvmStatus write_document(AvmContext* ctx, const char* path, cJSON* root) {
  char* text = root ? cJSON_Print(root) : NULL;
  cJSON_Delete(root);
  if (!text) return avm_fail(ctx, AVM_ERR_NO_MEMORY, "%s: out of memory formatting markups JSON", path);
  size_t len = strlen(text);
  char* with_newline = (char*)malloc(len + 2); /* cJSON's buffer belongs to its allocator */
  if (with_newline) memcpy(with_newline, text, len);
  cJSON_free(text);
  if (!with_newline) return avm_fail(ctx, AVM_ERR_NO_MEMORY, "%s: out of memory formatting markups JSON", path);
  with_newline[len] = '\n';
  with_newline[len + 1] = '\0';
  AvmStatus st = avm_write_file_atomic(ctx, path, with_newline, len + 1);
  free(with_newline);
  if (st == AVM_OK) avm_context_clear(ctx);
  return st;
}

/* Wraps a filled markup (ok: every control point was added) in its document and writes it atomically;
 * frees the markup on every failure. */
static AvmStatus finish_document(AvmContext* ctx, const char* path, cJSON* markup, int ok) {
  cJSON* root = ok ? document_json(markup) : NULL;
  if (!root) {
    cJSON_Delete(markup);
    return avm_fail(ctx, AVM_ERR_NO_MEMORY, "%s: out of memory building markups JSON", path);
  }
  return write_document(ctx, path, root);
}

AvmStatus avm_markups_write_curve(AvmContext* ctx, const AvmPolyline* polyline, const char* path) {
  if (!path || !*path) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "markups_write_curve: no path given");
  if (!polyline) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "%s: markups_write_curve: NULL polyline", path);
  const char* name = polyline->name;
  const char* label_stem = name[0] ? name : "Curve";
  cJSON* points = NULL;
  cJSON* markup = markup_json(polyline->closed ? "ClosedCurve" : "Curve", name, polyline->n_points, &points);
  int ok = markup != NULL;
  for (size_t i = 0; ok && i < polyline->n_points; ++i) {
    char label[AVM_NAME_CAPACITY + 24];
    snprintf(label, sizeof label, "%s-%zu", label_stem, i + 1); /* Slicer's "%N-%d" */
    cJSON* cp = control_point_json(i, label, polyline->points + 3 * i);
    ok = cp && cJSON_AddItemToArray(points, cp);
    if (!ok) cJSON_Delete(cp);
  }
  return finish_document(ctx, path, markup, ok);
}

AvmStatus avm_markups_write_landmarks(AvmContext* ctx, const AvmLandmarks* landmarks, const char* name, const char* path) {
  if (!path || !*path) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "markups_write_landmarks: no path given");
  if (!landmarks) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "%s: markups_write_landmarks: NULL landmarks", path);
  if (name && *name && avm_check_name(ctx, "landmark list", name) != AVM_OK)
    return avm_markups_fail_in_source(ctx, AVM_ERR_INVALID_ARGUMENT, path);
  cJSON* points = NULL;
  cJSON* markup = markup_json("Fiducial", name, landmarks->count, &points);
  int ok = markup != NULL;
  for (size_t i = 0; ok && i < landmarks->count; ++i) {
    cJSON* cp = control_point_json(i, landmarks->points[i].label, landmarks->points[i].xyz);
    ok = cp && cJSON_AddItemToArray(points, cp);
    if (!ok) cJSON_Delete(cp);
  }
  return finish_document(ctx, path, markup, ok);
}
