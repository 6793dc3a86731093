/* Tests of avm_markups: Slicer .mrk.json round trips, Slicer-written files, RAS input,
 * and refusal of every kind of bad input with a message naming the source.
 * Usage: test_markups [Testing/Data directory] (defaults to AVM_TEST_DATA). */
#define _POSIX_C_SOURCE 200809L /* mkdtemp, opendir, truncate */
#include "avm/avm_markups.h"
#include "avm_test.h"
#include "test_files.h"

#include <dirent.h>
#include <float.h>
#include <locale.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static char g_tmpdir[256];

/* ------------------------------------------------------------ helpers */

static void tmp_path(char* out, size_t capacity, const char* name) { snprintf(out, capacity, "%s/%s", g_tmpdir, name); }

static int write_text(const char* path, const char* text) {
  FILE* f = fopen(path, "wb");
  if (!f) return 0;
  size_t n = strlen(text);
  int ok = fwrite(text, 1, n, f) == n;
  return fclose(f) == 0 && ok;
}

static int starts_with(const char* text, const char* prefix) { return strncmp(text, prefix, strlen(prefix)) == 0; }

/* Same bits, so -0.0 vs 0.0 and the last ulp both count. */
static int same_doubles(const double* a, const double* b, size_t n) { return memcmp(a, b, n * sizeof(double)) == 0; }

/* Number of entries of g_tmpdir whose name starts with prefix (temp files left over?). */
static int count_entries_with_prefix(const char* prefix) {
  DIR* d = opendir(g_tmpdir);
  int n = 0;
  if (!d) return -1;
  for (struct dirent* e; (e = readdir(d));)
    if (starts_with(e->d_name, prefix)) ++n;
  closedir(d);
  return n;
}

static void remove_tmpdir(void) {
  DIR* d = opendir(g_tmpdir);
  if (!d) return;
  for (struct dirent* e; (e = readdir(d));) {
    if (strcmp(e->d_name, ".") == 0 || strcmp(e->d_name, "..") == 0) continue;
    char p[512];
    snprintf(p, sizeof p, "%s/%s", g_tmpdir, e->d_name);
    unlink(p);
  }
  closedir(d);
  rmdir(g_tmpdir);
}

/* Awkward doubles: shortest-repr needs 17 digits, -0.0, subnormal, huge, tiny. */
static const double AWKWARD[] = {0.1,     1.0 / 3.0,  -0.0,      4.9406564584124654e-324, 1.7976931348623157e308,
                                 -2.5e-8, 123.456789, 1e21,      -987654.32109876543,     2.0 / 3.0,
                                 0.0,     -1.0,       3.0e-300,  12.5,                    -7.000000000000001};
enum { AWKWARD_COUNT = sizeof AWKWARD / sizeof AWKWARD[0] };

/* ------------------------------------------------------------ round trips */

static void test_open_curve_round_trip(AvmContext* ctx) {
  double xyz[3 * 5];
  for (int i = 0; i < 15; ++i) xyz[i] = AWKWARD[i % AWKWARD_COUNT];
  AvmPolyline* curve = avm_polyline_create(ctx, "leaflet0_attachment", 5, xyz, 0);
  AVM_CHECK(curve != NULL);
  char path[512];
  tmp_path(path, sizeof path, "open.mrk.json");
  AVM_CHECK_STATUS(avm_markups_write_curve(ctx, curve, path), AVM_OK);
  AVM_CHECK(avm_context_message(ctx)[0] == '\0'); /* cleared on success */

  AvmPolyline* back = NULL;
  AVM_CHECK_STATUS(avm_markups_read_curve(ctx, path, &back), AVM_OK);
  AVM_CHECK(back != NULL);
  if (back) {
    AVM_CHECK(strcmp(avm_polyline_name(back), "leaflet0_attachment") == 0);
    AVM_CHECK(avm_polyline_point_count(back) == 5);
    AVM_CHECK(!avm_polyline_is_closed(back));
    AVM_CHECK(same_doubles(avm_polyline_points(back), xyz, 15));
    AVM_CHECK(signbit(avm_polyline_points(back)[2])); /* -0.0 kept */
  }

  /* What Slicer needs to see in the file. */
  char* text = avm_test_read_file(path, NULL);
  AVM_CHECK(text != NULL);
  if (text) {
    AVM_CHECK_CONTAINS(text, "\"@schema\":\t\"https://raw.githubusercontent.com/slicer/slicer/master/Modules/Loadable/"
                             "Markups/Resources/Schema/markups-schema-v1.0.3.json#\"");
    AVM_CHECK_CONTAINS(text, "\"type\":\t\"Curve\"");
    AVM_CHECK_CONTAINS(text, "\"coordinateSystem\":\t\"LPS\"");
    AVM_CHECK_CONTAINS(text, "\"coordinateUnits\":\t\"mm\"");
    AVM_CHECK_CONTAINS(text, "\"labelFormat\":\t\"%N-%d\"");
    AVM_CHECK_CONTAINS(text, "\"lastUsedControlPointNumber\":\t5");
    AVM_CHECK_CONTAINS(text, "\"id\":\t\"1\"");
    AVM_CHECK_CONTAINS(text, "\"label\":\t\"leaflet0_attachment-5\"");
    AVM_CHECK_CONTAINS(text, "\"orientation\":\t[-1.0, -0.0, -0.0, -0.0, -1.0, -0.0, 0.0, 0.0, 1.0]");
    AVM_CHECK_CONTAINS(text, "\"positionStatus\":\t\"defined\"");
    AVM_CHECK_CONTAINS(text, "\"measurements\":\t[]");
    AVM_CHECK_CONTAINS(text, "\"glyphType\":\t\"Sphere3D\"");
    AVM_CHECK_CONTAINS(text, "\"position\":\t[0.1, 0.3333333333333333, -0.0]"); /* shortest exact digits */
    AVM_CHECK_CONTAINS(text, "[1.0, 0.5000076295109483, 0.5000076295109483]");      /* display as Slicer's */
    AVM_CHECK_CONTAINS(text, "\"opacity\":\t1.0,");
  }
  free(text);
  AVM_CHECK(count_entries_with_prefix(".avm-tmp") == 0);
  avm_polyline_destroy(back);
  avm_polyline_destroy(curve);
}

