/* The segmentation-to-surfaces area's small public functions (avm_surfaces.h): the wall's cut
 * planes from its rim curves, over many random rims, and the structure map. The extraction
 * itself runs end to end in Testing/Python/check_surfaces.py and the viewer's GUI test. */
#include <stdint.h>
#include <stdlib.h>

#include "avm/avm_surfaces.h"
#include "avm_test.h"

static uint64_t g_state = 0x9E3779B97F4A7C15ull;

static double uniform(double lo, double hi) {
  g_state = g_state * 6364136223846793005ull + 1442695040888963407ull;
  return lo + (hi - lo) * (double)(g_state >> 11) / 9007199254740992.0;
}

static double dot(const double a[3], const double b[3]) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

static void unit(double a[3]) {
  double n = sqrt(dot(a, a));
  for (int k = 0; k < 3; ++k) a[k] /= n;
}

/* A random unit vector within max_deg of axis. */
static void tilted(const double axis[3], double max_deg, double out[3]) {
  double r[3] = {uniform(-1, 1), uniform(-1, 1), uniform(-1, 1)};
  double d = dot(r, axis);
  for (int k = 0; k < 3; ++k) r[k] -= d * axis[k]; /* across the axis */
  unit(r);
  double t = uniform(0, max_deg) * 3.14159265358979323846 / 180;
  for (int k = 0; k < 3; ++k) out[k] = cos(t) * axis[k] + sin(t) * r[k];
  unit(out);
}

/* n points on a circle (centre c, radius r) in the plane of unit normal nrm, at sorted random
 * angles, traversed one way or the other; off-plane noise of up to noise mm. */
static void rim(const double c[3], const double nrm[3], double r, size_t n, int reverse, double noise, double* x) {
  double e1[3] = {nrm[1] - nrm[2], nrm[2] - nrm[0], nrm[0] - nrm[1]}, e2[3];
  double d = dot(e1, nrm);
  for (int k = 0; k < 3; ++k) e1[k] -= d * nrm[k];
  unit(e1);
  e2[0] = nrm[1] * e1[2] - nrm[2] * e1[1];
  e2[1] = nrm[2] * e1[0] - nrm[0] * e1[2];
  e2[2] = nrm[0] * e1[1] - nrm[1] * e1[0];
  double start = uniform(0, 6.283185307179586);
  for (size_t i = 0; i < n; ++i) {
    /* at least 3 well-separated angles: jitter each within its own sector */
    double a = start + 6.283185307179586 * ((double)i + uniform(0.1, 0.9)) / (double)n;
    if (reverse) a = -a;
    double h = uniform(-noise, noise);
    for (int k = 0; k < 3; ++k) x[3 * i + k] = c[k] + r * (cos(a) * e1[k] + sin(a) * e2[k]) + h * nrm[k];
  }
}

static void mean(const double* x, size_t n, double m[3]) {
  m[0] = m[1] = m[2] = 0;
  for (size_t i = 0; i < n; ++i)
    for (int k = 0; k < 3; ++k) m[k] += x[3 * i + k] / (double)n;
}

/* Random tubes: the planes pass through the rims' centroids, are parallel to the rims' planes
 * (exactly for planar rims, within a degree for 0.1 mm off-plane noise), keep the other rim on
 * their kept side, and do not depend on the rims' starting point or direction of travel. */
