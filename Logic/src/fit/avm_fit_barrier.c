/* Stage 6 of the fit (avm_fit.h): the quality stage. Local Gauss-Seidel node moves that lower a
 * per-corner shape measure with a barrier on the corner's validity margin, and that never make a
 * valid corner invalid. The measure is Knupp's condition number of the corner's 2-D Jacobian
 * (P. M. Knupp, "Algebraic mesh quality metrics", SIAM J. Sci. Comput. 23, 2001) written with the
 * sine about the node normal; invalid corners are untangled with the regularised area of Escobar,
 * Rodriguez, Montenegro, Montero and Gonzalez-Yuste ("Simultaneous untangling and smoothing of
 * tetrahedral meshes", Comput. Methods Appl. Mech. Engrg. 192, 2003),
 * h(t) = (t + sqrt(t^2 + 4 delta^2)) / 2, so the measure stays finite where a corner is folded.
 *
 * Validity is core/avm_quad_metrics' fold definition: a corner is valid when
 * avm_quad_corner_margin (its sine about its node's area-weighted normal and about its quad's own
 * normal, the smaller) is at least AVM_QUAD_FOLD_MARGIN. A move of node i changes the corners of
 * every node of i's quads (their normals and edges) and no other, so each move is checked on
 * exactly that set: accepted only when the set's measure drops and every corner of it that was
 * valid stays valid. Hence the count of invalid corners never grows, and a mesh that enters the
 * stage valid leaves it valid: a guarantee by construction, not by a tuned constant. The fit's angle
 * bar is kept the same way: no move takes a corner angle out of [AVM_FIT_ANGLE_MIN, AVM_FIT_ANGLE_MAX]
 * (except a node's step back onto its surface), so the stage never lowers the share of quads whose
 * angles are all in range. Interior nodes (and, with quality_boundary, leaflet side-column nodes)
 * move in the tangent plane of their target surface and back onto it (closest point); boundary
 * nodes slide along their target curves (avm_fit_slide.c); landmarks, open-curve ends and nodes on
 * two curves stay where stages 3-5 put them. Where corners are still invalid after the sweeps, the
 * patch untangling (quality_untangle, avm_fit_untangle.c) moves whole patches jointly, judged as a patch.
 * This file: the stage's set-up and the sweeps; avm_fit_barrier.h lists the other files. */
#include <stdlib.h>
#include <string.h>

#include "avm_fit_barrier.h"
#include "avm_internal.h"
#include "avm_parallel.h"
#include "avm_quad_metrics.h"
#include "avm_vec3.h"

/* One sweep's work split by component (avm_parallel_halves with n = 2): part 0 the wall, part 1
 * the leaflets. A node's neighbourhood lies in its own component and components share no node,
 * so the halves touch disjoint data and the result does not depend on the split. Phase 0 moves the
 * nodes marked in now; phase 1 keeps a mark in b->active only where the node needs work. */
typedef struct SweepJob {
  AvmBarrier* b;
  const uint8_t* now;
  int phase;
  size_t moved[2], tried[2];
} SweepJob;

static void sweep_part(void* user, int part, size_t begin, size_t end) {
  (void)begin, (void)end;
  SweepJob* job = (SweepJob*)user;
  AvmBarrier* b = job->b;
  const AvmFitState* s = b->s;
  size_t moved = 0, tried = 0;
  for (size_t i = 0; i < s->n_nodes; ++i) {
    if ((s->node_component[i] == AVM_COMPONENT_WALL) != (part == 0)) continue;
    const int how = avm_barrier_how_moves(b, i);
    if (job->phase == 0) {
      if (!job->now[i] || how == AVM_BARRIER_STAYS) continue;
      ++tried;
      moved += (size_t)avm_barrier_move(b, (int32_t)i, how, 0);
    } else if (b->active[i]) {
      b->active[i] = how != AVM_BARRIER_STAYS && avm_barrier_needs_work(b, (int32_t)i);
    }
  }
  job->moved[part] = moved, job->tried[part] = tried;
}

/* Sweeps from the nodes marked in job->b->active until one moves no node (at most quality_sweeps),
 * reporting progress over [from, to] of the stage's share. */
static AvmStatus run_sweeps(SweepJob* job, double from, double to) {
  AvmBarrier* b = job->b;
  AvmFitState* s = b->s;
  const size_t n = s->n_nodes;
  uint8_t* now = (uint8_t*)job->now;
  const int sweeps = s->params->quality_sweeps;
  for (int sweep = 0; sweep < sweeps; ++sweep) {
    memcpy(now, b->active, n);
    memset(b->active, 0, n);
    job->phase = 0;
    avm_parallel_halves(s->params->num_threads, 2, sweep_part, job);
    const size_t moved = job->moved[0] + job->moved[1], tried = job->tried[0] + job->tried[1];
    job->phase = 1; /* a moved node's neighbours join only when they need work */
    avm_parallel_halves(s->params->num_threads, 2, sweep_part, job);
    const double f = from + (to - from) * (sweep + 1) / (double)sweeps;
    if (avm_fit_report(s, AVM_FIT_STAGE_QUALITY, -1, NULL, -1.0,
                       avm_fit_stage_start(AVM_FIT_STAGE_QUALITY) + avm_fit_stage_share(AVM_FIT_STAGE_QUALITY) * f))
      return avm_fail(s->ctx, AVM_ERR_CANCELLED, "fit: cancelled in the quality stage");
    if (!moved || !tried) break;
  }
  return AVM_OK;
}

