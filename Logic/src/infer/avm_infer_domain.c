/* Out-of-distribution warnings: a CT against the training data its model's sidecar records
 * (avm_infer_domain.h). */
#include "avm_infer_domain_internal.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "avm_internal.h"

#define RANGE_SLACK AVM_DOMAIN_RANGE_SLACK /* relative, spacing and field of view */
#define PERCENTILE_SLACK 0.05 /* normalised units (the range is -1..1) */

static const double kPercentiles[3] = {1, 50, 99};
static const char* const kAxis[3] = {"i", "j", "k"};

static AvmStatus read_triple(AvmContext* ctx, const char* sidecar, const cJSON* o, const char* group, const char* key,
                             double v[3]) {
  const cJSON* a = cJSON_GetObjectItemCaseSensitive(o, key);
  if (!cJSON_IsArray(a) || cJSON_GetArraySize(a) != 3)
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: training_data.%s.%s is not 3 numbers", sidecar, group, key);
  for (int k = 0; k < 3; ++k) {
    const cJSON* x = cJSON_GetArrayItem(a, k);
    if (!cJSON_IsNumber(x) || !isfinite(x->valuedouble))
      return avm_fail(ctx, AVM_ERR_FORMAT, "%s: training_data.%s.%s[%d] is not a finite number", sidecar, group, key, k);
    v[k] = x->valuedouble;
  }
  return AVM_OK;
}

static AvmStatus read_range(AvmContext* ctx, const char* sidecar, const cJSON* td, const char* group, double lo[3],
                            double hi[3]) {
  const cJSON* o = cJSON_GetObjectItemCaseSensitive(td, group);
  if (!cJSON_IsObject(o)) return avm_fail(ctx, AVM_ERR_FORMAT, "%s: training_data.%s is missing", sidecar, group);
  AvmStatus st = read_triple(ctx, sidecar, o, group, "min", lo);
  if (st == AVM_OK) st = read_triple(ctx, sidecar, o, group, "max", hi);
  for (int k = 0; st == AVM_OK && k < 3; ++k)
    if (lo[k] > hi[k]) st = avm_fail(ctx, AVM_ERR_FORMAT, "%s: training_data.%s min[%d] > max[%d]", sidecar, group, k, k);
  return st;
}

AvmStatus avm_domain_parse(AvmContext* ctx, const char* sidecar, const cJSON* root, AvmDomainRanges* out) {
  memset(out, 0, sizeof *out);
  const cJSON* td = cJSON_GetObjectItemCaseSensitive(root, "training_data");
  if (!td) return AVM_OK;
  if (!cJSON_IsObject(td)) return avm_fail(ctx, AVM_ERR_FORMAT, "%s: training_data is not an object", sidecar);
  AvmStatus st = read_range(ctx, sidecar, td, "spacing_mm", out->spacing_min, out->spacing_max);
  if (st == AVM_OK) st = read_range(ctx, sidecar, td, "field_of_view_mm", out->fov_min, out->fov_max);
  if (st == AVM_OK) st = read_range(ctx, sidecar, td, "crop_percentiles", out->pct_min, out->pct_max);
  if (st == AVM_OK) {
    double p[3];
    const cJSON* o = cJSON_GetObjectItemCaseSensitive(td, "crop_percentiles");
    st = read_triple(ctx, sidecar, o, "crop_percentiles", "p", p);
    for (int k = 0; st == AVM_OK && k < 3; ++k)
      if (p[k] != kPercentiles[k])
        st = avm_fail(ctx, AVM_ERR_FORMAT, "%s: training_data.crop_percentiles.p must be [1, 50, 99]", sidecar);
  }
  out->known = st == AVM_OK;
  return st;
}

static int cmp_float(const void* a, const void* b) {
  float x = *(const float*)a, y = *(const float*)b;
  return (x > y) - (x < y);
}

