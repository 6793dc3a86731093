/* Evaluation of a quad mesh: the paper's accuracy metrics (Table 1: APPD, Chamfer and
 * Hausdorff distances per region; Table 2: landmark errors) and a Verdict element
 * quality report, per region.
 *
 * Regions, in the order of the paper's Table 1: leaflet0, leaflet1, leaflet2, wall, whole.
 * A region's nodes are the nodes used by its cells (cell data ComponentId: wall 0,
 * leaflets 1..3); "whole" is every node used by any cell and every cell.
 *
 * Distances (all in mm). P is the predicted mesh, G the reference (ground truth).
 *   APPD (average point-to-point distance, needs node correspondence, i.e. the same template):
 *       APPD_R = 1/|R| sum_{i in R} ||p_i - g_i||_2
 *   Point-to-surface distance from a point x to a mesh M:
 *       d(x, M) = min over the triangles T of M of min_{y in T} ||x - y||_2,
 *   where each quad (a, b, c, d) of a quad mesh counts as the two triangles (a, b, c) and
 *   (a, c, d) (exact for planar quads; the quads of a fitted valve are nearly planar).
 *   With AVM_DISTANCE_POINT_TO_POINT, M is only its nodes: d(x, M) = min_{y node} ||x - y||.
 *   Chamfer distance (what Table 1 reports: a symmetric mean of unsquared nearest distances,
 *   sampled at the nodes of each side):
 *       CD_R = 1/2 ( 1/|P_R| sum_{p in P_R} d(p, G_R) + 1/|G_R| sum_{g in G_R} d(g, P_R) )
 *   Hausdorff distance (symmetric):
 *       HD_R = max( max_{p in P_R} d(p, G_R), max_{g in G_R} d(g, P_R) )
 *   P_R, G_R are the region's nodes; the surfaces they are measured against are the region's
 *   cells (for "whole": all cells, so a node may find its nearest point on another component).
 *   The paper's eq. 2, L_Chamfer = mean_p min_g ||p-g||^2 + mean_g min_p ||g-p||^2, is the
 *   baselines' TRAINING loss (squared, summed, point-to-point); it is reported here as
 *   chamfer_squared = mean_p d(p,G)^2 + mean_g d(g,P)^2 with the same d as CD, for reference.
 *   Why the unsquared symmetric mean: the paper's CD (0.55-0.96 mm) is far below its APPD
 *   (~2 mm) and HD (~4-6 mm), as a mean of nearest distances is, and is in mm.
 *
 * Landmarks (Table 2): error_k = ||p_n - g_n||_2 at the landmark node n (H0 H1 H2 C01 C12
 * C20, node ids stored in the mesh); optionally also ||p_n - l_k|| against given landmark
 * points l_k (e.g. a case's landmarks.mrk.json).
 *
 * Quality: every Verdict quad metric of avm_quality.h over the region's cells of P, with
 * min/median/mean/max/p01/p99 and the fraction of cells inside Verdict's acceptable range
 * (avm_quad_metric_acceptable_range()).
 *
 * All results land in a caller-owned AvmEvaluation (no heap inside), serialisable as JSON.
 */
#ifndef AVM_EVALUATE_H
#define AVM_EVALUATE_H

#include "avm_geometry.h"
#include "avm_quality.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Regions in the paper's Table 1 order. */
typedef enum AvmEvalRegion {
  AVM_REGION_LEAFLET0 = 0,
  AVM_REGION_LEAFLET1,
  AVM_REGION_LEAFLET2,
  AVM_REGION_WALL,
  AVM_REGION_WHOLE,
  AVM_REGION_COUNT
} AvmEvalRegion;

/* Name of a region ("leaflet0" .. "wall", "whole"), NULL when out of range. */
AVM_API const char* avm_eval_region_name(int region);

/* Region of a template component id (AVM_COMPONENT_WALL -> AVM_REGION_WALL, ...), -1 if none. */
AVM_API int avm_eval_region_of_component(int component);

