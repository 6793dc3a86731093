/* The valve localiser: every network input is resampled from the CT onto an LPS-aligned grid
 * (avm_resample.c), so the voxel order, slice order, direction matrix and spacing of the CT do
 * not change the centre (conventions in avm_infer.h, "localiser").
 *
 *   coarse   (optional) the CT's cell box on a grid of fixed spacing (cell means), padded to a
 *            multiple of the network's stride and centred on the box; a fully convolutional
 *            network gives a heat map at that stride, soft-argmaxed over the whole CT.
 *   fine     L^3 trilinear samples over a window: with "window_mm" a fixed LPS box centred on
 *            the coarse centre (or the CT's box centre), repeated "passes" times around the
 *            previous centre, and kept inside the CT's cell box (shrunk to it along an axis where
 *            the CT is shorter, shifted inwards where it would stick out); without "window_mm"
 *            the CT's whole cell box (the first models' input).
 */
#include "avm_localise.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "avm_dnn_bridge.h"
#include "avm_internal.h"
#include "avm_resample.h"

struct AvmLocaliser {
  AvmIntensity in;
  AvmDnnNet* fine;
  int32_t size, heat; /* L, H */
  int windowed, passes;
  double window[3];
  AvmDnnNet* coarse; /* NULL: no coarse pass */
  double coarse_spacing;
  int32_t coarse_stride;
  float* small; /* L^3 */
  float* heat_buf; /* H^3 */
};

float avm_intensity_normalise(const void* intensity, double hu) {
  const AvmIntensity* m = intensity;
  double t = (hu - m->hu_min) / (m->hu_max - m->hu_min);
  t = t < 0 ? 0 : (t > 1 ? 1 : t);
  return (float)(t * 2.0 - 1.0);
}

AvmStatus avm_sidecar_number(AvmContext* ctx, const char* path, const cJSON* o, const char* key, double lo, double hi,
                             double* out) {
  const cJSON* v = cJSON_GetObjectItemCaseSensitive(o, key);
  if (!cJSON_IsNumber(v) || !(v->valuedouble >= lo && v->valuedouble <= hi))
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: \"%s\" missing or not a number in [%g, %g]", path, key, lo, hi);
  *out = v->valuedouble;
  return AVM_OK;
}

AvmStatus avm_sidecar_file(AvmContext* ctx, const char* path, const char* dir, const cJSON* o, const char* key,
                           char* out, size_t cap) {
  const cJSON* v = cJSON_GetObjectItemCaseSensitive(o, key);
  if (!cJSON_IsString(v) || !v->valuestring[0] || strchr(v->valuestring, '/'))
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: \"%s\" missing or not a file name next to the sidecar", path, key);
  if ((size_t)snprintf(out, cap, "%s%s", dir, v->valuestring) >= cap)
    return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "%s: path too long", path);
  return AVM_OK;
}

/* The network must map [1,1,d,h,w] to [1,1,d/r,h/r,w/r]. */
static AvmStatus check_heat_net(AvmContext* ctx, AvmDnnNet* net, const char* path, const int in3[3], int r) {
  int in[5] = {1, 1, in3[0], in3[1], in3[2]}, out[8], nd = 0;
  if (avm_dnn_output_shape(ctx, net, in, 5, out, &nd) != AVM_OK) return avm_context_status(ctx);
  if (nd != 5 || out[0] != 1 || out[1] != 1 || out[2] != in3[0] / r || out[3] != in3[1] / r || out[4] != in3[2] / r) {
    char got[128] = "";
    for (int i = 0; i < nd && i < 8; ++i) snprintf(got + strlen(got), sizeof got - strlen(got), "%s%d", i ? "," : "", out[i]);
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: the network maps [1,1,%d,%d,%d] to [%s], the model's sidecar needs "
                    "[1,1,%d,%d,%d]", path, in3[0], in3[1], in3[2], got, in3[0] / r, in3[1] / r, in3[2] / r);
  }
  return AVM_OK;
}

void avm_localiser_destroy(AvmLocaliser* l) {
  if (!l) return;
  avm_dnn_destroy(l->fine);
  avm_dnn_destroy(l->coarse);
  free(l->small);
  free(l->heat_buf);
  free(l);
}

int avm_localiser_any_extent(const AvmLocaliser* l) { return l && l->windowed && l->coarse; }

static AvmStatus load_coarse(AvmContext* ctx, AvmLocaliser* l, const char* side, const char* dir, const cJSON* co) {
  char path[4096];
  double sp = 0, stride = 0;
  if (!cJSON_IsObject(co)) return avm_fail(ctx, AVM_ERR_FORMAT, "%s: \"localiser\".\"coarse\" is not an object", side);
  AvmStatus st = avm_sidecar_number(ctx, side, co, "spacing_mm", 0.1, 50, &sp);
  if (st == AVM_OK) st = avm_sidecar_number(ctx, side, co, "stride", 1, 64, &stride);
  if (st == AVM_OK && stride != (int)stride) st = avm_fail(ctx, AVM_ERR_FORMAT, "%s: coarse \"stride\" is not an integer", side);
  if (st == AVM_OK) st = avm_sidecar_file(ctx, side, dir, co, "network", path, sizeof path);
  if (st == AVM_OK && !(l->coarse = avm_dnn_load(ctx, path))) st = avm_context_status(ctx);
  l->coarse_spacing = sp;
  l->coarse_stride = (int32_t)stride;
  if (st == AVM_OK) { /* fully convolutional: two unequal shapes must both map by the stride */
    const int a[3] = {4 * l->coarse_stride, 6 * l->coarse_stride, 5 * l->coarse_stride};
    st = check_heat_net(ctx, l->coarse, path, a, l->coarse_stride);
  }
  return st;
}

