/* Bounding-volume hierarchy for exact point-to-triangle and point-to-point nearest distances. */
#include "avm_bvh.h"

#include "avm_closest_point.h"
#include "avm_vec3.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

enum { AVM_BVH_LEAF_SIZE = 4, AVM_BVH_STACK = 128 };

typedef struct BvhNode {
  double lo[3], hi[3];
  int32_t left, right;   /* children, -1 for a leaf */
  uint32_t first, count; /* leaf: range in order[] */
} BvhNode;

struct AvmBvh {
  const double* xyz;
  const int32_t* tris; /* NULL: point primitives */
  size_t n_prims;
  uint32_t* order;     /* primitive ids, grouped by leaf */
  double* centroid;    /* 3 per primitive */
  BvhNode* nodes;
  size_t n_nodes;
};

static double sq(double v) { return v * v; }


static const double* vertex(const AvmBvh* t, size_t prim, int corner) {
  return t->tris ? t->xyz + 3 * (size_t)t->tris[3 * prim + corner] : t->xyz + 3 * prim;
}

static void prim_box(const AvmBvh* t, size_t prim, double lo[3], double hi[3]) {
  int corners = t->tris ? 3 : 1;
  for (int k = 0; k < 3; ++k) lo[k] = hi[k] = vertex(t, prim, 0)[k];
  for (int c = 1; c < corners; ++c)
    for (int k = 0; k < 3; ++k) {
      double v = vertex(t, prim, c)[k];
      if (v < lo[k]) lo[k] = v;
      if (v > hi[k]) hi[k] = v;
    }
}

static double key_of(const AvmBvh* t, uint32_t prim, int axis) { return t->centroid[3 * (size_t)prim + axis]; }

/* Partially order a[0..n) so that a[k] has the k-th smallest key, smaller-or-equal keys
 * before it and greater-or-equal after (Hoare quickselect, median-of-three pivot; O(n)
 * expected, deterministic). */
static void select_kth(const AvmBvh* t, uint32_t* a, uint32_t n, uint32_t k, int axis) {
  uint32_t lo = 0, hi = n - 1;
  while (hi > lo) {
    uint32_t mid = lo + (hi - lo) / 2;
    double x = key_of(t, a[lo], axis), y = key_of(t, a[mid], axis), z = key_of(t, a[hi], axis);
    double pivot = x < y ? (y < z ? y : (x < z ? z : x)) : (x < z ? x : (y < z ? z : y));
    uint32_t i = lo, j = hi;
    while (i <= j) {
      while (key_of(t, a[i], axis) < pivot) ++i;
      while (key_of(t, a[j], axis) > pivot) --j;
      if (i <= j) {
        uint32_t tmp = a[i];
        a[i] = a[j];
        a[j] = tmp;
        ++i;
        if (j == 0) break;
        --j;
      }
    }
    if (k <= j) hi = j;
    else if (k >= i) lo = i;
    else return;
  }
}

/* Builds the subtree over order[first, first+count) into node index `at`; returns 0 or -1 (no memory). */
static int build_node(AvmBvh* t, size_t at, uint32_t first, uint32_t count) {
  BvhNode* node = &t->nodes[at];
  double clo[3] = {INFINITY, INFINITY, INFINITY}, chi[3] = {-INFINITY, -INFINITY, -INFINITY};
  for (int k = 0; k < 3; ++k) node->lo[k] = INFINITY, node->hi[k] = -INFINITY;
  for (uint32_t i = first; i < first + count; ++i) {
    double lo[3], hi[3];
    prim_box(t, t->order[i], lo, hi);
    const double* c = t->centroid + 3 * (size_t)t->order[i];
    for (int k = 0; k < 3; ++k) {
      if (lo[k] < node->lo[k]) node->lo[k] = lo[k];
      if (hi[k] > node->hi[k]) node->hi[k] = hi[k];
      if (c[k] < clo[k]) clo[k] = c[k];
      if (c[k] > chi[k]) chi[k] = c[k];
    }
  }
  node->first = first;
  node->count = count;
  node->left = node->right = -1;
  int axis = 0;
  for (int k = 1; k < 3; ++k)
    if (chi[k] - clo[k] > chi[axis] - clo[axis]) axis = k;
  if (count <= AVM_BVH_LEAF_SIZE || !(chi[axis] > clo[axis])) return 0;
  uint32_t half = count / 2;
  select_kth(t, t->order + first, count, half, axis);
  int32_t left = (int32_t)t->n_nodes, right = left + 1;
  t->n_nodes += 2; /* capacity 2n-1 is enough for a binary tree with >= 1 primitive per leaf */
  node->left = left;
  node->right = right;
  if (build_node(t, (size_t)left, first, half) != 0) return -1;
  return build_node(t, (size_t)right, first + half, count - half);
}