static void test_random_rims(void) {
  AvmContext* ctx = avm_context_create();
  enum { CASES = 300, MAX_N = 90 };
  double in[3 * MAX_N], out[3 * MAX_N], in_rev[3 * MAX_N];
  int worst_noise_ok = 1;
  for (int c = 0; c < CASES; ++c) {
    double axis[3] = {uniform(-1, 1), uniform(-1, 1), uniform(-1, 1)};
    unit(axis);
    double ni[3], no[3], ci[3], co[3];
    tilted(axis, 20, ni);
    tilted(axis, 20, no);
    double h = uniform(15, 40);
    for (int k = 0; k < 3; ++k) {
      ci[k] = uniform(-100, 100);
      co[k] = ci[k] + h * axis[k];
    }
    size_t n_in = 3 + (size_t)uniform(0, MAX_N - 3), n_out = 3 + (size_t)uniform(0, MAX_N - 3);
    double noise = c % 3 == 2 ? 0.1 : 0.0;
    int rev_in = c % 2, rev_out = (c / 2) % 2;
    rim(ci, ni, uniform(8, 12), n_in, rev_in, noise, in);
    rim(co, no, uniform(8, 12), n_out, rev_out, noise, out);
    AvmCutPlane planes[2];
    AVM_CHECK_STATUS(avm_surfaces_cut_planes_from_rims(ctx, n_in, in, n_out, out, planes), AVM_OK);
    double mi[3], mo[3];
    mean(in, n_in, mi);
    mean(out, n_out, mo);
    for (int k = 0; k < 3; ++k) {
      AVM_CHECK_NEAR(planes[0].point[k], mi[k], 1e-9);
      AVM_CHECK_NEAR(planes[1].point[k], mo[k], 1e-9);
    }
    AVM_CHECK_NEAR(dot(planes[0].normal, planes[0].normal), 1.0, 1e-12);
    AVM_CHECK_NEAR(dot(planes[1].normal, planes[1].normal), 1.0, 1e-12);
    double cos_lo = noise > 0 ? cos(1.0 * 3.14159265358979323846 / 180) : 1 - 1e-12;
    double ai = fabs(dot(planes[0].normal, ni)), ao = fabs(dot(planes[1].normal, no));
    if (!(ai >= cos_lo && ao >= cos_lo)) worst_noise_ok = 0;
    AVM_CHECK_MSG(ai >= cos_lo && ao >= cos_lo, "case %d: normals off the rims' planes (cos %.12f, %.12f)", c, ai, ao);
    /* the kept sides hold the other rim */
    for (size_t i = 0; i < n_out; ++i) {
      double d[3] = {out[3 * i] - planes[0].point[0], out[3 * i + 1] - planes[0].point[1], out[3 * i + 2] - planes[0].point[2]};
      AVM_CHECK_MSG(dot(d, planes[0].normal) > 0, "case %d: outflow point %zu behind the inflow plane", c, i);
    }
    for (size_t i = 0; i < n_in; ++i) {
      double d[3] = {in[3 * i] - planes[1].point[0], in[3 * i + 1] - planes[1].point[1], in[3 * i + 2] - planes[1].point[2]};
      AVM_CHECK_MSG(dot(d, planes[1].normal) > 0, "case %d: inflow point %zu behind the outflow plane", c, i);
    }
    /* the same rim traversed backwards from another point: the same plane */
    size_t shift = (size_t)uniform(0, (double)n_in);
    for (size_t i = 0; i < n_in; ++i)
      for (int k = 0; k < 3; ++k) in_rev[3 * i + k] = in[3 * ((n_in - 1 - i + shift) % n_in) + k];
    AvmCutPlane again[2];
    AVM_CHECK_STATUS(avm_surfaces_cut_planes_from_rims(ctx, n_in, in_rev, n_out, out, again), AVM_OK);
    for (int k = 0; k < 3; ++k) {
      AVM_CHECK_NEAR(again[0].normal[k], planes[0].normal[k], 1e-9);
      AVM_CHECK_NEAR(again[0].point[k], planes[0].point[k], 1e-9);
    }
  }
  AVM_CHECK(worst_noise_ok);
  avm_context_destroy(ctx);
}

