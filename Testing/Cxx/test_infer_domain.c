/* A CT against its model's training data (infer/avm_infer_domain.c) and the localiser chosen for a CT
 * (infer/avm_infer_choose.c, avm_infer_domain.h). The sidecar's "training_data" is read (absent: nothing
 * known, no warning) and every malformed form refused naming the sidecar and the field; a CT is warned
 * about per axis only beyond the 5 % slack (4 % inside, 6 % outside), the crop's percentiles are the
 * nearest-rank ones and warned about beyond 0.05; the JSON form parses back with its warnings escaped
 * and reports the length it needed when cut. The localiser choice, with the shipped models (skipped
 * without them): a CT of the training size keeps the model, one 200 mm a side switches to the
 * any-field-of-view model and says why, with no such model installed the model is kept and the summary
 * says the valve may be lost, and a file that is not a model is refused with its name, the model
 * unchanged. */
#define _POSIX_C_SOURCE 200809L /* mkdtemp */
#include <cjson/cJSON.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "avm/avm_infer.h"
#include "avm/avm_infer_domain.h"
#include "avm/avm_io.h"
#include "avm_infer_domain_internal.h"
#include "avm_test.h"

/* training_data with spacing 0.5-0.8 mm, field of view 100-120 mm, crop percentiles [-1, -0.5, 0] to
 * [-0.5, -0.4, 0.1]; extra is spliced in after the groups (e.g. to override one). */
static const char* kGoodTrainingData =
    "{\"spacing_mm\": {\"min\": [0.5, 0.5, 0.5], \"max\": [0.8, 0.8, 0.8]},"
    " \"field_of_view_mm\": {\"min\": [100, 100, 100], \"max\": [120, 120, 120]},"
    " \"crop_percentiles\": {\"p\": [1, 50, 99], \"min\": [-1, -0.5, 0], \"max\": [-0.5, -0.4, 0.1]}}";

/* Parses "{\"training_data\": <td>}" and reads it as the sidecar "model.json". */
static AvmStatus parse_td(AvmContext* ctx, const char* td, AvmDomainRanges* r) {
  char text[2048];
  snprintf(text, sizeof text, "{\"format\": \"avm-unetdisp\", \"training_data\": %s}", td);
  cJSON* root = cJSON_Parse(text);
  AVM_CHECK_MSG(root != NULL, "test JSON does not parse: %s", text);
  AvmStatus st = avm_domain_parse(ctx, "model.json", root, r);
  cJSON_Delete(root);
  return st;
}

/* One malformed training_data: refused as a format error naming the sidecar and the fault. */
static void check_refused(AvmContext* ctx, const char* td, const char* fault) {
  AvmDomainRanges r;
  AVM_CHECK_STATUS(parse_td(ctx, td, &r), AVM_ERR_FORMAT);
  AVM_CHECK(!r.known);
  AVM_CHECK_CONTAINS(avm_context_message(ctx), "model.json");
  AVM_CHECK_CONTAINS(avm_context_message(ctx), fault);
}

