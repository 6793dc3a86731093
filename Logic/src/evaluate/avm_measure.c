/* Clinical valve measurements (definitions in avm_measure.h). */
#include "avm/avm_measure.h"

#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "avm_vec3.h"

static void sub3(const double* a, const double* b, double* r) {
  for (int d = 0; d < 3; ++d) r[d] = a[d] - b[d];
}
static double dot3(const double* a, const double* b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
static void cross3(const double* a, const double* b, double* r) {
  r[0] = a[1] * b[2] - a[2] * b[1];
  r[1] = a[2] * b[0] - a[0] * b[2];
  r[2] = a[0] * b[1] - a[1] * b[0];
}
static double dist3(const double* a, const double* b) {
  double d[3];
  sub3(a, b, d);
  return sqrt(dot3(d, d));
}

typedef struct Frame {
  double p[3], n[3], e1[3], e2[3];
} Frame;

static double height(const Frame* f, const double* x) {
  double d[3];
  sub3(x, f->p, d);
  return dot3(d, f->n);
}

/* Level contour of the wall at height h: one point per column (3*nu doubles). */
static AvmStatus level_contour(AvmContext* ctx, const AvmQuadMesh* mesh, const AvmComponentGrid* g, const Frame* f,
                               double h, double* out) {
  const double* x = avm_quadmesh_points(mesh);
  for (int32_t i = 0; i < g->nu; ++i) {
    int found = 0;
    for (int32_t j = 0; j + 1 < g->nv && !found; ++j) {
      const double* a = x + 3 * (size_t)(g->first_node + j * g->nu + i);
      const double* b = x + 3 * (size_t)(g->first_node + (j + 1) * g->nu + i);
      double ha = height(f, a) - h, hb = height(f, b) - h;
      if ((ha <= 0 && hb > 0) || (ha >= 0 && hb < 0)) {
        double s = ha / (ha - hb);
        for (int d = 0; d < 3; ++d) out[3 * i + d] = a[d] + s * (b[d] - a[d]);
        found = 1;
      }
    }
    if (!found)
      return avm_fail(ctx, AVM_ERR_NUMERIC, "measure: wall column %d does not cross the plane %.3g mm above the hinges", i,
                      h);
  }
  return AVM_OK;
}

typedef struct Contour {
  double area, perimeter, dmin, dmax, centroid[3];
} Contour;

/* In-plane 2D coordinates of the contour points relative to o. */
static void to_plane(const Frame* f, const double* pts, int n, const double* o, double* uv) {
  for (int i = 0; i < n; ++i) {
    double d[3];
    sub3(pts + 3 * i, o, d);
    uv[2 * i] = dot3(d, f->e1);
    uv[2 * i + 1] = dot3(d, f->e2);
  }
}

/* Distance from the origin along direction (dx, dy) to the polygon uv, or -1 when no hit. */
static double ray_hit(const double* uv, int n, double dx, double dy) {
  double best = -1;
  for (int i = 0; i < n; ++i) {
    const double* a = uv + 2 * i;
    const double* b = uv + 2 * ((i + 1) % n);
    double ex = b[0] - a[0], ey = b[1] - a[1];
    double det = dx * (-ey) - dy * (-ex);
    if (fabs(det) < 1e-15) continue;
    double t = (a[0] * (-ey) - a[1] * (-ex)) / det;
    double s = (dx * a[1] - dy * a[0]) / det;
    if (t > 0 && s >= 0 && s <= 1 && (best < 0 || t < best)) best = t;
  }
  return best;
}

static AvmStatus analyse_contour(AvmContext* ctx, const Frame* f, const double* pts, int n, Contour* c) {
  double* uv = (double*)malloc(2 * (size_t)n * sizeof(double));
  if (!uv) return avm_fail(ctx, AVM_ERR_NO_MEMORY, "measure: out of memory");
  double o[3] = {0, 0, 0};
  for (int i = 0; i < n; ++i)
    for (int d = 0; d < 3; ++d) o[d] += pts[3 * i + d] / n;
  to_plane(f, pts, n, o, uv);
  /* Area centroid of the polygon (shoelace), then re-centre on it. */
  double a2 = 0, cx = 0, cy = 0;
  for (int i = 0; i < n; ++i) {
    const double* p = uv + 2 * i;
    const double* q = uv + 2 * ((i + 1) % n);
    double w = p[0] * q[1] - q[0] * p[1];
    a2 += w;
    cx += (p[0] + q[0]) * w;
    cy += (p[1] + q[1]) * w;
  }
  if (fabs(a2) < 1e-12) {
    free(uv);
    return avm_fail(ctx, AVM_ERR_NUMERIC, "measure: degenerate (zero-area) wall contour");
  }
  cx /= 3.0 * a2;
  cy /= 3.0 * a2;
  c->area = 0.5 * fabs(a2);
  for (int d = 0; d < 3; ++d) c->centroid[d] = o[d] + cx * f->e1[d] + cy * f->e2[d];
  c->perimeter = 0;
  for (int i = 0; i < n; ++i) {
    uv[2 * i] -= cx;
    uv[2 * i + 1] -= cy;
  }
  for (int i = 0; i < n; ++i) {
    const double* p = uv + 2 * i;
    const double* q = uv + 2 * ((i + 1) % n);
    c->perimeter += hypot(q[0] - p[0], q[1] - p[1]);
  }
  c->dmin = DBL_MAX;
  c->dmax = 0;
  for (int i = 0; i < n; ++i) {
    double r = hypot(uv[2 * i], uv[2 * i + 1]);
    if (r < 1e-12) continue;
    double back = ray_hit(uv, n, -uv[2 * i] / r, -uv[2 * i + 1] / r);
    if (back < 0) continue;
    double d = r + back;
    if (d < c->dmin) c->dmin = d;
    if (d > c->dmax) c->dmax = d;
  }
  free(uv);
  if (c->dmax <= 0) return avm_fail(ctx, AVM_ERR_NUMERIC, "measure: the wall contour does not enclose its centroid");
  return AVM_OK;
}

static AvmStatus make_frame(AvmContext* ctx, const double* x, const int32_t* h, const int32_t* c, Frame* f) {
  double a[3], b[3];
  sub3(x + 3 * h[1], x + 3 * h[0], a);
  sub3(x + 3 * h[2], x + 3 * h[0], b);
  cross3(a, b, f->n);
  double len = sqrt(dot3(f->n, f->n));
  if (!(len > 1e-9)) return avm_fail(ctx, AVM_ERR_NUMERIC, "measure: hinges H0 H1 H2 are collinear");
  for (int d = 0; d < 3; ++d) {
    f->n[d] /= len;
    f->p[d] = (x[3 * h[0] + d] + x[3 * h[1] + d] + x[3 * h[2] + d]) / 3.0;
  }
  double cm = 0;
  for (int k = 0; k < 3; ++k) cm += height(f, x + 3 * c[k]);
  if (cm < 0)
    for (int d = 0; d < 3; ++d) f->n[d] = -f->n[d];
  double t[3] = {1, 0, 0};
  if (fabs(f->n[0]) > 0.9) t[0] = 0, t[1] = 1;
  cross3(f->n, t, f->e1);
  len = sqrt(dot3(f->e1, f->e1));
  for (int d = 0; d < 3; ++d) f->e1[d] /= len;
  cross3(f->n, f->e1, f->e2);
  return AVM_OK;
}

/* Squared distance from p to triangle abc (Ericson, Real-Time Collision Detection 5.1.5). */
static double point_triangle_d2(const double* p, const double* a, const double* b, const double* c) {
  double ab[3], ac[3], ap[3], q[3];
  sub3(b, a, ab);
  sub3(c, a, ac);
  sub3(p, a, ap);
  double d1 = dot3(ab, ap), d2 = dot3(ac, ap);
  if (d1 <= 0 && d2 <= 0) return dot3(ap, ap);
  double bp[3];
  sub3(p, b, bp);
  double d3 = dot3(ab, bp), d4 = dot3(ac, bp);
  if (d3 >= 0 && d4 <= d3) return dot3(bp, bp);
  double vc = d1 * d4 - d3 * d2;
  double v, w;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    v = d1 / (d1 - d3);
    for (int d = 0; d < 3; ++d) q[d] = a[d] + v * ab[d];
    return dist3(p, q) * dist3(p, q);
  }
  double cp[3];
  sub3(p, c, cp);
  double d5 = dot3(ab, cp), d6 = dot3(ac, cp);
  if (d6 >= 0 && d5 <= d6) return dot3(cp, cp);
  double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    w = d2 / (d2 - d6);
    for (int d = 0; d < 3; ++d) q[d] = a[d] + w * ac[d];
    return dist3(p, q) * dist3(p, q);
  }
  double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    for (int d = 0; d < 3; ++d) q[d] = b[d] + w * (c[d] - b[d]);
    return dist3(p, q) * dist3(p, q);
  }
  double denom = 1.0 / (va + vb + vc);
  v = vb * denom;
  w = vc * denom;
  for (int d = 0; d < 3; ++d) q[d] = a[d] + ab[d] * v + ac[d] * w;
  return dist3(p, q) * dist3(p, q);
}

