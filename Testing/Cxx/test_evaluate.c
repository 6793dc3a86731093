/* Evaluation metrics (avm_evaluate.h): APPD, Chamfer, Hausdorff, landmark errors, quality
 * report, surface evaluation, JSON. The spatial index behind them has its own test (test_bvh.c). */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <cjson/cJSON.h>

#include "avm/avm_evaluate.h"
#include "avm/avm_template.h"
#include "avm_test.h"
#include "small_template.h"

static const double kTol = 1e-9;

static AvmQuadMesh* translated(AvmContext* ctx, const AvmQuadMesh* m, const double t[3], int only_component) {
  AvmQuadMesh* c = avm_quadmesh_clone(ctx, m);
  size_t n = avm_quadmesh_point_count(c), nq = avm_quadmesh_quad_count(c);
  double* x = (double*)malloc(3 * n * sizeof(double));
  unsigned char* move = (unsigned char*)calloc(n, 1);
  memcpy(x, avm_quadmesh_points(c), 3 * n * sizeof(double));
  for (size_t q = 0; q < nq; ++q)
    if (only_component < 0 || avm_quadmesh_components(c)[q] == only_component)
      for (int k = 0; k < 4; ++k) move[avm_quadmesh_quads(c)[4 * q + k]] = 1;
  for (size_t i = 0; i < n; ++i)
    if (move[i])
      for (int k = 0; k < 3; ++k) x[3 * i + k] += t[k];
  AVM_CHECK_STATUS(avm_quadmesh_set_points(ctx, c, x), AVM_OK);
  free(x);
  free(move);
  return c;
}

/* An nx x ny node plate in z = z0 with spacing (hx, hy), all cells of component comp. */
static AvmQuadMesh* plate(AvmContext* ctx, int nx, int ny, double hx, double hy, double z0, int comp) {
  size_t n = (size_t)nx * ny, nq = (size_t)(nx - 1) * (ny - 1);
  double* x = (double*)malloc(3 * n * sizeof(double));
  int32_t* q = (int32_t*)malloc(4 * nq * sizeof(int32_t));
  int32_t* c = (int32_t*)malloc(nq * sizeof(int32_t));
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      double* p = x + 3 * (size_t)(j * nx + i);
      p[0] = i * hx, p[1] = j * hy, p[2] = z0;
    }
  size_t k = 0;
  for (int j = 0; j + 1 < ny; ++j)
    for (int i = 0; i + 1 < nx; ++i, ++k) {
      int32_t a = j * nx + i;
      q[4 * k] = a, q[4 * k + 1] = a + 1, q[4 * k + 2] = a + 1 + nx, q[4 * k + 3] = a + nx;
      c[k] = comp;
    }
  AvmQuadMesh* m = avm_quadmesh_create(ctx, n, x, nq, q, c);
  AVM_CHECK(m != NULL);
  free(x);
  free(q);
  free(c);
  return m;
}

static void test_identical(AvmContext* ctx) {
  AvmQuadMesh* m = small_template(ctx, 24);
  AvmEvaluation ev;
  AVM_CHECK_STATUS(avm_evaluate_reference(ctx, m, m, NULL, NULL, &ev), AVM_OK);
  for (int r = 0; r < AVM_REGION_COUNT; ++r) {
    const AvmRegionEval* re = &ev.region[r];
    AVM_CHECK_MSG(re->available, "region %s", avm_eval_region_name(r));
    AVM_CHECK(re->appd == 0.0 && re->appd_max == 0.0);
    AVM_CHECK_NEAR(re->chamfer, 0.0, 1e-12);
    AVM_CHECK_NEAR(re->hausdorff, 0.0, 1e-12);
    AVM_CHECK(re->has_quality && re->inverted_cells == 0);
  }
  for (int k = 0; k < AVM_VALVE_LANDMARK_COUNT; ++k) {
    AVM_CHECK(ev.landmark[k].node >= 0 && ev.landmark[k].has_reference && ev.landmark[k].error == 0.0);
    AVM_CHECK(!ev.landmark[k].has_point && isnan(ev.landmark[k].error_to_point));
  }
  AVM_CHECK(ev.hinge_error_mean == 0.0 && ev.commissure_error_mean == 0.0);
  avm_quadmesh_destroy(m);
}

