/* Private to stage 6, the quality stage (avm_fit.h): what its files share. Not installed.
 *   avm_fit_barrier.c         the stage: set-up and the Gauss-Seidel sweeps
 *   avm_fit_barrier_accept.c  one node's neighbourhood: its measure, its corners' validity and the
 *                             acceptance test every move passes
 *   avm_fit_barrier_move.c    one node's move: on its surface, or along its curve (avm_fit_slide.c)
 *   avm_fit_untangle.c        the patch untangling, where corners are still invalid after the sweeps
 * The method and the guarantee are described in avm_fit_barrier.c. */
#ifndef AVM_FIT_BARRIER_H
#define AVM_FIT_BARRIER_H

#include "avm_fit_internal.h"
#include "avm_fit_slide.h"

#ifdef __cplusplus
extern "C" {
#endif

/* The largest number of quads around a node and of nodes in one neighbourhood that the stage
 * handles; a node beyond them (not in a quad template) is left where it is. */
enum { AVM_BARRIER_MAX_VALENCE = 8, AVM_BARRIER_MAX_RING = 32,
       AVM_BARRIER_MAX_CORNERS = AVM_BARRIER_MAX_RING * AVM_BARRIER_MAX_VALENCE };

/* Regularisation delta of Escobar's h(t) where the neighbourhood holds an invalid corner (Escobar
 * et al. take delta of the order of the most negative area; the margins here lie in [-1.05, 0.95])
 * and where it does not (then h(t) ~ t: the pure barrier). */
#define AVM_BARRIER_DELTA_UNTANGLE 0.05
#define AVM_BARRIER_DELTA_VALID 1e-4

typedef struct AvmBarrier {
  AvmFitState* s;
  const int32_t *nq_off, *nq; /* node -> quads */
  uint8_t* active;            /* node takes part in the next sweep */
  AvmFitSlide slide;          /* boundary nodes' curves (node_curve NULL: boundary nodes stay) */
  double* tn;                 /* per node: unit normal of its target surface there (3n), or NULL */
  double tn_sign[AVM_COMPONENT_COUNT]; /* +-1: the target's winding against the mesh's, per component */
} AvmBarrier;

/* How node i moves: on its surface (interior nodes; leaflet side-column nodes when boundary nodes
 * move too), along its curve (AvmFitSlide), or not at all (landmarks, curve ends, nodes on two
 * curves, and every non-interior node when params->quality_boundary is 0). */
enum { AVM_BARRIER_STAYS = 0, AVM_BARRIER_ON_SURFACE = 1, AVM_BARRIER_ALONG_CURVE = 2 };
int avm_barrier_how_moves(const AvmBarrier* b, size_t i);

/* One neighbourhood's state: the measure and the validity of each of its corners, in a fixed
 * order (so that two evaluations of the same node compare corner by corner). */
typedef struct AvmBarrierHood {
  double measure;
  double worst;  /* smallest corner margin minus the fold margin */
  double ratio;  /* largest edge-length ratio at a corner */
  int corners;
  int invalid;
  uint8_t valid[AVM_BARRIER_MAX_CORNERS];
  double margin[AVM_BARRIER_MAX_CORNERS];
  uint8_t upright[AVM_BARRIER_MAX_CORNERS];  /* sine about the quad's own normal > 0 (not Verdict-inverted) */
  uint8_t in_range[AVM_BARRIER_MAX_CORNERS]; /* corner angle within [AVM_FIT_ANGLE_MIN, AVM_FIT_ANGLE_MAX] */
  uint8_t in_range_clear[AVM_BARRIER_MAX_CORNERS]; /* the same, a clearance inside the bounds */
} AvmBarrierHood;

/* The nodes of node i's quads (i first), at most AVM_BARRIER_MAX_RING; -1 when i has too many. */
int avm_barrier_ring(const AvmBarrier* b, int32_t i, int32_t* ring);

/* Evaluates the neighbourhood of a node (ring, n nodes, from avm_barrier_ring) at the current
 * positions with regularisation delta. Returns 0 when a node of it has too many quads. */
int avm_barrier_evaluate(const AvmBarrier* b, const int32_t* ring, int n, double delta, AvmBarrierHood* h);

/* The acceptance test of a move from before to after: every corner valid before is valid after,
 * none turns over against its quad's own normal, no corner angle leaves the angle bar, and (unless
 * onto_surface: a node getting back onto its surface) the smallest margin of a neighbourhood with
 * invalid corners does not drop. free_move (a move inside an untangled patch, judged as a patch)
 * passes whenever the corner sets match. */
int avm_barrier_keeps_valid(const AvmBarrierHood* before, const AvmBarrierHood* after, int onto_surface,
                            int free_move);

/* The corners at node v: bits 2a and 2a + 1 of valid set when v's corner in its a-th quad is valid
 * by the fold definition and about the target's normal (b->tn; always set without it). */
typedef struct AvmBarrierNodeCorners {
  uint16_t valid;
  uint8_t invalid;
} AvmBarrierNodeCorners;
void avm_barrier_node_corners(const AvmBarrier* b, int32_t v, AvmBarrierNodeCorners* out);

/* Quad q: bit 0 inverted (a corner turned over against the quad's own normal), bit 1 a corner angle
 * outside the angle bar, bit 2 a corner invalid (avm_barrier_node_corners' definition). */
int avm_barrier_quad_faults(const AvmBarrier* b, int32_t q);

/* Unit normal of the target triangle nearest to p on surface c, or 0 when there is none. */
int avm_barrier_target_normal(const AvmFitState* s, int c, const double p[3], double n[3]);

/* One Gauss-Seidel step of node i as avm_barrier_how_moves says (how): on its surface or along its
 * curve, accepted by avm_barrier_keeps_valid (free_move: inside an untangled patch). Marks the
 * node's neighbourhood active when it moves; returns 1 when it moved. */
int avm_barrier_move(AvmBarrier* b, int32_t i, int how, int free_move);

/* Whether node i needs work: off its surface, its neighbourhood has an invalid corner or one
 * outside the angle bar, or (params->quality_aspect) one of its quads has an aspect ratio above
 * AVM_FIT_ASPECT_MEDIAN. */
int avm_barrier_needs_work(const AvmBarrier* b, int32_t i);

/* The patch untangling over the whole mesh (the wall and the leaflets side by side); marks the
 * nodes of the patches it kept active. Fails only when out of memory. */
AvmStatus avm_barrier_untangle(AvmBarrier* b);

#ifdef __cplusplus
}
#endif
#endif