static void test_closed_curve_round_trip(AvmContext* ctx) {
  double xyz[3 * 4] = {10.25, -3.5, 7.0, 11.0, -2.0, 7.5, 9.75, -1.0, 8.0, 1.0 / 7.0, -1e-17, 6.0};
  AvmPolyline* ring = avm_polyline_create(ctx, "annulus", 4, xyz, 1);
  char path[512];
  tmp_path(path, sizeof path, "closed.mrk.json");
  AVM_CHECK_STATUS(avm_markups_write_curve(ctx, ring, path), AVM_OK);
  AvmPolyline* back = NULL;
  AVM_CHECK_STATUS(avm_markups_read_curve(ctx, path, &back), AVM_OK);
  if (back) {
    AVM_CHECK(avm_polyline_is_closed(back));
    AVM_CHECK(strcmp(avm_polyline_name(back), "annulus") == 0);
    AVM_CHECK(avm_polyline_point_count(back) == 4);
    AVM_CHECK(same_doubles(avm_polyline_points(back), xyz, 12));
  }
  char* text = avm_test_read_file(path, NULL);
  if (text) AVM_CHECK_CONTAINS(text, "\"type\":\t\"ClosedCurve\"");
  free(text);
  avm_polyline_destroy(back);
  avm_polyline_destroy(ring);
}

static void test_landmarks_round_trip(AvmContext* ctx) {
  AvmLandmarks* set = avm_landmarks_create(ctx);
  for (int i = 0; i < AVM_VALVE_LANDMARK_COUNT; ++i) {
    double p[3] = {AWKWARD[i], AWKWARD[i + 6], -AWKWARD[(i + 9) % AWKWARD_COUNT]};
    AVM_CHECK_STATUS(avm_landmarks_set(ctx, set, avm_valve_landmark_label(i), p), AVM_OK);
  }
  char path[512];
  tmp_path(path, sizeof path, "landmarks.mrk.json");
  AVM_CHECK_STATUS(avm_markups_write_landmarks(ctx, set, "valve_landmarks", path), AVM_OK);
  AvmLandmarks* back = NULL;
  AVM_CHECK_STATUS(avm_markups_read_landmarks(ctx, path, &back), AVM_OK);
  AVM_CHECK(avm_landmarks_count(back) == AVM_VALVE_LANDMARK_COUNT);
  for (int i = 0; i < AVM_VALVE_LANDMARK_COUNT; ++i) {
    double want[3], got[3];
    avm_landmarks_find(set, avm_valve_landmark_label(i), want);
    AVM_CHECK(avm_landmarks_find(back, avm_valve_landmark_label(i), got));
    AVM_CHECK_MSG(same_doubles(want, got, 3), "landmark %s", avm_valve_landmark_label(i));
    const char* label = avm_landmarks_get(back, (size_t)i, NULL);
    AVM_CHECK(label && strcmp(label, avm_valve_landmark_label(i)) == 0); /* file order kept */
  }
  AVM_CHECK_STATUS(avm_landmarks_require_valve_labels(ctx, path, back, 0), AVM_OK);
  char* text = avm_test_read_file(path, NULL);
  if (text) {
    AVM_CHECK_CONTAINS(text, "\"type\":\t\"Fiducial\"");
    AVM_CHECK_CONTAINS(text, "\"name\":\t\"valve_landmarks\"");
    AVM_CHECK_CONTAINS(text, "\"label\":\t\"C20\"");
  }
  free(text);

  /* An empty point list is a valid Slicer file and reads back empty. */
  AvmLandmarks* none = avm_landmarks_create(ctx);
  AVM_CHECK_STATUS(avm_markups_write_landmarks(ctx, none, NULL, path), AVM_OK);
  AvmLandmarks* none_back = NULL;
  AVM_CHECK_STATUS(avm_markups_read_landmarks(ctx, path, &none_back), AVM_OK);
  AVM_CHECK(none_back != NULL && avm_landmarks_count(none_back) == 0);
  avm_landmarks_destroy(none_back);
  avm_landmarks_destroy(none);
  avm_landmarks_destroy(back);
  avm_landmarks_destroy(set);
}

/* A host application (Qt) may switch LC_NUMERIC to a comma locale; files must still say '.'. */
static void test_round_trip_under_comma_locale(AvmContext* ctx) {
  const char* names[] = {"de_DE.UTF-8", "de_DE.utf8", "fr_FR.UTF-8", "C.UTF-8"};
  const char* chosen = NULL;
  for (size_t i = 0; i < sizeof names / sizeof names[0] && !chosen; ++i)
    if (setlocale(LC_NUMERIC, names[i]) && localeconv()->decimal_point[0] == ',') chosen = names[i];
  if (!chosen) {
    setlocale(LC_NUMERIC, "C");
    printf("note: no comma-decimal locale installed; locale round trip skipped\n");
    return;
  }
  double xyz[6] = {1.5, -2.25, 0.1, 3.0, 1.0 / 3.0, -7.75};
  AvmPolyline* curve = avm_polyline_create(ctx, "locale", 2, xyz, 0);
  char path[512];
  tmp_path(path, sizeof path, "locale.mrk.json");
  AVM_CHECK_STATUS(avm_markups_write_curve(ctx, curve, path), AVM_OK);
  AvmPolyline* back = NULL;
  AVM_CHECK_STATUS(avm_markups_read_curve(ctx, path, &back), AVM_OK);
  if (back) AVM_CHECK(same_doubles(avm_polyline_points(back), xyz, 6));
  setlocale(LC_NUMERIC, "C");
  char* text = avm_test_read_file(path, NULL);
  if (text) AVM_CHECK_CONTAINS(text, "[1.5, -2.25, 0.1]");
  free(text);
  avm_polyline_destroy(back);
  avm_polyline_destroy(curve);
}

