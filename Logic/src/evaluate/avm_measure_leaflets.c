/* Valve measurements of the leaflets together: the orifice seen along the axis (open or
 * closed) and the coaptation heights (definitions in avm_measure.h). */
#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "avm_closest_point.h"
#include "avm_measure_internal.h"
#include "avm_vec3.h"

double avm_measure_height(const AvmMeasureFrame* f, const double x[3]) {
  double d[3];
  avm_sub3(x, f->p, d);
  return avm_dot3(d, f->n);
}

/* ----------------------------------------------------------------------- orifice raster */

typedef struct Raster {
  double x0, y0, h; /* centre of cell (0, 0) and the spacing */
  int nx, ny;
  unsigned char* blocked; /* 1: outside the attachment ring or covered by a leaflet */
} Raster;

static void project(const AvmMeasureFrame* f, const double x[3], double uv[2]) {
  double d[3];
  avm_sub3(x, f->p, d);
  uv[0] = avm_dot3(d, f->e1);
  uv[1] = avm_dot3(d, f->e2);
}

static int cmp_double(const void* a, const void* b) {
  double x = *(const double*)a, y = *(const double*)b;
  return (x > y) - (x < y);
}

/* Opens (blocked = 0) the cells whose centres lie inside the closed polygon uv (even-odd rule). */
static void open_inside(Raster* r, const double* uv, int n, double* xs) {
  for (int j = 0; j < r->ny; ++j) {
    double y = r->y0 + j * r->h;
    int nc = 0;
    for (int i = 0; i < n; ++i) {
      const double* a = uv + 2 * i;
      const double* b = uv + 2 * ((i + 1) % n);
      if ((a[1] <= y) == (b[1] <= y)) continue;
      xs[nc++] = a[0] + (y - a[1]) / (b[1] - a[1]) * (b[0] - a[0]);
    }
    qsort(xs, (size_t)nc, sizeof *xs, cmp_double);
    for (int c = 0; c + 1 < nc; c += 2) {
      int i0 = (int)ceil((xs[c] - r->x0) / r->h), i1 = (int)floor((xs[c + 1] - r->x0) / r->h);
      if (i0 < 0) i0 = 0;
      if (i1 > r->nx - 1) i1 = r->nx - 1;
      for (int i = i0; i <= i1; ++i) r->blocked[(size_t)j * r->nx + i] = 0;
    }
  }
}

/* Blocks the cells whose centres lie in triangle abc (either orientation, edges included). */
static void block_triangle(Raster* r, const double* a, const double* b, const double* c) {
  double area = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
  if (fabs(area) < 1e-18) return;
  double lo[2], hi[2];
  for (int d = 0; d < 2; ++d) {
    lo[d] = fmin(a[d], fmin(b[d], c[d]));
    hi[d] = fmax(a[d], fmax(b[d], c[d]));
  }
  int i0 = (int)ceil((lo[0] - r->x0) / r->h), i1 = (int)floor((hi[0] - r->x0) / r->h);
  int j0 = (int)ceil((lo[1] - r->y0) / r->h), j1 = (int)floor((hi[1] - r->y0) / r->h);
  if (i0 < 0) i0 = 0;
  if (j0 < 0) j0 = 0;
  if (i1 > r->nx - 1) i1 = r->nx - 1;
  if (j1 > r->ny - 1) j1 = r->ny - 1;
  const double s = area > 0 ? 1.0 : -1.0, eps = 1e-12;
  for (int j = j0; j <= j1; ++j)
    for (int i = i0; i <= i1; ++i) {
      double x = r->x0 + i * r->h, y = r->y0 + j * r->h;
      double w0 = s * ((b[0] - a[0]) * (y - a[1]) - (b[1] - a[1]) * (x - a[0]));
      double w1 = s * ((c[0] - b[0]) * (y - b[1]) - (c[1] - b[1]) * (x - b[0]));
      double w2 = s * ((a[0] - c[0]) * (y - c[1]) - (a[1] - c[1]) * (x - c[0]));
      if (w0 >= -eps && w1 >= -eps && w2 >= -eps) r->blocked[(size_t)j * r->nx + i] = 1;
    }
}

/* One-dimensional squared distance transform (Felzenszwalb & Huttenlocher, Theory of
 * Computing 2012): d[q] = min_p (q - p)^2 + f[p], with v, z of n and n + 1 entries. */
