/* Stage 2 by placement (place_template, fit/avm_fit_place.c) on 24 seeded valves of two families
 * (fit_stress_cases.h: family 1 pushed beyond `avm synth`'s ranges, hinges 0.5-10 mm above the
 * inflow rim; family 2 from `avm synth --family 2`, rim 0-10 mm below the hinges, Delaunay or
 * marching-cubes surfaces), each fit stopped after stage 2. Asserted per case: the fit runs to
 * stage 2; the report's invalid-corner counts equal an independent count of the fold definition
 * on the stage-2 mesh (fsc_corner_validity); the placement never leaves more invalid corners in a
 * component than the old stage 2 (its fallback contract); a component not placed says why. Over
 * all cases: the wall is placed in at least 10 of 24 (12 when this was written) and its invalid corners after stage 2 are at
 * most half the old stage 2's; the leaflets (their square chart) are placed in at least 48 of 72 (59 when this was
 * written); a wall column of no height is reported with where it is, or none is. It fails when the placement misreports, makes a component worse
 * than the old stage 2, or stops working on the wall. Every corner valid after stage 2 is not yet
 * asserted (the placement does not reach it on these cases: results/fit_stress.md). About 30 s on
 * this machine (24 fits to stage 2 of 12k-triangle targets, cases made in memory). Then a leaflet
 * with a non-manifold edge must be refused with that reason, and a wall with a hole closed by a fan. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "avm_test.h"
#include "fit_stress_cases.h"

enum { kCasesPerFamily = 12, kTriangles = 12000 };

static int stop_after_stage2(void* user, const AvmFitProgress* p) {
  (void)user;
  return p->stage > AVM_FIT_STAGE_SMOOTHING;
}

/* Fit to stage 2 with the placement on; *out the stage-2 mesh. */
static AvmStatus fit_stage2(AvmContext* ctx, const AvmQuadMesh* templ, const AvmFitTargets* t, AvmFitPlaceReport* rep,
                            AvmQuadMesh** out) {
  AvmFitParams p;
  avm_fit_params_default(&p);
  p.place_template = 1;
  AvmStatus st = avm_fit_run_report(ctx, templ, t, &p, stop_after_stage2, NULL, out, rep);
  return st == AVM_ERR_CANCELLED && *out ? AVM_OK : st;
}

static void check_case(AvmContext* ctx, const AvmQuadMesh* templ, int family, int index, size_t totals[6]) {
  FscInfo info;
  AvmFitTargets* t = fsc_make(ctx, family, index, kTriangles, 0.1, NULL, &info);
  AVM_CHECK_MSG(t != NULL, "family %d case %d: %s", family, index, avm_context_message(ctx));
  if (!t) return;
  AvmFitPlaceReport rep;
  AvmQuadMesh* m = NULL;
  AvmStatus st = fit_stage2(ctx, templ, t, &rep, &m);
  AVM_CHECK_MSG(st == AVM_OK, "family %d case %d: %s", family, index, avm_context_message(ctx));
  if (st != AVM_OK) {
    avm_fit_targets_destroy(t);
    return;
  }
  const size_t nq = avm_quadmesh_quad_count(m);
  unsigned char* valid = (unsigned char*)malloc(4 * nq);
  const size_t invalid = fsc_corner_validity(m, avm_quadmesh_points(m), FSC_FOLD_MARGIN, valid);
  size_t reported = 0, old = 0;
  for (int c = 0; c < AVM_COMPONENT_COUNT; ++c) {
    AVM_CHECK_MSG(rep.placed[c] || rep.reason[c][0], "family %d case %d: component %d not placed, no reason given", family,
                  index, c);
    AVM_CHECK_MSG(rep.invalid_corners[c] <= rep.invalid_corners_old[c],
                  "family %d case %d: component %d has %zu invalid corners after the placement, %zu after the old stage 2",
                  family, index, c, rep.invalid_corners[c], rep.invalid_corners_old[c]);
    reported += rep.invalid_corners[c], old += rep.invalid_corners_old[c];
  }
  AVM_CHECK_MSG(reported == invalid, "family %d case %d: report %zu invalid corners, counted %zu", family, index,
                reported, invalid);
  AVM_CHECK_MSG((rep.flat_columns == 0) == (rep.flat_where[0] == '\0'),
                "family %d case %d: %d wall columns of no height reported, where: '%s'", family, index, rep.flat_columns,
                rep.flat_where);
  for (int c = AVM_COMPONENT_LEAFLET0; c < AVM_COMPONENT_COUNT; ++c)
    if (rep.placed[c]) ++totals[3], totals[4] += rep.invalid_corners[c], totals[5] += rep.invalid_corners_old[c];
  totals[0] += (size_t)rep.placed[AVM_COMPONENT_WALL];
  if (rep.placed[AVM_COMPONENT_WALL])
    totals[1] += rep.invalid_corners[AVM_COMPONENT_WALL], totals[2] += rep.invalid_corners_old[AVM_COMPONENT_WALL];
  printf("family %d case %2d hinge-rim %4.1f mm: invalid corners after stage 2 %zu (old stage 2 %zu; wall %zu / %zu), "
         "placed %d%d%d%d, fallback nodes %zu, %.2f s\n",
         family, index, info.hinge_to_rim_mm, invalid, old, rep.invalid_corners[0], rep.invalid_corners_old[0],
         rep.placed[0], rep.placed[1], rep.placed[2], rep.placed[3],
         rep.fallback_nodes[0] + rep.fallback_nodes[1] + rep.fallback_nodes[2] + rep.fallback_nodes[3], rep.seconds);
  for (int c = 0; c < AVM_COMPONENT_COUNT; ++c)
    if (!rep.placed[c]) printf("  component %d: %s\n", c, rep.reason[c]);
  free(valid);
  avm_quadmesh_destroy(m);
  avm_fit_targets_destroy(t);
}

