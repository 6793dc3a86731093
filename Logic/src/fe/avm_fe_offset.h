/* Private: the solid offset's working state, its settings and its steps, shared by
 * avm_fe_offset.c (driver, thickness), avm_fe_normals.c (directions) and avm_fe_untangle.c
 * (bounded tangent-plane moves). The algorithm and its guarantees are in avm_fe.h. */
#ifndef AVM_FE_OFFSET_H
#define AVM_FE_OFFSET_H

#include "avm_fe_internal.h"

/* ---- Settings, each with its reason (one place; avm_fe.h states the contract). ---- */

/* Direction repair (step 1) works on the columns whose thin-limit Jacobian (corner sine about the
 * direction) is below this: a valid fit has corner angles in [30, 150] deg (sine >= 0.5), so 0.2
 * leaves room for tilt. */
#define AVM_FE_DIRECTION_FLOOR 0.2
/* Bisection steps of a direction's turn towards its node's optimal direction (2^-30 of the arc). */
#define AVM_FE_TURN_STEPS 30
/* A turned direction aims this far above the floor, so that the next smoothing keeps it. */
#define AVM_FE_TURN_MARGIN 0.05
/* Untwisting adds this times the quad normal to each of its nodes' directions per round. */
#define AVM_FE_UNTWIST_STEP 0.2
/* Rounds of direction repair (turning, untwisting) over the columns still below the floor. */
#define AVM_FE_REPAIR_ROUNDS 20
/* The thin limit of a column: its hexes with every thickness times this (the Jacobian's
 * t -> 0 limit, set by the surface and the directions alone). */
#define AVM_FE_THIN_LIMIT_SCALE 1e-3
/* The smooth normal a node blends towards averages the surface over this times the nominal
 * thickness of its component: the solid's far face lies one thickness away, so creases narrower
 * than that must not steer the columns (on a crease's concave side they would cross). */
#define AVM_FE_NORMAL_RADIUS 1.0
/* Bisection steps of a node's blend weight (2^-20), and rounds in which a column that twists
 * in the thin limit halves its nodes' blend weights (the last round sets them to 0). */
#define AVM_FE_BLEND_STEPS 20
#define AVM_FE_BLEND_ROUNDS 8
/* A node blends towards its smooth normal as far as every corner keeps a sine of at least this
 * about the blend (or half its cone centre's, if lower), and a column halves its nodes' weights
 * only where its thin limit falls below it (or half its safe value): ten times the level a column
 * is accepted at (AVM_FE_JACOBIAN_ACCEPT). What lets a solid keep its thickness is a direction
 * field that is smooth at the scale of the thickness (the columns' far faces then stay apart);
 * a thin-limit quality margin bought by following wrinkles narrower than the thickness costs the
 * thickness instead. On the fold-free stress fits (results/fe.md), any value from 0.002 to 0.02
 * gave the same thinning; 0.1 (the thickness step's target, used before) thinned 35-98 nodes
 * below 50 % on fits where the smooth field thins none. */
#define AVM_FE_BLEND_FLOOR 0.01
/* The direction search keeps every corner's sine about a searched direction at least this. */
#define AVM_FE_SEARCH_FLOOR 0.05

/* Blend weights are graded: they change by at most 1 over this many nominal thicknesses along
 * the surface (see avm_fe_blend.c). */
#define AVM_FE_BLEND_GRADE 1.0
/* Sweeps of the direction search, and rounds of search then thinning again, where thinning to
 * the floor is not enough (avm_fe_search_directions). */
#define AVM_FE_SEARCH_SWEEPS 8
#define AVM_FE_SEARCH_ROUNDS 4
/* Thinning is graded: a node's thickness exceeds a neighbour's by at most this many mm per mm
 * of the edge between them, so a thinned patch tapers instead of stepping (a step tilts the far
 * face of the columns next to it). */
#define AVM_FE_THICKNESS_GRADE 2.0
#define AVM_FE_GRADE_PASSES 64
/* A column is valid when its scaled Jacobian at every solver point exceeds this; below it
 * a solver's determinant is at the level of rounding for sub-millimetre elements. */
#define AVM_FE_JACOBIAN_ACCEPT 1e-3
/* What a column's hexes aim for at full thickness: this, or half their thin limit where
 * that is lower (a column cannot beat its surface); thinning starts below it. */
#define AVM_FE_JACOBIAN_TARGET 0.1
/* Thinning never goes below this fraction of the nominal thickness (the contract's floor);
 * a column that needs less fails with its element named. */
#define AVM_FE_MIN_THICKNESS_FRACTION 0.2
/* Passes of column thinning (each sets every failing column to the largest thickness that
 * meets its target, found by bisection in this many steps). */
#define AVM_FE_THINNING_PASSES 30
#define AVM_FE_BISECTION_STEPS 12
/* Rounds of bounded untangling (tangent-plane Chebyshev-centre moves) of tangled columns. */
#define AVM_FE_UNTANGLE_ROUNDS 40
/* ... stopping after this many rounds without fewer folded columns (the 0.1 mm bound is reached). */
#define AVM_FE_UNTANGLE_STALL 6

