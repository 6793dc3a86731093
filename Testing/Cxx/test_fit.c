/* Template fitting (avm_fit.h): known analytic targets, robustness to curve direction,
 * point count and missing landmarks, clear errors for contradictory input, cancellation
 * and progress. Targets are small (about 12k triangles) to keep the test fast. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "avm/avm_fit.h"
#include "avm/avm_quality.h"
#include "avm/avm_template.h"
#include "avm_bvh.h"
#include "avm_internal.h"
#include "avm_test.h"
#include "polyline_distance.h"
#include "fit_test_targets.h"
#include "fit_stress_cases.h"

static AvmQuadMesh* g_template;

static AvmFitTargets* make_targets(AvmContext* ctx, int reverse_mask, int curve_points, int landmarks) {
  FitTargetSpec sp;
  ftt_spec_default(&sp);
  sp.triangles = 12000;
  sp.reverse_mask = reverse_mask;
  sp.curve_points = curve_points;
  sp.with_landmarks = landmarks;
  return ftt_make(ctx, &sp);
}

typedef struct ProgressLog {
  int calls, last_iteration, increasing, stages_seen[6], cancel_at;
} ProgressLog;

static int on_progress(void* user, const AvmFitProgress* p) {
  ProgressLog* log = (ProgressLog*)user;
  if (log->calls > 0 && p->iteration <= log->last_iteration) log->increasing = 0;
  log->last_iteration = p->iteration;
  if (p->stage >= 1 && p->stage <= 5) log->stages_seen[p->stage] = 1;
  ++log->calls;
  return log->cancel_at > 0 && log->calls >= log->cancel_at;
}

/* Fitted mesh checks: interior nodes on their surfaces, boundary nodes on their polylines,
 * landmarks near the given ones, no inverted element. */
static void check_fitted(AvmContext* ctx, const AvmQuadMesh* mesh, const AvmFitTargets* t, const AvmLandmarks* truth) {
  const double* x = avm_quadmesh_points(mesh);
  const size_t n = avm_quadmesh_point_count(mesh);
  int* on_curve = (int*)calloc(n, sizeof(int));
  double worst_curve = 0;
  for (size_t k = 0; k < avm_quadmesh_node_set_count(mesh); ++k) {
    size_t count;
    const int32_t* ids;
    const char* name = avm_quadmesh_node_set(mesh, k, &count, &ids);
    const char* curve = avm_template_target_curve(name);
    if (!curve) continue;
    const AvmPolyline* c = t->curves[avm_fit_curve_index(curve)];
    for (size_t i = 0; i < count; ++i) {
      on_curve[ids[i]] = 1;
      double d = polyline_distance(c, x + 3 * ids[i]);
      if (d > worst_curve) worst_curve = d;
    }
  }
  AVM_CHECK_MSG(worst_curve < 1e-6, "boundary node %.3g mm from its polyline", worst_curve);
  const int32_t* comp = avm_quadmesh_components(mesh);
  const int32_t* quads = avm_quadmesh_quads(mesh);
  int32_t* node_comp = (int32_t*)calloc(n, sizeof(int32_t));
  for (size_t q = 0; q < avm_quadmesh_quad_count(mesh); ++q)
    for (int k = 0; k < 4; ++k) node_comp[quads[4 * q + k]] = comp[q];
  double worst_surface = 0;
  for (int c = 0; c < AVM_COMPONENT_COUNT; ++c) {
    const AvmSurface* s = t->surfaces[c];
    AvmBvh* bvh = avm_bvh_build(ctx, s->points, s->n_points, s->triangles, s->n_triangles);
    for (size_t i = 0; i < n; ++i)
      if (node_comp[i] == c && !on_curve[i]) {
        double d = avm_bvh_closest(bvh, x + 3 * i, NULL, NULL);
        if (d > worst_surface) worst_surface = d;
      }
    avm_bvh_destroy(bvh);
  }
  AVM_CHECK_MSG(worst_surface < 0.01, "interior node %.3g mm from its surface", worst_surface);
  if (truth)
    for (int k = 0; k < AVM_VALVE_LANDMARK_COUNT; ++k) {
      double want[3];
      int32_t node = avm_quadmesh_find_landmark(mesh, avm_valve_landmark_label(k));
      AVM_CHECK(node >= 0);
      if (node < 0 || !avm_landmarks_find(truth, avm_valve_landmark_label(k), want)) continue;
      const double* got = x + 3 * node;
      double d = sqrt((got[0] - want[0]) * (got[0] - want[0]) + (got[1] - want[1]) * (got[1] - want[1]) +
                      (got[2] - want[2]) * (got[2] - want[2]));
      AVM_CHECK_MSG(d < 0.5, "landmark %s %.3g mm from the given one", avm_valve_landmark_label(k), d);
    }
  size_t nq = avm_quadmesh_quad_count(mesh);
  double* sj = (double*)malloc(nq * sizeof(double));
  AVM_CHECK_STATUS(avm_quad_quality(ctx, mesh, AVM_QUAD_SCALED_JACOBIAN, sj), AVM_OK);
  AvmStats st = avm_stats(sj, nq);
  AVM_CHECK_MSG(st.min > 0, "scaled Jacobian min %.3f", st.min);
  AVM_CHECK_STATUS(avm_quad_quality(ctx, mesh, AVM_QUAD_MIN_ANGLE, sj), AVM_OK);
  AVM_CHECK_MSG(avm_fraction_at_least(sj, nq, 30.0) >= 0.99, "%.4f of quads with min angle >= 30",
                avm_fraction_at_least(sj, nq, 30.0));
  AVM_CHECK(avm_quadmesh_node_set_count(mesh) == avm_quadmesh_node_set_count(g_template));
  AVM_CHECK(avm_quadmesh_landmark_count(mesh) == avm_quadmesh_landmark_count(g_template));
  AVM_CHECK(avm_quadmesh_grid_count(mesh) == avm_quadmesh_grid_count(g_template));
  free(sj);
  free(on_curve);
  free(node_comp);
}

