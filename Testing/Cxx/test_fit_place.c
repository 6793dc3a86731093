/* Stage 2 by placement (place_template, fit/avm_fit_place.c) on 24 seeded valves of two families
 * (fit_stress_cases.h: family 1 pushed beyond `avm synth`'s ranges, hinges 0.5-10 mm above the
 * inflow rim; family 2 from `avm synth --family 2`, rim 0-10 mm below the hinges, Delaunay or
 * marching-cubes surfaces), each fit stopped after stage 2. Asserted per case: the fit runs to
 * stage 2; the report's invalid-corner counts equal an independent count of the fold definition
 * on the stage-2 mesh (fsc_corner_validity); the placement never leaves more invalid corners in a
 * component than the old stage 2 (its fallback contract); a component not placed says why. Over
 * all cases: the wall is placed in at least 10 of 24 (12 when this was written) and its invalid corners after stage 2 are at
 * most half the old stage 2's. It fails when the placement misreports, makes a component worse
 * than the old stage 2, or stops working on the wall. Every corner valid after stage 2 is not yet
 * asserted (the placement does not reach it on these cases: results/fit_stress.md). About 30 s on
 * this machine (24 fits to stage 2 of 12k-triangle targets, cases made in memory). */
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

static void check_case(AvmContext* ctx, const AvmQuadMesh* templ, int family, int index, size_t totals[3]) {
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

int main(void) {
  AvmContext* ctx = avm_context_create();
  AvmQuadMesh* templ = NULL;
  AVM_CHECK(avm_template_generate(ctx, NULL, NULL, &templ) == AVM_OK);
  size_t totals[3] = {0, 0, 0}; /* wall placed; its invalid corners placed, old */
  for (int family = 1; family <= 2; ++family)
    for (int i = 0; i < kCasesPerFamily; ++i) check_case(ctx, templ, family, i, totals);
  printf("wall placed in %zu of %d cases; there %zu invalid corners after stage 2, %zu with the old stage 2\n", totals[0],
         2 * kCasesPerFamily, totals[1], totals[2]);
  AVM_CHECK_MSG(totals[0] >= 10, "the wall placed in %zu of %d cases only", totals[0], 2 * kCasesPerFamily);
  AVM_CHECK_MSG(2 * totals[1] <= totals[2], "placed walls: %zu invalid corners after stage 2, old stage 2 %zu", totals[1],
                totals[2]);
  avm_quadmesh_destroy(templ);
  avm_context_destroy(ctx);
  return AVM_TEST_EXIT_CODE();
}
