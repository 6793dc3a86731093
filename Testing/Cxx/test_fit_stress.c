/* The fit on valves of two independent families (fit_stress_cases.h: family 1 pushed beyond
 * `avm synth`'s ranges, family 2 from `avm synth --family 2`), 12 seeded cases each, and its
 * quality report (avm_fit_quality) against an independent measurement (Verdict through
 * avm_quad_quality, node directions computed here): every case's report must give the same
 * counts as the measurement, say "meets" exactly when every bar holds, and list failing quads
 * that really fail, and its placement part (avm_fit_quality_targets: interior nodes to their
 * surface, boundary nodes to the nearer of their curves) must equal the measurement. Asserted per
 * case: the fit succeeds; the quality stage's guarantee (every corner valid when stage 6 starts is
 * valid at the end, so invalid corners never grow) and its opening and closing reports against that
 * measurement; what the valve allows the template (avm_fit_reach: the boundary nodes' distance from
 * their surfaces as measured here, and an account of every failing aspect and surface bar that says
 * whether the valve puts it out of reach, checked against the numbers it rests on);
 * and every bar that held on all 24 cases when last measured (results/fit_stress.md): boundary
 * nodes within AVM_FIT_CURVE_TOLERANCE of their curves, interior nodes within
 * AVM_FIT_SURFACE_TOLERANCE of their surfaces. The other FE-surface bars (no inverted quad: 18 of
 * 24; no fold: 0; angle share: 6; median aspect: 5, on the defaults of this commit) do not hold on every
 * case yet (issue 17): which hold is printed per case, with the counts at the end; results/fit_stress.md has
 * the counts per bar over the benchmark. About 90 s of CPU on this machine (24 fits of 12k-triangle
 * targets; more than the usual 60 s because it needs 24 cases of two families). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "avm_test.h"
#include "fit_stress_cases.h"

enum { kCasesPerFamily = 12, kTriangles = 12000 };

/* Degenerate quads, where Verdict's and the fit's definitions part by construction: two coincident
 * corners (an edge shorter than 1e-9 mm; Verdict scores a collapsed quad as a triangle, the fit counts
 * it as inverted), or a straight corner (its two edges collinear, sine below 1e-9: the angle is 0 or 180
 * degrees by acos, and Verdict's reflex-angle rule, which decides by the corner normals' signs, has no
 * sign to go by; its scaled Jacobian there is 0 to rounding, so it may or may not count as inverted). */