AvmBvh* avm_bvh_build(AvmContext* ctx, const double* xyz, size_t n_points, const int32_t* triangles,
                      size_t n_triangles) {
  size_t n = triangles ? n_triangles : n_points;
  if (!xyz || n_points == 0 || n > UINT32_MAX / 2) {
    avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "spatial index: no points or too many primitives");
    return NULL;
  }
  if (triangles)
    for (size_t i = 0; i < 3 * n_triangles; ++i)
      if (triangles[i] < 0 || (size_t)triangles[i] >= n_points) {
        avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "spatial index: triangle %zu uses point %d of %zu", i / 3,
                 (int)triangles[i], n_points);
        return NULL;
      }
  AvmBvh* t = (AvmBvh*)calloc(1, sizeof *t);
  if (!t) goto oom;
  t->xyz = xyz;
  t->tris = triangles;
  t->n_prims = n;
  if (n == 0) return t;
  t->order = (uint32_t*)malloc(n * sizeof *t->order);
  t->centroid = (double*)malloc(3 * n * sizeof *t->centroid);
  t->nodes = (BvhNode*)malloc((2 * n) * sizeof *t->nodes);
  if (!t->order || !t->centroid || !t->nodes) goto oom;
  int corners = triangles ? 3 : 1;
  for (size_t i = 0; i < n; ++i) {
    t->order[i] = (uint32_t)i;
    for (int k = 0; k < 3; ++k) {
      double s = 0.0;
      for (int c = 0; c < corners; ++c) s += vertex(t, i, c)[k];
      t->centroid[3 * i + k] = s / corners;
    }
  }
  t->n_nodes = 1;
  if (build_node(t, 0, 0, (uint32_t)n) != 0) goto oom;
  return t;
oom:
  avm_bvh_destroy(t);
  avm_fail(ctx, AVM_ERR_NO_MEMORY, "spatial index: out of memory for %zu primitives", n);
  return NULL;
}

void avm_bvh_destroy(AvmBvh* bvh) {
  if (!bvh) return;
  free(bvh->order);
  free(bvh->centroid);
  free(bvh->nodes);
  free(bvh);
}

static double box_dist2(const BvhNode* node, const double q[3]) {
  double d = 0.0;
  for (int k = 0; k < 3; ++k) {
    if (q[k] < node->lo[k]) d += sq(node->lo[k] - q[k]);
    else if (q[k] > node->hi[k]) d += sq(q[k] - node->hi[k]);
  }
  return d;
}

double avm_bvh_closest(const AvmBvh* bvh, const double q[3], double closest[3], size_t* primitive) {
  if (!bvh || bvh->n_prims == 0) return INFINITY;
  double best = INFINITY, best_point[3] = {0, 0, 0};
  size_t best_prim = 0;
  /* The tree depth is at most ~log2(n)+1 for median splits; 128 covers any 32-bit count. */
  int32_t stack[AVM_BVH_STACK];
  int top = 0;
  stack[top++] = 0;
  while (top > 0) {
    const BvhNode* node = &bvh->nodes[stack[--top]];
    if (box_dist2(node, q) >= best) continue;
    if (node->left < 0) {
      for (uint32_t i = node->first; i < node->first + node->count; ++i) {
        size_t prim = bvh->order[i];
        double c[3];
        if (bvh->tris)
          avm_closest_point_on_triangle(q, vertex(bvh, prim, 0), vertex(bvh, prim, 1), vertex(bvh, prim, 2), c);
        else
          memcpy(c, vertex(bvh, prim, 0), sizeof c);
        double d = avm_sqdist3(q, c);
        if (d < best) {
          best = d;
          best_prim = prim;
          memcpy(best_point, c, sizeof c);
        }
      }
      continue;
    }
    const BvhNode* l = &bvh->nodes[node->left];
    const BvhNode* r = &bvh->nodes[node->right];
    double dl = box_dist2(l, q), dr = box_dist2(r, q);
    /* Push the farther child first so the nearer one is visited next. */
    if (dl <= dr) {
      if (dr < best) stack[top++] = node->right;
      if (dl < best) stack[top++] = node->left;
    } else {
      if (dl < best) stack[top++] = node->left;
      if (dr < best) stack[top++] = node->right;
    }
  }
  if (closest) memcpy(closest, best_point, sizeof best_point);
  if (primitive) *primitive = best_prim;
  return sqrt(best);
}