/* Working state of one solid offset. */
typedef struct AvmFeOffset {
  size_t nv, nq;
  int layers;
  const int32_t* q;         /* surface quads, 4 ids each */
  const int32_t* node_comp; /* component per node */
  double* x;                /* the surface the solid grows from: the input, moved <= AVM_FE_MAX_SURFACE_MOVE */
  const double* x0;         /* the input surface */
  double* dir;              /* unit offset direction per node */
  double* t;                /* applied thickness per node */
  double nominal[AVM_COMPONENT_COUNT];
  const unsigned char* fixed; /* 2: landmark (never moved); 1: node set member; 0: free */
  int32_t* inc_start;       /* node i's incidences inc[inc_start[i] .. inc_start[i+1]) = 4 * quad + corner */
  int32_t* inc;
} AvmFeOffset;

/* Normalises a in place; 0 when it has no direction (length <= 1e-12 or not finite). */
int avm_fe_unit3(double a[3]);

/* Corner margins are avm_quad_corner_sine (core/avm_quad_metrics.h): the corner sine about a
 * direction, the t -> 0 limit of the hex corner Jacobian of a column grown along it. */
/* Smallest corner margin of node i with direction dir over its incident corners. */
double avm_fe_node_margin(const AvmFeOffset* s, size_t i, const double* dir);
/* Smallest corner margin of all corners of the quads around node i (their own directions). */
double avm_fe_local_margin(const AvmFeOffset* s, size_t i);

/* Hex (layer l of column c) with thickness scale times the applied one, into x (8 x 3). */
void avm_fe_offset_hex(const AvmFeOffset* s, size_t c, int l, double scale, double x[24]);
/* Smallest scaled Jacobian at the solver points (avm_fe_hex_jacobian) over the layers of
 * column c with thickness scale times the applied one. */
double avm_fe_column_jacobian(const AvmFeOffset* s, size_t c, double scale);

/* Step 1, safe directions: every node's cone centre (the direction that maximises its smallest
 * corner sine; the area-weighted normal where no direction clears every corner), then repaired
 * where a column's thin limit is below AVM_FE_DIRECTION_FLOOR (turned towards the worst
 * corner, untwisted towards the quad normal; never making a node's corners worse).
 * Fills the report's direction fields. Fails (AVM_ERR_NUMERIC, naming the node) when a
 * normal vanishes. scratch: 3 * nv doubles; mark: nv bytes. */
AvmStatus avm_fe_offset_directions(AvmContext* ctx, AvmFeOffset* s, AvmFeSolidReport* rep, double* scratch,
                                   unsigned char* mark);
/* Largest angle (deg) between a node's direction and its area-weighted normal. scratch: 3 * nv. */
double avm_fe_offset_max_tilt_deg(const AvmFeOffset* s, double* scratch);
/* Directions repair of the nodes of columns whose thin limit is below floor (one round). */
void avm_fe_repair_directions(AvmFeOffset* s, double floor, unsigned char* mark);
/* Marks the nodes of columns whose thin-limit Jacobian is below floor; returns how many columns. */
size_t avm_fe_mark_thin_failures(const AvmFeOffset* s, double floor, unsigned char* mark);

/* Step 2, only where step 1 leaves a column folded however thin (the surface itself is
 * tangled there): the free nodes (not landmarks) of those columns move in their tangent plane
 * to the Chebyshev centre of the region where their corners are valid, never farther than
 * AVM_FE_MAX_SURFACE_MOVE from the input, for AVM_FE_UNTANGLE_ROUNDS rounds. Returns the
 * columns still folded. mark, scratch: 2 * nv bytes. */
size_t avm_fe_untangle(AvmFeOffset* s, unsigned char* mark);

/* Step 3, final directions: every node's direction moves from its safe direction (step 1) as far
 * towards its smooth normal (the surface's vector areas within AVM_FE_NORMAL_RADIUS thicknesses,
 * compact kernel) as its corners stay above min(AVM_FE_BLEND_FLOOR, half the safe margin);
 * the weights are graded (AVM_FE_BLEND_GRADE), and a column whose thin limit then falls below
 * min(AVM_FE_BLEND_FLOOR, half its safe value) halves its nodes' weights (AVM_FE_BLEND_ROUNDS). Counts the nodes
 * short of their smooth normal in the report, and the corners whose sine about their node's smooth
 * normal is not positive (the surface doubles back at the scale of the thickness there). */
AvmStatus avm_fe_blend_directions(AvmContext* ctx, AvmFeOffset* s, AvmFeSolidReport* rep);

/* Step 4's fallback where a column stays below its target at the thickness floor: each node with
 * mark[i] tilts its direction by decreasing steps (tan 0.35 .. 0.02) about two tangent axes
 * while that raises the smallest solver-point Jacobian of its columns at their applied thickness
 * (a direct search, Hooke and Jeeves' pattern search on one node at a time), keeping every
 * corner's sine >= AVM_FE_SEARCH_FLOOR; AVM_FE_SEARCH_SWEEPS sweeps. */
void avm_fe_search_directions(AvmFeOffset* s, const unsigned char* mark);

#endif
