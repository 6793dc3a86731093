/* 3D Slicer markups JSON (.mrk.json) reading with cJSON (writing: avm_markups_write.c).
 *
 * The format is Slicer's markups-schema-v1.0.3 (Slicer repo,
 * Modules/Loadable/Markups/Resources/Schema/markups-schema-v1.0.3.json); the reading
 * rules copy vtkMRMLMarkupsJsonStorageNode (missing coordinateSystem = LPS, missing
 * positionStatus = defined, RAS -> LPS by negating x and y) and refuse where Slicer
 * would only warn, because a silently wrong boundary curve ruins a fit. */
#define _POSIX_C_SOURCE 200809L /* strncasecmp */
#include "avm_markups_internal.h"

#include <cjson/cJSON.h>
#include <ctype.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

typedef enum MarkupKind { KIND_CURVE, KIND_POINT_LIST } MarkupKind;

/* One defined control point as found in the file, already in LPS. label points into the
 * cJSON tree; index is the 1-based position in "controlPoints" (as Slicer counts). */
typedef struct FilePoint {
  const char* label;
  double xyz[3];
  size_t index;
} FilePoint;

/* ------------------------------------------------------------ small helpers */

static const char* source_or_default(const char* source) { return (source && *source) ? source : "<buffer>"; }

AvmStatus avm_markups_fail_in_source(AvmContext* ctx, AvmStatus status, const char* source) {
  char inner[AVM_MESSAGE_CAPACITY];
  snprintf(inner, sizeof inner, "%s", avm_context_message(ctx));
  return avm_fail(ctx, status, "%s: %s", source, inner);
}

/* "control point 3 ('H1')" or "control point 3" when unlabelled, for messages. */
static void describe_point(char* out, size_t capacity, size_t index, const char* label) {
  if (label && *label)
    snprintf(out, capacity, "control point %zu ('%.64s')", index, label);
  else
    snprintf(out, capacity, "control point %zu", index);
}

static const char* json_type_name(const cJSON* item) {
  if (!item) return "nothing";
  if (cJSON_IsString(item)) return "a string";
  if (cJSON_IsNumber(item)) return "a number";
  if (cJSON_IsBool(item)) return "a boolean";
  if (cJSON_IsNull(item)) return "null";
  if (cJSON_IsArray(item)) return "an array";
  if (cJSON_IsObject(item)) return "an object";
  return "an unknown value";
}

/* ------------------------------------------------------------ parsing the document */

/* 1-based line of a byte offset, to make parse errors findable in an editor. */
static size_t line_of_offset(const char* text, size_t offset) {
  size_t line = 1;
  for (size_t i = 0; i < offset; ++i)
    if (text[i] == '\n') ++line;
  return line;
}

/* Up to capacity-1 bytes of text from offset, non-printable bytes shown as '?', so a
 * parse error message shows what the parser choked on. */
static void excerpt_at(const char* text, size_t length, size_t offset, char* out, size_t capacity) {
  size_t n = 0;
  for (size_t i = offset; i < length && n + 1 < capacity; ++i, ++n) {
    unsigned char c = (unsigned char)text[i];
    out[n] = (c >= 0x20 && c < 0x7f && c != '\'') ? (char)c : '?';
  }
  out[n] = '\0';
}

/* Slicer accepts any minor/patch of schema major version 1 (its regex
 * ".*markups-schema-v1\.[0-9]+\.[0-9]+\.json#*$", case-insensitive); do the same. */
static int is_markups_schema_v1(const char* schema) {
  static const char key[] = "markups-schema-v1.";
  size_t n = strlen(schema), k = sizeof key - 1;
  for (size_t start = 0; start + k <= n; ++start) {
    if (strncasecmp(schema + start, key, k) != 0) continue;
    const char* p = schema + start + k;
    if (!isdigit((unsigned char)*p)) continue;
    while (isdigit((unsigned char)*p)) ++p;
    if (*p++ != '.' || !isdigit((unsigned char)*p)) continue;
    while (isdigit((unsigned char)*p)) ++p;
    if (strncasecmp(p, ".json", 5) != 0) continue;
    p += 5;
    while (*p == '#') ++p;
    if (*p == '\0') return 1;
  }
  return 0;
}