/* Median over the leaflet grid columns of the free-edge row's share of the column's height,
 * fitted over template (1: the template's grading kept). */
static double free_edge_row_share(const AvmQuadMesh* fit) {
  double ratios[3 * 512];
  size_t n = 0;
  const double *x = avm_quadmesh_points(fit), *x0 = avm_quadmesh_points(g_template);
  for (int c = AVM_COMPONENT_LEAFLET0; c < AVM_COMPONENT_COUNT; ++c) {
    const AvmComponentGrid* g = avm_quadmesh_find_grid(g_template, c);
    if (!g || g->nu > 512) return -1;
    for (int32_t i = 0; i < g->nu; ++i) {
      double share[2];
      for (int m = 0; m < 2; ++m) {
        const double* p = m ? x : x0;
        double total = 0, last = 0;
        for (int32_t j = 0; j + 1 < g->nv; ++j) {
          const double *a = p + 3 * (g->first_node + j * g->nu + i), *b = a + 3 * g->nu;
          last = sqrt((b[0] - a[0]) * (b[0] - a[0]) + (b[1] - a[1]) * (b[1] - a[1]) + (b[2] - a[2]) * (b[2] - a[2]));
          total += last;
        }
        share[m] = last / total;
      }
      ratios[n++] = share[1] / share[0];
    }
  }
  return avm_stats(ratios, n).median;
}

/* Benchmark case i (ftt_bench_case, shared with bench_fit.c): random valve shape and pose,
 * about 100k irregular target triangles, Gaussian vertex noise. */
static AvmFitTargets* make_noisy_case(AvmContext* ctx, int i, double noise) {
  FitTargetSpec sp = ftt_bench_case(i, 100000, noise);
  return ftt_make(ctx, &sp);
}

