/* AorticValveMesher test-time refinement: pulling a predicted quad mesh onto its CT.
 *
 * A network's mesh (avm_infer_run) is as good as the network's training data is like the CT. The CT
 * itself shows where the surfaces are: the wall's lumen boundary is the edge from bright contrast
 * blood to the darker wall, a leaflet is a thin darker sheet inside bright blood. avm_infer_refine
 * moves the mesh's nodes towards that evidence, a few outer iterations of:
 *
 *   evidence  per node, the CT (trilinear, in patient LPS through the volume's geometry) is sampled
 *             along the node's mesh normal (area-weighted over its quads) over [-search, +search]
 *             mm, averaged over five parallel rays 0.6 mm apart and smoothed (Gaussian, 0.5 mm).
 *             Wall node: the steepest bright-to-dark edge going outward (the quads' outward side)
 *             whose bright side is blood; leaflet node: the deepest intensity valley with blood on
 *             both sides. Its weight is the edge's drop (the valley's depth) against the image's
 *             own contrast, 0 below a floor: no evidence, no pull. A profile leaving the CT gives
 *             no evidence. The image's levels are its own: "blood" is the 90th and "dark" the 10th
 *             percentile of the smoothed wall profiles of the first iteration, every threshold a
 *             fraction of blood - dark; no HU constant of any phantom is used.
 *   solve     Ceres (Levenberg-Marquardt, Eigen's sparse normal Cholesky, at most 5 steps) minimises over
 *             all node positions x: the data term w_i rho((n_i . (x_i - x_i')) - t_i) (x' the
 *             iteration's start, t_i the target offset, rho a Cauchy loss of scale robust_mm),
 *             smoothness * |(x_i - p_i) - (x_j - p_j)|^2 over every grid edge of each component
 *             (p the input mesh: the displacement from the prediction is smooth over the grid,
 *             which also keeps edge lengths and directions where there is no evidence),
 *             prior * |x_i - p_i|^2, and attachment * |x_l - ((1 - s) x_a + s x_b)|^2 tying every
 *             node of leaflet k's attachment row to the wall's attachment row k (its closest point
 *             on that polyline in the input mesh, segment a-b at s), so leaflet and wall boundary
 *             curves stay together. A leaflet's attachment row takes no data term of its own.
 *
 * Deterministic (one thread; the same input gives the same mesh bit for bit). Bounded time: each
 * iteration samples O(nodes x profile samples) and solves one sparse problem of 3 x nodes unknowns
 * in at most 5 steps: 1.9-2.8 s of CPU for the default 3 iterations on the default template, about 65 MB more
 * peak memory (Testing/Benchmarks/results/refine.md). Nothing is printed.
 */
#ifndef AVM_REFINE_H
#define AVM_REFINE_H

#include "avm_core.h"
#include "avm_geometry.h"
#include "avm_volume.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Refinement settings (avm_refine_params_default gives the documented defaults). */
typedef struct AvmRefineParams {
  int32_t iterations;       /* outer iterations (sample, then solve), 1..20; default 3 */
  double wall_search_mm;    /* half length of a wall node's search along its normal, 0.5..10; default 3 */
  double leaflet_search_mm; /* the same for a leaflet node, 0.5..10; default 2.5 */
  double smoothness;        /* weight per grid edge of the displacement's difference, relative to a node
                               with full evidence; 0..1e4; default 6 */
  double prior;             /* weight pulling each node towards its input position, 0..1e4; default 0.02 */
  double attachment;        /* weight tying the leaflets' attachment rows to the wall's, 0..1e4; default 10 */
  double robust_mm;         /* scale of the data term's Cauchy loss, 0.05..10 mm; default 1 */
} AvmRefineParams;

/* What a refinement did. */
typedef struct AvmRefineReport {
  int32_t iterations;                /* outer iterations run */
  double blood_hu, dark_hu;          /* the image's levels the thresholds are fractions of */
  double noise_hu;                   /* the profiles' noise (robust SD) a valley must exceed 2 times */
  size_t wall_evidence, leaflet_evidence; /* nodes with evidence in the last iteration */
  size_t wall_nodes, leaflet_nodes;  /* nodes that could take evidence (leaflet attachment rows excluded) */
  double mean_move_mm, max_move_mm;  /* final node positions against the input mesh */
  double seconds;                    /* wall clock */
} AvmRefineReport;

/* Called after each outer iteration (1-based) with the mean move of that iteration's solve and the
 * nodes that had evidence. */
typedef void (*AvmRefineProgress)(void* user, int32_t iteration, int32_t iterations, double mean_move_mm,
                                  size_t nodes_with_evidence);

/* The defaults listed in AvmRefineParams. */
AVM_API void avm_refine_params_default(AvmRefineParams* params);
/* Check settings; fails (AVM_ERR_INVALID_ARGUMENT) naming the first one out of its range. */
AVM_API AvmStatus avm_refine_params_validate(AvmContext* ctx, const AvmRefineParams* params);

/* Refine mesh (a quad mesh with the template's component grids and the node sets wall_attachment{k}
 * and leaflet{k}_attachment, e.g. avm_infer_run's) in place onto ct (any geometry; HU or any other
 * monotone calibration with brighter blood). params may be NULL (defaults), report, progress may be
 * NULL. On failure the mesh is unchanged. */
AVM_API AvmStatus avm_infer_refine(AvmContext* ctx, const AvmVolume* ct, const AvmRefineParams* params,
                                   AvmQuadMesh* mesh, AvmRefineReport* report, AvmRefineProgress progress,
                                   void* user);

#ifdef __cplusplus
}
#endif
#endif /* AVM_REFINE_H */