/* ------------------------------------------------------------ files as Slicer writes them */

/* A curve placed on a model and saved by 3D Slicer 5.2 (File > Save): LPS, Slicer's
 * measurements and display block, and a last point that was never placed (Slicer writes
 * such points with "position": "" and "positionStatus": "undefined"). No "name": Slicer
 * names the node after the file. */
static const char SLICER5_CURVE[] =
    "{\n"
    "    \"@schema\": \"https://raw.githubusercontent.com/slicer/slicer/master/Modules/Loadable/Markups/Resources/Schema/"
    "markups-schema-v1.0.3.json#\",\n"
    "    \"markups\": [\n"
    "        {\n"
    "            \"type\": \"Curve\",\n"
    "            \"coordinateSystem\": \"LPS\",\n"
    "            \"coordinateUnits\": \"mm\",\n"
    "            \"locked\": false,\n"
    "            \"fixedNumberOfControlPoints\": false,\n"
    "            \"labelFormat\": \"%N-%d\",\n"
    "            \"lastUsedControlPointNumber\": 4,\n"
    "            \"controlPoints\": [\n"
    "                {\n"
    "                    \"id\": \"1\",\n"
    "                    \"label\": \"OC-1\",\n"
    "                    \"description\": \"\",\n"
    "                    \"associatedNodeID\": \"vtkMRMLModelNode4\",\n"
    "                    \"position\": [-21.648752212524415, 30.121145248413087, -112.09085083007813],\n"
    "                    \"orientation\": [-1.0, -0.0, -0.0, -0.0, -1.0, -0.0, 0.0, 0.0, 1.0],\n"
    "                    \"selected\": true,\n"
    "                    \"locked\": false,\n"
    "                    \"visibility\": true,\n"
    "                    \"positionStatus\": \"defined\"\n"
    "                },\n"
    "                {\n"
    "                    \"id\": \"2\",\n"
    "                    \"label\": \"OC-2\",\n"
    "                    \"description\": \"\",\n"
    "                    \"associatedNodeID\": \"vtkMRMLModelNode4\",\n"
    "                    \"position\": [-18.30312728881836, 33.45970153808594, -109.5],\n"
    "                    \"orientation\": [-1.0, -0.0, -0.0, -0.0, -1.0, -0.0, 0.0, 0.0, 1.0],\n"
    "                    \"selected\": true,\n"
    "                    \"locked\": false,\n"
    "                    \"visibility\": true,\n"
    "                    \"positionStatus\": \"defined\"\n"
    "                },\n"
    "                {\n"
    "                    \"id\": \"3\",\n"
    "                    \"label\": \"OC-3\",\n"
    "                    \"description\": \"\",\n"
    "                    \"associatedNodeID\": \"vtkMRMLModelNode4\",\n"
    "                    \"position\": [-14.0, 35.25, -106.8125],\n"
    "                    \"orientation\": [-1.0, -0.0, -0.0, -0.0, -1.0, -0.0, 0.0, 0.0, 1.0],\n"
    "                    \"selected\": true,\n"
    "                    \"locked\": false,\n"
    "                    \"visibility\": true,\n"
    "                    \"positionStatus\": \"defined\"\n"
    "                },\n"
    "                {\n"
    "                    \"id\": \"4\",\n"
    "                    \"label\": \"OC-4\",\n"
    "                    \"description\": \"\",\n"
    "                    \"associatedNodeID\": \"\",\n"
    "                    \"position\": \"\",\n"
    "                    \"orientation\": [-1.0, -0.0, -0.0, -0.0, -1.0, -0.0, 0.0, 0.0, 1.0],\n"
    "                    \"selected\": true,\n"
    "                    \"locked\": false,\n"
    "                    \"visibility\": true,\n"
    "                    \"positionStatus\": \"undefined\"\n"
    "                }\n"
    "            ],\n"
    "            \"measurements\": [\n"
    "                {\n"
    "                    \"name\": \"length\",\n"
    "                    \"enabled\": true,\n"
    "                    \"value\": 11.77,\n"
    "                    \"units\": \"mm\",\n"
    "                    \"printFormat\": \"%-#4.4g%s\"\n"
    "                },\n"
    "                {\n"
    "                    \"name\": \"curvature mean\",\n"
    "                    \"enabled\": false,\n"
    "                    \"printFormat\": \"%5.3f %s\"\n"
    "                },\n"
    "                {\n"
    "                    \"name\": \"curvature max\",\n"
    "                    \"enabled\": false,\n"
    "                    \"printFormat\": \"%5.3f %s\"\n"
    "                }\n"
    "            ],\n"
    "            \"display\": {\n"
    "                \"visibility\": true,\n"
    "                \"opacity\": 1.0,\n"
    "                \"color\": [0.4, 1.0, 1.0],\n"
    "                \"selectedColor\": [1.0, 0.5000076295109483, 0.5000076295109483],\n"
    "                \"activeColor\": [0.4, 1.0, 0.0],\n"
    "                \"propertiesLabelVisibility\": false,\n"
    "                \"pointLabelsVisibility\": true,\n"
    "                \"textScale\": 3.0,\n"
    "                \"glyphType\": \"Sphere3D\",\n"
    "                \"glyphScale\": 1.0,\n"
    "                \"glyphSize\": 5.0,\n"
    "                \"useGlyphScale\": true,\n"
    "                \"sliceProjection\": false,\n"
    "                \"sliceProjectionUseFiducialColor\": true,\n"
    "                \"sliceProjectionOutlinedBehindSlicePlane\": false,\n"
    "                \"sliceProjectionColor\": [1.0, 1.0, 1.0],\n"
    "                \"sliceProjectionOpacity\": 0.6,\n"
    "                \"lineThickness\": 0.2,\n"
    "                \"lineColorFadingStart\": 1.0,\n"
    "                \"lineColorFadingEnd\": 10.0,\n"
    "                \"lineColorFadingSaturation\": 1.0,\n"
    "                \"lineColorFadingHueOffset\": 0.0,\n"
    "                \"handlesInteractive\": false,\n"
    "                \"translationHandleVisibility\": true,\n"
    "                \"rotationHandleVisibility\": true,\n"
    "                \"scaleHandleVisibility\": true,\n"
    "                \"interactionHandleScale\": 3.0,\n"
    "                \"snapMode\": \"toVisibleSurface\"\n"
    "            }\n"
    "        }\n"
    "    ]\n"
    "}\n";