static double max_node_difference(const AvmQuadMesh* a, const AvmQuadMesh* b) {
  double worst = 0;
  const double *x = avm_quadmesh_points(a), *y = avm_quadmesh_points(b);
  for (size_t i = 0; i < avm_quadmesh_point_count(a); ++i) {
    double d = sqrt((x[3 * i] - y[3 * i]) * (x[3 * i] - y[3 * i]) + (x[3 * i + 1] - y[3 * i + 1]) * (x[3 * i + 1] - y[3 * i + 1]) +
                    (x[3 * i + 2] - y[3 * i + 2]) * (x[3 * i + 2] - y[3 * i + 2]));
    if (d > worst) worst = d;
  }
  return worst;
}

/* Known analytic target, curves in their drawn direction: a valid fit, progress from every
 * stage with strictly increasing iterations; *fit_base is kept for the comparisons. */
static void test_known_target(AvmContext* ctx, const AvmFitTargets* base, AvmQuadMesh** fit_base) {
  ProgressLog log = {0, -1, 1, {0}, 0};
  AVM_CHECK_STATUS(avm_fit_run(ctx, g_template, base, NULL, on_progress, &log, fit_base), AVM_OK);
  AVM_CHECK(*fit_base != NULL);
  if (*fit_base) check_fitted(ctx, *fit_base, base, base->landmarks);
  AVM_CHECK(log.increasing);
  AVM_CHECK(log.calls > 20);
  for (int s = 1; s <= 5; ++s) AVM_CHECK_MSG(log.stages_seen[s], "no progress from stage %d", s);
}

/* One thread gives the same nodes bit for bit (components are solved side by side with 2
 * threads, each single-threaded; the stage-5 projection is split by node). */
static void test_one_thread_same(AvmContext* ctx, const AvmFitTargets* base, const AvmQuadMesh* fit_base) {
  AvmFitParams one;
  avm_fit_params_default(&one);
  one.num_threads = 1;
  AvmQuadMesh* fit_one = NULL;
  AVM_CHECK_STATUS(avm_fit_run(ctx, g_template, base, &one, NULL, NULL, &fit_one), AVM_OK);
  if (fit_base && fit_one)
    AVM_CHECK_MSG(max_node_difference(fit_base, fit_one) == 0.0, "1 thread moves nodes %.3g mm",
                  max_node_difference(fit_base, fit_one));
  avm_quadmesh_destroy(fit_one);
}

/* Each rim loop of t started `shift` points later (its points and direction kept). */
static void shift_loops(AvmContext* ctx, AvmFitTargets* t, size_t shift) {
  for (int k = AVM_FIT_CURVE_WALL_INFLOW; k <= AVM_FIT_CURVE_WALL_OUTFLOW; ++k) {
    const size_t n = avm_polyline_point_count(t->curves[k]);
    const double* p = avm_polyline_points(t->curves[k]);
    double* q = (double*)malloc(3 * n * sizeof(double));
    for (size_t i = 0; i < n; ++i) memcpy(q + 3 * i, p + 3 * ((i + shift) % n), 3 * sizeof(double));
    AvmPolyline* c = avm_polyline_create(ctx, avm_polyline_name(t->curves[k]), n, q, 1);
    free(q);
    AVM_CHECK(c != NULL);
    if (!c) continue;
    avm_polyline_destroy(t->curves[k]);
    t->curves[k] = c;
  }
}

/* Every curve reversed, the rim loops started elsewhere, with the quality stage's boundary moves on
 * and off: the same fit bit for bit (the fit puts the curves in a canonical order first); curves
 * resampled to other point counts: nearly the same fit. */