static void test_translation(AvmContext* ctx) {
  AvmQuadMesh* g = small_template(ctx, 24);
  const double t[3] = {0.6, -0.8, 0.0}; /* |t| = 1 */
  const double d = 1.0;
  AvmQuadMesh* p = translated(ctx, g, t, -1);
  AvmEvaluation ev;
  AVM_CHECK_STATUS(avm_evaluate_reference(ctx, p, g, NULL, NULL, &ev), AVM_OK);
  for (int r = 0; r < AVM_REGION_COUNT; ++r) {
    const AvmRegionEval* re = &ev.region[r];
    AVM_CHECK_NEAR(re->appd, d, kTol);
    AVM_CHECK_NEAR(re->appd_max, d, kTol);
    AVM_CHECK_NEAR(re->appd_rms, d, kTol);
    AVM_CHECK_MSG(re->hausdorff <= d + kTol && re->hausdorff > 0.0, "%s HD %g", avm_eval_region_name(r), re->hausdorff);
    AVM_CHECK(re->chamfer <= re->hausdorff + kTol && re->chamfer > 0.0);
    AVM_CHECK_NEAR(re->chamfer, 0.5 * (re->pred_to_ref_mean + re->ref_to_pred_mean), 1e-15);
  }
  for (int k = 0; k < AVM_VALVE_LANDMARK_COUNT; ++k) AVM_CHECK_NEAR(ev.landmark[k].error, d, kTol);
  AVM_CHECK_NEAR(ev.hinge_error_mean, d, kTol);
  AVM_CHECK_NEAR(ev.commissure_error_mean, d, kTol);

  /* Point-to-point: a rigid translation still has HD <= d (the partner node is at d). */
  AvmEvalOptions opt;
  avm_eval_options_default(&opt);
  opt.distance_mode = AVM_DISTANCE_POINT_TO_POINT;
  opt.compute_quality = 0;
  AvmEvaluation pp;
  AVM_CHECK_STATUS(avm_evaluate_reference(ctx, p, g, NULL, &opt, &pp), AVM_OK);
  for (int r = 0; r < AVM_REGION_COUNT; ++r) {
    AVM_CHECK(pp.region[r].hausdorff <= d + kTol);
    /* Nodes can only be farther from nodes than from the triangles they span. */
    AVM_CHECK(pp.region[r].chamfer >= ev.region[r].chamfer - kTol);
    AVM_CHECK(!pp.region[r].has_quality);
  }
  avm_quadmesh_destroy(p);
  avm_quadmesh_destroy(g);
}