static void warn(AvmInferDomain* d, const char* fmt, double a, double b, double c, const char* axis) {
  if (d->n_warnings >= AVM_DOMAIN_MAX_WARNINGS) return;
  snprintf(d->warnings[d->n_warnings++], AVM_DOMAIN_WARNING_CAPACITY, fmt, axis, a, b, c);
}

void avm_domain_check(const AvmDomainRanges* r, const AvmVolume* ct, const float* crop, size_t n, AvmInferDomain* d) {
  memset(d, 0, sizeof *d);
  d->known = r->known;
  int32_t dims[3];
  avm_volume_dims(ct, dims);
  avm_volume_spacing(ct, d->spacing_mm);
  for (int k = 0; k < 3; ++k) d->fov_mm[k] = dims[k] * d->spacing_mm[k];
  float* sorted = crop && n ? (float*)malloc(n * sizeof *sorted) : NULL;
  if (sorted) {
    memcpy(sorted, crop, n * sizeof *sorted);
    qsort(sorted, n, sizeof *sorted, cmp_float);
    for (int k = 0; k < 3; ++k) {
      size_t at = (size_t)floor(kPercentiles[k] / 100.0 * (double)(n - 1) + 0.5);
      d->crop_percentiles[k] = sorted[at];
    }
    free(sorted);
  }
  if (!r->known) return;
  for (int k = 0; k < 3; ++k) {
    if (d->spacing_mm[k] < r->spacing_min[k] * (1 - RANGE_SLACK) || d->spacing_mm[k] > r->spacing_max[k] * (1 + RANGE_SLACK))
      warn(d, "voxel spacing along %s %.3f mm is outside the training data's %.3f-%.3f mm", d->spacing_mm[k],
           r->spacing_min[k], r->spacing_max[k], kAxis[k]);
    if (d->fov_mm[k] < r->fov_min[k] * (1 - RANGE_SLACK) || d->fov_mm[k] > r->fov_max[k] * (1 + RANGE_SLACK))
      warn(d, "field of view along %s %.1f mm is outside the training data's %.1f-%.1f mm", d->fov_mm[k], r->fov_min[k],
           r->fov_max[k], kAxis[k]);
  }
  static const char* const names[3] = {"1st", "50th", "99th"};
  for (int k = 0; k < 3 && crop; ++k)
    if (d->crop_percentiles[k] < r->pct_min[k] - PERCENTILE_SLACK || d->crop_percentiles[k] > r->pct_max[k] + PERCENTILE_SLACK)
      warn(d, "the crop's %s intensity percentile %.3f is outside the training crops' %.3f-%.3f (normalised units)",
           d->crop_percentiles[k], r->pct_min[k], r->pct_max[k], names[k]);
}

size_t avm_infer_domain_json(const AvmInferDomain* d, char* buf, size_t cap) {
  char text[4096];
  size_t len = 0;
#define ADD(...) len += (size_t)snprintf(text + (len < sizeof text ? len : sizeof text), len < sizeof text ? sizeof text - len : 0, __VA_ARGS__)
  ADD("{\"known\": %s, \"spacing_mm\": [%.6g, %.6g, %.6g], \"field_of_view_mm\": [%.6g, %.6g, %.6g], "
      "\"crop_percentiles\": {\"p\": [1, 50, 99], \"value\": [%.6g, %.6g, %.6g]}, \"warnings\": [",
      d->known ? "true" : "false", d->spacing_mm[0], d->spacing_mm[1], d->spacing_mm[2], d->fov_mm[0], d->fov_mm[1],
      d->fov_mm[2], d->crop_percentiles[0], d->crop_percentiles[1], d->crop_percentiles[2]);
  for (int w = 0; w < d->n_warnings; ++w) {
    ADD("%s\"", w ? ", " : "");
    for (const char* c = d->warnings[w]; *c; ++c) ADD(*c == '"' || *c == '\\' ? "\\%c" : "%c", *c);
    ADD("\"");
  }
  ADD("]}");
#undef ADD
  if (buf && cap) snprintf(buf, cap, "%s", text);
  return len;
}