/* A point list of the six valve landmarks as Slicer 5 saves it (compact here: the
 * reader does not care about layout), with C12 still unplaced. */
static const char SLICER5_POINTS[] =
    "{\"@schema\": \"https://raw.githubusercontent.com/slicer/slicer/master/Modules/Loadable/Markups/Resources/Schema/"
    "markups-schema-v1.0.3.json#\", \"markups\": [{\"type\": \"Fiducial\", \"coordinateSystem\": \"LPS\","
    " \"coordinateUnits\": \"mm\", \"locked\": false, \"fixedNumberOfControlPoints\": false, \"labelFormat\": \"%N-%d\","
    " \"lastUsedControlPointNumber\": 6, \"controlPoints\": ["
    "{\"id\": \"1\", \"label\": \"H0\", \"description\": \"\", \"associatedNodeID\": \"vtkMRMLScalarVolumeNode1\","
    " \"position\": [12.5, -30.25, 101.0], \"orientation\": [-1.0, -0.0, -0.0, -0.0, -1.0, -0.0, 0.0, 0.0, 1.0],"
    " \"selected\": true, \"locked\": false, \"visibility\": true, \"positionStatus\": \"defined\"},"
    "{\"id\": \"2\", \"label\": \"H1\", \"description\": \"\", \"associatedNodeID\": \"vtkMRMLScalarVolumeNode1\","
    " \"position\": [2.0625, -41.5, 99.75], \"orientation\": [-1.0, -0.0, -0.0, -0.0, -1.0, -0.0, 0.0, 0.0, 1.0],"
    " \"selected\": true, \"locked\": false, \"visibility\": true, \"positionStatus\": \"defined\"},"
    "{\"id\": \"3\", \"label\": \"H2\", \"description\": \"\", \"associatedNodeID\": \"vtkMRMLScalarVolumeNode1\","
    " \"position\": [-8.125, -28.0, 100.5], \"orientation\": [-1.0, -0.0, -0.0, -0.0, -1.0, -0.0, 0.0, 0.0, 1.0],"
    " \"selected\": true, \"locked\": false, \"visibility\": true, \"positionStatus\": \"defined\"},"
    "{\"id\": \"4\", \"label\": \"C01\", \"description\": \"\", \"associatedNodeID\": \"vtkMRMLScalarVolumeNode1\","
    " \"position\": [9.0, -44.0, 118.2], \"orientation\": [-1.0, -0.0, -0.0, -0.0, -1.0, -0.0, 0.0, 0.0, 1.0],"
    " \"selected\": true, \"locked\": false, \"visibility\": true, \"positionStatus\": \"defined\"},"
    "{\"id\": \"5\", \"label\": \"C12\", \"description\": \"\", \"associatedNodeID\": \"\","
    " \"position\": \"\", \"orientation\": [-1.0, -0.0, -0.0, -0.0, -1.0, -0.0, 0.0, 0.0, 1.0],"
    " \"selected\": true, \"locked\": false, \"visibility\": true, \"positionStatus\": \"undefined\"},"
    "{\"id\": \"6\", \"label\": \"C20\", \"description\": \"\", \"associatedNodeID\": \"vtkMRMLScalarVolumeNode1\","
    " \"position\": [1.0e1, -2.0E+1, 3.0e-1], \"orientation\": [-1.0, -0.0, -0.0, -0.0, -1.0, -0.0, 0.0, 0.0, 1.0],"
    " \"selected\": false, \"locked\": true, \"visibility\": true, \"positionStatus\": \"defined\"}],"
    " \"measurements\": [], \"display\": {\"visibility\": true, \"opacity\": 1.0, \"color\": [0.4, 1.0, 1.0]}}]}\n";

static void test_slicer5_curve_file(AvmContext* ctx) {
  char path[512];
  tmp_path(path, sizeof path, "Leaflet 0 hinge.mrk.json");
  AVM_CHECK(write_text(path, SLICER5_CURVE));
  AvmPolyline* curve = NULL;
  AVM_CHECK_STATUS(avm_markups_read_curve(ctx, path, &curve), AVM_OK);
  AVM_CHECK(curve != NULL);
  if (!curve) return;
  const double want[9] = {-21.648752212524415, 30.121145248413087, -112.09085083007813, -18.30312728881836,
                          33.45970153808594,   -109.5,             -14.0,                35.25,
                          -106.8125};
  AVM_CHECK(avm_polyline_point_count(curve) == 3); /* the unplaced 4th point is skipped */
  AVM_CHECK(same_doubles(avm_polyline_points(curve), want, 9));
  AVM_CHECK(!avm_polyline_is_closed(curve));
  AVM_CHECK_MSG(strcmp(avm_polyline_name(curve), "Leaflet_0_hinge") == 0, "name '%s'", avm_polyline_name(curve));
  avm_polyline_destroy(curve);
}