static void test_curve_direction_and_sampling(AvmContext* ctx, const AvmQuadMesh* fit_base) {
  AvmFitTargets* reversed = make_targets(ctx, 0xff, 0, 1);
  AvmQuadMesh* fit_rev = NULL;
  AVM_CHECK_STATUS(avm_fit_run(ctx, g_template, reversed, NULL, NULL, NULL, &fit_rev), AVM_OK);
  if (fit_base && fit_rev)
    AVM_CHECK_MSG(max_node_difference(fit_base, fit_rev) == 0.0, "reversed curves move nodes %.3g mm",
                  max_node_difference(fit_base, fit_rev));
  AvmFitParams other;
  avm_fit_params_default(&other);
  other.quality_boundary = !other.quality_boundary;
  AvmFitTargets* plain = make_targets(ctx, 0, 0, 1);
  shift_loops(ctx, reversed, 7);
  AvmQuadMesh *fit_plain = NULL, *fit_shifted = NULL;
  AVM_CHECK_STATUS(avm_fit_run(ctx, g_template, plain, &other, NULL, NULL, &fit_plain), AVM_OK);
  AVM_CHECK_STATUS(avm_fit_run(ctx, g_template, reversed, &other, NULL, NULL, &fit_shifted), AVM_OK);
  if (fit_plain && fit_shifted)
    AVM_CHECK_MSG(max_node_difference(fit_plain, fit_shifted) == 0.0,
                  "reversed curves with the loops started elsewhere move nodes %.3g mm (quality_boundary %d)",
                  max_node_difference(fit_plain, fit_shifted), other.quality_boundary);
  avm_quadmesh_destroy(fit_plain);
  avm_quadmesh_destroy(fit_shifted);
  avm_fit_targets_destroy(plain);
  AvmFitTargets* dense = make_targets(ctx, 0, 400, 1);
  AvmQuadMesh* fit_dense = NULL;
  AVM_CHECK_STATUS(avm_fit_run(ctx, g_template, dense, NULL, NULL, NULL, &fit_dense), AVM_OK);
  if (fit_dense) check_fitted(ctx, fit_dense, dense, dense->landmarks);
  if (fit_base && fit_dense)
    AVM_CHECK_MSG(max_node_difference(fit_base, fit_dense) < 0.3, "resampled curves move nodes %.3g mm",
                  max_node_difference(fit_base, fit_dense));
  avm_quadmesh_destroy(fit_rev);
  avm_quadmesh_destroy(fit_dense);
  avm_fit_targets_destroy(reversed);
  avm_fit_targets_destroy(dense);
}

/* Missing landmarks: anchors derived from the curves. */
static void test_missing_landmarks(AvmContext* ctx, const AvmFitTargets* base, const AvmQuadMesh* fit_base) {
  AvmFitTargets* bare = make_targets(ctx, -1, 0, 0);
  AvmQuadMesh* fit_bare = NULL;
  AVM_CHECK_STATUS(avm_fit_run(ctx, g_template, bare, NULL, NULL, NULL, &fit_bare), AVM_OK);
  if (fit_bare) {
    check_fitted(ctx, fit_bare, bare, base->landmarks); /* base's landmarks are the truth */
    if (fit_base)
      AVM_CHECK_MSG(max_node_difference(fit_base, fit_bare) < 1.0, "no landmarks moves nodes %.3g mm",
                    max_node_difference(fit_base, fit_bare));
  }
  avm_quadmesh_destroy(fit_bare);
  avm_fit_targets_destroy(bare);
}

/* Contradictory input: a curve far from its surface, a missing component, a degenerate
 * curve, a template whose leaflet grid lies over another component's nodes (the grading term
 * walks the leaflet grids): refused with a message naming the fault, no mesh. */
