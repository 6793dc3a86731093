/* Synthetic cohort: repairs and orientation of the segmentation mesher's surfaces, so that each
 * is an open manifold sheet in one piece (edges on more than two triangles and pinched vertices,
 * where more than two boundary edges meet, are cut away and the largest edge-connected piece is
 * kept) oriented as the fit expects. */
#include "avm_synth_internal.h"

#include <stdlib.h>
#include <string.h>

#include "avm_internal.h"


typedef struct EdgeRef {
  int32_t lo, hi, tri;
} EdgeRef;

static int edge_ref_cmp(const void* x, const void* y) {
  const EdgeRef *a = (const EdgeRef*)x, *b = (const EdgeRef*)y;
  if (a->lo != b->lo) return a->lo < b->lo ? -1 : 1;
  if (a->hi != b->hi) return a->hi < b->hi ? -1 : 1;
  return a->tri < b->tri ? -1 : (a->tri > b->tri);
}

static int32_t find_root(int32_t* parent, int32_t i) {
  while (parent[i] != i) i = parent[i] = parent[parent[i]];
  return i;
}

/* A new surface of the kept triangles (keep[t] != 0), unused points dropped. */
AvmSurface* avm_synth_sheet_subset(AvmContext* ctx, const AvmSurface* s, const unsigned char* keep) {
  size_t np = avm_surface_point_count(s), nt = avm_surface_triangle_count(s), kept = 0, used = 0;
  const double* x = avm_surface_points(s);
  const int32_t* t = avm_surface_triangles(s);
  int32_t* remap = (int32_t*)malloc(sizeof(int32_t) * (np ? np : 1));
  int32_t* tris = (int32_t*)malloc(sizeof(int32_t) * 3 * (nt ? nt : 1));
  double* xyz = (double*)malloc(sizeof(double) * 3 * (np ? np : 1));
  AvmSurface* out = NULL;
  if (remap && tris && xyz) {
    for (size_t i = 0; i < np; ++i) remap[i] = -1;
    for (size_t i = 0; i < nt; ++i) {
      if (!keep[i]) continue;
      for (int k = 0; k < 3; ++k) {
        int32_t v = t[3 * i + k];
        if (remap[v] < 0) {
          memcpy(xyz + 3 * used, x + 3 * v, sizeof(double) * 3);
          remap[v] = (int32_t)used++;
        }
        tris[3 * kept + k] = remap[v];
      }
      ++kept;
    }
    if (kept > 0) out = avm_surface_create(ctx, used, xyz, kept, tris);
    else avm_fail(ctx, AVM_ERR_INTERNAL, "synth (segmentation mesher): a surface lost all its triangles in the repair");
  } else {
    avm_fail(ctx, AVM_ERR_NO_MEMORY, "synth (segmentation mesher): out of memory");
  }
  free(remap);
  free(tris);
  free(xyz);
  return out;
}

/* Cosine of the angle between the normals of triangles a and b (1 when either is degenerate). */
static double normal_cos(const double* x, const int32_t* t, int32_t a, int32_t b) {
  double n[2][3];
  for (int h = 0; h < 2; ++h) {
    const int32_t* q = t + 3 * (h ? b : a);
    double u[3], v[3];
    avm_sub3(x + 3 * q[1], x + 3 * q[0], u);
    avm_sub3(x + 3 * q[2], x + 3 * q[0], v);
    avm_cross3(u, v, n[h]);
  }
  double l = avm_norm3(n[0]) * avm_norm3(n[1]);
  return l > 0 ? avm_dot3(n[0], n[1]) / l : 1.0;
}

/* Make the kept triangles' orientation agree across interior edges (breadth first from each
 * piece's first triangle, reversing neighbours that disagree): the decimators can leave some
 * triangles reversed. e is the sorted edge list. */