static void edt_1d(const double* f, int n, double* d, int* v, double* z) {
  int k = 0;
  v[0] = 0;
  z[0] = -DBL_MAX;
  z[1] = DBL_MAX;
  for (int q = 1; q < n; ++q) {
    double s;
    for (;;) {
      int p = v[k];
      s = ((f[q] + (double)q * q) - (f[p] + (double)p * p)) / (2.0 * (q - p));
      if (s <= z[k] && k > 0) {
        --k;
        continue;
      }
      break;
    }
    if (s <= z[k]) { /* k == 0 and the new parabola is lower everywhere */
      v[0] = q;
      z[1] = DBL_MAX;
      continue;
    }
    ++k;
    v[k] = q;
    z[k] = s;
    z[k + 1] = DBL_MAX;
  }
  k = 0;
  for (int q = 0; q < n; ++q) {
    while (z[k + 1] < q) ++k;
    double dq = q - v[k];
    d[q] = dq * dq + f[v[k]];
  }
}

/* Largest squared distance (in cells) from an open cell to the nearest blocked cell. */
static AvmStatus largest_clearance(AvmContext* ctx, const Raster* r, double* best) {
  const int nmax = r->nx > r->ny ? r->nx : r->ny;
  const size_t cells = (size_t)r->nx * r->ny;
  double* g = (double*)malloc(cells * sizeof(double));
  double* f = (double*)malloc((size_t)nmax * sizeof(double));
  double* d = (double*)malloc((size_t)nmax * sizeof(double));
  double* z = (double*)malloc(((size_t)nmax + 1) * sizeof(double));
  int* v = (int*)malloc((size_t)nmax * sizeof(int));
  AvmStatus st = AVM_OK;
  if (!g || !f || !d || !z || !v) {
    st = avm_fail(ctx, AVM_ERR_NO_MEMORY, "measure: out of memory for the orifice raster");
  } else {
    const double inf = 1e20;
    for (size_t c = 0; c < cells; ++c) g[c] = r->blocked[c] ? 0.0 : inf;
    for (int j = 0; j < r->ny; ++j) { /* along rows */
      edt_1d(g + (size_t)j * r->nx, r->nx, d, v, z);
      memcpy(g + (size_t)j * r->nx, d, (size_t)r->nx * sizeof(double));
    }
    *best = 0;
    for (int i = 0; i < r->nx; ++i) { /* along columns */
      for (int j = 0; j < r->ny; ++j) f[j] = g[(size_t)j * r->nx + i];
      edt_1d(f, r->ny, d, v, z);
      for (int j = 0; j < r->ny; ++j)
        if (d[j] > *best && d[j] < inf) *best = d[j];
    }
  }
  free(g);
  free(f);
  free(d);
  free(z);
  free(v);
  return st;
}

AvmStatus avm_measure_orifice(AvmContext* ctx, const AvmQuadMesh* mesh, const AvmComponentGrid* const lg[3],
                              const AvmMeasureFrame* f, const int32_t commissures[3], AvmValveMeasures* m) {
  const double* x = avm_quadmesh_points(mesh);
  const int32_t* quads = avm_quadmesh_quads(mesh);
  /* The attachment ring: leaflet k's row 0 (commissure k-1,k to k,k+1), then commissure k,k+1. */
  int n = 0;
  for (int k = 0; k < 3; ++k) n += lg[k]->nu + 1;
  double* ring = (double*)malloc(2 * (size_t)n * sizeof(double));
  double* xs = (double*)malloc((size_t)n * sizeof(double));
  if (!ring || !xs) {
    free(ring);
    free(xs);
    return avm_fail(ctx, AVM_ERR_NO_MEMORY, "measure: out of memory for the orifice");
  }
  int at = 0;
  for (int k = 0; k < 3; ++k) {
    for (int32_t i = 0; i < lg[k]->nu; ++i) project(f, x + 3 * (size_t)(lg[k]->first_node + i), ring + 2 * at++);
    project(f, x + 3 * (size_t)commissures[k], ring + 2 * at++);
  }
  double lo[2] = {DBL_MAX, DBL_MAX}, hi[2] = {-DBL_MAX, -DBL_MAX};
  for (int i = 0; i < n; ++i)
    for (int d = 0; d < 2; ++d) {
      lo[d] = fmin(lo[d], ring[2 * i + d]);
      hi[d] = fmax(hi[d], ring[2 * i + d]);
    }
  Raster r;
  /* A ring of a few cm gives a few hundred cells a side; a huge one coarsens the grid instead. */
  r.h = fmax(AVM_MEASURE_ORIFICE_GRID_MM, fmax(hi[0] - lo[0], hi[1] - lo[1]) / 2000.0);
  r.x0 = lo[0] - 2 * r.h;
  r.y0 = lo[1] - 2 * r.h;
  r.nx = (int)ceil((hi[0] - lo[0]) / r.h) + 5;
  r.ny = (int)ceil((hi[1] - lo[1]) / r.h) + 5;
  r.blocked = (unsigned char*)malloc((size_t)r.nx * r.ny);
  if (!r.blocked) {
    free(ring);
    free(xs);
    return avm_fail(ctx, AVM_ERR_NO_MEMORY, "measure: out of memory for the orifice raster");
  }
  memset(r.blocked, 1, (size_t)r.nx * r.ny);
  open_inside(&r, ring, n, xs);
  free(ring);
  free(xs);
  for (int k = 0; k < 3; ++k) {
    int32_t cells = (lg[k]->nu - 1) * (lg[k]->nv - 1);
    for (int32_t c = 0; c < cells; ++c) {
      const int32_t* q = quads + 4 * (size_t)(lg[k]->first_cell + c);
      double p[4][2];
      for (int e = 0; e < 4; ++e) project(f, x + 3 * (size_t)q[e], p[e]);
      block_triangle(&r, p[0], p[1], p[2]);
      block_triangle(&r, p[0], p[2], p[3]);
    }
  }
  size_t open = 0;
  for (size_t c = 0; c < (size_t)r.nx * r.ny; ++c) open += r.blocked[c] == 0;
  double best2 = 0;
  AvmStatus st = largest_clearance(ctx, &r, &best2);
  free(r.blocked);
  if (st != AVM_OK) return st;
  m->orifice_area = (double)open * r.h * r.h;
  /* Cell centres: the free region's edge lies half a cell beyond the last free centre. */
  m->orifice_opening = open ? 2.0 * (sqrt(best2) * r.h - 0.5 * r.h) : 0.0;
  if (m->orifice_opening < 0) m->orifice_opening = 0;
  m->closed = m->orifice_opening < AVM_MEASURE_CLOSED_MAX_OPENING_MM;
  return AVM_OK;
}