static void test_plate_offset(AvmContext* ctx) {
  const double h = 0.25;
  AvmQuadMesh* g = plate(ctx, 9, 7, 1.0, 1.5, 0.0, AVM_COMPONENT_WALL);
  AvmQuadMesh* p = plate(ctx, 9, 7, 1.0, 1.5, h, AVM_COMPONENT_WALL);
  for (int mode = 0; mode < 2; ++mode) {
    AvmEvalOptions opt;
    avm_eval_options_default(&opt);
    opt.distance_mode = mode ? AVM_DISTANCE_POINT_TO_POINT : AVM_DISTANCE_POINT_TO_SURFACE;
    AvmEvaluation ev;
    AVM_CHECK_STATUS(avm_evaluate_reference(ctx, p, g, NULL, &opt, &ev), AVM_OK);
    const int regions[2] = {AVM_REGION_WALL, AVM_REGION_WHOLE};
    for (int i = 0; i < 2; ++i) {
      const AvmRegionEval* re = &ev.region[regions[i]];
      AVM_CHECK_NEAR(re->chamfer, h, 1e-12);
      AVM_CHECK_NEAR(re->hausdorff, h, 1e-12);
      AVM_CHECK_NEAR(re->chamfer_squared, 2 * h * h, 1e-12);
      AVM_CHECK_NEAR(re->appd, h, 1e-12);
      AVM_CHECK(re->pred_nodes == 63 && re->cells == 48);
    }
    for (int r = AVM_REGION_LEAFLET0; r <= AVM_REGION_LEAFLET2; ++r)
      AVM_CHECK(!ev.region[r].available && isnan(ev.region[r].appd) && ev.region[r].cells == 0);
    for (int k = 0; k < AVM_VALVE_LANDMARK_COUNT; ++k) AVM_CHECK(ev.landmark[k].node == -1);
  }

  /* One interior node lifted by 2 mm: HD sees it exactly, APPD averages it. */
  AvmQuadMesh* bump = avm_quadmesh_clone(ctx, g);
  double* x = (double*)malloc(3 * 63 * sizeof(double));
  memcpy(x, avm_quadmesh_points(g), 3 * 63 * sizeof(double));
  x[3 * (3 * 9 + 4) + 2] = 2.0;
  AVM_CHECK_STATUS(avm_quadmesh_set_points(ctx, bump, x), AVM_OK);
  AvmEvaluation ev;
  AVM_CHECK_STATUS(avm_evaluate_reference(ctx, bump, g, NULL, NULL, &ev), AVM_OK);
  AVM_CHECK_NEAR(ev.region[AVM_REGION_WALL].hausdorff, 2.0, 1e-12);
  AVM_CHECK_NEAR(ev.region[AVM_REGION_WALL].pred_to_ref_max, 2.0, 1e-12);
  AVM_CHECK_NEAR(ev.region[AVM_REGION_WALL].pred_to_ref_mean, 2.0 / 63.0, 1e-12); /* others on the plate */
  /* only the plate node under the lifted one is off the tent, by less than 2 */
  AVM_CHECK(ev.region[AVM_REGION_WALL].ref_to_pred_max > 0.0 && ev.region[AVM_REGION_WALL].ref_to_pred_max < 2.0);
  AVM_CHECK_NEAR(ev.region[AVM_REGION_WALL].ref_to_pred_mean, ev.region[AVM_REGION_WALL].ref_to_pred_max / 63.0, 1e-12);
  AVM_CHECK_NEAR(ev.region[AVM_REGION_WALL].appd, 2.0 / 63.0, 1e-12);
  AVM_CHECK_NEAR(ev.region[AVM_REGION_WALL].chamfer,
                 0.5 * (2.0 / 63.0 + ev.region[AVM_REGION_WALL].ref_to_pred_mean), 1e-12);
  free(x);
  avm_quadmesh_destroy(bump);

  /* The same plate against a triangle surface: CD = HD = h both ways. */
  const double* gx = avm_quadmesh_points(g);
  int32_t tris[6 * 48];
  for (int c = 0; c < 48; ++c) {
    const int32_t* q = avm_quadmesh_quads(g) + 4 * c;
    int32_t* o = tris + 6 * c;
    o[0] = q[0], o[1] = q[1], o[2] = q[3], o[3] = q[1], o[4] = q[2], o[5] = q[3]; /* other diagonal */
  }
  AvmSurface* s = avm_surface_create(ctx, 63, gx, 96, tris);
  const AvmSurface* surfaces[AVM_COMPONENT_COUNT] = {s, NULL, NULL, NULL};
  AVM_CHECK_STATUS(avm_evaluate_surfaces(ctx, p, surfaces, NULL, NULL, &ev), AVM_OK);
  AVM_CHECK(ev.kind == AVM_EVAL_SURFACES);
  AVM_CHECK_NEAR(ev.region[AVM_REGION_WALL].chamfer, h, 1e-12);
  AVM_CHECK_NEAR(ev.region[AVM_REGION_WALL].hausdorff, h, 1e-12);
  AVM_CHECK_NEAR(ev.region[AVM_REGION_WHOLE].hausdorff, h, 1e-12);
  AVM_CHECK(isnan(ev.region[AVM_REGION_WALL].appd) && ev.region[AVM_REGION_WALL].ref_points == 63);
  AVM_CHECK(!ev.region[AVM_REGION_LEAFLET0].available);
  double dist[2], q2[6] = {4.0, 3.0, -3.0, -1.0, 0.0, 0.5};
  AVM_CHECK_STATUS(avm_distances_to_surface(ctx, s, 2, q2, dist), AVM_OK);
  AVM_CHECK_NEAR(dist[0], 3.0, 1e-12);
  AVM_CHECK_NEAR(dist[1], sqrt(1.0 + 0.25), 1e-12);
  const AvmSurface* none[AVM_COMPONENT_COUNT] = {NULL, NULL, NULL, NULL};
  AVM_CHECK_STATUS(avm_evaluate_surfaces(ctx, p, none, NULL, NULL, &ev), AVM_ERR_INVALID_ARGUMENT);
  avm_surface_destroy(s);
  avm_quadmesh_destroy(p);
  avm_quadmesh_destroy(g);
}