static void test_parse(AvmContext* ctx) {
  AvmDomainRanges r;
  cJSON* none = cJSON_Parse("{\"format\": \"avm-unetdisp\"}");
  AVM_CHECK_STATUS(avm_domain_parse(ctx, "model.json", none, &r), AVM_OK);
  AVM_CHECK(!r.known); /* models shipped before training_data: nothing known, not an error */
  cJSON_Delete(none);

  AVM_CHECK_STATUS(parse_td(ctx, kGoodTrainingData, &r), AVM_OK);
  AVM_CHECK(r.known);
  AVM_CHECK(r.spacing_min[2] == 0.5 && r.spacing_max[0] == 0.8 && r.fov_min[1] == 100 && r.fov_max[2] == 120);
  AVM_CHECK(r.pct_min[1] == -0.5 && r.pct_max[2] == 0.1);

  check_refused(ctx, "[1, 2]", "training_data is not an object");
  check_refused(ctx, "{\"field_of_view_mm\": {\"min\": [1, 1, 1], \"max\": [2, 2, 2]}}",
                "training_data.spacing_mm is missing");
  check_refused(ctx, "{\"spacing_mm\": {\"min\": [0.5, 0.5], \"max\": [0.8, 0.8, 0.8]}}",
                "spacing_mm.min is not 3 numbers");
  check_refused(ctx, "{\"spacing_mm\": {\"min\": [0.5, \"a\", 0.5], \"max\": [0.8, 0.8, 0.8]}}",
                "spacing_mm.min[1] is not a finite number");
  check_refused(ctx, "{\"spacing_mm\": {\"min\": [0.5, 0.5, 1e999], \"max\": [0.8, 0.8, 0.8]}}",
                "spacing_mm.min[2] is not a finite number");
  check_refused(ctx, "{\"spacing_mm\": {\"min\": [0.5, 0.9, 0.5], \"max\": [0.8, 0.8, 0.8]}}",
                "spacing_mm min[1] > max[1]");
  check_refused(ctx,
                "{\"spacing_mm\": {\"min\": [0.5, 0.5, 0.5], \"max\": [0.8, 0.8, 0.8]},"
                " \"field_of_view_mm\": {\"min\": [100, 100, 100], \"max\": [120, 120, 120]},"
                " \"crop_percentiles\": {\"p\": [5, 50, 95], \"min\": [-1, -0.5, 0], \"max\": [-0.5, -0.4, 0.1]}}",
                "crop_percentiles.p must be [1, 50, 99]");
  check_refused(ctx,
                "{\"spacing_mm\": {\"min\": [0.5, 0.5, 0.5], \"max\": [0.8, 0.8, 0.8]},"
                " \"field_of_view_mm\": {\"min\": [100, 100, 100], \"max\": [120, 120, 120]}}",
                "training_data.crop_percentiles is missing");
}

static AvmVolume* volume(AvmContext* ctx, int32_t n0, int32_t n1, int32_t n2, double s0, double s1, double s2) {
  const int32_t dims[3] = {n0, n1, n2};
  const double spacing[3] = {s0, s1, s2}, origin[3] = {0, 0, 0};
  AvmVolume* v = avm_volume_create(ctx, dims, spacing, origin, NULL);
  AVM_CHECK_MSG(v != NULL, "%s", avm_context_message(ctx));
  return v;
}

static int count_containing(const AvmInferDomain* d, const char* needle) {
  int n = 0;
  for (int w = 0; w < d->n_warnings; ++w) n += strstr(d->warnings[w], needle) != NULL;
  return n;
}

