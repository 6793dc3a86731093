/* Private helpers shared by avm_evaluate.c, avm_evaluate_quality.c and avm_evaluate_json.c. */
#ifndef AVM_EVALUATE_INTERNAL_H
#define AVM_EVALUATE_INTERNAL_H

#include "avm/avm_evaluate.h"
#include "avm_bvh.h"

#ifdef __cplusplus
extern "C" {
#endif

/* The cells of one region and the nodes they use (ascending ids). */
typedef struct AvmEvalRegionSel {
  int32_t* nodes;
  size_t n_nodes;
  int32_t* cells;
  size_t n_cells;
} AvmEvalRegionSel;

/* Select region (AvmEvalRegion) of mesh by cell ComponentId; free with avm_eval_region_free(). */
AvmStatus avm_eval_region_select(AvmContext* ctx, const AvmQuadMesh* mesh, int region, AvmEvalRegionSel* sel);
void avm_eval_region_free(AvmEvalRegionSel* sel);

/* What nearest distances are measured against: a BVH over triangles or points it may own. */
typedef struct AvmEvalTarget {
  AvmBvh* bvh;
  double* xyz;   /* owned points (points mode, or concatenated surfaces) */
  int32_t* tris; /* owned triangles */
} AvmEvalTarget;

/* The region's quads as triangles (a,b,c),(a,c,d), or its nodes in point-to-point mode. */
AvmStatus avm_eval_target_from_mesh(AvmContext* ctx, const AvmQuadMesh* mesh, const AvmEvalRegionSel* sel,
                                    AvmDistanceMode mode, AvmEvalTarget* t);
/* The union of count surfaces (triangles, or vertices in point-to-point mode); t->xyz holds
 * all their vertices in order. */
AvmStatus avm_eval_target_from_surfaces(AvmContext* ctx, const AvmSurface* const* surfaces, size_t count,
                                        AvmDistanceMode mode, AvmEvalTarget* t);
void avm_eval_target_free(AvmEvalTarget* t);

/* Directed distances of n query points (xyz[3*ids[i]], or xyz[3*i] when ids is NULL) to t:
 * mean d, max d and mean d^2 (NaN when n is 0). */
void avm_eval_directed(const AvmEvalTarget* t, const double* xyz, const int32_t* ids, size_t n, double* mean,
                       double* max, double* mean_sq);

/* Set every distance of r to NaN and counts to 0. */
void avm_eval_region_reset(AvmRegionEval* r);
/* Fill r's directed, chamfer, hausdorff and chamfer_squared fields; marks it available. */
void avm_eval_combine(AvmRegionEval* r, double pg_mean, double pg_max, double pg_sq, double gp_mean, double gp_max,
                      double gp_sq);

/* Every Verdict quad metric of every cell of mesh: *values is one malloc'ed block of
 * AVM_QUAD_METRIC_COUNT * quad_count doubles, metric m of cell c at [m * quad_count + c]. */
AvmStatus avm_eval_quality_compute(AvmContext* ctx, const AvmQuadMesh* mesh, double** values);

/* Summaries of the precomputed values over sel's cells into r->quality (sets has_quality,
 * inverted_cells). Non-finite values (degenerate cells) are left out of the statistics. */
AvmStatus avm_eval_region_quality(AvmContext* ctx, const double* values, size_t quad_count,
                                  const AvmEvalRegionSel* sel, AvmRegionEval* r);

/* Landmark errors of pred against ref's landmark nodes (ref may be NULL) and points (may be NULL). */
void avm_eval_landmarks(const AvmQuadMesh* pred, const AvmQuadMesh* ref, const AvmLandmarks* points,
                        AvmEvaluation* out);

#ifdef __cplusplus
}
#endif
#endif
