/* Private: the working state of one template fit, shared by the stage sources
 * (avm_fit*.c) and the Ceres bridge (avm_fit_ceres*.cxx). Not installed. Calls go one way:
 * the driver (avm_fit.c) -> stages (Ceres bridge, avm_fit_projection.c) -> the state
 * (avm_fit_state.c). */
#ifndef AVM_FIT_INTERNAL_H
#define AVM_FIT_INTERNAL_H

#include "avm/avm_fit.h"
#include "avm_bvh.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Role of a node in stages 3-5. */
enum { AVM_NODE_INTERIOR = 0, AVM_NODE_POLYLINE = 1, AVM_NODE_SIDE = 2 };

/* Indices of the cost terms in AvmFitTerms.v. */
enum { AVM_TERM_CHAMFER = 0, AVM_TERM_SMOOTHNESS, AVM_TERM_FLATNESS, AVM_TERM_ASPECT, AVM_TERM_ANGLE,
       AVM_TERM_GRADING, AVM_TERM_BOUNDARY, AVM_TERM_COUNT };

typedef struct AvmFitTerms {
  double v[AVM_TERM_COUNT];
} AvmFitTerms;

/* The corner barrier of stages 3-5 (avm_fit_guard.c): the corners valid (fold definition,
 * avm_quad_corner_margin >= AVM_QUAD_FOLD_MARGIN) when the current stage started. With
 * params->corner_barrier the stage accepts no move that makes one of them invalid; corners
 * invalid at the start are not covered (they must not block the solve), only counted. */
typedef struct AvmFitGuard {
  uint8_t* guarded;        /* 4 per quad (corner k of quad q at 4 q + k): 1 valid at the stage's start */
  int32_t *nq_off, *nq;    /* node -> quads (CSR, avm_fit_node_quads) */
  int stage;               /* the stage the set was taken for */
  int enforced;            /* 1 while a stage with params->corner_barrier runs */
} AvmFitGuard;

/* Corner counts of one stage (-1: not counted). */
typedef struct AvmFitCornerStats {
  int64_t invalid_start;   /* corners invalid when the stage started (not covered by the barrier) */
  int64_t invalid_end;     /* corners invalid when it ended */
  int64_t lost;            /* corners valid at its start and invalid at its end (0 with the barrier) */
  int64_t rejected_steps;  /* stages 3-4: Ceres steps rejected (by the barrier or the trust region) */
  int64_t steps;           /* stages 3-4: Ceres steps tried */
  int64_t unreached;       /* stage 5: nodes its barrier left off their surface */
  int64_t pulled;          /* stages 3-4: node moves the barrier pulled back (over all iterations) */
} AvmFitCornerStats;