/* Coaptation heights per leaflet (see the header). */
static void coaptation(const AvmQuadMesh* mesh, const AvmComponentGrid* const* lg, const Frame* f, double contact,
                       const int32_t* commissures, AvmValveMeasures* m) {
  const double* x = avm_quadmesh_points(mesh);
  const int32_t* quads = avm_quadmesh_quads(mesh);
  const double c2 = contact * contact;
  /* Next to a commissure the leaflets meet at the wall whether the valve is open or closed:
   * nodes within AVM_MEASURE_COMMISSURE_ZONE x contact of a commissure are not coaptation. */
  const double zone = AVM_MEASURE_COMMISSURE_ZONE * contact;
  m->closed = 1;
  for (int k = 0; k < 3; ++k) {
    double hmin = DBL_MAX, hmax = -DBL_MAX;
    int coapting = 0;
    const AvmComponentGrid* g = lg[k];
    for (int32_t v = 0; v < g->nu * g->nv; ++v) {
      const double* p = x + 3 * (size_t)(g->first_node + v);
      int hit = 0, at_commissure = 0;
      for (int c = 0; c < 3; ++c) at_commissure |= dist3(p, x + 3 * (size_t)commissures[c]) < zone;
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
          if (point_triangle_d2(p, x + 3 * q[0], x + 3 * q[1], x + 3 * q[2]) <= c2 ||
              point_triangle_d2(p, x + 3 * q[0], x + 3 * q[2], x + 3 * q[3]) <= c2)
            hit = 1;
        }
      }
      if (!hit) continue;
      double hh = height(f, p);
      coapting = 1;
      hmin = hh < hmin ? hh : hmin;
      hmax = hh > hmax ? hh : hmax;
    }
    m->coaptation_height[k] = coapting ? hmax - hmin : 0.0;
    if (!coapting) m->closed = 0;
  }
}