static void test_slicer5_point_list(AvmContext* ctx) {
  AvmLandmarks* set = NULL;
  AVM_CHECK_STATUS(avm_markups_parse_landmarks(ctx, "points.mrk.json", SLICER5_POINTS, strlen(SLICER5_POINTS), &set),
                   AVM_OK);
  AVM_CHECK(avm_landmarks_count(set) == 5);
  double p[3];
  AVM_CHECK(avm_landmarks_find(set, "H1", p) && p[0] == 2.0625 && p[1] == -41.5 && p[2] == 99.75);
  AVM_CHECK(avm_landmarks_find(set, "C20", p) && p[0] == 10.0 && p[1] == -20.0 && p[2] == 0.3);
  AVM_CHECK(avm_landmarks_find(set, "C01", p) && p[2] == 118.2);
  AVM_CHECK(!avm_landmarks_find(set, "C12", p)); /* unplaced: absent */

  /* Unknown labels are the fitting layer's business; the helper names what is wrong. */
  AVM_CHECK_STATUS(avm_landmarks_require_valve_labels(ctx, "points.mrk.json", set, 1), AVM_OK);
  AVM_CHECK_STATUS(avm_landmarks_require_valve_labels(ctx, "points.mrk.json", set, 0), AVM_ERR_FORMAT);
  AVM_CHECK(starts_with(avm_context_message(ctx), "points.mrk.json: "));
  AVM_CHECK_CONTAINS(avm_context_message(ctx), "C12");
  double q[3] = {0, 0, 0};
  avm_landmarks_set(ctx, set, "STJ", q);
  AVM_CHECK_STATUS(avm_landmarks_require_valve_labels(ctx, "points.mrk.json", set, 1), AVM_ERR_FORMAT);
  AVM_CHECK_CONTAINS(avm_context_message(ctx), "'STJ'");
  AVM_CHECK_STATUS(avm_landmarks_require_valve_labels(ctx, NULL, NULL, 1), AVM_ERR_INVALID_ARGUMENT);
  avm_landmarks_destroy(set);
}

static void test_ras_and_defaults(AvmContext* ctx) {
  const char* ras =
      "{\"@schema\": \"https://raw.githubusercontent.com/slicer/slicer/master/Modules/Loadable/Markups/Resources/Schema/"
      "markups-schema-v1.0.0.json\", \"markups\": [{\"type\": \"ClosedCurve\", \"name\": \"stj\","
      " \"coordinateSystem\": \"RAS\", \"controlPoints\": ["
      "{\"position\": [1.5, -2.25, 3.0]}, {\"position\": [-0.5, 4.0, -6.125]}, {\"position\": [0.0, 0.0, 1.0]}]}]}";
  AvmPolyline* curve = NULL;
  AVM_CHECK_STATUS(avm_markups_parse_curve(ctx, "ras.mrk.json", ras, strlen(ras), &curve), AVM_OK);
  if (curve) {
    const double want[9] = {-1.5, 2.25, 3.0, 0.5, -4.0, -6.125, -0.0, -0.0, 1.0};
    AVM_CHECK(same_doubles(avm_polyline_points(curve), want, 9));
    AVM_CHECK(avm_polyline_is_closed(curve));
    AVM_CHECK(strcmp(avm_polyline_name(curve), "stj") == 0);
  }
  avm_polyline_destroy(curve);

  /* No coordinateSystem, no @schema, coded-entry units, no positionStatus: Slicer reads LPS. */
  const char* bare =
      "{\"markups\": [{\"type\": \"Line\", \"controlPoints\": []}, {\"type\": \"Curve\","
      " \"coordinateUnits\": [\"mm\", \"UCUM\", \"millimeter\"], \"controlPoints\": ["
      "{\"position\": [1, 2, 3]}, {\"position\": [4, 5, 6], \"positionStatus\": \"preview\"},"
      " {\"position\": [7, 8, 9]}]}]}";
  curve = NULL;
  AVM_CHECK_STATUS(avm_markups_parse_curve(ctx, "/data/case 7/hinge-line.json", bare, strlen(bare), &curve), AVM_OK);
  if (curve) {
    const double want[6] = {1, 2, 3, 7, 8, 9};
    AVM_CHECK(avm_polyline_point_count(curve) == 2);
    AVM_CHECK(same_doubles(avm_polyline_points(curve), want, 6));
    AVM_CHECK_MSG(strcmp(avm_polyline_name(curve), "hinge-line") == 0, "name '%s'", avm_polyline_name(curve));
  }
  avm_polyline_destroy(curve);

  /* A buffer need not be NUL-terminated: only length bytes are read. */
  const char* small = "{\"markups\":[{\"type\":\"Curve\",\"controlPoints\":[{\"position\":[1,2,3]},{\"position\":[4,5,6]}]}]}";
  size_t n = strlen(small);
  char* buf = (char*)malloc(n);
  memcpy(buf, small, n);
  curve = NULL;
  AVM_CHECK_STATUS(avm_markups_parse_curve(ctx, NULL, buf, n, &curve), AVM_OK);
  AVM_CHECK(curve && avm_polyline_name(curve)[0] == '\0');
  avm_polyline_destroy(curve);
  free(buf);
}

/* ------------------------------------------------------------ bad input */

typedef enum Reader { CURVE, LANDMARKS } Reader;

typedef struct BadCase {
  const char* what;
  Reader reader;
  AvmStatus status;
  const char* needle; /* part of the message after the source */
  const char* json;
} BadCase;

#define CP(pos) "{\"label\": \"P\", \"position\": " pos "}"
#define CURVE_DOC(points) "{\"markups\": [{\"type\": \"Curve\", \"controlPoints\": [" points "]}]}"
#define POINTS_DOC(points) "{\"markups\": [{\"type\": \"Fiducial\", \"controlPoints\": [" points "]}]}"
#define LM(label, pos) "{\"label\": \"" label "\", \"position\": " pos "}"

