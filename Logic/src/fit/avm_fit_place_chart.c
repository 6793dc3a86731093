/* A target surface embedded in the plane (avm_fit_place.h): topology checks, hole fans,
 * mean-value weights, the Tutte system (solved by the Eigen bridge) and point location. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "avm_fit_place.h"
#include "avm_vec3.h"

typedef struct EdgeRef {
  int32_t a, b, t; /* a < b; triangle t */
} EdgeRef;

static int edge_cmp(const void* p, const void* q) {
  const EdgeRef *x = (const EdgeRef*)p, *y = (const EdgeRef*)q;
  if (x->a != y->a) return x->a < y->a ? -1 : 1;
  if (x->b != y->b) return x->b < y->b ? -1 : 1;
  return (x->t > y->t) - (x->t < y->t);
}

void avm_place_chart_free(AvmPlaceChart* c) {
  free(c->xyz), free(c->tri), free(c->loop_offset), free(c->loop), free(c->turn), free(c->uv);
  free(c->cell_offset), free(c->cell_item), free(c->cell_shift);
  memset(c, 0, sizeof *c);
}

static int fail(char* why, size_t n, const char* text, long a) {
  if (why && n) snprintf(why, n, text, a);
  return 0;
}

/* Sorted edge references of the kept triangles (3 per triangle); NULL when out of memory. */
static EdgeRef* sorted_edges(const AvmPlaceChart* c, size_t* count) {
  EdgeRef* e = (EdgeRef*)malloc(3 * (size_t)c->nt * sizeof(EdgeRef) + 1);
  if (!e) return NULL;
  size_t m = 0;
  for (int32_t t = 0; t < c->nt; ++t) {
    const int32_t* v = c->tri + 3 * t;
    if (v[0] < 0) continue;
    for (int k = 0; k < 3; ++k) {
      int32_t a = v[k], b = v[(k + 1) % 3];
      e[m].a = a < b ? a : b, e[m].b = a < b ? b : a, e[m].t = t, ++m;
    }
  }
  qsort(e, m, sizeof *e, edge_cmp);
  *count = m;
  return e;
}

static int32_t find_root(int32_t* parent, int32_t x) {
  while (parent[x] != x) x = parent[x] = parent[parent[x]];
  return x;
}

