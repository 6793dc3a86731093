/* Template fitting: Algorithm 1 ("Template-Fitting Remeshing") of Qian, Chen, Gong, Sun, Liu and
 * Liang, "Shape Deformation Networks for Automated Aortic Valve Finite Element Meshing from 3D CT
 * Images" (SPIE Medical Imaging). Deforms the structured quad template (avm_template.h) onto one patient's
 * four target surfaces (wall, leaflet0..2), with every template boundary node set driven
 * onto its target boundary polyline, and keeps the template's topology, component ids,
 * node sets, landmarks and grids: node i of every fitted mesh is node i of the template.
 *
 * The stages (X = node positions, S_c = target surface of component c; 1-5 are the paper's, 6
 * is ours):
 *   1 affine     X <- A X0 + t, the 12 parameters of (A, t) minimise
 *                sum_i |A x_i + t - y_i|^2 over boundary correspondences (template boundary
 *                node i <-> its arc-length partner y_i on the target polyline) and landmark
 *                pairs (weight landmark_weight); Ceres, dense QR.
 *   2 smoothing  boundary nodes placed on their polyline partners; the interior displacement
 *                field D = X - X_affine is Laplacian-smoothed with the boundary fixed
 *                (Gauss-Seidel sweeps of D_i <- mean_{j in N(i)} D_j): the affine template
 *                follows its new boundary without kinks. With place_template the interior is
 *                placed instead through a chart of each target surface (a Tutte embedding, where
 *                the template's grid is valid by construction; fit/avm_fit_place.c says how),
 *                that smoothed layout being the fallback node by node and per component, and
 *                avm_fit_run_report() saying what was placed, what fell back and why. Then, with
 *                adapt_wall_rows, the wall
 *                adapts to the valve's proportions: every wall column's nodes between the inflow
 *                rim and the attachment row, and between it and the outflow rim, are put on the
 *                wall's target under the chord between the column's end nodes (so a column cannot
 *                fold back however thin its band) and spaced evenly by arc length; that layout
 *                is the wall's reference of the aspect term, and of the angle term where a band's
 *                rows are flatter than half the column's width (topology and node ids
 *                unchanged). With adapt_leaflet_rows (the default) the leaflets' stage-2 layout,
 *                the template's rows between the valve's own attachment line, free edge and
 *                sides, is their reference of the shape terms instead of the template's
 *                proportions (a leaflet narrower or wider than the template's near a commissure
 *                otherwise gets its rows squeezed there).
 *   3 boundary-constrained optimisation of X (Ceres, sparse, one problem per component):
 *                L = L_chamfer + a_mc L_mc + a_flat L_flat + a_ar L_ar + a_ang L_ang
 *                    + a_grad L_grad + a_b sum_{boundary i} |x_i - y_i|^2
 *                in rounds: closest points on S_c are recomputed each round (ICP style).
 *   4 interior relaxation: the same objective without L_grad, boundary nodes fixed on their
 *                polylines.
 *   5 final projection: rounds of tangential relaxation (umbrella step in the tangent plane
 *                of the mesh normal) each followed by a projection of every non-polyline
 *                node onto S_c along its mesh normal (nearest line hit; closest point when
 *                the line misses or the hit is farther than 2 d + 0.5 mm, d the closest-point
 *                distance), so nodes move across the surface and keep their tangential order
 *                on rough surfaces; then a local repair of every quad whose scaled Jacobian
 *                (about its own normal, and about its stage-4 normal) is below 0.1: its
 *                nodes are moved to better candidate points on S_c (projections of points
 *                towards the neighbour mean and of a tangential search); a quad still
 *                inverted after that gets each of its nodes tried at the points of S_c under
 *                its path back to its stage-4 position (closest points and line projections
 *                of x + f (x_ref - x), f = 1/32 .. 1): the first that makes its quads valid,
 *                else the best; when none does, a wider tangential search (8 radii, 16
 *                directions) and then a search of its neighbours follow, so every node stays
 *                on S_c; then an angle repair: the nodes of every quad whose smallest corner angle
 *                (Verdict's minimum angle) is below 31 degrees are moved, by the same
 *                candidate search on S_c, to the candidate that most raises the smallest
 *                score min(min angle, asin(scaled Jacobian) + 15 deg) of their quads while
 *                every quad stays valid. The quads stage 5 leaves inverted are what stage 6
 *                starts from (the fit's quality report lists what is left at the end).
 *   corner barrier (corner_barrier, ours): stages 3, 4 and 5 keep every corner that is valid when
 *                each starts valid (the fold definition below: sine about the node's area-weighted
 *                normal and about the quad's own normal >= AVM_FIT_FOLD_MARGIN). Guaranteed: no
 *                iterate stage 3 or 4 keeps or reports, and no node move of stage 5, makes such a
 *                corner invalid. Stages 3 and 4 run Ceres one iteration at a time; after each, the
 *                nodes whose move would invalidate one are pulled back halfway towards where the
 *                iteration started, again while one is invalid (all the way after 7 halvings, where
 *                they were valid). Stage 3 holds the boundary nodes on their partners (where stage
 *                2 put them), stage 4 needs no fold safeguard. In stage 5 each node moves towards
 *                its relaxed-and-projected target only as far as the barrier allows (bisection of
 *                the step), every repair candidate must keep the corners valid too, and a node left
 *                off its surface tries again in passes (the rest of its projection; a half step in
 *                its tangent plane towards its neighbours' mean, then its projection, kept when it
 *                ends nearer the surface), then takes the best candidate point on the surface that keeps
 *                them (or stays off it: stage 6 moves it onto the surface as far as validity allows
 *                and the fit's report lists the nodes left off). Not guaranteed: that every node
 *                reaches its surface, nor anything about corners that were invalid when the stage
 *                started (they do not block the solve; each stage's opening and closing progress
 *                reports count them).
 *   6 quality    Gauss-Seidel sweeps (at most quality_sweeps) over the interior nodes that
 *                have an invalid corner or a corner angle outside [30, 150] degrees in their
 *                neighbourhood (the corners of every node of their quads): the node moves in the
 *                tangent plane of S_c along the descent direction of the neighbourhood's measure
 *                sum (|a|/|b| + |b|/|a|) / 2 / h(sigma - m) over its corners (a, b the corner's
 *                edges, sigma the corner's validity margin: the smaller of its sine about its node's
 *                area-weighted normal and about the quad's own normal; m = AVM_FIT_FOLD_MARGIN;
 *                Knupp's condition number of the corner with a barrier at the margin), then back
 *                onto S_c (closest point), with a halving line search. h(t) = (t + sqrt(t^2 +
 *                4 d^2)) / 2 is Escobar et al.'s regularisation (d = 0.05 where the neighbourhood
 *                has an invalid corner, so folded corners are untangled; 1e-4 elsewhere). A move
 *                is accepted only when the measure drops, every valid corner of the neighbourhood
 *                stays valid, no corner turns over against its quad's normal and, where corners
 *                are invalid, the smallest margin does not drop: the count of invalid corners
 *                never grows, and a mesh that enters the stage valid leaves it valid. Where the
 *                line search finds no step, a node off S_c (stage 5's corner barrier may leave some)
 *                takes the best of the points of S_c sampled on rings around its closest point that
 *                pass the same test, else the largest passing step towards it; a node on S_c whose
 *                neighbourhood has an invalid corner takes the sampled point that raises the
 *                neighbourhood's smallest margin most (a max-min untangling). The stage's opening
 *                and closing reports count the invalid corners, those made invalid (0) and the
 *                nodes still off S_c. With
 *                quality_boundary, boundary nodes slide along their target curves as given (1-D
 *                arc-length parameter: a node that moves lies on its curve) and leaflet side-column
 *                nodes move on their leaflet, by the same rule; landmarks, the end nodes of open
 *                curves and nodes on two curves stay. With quality_untangle, where a corner is
 *                still invalid, the free nodes of a patch around it (2, then 4 quad rings) descend
 *                the measure jointly without the per-move rule, and the patch is kept only when its
 *                invalid corners fall, no valid corner of the patch or of the ring around it turns
 *                invalid, and no more quads are inverted or outside the angle bar; then the sweeps
 *                run again. With quality_aspect, nodes with a quad whose aspect ratio is above
 *                AVM_FIT_ASPECT_MEDIAN take part in the sweeps too (the same measure and rule).
 *                The fit works on the target curves in a canonical order (a loop from its
 *                lexicographically smallest point, an open curve from its smaller end), so the
 *                result is the same bit for bit whichever way a curve was drawn and wherever a
 *                loop starts.
 *
 * The loss terms (each is a sum of squared residuals r; Ceres minimises 1/2 sum r^2):
 *   chamfer (paper eq. 3, first half, point-to-surface form)
 *     r_i = sqrt(w_c) * [ n_i . (x_i - c_i) ;  tangential_fraction * (x_i - c_i) ]
 *     c_i = closest point of S_c to x_i, n_i its triangle normal (frozen within a round).
 *   smoothness, umbrella / mean-curvature (paper eq. 1, L_mc)
 *     r_i = sqrt(a_mc) * (1/|N(i)|) sum_{j in N(i)} (v_j - v_i)        (3 residuals / node)
 *   flatness, quad planarity: distance between the quad's two diagonals
 *     r_q = sqrt(a_flat) * 1/2 (x0 - x1 + x2 - x3) . n^,  n^ = (x2-x0) x (x3-x1) / |...|
 *     acceptable: 0 (planar); in mm.
 *   aspect ratio, relative to the template quad (dimensionless)
 *     r_q = sqrt(a_ar) * (s_u - s_v) / (s_u + s_v),  s_u = (|e01| + |e32|) / (|e01|0 + |e32|0),
 *     s_v = (|e12| + |e03|) / (|e12|0 + |e03|0)  (0 = stretched like the template: 0 .. 0.2 good),
 *     times h_q (below)
 *   corner angle, relative to the template quad, on the unit circle (a fold is penalised)
 *     r_qk = sqrt(a_ang) h_q [cos theta_k - cos theta_k0 ; sin theta_k - sin theta_k0],
 *     theta_k the angle at corner k, sine signed about the quad normal of the round
 *     (8 residuals / quad; 0 = template angles, which are near 90 degrees)
 *   grading along the leaflet columns, relative to the template (not in the paper; stage 3)
 *     r_abc = sqrt(a_grad) sqrt(l_ab0 l_bc0) [1/2 log((|c-b|^2 + e) / (|b-a|^2 + e)) - its template
 *     value], a-b-c consecutive nodes of a leaflet grid column (attachment to free edge),
 *     l0 template edge lengths, e = 1e-6 l_ab0 l_bc0. The aspect and angle residuals are
 *     bounded, so one row could take a commissure's whole shear at bounded cost (the row at the
 *     free edge grew to 10x its share); this log term is not, so the shear is spread.
 *   h_q = sqrt(template quad area) scales the two dimensionless terms (aspect, angle) so
 *   that their stiffness per mm of motion is the same in thin and wide cells.
 *   "The template" of the aspect, angle and grading terms is the reference layout: the template
 *   itself, or where adapted (adapt_leaflet_rows, adapt_wall_rows) the stage-2 layout; the areas
 *   h_q and lengths l0 are taken from the same layout.
 *   The umbrella term acts on the displacement from the stage-2 layout:
 *     r_i = sqrt(a_mc) [(1/|N(i)|) sum_j (v_j - v_i) - U_i], U_i its stage-2 value.
 * Safeguard (without corner_barrier): a quad that stage 4 folds (corner sine < sin 10 deg) gets
 * its interior nodes back from before that stage; stage 5 has its own repair (above).
 *
 * Correspondence rules (stage 1 and 3): each boundary node set is mapped onto its target
 * curve (avm_template_target_curve()) by normalised arc length, piecewise between anchors:
 *   leaflet{k}_attachment and wall_attachment{k}: anchored at both commissures and hinge H_k
 *     (so the leaflet's and the wall's attachment lines lie on the same target curve);
 *   leaflet{k}_free_edge: anchored at the two commissures;
 *   wall_inflow / wall_outflow (closed): anchored at the angular positions of C20, C01, C12;
 *   leaflet{k}_side_start / _end: linear interpolation between their two end nodes.
 * Curves may be drawn in either direction and with any number of points: orientation is
 * decided from the landmarks (given or derived) and curves are resampled by arc length.
 * Missing landmarks are derived: commissures = shared endpoints of adjacent attachment
 * curves, hinge H_k = lowest point of attachment curve k along the valve axis (inflow rim
 * centroid -> outflow rim centroid).
 */