static const BadCase BAD_CASES[] = {
    {"invalid JSON", CURVE, AVM_ERR_FORMAT, "invalid JSON at byte offset 13 (line 1, near '}')", "{\"markups\": [}"},
    {"truncated JSON", CURVE, AVM_ERR_FORMAT, "invalid JSON at byte offset", "{\"markups\": [{\"type\": \"Cu"},
    {"invalid JSON on line 3", LANDMARKS, AVM_ERR_FORMAT, "(line 3, near '", "{\n \"markups\": [],\n oops}"},
    {"empty input", CURVE, AVM_ERR_FORMAT, "empty file", ""},
    {"trailing text", CURVE, AVM_ERR_FORMAT, "unexpected text after the document at byte offset",
     CURVE_DOC(CP("[1,2,3]") "," CP("[4,5,6]")) " x"},
    {"top level array", CURVE, AVM_ERR_FORMAT, "top level is an array", "[]"},
    {"missing markups", CURVE, AVM_ERR_FORMAT, "no \"markups\" array", "{\"markup\": []}"},
    {"markups not an array", LANDMARKS, AVM_ERR_FORMAT, "\"markups\" is an object", "{\"markups\": {}}"},
    {"empty markups", LANDMARKS, AVM_ERR_FORMAT, "\"markups\" array is empty", "{\"markups\": []}"},
    {"markup without type", CURVE, AVM_ERR_FORMAT, "markup 1 has no \"type\"", "{\"markups\": [{\"controlPoints\": []}]}"},
    {"curve from a point list", CURVE, AVM_ERR_FORMAT, "no Curve or ClosedCurve markup; the file holds: Fiducial",
     POINTS_DOC(LM("H0", "[1,2,3]"))},
    {"curve from lines and point lists", CURVE, AVM_ERR_FORMAT, "the file holds: Fiducial, Line",
     "{\"markups\": [{\"type\": \"Fiducial\"}, {\"type\": \"Line\"}, {\"type\": \"Fiducial\"}]}"},
    {"points from a curve file", LANDMARKS, AVM_ERR_FORMAT, "no Fiducial (point list) markup; the file holds: Curve",
     CURVE_DOC(CP("[1,2,3]"))},
    {"no controlPoints", CURVE, AVM_ERR_FORMAT, "no \"controlPoints\" array", "{\"markups\": [{\"type\": \"Curve\"}]}"},
    {"controlPoints not an array", CURVE, AVM_ERR_FORMAT, "\"controlPoints\" is a string",
     "{\"markups\": [{\"type\": \"Curve\", \"controlPoints\": \"1,2,3\"}]}"},
    {"control point not an object", CURVE, AVM_ERR_FORMAT, "control point 2 is a number",
     CURVE_DOC(CP("[1,2,3]") ", 5")},
    {"point without position", CURVE, AVM_ERR_FORMAT, "control point 2 ('P') has no \"position\"",
     CURVE_DOC(CP("[1,2,3]") ", {\"label\": \"P\"}")},
    {"position of 2 numbers", CURVE, AVM_ERR_FORMAT, "\"position\" is not an array of 3 numbers",
     CURVE_DOC(CP("[1,2,3]") "," CP("[4,5]"))},
    {"position of 4 numbers", CURVE, AVM_ERR_FORMAT, "\"position\" is not an array of 3 numbers",
     CURVE_DOC(CP("[1,2,3]") "," CP("[4,5,6,7]"))},
    {"position a string", CURVE, AVM_ERR_FORMAT, "\"position\" is not an array of 3 numbers",
     CURVE_DOC(CP("[1,2,3]") "," CP("\"4 5 6\""))},
    {"string coordinate", CURVE, AVM_ERR_FORMAT, "position[1] is a string, expected a number",
     CURVE_DOC(CP("[1,2,3]") "," CP("[4,\"5\",6]"))},
    {"null coordinate", LANDMARKS, AVM_ERR_FORMAT, "position[2] is null", POINTS_DOC(LM("H0", "[1,2,null]"))},
    {"infinite coordinate", CURVE, AVM_ERR_FORMAT, "position[0] is not a finite number",
     CURVE_DOC(CP("[1e999,2,3]") "," CP("[4,5,6]"))},
    {"NaN literal", CURVE, AVM_ERR_FORMAT, "invalid JSON", CURVE_DOC(CP("[NaN,2,3]") "," CP("[4,5,6]"))},
    {"a curve of one point", CURVE, AVM_ERR_FORMAT, "1 defined control point; a curve needs at least 2",
     CURVE_DOC(CP("[1,2,3]"))},
    {"a curve of no points", CURVE, AVM_ERR_FORMAT, "0 defined control points", CURVE_DOC("")},
    {"one point left after undefined ones", CURVE, AVM_ERR_FORMAT, "1 defined control point",
     CURVE_DOC(CP("[1,2,3]") ", {\"position\": \"\", \"positionStatus\": \"undefined\"}")},
    {"unknown positionStatus", CURVE, AVM_ERR_FORMAT, "unknown positionStatus 'missing'",
     CURVE_DOC(CP("[1,2,3]") ", {\"position\": [4,5,6], \"positionStatus\": \"missing\"}")},
    {"positionStatus not a string", CURVE, AVM_ERR_FORMAT, "\"positionStatus\" is a boolean",
     CURVE_DOC(CP("[1,2,3]") ", {\"position\": [4,5,6], \"positionStatus\": true}")},
    {"unknown coordinateSystem", CURVE, AVM_ERR_FORMAT, "unknown coordinateSystem 'IJK' (expected LPS or RAS)",
     "{\"markups\": [{\"type\": \"Curve\", \"coordinateSystem\": \"IJK\", \"controlPoints\": []}]}"},
    {"lower-case coordinateSystem", CURVE, AVM_ERR_FORMAT, "unknown coordinateSystem 'ras'",
     "{\"markups\": [{\"type\": \"Curve\", \"coordinateSystem\": \"ras\", \"controlPoints\": []}]}"},
    {"numeric coordinateSystem", LANDMARKS, AVM_ERR_FORMAT, "\"coordinateSystem\" is a number",
     "{\"markups\": [{\"type\": \"Fiducial\", \"coordinateSystem\": 0, \"controlPoints\": []}]}"},
    {"micrometre units", CURVE, AVM_ERR_FORMAT, "coordinateUnits 'um' is not supported",
     "{\"markups\": [{\"type\": \"Curve\", \"coordinateUnits\": \"um\", \"controlPoints\": []}]}"},
    {"foreign schema", CURVE, AVM_ERR_FORMAT, "not a Slicer markups schema",
     "{\"@schema\": \"https://example.org/markups-schema-v2.0.0.json#\", \"markups\": []}"},
    {"schema not a string", CURVE, AVM_ERR_FORMAT, "\"@schema\" is a number", "{\"@schema\": 1, \"markups\": []}"},
    {"curve name with a space", CURVE, AVM_ERR_FORMAT, "name 'my curve' has a character",
     "{\"markups\": [{\"type\": \"Curve\", \"name\": \"my curve\", \"controlPoints\": [" CP("[1,2,3]") "," CP(
         "[4,5,6]") "]}]}"},
    {"landmark with empty label", LANDMARKS, AVM_ERR_FORMAT, "control point 2 has an empty label",
     POINTS_DOC(LM("H0", "[1,2,3]") "," LM("", "[4,5,6]"))},
    {"landmark without label", LANDMARKS, AVM_ERR_FORMAT, "control point 1 has an empty label",
     POINTS_DOC("{\"position\": [1,2,3]}")},
    {"landmark label not a string", LANDMARKS, AVM_ERR_FORMAT, "\"label\" is a number",
     POINTS_DOC("{\"label\": 3, \"position\": [1,2,3]}")},
    {"duplicate landmark labels", LANDMARKS, AVM_ERR_FORMAT,
     "duplicate landmark label 'H1' (control points 2 and 4)",
     POINTS_DOC(LM("H0", "[1,2,3]") "," LM("H1", "[4,5,6]") "," LM("H2", "[7,8,9]") "," LM("H1", "[1,1,1]"))},
    {"landmark label with a space", LANDMARKS, AVM_ERR_FORMAT, "has a character other than",
     POINTS_DOC(LM("H 0", "[1,2,3]"))},
    {"landmark label with a slash", LANDMARKS, AVM_ERR_FORMAT, "control point 1 ('C0/1')",
     POINTS_DOC(LM("C0/1", "[1,2,3]"))},
    {"landmark label too long", LANDMARKS, AVM_ERR_FORMAT, "longer than 63",
     POINTS_DOC(LM("L1234567890123456789012345678901234567890123456789012345678901234", "[1,2,3]"))},
};