int avm_place_chart_init(AvmPlaceChart* c, const double* xyz, int32_t n_v, const int32_t* tri, int32_t n_t, char* why,
                         size_t why_size) {
  memset(c, 0, sizeof *c);
  c->n_surface_vertices = c->nv = n_v, c->n_surface_triangles = c->nt = n_t;
  c->xyz = (double*)malloc(3 * (size_t)n_v * sizeof(double) + 1);
  c->tri = (int32_t*)malloc(3 * (size_t)n_t * sizeof(int32_t) + 1);
  if (!c->xyz || !c->tri) return fail(why, why_size, "out of memory for %ld vertices", n_v);
  memcpy(c->xyz, xyz, 3 * (size_t)n_v * sizeof(double));
  memcpy(c->tri, tri, 3 * (size_t)n_t * sizeof(int32_t));
  for (int32_t t = 0; t < n_t; ++t) { /* triangles that repeat a vertex have no area and no edges */
    int32_t* v = c->tri + 3 * t;
    if (v[0] == v[1] || v[1] == v[2] || v[0] == v[2] || v[0] < 0 || v[1] < 0 || v[2] < 0 || v[0] >= n_v ||
        v[1] >= n_v || v[2] >= n_v)
      v[0] = -1;
  }
  size_t m = 0;
  EdgeRef* e = sorted_edges(c, &m);
  int32_t* parent = (int32_t*)malloc((size_t)n_t * sizeof(int32_t) + 1);
  int32_t* size = (int32_t*)calloc((size_t)n_t + 1, sizeof(int32_t));
  if (!e || !parent || !size) {
    free(e), free(parent), free(size);
    return fail(why, why_size, "out of memory for %ld triangles", n_t);
  }
  for (int32_t t = 0; t < n_t; ++t) parent[t] = t;
  long nonmanifold = 0;
  for (size_t i = 0; i < m;) {
    size_t j = i + 1;
    while (j < m && e[j].a == e[i].a && e[j].b == e[i].b) ++j;
    if (j - i > 2) ++nonmanifold;
    for (size_t k = i + 1; k < j; ++k) {
      int32_t ra = find_root(parent, e[i].t), rb = find_root(parent, e[k].t);
      if (ra != rb) parent[ra] = rb;
    }
    i = j;
  }
  if (nonmanifold) {
    free(e), free(parent), free(size);
    return fail(why, why_size, "%ld non-manifold edges (more than two triangles on an edge)", nonmanifold);
  }
  int32_t best = -1;
  for (int32_t t = 0; t < n_t; ++t)
    if (c->tri[3 * t] >= 0) {
      int32_t r = find_root(parent, t);
      if (++size[r] > (best >= 0 ? size[best] : 0)) best = r;
    }
  if (best < 0) {
    free(e), free(parent), free(size);
    return fail(why, why_size, "no triangle with area (%ld given)", n_t);
  }
  for (int32_t t = 0; t < n_t; ++t)
    if (c->tri[3 * t] >= 0 && find_root(parent, t) != best) c->tri[3 * t] = -1, ++c->island_triangles;
  free(parent), free(size), free(e);
  e = sorted_edges(c, &m);
  if (!e) return fail(why, why_size, "out of memory for %ld triangles", n_t);
  /* boundary edges (one triangle); every boundary vertex must have exactly two */
  int32_t* bdeg = (int32_t*)calloc((size_t)n_v + 1, sizeof(int32_t));
  int32_t* bnext = (int32_t*)malloc(2 * (size_t)n_v * sizeof(int32_t) + 1);
  if (!bdeg || !bnext) {
    free(e), free(bdeg), free(bnext);
    return fail(why, why_size, "out of memory for %ld vertices", n_v);
  }
  long bad_vertex = 0;
  for (size_t i = 0; i < m;) {
    size_t j = i + 1;
    while (j < m && e[j].a == e[i].a && e[j].b == e[i].b) ++j;
    if (j - i == 1) {
      const int32_t a = e[i].a, b = e[i].b;
      if (bdeg[a] < 2) bnext[2 * a + bdeg[a]] = b;
      if (bdeg[b] < 2) bnext[2 * b + bdeg[b]] = a;
      ++bdeg[a], ++bdeg[b];
    }
    i = j;
  }
  for (int32_t v = 0; v < n_v; ++v) bad_vertex += bdeg[v] != 0 && bdeg[v] != 2;
  free(e);
  if (bad_vertex) {
    free(bdeg), free(bnext);
    return fail(why, why_size, "%ld non-manifold boundary vertices (not two boundary edges each)", bad_vertex);
  }
  size_t nb = 0;
  for (int32_t v = 0; v < n_v; ++v) nb += bdeg[v] == 2;
  c->loop = (int32_t*)malloc((nb + 1) * sizeof(int32_t));
  c->loop_offset = (int32_t*)malloc((nb + 2) * sizeof(int32_t));
  if (!c->loop || !c->loop_offset) {
    free(bdeg), free(bnext);
    return fail(why, why_size, "out of memory for %ld boundary vertices", (long)nb);
  }
  size_t used = 0;
  c->loop_offset[0] = 0;
  for (int32_t v0 = 0; v0 < n_v; ++v0) {
    if (bdeg[v0] != 2) continue;
    int32_t prev = -1, v = v0;
    while (bdeg[v] == 2) { /* walk the loop, marking visited vertices */
      c->loop[used++] = v;
      bdeg[v] = 3;
      int32_t next = bnext[2 * v] != prev ? bnext[2 * v] : bnext[2 * v + 1];
      if (bdeg[next] != 2) {
        if (bdeg[bnext[2 * v + 1]] == 2) next = bnext[2 * v + 1];
        else if (bdeg[bnext[2 * v]] == 2) next = bnext[2 * v];
      }
      prev = v, v = next;
    }
    c->loop_offset[++c->n_loops] = (int32_t)used;
  }
  free(bdeg), free(bnext);
  return 1;
}