/* Parameter interval [t0, t1] of the line o + t d inside a node's box; 0 when it misses. */
static int line_box(const BvhNode* node, const double o[3], const double d[3], double* t0, double* t1) {
  double lo = *t0, hi = *t1;
  for (int k = 0; k < 3; ++k) {
    if (fabs(d[k]) < 1e-300) {
      if (o[k] < node->lo[k] || o[k] > node->hi[k]) return 0;
      continue;
    }
    double a = (node->lo[k] - o[k]) / d[k], b = (node->hi[k] - o[k]) / d[k];
    if (a > b) {
      double tmp = a;
      a = b;
      b = tmp;
    }
    if (a > lo) lo = a;
    if (b < hi) hi = b;
    if (lo > hi) return 0;
  }
  *t0 = lo, *t1 = hi;
  return 1;
}

/* Smallest |t| in [t0, t1]. */
static double interval_abs_min(double t0, double t1) { return t0 <= 0.0 && t1 >= 0.0 ? 0.0 : fmin(fabs(t0), fabs(t1)); }

double avm_bvh_line_hit(const AvmBvh* bvh, const double o[3], const double d[3], double t_max, double hit[3],
                        size_t* primitive) {
  if (!bvh || bvh->n_prims == 0 || !bvh->tris || !(t_max > 0)) return INFINITY;
  double best = INFINITY, best_t = INFINITY; /* best = |best_t| */
  size_t best_prim = 0;
  const double tol = 1e-9;
  int32_t stack[AVM_BVH_STACK];
  int top = 0;
  stack[top++] = 0;
  while (top > 0) {
    const BvhNode* node = &bvh->nodes[stack[--top]];
    double t0 = -t_max, t1 = t_max;
    if (!line_box(node, o, d, &t0, &t1) || interval_abs_min(t0, t1) >= best) continue;
    if (node->left >= 0) {
      stack[top++] = node->right;
      stack[top++] = node->left;
      continue;
    }
    for (uint32_t i = node->first; i < node->first + node->count; ++i) {
      size_t prim = bvh->order[i];
      const double *a = vertex(bvh, prim, 0), *b = vertex(bvh, prim, 1), *c = vertex(bvh, prim, 2);
      double e1[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, e2[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
      double pv[3] = {d[1] * e2[2] - d[2] * e2[1], d[2] * e2[0] - d[0] * e2[2], d[0] * e2[1] - d[1] * e2[0]};
      double det = avm_dot3(e1, pv);
      if (fabs(det) < 1e-300) continue;
      double inv = 1.0 / det, sv[3] = {o[0] - a[0], o[1] - a[1], o[2] - a[2]};
      double u = avm_dot3(sv, pv) * inv;
      if (u < -tol || u > 1.0 + tol) continue;
      double qv[3] = {sv[1] * e1[2] - sv[2] * e1[1], sv[2] * e1[0] - sv[0] * e1[2], sv[0] * e1[1] - sv[1] * e1[0]};
      double v = avm_dot3(d, qv) * inv;
      if (v < -tol || u + v > 1.0 + tol) continue;
      double t = avm_dot3(e2, qv) * inv;
      if (fabs(t) <= t_max && fabs(t) < best) best = fabs(t), best_t = t, best_prim = prim;
    }
  }
  if (!(best < INFINITY)) return INFINITY;
  if (hit)
    for (int k = 0; k < 3; ++k) hit[k] = o[k] + best_t * d[k];
  if (primitive) *primitive = best_prim;
  return best_t;
}