static void test_contradictory_input(AvmContext* ctx, const AvmFitTargets* base) {
  AvmFitTargets* far = make_targets(ctx, 0, 0, 1);
  AvmPolyline* fe = far->curves[AVM_FIT_CURVE_FREE_EDGE0 + 1];
  for (size_t i = 0; i < fe->n_points; ++i) fe->points[3 * i + 0] += 6.0;
  AvmQuadMesh* none = NULL;
  AVM_CHECK_STATUS(avm_fit_run(ctx, g_template, far, NULL, NULL, NULL, &none), AVM_ERR_FORMAT);
  AVM_CHECK_CONTAINS(avm_context_message(ctx), "leaflet1_free_edge");
  AVM_CHECK_CONTAINS(avm_context_message(ctx), "mm");
  AVM_CHECK(none == NULL);
  avm_surface_destroy(far->surfaces[AVM_COMPONENT_LEAFLET2]);
  far->surfaces[AVM_COMPONENT_LEAFLET2] = NULL;
  AVM_CHECK_STATUS(avm_fit_run(ctx, g_template, far, NULL, NULL, NULL, &none), AVM_ERR_INVALID_ARGUMENT);
  AVM_CHECK_CONTAINS(avm_context_message(ctx), "leaflet2");
  AVM_CHECK(none == NULL);
  AvmFitTargets* degenerate = make_targets(ctx, 0, 0, 1);
  AvmPolyline* att = degenerate->curves[AVM_FIT_CURVE_ATTACHMENT0];
  for (size_t i = 1; i < att->n_points; ++i)
    for (int d = 0; d < 3; ++d) att->points[3 * i + d] = att->points[d];
  AVM_CHECK_STATUS(avm_fit_run(ctx, g_template, degenerate, NULL, NULL, NULL, &none), AVM_ERR_FORMAT);
  AVM_CHECK_CONTAINS(avm_context_message(ctx), "leaflet0_attachment");
  AVM_CHECK_CONTAINS(avm_context_message(ctx), "degenerate");
  AvmQuadMesh* bad_grid = avm_quadmesh_clone(ctx, g_template);
  AVM_CHECK(bad_grid != NULL);
  AvmComponentGrid g = *avm_quadmesh_find_grid(g_template, AVM_COMPONENT_LEAFLET0);
  g.first_node = 0; /* the wall's first nodes */
  AVM_CHECK_STATUS(avm_quadmesh_set_grid(ctx, bad_grid, &g), AVM_OK);
  AVM_CHECK_STATUS(avm_fit_run(ctx, bad_grid, base, NULL, NULL, NULL, &none), AVM_ERR_FORMAT);
  AVM_CHECK_CONTAINS(avm_context_message(ctx), "grid of leaflet0");
  AVM_CHECK(none == NULL);
  avm_quadmesh_destroy(bad_grid);
  avm_fit_targets_destroy(far);
  avm_fit_targets_destroy(degenerate);
}

/* Cancellation from the callback in stage 3: AVM_ERR_CANCELLED and a usable mesh. */
static void test_cancellation(AvmContext* ctx, const AvmFitTargets* base) {
  ProgressLog cancel = {0, -1, 1, {0}, 25};
  AvmQuadMesh* fit_cancel = NULL;
  AVM_CHECK_STATUS(avm_fit_run(ctx, g_template, base, NULL, on_progress, &cancel, &fit_cancel), AVM_ERR_CANCELLED);
  AVM_CHECK(fit_cancel != NULL);
  AVM_CHECK(cancel.calls == 25);
  if (fit_cancel) {
    int finite = 1;
    for (size_t i = 0; i < 3 * avm_quadmesh_point_count(fit_cancel); ++i)
      finite &= isfinite(avm_quadmesh_points(fit_cancel)[i]) != 0;
    AVM_CHECK(finite);
    AVM_CHECK(avm_quadmesh_point_count(fit_cancel) == avm_quadmesh_point_count(g_template));
  }
  avm_quadmesh_destroy(fit_cancel);
}

/* A noisy 100k-triangle case (benchmark case 15 at 0.4 mm noise): no inverted quad (Verdict
 * scaled Jacobian > 0) and >= 99 % of quads with minimum angle >= 30 degrees. A closest-point
 * projection in stage 5 folds thin rows on rough surfaces (it moves nodes tangentially); the
 * projection along the mesh normal and the repairs after it must not. */