int avm_place_chart_fill_holes(AvmPlaceChart* c, int32_t keep_a, int32_t keep_b) {
  int32_t holes = 0, fan = 0;
  for (int32_t k = 0; k < c->n_loops; ++k)
    if (k != keep_a && k != keep_b) ++holes, fan += c->loop_offset[k + 1] - c->loop_offset[k];
  if (!holes) return 1;
  double* xyz = (double*)realloc(c->xyz, 3 * ((size_t)c->nv + holes) * sizeof(double));
  if (!xyz) return 0;
  c->xyz = xyz;
  int32_t* tri = (int32_t*)realloc(c->tri, 3 * ((size_t)c->nt + fan) * sizeof(int32_t));
  if (!tri) return 0;
  c->tri = tri;
  for (int32_t k = 0; k < c->n_loops; ++k) {
    if (k == keep_a || k == keep_b) continue;
    const int32_t b = c->loop_offset[k], e = c->loop_offset[k + 1], centre = c->nv++;
    double* p = c->xyz + 3 * centre;
    p[0] = p[1] = p[2] = 0;
    for (int32_t i = b; i < e; ++i)
      for (int d = 0; d < 3; ++d) p[d] += c->xyz[3 * c->loop[i] + d] / (double)(e - b);
    /* the fan turns as the mesh does: against the direction its boundary edge runs in its triangle */
    int reverse = 0;
    const int32_t from = c->loop[b], to = c->loop[b + 1 < e ? b + 1 : b];
    for (int32_t t = 0; t < c->n_surface_triangles; ++t) {
      const int32_t* v = c->tri + 3 * t;
      if (v[0] < 0) continue;
      for (int j = 0; j < 3; ++j)
        if (v[j] == from && v[(j + 1) % 3] == to) reverse = 1;
    }
    for (int32_t i = b; i < e; ++i) {
      int32_t* t = c->tri + 3 * c->nt++;
      const int32_t a = c->loop[i], a1 = c->loop[i + 1 < e ? i + 1 : b];
      t[0] = reverse ? a1 : a, t[1] = reverse ? a : a1, t[2] = centre;
    }
    ++c->holes_filled;
  }
  return 1;
}

/* Mean-value weight contributions of one triangle to its three edges (Floater 2003): the edge
 * (a, b) gets (tan(alpha_a / 2) + tan(alpha_b / 2)) / |ab|, alpha the triangle's corner angles. */
static void triangle_weights(const double* xyz, const int32_t* v, double w[3]) {
  double ang[3], len[3];
  for (int k = 0; k < 3; ++k) {
    double e1[3], e2[3];
    avm_sub3(xyz + 3 * v[(k + 1) % 3], xyz + 3 * v[k], e1);
    avm_sub3(xyz + 3 * v[(k + 2) % 3], xyz + 3 * v[k], e2);
    double n1 = avm_norm3(e1), n2 = avm_norm3(e2), cr[3];
    avm_cross3(e1, e2, cr);
    double a = n1 > 0 && n2 > 0 ? atan2(avm_norm3(cr), avm_dot3(e1, e2)) : AVM_PI / 3;
    ang[k] = a < 1e-6 ? 1e-6 : a > AVM_PI - 1e-6 ? AVM_PI - 1e-6 : a;
    len[k] = n1; /* edge k: v[k] -> v[k+1] */
  }
  for (int k = 0; k < 3; ++k) {
    double l = len[k] > 1e-6 ? len[k] : 1e-6; /* mm: a collapsed edge glues, without overflowing the system */
    w[k] = (tan(0.5 * ang[k]) + tan(0.5 * ang[(k + 1) % 3])) / l;
  }
}

/* Lifted u of vertex j as seen from vertex i of a tube: the period that brings it nearest. */
static double lift(const AvmPlaceChart* c, int32_t i, int32_t j) {
  return c->periodic ? c->uv[2 * j] + floor(c->turn[i] - c->turn[j] + 0.5) : c->uv[2 * j];
}