static void test_refuses_other_template(AvmContext* ctx) {
  AvmQuadMesh* a = small_template(ctx, 24);
  AvmQuadMesh* b = small_template(ctx, 30);
  AvmEvaluation ev;
  AVM_CHECK_STATUS(avm_evaluate_reference(ctx, a, b, NULL, NULL, &ev), AVM_ERR_INVALID_ARGUMENT);
  AVM_CHECK_CONTAINS(avm_context_message(ctx), "not of the same template");
  AVM_CHECK_CONTAINS(avm_context_message(ctx), "nodes");
  /* Same node count, different connectivity. */
  AvmQuadMesh* p1 = plate(ctx, 4, 6, 1, 1, 0, 0);
  AvmQuadMesh* p2 = plate(ctx, 6, 4, 1, 1, 0, 0);
  AVM_CHECK_STATUS(avm_evaluate_reference(ctx, p1, p2, NULL, NULL, &ev), AVM_ERR_INVALID_ARGUMENT);
  AVM_CHECK_CONTAINS(avm_context_message(ctx), "quad 0 has nodes");
  AvmQuadMesh* p3 = plate(ctx, 4, 6, 1, 1, 0, AVM_COMPONENT_LEAFLET1);
  AVM_CHECK_STATUS(avm_evaluate_reference(ctx, p1, p3, NULL, NULL, &ev), AVM_ERR_INVALID_ARGUMENT);
  AVM_CHECK_CONTAINS(avm_context_message(ctx), "component");
  AVM_CHECK_STATUS(avm_evaluate_reference(ctx, a, NULL, NULL, NULL, &ev), AVM_ERR_INVALID_ARGUMENT);
  avm_quadmesh_destroy(p1);
  avm_quadmesh_destroy(p2);
  avm_quadmesh_destroy(p3);
  avm_quadmesh_destroy(a);
  avm_quadmesh_destroy(b);
}

static void test_regions(AvmContext* ctx) {
  AvmQuadMesh* g = small_template(ctx, 24);
  const double t[3] = {0.0, 0.0, 0.5};
  AvmQuadMesh* p = translated(ctx, g, t, AVM_COMPONENT_LEAFLET1);
  AvmEvaluation ev;
  AVM_CHECK_STATUS(avm_evaluate_reference(ctx, p, g, NULL, NULL, &ev), AVM_OK);
  size_t total = 0;
  for (int r = 0; r < AVM_REGION_WHOLE; ++r) {
    total += ev.region[r].pred_nodes;
    double want = r == AVM_REGION_LEAFLET1 ? 0.5 : 0.0;
    AVM_CHECK_NEAR(ev.region[r].appd, want, kTol);
    if (r != AVM_REGION_LEAFLET1) AVM_CHECK_NEAR(ev.region[r].hausdorff, 0.0, 1e-12);
  }
  AVM_CHECK(ev.region[AVM_REGION_LEAFLET0].pred_nodes == 66 && ev.region[AVM_REGION_LEAFLET0].cells == 50);
  AVM_CHECK(ev.region[AVM_REGION_WALL].pred_nodes == 24 * 9 && ev.region[AVM_REGION_WALL].cells == 24 * 8);
  AVM_CHECK(total == avm_quadmesh_point_count(g) && ev.region[AVM_REGION_WHOLE].pred_nodes == total);
  AVM_CHECK(ev.region[AVM_REGION_WHOLE].cells == avm_quadmesh_quad_count(g));
  AVM_CHECK_NEAR(ev.region[AVM_REGION_WHOLE].appd, 0.5 * 66.0 / (double)total, kTol);
  AVM_CHECK_NEAR(ev.landmark[1].error, 0.5, kTol); /* H1 */
  AVM_CHECK(ev.landmark[0].error == 0.0 && ev.landmark[2].error == 0.0 && ev.landmark[3].error == 0.0);
  AVM_CHECK_NEAR(ev.hinge_error_mean, 0.5 / 3.0, kTol);

  /* Against given landmark points (e.g. a .mrk.json): H0 placed 2 mm above the node. */
  AvmLandmarks* marks = avm_landmarks_create(ctx);
  double h0[3];
  memcpy(h0, avm_quadmesh_points(p) + 3 * (size_t)avm_quadmesh_find_landmark(p, "H0"), sizeof h0);
  h0[2] += 2.0;
  AVM_CHECK_STATUS(avm_landmarks_set(ctx, marks, "H0", h0), AVM_OK);
  AVM_CHECK_STATUS(avm_evaluate_reference(ctx, p, g, marks, NULL, &ev), AVM_OK);
  AVM_CHECK(ev.landmark[0].has_point && !ev.landmark[1].has_point);
  AVM_CHECK_NEAR(ev.landmark[0].error_to_point, 2.0, 1e-12);
  avm_landmarks_destroy(marks);
  avm_quadmesh_destroy(p);
  avm_quadmesh_destroy(g);
}