AvmStatus avm_fit_stage_quality(AvmFitState* s, const AvmQuadMesh* templ, const AvmFitTargets* targets) {
  const size_t n = s->n_nodes;
  if (s->params->quality_sweeps <= 0) return AVM_OK;
  AvmBarrier b;
  memset(&b, 0, sizeof b);
  b.s = s;
  int32_t *nq_off = NULL, *nq = NULL;
  AvmStatus st = s->params->quality_boundary ? avm_fit_slide_init(&b.slide, s->ctx, n, s->x, templ, targets) : AVM_OK;
  if (st == AVM_OK) st = avm_fit_node_quads(s, &nq_off, &nq);
  if (st != AVM_OK) {
    avm_fit_slide_free(&b.slide);
    return st;
  }
  b.nq_off = nq_off, b.nq = nq;
  b.active = (uint8_t*)calloc(n + 1, 1);
  uint8_t* now = (uint8_t*)calloc(n + 1, 1);
  if (!b.active || !now) {
    free(nq_off), free(nq), free(b.active), free(now);
    avm_fit_slide_free(&b.slide);
    return avm_fail(s->ctx, AVM_ERR_NO_MEMORY, "fit: out of memory in the quality stage");
  }
  if (s->params->quality_target_normal && (b.tn = (double*)malloc(3 * n * sizeof(double) + 1)) != NULL) {
    /* each target's winding against the mesh's, by the majority of nodes */
    double agree[AVM_COMPONENT_COUNT] = {0};
    for (size_t v = 0; v < n; ++v) {
      double nn[3], t[3] = {0, 0, 0};
      const int c = s->node_component[v];
      avm_barrier_target_normal(s, c, s->x + 3 * v, t);
      memcpy(b.tn + 3 * v, t, sizeof t);
      const int32_t count = nq_off[v + 1] - nq_off[v];
      avm_quad_node_normal(s->x, s->quads, nq + nq_off[v], count, nn);
      if (c >= 0 && c < AVM_COMPONENT_COUNT) agree[c] += avm_dot3(nn, t) >= 0 ? 1 : -1;
    }
    for (int c = 0; c < AVM_COMPONENT_COUNT; ++c) b.tn_sign[c] = agree[c] >= 0 ? 1.0 : -1.0;
    for (size_t v = 0; v < n; ++v)
      for (int d = 0; d < 3; ++d) b.tn[3 * v + d] *= b.tn_sign[s->node_component[v]];
  }
  /* the corners valid when the stage opens (bits per node, avm_barrier_node_corners), for its reports */
  uint16_t* valid0 = (uint16_t*)malloc((n + 1) * sizeof(uint16_t));
  AvmFitCornerStats* cs = s->corner_stats + AVM_FIT_STAGE_QUALITY;
  cs->invalid_start = 0, cs->invalid_end = cs->lost = -1;
  for (size_t v = 0; valid0 && v < n; ++v) {
    AvmBarrierNodeCorners nc;
    avm_barrier_node_corners(&b, (int32_t)v, &nc);
    valid0[v] = nc.valid, cs->invalid_start += nc.invalid;
  }
  if (avm_fit_report_corners(s, AVM_FIT_STAGE_QUALITY, avm_fit_stage_start(AVM_FIT_STAGE_QUALITY))) {
    free(nq_off), free(nq), free(b.active), free(now), free(b.tn), free(valid0);
    avm_fit_slide_free(&b.slide);
    return avm_fail(s->ctx, AVM_ERR_CANCELLED, "fit: cancelled in the quality stage");
  }
  SweepJob job = {&b, now, 1, {0, 0}, {0, 0}};
  memset(b.active, 1, n);
  avm_parallel_halves(s->params->num_threads, 2, sweep_part, &job);
  s->stage_iteration = 0;
  /* sweeps, then (when a corner is still invalid) the patch untangling and sweeps again from the
   * nodes of the patches it kept */
  const int untangling = s->params->quality_untangle;
  st = run_sweeps(&job, 0.0, untangling ? 0.5 : 1.0);
  if (st == AVM_OK && untangling) {
    st = avm_barrier_untangle(&b);
    if (st == AVM_OK) st = run_sweeps(&job, 0.5, 1.0);
  }
  if (st == AVM_OK) { /* the closing report: corners invalid and lost, nodes still off their surface */
    cs->invalid_end = cs->lost = cs->unreached = 0;
    for (size_t v = 0; v < n; ++v) {
      AvmBarrierNodeCorners nc;
      avm_barrier_node_corners(&b, (int32_t)v, &nc);
      cs->invalid_end += nc.invalid;
      for (int a = 0; valid0 && a < AVM_BARRIER_MAX_VALENCE; ++a) /* a corner is valid when both its bits are */
        cs->lost += ((valid0[v] >> (2 * a)) & 3) == 3 && ((nc.valid >> (2 * a)) & 3) != 3;
      if (avm_barrier_how_moves(&b, v) == AVM_BARRIER_ON_SURFACE &&
          avm_bvh_closest(s->bvh[s->node_component[v]], s->x + 3 * v, NULL, NULL) > 1e-9)
        ++cs->unreached;
    }
    if (!valid0) cs->lost = -1;
    if (avm_fit_report_corners(s, AVM_FIT_STAGE_QUALITY, 1.0))
      st = avm_fail(s->ctx, AVM_ERR_CANCELLED, "fit: cancelled in the quality stage");
  }
  free(nq_off), free(nq), free(b.active), free(now), free(b.tn), free(valid0);
  avm_fit_slide_free(&b.slide);
  return st;
}