static int build_locator(AvmPlaceChart* c) {
  double lo[2] = {HUGE_VAL, HUGE_VAL}, hi[2] = {-HUGE_VAL, -HUGE_VAL};
  for (int32_t t = 0; t < c->nt; ++t) {
    const int32_t* v = c->tri + 3 * t;
    if (v[0] < 0) continue;
    for (int k = 0; k < 3; ++k) {
      double uv[2] = {lift(c, v[0], v[k]), c->uv[2 * v[k] + 1]};
      for (int d = 0; d < 2; ++d) lo[d] = uv[d] < lo[d] ? uv[d] : lo[d], hi[d] = uv[d] > hi[d] ? uv[d] : hi[d];
    }
  }
  if (c->periodic) lo[0] = 0, hi[0] = 1;
  if (!(hi[0] > lo[0]) || !(hi[1] > lo[1])) return 0;
  const double side = sqrt((double)c->nt / 2.0) + 1;
  const double aspect = (hi[0] - lo[0]) / (hi[1] - lo[1]);
  c->gu = (int32_t)fmax(1, fmin(4096, side * sqrt(aspect)));
  c->gv = (int32_t)fmax(1, fmin(4096, side / sqrt(aspect)));
  c->u0 = lo[0], c->v0 = lo[1], c->du = (hi[0] - lo[0]) / c->gu, c->dv = (hi[1] - lo[1]) / c->gv;
  const size_t cells = (size_t)c->gu * c->gv;
  c->cell_offset = (int32_t*)calloc(cells + 2, sizeof(int32_t));
  if (!c->cell_offset) return 0;
  for (int pass = 0; pass < 2; ++pass) {
    for (int32_t t = 0; t < c->nt; ++t) {
      const int32_t* v = c->tri + 3 * t;
      if (v[0] < 0) continue;
      double ulo = HUGE_VAL, uhi = -HUGE_VAL, vlo = HUGE_VAL, vhi = -HUGE_VAL;
      for (int k = 0; k < 3; ++k) {
        double u = lift(c, v[0], v[k]), w = c->uv[2 * v[k] + 1];
        ulo = fmin(ulo, u), uhi = fmax(uhi, u), vlo = fmin(vlo, w), vhi = fmax(vhi, w);
      }
      const int shifts = c->periodic ? 3 : 1;
      for (int sh = 0; sh < shifts; ++sh) {
        const double shift = c->periodic ? (double)(sh - 1) - floor(ulo) : 0.0;
        if (c->periodic && (ulo + shift >= 1 || uhi + shift < 0)) continue;
        int32_t i0 = (int32_t)floor((ulo + shift - c->u0) / c->du), i1 = (int32_t)floor((uhi + shift - c->u0) / c->du);
        int32_t j0 = (int32_t)floor((vlo - c->v0) / c->dv), j1 = (int32_t)floor((vhi - c->v0) / c->dv);
        i0 = i0 < 0 ? 0 : i0, j0 = j0 < 0 ? 0 : j0, i1 = i1 >= c->gu ? c->gu - 1 : i1, j1 = j1 >= c->gv ? c->gv - 1 : j1;
        for (int32_t j = j0; j <= j1; ++j)
          for (int32_t i = i0; i <= i1; ++i) {
            const size_t cell = (size_t)j * c->gu + i;
            if (pass == 0)
              ++c->cell_offset[cell + 1];
            else {
              const int32_t at = c->cell_offset[cell]++;
              c->cell_item[at] = t;
              c->cell_shift[at] = (int8_t)shift;
            }
          }
      }
    }
    if (pass == 0) {
      for (size_t k = 0; k < cells; ++k) c->cell_offset[k + 1] += c->cell_offset[k];
      c->cell_item = (int32_t*)malloc((size_t)c->cell_offset[cells] * sizeof(int32_t) + 1);
      c->cell_shift = (int8_t*)malloc((size_t)c->cell_offset[cells] + 1);
      if (!c->cell_item || !c->cell_shift) return 0;
    } else {
      for (size_t k = cells; k > 0; --k) c->cell_offset[k] = c->cell_offset[k - 1];
      c->cell_offset[0] = 0;
    }
  }
  return 1;
}