static void test_bad_inputs(AvmContext* ctx) {
  const char* source = "/cases/p042/bad-input.mrk.json";
  for (size_t i = 0; i < sizeof BAD_CASES / sizeof BAD_CASES[0]; ++i) {
    const BadCase* c = &BAD_CASES[i];
    AvmStatus st;
    if (c->reader == CURVE) {
      AvmPolyline* curve = (AvmPolyline*)1;
      st = avm_markups_parse_curve(ctx, source, c->json, strlen(c->json), &curve);
      AVM_CHECK_MSG(curve == NULL, "%s: output not NULL", c->what);
    } else {
      AvmLandmarks* set = (AvmLandmarks*)1;
      st = avm_markups_parse_landmarks(ctx, source, c->json, strlen(c->json), &set);
      AVM_CHECK_MSG(set == NULL, "%s: output not NULL", c->what);
    }
    const char* msg = avm_context_message(ctx);
    AVM_CHECK_MSG(st == c->status, "%s: got %s (%s)", c->what, avm_status_name(st), msg);
    AVM_CHECK_MSG(starts_with(msg, source) && strstr(msg, c->needle), "%s: message '%s' lacks '%s'", c->what, msg,
                  c->needle);
  }
}

static void test_limits_and_io(AvmContext* ctx) {
  /* max_polyline_points bounds control points per markup (curves and point lists). */
  AvmLimits limits = avm_context_limits(ctx), small = limits;
  small.max_polyline_points = 2;
  avm_context_set_limits(ctx, &small);
  const char* three = CURVE_DOC(CP("[1,2,3]") "," CP("[4,5,6]") "," CP("[7,8,9]"));
  AvmPolyline* curve = NULL;
  AVM_CHECK_STATUS(avm_markups_parse_curve(ctx, "big.mrk.json", three, strlen(three), &curve), AVM_ERR_LIMIT);
  AVM_CHECK(starts_with(avm_context_message(ctx), "big.mrk.json: "));
  AVM_CHECK_CONTAINS(avm_context_message(ctx), "raise AvmLimits.max_polyline_points");
  const char* pts = POINTS_DOC(LM("A", "[1,2,3]") "," LM("B", "[4,5,6]") "," LM("C", "[7,8,9]"));
  AvmLandmarks* set = NULL;
  AVM_CHECK_STATUS(avm_markups_parse_landmarks(ctx, "big.mrk.json", pts, strlen(pts), &set), AVM_ERR_LIMIT);
  avm_context_set_limits(ctx, &limits);
  AVM_CHECK_STATUS(avm_markups_parse_curve(ctx, "big.mrk.json", three, strlen(three), &curve), AVM_OK);
  avm_polyline_destroy(curve);

  /* A file over the size limit is refused before it is read (a sparse file costs nothing). */
  char path[512];
  tmp_path(path, sizeof path, "huge.mrk.json");
  AVM_CHECK(write_text(path, "{}"));
  AVM_CHECK(truncate(path, (off_t)AVM_MARKUPS_MAX_FILE_BYTES + 1) == 0);
  curve = NULL;
  AVM_CHECK_STATUS(avm_markups_read_curve(ctx, path, &curve), AVM_ERR_LIMIT);
  AVM_CHECK(starts_with(avm_context_message(ctx), path));
  unlink(path);

  tmp_path(path, sizeof path, "does-not-exist.mrk.json");
  AVM_CHECK_STATUS(avm_markups_read_landmarks(ctx, path, &set), AVM_ERR_IO);
  AVM_CHECK(set == NULL);
  AVM_CHECK(starts_with(avm_context_message(ctx), path));
  AVM_CHECK_STATUS(avm_markups_read_curve(ctx, g_tmpdir, &curve), AVM_ERR_IO); /* a directory */

  /* Writing: caller errors, and an unwritable destination leaves nothing behind. */
  double xyz[6] = {0, 0, 0, 1, 1, 1};
  curve = avm_polyline_create(ctx, "c", 2, xyz, 0);
  AVM_CHECK_STATUS(avm_markups_write_curve(ctx, NULL, "x.mrk.json"), AVM_ERR_INVALID_ARGUMENT);
  AVM_CHECK_STATUS(avm_markups_write_curve(ctx, curve, NULL), AVM_ERR_INVALID_ARGUMENT);
  AVM_CHECK_STATUS(avm_markups_write_landmarks(ctx, NULL, "n", "x.mrk.json"), AVM_ERR_INVALID_ARGUMENT);
  set = avm_landmarks_create(ctx);
  tmp_path(path, sizeof path, "named.mrk.json");
  AVM_CHECK_STATUS(avm_markups_write_landmarks(ctx, set, "bad name", path), AVM_ERR_INVALID_ARGUMENT);
  AVM_CHECK(starts_with(avm_context_message(ctx), path));
  tmp_path(path, sizeof path, "no-such-dir/out.mrk.json");
  AVM_CHECK_STATUS(avm_markups_write_curve(ctx, curve, path), AVM_ERR_IO);
  AVM_CHECK(starts_with(avm_context_message(ctx), path));
  AVM_CHECK(count_entries_with_prefix(".avm-tmp") == 0);
  AvmPolyline* unused = NULL;
  AVM_CHECK_STATUS(avm_markups_parse_curve(ctx, "s", NULL, 0, &unused), AVM_ERR_INVALID_ARGUMENT);
  AVM_CHECK_STATUS(avm_markups_read_curve(ctx, "x", NULL), AVM_ERR_INVALID_ARGUMENT);
  avm_landmarks_destroy(set);
  avm_polyline_destroy(curve);
}

