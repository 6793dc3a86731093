/* Synthetic cohort: a component's triangles (vtkDelaunay2D in the flat map, then 3D Lawson flips). */
#include "avm_synth_component.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "avm_internal.h"

/* ================================================================== triangulation */

static double signed_area2(const double* a, const double* b, const double* c) {
  return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
}

/* Keep triangle (i, j, k) of flat coordinates xy when keep says so; orient it counter-clockwise
 * (which is X_u x X_v on the surface) and store it as ids map[i], map[j], map[k]. */
static size_t keep_oriented(const double* xy, const int32_t* tri, const int32_t* map, int32_t* out, size_t n_out) {
  int32_t a = tri[0], b = tri[1], c = tri[2];
  double area = signed_area2(xy + 2 * a, xy + 2 * b, xy + 2 * c);
  if (area < 0) {
    int32_t t = b;
    b = c;
    c = t;
  }
  int32_t ma = map ? map[a] : a, mb = map ? map[b] : b, mc = map ? map[c] : c;
  if (ma == mb || mb == mc || ma == mc) return n_out;
  out[3 * n_out] = ma;
  out[3 * n_out + 1] = mb;
  out[3 * n_out + 2] = mc;
  return n_out + 1;
}

/* Triangulate a leaflet lens: drop hull triangles whose centroid lies outside 0 < y < w(s). */
AvmStatus synth_triangulate_leaflet(AvmContext* ctx, const Component* c, const SampleList* pts, int32_t** tris, size_t* n_tris) {
  double* xy = (double*)malloc(sizeof(double) * 2 * pts->n);
  if (!xy) return avm_fail(ctx, AVM_ERR_NO_MEMORY, "synth: out of memory");
  for (size_t i = 0; i < pts->n; ++i) {
    xy[2 * i] = pts->a[i].x;
    xy[2 * i + 1] = pts->a[i].y;
  }
  int32_t* raw = NULL;
  size_t n_raw = 0;
  AvmStatus st = avm_synth_triangulate_2d(ctx, pts->n, xy, &raw, &n_raw);
  size_t kept = 0;
  double tiny = 1e-10 * c->xs[TAB] * c->width_max;
  for (size_t t = 0; st == AVM_OK && t < n_raw; ++t) {
    const int32_t* tri = raw + 3 * t;
    const double *a = xy + 2 * tri[0], *b = xy + 2 * tri[1], *d = xy + 2 * tri[2];
    double cx = (a[0] + b[0] + d[0]) / 3.0, cy = (a[1] + b[1] + d[1]) / 3.0;
    if (fabs(signed_area2(a, b, d)) <= tiny) continue;
    if (cy <= 0.0 || cy >= synth_table_at(c->ws, synth_leaflet_s_of_x(c, cx))) continue;
    kept = keep_oriented(xy, tri, NULL, raw, kept);
  }
  free(xy);
  if (st != AVM_OK) {
    free(raw);
    return st;
  }
  *tris = raw;
  *n_tris = kept;
  return AVM_OK;
}

/* Triangulate the periodic wall strip: replicate points within `band` of the seam on the
 * other side, keep triangles whose centroid lies in [0, perimeter), map copies back. */
AvmStatus synth_triangulate_wall(AvmContext* ctx, const Component* c, const SampleList* pts, double band, int32_t** tris,
                                  size_t* n_tris) {
  size_t cap = 2 * pts->n;
  double* xy = (double*)malloc(sizeof(double) * 2 * cap);
  int32_t* map = (int32_t*)malloc(sizeof(int32_t) * cap);
  if (!xy || !map) {
    free(xy);
    free(map);
    return avm_fail(ctx, AVM_ERR_NO_MEMORY, "synth: out of memory");
  }
  size_t n = 0;
  double L = c->perimeter;
  for (size_t i = 0; i < pts->n; ++i) {
    xy[2 * n] = pts->a[i].x;
    xy[2 * n + 1] = pts->a[i].y;
    map[n++] = (int32_t)i;
  }
  for (size_t i = 0; i < pts->n; ++i) {
    double x = pts->a[i].x;
    if (x < band || x > L - band) {
      xy[2 * n] = x < band ? x + L : x - L;
      xy[2 * n + 1] = pts->a[i].y;
      map[n++] = (int32_t)i;
    }
  }
  int32_t* raw = NULL;
  size_t n_raw = 0;
  AvmStatus st = avm_synth_triangulate_2d(ctx, n, xy, &raw, &n_raw);
  size_t kept = 0;
  for (size_t t = 0; st == AVM_OK && t < n_raw; ++t) {
    const int32_t* tri = raw + 3 * t;
    double cx = (xy[2 * tri[0]] + xy[2 * tri[1]] + xy[2 * tri[2]]) / 3.0;
    if (cx < 0.0 || cx >= L) continue;
    kept = keep_oriented(xy, tri, map, raw, kept);
  }
  free(xy);
  free(map);
  if (st != AVM_OK) {
    free(raw);
    return st;
  }
  *tris = raw;
  *n_tris = kept;
  return AVM_OK;
}