/* What "nearest distance" measures against (see the file comment). */
typedef enum AvmDistanceMode {
  AVM_DISTANCE_POINT_TO_SURFACE = 0, /* nodes to the other side's triangles (default, exact) */
  AVM_DISTANCE_POINT_TO_POINT = 1    /* nodes to the other side's nodes (eq. 2's sampling) */
} AvmDistanceMode;

typedef struct AvmEvalOptions {
  AvmDistanceMode distance_mode; /* default AVM_DISTANCE_POINT_TO_SURFACE */
  int compute_quality;           /* non-zero (default): fill AvmRegionEval.quality */
} AvmEvalOptions;

/* Fill options with the defaults (point-to-surface, quality on). */
AVM_API void avm_eval_options_default(AvmEvalOptions* options);

/* Summary of one Verdict metric over a region's cells. */
typedef struct AvmMetricSummary {
  AvmStats stats;             /* count, min, max, mean, std, median, p01, p99 */
  double acceptable_lo;       /* Verdict's acceptable range for the metric */
  double acceptable_hi;
  double fraction_acceptable; /* fraction of cells with lo <= value <= hi */
} AvmMetricSummary;

/* Accuracy and quality of one region. Distances are NaN when not applicable (e.g. APPD in a
 * surface evaluation, which has no node correspondence) and the region is skipped
 * (available = 0) when it has no cells on either side or no target surface. */
typedef struct AvmRegionEval {
  int available;            /* 1 when the distance fields are set */
  size_t pred_nodes;        /* |P_R| */
  size_t ref_points;        /* |G_R| (reference nodes, or target surface vertices) */
  size_t cells;             /* cells of the region in P */
  double appd;              /* 1/|R| sum ||p_i - g_i|| */
  double appd_max;          /* max_i ||p_i - g_i|| */
  double appd_rms;          /* sqrt(1/|R| sum ||p_i - g_i||^2) = sqrt(eq. 1's L_geom) */
  double pred_to_ref_mean;  /* 1/|P_R| sum_p d(p, G_R) */
  double pred_to_ref_max;   /* max_p d(p, G_R) */
  double ref_to_pred_mean;  /* 1/|G_R| sum_g d(g, P_R) */
  double ref_to_pred_max;   /* max_g d(g, P_R) */
  double chamfer;           /* (pred_to_ref_mean + ref_to_pred_mean) / 2 */
  double hausdorff;         /* max(pred_to_ref_max, ref_to_pred_max) */
  double chamfer_squared;   /* mean_p d(p,G_R)^2 + mean_g d(g,P_R)^2 (eq. 2's form) */
  int has_quality;          /* 1 when quality[] is set */
  size_t inverted_cells;    /* cells with scaled Jacobian <= 0 */
  AvmMetricSummary quality[AVM_QUAD_METRIC_COUNT];
} AvmRegionEval;

/* Error at one landmark (H0 H1 H2 C01 C12 C20). */
typedef struct AvmLandmarkEval {
  char label[8];
  int32_t node;             /* node id in P (-1: the mesh has no such landmark) */
  double pred[3];           /* p_n */
  int has_reference;        /* reference mesh has the landmark: error is set */
  double ref[3];            /* g_n */
  double error;             /* ||p_n - g_n|| (NaN when !has_reference) */
  int has_point;            /* a given landmark point exists: error_to_point is set */
  double point[3];          /* l_k */
  double error_to_point;    /* ||p_n - l_k|| (NaN when !has_point) */
} AvmLandmarkEval;

/* Kind of evaluation held by an AvmEvaluation. */
typedef enum AvmEvalKind {
  AVM_EVAL_REFERENCE = 0, /* against a reference quad mesh with the same template */
  AVM_EVAL_SURFACES = 1   /* against target triangle surfaces (no correspondence) */
} AvmEvalKind;

/* Everything avm_evaluate_* computes. Plain data: copy, keep or discard freely. */
typedef struct AvmEvaluation {
  AvmEvalKind kind;
  AvmDistanceMode distance_mode;
  size_t pred_nodes, pred_cells;
  AvmRegionEval region[AVM_REGION_COUNT];
  AvmLandmarkEval landmark[AVM_VALVE_LANDMARK_COUNT]; /* canonical order */
  double hinge_error_mean;           /* mean error over H0..H2 with a reference (NaN if none) */
  double commissure_error_mean;      /* mean error over C01, C12, C20 (NaN if none) */
} AvmEvaluation;