static double column_length(const double* x, const AvmComponentGrid* g, int32_t column) {
  double len = 0;
  for (int32_t j = 0; j + 1 < g->nv; ++j)
    len += dist3(x + 3 * (size_t)(g->first_node + j * g->nu + column), x + 3 * (size_t)(g->first_node + (j + 1) * g->nu + column));
  return len;
}

AvmStatus avm_measure_valve(AvmContext* ctx, const AvmQuadMesh* mesh, double contact, AvmValveMeasures* m) {
  if (!mesh || !m) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "measure: NULL mesh or output");
  memset(m, 0, sizeof *m);
  if (!(contact > 0)) contact = AVM_MEASURE_DEFAULT_CONTACT_MM;
  m->contact_distance = contact;
  static const char* const hn[3] = {"H0", "H1", "H2"};
  static const char* const cn[3] = {"C01", "C12", "C20"};
  int32_t h[3], c[3];
  for (int k = 0; k < 3; ++k) {
    h[k] = avm_quadmesh_find_landmark(mesh, hn[k]);
    c[k] = avm_quadmesh_find_landmark(mesh, cn[k]);
    if (h[k] < 0 || c[k] < 0)
      return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "measure: the mesh has no landmark %s (not a template-layout mesh)",
                      h[k] < 0 ? hn[k] : cn[k]);
  }
  const AvmComponentGrid* wall = avm_quadmesh_find_grid(mesh, AVM_COMPONENT_WALL);
  const AvmComponentGrid* lg[3];
  for (int k = 0; k < 3; ++k) lg[k] = avm_quadmesh_find_grid(mesh, AVM_COMPONENT_LEAFLET0 + k);
  if (!wall || !wall->periodic_u || !lg[0] || !lg[1] || !lg[2])
    return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "measure: the mesh lacks the wall tube or a leaflet grid");
  const double* x = avm_quadmesh_points(mesh);
  Frame f = {{0}, {0}, {0}, {0}};
  AvmStatus st = make_frame(ctx, x, h, c, &f);
  if (st != AVM_OK) return st;
  memcpy(m->hinge_plane_point, f.p, sizeof f.p);
  memcpy(m->axis, f.n, sizeof f.n);
  double hc = 0;
  for (int k = 0; k < 3; ++k) {
    m->commissure_height[k] = height(&f, x + 3 * c[k]);
    m->intercommissural_distance[k] = dist3(x + 3 * c[k], x + 3 * c[(k + 1) % 3]);
    hc += m->commissure_height[k] / 3.0;
  }
  double* ring = (double*)malloc(3 * (size_t)wall->nu * sizeof(double));
  if (!ring) return avm_fail(ctx, AVM_ERR_NO_MEMORY, "measure: out of memory");
  Contour ann = {0}, stj = {0};
  st = level_contour(ctx, mesh, wall, &f, 0.0, ring);
  if (st == AVM_OK) st = analyse_contour(ctx, &f, ring, wall->nu, &ann);
  Frame fc = {{0}, {0}, {0}, {0}}; /* the commissure plane through C01 C12 C20 */
  if (st == AVM_OK) st = make_frame(ctx, x, c, h, &fc);
  if (st == AVM_OK) {
    for (int d = 0; d < 3; ++d) fc.n[d] = -fc.n[d]; /* make_frame pointed it at the hinges */
    st = level_contour(ctx, mesh, wall, &fc, 0.0, ring);
  }
  if (st == AVM_OK) st = analyse_contour(ctx, &fc, ring, wall->nu, &stj);
  free(ring);
  if (st != AVM_OK) return st;
  m->annulus_min_diameter = ann.dmin;
  m->annulus_max_diameter = ann.dmax;
  m->annulus_area = ann.area;
  m->annulus_area_diameter = 2.0 * sqrt(ann.area / AVM_PI);
  m->annulus_perimeter = ann.perimeter;
  m->annulus_perimeter_diameter = ann.perimeter / AVM_PI;
  m->stj_diameter = 2.0 * sqrt(stj.area / AVM_PI);
  /* Sinus k spans wall columns k*m .. (k+1)*m (commissure C20 at column 0, C01 at m, C12 at 2m). */
  const int32_t msin = wall->nu / 3;
  m->sinus_diameter = 0;
  for (int k = 0; k < 3; ++k) {
    double rmax = 0;
    for (int32_t j = 0; j < wall->nv; ++j)
      for (int32_t i = k * msin; i <= (k + 1) * msin; ++i) {
        const double* p = x + 3 * (size_t)(wall->first_node + j * wall->nu + i % wall->nu);
        double hh = height(&f, p);
        if (hh < 0 || hh > hc) continue;
        double d[3];
        sub3(p, ann.centroid, d);
        double along = dot3(d, f.n);
        for (int e = 0; e < 3; ++e) d[e] -= along * f.n[e];
        double r = sqrt(dot3(d, d));
        rmax = r > rmax ? r : rmax;
      }
    m->sinus_diameters[k] = 2.0 * rmax;
    m->sinus_diameter += 2.0 * rmax / 3.0;
  }
  /* Leaflet k runs from commissure k-1,k (C20, C01, C12) to commissure k,k+1 (C01, C12, C20). */
  for (int k = 0; k < 3; ++k) {
    const AvmComponentGrid* g = lg[k];
    int32_t mid = (g->nu - 1) / 2;
    m->geometric_height[k] = column_length(x, g, mid);
    int32_t fe0 = g->first_node + (g->nv - 1) * g->nu;
    double len = dist3(x + 3 * c[(k + 2) % 3], x + 3 * fe0) + dist3(x + 3 * (fe0 + g->nu - 1), x + 3 * c[k]);
    for (int32_t i = 0; i + 1 < g->nu; ++i) len += dist3(x + 3 * (fe0 + i), x + 3 * (fe0 + i + 1));
    m->free_edge_length[k] = len;
    m->effective_height[k] = height(&f, x + 3 * (fe0 + mid));
  }
  coaptation(mesh, lg, &f, contact, c, m);
  return AVM_OK;
}

