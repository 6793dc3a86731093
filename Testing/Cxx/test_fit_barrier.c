/* The corner barrier of stages 3-5 (avm_fit.h, corner_barrier) on 24 seeded stress cases of both
 * families (fit_stress_cases.h, 12 each, about 8k target triangles, 0.1 mm noise). Asserted per case:
 * the fit succeeds; no corner valid (fold definition, measured here by fsc_corner_validity) when
 * stage 3 opens is invalid when stage 5 closes, nor in the fitted mesh (stage 6 keeps them too);
 * each of stages 3-5 reports no corner lost, and stage 3's opening count of invalid corners agrees
 * with the measurement; stage 5's count of nodes it left off their surface equals the nodes measured
 * off it (BVH distance) on the positions of its closing report; boundary nodes stay on their curves.
 * About 100 s of CPU on this machine (24 fits; more than the usual 60 s because it needs 24 cases
 * of two families). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "avm_test.h"
#include "fit_stress_cases.h"

enum { kCasesPerFamily = 12, kTriangles = 8000 };

typedef struct Log {
  double* x3; /* positions when stage 3 opened */
  double* x5; /* when stage 5 closed */
  size_t n;
  long long opened3, lost[AVM_FIT_STAGE_COUNT + 1], unreached;
} Log;

static int keep(void* user, const AvmFitProgress* p) {
  Log* log = (Log*)user;
  if (p->invalid_corners < 0 || p->stage < 1 || p->stage > AVM_FIT_STAGE_COUNT) return 0;
  double** into = NULL;
  if (p->corners_lost < 0) {
    if (p->stage == AVM_FIT_STAGE_BOUNDARY) log->opened3 = p->invalid_corners, into = &log->x3;
  } else {
    log->lost[p->stage] = p->corners_lost;
    if (p->stage == AVM_FIT_STAGE_PROJECTION) log->unreached = p->unreached_nodes, into = &log->x5;
  }
  if (into && !*into) *into = (double*)malloc(3 * p->node_count * sizeof(double));
  if (into && *into) memcpy(*into, p->points, 3 * p->node_count * sizeof(double));
  log->n = p->node_count;
  return 0;
}

/* Nodes of fit (at positions x) in no curve's node set and farther than 1e-9 mm from their surface. */
static size_t nodes_off_surface(AvmContext* ctx, const AvmQuadMesh* fit, const AvmFitTargets* t, const double* x) {
  const size_t n = avm_quadmesh_point_count(fit), nq = avm_quadmesh_quad_count(fit);
  const int32_t* q = avm_quadmesh_quads(fit);
  const int32_t* comp = avm_quadmesh_components(fit);
  int32_t* node_comp = (int32_t*)calloc(n, sizeof(int32_t));
  unsigned char* on_curve = (unsigned char*)calloc(n, 1);
  for (size_t e = 0; e < nq; ++e)
    for (int j = 0; j < 4; ++j) node_comp[q[4 * e + j]] = comp[e];
  for (size_t k = 0; k < avm_quadmesh_node_set_count(fit); ++k) {
    size_t count;
    const int32_t* ids;
    const char* name = avm_quadmesh_node_set(fit, k, &count, &ids);
    if (!avm_template_target_curve(name)) continue;
    for (size_t i = 0; i < count; ++i) on_curve[ids[i]] = 1;
  }
  size_t off = 0;
  for (int c = 0; c < AVM_COMPONENT_COUNT; ++c) {
    const AvmSurface* s = t->surfaces[c];
    AvmBvh* bvh = avm_bvh_build(ctx, s->points, s->n_points, s->triangles, s->n_triangles);
    for (size_t i = 0; bvh && i < n; ++i)
      if (node_comp[i] == c && !on_curve[i]) off += avm_bvh_closest(bvh, x + 3 * i, NULL, NULL) > 1e-9;
    avm_bvh_destroy(bvh);
  }
  free(node_comp), free(on_curve);
  return off;
}