/* Evaluate pred against ref, a quad mesh of the same template. ref must have the same node
 * count, quad count, connectivity and component ids as pred; otherwise AVM_ERR_INVALID_ARGUMENT
 * with a message saying what differs. landmarks (may be NULL) adds errors against given
 * points. options may be NULL (defaults). Fills every region, landmark and (if asked)
 * quality field of *out. Cost: O(N log N) per region. */
AVM_API AvmStatus avm_evaluate_reference(AvmContext* ctx, const AvmQuadMesh* pred, const AvmQuadMesh* ref,
                                         const AvmLandmarks* landmarks, const AvmEvalOptions* options,
                                         AvmEvaluation* out);

/* Evaluate pred against target triangle surfaces, one per component indexed by component id
 * (surfaces[AVM_COMPONENT_WALL], surfaces[AVM_COMPONENT_LEAFLET0], ...); an entry may be NULL
 * (that region is unavailable, and "whole" uses the surfaces present and the cells of the
 * components that have one). Per region: pred_to_ref = d(node, target surface of the
 * component), ref_to_pred = d(target vertex, the component's quads split into triangles)
 * (or nodes, in point-to-point mode); chamfer/hausdorff as above; APPD is NaN.
 * landmarks (may be NULL) gives error_to_point. Used for fit fidelity. */
AVM_API AvmStatus avm_evaluate_surfaces(AvmContext* ctx, const AvmQuadMesh* pred,
                                        const AvmSurface* const surfaces[AVM_COMPONENT_COUNT],
                                        const AvmLandmarks* landmarks, const AvmEvalOptions* options,
                                        AvmEvaluation* out);

/* Verdict's acceptable range of a quad metric (Verdict manual; aspect ratio 1..1.3, skew
 * 0..0.5, warpage as VTK 9 reports it, scaled Jacobian 0.3..1, min angle 45..90 deg,
 * max angle 90..135 deg, taper 0..0.7, stretch 0.25..1). Returns 0 for an unknown metric. */
AVM_API int avm_quad_metric_acceptable_range(AvmQuadMetric metric, double* lo, double* hi);

/* Nearest distances from n points (xyz, 3n doubles) to a triangle surface, exact, through a
 * bounding-volume hierarchy built once per call: out[i] = d(x_i, surface). */
AVM_API AvmStatus avm_distances_to_surface(AvmContext* ctx, const AvmSurface* surface, size_t n,
                                           const double* xyz, double* out);

/* Serialise an evaluation as JSON (UTF-8, pretty-printed); *json is malloc'ed, free() it.
 * Keys: "kind", "distance_mode", "units" ("mm"), "nodes", "cells", "regions" (object keyed
 * by region name with "appd", "appd_max", "appd_rms", "chamfer", "hausdorff",
 * "chamfer_squared", "pred_to_ref_mean", "pred_to_ref_max", "ref_to_pred_mean",
 * "ref_to_pred_max", "pred_nodes", "ref_points", "cells", "inverted_cells" and "quality":
 * {metric: {"min","p01","median","mean","max","p99","std","acceptable":[lo,hi],
 * "fraction_acceptable"}}), "landmarks" (object keyed by label with "node", "error",
 * "error_to_point", "pred", "ref", "point"), "hinge_error_mean", "commissure_error_mean".
 * NaN values (not applicable) are written as null; unavailable regions as null. */
AVM_API AvmStatus avm_evaluation_to_json(AvmContext* ctx, const AvmEvaluation* eval, char** json);

/* Write avm_evaluation_to_json() to path atomically (temporary file, then rename). */
AVM_API AvmStatus avm_evaluation_write_json(AvmContext* ctx, const AvmEvaluation* eval, const char* path);

#ifdef __cplusplus
}
#endif
#endif /* AVM_EVALUATE_H */
