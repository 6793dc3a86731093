/* Template fitting, Algorithm 1 (avm_fit.h): the driver. Sets up the state
 * (avm_fit_state.c), runs stage 1 (affine, through the Ceres bridge avm_fit_ceres_affine.cxx),
 * stage 2 (smoothing, here), stages 3 and 4 (Ceres) with stage 4's fold safeguard (here), and
 * stage 5 (projection and repairs, avm_fit_projection.c). */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "avm_fit_internal.h"
#include "avm_fit_place.h"
#include "avm_quad_metrics.h"
#include "avm_internal.h"

/* Corner sine below which a quad counts as folded by the safeguard (sin 10 degrees). */
static const double kFoldSine = 0.17;


/* ------------------------------------------------------------------ stages */

static AvmStatus stage_affine(AvmFitState* s, const AvmQuadMesh* templ, const AvmFitAnchors* a, double* x_affine) {
  size_t n = 0;
  for (size_t i = 0; i < s->n_nodes; ++i) n += s->role[i] == AVM_NODE_POLYLINE;
  n += AVM_VALVE_LANDMARK_COUNT;
  double* src = (double*)malloc(3 * n * sizeof(double));
  double* dst = (double*)malloc(3 * n * sizeof(double));
  double* w = (double*)malloc(n * sizeof(double));
  if (!src || !dst || !w) {
    free(src), free(dst), free(w);
    return avm_fail(s->ctx, AVM_ERR_NO_MEMORY, "fit: out of memory");
  }
  size_t m = 0;
  for (size_t i = 0; i < s->n_nodes; ++i)
    if (s->role[i] == AVM_NODE_POLYLINE) {
      memcpy(src + 3 * m, s->x0 + 3 * i, 3 * sizeof(double));
      memcpy(dst + 3 * m, s->y + 3 * i, 3 * sizeof(double));
      w[m++] = 1.0;
    }
  for (int k = 0; k < AVM_VALVE_LANDMARK_COUNT; ++k) {
    int32_t node = avm_quadmesh_find_landmark(templ, avm_valve_landmark_label(k));
    if (node < 0) continue;
    memcpy(src + 3 * m, s->x0 + 3 * node, 3 * sizeof(double));
    memcpy(dst + 3 * m, a->point[k], 3 * sizeof(double));
    w[m++] = s->params->landmark_weight;
  }
  double A[12];
  AvmStatus st = avm_fit_ceres_affine(s->ctx, m, src, dst, w, s->params->affine_iterations, A);
  if (st == AVM_OK) {
    double det = A[0] * (A[4] * A[8] - A[5] * A[7]) - A[1] * (A[3] * A[8] - A[5] * A[6]) + A[2] * (A[3] * A[7] - A[4] * A[6]);
    if (!(fabs(det) > 1e-6))
      st = avm_fail(s->ctx, AVM_ERR_FORMAT, "fit: the boundary curves collapse the template (affine determinant %.3g)",
                    det);
  }
  if (st == AVM_OK) {
    for (size_t i = 0; i < s->n_nodes; ++i) {
      const double* p = s->x0 + 3 * i;
      for (int r = 0; r < 3; ++r)
        x_affine[3 * i + r] = A[3 * r] * p[0] + A[3 * r + 1] * p[1] + A[3 * r + 2] * p[2] + A[9 + r];
    }
    memcpy(s->x, x_affine, 3 * s->n_nodes * sizeof(double));
    s->stage_iteration = 0;
    avm_fit_report(s, AVM_FIT_STAGE_AFFINE, -1, NULL, -1.0, avm_fit_stage_start(2));
  }
  free(src), free(dst), free(w);
  return st;
}

/* Stage 2: boundary nodes on their partners, interior displacement Laplacian-smoothed by
 * successive over-relaxation (omega 1.8) of D_i <- mean_{j in N(i)} D_j; with place_template
 * that layout is the fallback of the placement through the targets' charts (avm_fit_place.c). */