static AvmStatus check_schema(AvmContext* ctx, const char* source, const cJSON* root) {
  const cJSON* schema = cJSON_GetObjectItemCaseSensitive(root, "@schema");
  if (!schema) return AVM_OK; /* hand-written files often omit it; the content decides */
  if (!cJSON_IsString(schema))
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: \"@schema\" is %s, expected a string", source, json_type_name(schema));
  if (!is_markups_schema_v1(schema->valuestring))
    return avm_fail(ctx, AVM_ERR_FORMAT,
                    "%s: \"@schema\" is '%.200s', not a Slicer markups schema (expected %s or another v1.x.y)", source,
                    schema->valuestring, AVM_SLICER_MARKUPS_SCHEMA);
  return AVM_OK;
}

/* Parse length bytes as one JSON object; trailing non-space text is an error (a truncated
 * concatenation or a stray paste is not a markups file). */
static AvmStatus parse_document(AvmContext* ctx, const char* source, const char* json, size_t length, cJSON** root_out) {
  *root_out = NULL;
  if (length == 0) return avm_fail(ctx, AVM_ERR_FORMAT, "%s: empty file, expected markups JSON", source);
  const char* end = NULL;
  cJSON* root = cJSON_ParseWithLengthOpts(json, length, &end, 0);
  if (!root) {
    /* cJSON reports the offset where it gave up, clamped to the last byte. */
    size_t offset = (end && end >= json && end < json + length) ? (size_t)(end - json) : length - 1;
    char near[20];
    excerpt_at(json, length, offset, near, sizeof near);
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: invalid JSON at byte offset %zu (line %zu, near '%s')", source, offset,
                    line_of_offset(json, offset), near);
  }
  size_t offset = (size_t)(end - json);
  while (offset < length && json[offset] && strchr(" \t\r\n", json[offset])) ++offset; /* JSON's whitespace */
  if (offset < length) {
    cJSON_Delete(root);
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: invalid JSON: unexpected text after the document at byte offset %zu (line %zu)",
                    source, offset, line_of_offset(json, offset));
  }
  if (!cJSON_IsObject(root)) {
    AvmStatus st = avm_fail(ctx, AVM_ERR_FORMAT, "%s: the top level is %s, expected a markups object with a \"markups\" array",
                            source, json_type_name(root));
    cJSON_Delete(root);
    return st;
  }
  AvmStatus st = check_schema(ctx, source, root);
  if (st != AVM_OK) {
    cJSON_Delete(root);
    return st;
  }
  *root_out = root;
  return AVM_OK;
}

/* ------------------------------------------------------------ finding the markup */

static int type_matches(MarkupKind kind, const char* type) {
  if (kind == KIND_CURVE) return strcmp(type, "Curve") == 0 || strcmp(type, "ClosedCurve") == 0;
  return strcmp(type, "Fiducial") == 0;
}

/* Append type to the comma-separated list unless it is already there (for "found: ..."). */
static void note_type_found(char* list, size_t capacity, const char* type) {
  size_t tlen = strlen(type);
  for (const char* p = list; *p;) {
    const char* comma = strstr(p, ", ");
    size_t len = comma ? (size_t)(comma - p) : strlen(p);
    if (len == tlen && strncmp(p, type, len) == 0) return;
    if (!comma) break;
    p = comma + 2;
  }
  size_t used = strlen(list);
  snprintf(list + used, capacity - used, "%s%.40s", used ? ", " : "", type);
}

/* The first markup of the wanted kind; messages list what the file holds instead. */
static AvmStatus find_markup(AvmContext* ctx, const char* source, const cJSON* root, MarkupKind kind,
                             const cJSON** markup_out) {
  *markup_out = NULL;
  const char* wanted = kind == KIND_CURVE ? "Curve or ClosedCurve" : "Fiducial (point list)";
  const cJSON* markups = cJSON_GetObjectItemCaseSensitive(root, "markups");
  if (!markups) return avm_fail(ctx, AVM_ERR_FORMAT, "%s: no \"markups\" array (not a Slicer markups file?)", source);
  if (!cJSON_IsArray(markups))
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: \"markups\" is %s, expected an array", source, json_type_name(markups));
  char found[256] = "";
  size_t index = 0;
  const cJSON* markup = NULL;
  cJSON_ArrayForEach(markup, markups) {
    ++index;
    if (!cJSON_IsObject(markup))
      return avm_fail(ctx, AVM_ERR_FORMAT, "%s: markup %zu is %s, expected an object", source, index, json_type_name(markup));
    const cJSON* type = cJSON_GetObjectItemCaseSensitive(markup, "type");
    if (!cJSON_IsString(type))
      return avm_fail(ctx, AVM_ERR_FORMAT, "%s: markup %zu has no \"type\" string (Slicer requires one)", source, index);
    if (type_matches(kind, type->valuestring)) {
      *markup_out = markup;
      return AVM_OK;
    }
    note_type_found(found, sizeof found, type->valuestring);
  }
  if (index == 0) return avm_fail(ctx, AVM_ERR_FORMAT, "%s: the \"markups\" array is empty; expected a %s markup", source, wanted);
  return avm_fail(ctx, AVM_ERR_FORMAT, "%s: no %s markup; the file holds: %s", source, wanted, found);
}