/* Every file of the bad-input corpus must be refused by both readers, with a format
 * error whose message starts with the file's path. */
static void test_bad_corpus(AvmContext* ctx, const char* data_dir) {
  char dir[1024];
  snprintf(dir, sizeof dir, "%s/bad/markups", data_dir);
  DIR* d = opendir(dir);
  AVM_CHECK_MSG(d != NULL, "cannot open %s", dir);
  if (!d) return;
  int files = 0;
  for (struct dirent* e; (e = readdir(d));) {
    size_t len = strlen(e->d_name);
    if (len < 5 || strcmp(e->d_name + len - 5, ".json") != 0) continue;
    char path[2048];
    snprintf(path, sizeof path, "%s/%s", dir, e->d_name);
    ++files;
    AvmPolyline* curve = NULL;
    AvmStatus st = avm_markups_read_curve(ctx, path, &curve);
    AVM_CHECK_MSG(st == AVM_ERR_FORMAT && curve == NULL, "%s read as a curve: %s", e->d_name, avm_status_name(st));
    AVM_CHECK_MSG(starts_with(avm_context_message(ctx), path), "%s: message '%s'", e->d_name, avm_context_message(ctx));
    avm_polyline_destroy(curve);
    AvmLandmarks* set = NULL;
    st = avm_markups_read_landmarks(ctx, path, &set);
    AVM_CHECK_MSG(st == AVM_ERR_FORMAT && set == NULL, "%s read as landmarks: %s", e->d_name, avm_status_name(st));
    AVM_CHECK_MSG(starts_with(avm_context_message(ctx), path), "%s: message '%s'", e->d_name, avm_context_message(ctx));
    avm_landmarks_destroy(set);
  }
  closedir(d);
  AVM_CHECK_MSG(files >= 12, "only %d corpus files in %s", files, dir);
  printf("bad markups corpus: %d files refused\n", files);
}

int main(int argc, char** argv) {
#ifdef AVM_TEST_DATA
  const char* data_dir = argc > 1 ? argv[1] : AVM_TEST_DATA;
#else
  const char* data_dir = argc > 1 ? argv[1] : "Testing/Data";
#endif
  snprintf(g_tmpdir, sizeof g_tmpdir, "/tmp/avm-test-markups-XXXXXX");
  if (!mkdtemp(g_tmpdir)) {
    perror("mkdtemp");
    return 1;
  }
  AvmContext* ctx = avm_context_create();
  test_open_curve_round_trip(ctx);
  test_closed_curve_round_trip(ctx);
  test_landmarks_round_trip(ctx);
  test_round_trip_under_comma_locale(ctx);
  test_slicer5_curve_file(ctx);
  test_slicer5_point_list(ctx);
  test_ras_and_defaults(ctx);
  test_bad_inputs(ctx);
  test_limits_and_io(ctx);
  test_bad_corpus(ctx, data_dir);
  avm_context_destroy(ctx);
  remove_tmpdir();
  return AVM_TEST_EXIT_CODE();
}