static void orient_consistently(int32_t* t, size_t nt, const EdgeRef* e, const unsigned char* keep) {
  int32_t* mate = (int32_t*)malloc(sizeof(int32_t) * 3 * nt); /* across edge slot k of triangle i */
  int32_t* queue = (int32_t*)malloc(sizeof(int32_t) * nt);
  unsigned char* seen = (unsigned char*)calloc(nt, 1);
  if (!mate || !queue || !seen) goto done;
  for (size_t i = 0; i < 3 * nt; ++i) mate[i] = -1;
  for (size_t i = 0; i + 1 < 3 * nt; ++i) {
    if (e[i].lo != e[i + 1].lo || e[i].hi != e[i + 1].hi) continue;
    if (i + 2 < 3 * nt && e[i + 2].lo == e[i].lo && e[i + 2].hi == e[i].hi) continue;
    int32_t a = e[i].tri, b = e[i + 1].tri;
    for (int k = 0; k < 3; ++k) {
      int32_t p = t[3 * a + k], q = t[3 * a + (k + 1) % 3];
      if ((p == e[i].lo && q == e[i].hi) || (p == e[i].hi && q == e[i].lo)) mate[3 * a + k] = b;
      p = t[3 * b + k], q = t[3 * b + (k + 1) % 3];
      if ((p == e[i].lo && q == e[i].hi) || (p == e[i].hi && q == e[i].lo)) mate[3 * b + k] = a;
    }
  }
  for (size_t start = 0; start < nt; ++start) {
    if (!keep[start] || seen[start]) continue;
    size_t head = 0, tail = 0;
    queue[tail++] = (int32_t)start;
    seen[start] = 1;
    while (head < tail) {
      int32_t a = queue[head++];
      for (int k = 0; k < 3; ++k) {
        int32_t b = mate[3 * a + k];
        if (b < 0 || !keep[b] || seen[b]) continue;
        int32_t p = t[3 * a + k], q = t[3 * a + (k + 1) % 3];
        int agrees = 0; /* b must run q -> p */
        for (int j = 0; j < 3; ++j) agrees |= t[3 * b + j] == q && t[3 * b + (j + 1) % 3] == p;
        if (!agrees) {
          int32_t tmp = t[3 * b + 1];
          t[3 * b + 1] = t[3 * b + 2];
          t[3 * b + 2] = tmp;
          int32_t m1 = mate[3 * b], m2 = mate[3 * b + 1], m3 = mate[3 * b + 2];
          /* edges (0,1),(1,2),(2,0) become (0,2'),(2',1'),(1',0): slot 0 <- old slot 2, slot 1 <- old 1, slot 2 <- old 0 */
          mate[3 * b] = m3;
          mate[3 * b + 1] = m2;
          mate[3 * b + 2] = m1;
        }
        seen[b] = 1;
        queue[tail++] = b;
      }
    }
  }
done:
  free(mate);
  free(queue);
  free(seen);
}

/* One pass: drop triangles on edges with more than two triangles, make the orientation consistent,
 * drop triangles around pinched vertices (more than two boundary edges) and both triangles of a
 * fold (normals over 120 degrees apart), keep the largest edge-connected piece. *changed: whether
 * any triangle went. */
static AvmSurface* repair_pass(AvmContext* ctx, const AvmSurface* s, int* changed) {
  size_t np = avm_surface_point_count(s), nt = avm_surface_triangle_count(s);
  const double* x = avm_surface_points(s);
  int32_t* t = (int32_t*)malloc(sizeof(int32_t) * 3 * (nt ? nt : 1));
  if (t) memcpy(t, avm_surface_triangles(s), sizeof(int32_t) * 3 * nt);
  EdgeRef* e = (EdgeRef*)malloc(sizeof(EdgeRef) * 3 * nt);
  unsigned char* keep = (unsigned char*)malloc(nt);
  int* bcount = (int*)calloc(np, sizeof(int));
  int32_t* parent = (int32_t*)malloc(sizeof(int32_t) * nt);
  size_t* size = (size_t*)calloc(nt, sizeof(size_t));
  AvmSurface* out = NULL;
  if (!t || !e || !keep || !bcount || !parent || !size) {
    avm_fail(ctx, AVM_ERR_NO_MEMORY, "synth (segmentation mesher): out of memory");
    goto done;
  }
  for (size_t i = 0; i < nt; ++i) {
    keep[i] = 1;
    parent[i] = (int32_t)i;
    for (int k = 0; k < 3; ++k) {
      int32_t a = t[3 * i + k], b = t[3 * i + (k + 1) % 3];
      e[3 * i + k] = (EdgeRef){a < b ? a : b, a < b ? b : a, (int32_t)i};
    }
  }
  qsort(e, 3 * nt, sizeof *e, edge_ref_cmp);
  for (size_t i = 0; i < 3 * nt;) {
    size_t j = i;
    while (j < 3 * nt && e[j].lo == e[i].lo && e[j].hi == e[i].hi) ++j;
    if (j - i > 2)
      for (size_t q = i; q < j; ++q) keep[e[q].tri] = 0;
    else if (j - i == 1) {
      bcount[e[i].lo]++;
      bcount[e[i].hi]++;
    }
    i = j;
  }
  orient_consistently(t, nt, e, keep);
  for (size_t i = 0; i < nt; ++i)
    for (int k = 0; k < 3; ++k)
      if (bcount[t[3 * i + k]] > 2) keep[i] = 0;
  for (size_t i = 0; i + 1 < 3 * nt; ++i) /* folds: neighbours whose normals are over 120 degrees apart */
    if (e[i].lo == e[i + 1].lo && e[i].hi == e[i + 1].hi && normal_cos(x, t, e[i].tri, e[i + 1].tri) < -0.5)
      keep[e[i].tri] = keep[e[i + 1].tri] = 0;
  for (size_t i = 0; i < 3 * nt;) { /* union over interior edges of kept triangles */
    size_t j = i;
    while (j < 3 * nt && e[j].lo == e[i].lo && e[j].hi == e[i].hi) ++j;
    if (j - i == 2 && keep[e[i].tri] && keep[e[i + 1].tri]) {
      int32_t a = find_root(parent, e[i].tri), b = find_root(parent, e[i + 1].tri);
      if (a != b) parent[a] = b;
    }
    i = j;
  }
  int32_t best = -1;
  for (size_t i = 0; i < nt; ++i)
    if (keep[i]) {
      int32_t root = find_root(parent, (int32_t)i);
      if (++size[root] > (best < 0 ? 0 : size[best])) best = root;
    }
  *changed = 0;
  for (size_t i = 0; i < nt; ++i) {
    if (keep[i] && find_root(parent, (int32_t)i) != best) keep[i] = 0;
    *changed |= !keep[i];
  }
  {
    AvmSurface* reoriented = avm_surface_create(ctx, np, avm_surface_points(s), nt, t);
    out = reoriented ? avm_synth_sheet_subset(ctx, reoriented, keep) : NULL;
    avm_surface_destroy(reoriented);
  }
done:
  free(t);
  free(e);
  free(keep);
  free(bcount);
  free(parent);
  free(size);
  return out;
}