int avm_place_chart_solve(AvmContext* ctx, AvmPlaceChart* c, const uint8_t* fixed, char* why, size_t why_size) {
  (void)ctx;
  int32_t* index = (int32_t*)malloc((size_t)c->nv * sizeof(int32_t) + 1);
  uint8_t* in_chart = (uint8_t*)calloc((size_t)c->nv + 1, 1);
  size_t m = 0;
  EdgeRef* e = sorted_edges(c, &m);
  double* tw = (double*)malloc(3 * (size_t)c->nt * sizeof(double) + 1);
  if (!index || !in_chart || !e || !tw) {
    free(index), free(in_chart), free(e), free(tw);
    return fail(why, why_size, "out of memory for %ld triangles", c->nt);
  }
  for (int32_t t = 0; t < c->nt; ++t)
    if (c->tri[3 * t] >= 0) {
      triangle_weights(c->xyz, c->tri + 3 * t, tw + 3 * t);
      for (int k = 0; k < 3; ++k) in_chart[c->tri[3 * t + k]] = 1;
    }
  int32_t n = 0;
  for (int32_t v = 0; v < c->nv; ++v) index[v] = in_chart[v] && !(v < c->n_surface_vertices && fixed[v]) ? n++ : -1;
  int32_t* row = (int32_t*)malloc((4 * m + (size_t)n + 1) * sizeof(int32_t));
  int32_t* col = (int32_t*)malloc((4 * m + (size_t)n + 1) * sizeof(int32_t));
  double* val = (double*)malloc((4 * m + (size_t)n + 1) * sizeof(double));
  double* rhs = (double*)calloc(2 * (size_t)n + 1, sizeof(double));
  if (!row || !col || !val || !rhs) {
    free(index), free(in_chart), free(e), free(tw), free(row), free(col), free(val), free(rhs);
    return fail(why, why_size, "out of memory for %ld unknowns", n);
  }
  size_t k = 0;
  for (int32_t v = 0; v < c->nv; ++v)
    if (index[v] >= 0) row[k] = col[k] = index[v], val[k++] = 1e-300; /* every unknown has a diagonal */
  for (size_t i = 0; i < m; ++i) {
    const int32_t t = e[i].t, *tv = c->tri + 3 * t;
    int slot = 0;
    while (slot < 3 && !((tv[slot] == e[i].a && tv[(slot + 1) % 3] == e[i].b) || (tv[slot] == e[i].b && tv[(slot + 1) % 3] == e[i].a)))
      ++slot;
    const double w = tw[3 * t + (slot < 3 ? slot : 0)];
    const int32_t ends[2] = {e[i].a, e[i].b};
    for (int s = 0; s < 2; ++s) {
      const int32_t p = ends[s], q = ends[1 - s];
      if (index[p] < 0) continue;
      row[k] = col[k] = index[p], val[k++] = w;
      if (index[q] >= 0) {
        row[k] = index[p], col[k] = index[q], val[k++] = -w;
        if (c->periodic) rhs[index[p]] += w * floor(c->turn[p] - c->turn[q] + 0.5);
      } else {
        rhs[index[p]] += w * lift(c, p, q);
        rhs[n + index[p]] += w * c->uv[2 * q + 1];
      }
    }
  }
  free(e), free(tw);
  int ok = n == 0 || avm_fit_place_solve_spd(n, k, row, col, val, 2, rhs) == 0;
  free(row), free(col), free(val);
  if (ok)
    for (int32_t v = 0; v < c->nv; ++v)
      if (index[v] >= 0) {
        c->uv[2 * v] = rhs[index[v]], c->uv[2 * v + 1] = rhs[n + index[v]];
        if (!isfinite(c->uv[2 * v]) || !isfinite(c->uv[2 * v + 1])) ok = 0;
      }
  free(index), free(in_chart), free(rhs);
  if (!ok) return fail(why, why_size, "the chart's linear system (%ld unknowns) could not be solved", n);
  long pos = 0, neg = 0;
  for (int32_t t = 0; t < c->nt; ++t) {
    const int32_t* v = c->tri + 3 * t;
    if (v[0] < 0) continue;
    const double u0 = c->uv[2 * v[0]], w0 = c->uv[2 * v[0] + 1];
    const double a = (lift(c, v[0], v[1]) - u0) * (c->uv[2 * v[2] + 1] - w0) - (lift(c, v[0], v[2]) - u0) * (c->uv[2 * v[1] + 1] - w0);
    pos += a > 0, neg += a < 0;
  }
  c->flipped = (int32_t)(pos < neg ? pos : neg);
  if (!build_locator(c)) return fail(why, why_size, "out of memory for the chart's locator (%ld triangles)", c->nt);
  return 1;
}

/* Barycentric coordinates of (u, v) in triangle t shifted by shift periods. */
static void barycentric(const AvmPlaceChart* c, int32_t t, double shift, double u, double v, double b[3]) {
  const int32_t* tv = c->tri + 3 * t;
  double pu[3], pv[3];
  for (int k = 0; k < 3; ++k) pu[k] = lift(c, tv[0], tv[k]) + shift, pv[k] = c->uv[2 * tv[k] + 1];
  const double det = (pu[1] - pu[0]) * (pv[2] - pv[0]) - (pu[2] - pu[0]) * (pv[1] - pv[0]);
  if (!(fabs(det) > 1e-300)) {
    b[0] = b[1] = b[2] = -HUGE_VAL;
    return;
  }
  b[1] = ((u - pu[0]) * (pv[2] - pv[0]) - (pu[2] - pu[0]) * (v - pv[0])) / det;
  b[2] = ((pu[1] - pu[0]) * (v - pv[0]) - (u - pu[0]) * (pv[1] - pv[0])) / det;
  b[0] = 1 - b[1] - b[2];
}