AvmStatus avm_localiser_load(AvmContext* ctx, const char* side, const char* dir, const cJSON* loc,
                             const AvmIntensity* intensity, AvmLocaliser** out) {
  *out = NULL;
  if (!cJSON_IsObject(loc)) return avm_fail(ctx, AVM_ERR_FORMAT, "%s: \"localiser\" is not an object", side);
  AvmLocaliser* l = calloc(1, sizeof *l);
  if (!l) return avm_fail(ctx, AVM_ERR_NO_MEMORY, "infer: out of memory");
  l->in = *intensity;
  char path[4096];
  double ls = 0, hs = 0, passes = 1;
  AvmStatus st = avm_sidecar_number(ctx, side, loc, "size", 8, 256, &ls);
  if (st == AVM_OK) st = avm_sidecar_number(ctx, side, loc, "heat_size", 1, 256, &hs);
  if (st == AVM_OK && ((int)ls != ls || (int)hs != hs || (int)ls % (int)hs != 0))
    st = avm_fail(ctx, AVM_ERR_FORMAT, "%s: localiser \"size\" %g is not a multiple of \"heat_size\" %g", side, ls, hs);
  const cJSON* win = cJSON_GetObjectItemCaseSensitive(loc, "window_mm");
  if (st == AVM_OK && win) {
    l->windowed = 1;
    if (cJSON_GetArraySize(win) != 3) st = avm_fail(ctx, AVM_ERR_FORMAT, "%s: \"window_mm\" is not 3 numbers", side);
    for (int a = 0; st == AVM_OK && a < 3; ++a) {
      const cJSON* v = cJSON_GetArrayItem(win, a);
      if (!cJSON_IsNumber(v) || !(v->valuedouble >= 1 && v->valuedouble <= 2000))
        st = avm_fail(ctx, AVM_ERR_FORMAT, "%s: \"window_mm\" is not 3 numbers in [1, 2000]", side);
      else l->window[a] = v->valuedouble;
    }
    if (st == AVM_OK && cJSON_GetObjectItemCaseSensitive(loc, "passes"))
      st = avm_sidecar_number(ctx, side, loc, "passes", 1, 8, &passes);
  }
  l->passes = (int)passes;
  if (st == AVM_OK) st = avm_sidecar_file(ctx, side, dir, loc, "network", path, sizeof path);
  if (st == AVM_OK && !(l->fine = avm_dnn_load(ctx, path))) st = avm_context_status(ctx);
  l->size = (int32_t)ls;
  l->heat = (int32_t)hs;
  if (st == AVM_OK) {
    const int in3[3] = {l->size, l->size, l->size};
    st = check_heat_net(ctx, l->fine, path, in3, l->size / l->heat);
  }
  const cJSON* co = cJSON_GetObjectItemCaseSensitive(loc, "coarse");
  if (st == AVM_OK && co && !l->windowed)
    st = avm_fail(ctx, AVM_ERR_FORMAT, "%s: a coarse localiser needs the fine one's \"window_mm\"", side);
  if (st == AVM_OK && co) st = load_coarse(ctx, l, side, dir, co);
  if (st == AVM_OK) {
    l->small = malloc((size_t)l->size * l->size * l->size * sizeof(float));
    l->heat_buf = malloc((size_t)l->heat * l->heat * l->heat * sizeof(float));
    if (!l->small || !l->heat_buf) st = avm_fail(ctx, AVM_ERR_NO_MEMORY, "infer: out of memory");
  }
  if (st != AVM_OK) {
    avm_localiser_destroy(l);
    return st;
  }
  *out = l;
  return AVM_OK;
}

/* Soft-argmax of a heat map of n[0] x n[1] x n[2] logits ([c][b][a]): the expected heat-voxel
 * coordinate (a, b, c). */
static AvmStatus soft_argmax(AvmContext* ctx, const float* heat, const int32_t n[3], double t[3]) {
  size_t count = (size_t)n[0] * n[1] * n[2];
  double mx = -INFINITY, sum = 0;
  for (size_t q = 0; q < count; ++q) mx = fmax(mx, heat[q]);
  if (!isfinite(mx)) return avm_fail(ctx, AVM_ERR_NUMERIC, "infer: the localiser's heat map is not finite");
  t[0] = t[1] = t[2] = 0;
  size_t q = 0;
  for (int32_t c = 0; c < n[2]; ++c)
    for (int32_t b = 0; b < n[1]; ++b)
      for (int32_t a = 0; a < n[0]; ++a) {
        double w = exp(heat[q++] - mx);
        sum += w;
        t[0] += w * a;
        t[1] += w * b;
        t[2] += w * c;
      }
  for (int k = 0; k < 3; ++k) t[k] /= sum;
  return AVM_OK;
}