/* Target surface c of t replaced by its triangles but those round vertex drop_round (-1: none) and,
 * with extra_vertex, one more triangle on an inner edge and a new vertex (that edge then has three). */
static void edit_surface(AvmContext* ctx, AvmFitTargets* t, int c, int32_t drop_round, int extra_vertex) {
  const AvmSurface* s = t->surfaces[c];
  const size_t n = avm_surface_point_count(s), nt = avm_surface_triangle_count(s);
  double* xyz = (double*)malloc(3 * (n + 1) * sizeof(double));
  int32_t* tri = (int32_t*)malloc(3 * (nt + 1) * sizeof(int32_t));
  memcpy(xyz, avm_surface_points(s), 3 * n * sizeof(double));
  const int32_t* old = avm_surface_triangles(s);
  size_t m = 0;
  for (size_t k = 0; k < nt; ++k)
    if (old[3 * k] != drop_round && old[3 * k + 1] != drop_round && old[3 * k + 2] != drop_round)
      memcpy(tri + 3 * m++, old + 3 * k, 3 * sizeof(int32_t));
  if (extra_vertex) { /* an edge of two triangles (an inner one) gets a third */
    int32_t a = -1, b = -1;
    for (size_t k = 0; a < 0 && k < nt; ++k)
      for (int e = 0; a < 0 && e < 3; ++e) {
        const int32_t p = old[3 * k + e], q = old[3 * k + (e + 1) % 3];
        for (size_t l = k + 1; a < 0 && l < nt; ++l) {
          const int32_t* v = old + 3 * l;
          if ((v[0] == p || v[1] == p || v[2] == p) && (v[0] == q || v[1] == q || v[2] == q)) a = p, b = q;
        }
      }
    AVM_CHECK(a >= 0);
    for (int d = 0; d < 3; ++d) xyz[3 * n + d] = xyz[3 * a + d] + 0.3;
    tri[3 * m] = a, tri[3 * m + 1] = b, tri[3 * m + 2] = (int32_t)n, ++m;
  }
  AvmSurface* edited = avm_surface_create(ctx, n + (extra_vertex ? 1 : 0), xyz, m, tri);
  AVM_CHECK(edited != NULL);
  if (edited) avm_surface_destroy(t->surfaces[c]), t->surfaces[c] = edited;
  free(xyz), free(tri);
}

/* A leaflet with a non-manifold edge is refused with that reason and keeps the old stage 2; a wall
 * with a hole (the triangles round the target vertex nearest the hinge H0 removed) has it closed by
 * a fan. Both fits run on. */
