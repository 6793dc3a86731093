/* Private: a bounding-volume hierarchy (axis-aligned boxes) for exact nearest-distance
 * queries from a point to a set of triangles or to a set of points, and line hits on
 * triangles. Used by the fit (closest points and projections onto the surfaces) and the
 * evaluation metrics. Not installed.
 *
 * Build: primitives are split recursively at the median of their centroids along the
 * longest axis of the centroid box (quickselect, O(n log n)); leaves hold at most 4.
 * Query: depth-first, nearer child first, subtrees pruned when their box is farther
 * than the best distance found so far; the answer is exact (not approximate).
 */
#ifndef AVM_BVH_H
#define AVM_BVH_H

#include <stddef.h>
#include <stdint.h>

#include "avm/avm_core.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct AvmBvh AvmBvh;

/* Build over n_triangles triangles (3 indices each into xyz) or, when triangles is NULL,
 * over the n_points points themselves. xyz must outlive the tree (it is not copied).
 * Returns NULL (message in ctx) on bad input or out of memory. */
AvmBvh* avm_bvh_build(AvmContext* ctx, const double* xyz, size_t n_points, const int32_t* triangles,
                      size_t n_triangles);

/* Destroy a tree; NULL is allowed. */
void avm_bvh_destroy(AvmBvh* bvh);

/* Euclidean distance from q to the nearest primitive; closest (may be NULL) receives the
 * nearest point, *primitive (may be NULL) its index. Returns +inf for an empty tree. */
double avm_bvh_closest(const AvmBvh* bvh, const double q[3], double closest[3], size_t* primitive);

/* Intersection of the line o + t d (d need not be unit) with the triangles of a triangle
 * tree, the hit with the smallest |t| within |t| <= t_max: returns that t (signed) and
 * the hit point (may be NULL) and triangle index (may be NULL); +inf when the line meets
 * no triangle within t_max or the tree holds points. Exact up to rounding at shared edges
 * (barycentric tolerance 1e-9, so a line through an edge still hits). */
double avm_bvh_line_hit(const AvmBvh* bvh, const double o[3], const double d[3], double t_max, double hit[3],
                        size_t* primitive);

#ifdef __cplusplus
}
#endif
#endif