/* Rims that span no plane are refused, naming the rim, and leave the planes as they were. */
static void test_refused_rims(void) {
  AvmContext* ctx = avm_context_create();
  double square[12] = {0, 0, 0, 10, 0, 0, 10, 10, 0, 0, 10, 0};
  double lifted[12] = {0, 0, 20, 10, 0, 20, 10, 10, 20, 0, 10, 20};
  double line[15] = {0, 0, 0, 1, 1, 1, 2, 2, 2, 3, 3, 3, 4, 4, 4};
  double nan_rim[12] = {0, 0, 20, 10, 0, 20, NAN, 10, 20, 0, 10, 20};
  AvmCutPlane planes[2], sentinel[2];
  memset(sentinel, 0x5a, sizeof sentinel);
  memcpy(planes, sentinel, sizeof planes);
  AVM_CHECK_STATUS(avm_surfaces_cut_planes_from_rims(ctx, 5, line, 4, lifted, planes), AVM_ERR_FORMAT);
  AVM_CHECK(strncmp(avm_context_message(ctx), "inflow rim", 10) == 0);
  AVM_CHECK_STATUS(avm_surfaces_cut_planes_from_rims(ctx, 4, square, 2, lifted, planes), AVM_ERR_FORMAT);
  AVM_CHECK(strncmp(avm_context_message(ctx), "outflow rim", 11) == 0);
  AVM_CHECK_STATUS(avm_surfaces_cut_planes_from_rims(ctx, 4, square, 4, nan_rim, planes), AVM_ERR_FORMAT);
  AVM_CHECK(strncmp(avm_context_message(ctx), "outflow rim", 11) == 0);
  AVM_CHECK_STATUS(avm_surfaces_cut_planes_from_rims(ctx, 0, square, 4, lifted, planes), AVM_ERR_FORMAT);
  AVM_CHECK_STATUS(avm_surfaces_cut_planes_from_rims(ctx, 4, NULL, 4, lifted, planes), AVM_ERR_INVALID_ARGUMENT);
  AVM_CHECK_STATUS(avm_surfaces_cut_planes_from_rims(ctx, 4, square, 4, lifted, NULL), AVM_ERR_INVALID_ARGUMENT);
  AVM_CHECK(memcmp(planes, sentinel, sizeof planes) == 0);
  /* the square below the lifted square: the planes face each other along z */
  AVM_CHECK_STATUS(avm_surfaces_cut_planes_from_rims(ctx, 4, square, 4, lifted, planes), AVM_OK);
  AVM_CHECK_NEAR(planes[0].normal[2], 1.0, 1e-15);
  AVM_CHECK_NEAR(planes[1].normal[2], -1.0, 1e-15);
  AVM_CHECK_NEAR(planes[0].point[0], 5.0, 1e-15);
  AVM_CHECK_NEAR(planes[1].point[2], 20.0, 1e-15);
  avm_context_destroy(ctx);
}

/* The structure names, the default map and the map parser's entries and refusals. */
static void test_map(void) {
  AvmContext* ctx = avm_context_create();
  AVM_CHECK(strcmp(avm_seg_structure_name(AVM_SEG_WALL), "wall") == 0);
  AVM_CHECK(strcmp(avm_seg_structure_name(AVM_SEG_LEAFLET2), "leaflet2") == 0);
  AVM_CHECK(avm_seg_structure_name(-1) == NULL && avm_seg_structure_name(AVM_SEG_STRUCTURE_COUNT) == NULL);
  AvmSegMap map;
  avm_seg_map_default(&map);
  for (int s = 0; s < AVM_SEG_STRUCTURE_COUNT; ++s) AVM_CHECK(map.label[s] == 1 + s && map.segment[s][0] == '\0');
  AVM_CHECK_STATUS(avm_seg_map_parse(ctx, "leaflet1=7,wall=Aortic root", &map), AVM_OK);
  AVM_CHECK(map.label[AVM_SEG_LEAFLET1] == 7 && strcmp(map.segment[AVM_SEG_LEAFLET1], "7") == 0);
  AVM_CHECK(map.label[AVM_SEG_WALL] == 0 && strcmp(map.segment[AVM_SEG_WALL], "Aortic root") == 0);
  AVM_CHECK(map.label[AVM_SEG_LEAFLET0] == 2 && map.label[AVM_SEG_LEAFLET2] == 4);
  AVM_CHECK_STATUS(avm_seg_map_parse(ctx, "valve=3", &map), AVM_ERR_INVALID_ARGUMENT);
  AVM_CHECK_CONTAINS(avm_context_message(ctx), "unknown structure");
  AVM_CHECK_STATUS(avm_seg_map_parse(ctx, "wall", &map), AVM_ERR_INVALID_ARGUMENT);
  AVM_CHECK_CONTAINS(avm_context_message(ctx), "not structure=value");
  AVM_CHECK_STATUS(avm_seg_map_parse(ctx, "wall=0", &map), AVM_ERR_INVALID_ARGUMENT);
  AVM_CHECK_CONTAINS(avm_context_message(ctx), "1..1000000");
  AVM_CHECK_STATUS(avm_seg_map_parse(ctx, "wall=1,,leaflet0=2", &map), AVM_ERR_INVALID_ARGUMENT);
  AVM_CHECK_CONTAINS(avm_context_message(ctx), "empty");
  AVM_CHECK_STATUS(avm_seg_map_parse(ctx, NULL, &map), AVM_ERR_INVALID_ARGUMENT);
  avm_context_destroy(ctx);
}

int main(void) {
  test_random_rims();
  test_refused_rims();
  test_map();
  return AVM_TEST_EXIT_CODE();
}