/* Repeat the pass until nothing changes (at most 20 times); consumes s. */
AvmSurface* avm_synth_sheet_repair(AvmContext* ctx, AvmSurface* s) {
  for (int pass = 0; s && pass < 20; ++pass) {
    int changed = 0;
    AvmSurface* next = repair_pass(ctx, s, &changed);
    avm_surface_destroy(s);
    s = next;
    if (!changed) break;
  }
  return s;
}

/* Vector area (sum of triangle cross products / 2). */
void avm_synth_sheet_vector_area(const AvmSurface* s, double out[3]) {
  const double* x = avm_surface_points(s);
  const int32_t* t = avm_surface_triangles(s);
  out[0] = out[1] = out[2] = 0;
  for (size_t i = 0; i < avm_surface_triangle_count(s); ++i) {
    double u[3], v[3], c[3];
    avm_sub3(x + 3 * t[3 * i + 1], x + 3 * t[3 * i], u);
    avm_sub3(x + 3 * t[3 * i + 2], x + 3 * t[3 * i], v);
    avm_cross3(u, v, c);
    for (int d = 0; d < 3; ++d) out[d] += 0.5 * c[d];
  }
}

/* Reverse every triangle when want is negative (the surface owns a copy: rebuilt). */
AvmSurface* avm_synth_sheet_orient(AvmContext* ctx, AvmSurface* s, double want) {
  if (!s || want >= 0) return s;
  size_t nt = avm_surface_triangle_count(s);
  int32_t* tris = (int32_t*)malloc(sizeof(int32_t) * 3 * nt);
  if (!tris) {
    avm_surface_destroy(s);
    avm_fail(ctx, AVM_ERR_NO_MEMORY, "synth (segmentation mesher): out of memory");
    return NULL;
  }
  const int32_t* t = avm_surface_triangles(s);
  for (size_t i = 0; i < nt; ++i) {
    tris[3 * i] = t[3 * i];
    tris[3 * i + 1] = t[3 * i + 2];
    tris[3 * i + 2] = t[3 * i + 1];
  }
  AvmSurface* out = avm_surface_create(ctx, avm_surface_point_count(s), avm_surface_points(s), nt, tris);
  free(tris);
  avm_surface_destroy(s);
  return out;
}

/* Sum over triangles of area x (normal . outward radial direction from the valve axis). */
double avm_synth_sheet_outwardness(const AvmSurface* s, const double axis_point[3], const double axis[3]) {
  const double* x = avm_surface_points(s);
  const int32_t* t = avm_surface_triangles(s);
  double sum = 0;
  for (size_t i = 0; i < avm_surface_triangle_count(s); ++i) {
    const double *a = x + 3 * t[3 * i], *b = x + 3 * t[3 * i + 1], *c = x + 3 * t[3 * i + 2];
    double u[3], v[3], n[3], r[3];
    avm_sub3(b, a, u);
    avm_sub3(c, a, v);
    avm_cross3(u, v, n);
    for (int d = 0; d < 3; ++d) r[d] = (a[d] + b[d] + c[d]) / 3.0 - axis_point[d];
    double along = avm_dot3(r, axis);
    for (int d = 0; d < 3; ++d) r[d] -= along * axis[d];
    sum += avm_dot3(n, r);
  }
  return sum;
}
