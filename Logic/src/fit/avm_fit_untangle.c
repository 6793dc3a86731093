/* Stage 6 (avm_fit_barrier.c): the patch untangling (avm_fit_barrier.h).
 *
 * Single-node moves that may never invalidate a valid corner cannot undo a fold whose repair
 * passes through worse states. So, where a node has an invalid corner, the free nodes of a patch
 * around it (all nodes within kPatchRings[r] quad rings) minimise the patch's regularised measure
 * jointly (block Gauss-Seidel: each node in turn, its move accepted when the measure drops, with
 * no validity rule), and the patch result is kept only when it has fewer invalid corners than
 * before, no corner of the patch or of the ring around it (every corner the moves can change)
 * that was valid turned invalid, and no more inverted or out-of-angle-bar quads; otherwise the
 * patch goes back. The per-corner guarantee of the stage therefore still holds. */
#include <stdlib.h>
#include <string.h>

#include "avm_fit_barrier.h"
#include "avm_internal.h"
#include "avm_parallel.h"

static const int kPatchRings[] = {2, 4};
enum { kPatchPasses = 12, kMaxPatch = 1024 };

/* Per-part scratch of the untangling (components are disjoint, so the halves never share an
 * entry of the node and quad stamps). */
typedef struct Patch {
  int32_t* nodes;  /* the patch (BFS order), then the ring around it: n_all in all */
  AvmBarrierNodeCorners* before;
  double* keep;    /* positions of the patch nodes */
  double* keep_tn; /* and their target normals (when b->tn) */
  int32_t* quads;  /* quads of the patch and ring nodes */
  int n_patch, n_all, n_quads;
} Patch;

typedef struct Untangle {
  AvmBarrier* b;
  uint8_t* seeded; /* node lies in a patch already tried in this round (not a seed again) */
  int32_t *node_stamp, *quad_stamp; /* n_nodes and n_quads entries */
  int32_t stamp[2];
  Patch patch[2];
  size_t tried[2], kept[2], fixed[2]; /* patches tried, kept, invalid corners removed */
} Untangle;

/* Gathers the patch of rings quad rings around seed and the ring around it. Returns 0 when the
 * patch would exceed kMaxPatch nodes. */
static int gather(Untangle* u, int part, int32_t seed, int rings) {
  AvmBarrier* b = u->b;
  Patch* p = &u->patch[part];
  const int32_t stamp = u->stamp[part] += 2; /* even stamps part 0, odd part 1 */
  int n = 0, level_begin = 0;
  p->nodes[n++] = seed, u->node_stamp[seed] = stamp;
  for (int r = 0; r <= rings; ++r) {
    const int level_end = n;
    if (r == rings) p->n_patch = n;
    for (int k = level_begin; k < level_end; ++k) {
      const int32_t v = p->nodes[k];
      for (int32_t a = b->nq_off[v]; a < b->nq_off[v + 1]; ++a)
        for (int c = 0; c < 4; ++c) {
          const int32_t w = b->s->quads[4 * b->nq[a] + c];
          if (u->node_stamp[w] == stamp) continue;
          if (n == kMaxPatch) return 0;
          u->node_stamp[w] = stamp, p->nodes[n++] = w;
        }
    }
    level_begin = level_end;
  }
  p->n_all = n;
  p->n_quads = 0;
  for (int k = 0; k < n; ++k) {
    const int32_t v = p->nodes[k];
    for (int32_t a = b->nq_off[v]; a < b->nq_off[v + 1]; ++a) {
      const int32_t q = b->nq[a];
      if (u->quad_stamp[q] == stamp) continue;
      if (p->n_quads == kMaxPatch * AVM_BARRIER_MAX_VALENCE) return 0;
      u->quad_stamp[q] = stamp, p->quads[p->n_quads++] = q;
    }
  }
  return 1;
}

/* Quads of the patch and its ring that are inverted, and that fail the angle bar. */
static void patch_faults(const AvmBarrier* b, const Patch* p, int* inverted, int* failing) {
  *inverted = 0, *failing = 0;
  for (int k = 0; k < p->n_quads; ++k) {
    const int f = avm_barrier_quad_faults(b, p->quads[k]);
    *inverted += f & 1, *failing += (f & 2) != 0;
  }
}

/* Untangles the patch around seed; returns the number of invalid corners it removed (0 when the
 * patch went back). */