typedef struct AvmFitState {
  AvmContext* ctx;
  const AvmFitParams* params;
  size_t n_nodes, n_quads;
  const double* x0;        /* template positions (3n) */
  double* shape_ref;       /* reference layout of the shape terms (aspect, angle, grading; 3n): the
                              template, its wall rows adapted to the target (avm_fit_adapt_wall) */
  uint8_t* angle_from_shape; /* per quad, or NULL: 1 where the angle term's reference corners are
                              shape_ref's (a wall band too thin for the template's corners), 0 where
                              they are the template's */
  double* x;               /* working positions (3n) */
  double* x_ref;           /* stage-4 result, reference layout for stage 5 (3n) */
  double* umbrella_ref;    /* umbrella vector (1/deg) sum_j (x_j - x_i) at the end of stage 2 (3n) */
  double* y;               /* boundary partner of polyline/side nodes (3n) */
  double* closest;         /* closest target point per node (3n), current round */
  double* normal;          /* unit normal of that target triangle (3n) */
  double* dirs;            /* stage 5: node directions of the tangle repair (3n), or NULL */
  uint8_t* unresolved;     /* end of stage 5: 1 per quad that stage 5 left inverted (Verdict scaled
                              Jacobian <= 0, or turned against its stage-4 neighbourhood), for stage 6 */
  size_t unresolved_count; /* the number of such quads */
  uint8_t* unreached;      /* end of stage 5 with the corner barrier: 1 per node whose every step onto
                              its surface would have made a corner valid at the stage's start invalid,
                              so it stopped short (stage 6 takes it the rest of the way); or NULL */
  size_t unreached_count;  /* the number of such nodes */
  AvmFitGuard guard;       /* the corner barrier of the running stage (3-5) */
  AvmFitCornerStats corner_stats[AVM_FIT_STAGE_COUNT + 1]; /* by stage (3-5 filled) */
  AvmFitCornerStats* report_stats; /* attached to the next progress report, then cleared (or NULL) */
  const int32_t* quads;    /* 4 per quad */
  int32_t* node_component; /* component per node */
  int32_t* quad_component; /* component per quad */
  uint8_t* role;           /* AVM_NODE_* */
  int32_t* nbr_offset;     /* CSR neighbours (edges of quads), n+1 */
  int32_t* nbr;
  const AvmSurface* surface[AVM_COMPONENT_COUNT];
  AvmBvh* bvh[AVM_COMPONENT_COUNT];
  /* per component node and quad lists */
  int32_t* comp_nodes[AVM_COMPONENT_COUNT];
  size_t comp_node_count[AVM_COMPONENT_COUNT];
  int32_t* comp_quads[AVM_COMPONENT_COUNT];
  size_t comp_quad_count[AVM_COMPONENT_COUNT];
  /* node triples (3 ids each) along the leaflet grid columns, grading term (none for the wall) */
  int32_t* comp_lines[AVM_COMPONENT_COUNT];
  size_t comp_line_count[AVM_COMPONENT_COUNT];
  /* progress */
  AvmFitProgressFn progress;
  void* user;
  int32_t iteration;
  int32_t stage_iteration;
  int cancelled;
} AvmFitState;

/* ---- the state (avm_fit_state.c) ---- */

/* Set up the state of a fit of templ onto t: components, per-component node and quad lists,
 * a BVH per target surface, neighbours; x starts at the template. Fails (AVM_ERR_FORMAT)
 * on a template whose components are inconsistent. avm_fit_state_free() releases it, also
 * after a failure. */
AvmStatus avm_fit_state_init(AvmFitState* s, AvmContext* ctx, const AvmQuadMesh* templ, const AvmFitTargets* t,
                             const AvmFitParams* p);
void avm_fit_state_free(AvmFitState* s);

/* Overall progress at the start of a stage (1..5) and the stage's share of it. */
double avm_fit_stage_start(int stage);
double avm_fit_stage_share(int stage);

/* Report progress (stage, term values, current x). Returns non-zero when the caller
 * cancelled; the state remembers it (state->cancelled). */
int avm_fit_report(AvmFitState* s, int stage, int component, const AvmFitTerms* terms, double mean_distance,
                   double fraction);

/* A progress report (component -1, no terms) that opens or closes stage `stage` with its corner
 * counts (s->corner_stats[stage]); returns non-zero when the caller cancelled. */
int avm_fit_report_corners(AvmFitState* s, int stage, double fraction);

/* Recompute closest points and normals of the nodes of component c on its surface;
 * returns the mean distance. */
double avm_fit_update_closest(AvmFitState* s, int c);

/* The corner barrier (avm_fit_guard.c). avm_fit_guard_begin takes the corners valid at s->x as
 * the set the stage keeps (s->guard; enforced when params->corner_barrier) and counts the others
 * (s->corner_stats[stage].invalid_start); avm_fit_guard_end counts the corners invalid at the end
 * and those of the set lost, and stops enforcing. */
AvmStatus avm_fit_guard_begin(AvmFitState* s, int stage);
void avm_fit_guard_end(AvmFitState* s, int stage);
/* 1 when every guarded corner at node v is valid at positions x. */
int avm_fit_guard_node_ok(const AvmFitState* s, const double* x, int32_t v);
/* 1 when node i's move left every guarded corner it can change valid at x (the corners at the
 * nodes of i's quads); always 1 while the barrier is not enforced. */