/* ================================================================== 3D edge flips */

/* The flat map stretches lengths by up to ~1.5 (a leaflet's attachment line is about twice as
 * long as its free edge), so its Delaunay triangles are skewed on the surface. Flipping every
 * interior edge whose two opposite 3D angles sum to more than pi makes the mesh Delaunay in 3D
 * (Lawson's algorithm on the surface); a flip is only done when the quad is strictly convex in
 * the flat domain, so the flat triangulation and hence the surface never folds. */
typedef struct HalfEdge {
  int32_t lo, hi, tri;
  int slot;
} HalfEdge;

static int half_edge_cmp(const void* x, const void* y) {
  const HalfEdge *a = (const HalfEdge*)x, *b = (const HalfEdge*)y;
  if (a->lo != b->lo) return a->lo < b->lo ? -1 : 1;
  if (a->hi != b->hi) return a->hi < b->hi ? -1 : 1;
  return a->tri < b->tri ? -1 : (a->tri > b->tri);
}

/* nbr[3t + k] = the triangle across edge k (T[k] -> T[k+1]) of triangle t, or -1. */
static int build_adjacency(const int32_t* tris, size_t nt, int32_t* nbr) {
  HalfEdge* he = (HalfEdge*)malloc(sizeof(HalfEdge) * 3 * nt);
  if (!he) return 0;
  for (size_t t = 0; t < nt; ++t)
    for (int k = 0; k < 3; ++k) {
      int32_t a = tris[3 * t + k], b = tris[3 * t + (k + 1) % 3];
      he[3 * t + k] = (HalfEdge){a < b ? a : b, a < b ? b : a, (int32_t)t, k};
      nbr[3 * t + k] = -1;
    }
  qsort(he, 3 * nt, sizeof *he, half_edge_cmp);
  for (size_t i = 0; i + 1 < 3 * nt; ++i) {
    if (he[i].lo != he[i + 1].lo || he[i].hi != he[i + 1].hi) continue;
    if (i + 2 < 3 * nt && he[i + 2].lo == he[i].lo && he[i + 2].hi == he[i].hi) continue; /* non-manifold: leave it */
    nbr[3 * he[i].tri + he[i].slot] = he[i + 1].tri;
    nbr[3 * he[i + 1].tri + he[i + 1].slot] = he[i].tri;
    ++i;
  }
  free(he);
  return 1;
}

static double angle_at(const double* p, const double* a, const double* b) {
  double u[3] = {a[0] - p[0], a[1] - p[1], a[2] - p[2]}, v[3] = {b[0] - p[0], b[1] - p[1], b[2] - p[2]}, c[3];
  avm_cross3(u, v, c);
  return atan2(avm_norm3(c), u[0] * v[0] + u[1] * v[1] + u[2] * v[2]);
}

/* Flat position of vertex i unwrapped next to the reference x (the wall is periodic). */
static void flat_near(const SampleList* pts, int32_t i, double ref_x, double period, double out[2]) {
  out[0] = pts->a[i].x;
  out[1] = pts->a[i].y;
  if (period > 0) out[0] -= period * floor((out[0] - ref_x) / period + 0.5);
}