static void test_noisy_case_valid(AvmContext* ctx) {
  AvmFitTargets* noisy = make_noisy_case(ctx, 15, 0.4);
  AVM_CHECK(noisy != NULL);
  AvmQuadMesh* fit_noisy = NULL;
  AVM_CHECK_STATUS(avm_fit_run(ctx, g_template, noisy, NULL, NULL, NULL, &fit_noisy), AVM_OK);
  if (fit_noisy) {
    size_t nq = avm_quadmesh_quad_count(fit_noisy), inverted = 0;
    double* sj = (double*)malloc(nq * sizeof(double));
    AVM_CHECK_STATUS(avm_quad_quality(ctx, fit_noisy, AVM_QUAD_SCALED_JACOBIAN, sj), AVM_OK);
    for (size_t q = 0; q < nq; ++q) inverted += !(sj[q] > 0);
    AVM_CHECK_MSG(inverted == 0, "noisy case: %zu inverted quads, scaled Jacobian min %.3f", inverted,
                  avm_stats(sj, nq).min);
    AVM_CHECK_STATUS(avm_quad_quality(ctx, fit_noisy, AVM_QUAD_MIN_ANGLE, sj), AVM_OK);
    AVM_CHECK_MSG(avm_fraction_at_least(sj, nq, 30.0) >= 0.99, "noisy case: %.4f of quads with min angle >= 30",
                  avm_fraction_at_least(sj, nq, 30.0));
    free(sj);
  }
  avm_quadmesh_destroy(fit_noisy);
  avm_fit_targets_destroy(noisy);
}

/* The grading term spreads a commissure's shear over the leaflet rows (benchmark case 14,
 * noise-free), measured with the template's own proportions as the leaflets' reference
 * (adapt_leaflet_rows 0), where the row at the free edge would otherwise take the shear: with it
 * that row takes at most 2.5x its template share of the column's height and less than 0.75x of
 * what it takes without. With the defaults (the leaflets' stage-2 layout as their reference) the
 * row takes at most 2.5x its share too; median aspect <= 1.5. */
static void test_grading_term(AvmContext* ctx) {
  AvmFitTargets* c14 = make_noisy_case(ctx, 14, 0.0);
  AVM_CHECK(c14 != NULL);
  AvmFitParams on, off;
  avm_fit_params_default(&on);
  on.adapt_leaflet_rows = 0;
  off = on;
  AVM_CHECK(off.grading_weight > 0);
  off.grading_weight = 0;
  AvmQuadMesh *graded = NULL, *ungraded = NULL, *adapted = NULL;
  AVM_CHECK_STATUS(avm_fit_run(ctx, g_template, c14, &on, NULL, NULL, &graded), AVM_OK);
  AVM_CHECK_STATUS(avm_fit_run(ctx, g_template, c14, &off, NULL, NULL, &ungraded), AVM_OK);
  AVM_CHECK_STATUS(avm_fit_run(ctx, g_template, c14, NULL, NULL, NULL, &adapted), AVM_OK);
  if (adapted) {
    const double share = free_edge_row_share(adapted);
    printf("case 14: free-edge row share over template %.2f with the default parameters\n", share);
    AVM_CHECK_MSG(share > 0 && share <= 2.5, "defaults: free-edge row share %.2f x template", share);
    size_t nq = avm_quadmesh_quad_count(adapted);
    double* v = (double*)malloc(nq * sizeof(double));
    AVM_CHECK_STATUS(avm_quad_quality(ctx, adapted, AVM_QUAD_ASPECT_RATIO, v), AVM_OK);
    AVM_CHECK_MSG(avm_stats(v, nq).median <= 1.5, "case 14, defaults: median aspect %.4f", avm_stats(v, nq).median);
    free(v);
  }
  avm_quadmesh_destroy(adapted);
  if (graded && ungraded) {
    const double with = free_edge_row_share(graded), without = free_edge_row_share(ungraded);
    printf("case 14: free-edge row share over template %.2f with the grading term, %.2f without\n", with, without);
    AVM_CHECK_MSG(with > 0 && with <= 2.5, "grading term: free-edge row share %.2f x template", with);
    AVM_CHECK_MSG(with < 0.75 * without, "grading term: share %.2f not below 0.75 x %.2f without it", with, without);
    size_t nq = avm_quadmesh_quad_count(graded);
    double* v = (double*)malloc(nq * sizeof(double));
    AVM_CHECK_STATUS(avm_quad_quality(ctx, graded, AVM_QUAD_ASPECT_RATIO, v), AVM_OK);
    AVM_CHECK_MSG(avm_stats(v, nq).median <= 1.5, "case 14: median aspect %.4f", avm_stats(v, nq).median);
    free(v);
  }
  avm_quadmesh_destroy(graded);
  avm_quadmesh_destroy(ungraded);
  avm_fit_targets_destroy(c14);
}