static void test_quality(AvmContext* ctx) {
  /* Unit squares, then 2:1 rectangles (Verdict aspect ratio Lmax*sum(L)/(4A) = 2*6/8 = 1.5). */
  for (int rect = 0; rect < 2; ++rect) {
    AvmQuadMesh* m = plate(ctx, 4, 3, rect ? 2.0 : 1.0, 1.0, 0.0, AVM_COMPONENT_LEAFLET2);
    AvmEvaluation ev;
    AVM_CHECK_STATUS(avm_evaluate_reference(ctx, m, m, NULL, NULL, &ev), AVM_OK);
    const AvmRegionEval* re = &ev.region[AVM_REGION_LEAFLET2];
    AVM_CHECK(re->has_quality && re->cells == 6 && ev.region[AVM_REGION_WHOLE].has_quality);
    AVM_CHECK(!ev.region[AVM_REGION_WALL].has_quality);
    const AvmMetricSummary* ar = &re->quality[AVM_QUAD_ASPECT_RATIO];
    double want = rect ? 1.5 : 1.0;
    AVM_CHECK(ar->stats.count == 6);
    AVM_CHECK_NEAR(ar->stats.min, want, 1e-12);
    AVM_CHECK_NEAR(ar->stats.max, want, 1e-12);
    AVM_CHECK_NEAR(ar->stats.median, want, 1e-12);
    AVM_CHECK_NEAR(ar->stats.p01, want, 1e-12);
    AVM_CHECK_NEAR(ar->fraction_acceptable, rect ? 0.0 : 1.0, 0.0);
    AVM_CHECK_NEAR(re->quality[AVM_QUAD_SKEW].stats.max, 0.0, 1e-12);
    AVM_CHECK_NEAR(re->quality[AVM_QUAD_SCALED_JACOBIAN].stats.min, 1.0, 1e-12);
    AVM_CHECK_NEAR(re->quality[AVM_QUAD_MIN_ANGLE].stats.min, 90.0, 1e-9);
    AVM_CHECK_NEAR(re->quality[AVM_QUAD_MAX_ANGLE].stats.max, 90.0, 1e-9);
    AVM_CHECK_NEAR(re->quality[AVM_QUAD_WARPAGE].stats.min, 1.0, 1e-12);
    for (int q = AVM_QUAD_SKEW; q <= AVM_QUAD_MAX_ANGLE; ++q)
      AVM_CHECK_MSG(re->quality[q].fraction_acceptable == 1.0, "%s", avm_quad_metric_name((AvmQuadMetric)q));
    AVM_CHECK(re->inverted_cells == 0);
    avm_quadmesh_destroy(m);
  }
  /* A dart (non-convex quad, reflex corner at node 2) next to a unit square: one inverted
   * cell (Verdict scaled Jacobian -0.8 <= 0). */
  const double x[] = {0, 0, 0, 2, 0, 0, 0.5, 0.5, 0, 0, 2, 0, 3, 0, 0, 4, 0, 0, 4, 1, 0, 3, 1, 0};
  const int32_t q[] = {0, 1, 2, 3, 4, 5, 6, 7};
  AvmQuadMesh* m = avm_quadmesh_create(ctx, 8, x, 2, q, NULL);
  AvmEvaluation ev;
  AVM_CHECK_STATUS(avm_evaluate_reference(ctx, m, m, NULL, NULL, &ev), AVM_OK);
  AVM_CHECK(ev.region[AVM_REGION_WALL].inverted_cells == 1);
  AVM_CHECK(ev.region[AVM_REGION_WALL].quality[AVM_QUAD_SCALED_JACOBIAN].fraction_acceptable == 0.5);
  avm_quadmesh_destroy(m);
  double lo, hi;
  AVM_CHECK(avm_quad_metric_acceptable_range(AVM_QUAD_ASPECT_RATIO, &lo, &hi) && lo == 1.0 && hi == 1.3);
  AVM_CHECK(!avm_quad_metric_acceptable_range(AVM_QUAD_METRIC_COUNT, &lo, &hi));
}