static int untangle_patch(Untangle* u, int part, int32_t seed, int rings) {
  AvmBarrier* b = u->b;
  AvmFitState* s = b->s;
  Patch* p = &u->patch[part];
  if (!gather(u, part, seed, rings)) return 0;
  for (int k = 0; k < p->n_patch; ++k) u->seeded[p->nodes[k]] = 1;
  int invalid0 = 0, inverted0, angle0;
  for (int k = 0; k < p->n_all; ++k) {
    avm_barrier_node_corners(b, p->nodes[k], &p->before[k]);
    invalid0 += p->before[k].invalid;
  }
  if (!invalid0) return 0;
  patch_faults(b, p, &inverted0, &angle0);
  for (int k = 0; k < p->n_patch; ++k) {
    memcpy(p->keep + 3 * k, s->x + 3 * p->nodes[k], 3 * sizeof(double));
    if (b->tn) memcpy(p->keep_tn + 3 * k, b->tn + 3 * p->nodes[k], 3 * sizeof(double));
  }
  ++u->tried[part];
  for (int pass = 0; pass < kPatchPasses; ++pass) {
    int moved = 0;
    for (int k = 0; k < p->n_patch; ++k) {
      const int32_t v = p->nodes[k];
      moved += avm_barrier_move(b, v, avm_barrier_how_moves(b, (size_t)v), 1);
    }
    if (!moved) break;
  }
  int invalid1 = 0, inverted1, angle1, lost = 0;
  for (int k = 0; k < p->n_all && !lost; ++k) {
    AvmBarrierNodeCorners now;
    avm_barrier_node_corners(b, p->nodes[k], &now);
    invalid1 += now.invalid;
    lost = (p->before[k].valid & ~now.valid) != 0;
  }
  patch_faults(b, p, &inverted1, &angle1);
  if (!lost && invalid1 < invalid0 && inverted1 <= inverted0 && angle1 <= angle0) {
    ++u->kept[part];
    for (int k = 0; k < p->n_all; ++k) b->active[p->nodes[k]] = 1;
    return invalid0 - invalid1;
  }
  for (int k = 0; k < p->n_patch; ++k) {
    memcpy(s->x + 3 * p->nodes[k], p->keep + 3 * k, 3 * sizeof(double));
    if (b->tn) memcpy(b->tn + 3 * p->nodes[k], p->keep_tn + 3 * k, 3 * sizeof(double));
  }
  return 0;
}

static void untangle_part(void* user, int part, size_t begin, size_t end) {
  (void)begin, (void)end;
  Untangle* u = (Untangle*)user;
  const AvmFitState* s = u->b->s;
  for (size_t r = 0; r < sizeof kPatchRings / sizeof kPatchRings[0]; ++r) {
    for (size_t i = 0; i < s->n_nodes; ++i)
      if ((s->node_component[i] == AVM_COMPONENT_WALL) == (part == 0)) u->seeded[i] = 0;
    for (size_t i = 0; i < s->n_nodes; ++i) {
      if ((s->node_component[i] == AVM_COMPONENT_WALL) != (part == 0) || u->seeded[i]) continue;
      AvmBarrierNodeCorners c;
      avm_barrier_node_corners(u->b, (int32_t)i, &c);
      if (c.invalid) u->fixed[part] += (size_t)untangle_patch(u, part, (int32_t)i, kPatchRings[r]);
    }
  }
}

AvmStatus avm_barrier_untangle(AvmBarrier* b) {
  const AvmFitState* s = b->s;
  Untangle u;
  memset(&u, 0, sizeof u);
  u.b = b, u.stamp[1] = 1;
  u.node_stamp = (int32_t*)calloc(s->n_nodes + 1, sizeof(int32_t));
  u.quad_stamp = (int32_t*)calloc(s->n_quads + 1, sizeof(int32_t));
  u.seeded = (uint8_t*)calloc(s->n_nodes + 1, 1);
  int ok = u.node_stamp && u.quad_stamp && u.seeded;
  for (int part = 0; part < 2 && ok; ++part) {
    Patch* p = &u.patch[part];
    p->nodes = (int32_t*)malloc(kMaxPatch * sizeof(int32_t));
    p->before = (AvmBarrierNodeCorners*)malloc(kMaxPatch * sizeof(AvmBarrierNodeCorners));
    p->keep = (double*)malloc(3 * kMaxPatch * sizeof(double));
    p->keep_tn = (double*)malloc(3 * kMaxPatch * sizeof(double));
    p->quads = (int32_t*)malloc(kMaxPatch * AVM_BARRIER_MAX_VALENCE * sizeof(int32_t));
    ok = p->nodes && p->before && p->keep && p->keep_tn && p->quads;
  }
  if (ok) avm_parallel_halves(s->params->num_threads, 2, untangle_part, &u);
  for (int part = 0; part < 2; ++part)
    free(u.patch[part].nodes), free(u.patch[part].before), free(u.patch[part].keep), free(u.patch[part].keep_tn),
        free(u.patch[part].quads);
  free(u.node_stamp), free(u.quad_stamp), free(u.seeded);
  return ok ? AVM_OK : avm_fail(s->ctx, AVM_ERR_NO_MEMORY, "fit: out of memory in the quality stage");
}