/* One fine pass on the grid origin + step * t (L^3 points). */
static AvmStatus fine_pass(AvmContext* ctx, AvmLocaliser* l, const AvmVolume* ct, const double origin[3],
                           const double step[3], double centre[3]) {
  const int32_t L = l->size, H = l->heat, n[3] = {L, L, L}, nh[3] = {H, H, H};
  avm_resample_grid(ct, origin, step, n, (float)l->in.hu_outside, avm_intensity_normalise, &l->in, l->small);
  int shape[5] = {1, 1, L, L, L};
  AvmStatus st = avm_dnn_forward(ctx, l->fine, l->small, shape, 5, l->heat_buf, (size_t)H * H * H);
  double t[3];
  if (st == AVM_OK) st = soft_argmax(ctx, l->heat_buf, nh, t);
  if (st != AVM_OK) return st;
  const double r = (double)L / H; /* heat voxel t covers grid points [r t, r (t + 1)) */
  for (int a = 0; a < 3; ++a) centre[a] = origin[a] + step[a] * (r * t[a] + 0.5 * (r - 1));
  return AVM_OK;
}

/* The coarse pass over the whole CT. */
static AvmStatus coarse_pass(AvmContext* ctx, AvmLocaliser* l, const AvmVolume* ct, double centre[3]) {
  double lo[3], hi[3], origin[3], step[3];
  int32_t n[3], nh[3];
  const int32_t r = l->coarse_stride;
  avm_resample_cell_box(ct, lo, hi);
  size_t cells = 1;
  for (int a = 0; a < 3; ++a) {
    double len = hi[a] - lo[a], s = l->coarse_spacing;
    int32_t m = (int32_t)ceil(len / s - 1e-9);
    if (m < 1) m = 1;
    n[a] = (m + r - 1) / r * r;
    nh[a] = n[a] / r;
    step[a] = s;
    origin[a] = 0.5 * (lo[a] + hi[a]) - s * 0.5 * (n[a] - 1);
    cells *= (size_t)n[a];
  }
  if (cells > ((size_t)1 << 26))
    return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "infer: the CT spans %.0f x %.0f x %.0f mm, too large for the "
                    "coarse localiser", hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]);
  float* grid = malloc(cells * sizeof(float));
  float* heat = malloc(cells / ((size_t)r * r * r) * sizeof(float));
  AvmStatus st = grid && heat ? AVM_OK : avm_fail(ctx, AVM_ERR_NO_MEMORY, "infer: out of memory");
  if (st == AVM_OK) st = avm_resample_grid_mean(ctx, ct, origin, step, n, (float)l->in.hu_outside, grid);
  for (size_t q = 0; st == AVM_OK && q < cells; ++q) grid[q] = avm_intensity_normalise(&l->in, grid[q]);
  int shape[5] = {1, 1, n[2], n[1], n[0]};
  if (st == AVM_OK) st = avm_dnn_forward(ctx, l->coarse, grid, shape, 5, heat, cells / ((size_t)r * r * r));
  double t[3];
  if (st == AVM_OK) st = soft_argmax(ctx, heat, nh, t);
  if (st == AVM_OK)
    for (int a = 0; a < 3; ++a) centre[a] = origin[a] + step[a] * (r * t[a] + 0.5 * (r - 1));
  free(grid);
  free(heat);
  return st;
}

AvmStatus avm_localiser_run(AvmContext* ctx, AvmLocaliser* l, const AvmVolume* ct, double centre[3]) {
  double lo[3], hi[3], origin[3], step[3], c[3];
  avm_resample_cell_box(ct, lo, hi);
  if (!l->windowed) { /* the whole cell box, L samples per axis at the centres of its L slabs */
    for (int a = 0; a < 3; ++a) {
      step[a] = (hi[a] - lo[a]) / l->size;
      origin[a] = lo[a] + 0.5 * step[a];
    }
    return fine_pass(ctx, l, ct, origin, step, centre);
  }
  AvmStatus st = AVM_OK;
  if (l->coarse) st = coarse_pass(ctx, l, ct, c);
  else
    for (int a = 0; a < 3; ++a) c[a] = 0.5 * (lo[a] + hi[a]);
  for (int p = 0; st == AVM_OK && p < l->passes; ++p) {
    for (int a = 0; a < 3; ++a) { /* the window inside the CT's box: no padding the network never saw */
      double w = fmin(l->window[a], hi[a] - lo[a]);
      double mid = fmin(fmax(c[a], lo[a] + 0.5 * w), hi[a] - 0.5 * w);
      step[a] = w / l->size;
      origin[a] = mid - step[a] * 0.5 * (l->size - 1);
    }
    st = fine_pass(ctx, l, ct, origin, step, c);
  }
  if (st == AVM_OK) memcpy(centre, c, sizeof c);
  return st;
}