/* ------------------------------------------------------------ markup properties */

/* Sets *ras; an absent coordinateSystem is LPS, as vtkMRMLMarkupsJsonStorageNode reads it. */
static AvmStatus read_coordinate_system(AvmContext* ctx, const char* source, const cJSON* markup, int* ras) {
  *ras = 0;
  const cJSON* cs = cJSON_GetObjectItemCaseSensitive(markup, "coordinateSystem");
  if (!cs) return AVM_OK;
  if (!cJSON_IsString(cs))
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: \"coordinateSystem\" is %s, expected \"LPS\" or \"RAS\"", source,
                    json_type_name(cs));
  if (strcmp(cs->valuestring, "LPS") == 0) return AVM_OK;
  if (strcmp(cs->valuestring, "RAS") == 0) {
    *ras = 1;
    return AVM_OK;
  }
  return avm_fail(ctx, AVM_ERR_FORMAT, "%s: unknown coordinateSystem '%.40s' (expected LPS or RAS)", source,
                  cs->valuestring);
}

/* Millimetres only: the schema also allows "um", but scaling silently would hide a unit
 * mistake, and Slicer itself refuses units that differ from the scene's. */
static AvmStatus check_coordinate_units(AvmContext* ctx, const char* source, const cJSON* markup) {
  const cJSON* units = cJSON_GetObjectItemCaseSensitive(markup, "coordinateUnits");
  if (!units) return AVM_OK;
  const cJSON* value = units;
  if (cJSON_IsArray(units)) value = cJSON_GetArrayItem(units, 0); /* coded entry [value, scheme, meaning] */
  if (!cJSON_IsString(value))
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: \"coordinateUnits\" is %s, expected \"mm\"", source, json_type_name(units));
  if (strcmp(value->valuestring, "mm") != 0)
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: coordinateUnits '%.40s' is not supported; positions must be in mm", source,
                    value->valuestring);
  return AVM_OK;
}

/* ------------------------------------------------------------ control points */

/* Sets *defined from "positionStatus": absent or "defined" -> 1; "undefined" or "preview"
 * (an unplaced or half-placed point, which Slicer writes with "position": "") -> 0. */
static AvmStatus read_position_status(AvmContext* ctx, const char* source, const cJSON* point, const char* what,
                                      int* defined) {
  *defined = 1;
  const cJSON* status = cJSON_GetObjectItemCaseSensitive(point, "positionStatus");
  if (!status) return AVM_OK;
  if (!cJSON_IsString(status))
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: %s: \"positionStatus\" is %s, expected a string", source, what,
                    json_type_name(status));
  if (strcmp(status->valuestring, "defined") == 0) return AVM_OK;
  if (strcmp(status->valuestring, "undefined") == 0 || strcmp(status->valuestring, "preview") == 0) {
    *defined = 0;
    return AVM_OK;
  }
  return avm_fail(ctx, AVM_ERR_FORMAT, "%s: %s: unknown positionStatus '%.40s' (expected defined, preview or undefined)",
                  source, what, status->valuestring);
}