static void test_check(AvmContext* ctx) {
  AvmDomainRanges r;
  AVM_CHECK_STATUS(parse_td(ctx, kGoodTrainingData, &r), AVM_OK);
  /* the crop: 1001 values -1.000, -0.999, ..., 0.000; nearest-rank percentiles at indices 10, 500, 990 */
  float crop[1001];
  for (int i = 0; i <= 1000; ++i) crop[i] = (float)(-1.0 + i / 1000.0);
  for (int i = 0; i < 1000; i += 7) { /* stored shuffled: the check sorts a copy */
    float t = crop[i];
    crop[i] = crop[1000 - i];
    crop[1000 - i] = t;
  }
  const float crop_before = crop[7];
  AvmInferDomain d;

  /* inside: spacing 0.8 mm, 150 voxels = 120 mm on every axis (the range's top) */
  AvmVolume* v = volume(ctx, 150, 150, 150, 0.8, 0.8, 0.8);
  float inside[3] = {-0.8f, -0.45f, 0.05f};
  if (v) {
    avm_domain_check(&r, v, inside, 3, &d);
    AVM_CHECK(d.known);
    AVM_CHECK_MSG(d.n_warnings == 0, "%d warnings, first: %s", d.n_warnings, d.n_warnings ? d.warnings[0] : "");
    AVM_CHECK_NEAR(d.fov_mm[1], 120.0, 1e-9);
    AVM_CHECK_NEAR(d.spacing_mm[2], 0.8, 1e-12);
  }
  avm_volume_destroy(v);

  /* the crop's percentiles are nearest-rank, and the crop itself is left as it was */
  v = volume(ctx, 150, 150, 150, 0.8, 0.8, 0.8);
  if (v) {
    avm_domain_check(&r, v, crop, 1001, &d);
    AVM_CHECK_NEAR(d.crop_percentiles[0], -0.990, 1e-6);
    AVM_CHECK_NEAR(d.crop_percentiles[1], -0.500, 1e-6);
    AVM_CHECK_NEAR(d.crop_percentiles[2], -0.010, 1e-6);
    AVM_CHECK(crop[7] == crop_before);
    /* the 99th percentile -0.01 is below the training crops' 0 by less than 0.05: no warning; the 1st,
     * -0.99, is within [-1, -0.5]; the median -0.5 is at the range's end */
    AVM_CHECK_MSG(d.n_warnings == 0, "%d warnings, first: %s", d.n_warnings, d.n_warnings ? d.warnings[0] : "");
    float low[3] = {-0.8f, -0.56f, 0.05f}; /* median 0.06 below the range: warned, named */
    avm_domain_check(&r, v, low, 3, &d);
    AVM_CHECK(d.n_warnings == 1 && count_containing(&d, "50th intensity percentile") == 1);
  }
  avm_volume_destroy(v);

  /* 5 % slack: spacing 0.832 (4 % over 0.8) and a 124.8 mm field of view pass, 0.848 (6 %) on j is warned
   * about, naming the axis */
  v = volume(ctx, 150, 150, 150, 0.832, 0.848, 0.832);
  if (v) {
    avm_domain_check(&r, v, NULL, 0, &d);
    AVM_CHECK(count_containing(&d, "voxel spacing along j 0.848 mm") == 1);
    AVM_CHECK(count_containing(&d, "voxel spacing along i") == 0 && count_containing(&d, "voxel spacing along k") == 0);
    AVM_CHECK(count_containing(&d, "field of view along j 127.2 mm") == 1); /* 150 x 0.848 = 6 % over 120 */
    AVM_CHECK(count_containing(&d, "field of view along i") == 0);
    AVM_CHECK(d.crop_percentiles[0] == 0 && d.crop_percentiles[2] == 0); /* no crop: none computed */
  }
  avm_volume_destroy(v);

  /* too small a field of view and too fine a spacing on every axis: six warnings, one per fault */
  v = volume(ctx, 100, 100, 100, 0.3, 0.3, 0.3);
  if (v) {
    avm_domain_check(&r, v, NULL, 0, &d);
    AVM_CHECK(d.n_warnings == 6);
    AVM_CHECK(count_containing(&d, "voxel spacing") == 3 && count_containing(&d, "field of view") == 3);
    /* and with a crop far off on all three percentiles too: 9 faults, at most AVM_DOMAIN_MAX_WARNINGS kept */
    float off[3] = {0.5f, 0.5f, 0.9f};
    avm_domain_check(&r, v, off, 3, &d);
    AVM_CHECK(d.n_warnings == AVM_DOMAIN_MAX_WARNINGS);
  }

  /* nothing known: no warning, but the CT is still described */
  AvmDomainRanges unknown;
  memset(&unknown, 0, sizeof unknown);
  if (v) {
    avm_domain_check(&unknown, v, crop, 1001, &d);
    AVM_CHECK(!d.known && d.n_warnings == 0);
    AVM_CHECK_NEAR(d.fov_mm[0], 30.0, 1e-9);
    AVM_CHECK_NEAR(d.crop_percentiles[1], -0.5, 1e-6);
  }
  avm_volume_destroy(v);
}

