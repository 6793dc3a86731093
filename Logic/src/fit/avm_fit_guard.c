/* The corner barrier of stages 3-5 (avm_fit_internal.h, AvmFitGuard): which corners are valid
 * when a stage starts, and whether a node's move keeps them valid.
 *
 * Validity is core/avm_quad_metrics' fold definition, the one stage 6 and the fit's report use:
 * corner k of quad q at node v is valid when avm_quad_corner_margin (its sine about v's
 * area-weighted normal over v's quads, and about q's own normal, the smaller) is at least
 * AVM_QUAD_FOLD_MARGIN. A corner at v depends on the nodes of v's quads only, so a move of node i
 * changes exactly the corners at the nodes of i's quads: avm_fit_guard_move_ok checks that set.
 * Every check evaluates the margins with the same functions, over the node's quads in the same
 * order (node -> quads adjacency), as the stage-start evaluation, so the Ceres barrier
 * (avm_fit_ceres.cxx, on copies of the same coordinates) and this file agree to the last bit. */
#include <stdlib.h>
#include <string.h>

#include "avm_fit_internal.h"
#include "avm_internal.h"
#include "avm_quad_metrics.h"

static int corner_of(const int32_t* quad, int32_t v) {
  for (int k = 0; k < 4; ++k)
    if (quad[k] == v) return k;
  return -1;
}

/* Whether the corners of node v that the guard covers are valid at x; with valid != NULL, every
 * corner of v (guarded or not) is also written there (4 bytes per quad) and 1 is returned. */
static int node_corners(const AvmFitState* s, const double* x, int32_t v, const uint8_t* guarded, uint8_t* valid) {
  const AvmFitGuard* g = &s->guard;
  const int32_t b = g->nq_off[v], e = g->nq_off[v + 1];
  double n[3];
  avm_quad_node_normal(x, s->quads, g->nq + b, e - b, n);
  for (int32_t a = b; a < e; ++a) {
    const int32_t q = g->nq[a];
    const int k = corner_of(s->quads + 4 * q, v);
    if (k < 0) continue;
    if (!valid && !guarded[4 * q + k]) continue;
    const int ok = avm_quad_corner_margin(x, s->quads + 4 * q, k, n) >= AVM_QUAD_FOLD_MARGIN;
    if (valid)
      valid[4 * q + k] = (uint8_t)ok;
    else if (!ok)
      return 0;
  }
  return 1;
}

AvmStatus avm_fit_guard_begin(AvmFitState* s, int stage) {
  AvmFitGuard* g = &s->guard;
  if (!g->nq_off) {
    AvmStatus st = avm_fit_node_quads(s, &g->nq_off, &g->nq);
    if (st != AVM_OK) return st;
  }
  if (!g->guarded) {
    g->guarded = (uint8_t*)calloc(4 * s->n_quads + 1, 1);
    if (!g->guarded) return avm_fail(s->ctx, AVM_ERR_NO_MEMORY, "fit: out of memory for the corner barrier");
  }
  memset(g->guarded, 0, 4 * s->n_quads);
  for (size_t v = 0; v < s->n_nodes; ++v) node_corners(s, s->x, (int32_t)v, NULL, g->guarded);
  size_t invalid = 0;
  for (size_t c = 0; c < 4 * s->n_quads; ++c) invalid += !g->guarded[c];
  g->stage = stage;
  g->enforced = s->params->corner_barrier != 0;
  if (stage >= 1 && stage <= AVM_FIT_STAGE_COUNT) {
    s->corner_stats[stage].invalid_start = (int64_t)invalid;
    s->corner_stats[stage].invalid_end = -1;
    s->corner_stats[stage].lost = -1;
  }
  return AVM_OK;
}

void avm_fit_guard_end(AvmFitState* s, int stage) {
  AvmFitGuard* g = &s->guard;
  if (!g->guarded || !g->nq_off || stage < 1 || stage > AVM_FIT_STAGE_COUNT) return;
  uint8_t* now = (uint8_t*)calloc(4 * s->n_quads + 1, 1);
  if (!now) return; /* the counts stay unknown (-1); nothing depends on them */
  for (size_t v = 0; v < s->n_nodes; ++v) node_corners(s, s->x, (int32_t)v, NULL, now);
  int64_t invalid = 0, lost = 0;
  for (size_t c = 0; c < 4 * s->n_quads; ++c) invalid += !now[c], lost += g->guarded[c] && !now[c];
  s->corner_stats[stage].invalid_end = invalid;
  s->corner_stats[stage].lost = lost;
  free(now);
  g->enforced = 0;
}

int avm_fit_guard_node_ok(const AvmFitState* s, const double* x, int32_t v) {
  return node_corners(s, x, v, s->guard.guarded, NULL);
}

int avm_fit_guard_move_ok(const AvmFitState* s, const double* x, int32_t i) {
  const AvmFitGuard* g = &s->guard;
  if (!g->enforced) return 1;
  if (!avm_fit_guard_node_ok(s, x, i)) return 0;
  int32_t seen[64];
  int n_seen = 0;
  for (int32_t a = g->nq_off[i]; a < g->nq_off[i + 1]; ++a) {
    const int32_t* quad = s->quads + 4 * g->nq[a];
    for (int k = 0; k < 4; ++k) {
      const int32_t v = quad[k];
      int dup = v == i;
      for (int m = 0; m < n_seen && !dup; ++m) dup = seen[m] == v;
      if (dup) continue;
      if (n_seen < 64) seen[n_seen++] = v; /* beyond 64 a node may be checked twice: still correct */
      if (!avm_fit_guard_node_ok(s, x, v)) return 0;
    }
  }
  return 1;
}

size_t avm_fit_guard_restore(const AvmFitState* s, int c, double* x, const double* prev, const double* full,
                             float* f) {
  const AvmFitGuard* g = &s->guard;
  const int32_t* nodes = s->comp_nodes[c];
  const size_t count = s->comp_node_count[c];
  size_t pulled = 0;
  for (size_t k = 0; k < count; ++k) f[nodes[k]] = 1.0f;
  for (;;) {
    size_t bad = 0;
    for (size_t k = 0; k < count; ++k) {
      const int32_t v = nodes[k];
      if (avm_fit_guard_node_ok(s, x, v)) continue;
      ++bad;
      for (int32_t a = g->nq_off[v]; a < g->nq_off[v + 1]; ++a) /* v's corners depend on these nodes */
        for (int j = 0; j < 4; ++j) {
          const int32_t i = s->quads[4 * g->nq[a] + j];
          if (f[i] > 0.0f) f[i] = -f[i]; /* marked for this pass (by its sign), once */
        }
    }
    if (!bad) break;
    for (size_t k = 0; k < count; ++k) {
      const int32_t i = nodes[k];
      if (!(f[i] < 0.0f)) continue;
      const float was = -f[i];
      f[i] = was > 1.0f / 64.0f ? 0.5f * was : 0.0f;
      pulled += was == 1.0f;
      for (int d = 0; d < 3; ++d) x[3 * i + d] = prev[3 * i + d] + (double)f[i] * (full[3 * i + d] - prev[3 * i + d]);
    }
  }
  return pulled;
}

void avm_fit_guard_free(AvmFitGuard* g) {
  free(g->guarded);
  free(g->nq_off);
  free(g->nq);
  memset(g, 0, sizeof *g);
}