int avm_fit_guard_move_ok(const AvmFitState* s, const double* x, int32_t i);
/* The barrier after a step of component c's nodes from prev to full (both 3 per node, s's node
 * ids; x holds full on entry): while a guarded corner of the component is invalid at x, every node
 * its validity depends on (the nodes of its node's quads) is pulled back halfway to prev (to prev
 * itself after 7 halvings). Ends with every guarded corner valid: prev had them valid, and a
 * corner whose nodes are all back at prev is as it was there. f: 1 float per node (scratch).
 * Returns the number of nodes pulled back. */
size_t avm_fit_guard_restore(const AvmFitState* s, int c, double* x, const double* prev, const double* full,
                             float* f);
void avm_fit_guard_free(AvmFitGuard* g);

/* Area-weighted mesh normal per node at positions x (sum of its quads' diagonal cross
 * products, unit length; zero for a node without area): mn, 3 doubles per node. */
void avm_fit_mesh_normals(const AvmFitState* s, const double* x, double* mn);

/* Node -> quads adjacency (CSR): *offset (n + 1) and *list, both malloc'ed. */
AvmStatus avm_fit_node_quads(const AvmFitState* s, int32_t** offset, int32_t** list);

/* Stage 1 (Ceres): least-squares affine y ~ A x + t over n pairs with weights w (may be
 * NULL = 1). affine receives A row-major (9) then t (3). */
AvmStatus avm_fit_ceres_affine(AvmContext* ctx, size_t n, const double* x, const double* y, const double* w,
                               int iterations, double affine[12]);

/* Stages 3 and 4 (Ceres): optimise the nodes of each component, one single-threaded
 * problem per component, in rounds (closest points updated before each round).
 * fix_boundary: polyline and side nodes held constant (stage 4); otherwise they are pulled
 * to s->y with params->boundary_weight. With params->num_threads >= 2 a helper thread
 * solves the wall while the calling thread solves the leaflets (components share no nodes,
 * so the result is the same); only the calling thread calls the progress callback, and the
 * points it passes are consistent (the helper copies its positions in under a lock). Progress
 * fractions run from fraction_begin over fraction_share, split by node count. */
AvmStatus avm_fit_ceres_stage(AvmFitState* s, int stage, int rounds, int iterations, int fix_boundary,
                              double fraction_begin, double fraction_share);

/* Value of each loss term of component c at the current positions (same functors as the
 * solver; the boundary and grading terms only when include_boundary, i.e. in stage 3). */
void avm_fit_ceres_terms(const AvmFitState* s, int c, int include_boundary, AvmFitTerms* terms);

/* The template adapted to the valve's proportions (avm_fit_adapt.c), after stage 2 placed the
 * boundary: every wall column's nodes between the inflow rim and the attachment (crown) row, and
 * between the crown and the outflow rim, go onto the wall's target under the chord between the
 * column's end nodes (closest points, so the column keeps its order however thin its band), spaced
 * evenly by arc length along the column. That layout becomes the wall's reference for the aspect
 * term (s->shape_ref), and for the angle term in bands whose rows are flatter than half their
 * column's width (s->angle_from_shape; elsewhere the template's corners, which a steep crown's
 * adapted rows would shear). relayout 0: the wall's current layout (stage 2's placement) is taken
 * as it is, without the chords. A template without a wall grid or crown row keeps its own shapes. */
AvmStatus avm_fit_adapt_wall(AvmFitState* s, const AvmQuadMesh* templ, int relayout);

/* Row of the wall grid g that holds the attachment (crown) nodes, from the wall_attachment0 node
 * set; -1 when the template has none or it is not one inner row of the grid. */
int32_t avm_fit_wall_crown_row(const AvmQuadMesh* templ, const AvmComponentGrid* g);

/* The leaflets' reference of the shape terms (aspect, angle, grading: s->shape_ref and
 * s->angle_from_shape) from their stage-2 layout: the template's rows and columns between the
 * valve's own attachment line, free edge and sides, instead of the template's proportions. */