/* "position": exactly 3 finite numbers, converted to LPS when the file is RAS. */
static AvmStatus read_position(AvmContext* ctx, const char* source, const cJSON* point, const char* what, int ras,
                               double xyz[3]) {
  const cJSON* position = cJSON_GetObjectItemCaseSensitive(point, "position");
  if (!position) return avm_fail(ctx, AVM_ERR_FORMAT, "%s: %s has no \"position\"", source, what);
  if (!cJSON_IsArray(position) || cJSON_GetArraySize(position) != 3)
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: %s: \"position\" is not an array of 3 numbers", source, what);
  for (int axis = 0; axis < 3; ++axis) {
    const cJSON* v = cJSON_GetArrayItem(position, axis);
    if (!cJSON_IsNumber(v))
      return avm_fail(ctx, AVM_ERR_FORMAT, "%s: %s: position[%d] is %s, expected a number", source, what, axis,
                      json_type_name(v));
    /* cJSON turns out-of-range literals such as 1e999 into inf. */
    if (!isfinite(v->valuedouble))
      return avm_fail(ctx, AVM_ERR_FORMAT, "%s: %s: position[%d] is not a finite number", source, what, axis);
    xyz[axis] = v->valuedouble;
  }
  if (ras) {
    xyz[0] = -xyz[0];
    xyz[1] = -xyz[1];
  }
  return AVM_OK;
}

static AvmStatus read_label(AvmContext* ctx, const char* source, const cJSON* point, size_t index, const char** label) {
  *label = "";
  const cJSON* item = cJSON_GetObjectItemCaseSensitive(point, "label");
  if (!item) return AVM_OK;
  if (!cJSON_IsString(item))
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: control point %zu: \"label\" is %s, expected a string", source, index,
                    json_type_name(item));
  *label = item->valuestring;
  return AVM_OK;
}

/* One control point: *defined = 0 when it is to be skipped (not placed). */
static AvmStatus read_control_point(AvmContext* ctx, const char* source, const cJSON* point, size_t index, int ras,
                                    FilePoint* out, int* defined) {
  if (!cJSON_IsObject(point))
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: control point %zu is %s, expected an object", source, index,
                    json_type_name(point));
  AvmStatus st = read_label(ctx, source, point, index, &out->label);
  if (st != AVM_OK) return st;
  char what[128];
  describe_point(what, sizeof what, index, out->label);
  st = read_position_status(ctx, source, point, what, defined);
  if (st != AVM_OK || !*defined) return st;
  out->index = index;
  return read_position(ctx, source, point, what, ras, out->xyz);
}

/* The defined control points of a markup, in file order, in LPS. Caller frees *points. */
static AvmStatus read_control_points(AvmContext* ctx, const char* source, const cJSON* markup, FilePoint** points,
                                     size_t* count) {
  *points = NULL;
  *count = 0;
  int ras = 0;
  AvmStatus st = read_coordinate_system(ctx, source, markup, &ras);
  if (st == AVM_OK) st = check_coordinate_units(ctx, source, markup);
  if (st != AVM_OK) return st;
  const cJSON* list = cJSON_GetObjectItemCaseSensitive(markup, "controlPoints");
  if (!list) return avm_fail(ctx, AVM_ERR_FORMAT, "%s: the markup has no \"controlPoints\" array", source);
  if (!cJSON_IsArray(list))
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: \"controlPoints\" is %s, expected an array", source, json_type_name(list));
  size_t n = (size_t)cJSON_GetArraySize(list);
  uint64_t limit = avm_context_limits(ctx).max_polyline_points;
  if ((uint64_t)n > limit)
    return avm_fail(ctx, AVM_ERR_LIMIT,
                    "%s: %zu control points, more than the limit of %llu (raise AvmLimits.max_polyline_points with "
                    "avm_context_set_limits)",
                    source, n, (unsigned long long)limit);
  FilePoint* buf = (FilePoint*)malloc((n ? n : 1) * sizeof *buf);
  if (!buf) return avm_fail(ctx, AVM_ERR_NO_MEMORY, "%s: out of memory for %zu control points", source, n);
  size_t used = 0, index = 0;
  const cJSON* point = NULL;
  cJSON_ArrayForEach(point, list) {
    int defined = 0;
    st = read_control_point(ctx, source, point, ++index, ras, &buf[used], &defined);
    if (st != AVM_OK) {
      free(buf);
      return st;
    }
    if (defined) ++used;
  }
  *points = buf;
  *count = used;
  return AVM_OK;
}

/* ------------------------------------------------------------ curves */

/* The polyline's name from the file name: base name without ".mrk.json"/".json", other
 * characters than [A-Za-z0-9_.-] made '_' (Slicer names nodes after files, freely). */