static AvmStatus stage_smoothing(AvmFitState* s, const AvmQuadMesh* templ, const double* xa, AvmFitPlaceReport* rep) {
  const size_t n = s->n_nodes;
  for (size_t i = 0; i < n; ++i)
    if (s->role[i] == AVM_NODE_POLYLINE) memcpy(s->x + 3 * i, s->y + 3 * i, 3 * sizeof(double));
  avm_fit_place_sides(s, templ, xa);
  double* D = (double*)malloc(3 * n * sizeof(double));
  if (!D) return avm_fail(s->ctx, AVM_ERR_NO_MEMORY, "fit: out of memory");
  for (size_t i = 0; i < 3 * n; ++i) D[i] = s->x[i] - xa[i];
  const double omega = 1.8;
  const int sweeps = s->params->smoothing_sweeps, report_every = sweeps / 10 > 0 ? sweeps / 10 : 1;
  s->stage_iteration = 0;
  for (int sweep = 0; sweep < sweeps; ++sweep) {
    for (size_t i = 0; i < n; ++i) {
      if (s->role[i] != AVM_NODE_INTERIOR) continue;
      int32_t b = s->nbr_offset[i], e = s->nbr_offset[i + 1];
      if (e == b) continue;
      for (int d = 0; d < 3; ++d) {
        double m = 0;
        for (int32_t j = b; j < e; ++j) m += D[3 * s->nbr[j] + d];
        m /= (double)(e - b);
        D[3 * i + d] += omega * (m - D[3 * i + d]);
      }
    }
    if ((sweep + 1) % report_every == 0 || sweep + 1 == sweeps) {
      for (size_t i = 0; i < 3 * n; ++i) s->x[i] = xa[i] + D[i];
      if (avm_fit_report(s, AVM_FIT_STAGE_SMOOTHING, -1, NULL, -1.0,
                         avm_fit_stage_start(2) + avm_fit_stage_share(2) * (sweep + 1) / (double)sweeps)) {
        free(D);
        return avm_fail(s->ctx, AVM_ERR_CANCELLED, "fit: cancelled in stage 2");
      }
    }
  }
  for (size_t i = 0; i < 3 * n; ++i) s->x[i] = xa[i] + D[i];
  int wall_placed = 0;
  if (s->params->place_template) {
    memcpy(D, s->x, 3 * n * sizeof(double)); /* the smoothed layout: the placement's fallback */
    AvmStatus st = avm_fit_place(s, templ, D, rep);
    if (st != AVM_OK) {
      free(D);
      return st;
    }
    wall_placed = rep->placed[AVM_COMPONENT_WALL];
    if (avm_fit_report(s, AVM_FIT_STAGE_SMOOTHING, -1, NULL, -1.0, avm_fit_stage_start(2) + avm_fit_stage_share(2))) {
      free(D);
      return avm_fail(s->ctx, AVM_ERR_CANCELLED, "fit: cancelled in stage 2");
    }
  }
  free(D);
  if (s->params->adapt_wall_rows) {
    AvmStatus st = avm_fit_adapt_wall(s, templ, !wall_placed);
    if (st != AVM_OK) return st;
  }
  if (s->params->adapt_leaflet_rows) {
    AvmStatus st = avm_fit_adapt_leaflets(s);
    if (st != AVM_OK) return st;
  }
  for (size_t i = 0; i < n; ++i) { /* reference umbrella vectors of stages 3 and 4 */
    int32_t b = s->nbr_offset[i], e = s->nbr_offset[i + 1];
    for (int d = 0; d < 3; ++d) {
      double m = 0;
      for (int32_t j = b; j < e; ++j) m += s->x[3 * s->nbr[j] + d] - s->x[3 * i + d];
      s->umbrella_ref[3 * i + d] = e > b ? m / (double)(e - b) : 0.0;
    }
  }
  return AVM_OK;
}

/* Safeguard of stage 4 without the corner barrier: a quad that a stage folded (a corner whose
 * signed sine about the quad's normal before the stage dropped below min_sine while it was above
 * before) gets its interior nodes back from before, repeated until no such quad is left (at most
 * 8 passes). Returns the number of quads restored. */