int main(void) {
  AvmContext* ctx = avm_context_create();
  AvmQuadMesh* templ = NULL;
  AVM_CHECK_STATUS(avm_template_generate(ctx, NULL, NULL, &templ), AVM_OK);
  AvmFitParams params;
  avm_fit_params_default(&params);
  params.corner_barrier = 1;
  for (int family = 1; family <= 2; ++family)
    for (int i = 0; i < kCasesPerFamily; ++i) {
      const int index = 200 + i;
      FscInfo info;
      AvmFitTargets* t = fsc_make(ctx, family, index, kTriangles, 0.1, NULL, &info);
      AVM_CHECK_MSG(t != NULL, "family %d case %d not made: %s", family, index, avm_context_message(ctx));
      if (!t) continue;
      Log log;
      memset(&log, 0, sizeof log);
      log.opened3 = log.unreached = -1;
      for (int s = 0; s <= AVM_FIT_STAGE_COUNT; ++s) log.lost[s] = -1;
      AvmQuadMesh* fit = NULL;
      AVM_CHECK_STATUS(avm_fit_run(ctx, templ, t, &params, keep, &log, &fit), AVM_OK);
      AVM_CHECK_MSG(fit && log.x3 && log.x5, "family %d case %d: no fit or no stage 3/5 report", family, index);
      if (fit && log.x3 && log.x5) {
        const size_t nq = avm_quadmesh_quad_count(fit);
        unsigned char* at3 = (unsigned char*)malloc(4 * nq);
        unsigned char* at5 = (unsigned char*)malloc(4 * nq);
        unsigned char* end = (unsigned char*)malloc(4 * nq);
        const size_t strict3 = fsc_corner_validity(fit, log.x3, FSC_FOLD_MARGIN - 1e-9, at3);
        const size_t bad3 = fsc_corner_validity(fit, log.x3, FSC_FOLD_MARGIN + 1e-9, at3);
        fsc_corner_validity(fit, log.x5, FSC_FOLD_MARGIN - 1e-9, at5);
        const size_t bad_end = fsc_corner_validity(fit, avm_quadmesh_points(fit), FSC_FOLD_MARGIN - 1e-9, end);
        size_t lost5 = 0, lost_end = 0;
        for (size_t k = 0; k < 4 * nq; ++k) lost5 += at3[k] && !at5[k], lost_end += at3[k] && !end[k];
        AVM_CHECK_MSG(lost5 == 0, "family %d case %d: %zu corners valid when stage 3 opened invalid when stage 5 closed",
                      family, index, lost5);
        AVM_CHECK_MSG(lost_end == 0, "family %d case %d: %zu corners valid when stage 3 opened invalid in the fit", family,
                      index, lost_end);
        AVM_CHECK_MSG(log.opened3 >= (long long)strict3 && log.opened3 <= (long long)bad3,
                      "family %d case %d: stage 3 opened with %lld invalid corners reported, %zu-%zu measured", family,
                      index, log.opened3, strict3, bad3);
        for (int s = AVM_FIT_STAGE_BOUNDARY; s <= AVM_FIT_STAGE_PROJECTION; ++s)
          AVM_CHECK_MSG(log.lost[s] == 0, "family %d case %d: stage %d reports %lld corners lost", family, index, s,
                        log.lost[s]);
        const size_t off5 = nodes_off_surface(ctx, fit, t, log.x5);
        AVM_CHECK_MSG(log.unreached == (long long)off5, "family %d case %d: stage 5 reports %lld nodes off their surface, "
                      "measured %zu", family, index, log.unreached, off5);
        FscBars b = fsc_measure(ctx, fit, t, 0);
        AVM_CHECK_MSG(b.curve_max <= AVM_FIT_CURVE_TOLERANCE, "family %d case %d: a boundary node %.4f mm off its curve",
                      family, index, b.curve_max);
        printf("family %d case %d (hinge-to-rim %4.1f mm): invalid corners %zu when stage 3 opened, %zu at the end; "
               "stage 5 left %zu nodes off their surface; inverted %zu, folded %zu, surface %.3f mm\n",
               family, index, info.hinge_to_rim_mm, bad3, bad_end, off5, b.inverted, b.folded, b.surface_max);
        free(at3), free(at5), free(end);
      }
      free(log.x3), free(log.x5);
      avm_quadmesh_destroy(fit);
      avm_fit_targets_destroy(t);
    }
  avm_quadmesh_destroy(templ);
  avm_context_destroy(ctx);
  return AVM_TEST_EXIT_CODE();
}