static void name_from_source(const char* source, char name[AVM_NAME_CAPACITY]) {
  const char* base = strrchr(source, '/');
  base = base ? base + 1 : source;
  size_t len = strlen(base);
  if (avm_path_has_suffix(base, ".mrk.json"))
    len -= strlen(".mrk.json");
  else if (avm_path_has_suffix(base, ".json"))
    len -= strlen(".json");
  if (len > AVM_NAME_CAPACITY - 1) len = AVM_NAME_CAPACITY - 1;
  for (size_t i = 0; i < len; ++i) {
    char c = base[i];
    int ok = (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' || c == '-' ||
             c == '.';
    name[i] = ok ? c : '_';
  }
  name[len] = '\0';
  if (strcmp(source, "<buffer>") == 0) name[0] = '\0';
}

static AvmStatus curve_name(AvmContext* ctx, const char* source, const cJSON* markup, char name[AVM_NAME_CAPACITY]) {
  const cJSON* item = cJSON_GetObjectItemCaseSensitive(markup, "name");
  if (!item || (cJSON_IsString(item) && item->valuestring[0] == '\0')) {
    name_from_source(source, name);
    return AVM_OK;
  }
  if (!cJSON_IsString(item))
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: the markup's \"name\" is %s, expected a string", source, json_type_name(item));
  if (avm_check_name(ctx, "curve", item->valuestring) != AVM_OK) return avm_markups_fail_in_source(ctx, AVM_ERR_FORMAT, source);
  snprintf(name, AVM_NAME_CAPACITY, "%s", item->valuestring);
  return AVM_OK;
}

static AvmStatus polyline_from_points(AvmContext* ctx, const char* source, const char* name, const FilePoint* points,
                                      size_t count, int closed, AvmPolyline** out) {
  double* xyz = (double*)malloc(3 * count * sizeof *xyz);
  if (!xyz) return avm_fail(ctx, AVM_ERR_NO_MEMORY, "%s: out of memory for a curve of %zu points", source, count);
  for (size_t i = 0; i < count; ++i) memcpy(xyz + 3 * i, points[i].xyz, sizeof points[i].xyz);
  *out = avm_polyline_create(ctx, name, count, xyz, closed);
  free(xyz);
  return *out ? AVM_OK : avm_markups_fail_in_source(ctx, avm_context_status(ctx), source);
}

static AvmStatus curve_from_document(AvmContext* ctx, const char* source, const cJSON* root, AvmPolyline** out) {
  const cJSON* markup = NULL;
  AvmStatus st = find_markup(ctx, source, root, KIND_CURVE, &markup);
  if (st != AVM_OK) return st;
  const char* type = cJSON_GetObjectItemCaseSensitive(markup, "type")->valuestring;
  char name[AVM_NAME_CAPACITY];
  st = curve_name(ctx, source, markup, name);
  if (st != AVM_OK) return st;
  FilePoint* points = NULL;
  size_t count = 0;
  st = read_control_points(ctx, source, markup, &points, &count);
  if (st != AVM_OK) return st;
  if (count < 2)
    st = avm_fail(ctx, AVM_ERR_FORMAT, "%s: the %s markup has %zu defined control point%s; a curve needs at least 2",
                  source, type, count, count == 1 ? "" : "s");
  else
    st = polyline_from_points(ctx, source, name, points, count, strcmp(type, "ClosedCurve") == 0, out);
  free(points);
  return st;
}

/* What a document yields: a curve or a landmark set, read from the parsed JSON root into *out. */
typedef AvmStatus (*DocumentReader)(AvmContext* ctx, const char* source, const cJSON* root, void* out);

static AvmStatus read_curve_document(AvmContext* ctx, const char* source, const cJSON* root, void* out) {
  return curve_from_document(ctx, source, root, (AvmPolyline**)out);
}

/* The one parse path of both public parsers: checks the buffer, parses it, hands the root to the reader,
 * and clears the context's message on success. `what` names the calling function in argument errors. */
static AvmStatus parse_buffer(AvmContext* ctx, const char* what, const char* source, const char* json, size_t length,
                              DocumentReader reader, void* out) {
  source = source_or_default(source);
  if (!json) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "%s: %s: NULL buffer", source, what);
  cJSON* root = NULL;
  AvmStatus st = parse_document(ctx, source, json, length, &root);
  if (st != AVM_OK) return st;
  st = reader(ctx, source, root, out);
  cJSON_Delete(root);
  if (st == AVM_OK) avm_context_clear(ctx);
  return st;
}