AvmStatus avm_fit_adapt_leaflets(AvmFitState* s);

/* Stage 5 (avm_fit_projection.c): relaxation and projection rounds, then the repairs;
 * s->x_ref receives the stage-4 result. Every non-polyline node ends on its target surface;
 * the quads the repairs could not make valid are marked in s->unresolved (counted in
 * s->unresolved_count). */
AvmStatus avm_fit_stage_projection(AvmFitState* s);

/* Stage 6 (avm_fit_barrier.c): the quality stage. Gauss-Seidel moves of the interior nodes in
 * their target's tangent plane and back onto it, each accepted only when it lowers the
 * neighbourhood's corner measure (Knupp's condition number with a barrier at the fold margin,
 * Escobar's regularisation where a corner is invalid) and keeps every valid corner of the
 * neighbourhood valid (avm_quad_corner_margin >= AVM_QUAD_FOLD_MARGIN). With
 * params->quality_boundary, boundary nodes also slide along their target curves (templ's node sets,
 * targets' curves; avm_fit_slide.h) and leaflet side-column nodes move on their leaflet. */
AvmStatus avm_fit_stage_quality(AvmFitState* s, const AvmQuadMesh* templ, const AvmFitTargets* targets);

/* ---- target checks (avm_fit_targets.c) ---- */

/* All surfaces and curves present (AVM_ERR_INVALID_ARGUMENT naming the missing one). */
AvmStatus avm_fit_check_presence(AvmContext* ctx, const AvmFitTargets* t);
/* out: in with its curves replaced by copies in a canonical order (avm_fit_canonical.c: a loop from
 * its lexicographically smallest point towards the smaller neighbour, an open curve from its smaller
 * end), so that nothing in the fit depends on how a curve was drawn; surfaces and landmarks are in's.
 * Fails only when out of memory. avm_fit_canonical_free(out, in) releases the copies. */
AvmStatus avm_fit_canonical_targets(AvmContext* ctx, const AvmFitTargets* in, AvmFitTargets* out);
void avm_fit_canonical_free(AvmFitTargets* out, const AvmFitTargets* in);

/* avm_fit_check_targets() with the surfaces' trees already built (bvh by component). */
AvmStatus avm_fit_check_targets_with(AvmContext* ctx, const AvmFitTargets* t, const AvmFitParams* p,
                                     AvmBvh* const* bvh);

/* ---- polylines (avm_fit_polyline.c) ---- */

/* The fit's working copy of a polyline: n points (a loop repeats its first point at the end),
 * the cumulative arc length at each (cum, n) and the total length. */
typedef struct AvmFitCurve {
  size_t n;
  double* p;
  double* cum;
  int closed;
  double length;
} AvmFitCurve;

/* Copy n points xyz, dropping consecutive duplicates (within 1e-9 mm); closed appends the first
 * point (once: a loop closed by hand is not closed twice). Returns 0 when out of memory (c is
 * then empty); a curve with fewer than 2 distinct points has n < 2 and no arc length. */
int avm_fit_curve_from_points(AvmFitCurve* c, size_t n, const double* xyz, int closed);
/* Releases c's arrays and empties it (also an empty or zeroed curve). */
void avm_fit_curve_free(AvmFitCurve* c);
/* Recomputes cum and length from the points (n >= 2). */
void avm_fit_curve_measure(AvmFitCurve* c);
/* Reverses the point order in place and re-measures. */
void avm_fit_curve_reverse(AvmFitCurve* c);
/* Index lo of the segment [lo, lo + 1] holding arc length s (0 <= s <= length). */
size_t avm_fit_curve_segment_at(const AvmFitCurve* c, double s);
/* Point at arc length s: clamped to the ends for open curves, wrapped for loops. */
void avm_fit_curve_eval(const AvmFitCurve* c, double s, double out[3]);
/* Arc length of the curve's point closest to q. */
double avm_fit_curve_param_of_point(const AvmFitCurve* c, const double q[3]);
/* Arc-length weighted centroid of the curve's segments (its first point when it has no length). */
void avm_fit_curve_centroid(const AvmFitCurve* c, double out[3]);
/* Mean distance (mm) of a polyline's points (resampled to about 200) to a BVH. */
double avm_fit_curve_surface_distance(const AvmPolyline* curve, const AvmBvh* bvh);