static double number(const cJSON* o, const char* key) {
  const cJSON* v = cJSON_GetObjectItemCaseSensitive(o, key);
  return cJSON_IsNumber(v) ? v->valuedouble : NAN;
}

static void test_json(AvmContext* ctx) {
  AvmQuadMesh* g = small_template(ctx, 24);
  const double t[3] = {0.0, 0.3, 0.4};
  AvmQuadMesh* p = translated(ctx, g, t, AVM_COMPONENT_WALL);
  AvmEvaluation ev;
  AVM_CHECK_STATUS(avm_evaluate_reference(ctx, p, g, NULL, NULL, &ev), AVM_OK);
  char path[] = "/tmp/avm_test_evaluate_XXXXXX";
  int fd = mkstemp(path);
  AVM_CHECK(fd >= 0);
  close(fd);
  AVM_CHECK_STATUS(avm_evaluation_write_json(ctx, &ev, path), AVM_OK);
  FILE* f = fopen(path, "rb");
  char buf[1 << 17];
  size_t n = f ? fread(buf, 1, sizeof buf - 1, f) : 0;
  if (f) fclose(f);
  buf[n] = '\0';
  remove(path);
  cJSON* root = cJSON_Parse(buf);
  AVM_CHECK(root != NULL);
  AVM_CHECK(strcmp(cJSON_GetObjectItemCaseSensitive(root, "kind")->valuestring, "reference") == 0);
  AVM_CHECK(strcmp(cJSON_GetObjectItemCaseSensitive(root, "units")->valuestring, "mm") == 0);
  AVM_CHECK(number(root, "nodes") == (double)avm_quadmesh_point_count(g));
  const cJSON* regions = cJSON_GetObjectItemCaseSensitive(root, "regions");
  for (int r = 0; r < AVM_REGION_COUNT; ++r) {
    const cJSON* o = cJSON_GetObjectItemCaseSensitive(regions, avm_eval_region_name(r));
    AVM_CHECK_MSG(cJSON_IsObject(o), "region %s", avm_eval_region_name(r));
    static const char* const keys[] = {"appd", "appd_max", "appd_rms", "chamfer", "hausdorff", "chamfer_squared",
                                       "pred_to_ref_mean", "pred_to_ref_max", "ref_to_pred_mean", "ref_to_pred_max",
                                       "pred_nodes", "ref_points", "cells", "inverted_cells"};
    for (size_t k = 0; k < sizeof keys / sizeof keys[0]; ++k)
      AVM_CHECK_MSG(cJSON_IsNumber(cJSON_GetObjectItemCaseSensitive(o, keys[k])), "%s.%s", avm_eval_region_name(r),
                    keys[k]);
    /* cJSON prints 15 significant digits when they read back within an ulp, else 17 */
    AVM_CHECK_NEAR(number(o, "appd"), ev.region[r].appd, 1e-14);
    AVM_CHECK_NEAR(number(o, "hausdorff"), ev.region[r].hausdorff, 1e-14);
    const cJSON* q = cJSON_GetObjectItemCaseSensitive(o, "quality");
    for (int m = 0; m < AVM_QUAD_METRIC_COUNT; ++m) {
      const cJSON* qm = cJSON_GetObjectItemCaseSensitive(q, avm_quad_metric_name((AvmQuadMetric)m));
      AVM_CHECK_MSG(cJSON_IsObject(qm), "quality %s", avm_quad_metric_name((AvmQuadMetric)m));
      AVM_CHECK_NEAR(number(qm, "median"), ev.region[r].quality[m].stats.median, 1e-12);
      AVM_CHECK(cJSON_GetArraySize(cJSON_GetObjectItemCaseSensitive(qm, "acceptable")) == 2);
      AVM_CHECK(cJSON_IsNumber(cJSON_GetObjectItemCaseSensitive(qm, "fraction_acceptable")));
    }
  }
  AVM_CHECK_NEAR(number(cJSON_GetObjectItemCaseSensitive(regions, "wall"), "appd"), 0.5, kTol);
  const cJSON* marks = cJSON_GetObjectItemCaseSensitive(root, "landmarks");
  AVM_CHECK_NEAR(number(cJSON_GetObjectItemCaseSensitive(marks, "C01"), "error"), 0.5, kTol);
  AVM_CHECK(number(cJSON_GetObjectItemCaseSensitive(marks, "H2"), "error") == 0.0);
  AVM_CHECK(cJSON_IsNull(cJSON_GetObjectItemCaseSensitive(cJSON_GetObjectItemCaseSensitive(marks, "H2"), "error_to_point")));
  AVM_CHECK(cJSON_GetArraySize(cJSON_GetObjectItemCaseSensitive(cJSON_GetObjectItemCaseSensitive(marks, "H2"), "pred")) == 3);
  AVM_CHECK_NEAR(number(root, "commissure_error_mean"), 0.5, kTol);
  cJSON_Delete(root);

  /* A surface evaluation writes APPD as null and regions without a surface as null. */
  AvmQuadMesh* pl = plate(ctx, 5, 5, 1, 1, 0, AVM_COMPONENT_WALL);
  int32_t tri[3] = {0, 1, 5};
  AvmSurface* s = avm_surface_create(ctx, 25, avm_quadmesh_points(pl), 1, tri);
  const AvmSurface* surfaces[AVM_COMPONENT_COUNT] = {s, NULL, NULL, NULL};
  AVM_CHECK_STATUS(avm_evaluate_surfaces(ctx, pl, surfaces, NULL, NULL, &ev), AVM_OK);
  char* text = NULL;
  AVM_CHECK_STATUS(avm_evaluation_to_json(ctx, &ev, &text), AVM_OK);
  root = cJSON_Parse(text);
  regions = cJSON_GetObjectItemCaseSensitive(root, "regions");
  AVM_CHECK(cJSON_IsNull(cJSON_GetObjectItemCaseSensitive(cJSON_GetObjectItemCaseSensitive(regions, "wall"), "appd")));
  AVM_CHECK(cJSON_IsNull(cJSON_GetObjectItemCaseSensitive(regions, "leaflet0")));
  AVM_CHECK(strcmp(cJSON_GetObjectItemCaseSensitive(root, "kind")->valuestring, "surfaces") == 0);
  cJSON_Delete(root);
  free(text);
  AVM_CHECK_STATUS(avm_evaluation_write_json(ctx, &ev, "/nonexistent-dir/x.json"), AVM_ERR_IO);
  AVM_CHECK_CONTAINS(avm_context_message(ctx), "/nonexistent-dir/x.json");
  avm_surface_destroy(s);
  avm_quadmesh_destroy(pl);
  avm_quadmesh_destroy(p);
  avm_quadmesh_destroy(g);
}

int main(void) {
  AvmContext* ctx = avm_context_create();
  test_identical(ctx);
  test_translation(ctx);
  test_plate_offset(ctx);
  test_refuses_other_template(ctx);
  test_regions(ctx);
  test_quality(ctx);
  test_json(ctx);
  AVM_CHECK(strcmp(avm_eval_region_name(AVM_REGION_WHOLE), "whole") == 0 && !avm_eval_region_name(5));
  AVM_CHECK(avm_eval_region_of_component(AVM_COMPONENT_LEAFLET0) == AVM_REGION_LEAFLET0);
  avm_context_destroy(ctx);
  return AVM_TEST_EXIT_CODE();
}