static size_t restore_folded(AvmFitState* s, const double* before, double min_sine) {
  size_t restored = 0;
  for (int pass = 0; pass < 8; ++pass) {
    size_t now = 0;
    for (size_t q = 0; q < s->n_quads; ++q) {
      const int32_t* quad = s->quads + 4 * q;
      double n[3];
      avm_quad_diagonal_normal(before, quad, n);
      if (avm_quad_min_corner_sine(s->x, quad, n) >= min_sine || avm_quad_min_corner_sine(before, quad, n) < min_sine) continue;
      for (int k = 0; k < 4; ++k)
        if (s->role[quad[k]] == AVM_NODE_INTERIOR) memcpy(s->x + 3 * quad[k], before + 3 * quad[k], 3 * sizeof(double));
      ++now;
    }
    restored += now;
    if (!now) break;
  }
  return restored;
}

/* Stages 3 and 4: one Ceres problem per component (avm_fit_ceres_stage), opened and closed by a
 * progress report with the corner counts (avm_fit_guard_begin/end). With params->corner_barrier,
 * stage 3 starts with the boundary nodes on their partners and holds them there, and Ceres keeps
 * every corner valid at the stage's start valid; without it, stage 4 has the fold safeguard
 * (restore_folded). */
static AvmStatus stage_optimise(AvmFitState* s, int stage) {
  const AvmFitParams* p = s->params;
  const int rounds = stage == AVM_FIT_STAGE_BOUNDARY ? p->boundary_rounds : p->relax_rounds;
  const int iterations = stage == AVM_FIT_STAGE_BOUNDARY ? p->boundary_iterations : p->relax_iterations;
  s->stage_iteration = 0;
  if (p->corner_barrier && stage == AVM_FIT_STAGE_BOUNDARY)
    for (size_t i = 0; i < s->n_nodes; ++i)
      if (s->role[i] != AVM_NODE_INTERIOR) memcpy(s->x + 3 * i, s->y + 3 * i, 3 * sizeof(double));
  double* before = NULL;
  if (!p->corner_barrier && stage == AVM_FIT_STAGE_RELAXATION) {
    before = (double*)malloc(3 * s->n_nodes * sizeof(double) + 1);
    if (!before) return avm_fail(s->ctx, AVM_ERR_NO_MEMORY, "fit: out of memory");
    memcpy(before, s->x, 3 * s->n_nodes * sizeof(double));
  }
  AvmStatus st = avm_fit_guard_begin(s, stage);
  if (st == AVM_OK && avm_fit_report_corners(s, stage, avm_fit_stage_start(stage)))
    st = avm_fail(s->ctx, AVM_ERR_CANCELLED, "fit: cancelled in stage %d", stage);
  if (st == AVM_OK && rounds > 0)
    st = avm_fit_ceres_stage(s, stage, rounds, iterations, stage == AVM_FIT_STAGE_RELAXATION,
                             avm_fit_stage_start(stage), avm_fit_stage_share(stage));
  if (st == AVM_OK && stage == AVM_FIT_STAGE_BOUNDARY) /* the boundary is final from here on */
    for (size_t i = 0; i < s->n_nodes; ++i)
      if (s->role[i] != AVM_NODE_INTERIOR) memcpy(s->x + 3 * i, s->y + 3 * i, 3 * sizeof(double));
  if (st == AVM_OK && before) restore_folded(s, before, kFoldSine);
  free(before);
  if (st != AVM_OK) return st;
  avm_fit_guard_end(s, stage);
  if (avm_fit_report_corners(s, stage, avm_fit_stage_start(stage) + avm_fit_stage_share(stage)))
    return avm_fail(s->ctx, AVM_ERR_CANCELLED, "fit: cancelled in stage %d", stage);
  return AVM_OK;
}