AvmStatus avm_markups_parse_curve(AvmContext* ctx, const char* source, const char* json, size_t length,
                                  AvmPolyline** curve_out) {
  if (!curve_out) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "markups_parse_curve: NULL output");
  *curve_out = NULL;
  return parse_buffer(ctx, "markups_parse_curve", source, json, length, read_curve_document, curve_out);
}

/* Reads a markups file whose size fits the limits: AVM_MARKUPS_MAX_FILE_BYTES, or 64
 * bytes per point of AvmLimits.max_polyline_points when that is more (the same 64 MB at the
 * default of 1 million points), so raising the point limit raises the file limit too. */
static AvmStatus read_markups_file(AvmContext* ctx, const char* path, char** data, size_t* size) {
  uint64_t by_points = avm_context_limits(ctx).max_polyline_points * 64u;
  size_t cap = by_points > AVM_MARKUPS_MAX_FILE_BYTES && by_points < SIZE_MAX / 2 ? (size_t)by_points
                                                                                   : AVM_MARKUPS_MAX_FILE_BYTES;
  AvmStatus st = avm_read_file(ctx, path, cap, data, size);
  if (st == AVM_ERR_LIMIT)
    return avm_fail(ctx, AVM_ERR_LIMIT,
                    "%s: markups file larger than %zu bytes (64 bytes per point of AvmLimits.max_polyline_points "
                    "%llu, at least %zu; raise max_polyline_points to read it)",
                    path, cap, (unsigned long long)avm_context_limits(ctx).max_polyline_points,
                    (size_t)AVM_MARKUPS_MAX_FILE_BYTES);
  return st;
}

/* The one file path of both public readers: the size-capped read, then the buffer parse with the file's path
 * as the source every message names. */
static AvmStatus read_path(AvmContext* ctx, const char* what, const char* path, DocumentReader reader, void* out) {
  if (!path || !*path) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "%s: no path given", what);
  char* data = NULL;
  size_t size = 0;
  AvmStatus st = read_markups_file(ctx, path, &data, &size);
  if (st != AVM_OK) return st;
  st = parse_buffer(ctx, what, path, data, size, reader, out);
  free(data);
  return st;
}

AvmStatus avm_markups_read_curve(AvmContext* ctx, const char* path, AvmPolyline** out) {
  if (!out) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "markups_read_curve: NULL output");
  *out = NULL;
  return read_path(ctx, "markups_read_curve", path, read_curve_document, out);
}

static int compare_point_labels(const void* a, const void* b) {
  const FilePoint* pa = *(const FilePoint* const*)a;
  const FilePoint* pb = *(const FilePoint* const*)b;
  int c = strcmp(pa->label, pb->label);
  if (c != 0) return c;
  return pa->index < pb->index ? -1 : (pa->index > pb->index ? 1 : 0);
}

static AvmStatus check_landmark_labels(AvmContext* ctx, const char* source, const FilePoint* points, size_t count) {
  for (size_t i = 0; i < count; ++i) {
    char what[128];
    describe_point(what, sizeof what, points[i].index, points[i].label);
    if (!points[i].label[0])
      return avm_fail(ctx, AVM_ERR_FORMAT, "%s: %s has an empty label; landmarks are identified by their label", source,
                      what);
    if (avm_check_name(ctx, what, points[i].label) != AVM_OK) return avm_markups_fail_in_source(ctx, AVM_ERR_FORMAT, source);
  }
  return AVM_OK;
}

/* Duplicates found by sorting (not pairwise) so a big point list stays n log n. */
static AvmStatus check_unique_labels(AvmContext* ctx, const char* source, const FilePoint* points, size_t count) {
  if (count < 2) return AVM_OK;
  const FilePoint** sorted = (const FilePoint**)malloc(count * sizeof *sorted);
  if (!sorted) return avm_fail(ctx, AVM_ERR_NO_MEMORY, "%s: out of memory checking %zu labels", source, count);
  for (size_t i = 0; i < count; ++i) sorted[i] = &points[i];
  qsort(sorted, count, sizeof *sorted, compare_point_labels);
  AvmStatus st = AVM_OK;
  for (size_t i = 1; i < count && st == AVM_OK; ++i)
    if (strcmp(sorted[i - 1]->label, sorted[i]->label) == 0)
      st = avm_fail(ctx, AVM_ERR_FORMAT, "%s: duplicate landmark label '%s' (control points %zu and %zu)", source,
                    sorted[i]->label, sorted[i - 1]->index, sorted[i]->index);
  free(sorted);
  return st;
}