#ifndef AVM_FIT_H
#define AVM_FIT_H

#include "avm_geometry.h"

#ifdef __cplusplus
extern "C" {
#endif

/* --------------------------------------------------------------- parameters */

/* Iteration counts, weights and tolerances of the six stages (Algorithm 1's five and the quality
 * stage). avm_fit_params_default()
 * is the one place the defaults live; each field says its default and meaning. */
typedef struct AvmFitParams {
  /* stage 1 */
  int32_t affine_iterations;      /* 20: Ceres iterations of the 12-parameter affine (n0) */
  double landmark_weight;         /* 10: weight of a landmark pair vs. one boundary pair */
  /* stage 2 */
  int32_t smoothing_sweeps;       /* 150: Gauss-Seidel sweeps of the displacement Laplacian (n1) */
  int32_t adapt_wall_rows;        /* 0: the template's own shapes are the reference of the wall's aspect
                                     and angle terms; 1: after stage 2 every wall column's nodes between
                                     the inflow rim and the attachment row, and between it and the outflow
                                     rim, are put on the wall's target under the chord between the
                                     column's end nodes and spaced evenly by arc length, and that layout is
                                     the wall's reference of the aspect term, and of the angle term in
                                     bands whose rows are flatter than half their column's width (the
                                     template's corners elsewhere). Off by default: on 16 stress fits it
                                     folded 18 % fewer quads (32 % fewer with the hinge 0-2 mm above the
                                     rim) but left fewer fits with every median aspect ratio <= 1.5 (7 ->
                                     3) and took 16 % longer (results/fit_stress.md) */
  int32_t adapt_leaflet_rows;     /* 1: the leaflets' stage-2 layout (the template's rows and columns
                                     between the valve's own attachment line, free edge and sides) is
                                     the reference of their aspect, angle and grading terms; 0: the
                                     template's own shapes are. On by default: on 20 stress fits it
                                     folded 30 % fewer quads (fewer in 13, more in 1), 48 -> 32
                                     inverted, mean angle share 0.9565 -> 0.9603, as many fits with
                                     every median aspect <= 1.5 (results/fit_stress.md) */
  int32_t place_template;         /* 0: stage 2 as above (boundary on its partners, interior displacement
                                     smoothed); 1: the nodes are placed through a chart of each target
                                     surface instead (a Tutte embedding with mean-value weights, wall on a
                                     flat cylinder, leaflets on a square whose sides are the attachment
                                     line, the free edge and the two commissural sides, each by arc
                                     length) where the template's grid is valid
                                     by construction, and mapped onto the surface by barycentric
                                     interpolation; corners the map's distortion leaves invalid fall back
                                     node by node to the old layout, a surface that cannot be charted
                                     (non-manifold) to the old stage 2, and avm_fit_run_report says so */
  /* stage 3 */
  int32_t boundary_rounds;        /* 4: closest-point rounds of stage 3 (n2 = rounds x iterations) */
  int32_t boundary_iterations;    /* 4: Ceres LM iterations per round */
  double boundary_weight;         /* 100: a_b, pull of boundary nodes to their polyline partners */
  /* stage 4 */
  int32_t relax_rounds;           /* 1: closest-point rounds of stage 4 (n3 = rounds x iterations);
                                     more rounds folded thin wall rows near the hinges in our tests */
  int32_t relax_iterations;       /* 2: Ceres LM iterations per round */
  /* loss weights, stages 3 and 4 */
  double chamfer_weight;          /* 1: w_c, point-to-surface term */
  double chamfer_tangential;      /* 0.1: tangential fraction of the chamfer residual */
  double smoothness_weight;       /* 0.05: a_mc, umbrella / mean curvature (eq. 1) */
  double flatness_weight;         /* 0.1: a_flat, quad planarity */
  double aspect_weight;           /* 0.5: a_ar, aspect ratio relative to the template (mm^2) */
  double angle_weight;            /* 0.5: a_ang, corner angles relative to the template (mm^2) */
  double grading_weight;          /* 0.5: a_grad, log ratio of consecutive edge lengths along each leaflet
                                     column (attachment to free edge) relative to the template (mm^2),
                                     stage 3 only. Not in the paper: without it the bounded aspect and
                                     angle terms let the row at the free edge take a commissure's whole
                                     shear; in stage 4 it folded quads beside hand-drawn curves */
  /* stages 3-5 */
  int32_t corner_barrier;         /* 0: stages 3-5 as Algorithm 1 has them (stage 4 with its fold
                                     safeguard); 1: they keep every corner that is valid when each starts
                                     valid (the fold definition; "corner barrier" above): no Ceres iterate
                                     of stage 3 or 4 and no node move of stage 5 makes one invalid. Corners
                                     invalid when a stage starts are not covered, only counted (progress
                                     reports). Off by default: on 20 noise-free stress fits it lost no
                                     valid corner (8674 without it) and left 87 % fewer folded quads, but
                                     15 -> 56 inverted, interior nodes off their surface in 16 of 20 fits
                                     (up to 1.24 mm), median Hausdorff 0.656 -> 0.781 mm
                                     (results/fit_stress.md) */
  /* stage 5 */
  int32_t projection_rounds;      /* 8: relaxation + projection rounds */
  double projection_relaxation;   /* 0.5: step of the tangential umbrella move, 0..1 */
  /* stage 6 */
  int32_t quality_sweeps;         /* 12: Gauss-Seidel sweeps of the quality stage at most (it stops
                                     earlier when a sweep moves no node); 0: no quality stage */
  int32_t quality_boundary;       /* 1 (default): the quality stage also slides boundary nodes along
                                     their target curves (not landmarks, curve ends or nodes on two
                                     curves) and moves leaflet side-column nodes on their leaflet;
                                     0: it moves interior nodes only */
  int32_t quality_untangle;       /* 1: where a corner is still invalid after the sweeps, the quality
                                     stage untangles patches around it (all their free nodes jointly,
                                     kept only when invalid corners fall and none turns invalid) and
                                     sweeps again; 0: sweeps only */
  int32_t quality_target_normal;  /* 0 (default): the mesh's own node normals only; 1: the quality stage also keeps every corner's sine about its target
                                     surface's normal at the node (a physical-space reference that folded
                                     quads cannot tilt) at or above the fold margin, and untangles
                                     against it (measured: no fewer folds, slower) */
  int32_t quality_aspect;         /* 1: the quality stage also works on nodes with a quad whose aspect
                                     ratio (Verdict's) is above AVM_FIT_ASPECT_MEDIAN, lowering the
                                     corners' condition numbers there under the same guarantee;
                                     0: only where a corner is invalid or outside the angle bar */
  /* input checks */
  double max_curve_distance;      /* 3 mm: a curve whose mean distance to its surface exceeds
                                     this is contradictory input (AVM_ERR_FORMAT) */
  int32_t num_threads;            /* 2: threads of stages 3, 4 and 6 (components solved side by
                                     side, each single-threaded; 1: one after another, same result) */
} AvmFitParams;

/* Fill params with the defaults documented above. */
AVM_API void avm_fit_params_default(AvmFitParams* params);

/* Check ranges (counts >= 0, weights >= 0 and finite, ...); fails naming the bad field. */
AVM_API AvmStatus avm_fit_params_validate(AvmContext* ctx, const AvmFitParams* params);

/* ------------------------------------------------------------------ targets */

/* The target curves, in canonical order; names are case-folder file stems. */
enum {
  AVM_FIT_CURVE_WALL_INFLOW = 0,
  AVM_FIT_CURVE_WALL_OUTFLOW = 1,
  AVM_FIT_CURVE_ATTACHMENT0 = 2, /* leaflet{k}_attachment = 2 + k */
  AVM_FIT_CURVE_FREE_EDGE0 = 5,  /* leaflet{k}_free_edge = 5 + k */
  AVM_FIT_CURVE_COUNT = 8
};

/* Name of target curve index ("wall_inflow", "leaflet1_free_edge", ...), NULL out of range. */
AVM_API const char* avm_fit_curve_name(int index);

/* Index of a curve name, -1 when unknown. */
AVM_API int avm_fit_curve_index(const char* name);

/* A patient's fitting targets. The struct owns every non-NULL member; free with
 * avm_fit_targets_destroy(). Members may be set by the caller (ownership passes). */
typedef struct AvmFitTargets {
  AvmSurface* surfaces[AVM_COMPONENT_COUNT]; /* by component id: wall, leaflet0..2 */
  AvmPolyline* curves[AVM_FIT_CURVE_COUNT];  /* by AVM_FIT_CURVE_* index */
  AvmLandmarks* landmarks;                   /* optional: H0 H1 H2 C01 C12 C20, any subset */
  char source[512];                          /* where they came from (messages), may be "" */
} AvmFitTargets;

/* Allocate empty targets (all members NULL); NULL when out of memory. */
AVM_API AvmFitTargets* avm_fit_targets_create(AvmContext* ctx);

/* Destroy targets and every member; NULL is allowed. */
AVM_API void avm_fit_targets_destroy(AvmFitTargets* targets);

/* Read a case folder: wall.vtp leaflet0.vtp leaflet1.vtp leaflet2.vtp, the eight curves
 * <name>.mrk.json (avm_fit_curve_name()), and landmarks.mrk.json when present. A missing
 * or unreadable file fails with a message naming it and the component or curve. */
AVM_API AvmStatus avm_fit_load_case(AvmContext* ctx, const char* case_dir, AvmFitTargets** out);

/* Check targets are complete and consistent before fitting: all four surfaces and eight
 * curves present, curves not degenerate (length > 1 mm, open curves open, rims closed),
 * every curve within params->max_curve_distance (mean) of its surface(s), landmark labels
 * valid. Fails with AVM_ERR_FORMAT (or INVALID_ARGUMENT for missing members) naming the
 * fault. avm_fit_run() calls it. */
AVM_API AvmStatus avm_fit_check_targets(AvmContext* ctx, const AvmFitTargets* targets, const AvmFitParams* params);

/* ----------------------------------------------------------------- progress */

/* Stages of avm_fit_run(). */
enum { AVM_FIT_STAGE_AFFINE = 1, AVM_FIT_STAGE_SMOOTHING = 2, AVM_FIT_STAGE_BOUNDARY = 3,
       AVM_FIT_STAGE_RELAXATION = 4, AVM_FIT_STAGE_PROJECTION = 5, AVM_FIT_STAGE_QUALITY = 6,
       AVM_FIT_STAGE_COUNT = 6 };

/* Name of a stage ("affine", "smoothing", "boundary", "relaxation", "projection", "quality"). */
AVM_API const char* avm_fit_stage_name(int stage);

/* One progress report. Cost terms are the current values of the stage's objective terms
 * (sum of squared residuals with weights; terms a stage does not use are 0). */
typedef struct AvmFitProgress {
  int32_t stage;               /* 1..5 */
  const char* stage_name;      /* avm_fit_stage_name(stage) */
  int32_t iteration;           /* strictly increasing over the whole run, from 0 */
  int32_t stage_iteration;     /* iteration within the stage */
  int32_t component;           /* component being solved, -1 when all */
  double fraction;             /* overall progress estimate 0..1 */
  double cost_total;
  double cost_chamfer;
  double cost_smoothness;
  double cost_flatness;
  double cost_aspect;
  double cost_angle;
  double cost_grading;
  double cost_boundary;
  double mean_distance;        /* mean node-to-target distance when known, else -1 (mm) */
  size_t node_count;
  const double* points;        /* 3*node_count current positions; valid only during the call */
  /* Corner validity (the fold definition, AVM_FIT_FOLD_MARGIN) in the reports that open and close
   * stages 3, 4, 5 and 6 (component -1); -1 in every other report. */
  int64_t invalid_corners;     /* corners invalid at this point */
  int64_t corners_lost;        /* closing reports: corners valid when the stage opened and invalid now
                                  (0 by construction with corner_barrier) */
  int64_t steps_tried;         /* closing reports of stages 3 and 4: Ceres steps tried */
  int64_t steps_rejected;      /* ... and rejected (by the corner barrier or the trust region) */
  int64_t unreached_nodes;     /* closing report of stage 5: nodes its barrier left off their surface;
                                  of stage 6: nodes that move on their surface and are still off it */
  int64_t nodes_pulled_back;   /* closing reports of stages 3 and 4 with corner_barrier: node moves the
                                  barrier pulled back, summed over the Ceres iterations */
} AvmFitProgress;

/* What stage 2's placement (place_template) did, per component (AVM_COMPONENT_*). */
typedef struct AvmFitPlaceReport {
  int32_t placed[AVM_COMPONENT_COUNT];          /* 1: the nodes come from the chart (but fallback nodes);
                                                   0: the old stage 2's layout, reason says why */
  char reason[AVM_COMPONENT_COUNT][160];        /* empty when placed */
  int32_t holes_filled[AVM_COMPONENT_COUNT];    /* boundary loops of the target closed by a fan */
  int32_t island_triangles[AVM_COMPONENT_COUNT]; /* target triangles not connected to the main piece */
  size_t invalid_corners[AVM_COMPONENT_COUNT];  /* corners below the fold margin (0.05, the corner sine about
                                                   its node normal) after stage 2 */
  size_t invalid_corners_old[AVM_COMPONENT_COUNT]; /* the same for the old stage 2's layout */
  size_t fallback_nodes[AVM_COMPONENT_COUNT];   /* nodes put back to the old layout */
  double seconds;                               /* time of the placement */
  int32_t flat_columns;                         /* wall columns whose band between the inflow rim and the
                                                   crown, or the crown and the outflow rim, has no height
                                                   (end nodes' partners within AVM_FIT_FLAT_BAND_MM): their
                                                   band's quads cannot be valid, whatever stage 2 does */
  char flat_where[200];                         /* the first of them: band, column, rows, LPS, why; "" when none */
} AvmFitPlaceReport;

/* Height (mm) below which a wall band's column counts as having none (AvmFitPlaceReport.flat_columns). */
#define AVM_FIT_FLAT_BAND_MM 1e-3

/* Progress callback: return 0 to continue, non-zero to cancel the fit. */
typedef int (*AvmFitProgressFn)(void* user, const AvmFitProgress* progress);

/* ---------------------------------------------------------------------- run */

/* Fit templ onto targets (Algorithm 1). params NULL means defaults; progress may be NULL.
 * On success *out is a new mesh (topology, component ids, node sets, landmarks and grids
 * of templ; fitted positions). When the callback cancels, returns AVM_ERR_CANCELLED and
 * *out holds the last consistent (finite, untangled by construction) state. Bad or
 * contradictory targets fail before any work with a message (see avm_fit_check_targets).
 * templ must carry the template's node sets and landmarks (avm_template_generate() or a
 * .vtp written by avm_quadmesh_write()). The result is not guaranteed to be a valid FE surface
 * on every input: check it with avm_fit_quality() (the avm fit command does, and says which
 * quads fail, where and why). */
AVM_API AvmStatus avm_fit_run(AvmContext* ctx, const AvmQuadMesh* templ, const AvmFitTargets* targets,
                              const AvmFitParams* params, AvmFitProgressFn progress, void* user,
                              AvmQuadMesh** out);

/* avm_fit_run() that also fills *place (may be NULL) with what stage 2's placement did (all zero
 * and empty reasons when params->place_template is 0). */
AVM_API AvmStatus avm_fit_run_report(AvmContext* ctx, const AvmQuadMesh* templ, const AvmFitTargets* targets,
                                     const AvmFitParams* params, AvmFitProgressFn progress, void* user, AvmQuadMesh** out,
                                     AvmFitPlaceReport* place);

/* ------------------------------------------------------------------ quality */

/* The guarantees a fitted mesh must meet to be a valid FE surface, checked by
 * avm_fit_quality(): no inverted quad (Verdict scaled Jacobian > 0); no fold (every corner's
 * signed sine about its node's area-weighted normal, unsmoothed, at least AVM_FIT_FOLD_MARGIN:
 * core/avm_quad_metrics' fold definition, the one the quality stage keeps); at least AVM_FIT_ANGLE_SHARE of the quads
 * with every corner angle in [AVM_FIT_ANGLE_MIN, AVM_FIT_ANGLE_MAX] degrees; the median
 * Verdict aspect ratio of every component at most AVM_FIT_ASPECT_MEDIAN. */
#define AVM_FIT_FOLD_MARGIN 0.05 /* = AVM_QUAD_FOLD_MARGIN of the library's quad metrics */
#define AVM_FIT_ANGLE_MIN 30.0
#define AVM_FIT_ANGLE_MAX 150.0
#define AVM_FIT_ANGLE_SHARE 0.99
#define AVM_FIT_ASPECT_MEDIAN 1.5

/* Placement guarantees, checked by avm_fit_quality_targets(): interior nodes (in no curve's node
 * set) within AVM_FIT_SURFACE_TOLERANCE mm of their component's target surface; boundary nodes
 * within AVM_FIT_CURVE_TOLERANCE mm of their target curve, a node on two curves (a commissure
 * node ends two attachment curves, which annotated curves end apart) of the nearer one. */
#define AVM_FIT_SURFACE_TOLERANCE 0.01
#define AVM_FIT_CURVE_TOLERANCE 0.025

/* Why a quad or node is listed in AvmFitQuality.issues. */
enum { AVM_FIT_ISSUE_INVERTED = 0, AVM_FIT_ISSUE_FOLDED = 1, AVM_FIT_ISSUE_ANGLE = 2, AVM_FIT_ISSUE_OFF_SURFACE = 3,
       AVM_FIT_ISSUE_OFF_CURVE = 4, AVM_FIT_ISSUE_COUNT = 5 };
enum { AVM_FIT_QUALITY_MAX_ISSUES = 32 };

/* "inverted", "folded", "angle", "off_surface", "off_curve"; NULL out of range. */
AVM_API const char* avm_fit_issue_name(int reason);

/* One failing quad or node: which, where, why. */
typedef struct AvmFitIssue {
  int32_t reason;     /* AVM_FIT_ISSUE_* */
  int32_t quad;       /* quad id; -1 for a node issue (off_surface, off_curve) */
  int32_t node;       /* its worst corner's node id, or the node off its surface or curve */
  int32_t component;  /* AVM_COMPONENT_* */
  int32_t row, column; /* the quad's cell in its component's grid (-1 without a grid) */
  double position[3]; /* the node's position (LPS mm) */
  double value;       /* inverted, folded: the corner sine; angle: the corner angle (degrees);
                         off_surface, off_curve: the distance (mm) */
} AvmFitIssue;

/* What a fitted mesh meets of the guarantees above. */
typedef struct AvmFitQuality {
  size_t quads;
  size_t inverted;                            /* quads with scaled Jacobian <= 0 */
  double scaled_jacobian_min;
  size_t folded;                              /* quads with a corner sine about the node directions < margin */
  double fold_sine_min;
  size_t angle_outside;                       /* quads with a corner angle outside [min, max] */
  double angle_share;                         /* share of quads with every angle inside */
  double aspect_median[AVM_COMPONENT_COUNT];  /* Verdict aspect ratio, median per component */
  int placement_checked;                      /* 1 when filled by avm_fit_quality_targets() */
  size_t off_surface, off_curve;              /* nodes beyond the placement tolerances */
  double surface_max, curve_max;              /* the largest such distances (mm) */
  int meets;                                  /* 1 when every guarantee checked holds */
  size_t issue_count;                         /* issues listed (worst first per reason, at most the max) */
  AvmFitIssue issues[AVM_FIT_QUALITY_MAX_ISSUES];
} AvmFitQuality;

/* Check a fitted mesh (the template's topology and grids) against the guarantees; fills out.
 * Fails only on a mesh without quads or out of memory. */
AVM_API AvmStatus avm_fit_quality(AvmContext* ctx, const AvmQuadMesh* fitted, AvmFitQuality* out);

/* avm_fit_quality() plus the placement guarantees against the targets the mesh was fitted to
 * (AVM_FIT_SURFACE_TOLERANCE, AVM_FIT_CURVE_TOLERANCE): the nodes beyond them are counted, the
 * worst listed as issues, and meets is 0 when any is. Fails on a mesh or targets that do not
 * match (a component without its surface, a node set's curve missing). */
AVM_API AvmStatus avm_fit_quality_targets(AvmContext* ctx, const AvmQuadMesh* fitted, const AvmFitTargets* targets,
                                          AvmFitQuality* out);

/* A one-paragraph account of q for a person: what fails, by how much, and the worst quads
 * with their component, grid cell, node and position. Returns snprintf's length. */
AVM_API int avm_fit_quality_describe(const AvmFitQuality* q, char* buffer, size_t capacity);

/* What the valve's proportions and its annotated curves allow the template (fixed row and column
 * counts, node ids shared across patients), per component (AVM_COMPONENT_*), from a fitted mesh and
 * its targets (avm_fit_reach): where a bar fails and its cause lies here, the fit could not have met it. */
typedef struct AvmFitReach {
  double aspect_layout[AVM_COMPONENT_COUNT]; /* median aspect ratio (Verdict's definition) of the
                                                component's grid with its rows evenly spaced by arc
                                                length along each fitted column between the fitted
                                                boundary rows (the rims and the crown; the attachment
                                                line and the free edge): the columns as fitted, so their
                                                shear counts (not a bound: the fit's own rows, spaced
                                                unevenly, may do better) */
  double aspect_proportions[AVM_COMPONENT_COUNT]; /* the same cells as rectangles (their row height, the
                                                column widths of the boundary rows interpolated), without
                                                shear: the median the valve's proportions allow; above
                                                AVM_FIT_ASPECT_MEDIAN, the bar is out of the template's
                                                reach on this valve */
  double row_height[AVM_COMPONENT_COUNT];    /* those rectangles' height, median over the quads (mm) */
  double column_width[AVM_COMPONENT_COUNT];  /* their width, median over the quads (mm) */
  double boundary_surface_max[AVM_COMPONENT_COUNT]; /* largest distance of a boundary node (on its
                                                annotated curve) from the component's surface (mm):
                                                where the curves as drawn leave the surface (straight
                                                chords between clicks, or a surface that stops short of
                                                them), the interior nodes beside them cannot all be on
                                                the surface without folding corners */
} AvmFitReach;

/* Fills out for fitted (the template's grids and node sets, fitted to targets). Fails on a mesh
 * or targets that do not match, or out of memory. */
AVM_API AvmStatus avm_fit_reach(AvmContext* ctx, const AvmQuadMesh* fitted, const AvmFitTargets* targets,
                                AvmFitReach* out);

/* For each bar q fails, whether r says the valve could not meet it with this template and why
 * ("not reachable": the proportions or the curves; "the fit's shortfall" otherwise), one clause per
 * component; nothing when q meets every bar. Returns snprintf's length. */
AVM_API int avm_fit_reach_describe(const AvmFitQuality* q, const AvmFitReach* r, char* buffer, size_t capacity);

#ifdef __cplusplus
}
#endif
#endif /* AVM_FIT_H */