static void test_json(void) {
  AvmInferDomain d;
  memset(&d, 0, sizeof d);
  d.known = 1;
  d.spacing_mm[0] = 0.5, d.spacing_mm[1] = 0.75, d.spacing_mm[2] = 1.25;
  d.fov_mm[0] = 100, d.fov_mm[1] = 110, d.fov_mm[2] = 90;
  d.crop_percentiles[0] = -1, d.crop_percentiles[1] = -0.5, d.crop_percentiles[2] = 0.25;
  d.n_warnings = 2;
  snprintf(d.warnings[0], sizeof d.warnings[0], "a \"quoted\" word");
  snprintf(d.warnings[1], sizeof d.warnings[1], "a back\\slash");
  char buf[2048];
  size_t need = avm_infer_domain_json(&d, buf, sizeof buf);
  AVM_CHECK(need == strlen(buf));
  cJSON* j = cJSON_Parse(buf);
  AVM_CHECK_MSG(j != NULL, "not JSON: %s", buf);
  if (j) {
    AVM_CHECK(cJSON_IsTrue(cJSON_GetObjectItem(j, "known")));
    const cJSON* sp = cJSON_GetObjectItem(j, "spacing_mm");
    AVM_CHECK(cJSON_GetArraySize(sp) == 3 && cJSON_GetArrayItem(sp, 2)->valuedouble == 1.25);
    AVM_CHECK(cJSON_GetArrayItem(cJSON_GetObjectItem(j, "field_of_view_mm"), 1)->valuedouble == 110);
    const cJSON* pc = cJSON_GetObjectItem(cJSON_GetObjectItem(j, "crop_percentiles"), "value");
    AVM_CHECK(cJSON_GetArraySize(pc) == 3 && cJSON_GetArrayItem(pc, 2)->valuedouble == 0.25);
    const cJSON* w = cJSON_GetObjectItem(j, "warnings");
    AVM_CHECK(cJSON_GetArraySize(w) == 2);
    AVM_CHECK(cJSON_IsString(cJSON_GetArrayItem(w, 0)) &&
              strcmp(cJSON_GetArrayItem(w, 0)->valuestring, d.warnings[0]) == 0);
    AVM_CHECK(cJSON_IsString(cJSON_GetArrayItem(w, 1)) &&
              strcmp(cJSON_GetArrayItem(w, 1)->valuestring, d.warnings[1]) == 0);
    cJSON_Delete(j);
  }
  /* cut short: NUL-terminated within capacity, the needed length still reported */
  char small[16];
  memset(small, 'x', sizeof small);
  AVM_CHECK(avm_infer_domain_json(&d, small, sizeof small) == need);
  AVM_CHECK(small[15] == '\0' && strlen(small) == 15 && strncmp(small, buf, 15) == 0);
  AVM_CHECK(avm_infer_domain_json(&d, NULL, 0) == need);
}