/* Labels are already valid and unique, so the set is filled directly (avm_landmarks_set
 * would search linearly for each insert). */
static AvmStatus landmarks_from_points(AvmContext* ctx, const char* source, const FilePoint* points, size_t count,
                                       AvmLandmarks** out) {
  AvmLandmarks* set = avm_landmarks_create(ctx);
  if (!set) return avm_markups_fail_in_source(ctx, AVM_ERR_NO_MEMORY, source);
  if (count > 0) {
    set->points = (AvmLandmarkPoint*)calloc(count, sizeof *set->points);
    if (!set->points) {
      avm_landmarks_destroy(set);
      return avm_fail(ctx, AVM_ERR_NO_MEMORY, "%s: out of memory for %zu landmarks", source, count);
    }
    set->capacity = count;
  }
  for (size_t i = 0; i < count; ++i) {
    snprintf(set->points[i].label, sizeof set->points[i].label, "%s", points[i].label);
    memcpy(set->points[i].xyz, points[i].xyz, sizeof points[i].xyz);
  }
  set->count = count;
  *out = set;
  return AVM_OK;
}

static AvmStatus landmarks_from_document(AvmContext* ctx, const char* source, const cJSON* root, AvmLandmarks** out) {
  const cJSON* markup = NULL;
  AvmStatus st = find_markup(ctx, source, root, KIND_POINT_LIST, &markup);
  if (st != AVM_OK) return st;
  FilePoint* points = NULL;
  size_t count = 0;
  st = read_control_points(ctx, source, markup, &points, &count);
  if (st != AVM_OK) return st;
  st = check_landmark_labels(ctx, source, points, count);
  if (st == AVM_OK) st = check_unique_labels(ctx, source, points, count);
  if (st == AVM_OK) st = landmarks_from_points(ctx, source, points, count, out);
  free(points);
  return st;
}

static AvmStatus read_landmarks_document(AvmContext* ctx, const char* source, const cJSON* root, void* out) {
  return landmarks_from_document(ctx, source, root, (AvmLandmarks**)out);
}

AvmStatus avm_markups_parse_landmarks(AvmContext* ctx, const char* source, const char* json, size_t length,
                                      AvmLandmarks** landmarks_out) {
  if (!landmarks_out) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "markups_parse_landmarks: NULL output");
  *landmarks_out = NULL;
  return parse_buffer(ctx, "markups_parse_landmarks", source, json, length, read_landmarks_document, landmarks_out);
}

AvmStatus avm_markups_read_landmarks(AvmContext* ctx, const char* path, AvmLandmarks** out) {
  if (!out) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "markups_read_landmarks: NULL output");
  *out = NULL;
  return read_path(ctx, "markups_read_landmarks", path, read_landmarks_document, out);
}

static int is_valve_label(const char* label) {
  for (int i = 0; i < AVM_VALVE_LANDMARK_COUNT; ++i)
    if (strcmp(label, avm_valve_landmark_label(i)) == 0) return 1;
  return 0;
}

AvmStatus avm_landmarks_require_valve_labels(AvmContext* ctx, const char* source, const AvmLandmarks* landmarks,
                                             int allow_missing) {
  if (!source || !*source) source = "landmarks";
  if (!landmarks) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "%s: NULL landmark set", source);
  for (size_t i = 0; i < landmarks->count; ++i)
    if (!is_valve_label(landmarks->points[i].label))
      return avm_fail(ctx, AVM_ERR_FORMAT, "%s: landmark '%s' is not a valve landmark (expected H0 H1 H2 C01 C12 C20)",
                      source, landmarks->points[i].label);
  if (allow_missing) return AVM_OK;
  char missing[64] = "";
  for (int i = 0; i < AVM_VALVE_LANDMARK_COUNT; ++i) {
    const char* label = avm_valve_landmark_label(i);
    if (avm_landmarks_find(landmarks, label, NULL)) continue;
    size_t used = strlen(missing);
    snprintf(missing + used, sizeof missing - used, "%s%s", used ? " " : "", label);
  }
  if (missing[0])
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: missing valve landmark(s): %s (all of H0 H1 H2 C01 C12 C20 are needed)",
                    source, missing);
  return AVM_OK;
}
