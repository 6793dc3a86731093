/* Template fitting from hand-drawn boundary curves: the polylines the viewer's curve widget
 * makes (a few clicks on the surface joined by geodesics along its triangle edges:
 * zig-zag, a spike at every click, uneven spacing, 15-30% more arc length than the curve;
 * fit_handdrawn.h) on the viewer GUI test's case (`avm synth --seed 1`), drawn with 10
 * clicks as the GUI test does, with fewer and more clicks and in either direction. Before
 * the drawn-curve correspondence (avm_fit_drawn.c) 10 clicks left an inverted quad
 * (scaled Jacobian -0.39) and 4 nodes up to 0.058 mm off their surface here. Asserts the
 * issue's bars on every fit: no inverted quad, >= 99% of quads with minimum angle >= 30
 * degrees, median aspect ratio <= 1.5, interior nodes within 0.01 mm of their surface,
 * boundary nodes within 0.05 mm of their drawn polyline (a commissure node of the wall
 * ends two attachment curves, which a drawing need not end at the same point: it must be
 * on one of them). The landmark nodes' distance to the clicked landmarks is printed, not
 * asserted: a hinge clicked on the wall need not lie on the attachment polyline drawn on the
 * leaflet (with 6 clicks the geodesic cuts the hinge's corner by 1.6 mm), and the hinge
 * node sits on that polyline. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "avm/avm_fit.h"
#include "avm/avm_quality.h"
#include "avm/avm_template.h"
#include "avm_bvh.h"
#include "avm_internal.h"
#include "avm_test.h"
#include "polyline_distance.h"
#include "fit_handdrawn.h"

static void check_bars(AvmContext* ctx, const char* what, const AvmQuadMesh* mesh, const AvmFitTargets* t) {
  const double* x = avm_quadmesh_points(mesh);
  const size_t n = avm_quadmesh_point_count(mesh), nq = avm_quadmesh_quad_count(mesh);
  double* curve_d = (double*)malloc(n * sizeof(double));
  int32_t* node_comp = (int32_t*)calloc(n, sizeof(int32_t));
  double* v = (double*)malloc(nq * sizeof(double));
  if (!curve_d || !node_comp || !v) {
    AVM_CHECK(0);
    free(curve_d), free(node_comp), free(v);
    return;
  }
  for (size_t i = 0; i < n; ++i) curve_d[i] = -1;
  for (size_t k = 0; k < avm_quadmesh_node_set_count(mesh); ++k) {
    size_t count;
    const int32_t* ids;
    const char* curve = avm_template_target_curve(avm_quadmesh_node_set(mesh, k, &count, &ids));
    if (!curve) continue;
    const AvmPolyline* c = t->curves[avm_fit_curve_index(curve)];
    for (size_t i = 0; i < count; ++i) {
      double d = polyline_distance(c, x + 3 * ids[i]);
      if (curve_d[ids[i]] < 0 || d < curve_d[ids[i]]) curve_d[ids[i]] = d;
    }
  }
  double worst_curve = 0, worst_surface = 0;
  for (size_t i = 0; i < n; ++i)
    if (curve_d[i] > worst_curve) worst_curve = curve_d[i];
  const int32_t* comp = avm_quadmesh_components(mesh);
  const int32_t* quads = avm_quadmesh_quads(mesh);
  for (size_t q = 0; q < nq; ++q)
    for (int k = 0; k < 4; ++k) node_comp[quads[4 * q + k]] = comp[q];
  for (int c = 0; c < AVM_COMPONENT_COUNT; ++c) {
    const AvmSurface* s = t->surfaces[c];
    AvmBvh* bvh = avm_bvh_build(ctx, s->points, s->n_points, s->triangles, s->n_triangles);
    for (size_t i = 0; bvh && i < n; ++i)
      if (node_comp[i] == c && curve_d[i] < 0) {
        double d = avm_bvh_closest(bvh, x + 3 * i, NULL, NULL);
        if (d > worst_surface) worst_surface = d;
      }
    avm_bvh_destroy(bvh);
  }
  double worst_landmark = 0;
  for (int k = 0; t->landmarks && k < AVM_VALVE_LANDMARK_COUNT; ++k) {
    double want[3];
    int32_t node = avm_quadmesh_find_landmark(mesh, avm_valve_landmark_label(k));
    if (node < 0 || !avm_landmarks_find(t->landmarks, avm_valve_landmark_label(k), want)) continue;
    double d = sqrt(fhd_d2(x + 3 * node, want));
    if (d > worst_landmark) worst_landmark = d;
  }
  AVM_CHECK_STATUS(avm_quad_quality(ctx, mesh, AVM_QUAD_SCALED_JACOBIAN, v), AVM_OK);
  size_t inverted = 0;
  for (size_t q = 0; q < nq; ++q) inverted += !(v[q] > 0);
  const double sj_min = avm_stats(v, nq).min;
  AVM_CHECK_STATUS(avm_quad_quality(ctx, mesh, AVM_QUAD_MIN_ANGLE, v), AVM_OK);
  const double angle_ok = avm_fraction_at_least(v, nq, 30.0);
  AVM_CHECK_STATUS(avm_quad_quality(ctx, mesh, AVM_QUAD_ASPECT_RATIO, v), AVM_OK);
  const double aspect = avm_stats(v, nq).median;
  printf("%s: scaled Jacobian min %.3f (%zu inverted), min angle >= 30 on %.4f, aspect median %.3f, interior node "
         "<= %.2g mm off its surface, boundary node <= %.3f mm off its polyline, landmark <= %.3f mm\n",
         what, sj_min, inverted, angle_ok, aspect, worst_surface, worst_curve, worst_landmark);
  AVM_CHECK_MSG(inverted == 0, "%s: %zu inverted quads (scaled Jacobian min %.3f)", what, inverted, sj_min);
  AVM_CHECK_MSG(angle_ok >= 0.99, "%s: %.4f of quads with min angle >= 30", what, angle_ok);
  AVM_CHECK_MSG(aspect <= 1.5, "%s: median aspect ratio %.3f", what, aspect);
  AVM_CHECK_MSG(worst_surface <= 0.01, "%s: interior node %.3g mm from its surface", what, worst_surface);
  AVM_CHECK_MSG(worst_curve <= 0.05, "%s: boundary node %.3g mm from its polylines", what, worst_curve);
  free(curve_d), free(node_comp), free(v);
}

int main(void) {
  AvmContext* ctx = avm_context_create();
  AvmQuadMesh* templ = NULL;
  AVM_CHECK_STATUS(avm_template_generate(ctx, NULL, NULL, &templ), AVM_OK);
  char dir[] = "/tmp/avm-test-fit-handdrawn-XXXXXX";
  AVM_CHECK(mkdtemp(dir) != NULL);
  char cmd[2048], case_dir[1024];
  snprintf(cmd, sizeof cmd, "'%s' synth --count 1 --seed 1 --no-ct --out '%s/cohort' > /dev/null 2>&1", AVM_BINARY, dir);
  AVM_CHECK(system(cmd) == 0);
  snprintf(case_dir, sizeof case_dir, "%s/cohort/case_0000", dir);
  static const struct {
    int clicks, reverse_mask;
  } kDrawings[] = {{10, 0}, {6, 0xff}, {20, 0x5a}};
  for (size_t d = 0; d < sizeof kDrawings / sizeof kDrawings[0]; ++d) {
    AvmFitTargets* t = NULL;
    AVM_CHECK_STATUS(avm_fit_load_case(ctx, case_dir, &t), AVM_OK);
    if (!t) break;
    int clicks[AVM_FIT_CURVE_COUNT];
    for (int i = 0; i < AVM_FIT_CURVE_COUNT; ++i) clicks[i] = kDrawings[d].clicks;
    AVM_CHECK(fhd_redraw_targets(ctx, t, clicks, kDrawings[d].reverse_mask));
    /* the drawing is what the widget makes: many more points than clicks, longer than the curve */
    AVM_CHECK(t->curves[AVM_FIT_CURVE_FREE_EDGE0]->n_points > 5 * (size_t)kDrawings[d].clicks);
    AvmQuadMesh* mesh = NULL;
    AVM_CHECK_STATUS(avm_fit_run(ctx, templ, t, NULL, NULL, NULL, &mesh), AVM_OK);
    char what[96];
    snprintf(what, sizeof what, "%d clicks per curve, reversed 0x%02x", kDrawings[d].clicks, kDrawings[d].reverse_mask);
    if (mesh) check_bars(ctx, what, mesh, t);
    avm_quadmesh_destroy(mesh);
    avm_fit_targets_destroy(t);
  }
  snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
  AVM_CHECK(system(cmd) == 0);
  avm_quadmesh_destroy(templ);
  avm_context_destroy(ctx);
  return AVM_TEST_EXIT_CODE();
}