size_t avm_measure_format_table(const AvmValveMeasures* m, char* buf, size_t cap) {
  char tmp[4096];
  int n = snprintf(tmp, sizeof tmp,
                   "measure                          value (mm)\n"
                   "annulus diameter min / max       %7.2f / %7.2f\n"
                   "annulus diameter area / perim.   %7.2f / %7.2f   (area %.1f mm^2, perimeter %.2f mm)\n"
                   "sinus diameter (mean)            %7.2f   (sinus 0/1/2: %.2f %.2f %.2f)\n"
                   "STJ diameter (commissure level)  %7.2f\n"
                   "                                 C01     C12     C20\n"
                   "commissure height             %7.2f %7.2f %7.2f\n"
                   "intercommissural distance     %7.2f %7.2f %7.2f   (C01-C12, C12-C20, C20-C01)\n"
                   "                              leaflet0 leaflet1 leaflet2\n"
                   "geometric height              %7.2f %7.2f %7.2f\n"
                   "free-edge length              %7.2f %7.2f %7.2f\n"
                   "effective height              %7.2f %7.2f %7.2f\n"
                   "coaptation height             %7.2f %7.2f %7.2f   (contact <= %.2f mm; valve %s)\n",
                   m->annulus_min_diameter, m->annulus_max_diameter, m->annulus_area_diameter,
                   m->annulus_perimeter_diameter, m->annulus_area, m->annulus_perimeter, m->sinus_diameter, m->sinus_diameters[0], m->sinus_diameters[1], m->sinus_diameters[2],
                   m->stj_diameter, m->commissure_height[0], m->commissure_height[1], m->commissure_height[2],
                   m->intercommissural_distance[0], m->intercommissural_distance[1], m->intercommissural_distance[2],
                   m->geometric_height[0], m->geometric_height[1], m->geometric_height[2], m->free_edge_length[0],
                   m->free_edge_length[1], m->free_edge_length[2], m->effective_height[0], m->effective_height[1],
                   m->effective_height[2], m->coaptation_height[0], m->coaptation_height[1], m->coaptation_height[2],
                   m->contact_distance, m->closed ? "closed" : "not closed");
  if (n < 0) n = 0;
  if (buf && cap) snprintf(buf, cap, "%s", tmp);
  return (size_t)n;
}