int32_t avm_place_chart_point(const AvmPlaceChart* c, double u, double v, double out[3]) {
  if (!c->cell_offset) return -1;
  if (c->periodic) u -= floor(u);
  int32_t ci = (int32_t)floor((u - c->u0) / c->du), cj = (int32_t)floor((v - c->v0) / c->dv);
  ci = ci < 0 ? 0 : ci >= c->gu ? c->gu - 1 : ci;
  cj = cj < 0 ? 0 : cj >= c->gv ? c->gv - 1 : cj;
  int32_t best = -1;
  double best_min = -HUGE_VAL, best_b[3] = {0, 0, 0};
  for (int32_t r = 0; r <= 4 && !(best >= 0 && best_min >= -1e-9); ++r) /* rings of cells round (ci, cj) */
    for (int32_t j = cj - r; j <= cj + r; ++j)
      for (int32_t ii = ci - r; ii <= ci + r; ++ii) {
        if (j < 0 || j >= c->gv || (abs(j - cj) != r && abs(ii - ci) != r)) continue;
        int32_t i = ii;
        double wrap = 0;
        if (c->periodic) wrap = floor((double)i / c->gu), i -= (int32_t)wrap * c->gu;
        else if (i < 0 || i >= c->gu) continue;
        const size_t cell = (size_t)j * c->gu + i;
        for (int32_t k = c->cell_offset[cell]; k < c->cell_offset[cell + 1]; ++k) {
          double b[3];
          barycentric(c, c->cell_item[k], (double)c->cell_shift[k] + wrap, u, v, b);
          const double mn = fmin(b[0], fmin(b[1], b[2]));
          if (mn > best_min) best_min = mn, best = c->cell_item[k], memcpy(best_b, b, sizeof b);
        }
      }
  if (best < 0) return -1;
  if (best_min < 0) { /* outside the chart: clamp onto the triangle */
    double sum = 0;
    for (int k = 0; k < 3; ++k) best_b[k] = best_b[k] > 0 ? best_b[k] : 0, sum += best_b[k];
    for (int k = 0; k < 3; ++k) best_b[k] = sum > 0 ? best_b[k] / sum : 1.0 / 3;
  }
  const int32_t* tv = c->tri + 3 * best;
  for (int d = 0; d < 3; ++d)
    out[d] = best_b[0] * c->xyz[3 * tv[0] + d] + best_b[1] * c->xyz[3 * tv[1] + d] + best_b[2] * c->xyz[3 * tv[2] + d];
  return best;
}

int avm_place_chart_uv(const AvmPlaceChart* c, int32_t t, const double p[3], double uv[2]) {
  if (t < 0 || t >= c->n_surface_triangles || c->tri[3 * t] < 0) return 0;
  const int32_t* tv = c->tri + 3 * t;
  double e1[3], e2[3], q[3];
  avm_sub3(c->xyz + 3 * tv[1], c->xyz + 3 * tv[0], e1);
  avm_sub3(c->xyz + 3 * tv[2], c->xyz + 3 * tv[0], e2);
  avm_sub3(p, c->xyz + 3 * tv[0], q);
  const double a = avm_dot3(e1, e1), b = avm_dot3(e1, e2), d = avm_dot3(e2, e2), det = a * d - b * b;
  double s1 = 0, s2 = 0;
  if (det > 0) s1 = (d * avm_dot3(q, e1) - b * avm_dot3(q, e2)) / det, s2 = (a * avm_dot3(q, e2) - b * avm_dot3(q, e1)) / det;
  const double w[3] = {1 - s1 - s2, s1, s2};
  uv[0] = uv[1] = 0;
  for (int k = 0; k < 3; ++k) uv[0] += w[k] * lift(c, tv[0], tv[k]), uv[1] += w[k] * c->uv[2 * tv[k] + 1];
  return 1;
}