static void check_refusals(AvmContext* ctx, const AvmQuadMesh* templ) {
  AvmFitTargets* t = fsc_make(ctx, 1, 1, kTriangles, 0.1, NULL, NULL);
  AVM_CHECK(t != NULL);
  if (!t) return;
  edit_surface(ctx, t, AVM_COMPONENT_LEAFLET1, -1, 1);
  double h0[3];
  AVM_CHECK(avm_landmarks_find(t->landmarks, "H0", h0));
  const AvmSurface* wall = t->surfaces[AVM_COMPONENT_WALL];
  int32_t nearest = 0;
  double best = 1e300;
  for (size_t i = 0; i < avm_surface_point_count(wall); ++i) {
    const double* p = avm_surface_points(wall) + 3 * i;
    const double d = (p[0] - h0[0]) * (p[0] - h0[0]) + (p[1] - h0[1]) * (p[1] - h0[1]) + (p[2] - h0[2]) * (p[2] - h0[2]);
    if (d < best) best = d, nearest = (int32_t)i;
  }
  edit_surface(ctx, t, AVM_COMPONENT_WALL, nearest, 0);
  AvmFitPlaceReport rep;
  AvmQuadMesh* m = NULL;
  AVM_CHECK_MSG(fit_stage2(ctx, templ, t, &rep, &m) == AVM_OK, "edited targets: %s", avm_context_message(ctx));
  AVM_CHECK_MSG(!rep.placed[AVM_COMPONENT_LEAFLET1] && strstr(rep.reason[AVM_COMPONENT_LEAFLET1], "non-manifold"),
                "non-manifold leaflet: placed %d, reason '%s'", rep.placed[AVM_COMPONENT_LEAFLET1],
                rep.reason[AVM_COMPONENT_LEAFLET1]);
  AVM_CHECK_MSG(rep.holes_filled[AVM_COMPONENT_WALL] == 1, "wall with a hole: %d holes filled (%s)",
                rep.holes_filled[AVM_COMPONENT_WALL], rep.reason[AVM_COMPONENT_WALL]);
  AVM_CHECK(rep.placed[AVM_COMPONENT_WALL] || rep.reason[AVM_COMPONENT_WALL][0]);
  printf("edited targets: leaflet1 '%s'; wall %s, %d hole filled\n", rep.reason[AVM_COMPONENT_LEAFLET1],
         rep.placed[AVM_COMPONENT_WALL] ? "placed" : rep.reason[AVM_COMPONENT_WALL], rep.holes_filled[AVM_COMPONENT_WALL]);
  avm_quadmesh_destroy(m);
  avm_fit_targets_destroy(t);
}

int main(void) {
  AvmContext* ctx = avm_context_create();
  AvmQuadMesh* templ = NULL;
  AVM_CHECK(avm_template_generate(ctx, NULL, NULL, &templ) == AVM_OK);
  size_t totals[6] = {0, 0, 0, 0, 0, 0}; /* wall placed; its invalid corners placed, old; the same for leaflets */
  for (int family = 1; family <= 2; ++family)
    for (int i = 0; i < kCasesPerFamily; ++i) check_case(ctx, templ, family, i, totals);
  printf("wall placed in %zu of %d cases; there %zu invalid corners after stage 2, %zu with the old stage 2\n", totals[0],
         2 * kCasesPerFamily, totals[1], totals[2]);
  AVM_CHECK_MSG(totals[0] >= 10, "the wall placed in %zu of %d cases only", totals[0], 2 * kCasesPerFamily);
  AVM_CHECK_MSG(2 * totals[1] <= totals[2], "placed walls: %zu invalid corners after stage 2, old stage 2 %zu", totals[1],
                totals[2]);
  printf("leaflets placed: %zu of %d; there %zu invalid corners after stage 2, %zu with the old stage 2\n", totals[3],
         6 * kCasesPerFamily, totals[4], totals[5]);
  AVM_CHECK_MSG(totals[3] >= 48, "leaflets placed in %zu of %d only", totals[3], 6 * kCasesPerFamily);
  check_refusals(ctx, templ);
  avm_quadmesh_destroy(templ);
  avm_context_destroy(ctx);
  return AVM_TEST_EXIT_CODE();
}