/* The corner barrier of stages 3-5 (corner_barrier 1): every corner valid when stage 3 opens is
 * valid when stage 5 closes and in the fitted mesh (measured here, fsc_corner_validity, against
 * the positions the opening and closing progress reports carry), each stage's closing report says
 * it lost none, and the fit still meets the analytic target's bars (check_fitted). */
typedef struct BarrierLog {
  double* x3; /* positions when stage 3 opened */
  double* x5; /* when stage 5 closed */
  long long lost[AVM_FIT_STAGE_COUNT + 1], opened[AVM_FIT_STAGE_COUNT + 1];
} BarrierLog;

static int keep_barrier(void* user, const AvmFitProgress* p) {
  BarrierLog* log = (BarrierLog*)user;
  if (p->invalid_corners < 0 || p->stage < 1 || p->stage > AVM_FIT_STAGE_COUNT) return 0;
  double** keep = NULL;
  if (p->corners_lost < 0) {
    log->opened[p->stage] = p->invalid_corners;
    if (p->stage == AVM_FIT_STAGE_BOUNDARY) keep = &log->x3;
  } else {
    log->lost[p->stage] = p->corners_lost;
    if (p->stage == AVM_FIT_STAGE_PROJECTION) keep = &log->x5;
  }
  if (keep && !*keep) *keep = (double*)malloc(3 * p->node_count * sizeof(double));
  if (keep && *keep) memcpy(*keep, p->points, 3 * p->node_count * sizeof(double));
  return 0;
}

static void test_corner_barrier(AvmContext* ctx, const AvmFitTargets* base) {
  AvmFitParams p;
  avm_fit_params_default(&p);
  p.corner_barrier = 1;
  BarrierLog log;
  memset(&log, 0, sizeof log);
  for (int s = 0; s <= AVM_FIT_STAGE_COUNT; ++s) log.lost[s] = log.opened[s] = -1;
  AvmQuadMesh* fit = NULL;
  AVM_CHECK_STATUS(avm_fit_run(ctx, g_template, base, &p, keep_barrier, &log, &fit), AVM_OK);
  AVM_CHECK(fit != NULL && log.x3 != NULL && log.x5 != NULL);
  if (fit && log.x3 && log.x5) {
    check_fitted(ctx, fit, base, base->landmarks);
    const size_t nq = avm_quadmesh_quad_count(fit);
    unsigned char* at3 = (unsigned char*)malloc(4 * nq);
    unsigned char* at5 = (unsigned char*)malloc(4 * nq);
    unsigned char* end = (unsigned char*)malloc(4 * nq);
    const size_t bad3 = fsc_corner_validity(fit, log.x3, FSC_FOLD_MARGIN + 1e-9, at3);
    fsc_corner_validity(fit, log.x5, FSC_FOLD_MARGIN - 1e-9, at5);
    fsc_corner_validity(fit, avm_quadmesh_points(fit), FSC_FOLD_MARGIN - 1e-9, end);
    size_t lost5 = 0, lost_end = 0;
    for (size_t k = 0; k < 4 * nq; ++k) lost5 += at3[k] && !at5[k], lost_end += at3[k] && !end[k];
    AVM_CHECK_MSG(lost5 == 0, "barrier: %zu corners valid when stage 3 opened are invalid when stage 5 closes", lost5);
    AVM_CHECK_MSG(lost_end == 0, "barrier: %zu corners valid when stage 3 opened are invalid in the fit", lost_end);
    const size_t bad3_loose = fsc_corner_validity(fit, log.x3, FSC_FOLD_MARGIN - 1e-9, end); /* end: scratch now */
    AVM_CHECK_MSG(log.opened[AVM_FIT_STAGE_BOUNDARY] >= (long long)bad3_loose &&
                      log.opened[AVM_FIT_STAGE_BOUNDARY] <= (long long)bad3,
                  "barrier: stage 3 opened with %lld invalid corners reported, %zu-%zu measured",
                  log.opened[AVM_FIT_STAGE_BOUNDARY], bad3_loose, bad3);
    for (int s = AVM_FIT_STAGE_BOUNDARY; s <= AVM_FIT_STAGE_PROJECTION; ++s)
      AVM_CHECK_MSG(log.lost[s] == 0, "barrier: stage %d reports %lld corners lost", s, log.lost[s]);
    free(at3), free(at5), free(end);
  }
  free(log.x3), free(log.x5);
  avm_quadmesh_destroy(fit);
}

