/* Checks shared by the synthetic-cohort tests: exact point-to-surface distances (brute force,
 * fine for the few hundred query points a test asks) and the topology of an open sheet. */
#ifndef AVM_SYNTH_CHECKS_H
#define AVM_SYNTH_CHECKS_H

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "avm/avm_geometry.h"

static double sc_dot(const double a[3], const double b[3]) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

static double sc_dist(const double a[3], const double b[3]) {
  double d[3] = {a[0] - b[0], a[1] - b[1], a[2] - b[2]};
  return sqrt(sc_dot(d, d));
}

static double sc_segment_distance(const double p[3], const double a[3], const double b[3]) {
  double ab[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, ap[3] = {p[0] - a[0], p[1] - a[1], p[2] - a[2]};
  double l2 = sc_dot(ab, ab), f = l2 > 0 ? sc_dot(ap, ab) / l2 : 0;
  f = f < 0 ? 0 : (f > 1 ? 1 : f);
  double q[3] = {a[0] + f * ab[0], a[1] + f * ab[1], a[2] + f * ab[2]};
  return sc_dist(p, q);
}

/* Exact distance from p to triangle abc: inside the prism the plane distance, else the nearest edge. */
static double sc_triangle_distance(const double p[3], const double a[3], const double b[3], const double c[3]) {
  double u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, v[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
  double n[3] = {u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]};
  double nn = sc_dot(n, n);
  if (nn > 1e-30) {
    double w[3] = {p[0] - a[0], p[1] - a[1], p[2] - a[2]};
    double d = sc_dot(w, n) / nn;
    double q[3] = {p[0] - d * n[0], p[1] - d * n[1], p[2] - d * n[2]};
    int inside = 1;
    const double* t[3] = {a, b, c};
    for (int e = 0; e < 3 && inside; ++e) {
      const double *s0 = t[e], *s1 = t[(e + 1) % 3];
      double ed[3] = {s1[0] - s0[0], s1[1] - s0[1], s1[2] - s0[2]}, qd[3] = {q[0] - s0[0], q[1] - s0[1], q[2] - s0[2]};
      double cr[3] = {ed[1] * qd[2] - ed[2] * qd[1], ed[2] * qd[0] - ed[0] * qd[2], ed[0] * qd[1] - ed[1] * qd[0]};
      inside = sc_dot(cr, n) >= 0;
    }
    if (inside) return fabs(d) * sqrt(nn);
  }
  double e0 = sc_segment_distance(p, a, b), e1 = sc_segment_distance(p, b, c), e2 = sc_segment_distance(p, c, a);
  return fmin(e0, fmin(e1, e2));
}

/* Distance from p to the surface; *edge (may be NULL) receives the longest edge of the nearest
 * triangle (facets cut corners by a fraction of it where the shape bends or has a ridge). */
static double sc_surface_distance(const AvmSurface* s, const double p[3], double* edge) {
  const double* x = avm_surface_points(s);
  const int32_t* t = avm_surface_triangles(s);
  double best = INFINITY, best_edge = 0;
  for (size_t i = 0; i < avm_surface_triangle_count(s); ++i) {
    const double *a = x + 3 * t[3 * i], *b = x + 3 * t[3 * i + 1], *c = x + 3 * t[3 * i + 2];
    double r = fmax(sc_dist(a, b), sc_dist(a, c));
    if (sc_dist(p, a) - r > best) continue;
    double d = sc_triangle_distance(p, a, b, c);
    if (d < best) {
      best = d;
      best_edge = fmax(r, sc_dist(b, c));
    }
  }
  if (edge) *edge = best_edge;
  return best;
}

typedef struct ScEdge {
  int32_t lo, hi, forward; /* forward: the triangle runs lo -> hi */
  int32_t tri;
} ScEdge;

static int sc_edge_cmp(const void* x, const void* y) {
  const ScEdge *a = (const ScEdge*)x, *b = (const ScEdge*)y;
  if (a->lo != b->lo) return a->lo < b->lo ? -1 : 1;
  if (a->hi != b->hi) return a->hi < b->hi ? -1 : 1;
  return a->forward - b->forward;
}

/* Topology of a triangle surface: is it an open, consistently oriented 2-manifold (every edge on
 * one or two triangles, interior edges used once each way, no degenerate triangle, every vertex
 * used, every vertex's boundary edges two or none) in one connected piece? euler receives
 * V - E + F, boundary_edges the count of boundary edges, folds the interior edges whose two
 * triangles' normals are more than 120 degrees apart (a surface folded back on itself); returns
 * a static message, NULL when the sheet is valid. Boundary edges' vertices go into *boundary
 * (n_points flags, may be NULL). */
static double sc_normal_dot(const double* x, const int32_t* t, int32_t a, int32_t b) {
  double n[2][3];
  for (int h = 0; h < 2; ++h) {
    const int32_t* q = t + 3 * (h ? b : a);
    double u[3], v[3];
    for (int d = 0; d < 3; ++d) {
      u[d] = x[3 * q[1] + d] - x[3 * q[0] + d];
      v[d] = x[3 * q[2] + d] - x[3 * q[0] + d];
    }
    n[h][0] = u[1] * v[2] - u[2] * v[1];
    n[h][1] = u[2] * v[0] - u[0] * v[2];
    n[h][2] = u[0] * v[1] - u[1] * v[0];
  }
  return sc_dot(n[0], n[1]) / sqrt(sc_dot(n[0], n[0]) * sc_dot(n[1], n[1]));
}

static const char* sc_check_sheet(const AvmSurface* s, long* euler, long* boundary_edges, long* folds, unsigned char* boundary) {
  size_t nv = avm_surface_point_count(s), nt = avm_surface_triangle_count(s);
  const int32_t* t = avm_surface_triangles(s);
  const double* x = avm_surface_points(s);
  ScEdge* e = (ScEdge*)malloc(sizeof(ScEdge) * 3 * nt);
  int32_t* parent = (int32_t*)malloc(sizeof(int32_t) * nv);
  int* used = (int*)calloc(nv, sizeof(int));
  int* bcount = (int*)calloc(nv, sizeof(int));
  const char* fault = NULL;
  if (!e || !parent || !used || !bcount) fault = "out of memory";
  for (size_t i = 0; !fault && i < nv; ++i) parent[i] = (int32_t)i;
  for (size_t i = 0; !fault && i < nt; ++i) {
    const int32_t* q = t + 3 * i;
    if (q[0] == q[1] || q[1] == q[2] || q[0] == q[2]) fault = "a triangle repeats a vertex";
    double u[3], v[3];
    for (int d = 0; d < 3; ++d) {
      u[d] = x[3 * q[1] + d] - x[3 * q[0] + d];
      v[d] = x[3 * q[2] + d] - x[3 * q[0] + d];
    }
    double n[3] = {u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]};
    if (!(sc_dot(n, n) > 1e-18)) fault = "a triangle has zero area";
    for (int k = 0; k < 3; ++k) {
      int32_t a = q[k], b = q[(k + 1) % 3];
      e[3 * i + k] = (ScEdge){a < b ? a : b, a < b ? b : a, a < b, (int32_t)i};
      used[a] = 1;
      /* union-find for the connected components */
      int32_t ra = a, rb = b;
      while (parent[ra] != ra) ra = parent[ra] = parent[parent[ra]];
      while (parent[rb] != rb) rb = parent[rb] = parent[parent[rb]];
      if (ra != rb) parent[ra] = rb;
    }
  }
  long n_edges = 0, n_boundary = 0, n_folds = 0;
  if (!fault) {
    qsort(e, 3 * nt, sizeof *e, sc_edge_cmp);
    for (size_t i = 0; i < 3 * nt && !fault;) {
      size_t j = i;
      while (j < 3 * nt && e[j].lo == e[i].lo && e[j].hi == e[i].hi) ++j;
      ++n_edges;
      if (j - i > 2) fault = "an edge is shared by more than two triangles";
      else if (j - i == 2 && e[i].forward == e[i + 1].forward) fault = "two triangles across an edge are oppositely oriented";
      else if (j - i == 2 && sc_normal_dot(x, t, e[i].tri, e[i + 1].tri) < -0.5) ++n_folds;
      else if (j - i == 1) {
        ++n_boundary;
        bcount[e[i].lo]++;
        bcount[e[i].hi]++;
        if (boundary) boundary[e[i].lo] = boundary[e[i].hi] = 1;
      }
      i = j;
    }
  }
  for (size_t i = 0; !fault && i < nv; ++i) {
    if (!used[i]) fault = "a point is on no triangle";
    else if (bcount[i] != 0 && bcount[i] != 2) fault = "a boundary vertex is not on exactly two boundary edges (pinched)";
  }
  int roots = 0;
  for (size_t i = 0; !fault && i < nv; ++i) roots += parent[i] == (int32_t)i;
  if (!fault && roots != 1) fault = "the surface is in more than one piece";
  *euler = (long)nv - n_edges + (long)nt;
  *boundary_edges = n_boundary;
  *folds = n_folds;
  free(e);
  free(parent);
  free(used);
  free(bcount);
  return fault;
}

#endif