/* In triangle t, the slot whose edge runs from vertex a to vertex b, or -1. */
static int edge_slot(const int32_t* tris, int32_t t, int32_t a, int32_t b) {
  for (int k = 0; k < 3; ++k)
    if (tris[3 * t + k] == a && tris[3 * t + (k + 1) % 3] == b) return k;
  return -1;
}

static void set_neighbour(const int32_t* tris, int32_t* nbr, int32_t t, int32_t a, int32_t b, int32_t value) {
  if (t < 0) return;
  int k = edge_slot(tris, t, a, b);
  if (k >= 0) nbr[3 * t + k] = value;
}

/* Flip edge k1 of t1 (a -> b, opposite c) shared with t2 (b -> a, opposite d) when the 3D
 * Delaunay test fails and the flat quad a d b c is strictly convex. Returns 1 when flipped. */
static int try_flip(const double* P, const SampleList* pts, double period, int32_t* tris, int32_t* nbr, int32_t t1, int k1) {
  int32_t t2 = nbr[3 * t1 + k1];
  if (t2 < 0) return 0;
  int32_t* T1 = tris + 3 * t1;
  int32_t* T2 = tris + 3 * t2;
  int32_t a = T1[k1], b = T1[(k1 + 1) % 3], c = T1[(k1 + 2) % 3];
  int k2 = edge_slot(tris, t2, b, a);
  if (k2 < 0) return 0; /* not consistently oriented: leave it */
  int32_t d = T2[(k2 + 2) % 3];
  if (c == d) return 0;
  if (angle_at(P + 3 * c, P + 3 * a, P + 3 * b) + angle_at(P + 3 * d, P + 3 * a, P + 3 * b) <= AVM_SYNTH_PI + 1e-9) return 0;
  double fa[2], fb[2], fc[2], fd[2];
  flat_near(pts, a, pts->a[a].x, period, fa);
  flat_near(pts, b, fa[0], period, fb);
  flat_near(pts, c, fa[0], period, fc);
  flat_near(pts, d, fa[0], period, fd);
  double scale = (fb[0] - fa[0]) * (fb[0] - fa[0]) + (fb[1] - fa[1]) * (fb[1] - fa[1]);
  if (signed_area2(fa, fd, fc) <= 1e-6 * scale || signed_area2(fd, fb, fc) <= 1e-6 * scale) return 0;
  int32_t n_bc = nbr[3 * t1 + (k1 + 1) % 3], n_ca = nbr[3 * t1 + (k1 + 2) % 3];
  int32_t n_ad = nbr[3 * t2 + (k2 + 1) % 3], n_db = nbr[3 * t2 + (k2 + 2) % 3];
  /* new t1 = (a, d, c), new t2 = (d, b, c) */
  T1[0] = a, T1[1] = d, T1[2] = c;
  T2[0] = d, T2[1] = b, T2[2] = c;
  nbr[3 * t1] = n_ad, nbr[3 * t1 + 1] = t2, nbr[3 * t1 + 2] = n_ca;
  nbr[3 * t2] = n_db, nbr[3 * t2 + 1] = n_bc, nbr[3 * t2 + 2] = t1;
  set_neighbour(tris, nbr, n_ad, d, a, t1); /* n_ad held edge d -> a, it pointed to t2 */
  set_neighbour(tris, nbr, n_bc, c, b, t2); /* n_bc held edge c -> b, it pointed to t1 */
  return 1;
}

/* Lawson flips over all interior edges until none applies (at most 30 sweeps); 0 when out of
 * memory (the mesh is then left as it was). */
int synth_flip_to_3d_delaunay(const double* P, const SampleList* pts, double period, int32_t* tris, size_t nt) {
  int32_t* nbr = (int32_t*)malloc(sizeof(int32_t) * 3 * nt);
  if (!nbr || !build_adjacency(tris, nt, nbr)) {
    free(nbr);
    return 0;
  }
  for (int sweep = 0; sweep < 30; ++sweep) {
    int flips = 0;
    for (size_t t = 0; t < nt; ++t)
      for (int k = 0; k < 3; ++k)
        if (nbr[3 * t + k] > (int32_t)t) flips += try_flip(P, pts, period, tris, nbr, (int32_t)t, k);
    if (flips == 0) break;
  }
  free(nbr);
  return 1;
}