static size_t collapsed_quads(const AvmQuadMesh* m) {
  const double* x = avm_quadmesh_points(m);
  const int32_t* q = avm_quadmesh_quads(m);
  size_t count = 0;
  for (size_t k = 0; k < avm_quadmesh_quad_count(m); ++k) {
    int collapsed = 0;
    for (int j = 0; j < 4; ++j) {
      const double *a = x + 3 * q[4 * k + j], *b = x + 3 * q[4 * k + (j + 1) % 4];
      collapsed |= (a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) + (a[2] - b[2]) * (a[2] - b[2]) < 1e-18;
      const double* c = x + 3 * q[4 * k + (j + 3) % 4];
      double e1[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, e2[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
      double cr[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]};
      double l1 = sqrt(e1[0] * e1[0] + e1[1] * e1[1] + e1[2] * e1[2]), l2 = sqrt(e2[0] * e2[0] + e2[1] * e2[1] + e2[2] * e2[2]);
      collapsed |= sqrt(cr[0] * cr[0] + cr[1] * cr[1] + cr[2] * cr[2]) <= 1e-9 * l1 * l2;
    }
    count += (size_t)collapsed;
  }
  return count;
}

static void check_report(const AvmFitQuality* q, const FscBars* b, const AvmQuadMesh* m, int family, int index) {
  const size_t collapsed = collapsed_quads(m);
  AVM_CHECK_MSG(q->inverted >= b->inverted && q->inverted <= b->inverted + collapsed,
                "family %d case %d: report %zu inverted, Verdict %zu (%zu collapsed quads)", family, index,
                q->inverted, b->inverted, collapsed);
  AVM_CHECK_MSG(q->folded == b->folded, "family %d case %d: report %zu folded, measured %zu", family, index, q->folded,
                b->folded);
  /* a non-convex (hence inverted) quad: Verdict's largest angle is 360 minus the reflex one */
  AVM_CHECK_MSG(fabs(q->angle_share - b->angle_share) <= ((double)(b->inverted + collapsed) + 1e-6) / (double)q->quads,
                "family %d case %d: angle share %.6f vs Verdict %.6f", family, index, q->angle_share, b->angle_share);
  for (int c = 0; c < AVM_COMPONENT_COUNT; ++c)
    AVM_CHECK_MSG(fabs(q->aspect_median[c] - b->aspect_median[c]) < 1e-9, "family %d case %d: aspect %d %.6f vs %.6f",
                  family, index, c, q->aspect_median[c], b->aspect_median[c]);
  const int bars = q->inverted == 0 && b->folded == 0 && q->angle_share >= FSC_ANGLE_SHARE &&
                   b->aspect_worst <= FSC_ASPECT_MEDIAN;
  AVM_CHECK_MSG(q->meets == bars, "family %d case %d: report says meets=%d, the bars say %d", family, index, q->meets,
                bars);
  if (!q->meets && (q->inverted || q->folded || q->angle_share < 1.0))
    AVM_CHECK_MSG(q->issue_count > 0, "family %d case %d: failing quads not listed", family, index);
  const double* x = avm_quadmesh_points(m);
  for (size_t k = 0; k < q->issue_count; ++k) { /* every listed quad fails its reason */
    const AvmFitIssue* is = q->issues + k;
    AVM_CHECK(is->quad >= 0 && (size_t)is->quad < avm_quadmesh_quad_count(m));
    AVM_CHECK(is->node >= 0 && (size_t)is->node < avm_quadmesh_point_count(m));
    AVM_CHECK(is->position[0] == x[3 * is->node] && is->position[2] == x[3 * is->node + 2]);
    if (is->reason == AVM_FIT_ISSUE_INVERTED) AVM_CHECK(is->value <= 0);
    if (is->reason == AVM_FIT_ISSUE_FOLDED) AVM_CHECK(is->value < AVM_FIT_FOLD_MARGIN);
    if (is->reason == AVM_FIT_ISSUE_ANGLE) AVM_CHECK(is->value < AVM_FIT_ANGLE_MIN || is->value > AVM_FIT_ANGLE_MAX);
  }
  char text[2048];
  AVM_CHECK(avm_fit_quality_describe(q, text, sizeof text) > 0);
  if (!q->meets) AVM_CHECK_CONTAINS(text, "not a valid FE surface");
}

/* What the valve allows the template (avm_fit_reach) against the measurement: the boundary nodes'
 * distance from their surfaces as fsc_measure finds it, a layout median of at least 1 (a square's), and
 * an account that names every failing aspect bar as reachable or not by that layout and every component
 * with interior nodes off its surface. */
static void check_reach(AvmContext* ctx, const AvmQuadMesh* fit, const AvmFitTargets* t, const AvmFitQuality* q,
                        const FscBars* b, int family, int index) {
  AvmFitReach r;
  AVM_CHECK_STATUS(avm_fit_reach(ctx, fit, t, &r), AVM_OK);
  double bmax = 0;
  for (int c = 0; c < AVM_COMPONENT_COUNT; ++c) {
    /* Verdict's aspect ratio is 1 for a square and larger for any other quad: both medians are >= 1 */
    AVM_CHECK_MSG(r.aspect_layout[c] >= 1.0 && isfinite(r.aspect_layout[c]) && r.aspect_proportions[c] >= 1.0 &&
                      isfinite(r.aspect_proportions[c]) && r.row_height[c] > 0 && r.column_width[c] > 0,
                  "family %d case %d: component %d layout aspect %.4f, as rectangles %.4f, rows %.4f columns %.4f mm",
                  family, index, c, r.aspect_layout[c], r.aspect_proportions[c], r.row_height[c], r.column_width[c]);
    if (r.boundary_surface_max[c] > bmax) bmax = r.boundary_surface_max[c];
  }
  AVM_CHECK_MSG(fabs(bmax - b->boundary_surface) < 1e-9, "family %d case %d: boundary nodes %.6f mm from their surfaces, "
                "measured %.6f", family, index, bmax, b->boundary_surface);
  char why[2048];
  const int len = avm_fit_reach_describe(q, &r, why, sizeof why);
  AVM_CHECK(q->meets ? len == 0 : len >= 0);
  static const char* const names[AVM_COMPONENT_COUNT] = {"wall median", "leaflet0 median", "leaflet1 median",
                                                         "leaflet2 median"};
  for (int c = 0; c < AVM_COMPONENT_COUNT; ++c)
    if (q->aspect_median[c] > AVM_FIT_ASPECT_MEDIAN) {
      AVM_CHECK_CONTAINS(why, names[c]);
      if (r.aspect_proportions[c] > AVM_FIT_ASPECT_MEDIAN) AVM_CHECK_CONTAINS(why, "not reachable");
    }
  if (q->off_surface) AVM_CHECK_CONTAINS(why, "interior nodes off the surface");
  if (len > 0) printf("family %d case %3d: why:%s\n", family, index, why);
}

/* The last positions stage 5 reported (after its repairs): what the quality stage starts from; and
 * the counts of stage 6's opening and closing reports. */
typedef struct Stage5 {
  double* x;
  size_t n;
  long long q_open_invalid, q_close_invalid, q_lost, q_unreached; /* -1 until reported */
} Stage5;

static int keep_stage5(void* user, const AvmFitProgress* p) {
  Stage5* s = (Stage5*)user;
  if (p->stage == AVM_FIT_STAGE_QUALITY && p->invalid_corners >= 0) {
    if (p->corners_lost < 0)
      s->q_open_invalid = p->invalid_corners;
    else
      s->q_close_invalid = p->invalid_corners, s->q_lost = p->corners_lost, s->q_unreached = p->unreached_nodes;
  }
  if (p->stage != AVM_FIT_STAGE_PROJECTION) return 0;
  if (!s->x) s->x = (double*)malloc(3 * p->node_count * sizeof(double)), s->n = p->node_count;
  if (s->x && s->n == p->node_count) memcpy(s->x, p->points, 3 * p->node_count * sizeof(double));
  return 0;
}

/* The quality stage's guarantee: every corner that was valid when it started is valid at the end
 * (its sweeps and the patches it untangles keep them), so the count of invalid corners never grows
 * (margins 1e-9 apart absorb rounding). */
static void check_guarantee(const AvmQuadMesh* fit, const Stage5* s5, int family, int index) {
  AVM_CHECK_MSG(s5->x != NULL, "family %d case %d: no stage-5 progress", family, index);
  if (!s5->x) return;
  const size_t nq = avm_quadmesh_quad_count(fit);
  unsigned char* before = (unsigned char*)malloc(4 * nq);
  unsigned char* after = (unsigned char*)malloc(4 * nq);
  const size_t bad_before = fsc_corner_validity(fit, s5->x, FSC_FOLD_MARGIN + 1e-9, before);
  const size_t bad_after = fsc_corner_validity(fit, avm_quadmesh_points(fit), FSC_FOLD_MARGIN - 1e-9, after);
  size_t lost = 0;
  for (size_t k = 0; k < 4 * nq; ++k) lost += before[k] && !after[k];
  AVM_CHECK_MSG(lost == 0, "family %d case %d: the quality stage made %zu valid corners invalid", family, index, lost);
  AVM_CHECK_MSG(bad_after <= bad_before, "family %d case %d: invalid corners %zu -> %zu", family, index, bad_before,
                bad_after);
  /* its reports say the same: none lost, and the invalid corners as measured (margins 1e-9 apart) */
  const size_t open_lo = fsc_corner_validity(fit, s5->x, FSC_FOLD_MARGIN - 1e-9, before);
  const size_t close_hi = fsc_corner_validity(fit, avm_quadmesh_points(fit), FSC_FOLD_MARGIN + 1e-9, after);
  AVM_CHECK_MSG(s5->q_lost == 0, "family %d case %d: stage 6 reports %lld corners lost", family, index, s5->q_lost);
  AVM_CHECK_MSG(s5->q_open_invalid >= (long long)open_lo && s5->q_open_invalid <= (long long)bad_before,
                "family %d case %d: stage 6 opens with %lld invalid corners, measured %zu-%zu", family, index,
                s5->q_open_invalid, open_lo, bad_before);
  AVM_CHECK_MSG(s5->q_close_invalid >= (long long)bad_after && s5->q_close_invalid <= (long long)close_hi,
                "family %d case %d: stage 6 closes with %lld invalid corners, measured %zu-%zu", family, index,
                s5->q_close_invalid, bad_after, close_hi);
  AVM_CHECK_MSG(s5->q_unreached >= 0, "family %d case %d: stage 6 reported no closing counts", family, index);
  printf("family %d case %3d: invalid corners %zu before the quality stage, %zu after\n", family, index, bad_before,
         bad_after);
  free(before), free(after);
}

int main(void) {
  AvmContext* ctx = avm_context_create();
  AvmQuadMesh* templ = NULL;
  AVM_CHECK_STATUS(avm_template_generate(ctx, NULL, NULL, &templ), AVM_OK);
  int pass[4] = {0, 0, 0, 0}, total = 0;
  for (int family = 1; family <= 2; ++family)
    for (int i = 0; i < kCasesPerFamily; ++i) {
      FscInfo info;
      AvmFitTargets* t = fsc_make(ctx, family, 100 + i, kTriangles, 0.1, NULL, &info);
      AVM_CHECK_MSG(t != NULL, "family %d case %d not made: %s", family, i, avm_context_message(ctx));
      if (!t) continue;
      AvmQuadMesh* fit = NULL;
      Stage5 s5 = {NULL, 0, -1, -1, -1, -1};
      AVM_CHECK_STATUS(avm_fit_run(ctx, templ, t, NULL, keep_stage5, &s5, &fit), AVM_OK);
      if (fit) {
        check_guarantee(fit, &s5, family, 100 + i);
        FscBars b = fsc_measure(ctx, fit, t, 0);
        AvmFitQuality q;
        AVM_CHECK_STATUS(avm_fit_quality(ctx, fit, &q), AVM_OK);
        check_report(&q, &b, fit, family, i);
        AvmFitQuality qt; /* the placement part of the report against the measurement */
        AVM_CHECK_STATUS(avm_fit_quality_targets(ctx, fit, t, &qt), AVM_OK);
        AVM_CHECK_MSG(fabs(qt.surface_max - b.surface_max) < 1e-9 && fabs(qt.curve_max - b.curve_max) < 1e-9,
                      "family %d case %d: report surface %.6f curve %.6f mm, measured %.6f %.6f", family, 100 + i,
                      qt.surface_max, qt.curve_max, b.surface_max, b.curve_max);
        AVM_CHECK(qt.meets == (q.meets && b.surface_max <= AVM_FIT_SURFACE_TOLERANCE &&
                               b.curve_max <= AVM_FIT_CURVE_TOLERANCE));
        check_reach(ctx, fit, t, &qt, &b, family, 100 + i);
        /* boundary nodes stay on their curves by construction (the quality stage moves them along the
         * curves as given): the curve bar holds on every case */
        AVM_CHECK_MSG(b.curve_max <= AVM_FIT_CURVE_TOLERANCE, "family %d case %d: a boundary node %.4f mm off its curve",
                      family, i, b.curve_max);
        AVM_CHECK_MSG(b.surface_max <= AVM_FIT_SURFACE_TOLERANCE, "family %d case %d: an interior node %.4f mm off its surface",
                      family, i, b.surface_max);
        ++total;
        pass[0] += b.inverted == 0, pass[1] += b.folded == 0, pass[2] += b.angle_share >= FSC_ANGLE_SHARE;
        pass[3] += b.aspect_worst <= FSC_ASPECT_MEDIAN;
        printf("family %d case %3d (hinge-to-rim %4.1f mm, opening %.2f): inverted %zu, folded %zu, angles %.4f, "
               "aspect %.3f, curve %.3f mm, surface %.3f mm, landmark %.3f mm -> %s\n",
               family, 100 + i, info.hinge_to_rim_mm, info.opening, b.inverted, b.folded, b.angle_share, b.aspect_worst,
               b.curve_max, b.surface_max, b.landmark_max, q.meets ? "valid" : "reported not valid");
      }
      free(s5.x);
      avm_quadmesh_destroy(fit);
      avm_fit_targets_destroy(t);
    }
  printf("%d cases: no inverted quad %d, no fold %d, angles %d, aspect %d\n", total, pass[0], pass[1], pass[2], pass[3]);
  avm_quadmesh_destroy(templ);
  avm_context_destroy(ctx);
  return AVM_TEST_EXIT_CODE();
}