/* ---- drawn curves (avm_fit_drawn.c) ---- */

/* A target curve for the arc-length correspondence. A polyline drawn on the surface (clicks
 * joined by geodesics along its edges) zig-zags; the correspondence then runs on a smoothed copy
 * and its partners are brought within 0.025 mm of the drawn polyline (avm_fit_drawn.c says how);
 * a polyline that does not zig-zag is its own copy. */
typedef struct AvmFitDrawnCurve {
  AvmFitCurve raw;    /* the polyline as given (duplicates dropped; loops closed) */
  AvmFitCurve sm;     /* smoothed copy, on which arc-length correspondence runs (a copy of raw
                       * when raw does not zig-zag) */
  double* sm_raw;     /* arc length on raw of each point of sm (before smoothing) */
  int drawn;          /* raw zig-zags: sm smoothed, partners by avm_fit_drawn_eval */
} AvmFitDrawnCurve;

/* The drawn curve from n points (loops: closed). Returns 0 when out of memory; a curve with
 * fewer than 2 distinct points leaves sm empty (sm.n < 2). */
int avm_fit_drawn_make(AvmFitDrawnCurve* d, size_t n, const double* xyz, int closed);
/* Reverses the curve (raw and its smoothed copy). Returns 0 when out of memory. */
int avm_fit_drawn_reverse(AvmFitDrawnCurve* d);
/* Releases d's arrays. */
void avm_fit_drawn_free(AvmFitDrawnCurve* d);
/* Boundary partner at arc length s of the smoothed copy (the point of sm there, brought near the
 * drawn polyline when it zig-zags). */
void avm_fit_drawn_eval(const AvmFitDrawnCurve* d, double s, double out[3]);

/* ---- anchors (avm_fit_anchors.c) and boundary partners (avm_fit_partners.c) ---- */

/* Target landmark positions H0 H1 H2 C01 C12 C20 (canonical order), given or derived. */
typedef struct AvmFitAnchors {
  double point[AVM_VALVE_LANDMARK_COUNT][3];
  int given[AVM_VALVE_LANDMARK_COUNT];
  double axis[3];   /* unit valve axis, inflow -> outflow */
  double centre[3]; /* inflow rim centroid */
} AvmFitAnchors;

/* Landmarks of the target: the given ones, the rest derived from the curves. */
AvmStatus avm_fit_target_anchors(AvmContext* ctx, const AvmFitTargets* t, AvmFitAnchors* anchors);

/* Boundary partners: fills s->y for every node of every polyline node set (role POLYLINE)
 * by anchored arc-length correspondence, and sets roles. Side nodes are set by
 * avm_fit_place_sides(). */
AvmStatus avm_fit_boundary_partners(AvmFitState* s, const AvmQuadMesh* templ, const AvmFitTargets* t,
                                    const AvmFitAnchors* anchors);

/* Side columns: y of side nodes = template side displaced by the linear interpolation of its
 * end nodes' displacements, projected onto the leaflet surface; also sets x there. */
void avm_fit_place_sides(AvmFitState* s, const AvmQuadMesh* templ, const double* x_affine);

/* ---- grading lines (avm_fit_lines.c) ---- */

/* Grading-term triples (s->comp_lines): consecutive nodes along each leaflet grid column,
 * built after the roles are set; triples of three fixed nodes are left out, and a leaflet
 * without a grid in the template gets none. Fails on a grid inconsistent with the mesh. */
AvmStatus avm_fit_build_lines(AvmFitState* s, const AvmQuadMesh* templ);

#ifdef __cplusplus
}
#endif
#endif