/* The localiser choice with the shipped models. Returns 0 when they are not installed. */
static int test_choose(AvmContext* ctx) {
  char model_path[1024], anyfov_path[1024], templ_path[1024];
  snprintf(model_path, sizeof model_path, "%s/Models/avm_unetdisp.onnx", AVM_RESOURCES_DIR);
  snprintf(anyfov_path, sizeof anyfov_path, "%s/Models/avm_unetdisp_anyfov.onnx", AVM_RESOURCES_DIR);
  snprintf(templ_path, sizeof templ_path, "%s/Templates/avm_template_default.vtp", AVM_RESOURCES_DIR);
  if (access(model_path, R_OK) != 0 || access(anyfov_path, R_OK) != 0) return 0;
  AvmQuadMesh* templ = NULL;
  AVM_CHECK_STATUS(avm_quadmesh_read(ctx, templ_path, &templ), AVM_OK);
  AvmInferModel* model = NULL;
  AVM_CHECK_STATUS(avm_infer_model_load(ctx, model_path, templ, &model), AVM_OK);
  /* CTs in the shipped model's training size (its sidecar: fields of view up to 100.3 mm) and larger */
  AvmVolume* small = volume(ctx, 50, 50, 45, 2.0, 2.0, 2.0);    /* 100 x 100 x 90 mm */
  AvmVolume* edge = volume(ctx, 105, 105, 105, 1.0, 1.0, 1.0);  /* 105 mm: within 5 % of 100.3 */
  AvmVolume* large = volume(ctx, 100, 100, 100, 2.0, 2.0, 2.0); /* 200 mm a side */
  if (!templ || !model || !small || !edge || !large) goto done;

  double extent = -1, trained = -1;
  AVM_CHECK(avm_infer_localiser_fit(model, small, &extent, &trained) == AVM_LOCALISER_FIT_INSIDE);
  AVM_CHECK_NEAR(extent, 100.0, 1e-9);
  AVM_CHECK(trained > 100.0 && trained < 101.0);
  AVM_CHECK(avm_infer_localiser_fit(model, edge, NULL, NULL) == AVM_LOCALISER_FIT_INSIDE);
  AVM_CHECK(avm_infer_localiser_fit(model, large, &extent, NULL) == AVM_LOCALISER_FIT_OUTSIDE);
  AVM_CHECK_NEAR(extent, 200.0, 1e-9);
  AVM_CHECK(avm_infer_localiser_fit(NULL, large, NULL, NULL) == AVM_LOCALISER_FIT_UNKNOWN);

  char summary[512];
  int switched = -1;
  AvmInferModel* kept = model;
  AVM_CHECK_STATUS(avm_infer_model_for_ct(ctx, &model, templ, small, anyfov_path, &switched, summary, sizeof summary),
                   AVM_OK);
  AVM_CHECK(model == kept && switched == 0);
  AVM_CHECK_CONTAINS(summary, "within its training CTs' 100 mm");

  /* no any-FOV model where it should be: kept, and the summary says the valve may be lost */
  AVM_CHECK_STATUS(
      avm_infer_model_for_ct(ctx, &model, templ, large, "/nonexistent/anyfov.onnx", &switched, summary, sizeof summary),
      AVM_OK);
  AVM_CHECK(model == kept && switched == 0);
  AVM_CHECK_CONTAINS(summary, "no any-field-of-view model is installed at /nonexistent/anyfov.onnx");
  AVM_CHECK_CONTAINS(summary, "the valve may be lost");
  AVM_CHECK_STATUS(avm_infer_model_for_ct(ctx, &model, templ, large, NULL, NULL, NULL, 0), AVM_OK);
  AVM_CHECK(model == kept);

  /* a file there that is not a model (no sidecar beside it): refused naming it, the model unchanged */
  char dir[] = "/tmp/avm_test_infer_domain_XXXXXX", bad[1100];
  AVM_CHECK(mkdtemp(dir) != NULL);
  snprintf(bad, sizeof bad, "%s/anyfov.onnx", dir);
  FILE* f = fopen(bad, "wb");
  AVM_CHECK(f != NULL);
  if (f) {
    fputs("not an onnx model\n", f);
    fclose(f);
    AVM_CHECK(avm_infer_model_for_ct(ctx, &model, templ, large, bad, &switched, summary, sizeof summary) != AVM_OK);
    AVM_CHECK(model == kept && switched == 0);
    AVM_CHECK_CONTAINS(avm_context_message(ctx), dir);
    AVM_CHECK_CONTAINS(avm_context_message(ctx), "sidecar");
    unlink(bad);
  }
  rmdir(dir);

  /* the any-FOV model for the large CT: loaded in place of the old one, and then kept for any CT */
  AVM_CHECK_STATUS(avm_infer_model_for_ct(ctx, &model, templ, large, anyfov_path, &switched, summary, sizeof summary),
                   AVM_OK);
  AVM_CHECK(switched == 1);
  printf("a 200 mm CT: %s\n", summary);
  AVM_CHECK_CONTAINS(summary, "coarse + windowed (");
  AVM_CHECK_CONTAINS(summary, "longest edge 200 mm");
  AVM_CHECK(avm_infer_localiser_fit(model, large, NULL, NULL) == AVM_LOCALISER_FIT_ANY);
  AvmInferModel* anyfov = model;
  AVM_CHECK_STATUS(avm_infer_model_for_ct(ctx, &model, templ, small, anyfov_path, &switched, summary, sizeof summary),
                   AVM_OK);
  AVM_CHECK(model == anyfov && switched == 0);
  AVM_CHECK_CONTAINS(summary, "any field of view");

  /* no model or no CT */
  AvmInferModel* none = NULL;
  AVM_CHECK_STATUS(avm_infer_model_for_ct(ctx, &none, templ, small, anyfov_path, &switched, summary, sizeof summary),
                   AVM_ERR_INVALID_ARGUMENT);
  AVM_CHECK_STATUS(avm_infer_model_for_ct(ctx, &model, templ, NULL, anyfov_path, &switched, summary, sizeof summary),
                   AVM_ERR_INVALID_ARGUMENT);
done:
  avm_volume_destroy(small);
  avm_volume_destroy(edge);
  avm_volume_destroy(large);
  avm_infer_model_destroy(model);
  avm_quadmesh_destroy(templ);
  return 1;
}

int main(void) {
  AvmContext* ctx = avm_context_create();
  test_parse(ctx);
  test_check(ctx);
  test_json();
  if (!test_choose(ctx)) printf("no shipped models: the localiser choice not tested\n");
  avm_context_destroy(ctx);
  return AVM_TEST_EXIT_CODE();
}