/* Parameters are validated, the message names the field. */
static void test_parameters_validated(AvmContext* ctx, const AvmFitTargets* base) {
  AvmFitParams bad;
  AvmQuadMesh* none = NULL;
  avm_fit_params_default(&bad);
  bad.smoothness_weight = -1;
  AVM_CHECK_STATUS(avm_fit_run(ctx, g_template, base, &bad, NULL, NULL, &none), AVM_ERR_INVALID_ARGUMENT);
  AVM_CHECK_CONTAINS(avm_context_message(ctx), "smoothness_weight");
  avm_fit_params_default(&bad);
  bad.grading_weight = NAN;
  AVM_CHECK_STATUS(avm_fit_run(ctx, g_template, base, &bad, NULL, NULL, &none), AVM_ERR_INVALID_ARGUMENT);
  AVM_CHECK_CONTAINS(avm_context_message(ctx), "grading_weight");
  avm_fit_params_default(&bad);
  bad.adapt_leaflet_rows = 2;
  AVM_CHECK_STATUS(avm_fit_run(ctx, g_template, base, &bad, NULL, NULL, &none), AVM_ERR_INVALID_ARGUMENT);
  AVM_CHECK_CONTAINS(avm_context_message(ctx), "adapt_leaflet_rows");
  avm_fit_params_default(&bad);
  bad.corner_barrier = 2;
  AVM_CHECK_STATUS(avm_fit_run(ctx, g_template, base, &bad, NULL, NULL, &none), AVM_ERR_INVALID_ARGUMENT);
  AVM_CHECK_CONTAINS(avm_context_message(ctx), "corner_barrier");
  AVM_CHECK(none == NULL);
}

int main(void) {
  AvmContext* ctx = avm_context_create();
  AVM_CHECK_STATUS(avm_template_generate(ctx, NULL, NULL, &g_template), AVM_OK);
  AvmFitTargets* base = make_targets(ctx, 0, 0, 1);
  AVM_CHECK(base != NULL);
  AvmQuadMesh* fit_base = NULL;
  test_known_target(ctx, base, &fit_base);
  test_one_thread_same(ctx, base, fit_base);
  test_curve_direction_and_sampling(ctx, fit_base);
  test_missing_landmarks(ctx, base, fit_base);
  test_contradictory_input(ctx, base);
  test_cancellation(ctx, base);
  test_noisy_case_valid(ctx);
  test_grading_term(ctx);
  test_corner_barrier(ctx, base);
  test_parameters_validated(ctx, base);
  avm_quadmesh_destroy(fit_base);
  avm_fit_targets_destroy(base);
  avm_quadmesh_destroy(g_template);
  avm_context_destroy(ctx);
  return AVM_TEST_EXIT_CODE();
}