AvmStatus avm_fit_run(AvmContext* ctx, const AvmQuadMesh* templ, const AvmFitTargets* targets,
                      const AvmFitParams* params, AvmFitProgressFn progress, void* user, AvmQuadMesh** out) {
  return avm_fit_run_report(ctx, templ, targets, params, progress, user, out, NULL);
}

AvmStatus avm_fit_run_report(AvmContext* ctx, const AvmQuadMesh* templ, const AvmFitTargets* targets,
                             const AvmFitParams* params, AvmFitProgressFn progress, void* user, AvmQuadMesh** out,
                             AvmFitPlaceReport* place) {
  AvmFitPlaceReport place_local;
  if (!place) place = &place_local;
  memset(place, 0, sizeof *place);
  if (!templ || !out) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "fit: NULL template or output");
  *out = NULL;
  AvmFitParams defaults;
  if (!params) avm_fit_params_default(&defaults), params = &defaults;
  AvmStatus st = avm_fit_params_validate(ctx, params);
  if (st == AVM_OK) st = avm_fit_check_presence(ctx, targets);
  if (st != AVM_OK) return st;
  /* every stage works on the curves in their canonical order (avm_fit_canonical.c) */
  const AvmFitTargets* given = targets;
  AvmFitTargets canonical;
  st = avm_fit_canonical_targets(ctx, given, &canonical);
  if (st != AVM_OK) return st;
  targets = &canonical;

  AvmFitState s;
  st = avm_fit_state_init(&s, ctx, templ, targets, params);
  if (st == AVM_OK) st = avm_fit_check_targets_with(ctx, targets, params, s.bvh);
  AvmFitAnchors anchors;
  if (st == AVM_OK) st = avm_fit_target_anchors(ctx, targets, &anchors);
  if (st == AVM_OK) st = avm_fit_boundary_partners(&s, templ, targets, &anchors);
  if (st == AVM_OK) st = avm_fit_build_lines(&s, templ);
  s.progress = progress;
  s.user = user;
  double* xa = st == AVM_OK ? (double*)malloc(3 * s.n_nodes * sizeof(double)) : NULL;
  if (st == AVM_OK && !xa) st = avm_fail(ctx, AVM_ERR_NO_MEMORY, "fit: out of memory");
  int started = 0;
  if (st == AVM_OK) {
    st = stage_affine(&s, templ, &anchors, xa);
    started = st == AVM_OK;
    if (st == AVM_OK && s.cancelled) st = avm_fail(ctx, AVM_ERR_CANCELLED, "fit: cancelled in stage 1");
  }
  if (st == AVM_OK) st = stage_smoothing(&s, templ, xa, place);
  if (st == AVM_OK) st = stage_optimise(&s, AVM_FIT_STAGE_BOUNDARY);
  if (st == AVM_OK) st = stage_optimise(&s, AVM_FIT_STAGE_RELAXATION);
  if (st == AVM_OK) st = avm_fit_stage_projection(&s);
  if (st == AVM_OK) st = avm_fit_stage_quality(&s, templ, targets);
  if (st == AVM_OK && !avm_all_finite(s.x, 3 * s.n_nodes))
    st = avm_fail(ctx, AVM_ERR_NUMERIC, "fit: node positions became non-finite");
  if ((st == AVM_OK || (st == AVM_ERR_CANCELLED && started)) && avm_all_finite(s.x, 3 * s.n_nodes)) {
    AvmContext* scratch = avm_context_create();
    AvmQuadMesh* mesh = avm_quadmesh_clone(scratch ? scratch : ctx, templ);
    if (mesh && avm_quadmesh_set_points(scratch ? scratch : ctx, mesh, s.x) == AVM_OK)
      *out = mesh;
    else {
      avm_quadmesh_destroy(mesh);
      if (st == AVM_OK) st = avm_fail(ctx, AVM_ERR_NO_MEMORY, "fit: out of memory for the output mesh");
    }
    avm_context_destroy(scratch);
  }
  free(xa);
  avm_fit_state_free(&s);
  avm_fit_canonical_free(&canonical, given);
  return st;
}