/* ----------------------------------------------------------------------- coaptation */

void avm_measure_coaptation(const AvmQuadMesh* mesh, const AvmComponentGrid* const lg[3], const AvmMeasureFrame* f,
                            double contact, const int32_t commissures[3], double coaptation_height[3]) {
  const double* x = avm_quadmesh_points(mesh);
  const int32_t* quads = avm_quadmesh_quads(mesh);
  const double c2 = contact * contact;
  const double zone = AVM_MEASURE_COMMISSURE_ZONE * contact;
  for (int k = 0; k < 3; ++k) {
    double hmin = DBL_MAX, hmax = -DBL_MAX;
    int coapting = 0;
    const AvmComponentGrid* g = lg[k];
    for (int32_t v = 0; v < g->nu * g->nv; ++v) {
      const double* p = x + 3 * (size_t)(g->first_node + v);
      int hit = 0, at_commissure = 0;
      for (int c = 0; c < 3; ++c) at_commissure |= avm_dist3(p, x + 3 * (size_t)commissures[c]) < zone;
      if (at_commissure) continue;
      for (int o = 0; o < 3 && !hit; ++o) {
        if (o == k) continue;
        const AvmComponentGrid* h = lg[o];
        int32_t cells = (h->nu - 1) * (h->nv - 1);
        for (int32_t c = 0; c < cells && !hit; ++c) {
          const int32_t* q = quads + 4 * (size_t)(h->first_cell + c);
          int near = 1;
          for (int d = 0; d < 3 && near; ++d) {
            double lo = x[3 * q[0] + d], hi = lo;
            for (int e = 1; e < 4; ++e) {
              double t = x[3 * q[e] + d];
              lo = t < lo ? t : lo;
              hi = t > hi ? t : hi;
            }
            near = p[d] >= lo - contact && p[d] <= hi + contact;
          }
          if (!near) continue;
          double cp[3];
          avm_closest_point_on_triangle(p, x + 3 * q[0], x + 3 * q[1], x + 3 * q[2], cp);
          if (avm_dist3(p, cp) * avm_dist3(p, cp) <= c2) {
            hit = 1;
            break;
          }
          avm_closest_point_on_triangle(p, x + 3 * q[0], x + 3 * q[2], x + 3 * q[3], cp);
          if (avm_dist3(p, cp) * avm_dist3(p, cp) <= c2) hit = 1;
        }
      }
      if (!hit) continue;
      double hh = avm_measure_height(f, p);
      coapting = 1;
      hmin = hh < hmin ? hh : hmin;
      hmax = hh > hmax ? hh : hmax;
    }
    coaptation_height[k] = coapting ? hmax - hmin : 0.0;
  }
}
