/* Clinical valve measurements: the frame, the wall's level contours (annulus, STJ), sinus
 * diameters, heights and lengths (definitions in avm_measure.h; the leaflets together, orifice
 * and coaptation, in avm_measure_leaflets.c). */
#include <float.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "avm_measure_internal.h"
#include "avm_vec3.h"

typedef AvmMeasureFrame Frame;

static void not_measurable(AvmValveMeasures* m, AvmMeasureItem item, const char* fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(m->not_measurable[item], sizeof m->not_measurable[item], fmt, ap);
  va_end(ap);
}

const char* avm_measure_item_name(AvmMeasureItem item) {
  static const char* const names[AVM_MEASURE_ITEM_COUNT] = {"annulus", "sinus", "stj", "coaptation"};
  return (int)item >= 0 && item < AVM_MEASURE_ITEM_COUNT ? names[item] : NULL;
}

/* ----------------------------------------------------------------------- level contours */

static const double* wall_node(const double* x, const AvmComponentGrid* g, int32_t row, int32_t column) {
  return x + 3 * (size_t)(g->first_node + row * g->nu + column);
}

/* The crossing of wall column i with the plane of f, scanning from the inflow rim (from_inflow)
 * or the outflow rim. When the column does not reach the plane, *gap receives how far the
 * straight continuation past the rim must go (avm_measure.h; DBL_MAX when it heads away) and
 * the point is set only when *gap <= the limit. Returns 1 when a point was set. */
static int column_crossing(const double* x, const AvmComponentGrid* g, const Frame* f, int32_t i, int from_inflow,
                           double out[3], double* gap) {
  *gap = 0;
  const int32_t nv = g->nv;
  for (int32_t s = 0; s + 1 < nv; ++s) {
    int32_t ja = from_inflow ? s : nv - 1 - s, jb = from_inflow ? s + 1 : nv - 2 - s;
    const double *a = wall_node(x, g, ja, i), *b = wall_node(x, g, jb, i);
    double ha = avm_measure_height(f, a), hb = avm_measure_height(f, b);
    if ((ha <= 0 && hb > 0) || (ha >= 0 && hb < 0)) {
      double t = ha / (ha - hb);
      for (int d = 0; d < 3; ++d) out[d] = a[d] + t * (b[d] - a[d]);
      return 1;
    }
  }
  /* No crossing: continue the column straight on past its node nearest the plane (the rim, or
   * the bottom of a fold next to it), along the direction of the AVM_MEASURE_RIM_SPAN_MM of
   * column that lead to that node. */
  const int32_t step = from_inflow ? 1 : -1; /* from the near rim into the wall */
  int32_t near = 0;
  double hnear = DBL_MAX;
  for (int32_t j = 0; j < nv; ++j) {
    double hj = fabs(avm_measure_height(f, wall_node(x, g, j, i)));
    if (hj < hnear) hnear = hj, near = j;
  }
  const double* r0 = wall_node(x, g, near, i);
  double len = 0;
  int32_t j = near;
  while (j + step >= 0 && j + step < nv && len < AVM_MEASURE_RIM_SPAN_MM) {
    len += avm_dist3(wall_node(x, g, j, i), wall_node(x, g, j + step, i));
    j += step;
  }
  double dir[3];
  avm_sub3(r0, wall_node(x, g, j, i), dir);
  double dlen = avm_normalize3(dir);
  double h0 = avm_measure_height(f, r0), rate = avm_dot3(dir, f->n);
  /* The continuation moves towards the plane when its height changes sign-opposite to h0. */
  if (!(dlen > 0) || !(h0 * rate < 0)) {
    *gap = DBL_MAX;
    return 0;
  }
  double t = -h0 / rate;
  *gap = t;
  if (t > AVM_MEASURE_MAX_EXTRAPOLATION_MM) return 0;
  for (int d = 0; d < 3; ++d) out[d] = r0[d] + t * dir[d];
  return 1;
}

typedef struct Contour {
  double area, perimeter, dmin, dmax, centroid[3];
  int continued;   /* columns continued past the rim */
  double longest;  /* their longest continuation, mm */
} Contour;

/* In-plane 2D coordinates of the contour points relative to o. */
static void to_plane(const Frame* f, const double* pts, int n, const double* o, double* uv) {
  for (int i = 0; i < n; ++i) {
    double d[3];
    avm_sub3(pts + 3 * i, o, d);
    uv[2 * i] = avm_dot3(d, f->e1);
    uv[2 * i + 1] = avm_dot3(d, f->e2);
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

/* Area, perimeter, min/max diameter and centroid of the closed polygon pts (n points) in f's
 * plane. Returns 0 (with why) when it has no area or does not enclose its centroid. */
static int cmp_xy(const void* a, const void* b) {
  const double *p = (const double*)a, *q = (const double*)b;
  return p[0] < q[0] ? -1 : p[0] > q[0] ? 1 : (p[1] > q[1]) - (p[1] < q[1]);
}

static double turn(const double* o, const double* a, const double* b) {
  return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]);
}

/* Perimeter of the convex hull of the n points uv (Andrew's monotone chain); work holds 6n doubles. */
static double hull_perimeter(const double* uv, int n, double* work) {
  double* pts = work;          /* 2n: sorted copy */
  double* h = work + 2 * n;    /* up to 2n + 2 points */
  memcpy(pts, uv, 2 * (size_t)n * sizeof(double));
  qsort(pts, (size_t)n, 2 * sizeof(double), cmp_xy);
  int k = 0;
  for (int i = 0; i < n; ++i) { /* lower hull */
    while (k >= 2 && turn(h + 2 * (k - 2), h + 2 * (k - 1), pts + 2 * i) <= 0) --k;
    memcpy(h + 2 * k++, pts + 2 * i, 2 * sizeof(double));
  }
  for (int i = n - 2, lower = k + 1; i >= 0; --i) { /* upper hull */
    while (k >= lower && turn(h + 2 * (k - 2), h + 2 * (k - 1), pts + 2 * i) <= 0) --k;
    memcpy(h + 2 * k++, pts + 2 * i, 2 * sizeof(double));
  }
  double len = 0;
  for (int i = 0; i + 1 < k; ++i) len += hypot(h[2 * i + 2] - h[2 * i], h[2 * i + 3] - h[2 * i + 1]);
  return len;
}

static int analyse_contour(const Frame* f, const double* pts, int n, double* uv, double* hull, Contour* c,
                           const char** why) {
  double o[3] = {0, 0, 0};
  for (int i = 0; i < n; ++i)
    for (int d = 0; d < 3; ++d) o[d] += pts[3 * i + d] / n;
  to_plane(f, pts, n, o, uv);
  double a2 = 0, cx = 0, cy = 0; /* shoelace area and area centroid */
  for (int i = 0; i < n; ++i) {
    const double* p = uv + 2 * i;
    const double* q = uv + 2 * ((i + 1) % n);
    double w = p[0] * q[1] - q[0] * p[1];
    a2 += w;
    cx += (p[0] + q[0]) * w;
    cy += (p[1] + q[1]) * w;
  }
  if (fabs(a2) < 1e-12) {
    *why = "the wall's contour in the plane has no area";
    return 0;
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
  c->perimeter = hull_perimeter(uv, n, hull);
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
  if (c->dmax <= 0) {
    *why = "the wall's contour in the plane does not enclose its centroid";
    return 0;
  }
  return 1;
}

/* The wall's contour in f's plane (continuing columns past the rim named by from_inflow) and
 * its analysis. Returns 1 when measured, 0 with the reason in `why` (capacity bytes). */
static int wall_contour(const double* x, const AvmComponentGrid* wall, const Frame* f, int from_inflow,
                        const char* plane, double* pts, double* uv, Contour* c, char* why, size_t capacity) {
  int missing = 0;
  double worst = 0;
  c->continued = 0;
  c->longest = 0;
  for (int32_t i = 0; i < wall->nu; ++i) {
    double gap;
    int ok = column_crossing(x, wall, f, i, from_inflow, pts + 3 * i, &gap);
    if (gap > 0 && ok) {
      ++c->continued;
      c->longest = fmax(c->longest, gap);
    }
    if (!ok) {
      ++missing;
      worst = fmax(worst, gap);
    }
  }
  const char* rim = from_inflow ? "inflow" : "outflow";
  if (missing) {
    if (worst == DBL_MAX)
      snprintf(why, capacity, "%d of %d wall columns do not reach the %s and their %s rim heads away from it", missing,
               wall->nu, plane, rim);
    else
      snprintf(why, capacity,
               "the wall's %s rim stops up to %.2f mm short of the %s (%d of %d columns; at most %.1f mm is bridged)",
               rim, worst, plane, missing, wall->nu, AVM_MEASURE_MAX_EXTRAPOLATION_MM);
    return 0;
  }
  const char* reason = NULL;
  if (!analyse_contour(f, pts, wall->nu, uv, uv + 2 * wall->nu, c, &reason)) {
    snprintf(why, capacity, "%s (%s)", reason, plane);
    return 0;
  }
  return 1;
}

/* ----------------------------------------------------------------------- frame */

/* Frame of the plane through x[a[0..2]], its normal towards the side of x[b[0..2]]; 0 when the
 * three points are collinear. */
static int make_frame(const double* x, const int32_t* a, const int32_t* b, Frame* f) {
  double u[3], v[3];
  avm_sub3(x + 3 * a[1], x + 3 * a[0], u);
  avm_sub3(x + 3 * a[2], x + 3 * a[0], v);
  avm_cross3(u, v, f->n);
  if (!(avm_normalize3(f->n) > 1e-9)) return 0;
  for (int d = 0; d < 3; ++d) f->p[d] = (x[3 * a[0] + d] + x[3 * a[1] + d] + x[3 * a[2] + d]) / 3.0;
  double side = 0;
  for (int k = 0; k < 3; ++k) side += avm_measure_height(f, x + 3 * b[k]);
  if (side < 0) avm_scale3(f->n, -1.0, f->n);
  double t[3] = {1, 0, 0};
  if (fabs(f->n[0]) > 0.9) t[0] = 0, t[1] = 1;
  avm_cross3(f->n, t, f->e1);
  avm_normalize3(f->e1);
  avm_cross3(f->n, f->e1, f->e2);
  return 1;
}

/* Centre of the circle through a, b, c (in their plane). */
static void circumcentre(const double* a, const double* b, const double* c, double out[3]) {
  double u[3], v[3], w[3], t1[3], t2[3], num[3];
  avm_sub3(b, a, u);
  avm_sub3(c, a, v);
  avm_cross3(u, v, w);
  double w2 = avm_dot3(w, w);
  avm_cross3(w, u, t1);
  avm_scale3(t1, avm_dot3(v, v), t1);
  avm_cross3(v, w, t2);
  avm_scale3(t2, avm_dot3(u, u), t2);
  avm_add3(t1, t2, num);
  for (int d = 0; d < 3; ++d) out[d] = a[d] + num[d] / (2.0 * w2);
}

/* ----------------------------------------------------------------------- the measures */

static double column_length(const double* x, const AvmComponentGrid* g, int32_t column) {
  double len = 0;
  for (int32_t j = 0; j + 1 < g->nv; ++j)
    len += avm_dist3(x + 3 * (size_t)(g->first_node + j * g->nu + column),
                     x + 3 * (size_t)(g->first_node + (j + 1) * g->nu + column));
  return len;
}

static void set_annulus(AvmValveMeasures* m, const Contour* c) {
  m->annulus_min_diameter = c->dmin;
  m->annulus_max_diameter = c->dmax;
  m->annulus_area = c->area;
  m->annulus_area_diameter = 2.0 * sqrt(c->area / AVM_PI);
  m->annulus_perimeter = c->perimeter;
  m->annulus_perimeter_diameter = c->perimeter / AVM_PI;
}

/* Sinus diameters about the axis through `centre` along f->n (avm_measure.h). */
static void sinus_diameters(const double* x, const AvmComponentGrid* wall, const Frame* f, const double* centre,
                            AvmValveMeasures* m) {
  const int32_t msin = wall->nu / 3;
  const double top = (m->commissure_height[0] + m->commissure_height[1] + m->commissure_height[2]) / 3.0;
  m->sinus_diameter = 0;
  for (int k = 0; k < 3; ++k) {
    /* Sinus k spans wall columns k*m .. (k+1)*m, between commissures C20/C01/C12 and C01/C12/C20. */
    double rmax = -1;
    for (int32_t j = 0; j < wall->nv; ++j)
      for (int32_t i = k * msin; i <= (k + 1) * msin; ++i) {
        const double* p = wall_node(x, wall, j, i % wall->nu);
        double hh = avm_measure_height(f, p);
        if (hh < 0 || hh > top) continue;
        double d[3];
        avm_sub3(p, centre, d);
        double along = avm_dot3(d, f->n);
        for (int e = 0; e < 3; ++e) d[e] -= along * f->n[e];
        rmax = fmax(rmax, avm_norm3(d));
      }
    if (rmax < 0) {
      not_measurable(m, AVM_MEASURE_SINUS, "sinus %d has no wall between the annular plane and its commissures", k);
      break;
    }
    m->sinus_diameters[k] = 2.0 * rmax;
    m->sinus_diameter += 2.0 * rmax / 3.0;
  }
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
  if (!wall || !wall->periodic_u || wall->nu < 6 || wall->nv < 2 || !lg[0] || !lg[1] || !lg[2])
    return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "measure: the mesh lacks the wall tube or a leaflet grid");
  for (int k = 0; k < 3; ++k)
    if (lg[k]->nu < 3 || lg[k]->nv < 2)
      return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "measure: leaflet %d's grid (%d x %d) is too small", k, lg[k]->nu,
                      lg[k]->nv);
  const double* x = avm_quadmesh_points(mesh);
  const size_t n_points = avm_quadmesh_point_count(mesh);
  for (size_t i = 0; i < 3 * n_points; ++i)
    if (!isfinite(x[i]))
      return avm_fail(ctx, AVM_ERR_NUMERIC, "measure: node %zu has a non-finite coordinate", i / 3);
  Frame f;
  if (!make_frame(x, h, c, &f)) return avm_fail(ctx, AVM_ERR_NUMERIC, "measure: the hinges H0 H1 H2 are collinear");
  memcpy(m->hinge_plane_point, f.p, sizeof f.p);
  memcpy(m->axis, f.n, sizeof f.n);
  for (int k = 0; k < 3; ++k) {
    m->commissure_height[k] = avm_measure_height(&f, x + 3 * c[k]);
    m->intercommissural_distance[k] = avm_dist3(x + 3 * c[k], x + 3 * c[(k + 1) % 3]);
  }
  /* Leaflet k runs from commissure k-1,k (C20, C01, C12) to commissure k,k+1 (C01, C12, C20). */
  for (int k = 0; k < 3; ++k) {
    const AvmComponentGrid* g = lg[k];
    int32_t mid = (g->nu - 1) / 2;
    m->geometric_height[k] = column_length(x, g, mid);
    int32_t fe0 = g->first_node + (g->nv - 1) * g->nu;
    double len = avm_dist3(x + 3 * c[(k + 2) % 3], x + 3 * fe0) + avm_dist3(x + 3 * (fe0 + g->nu - 1), x + 3 * c[k]);
    for (int32_t i = 0; i + 1 < g->nu; ++i) len += avm_dist3(x + 3 * (fe0 + i), x + 3 * (fe0 + i + 1));
    m->free_edge_length[k] = len;
    m->effective_height[k] = avm_measure_height(&f, x + 3 * (fe0 + mid));
  }

  double* pts = (double*)malloc(3 * (size_t)wall->nu * sizeof(double));
  double* uv = (double*)malloc(8 * (size_t)wall->nu * sizeof(double)); /* uv, then the hull's work */
  if (!pts || !uv) {
    free(pts);
    free(uv);
    return avm_fail(ctx, AVM_ERR_NO_MEMORY, "measure: out of memory");
  }
  Contour ann, stj;
  memset(&ann, 0, sizeof ann);
  memset(&stj, 0, sizeof stj);
  if (wall_contour(x, wall, &f, 1, "annular plane", pts, uv, &ann, m->not_measurable[AVM_MEASURE_ANNULUS],
                   AVM_MEASURE_REASON_CAPACITY))
    set_annulus(m, &ann);
  m->annulus_extrapolated_columns = ann.continued;
  m->annulus_extrapolation = ann.longest;
  Frame fc; /* the commissure plane through C01 C12 C20, normal away from the hinges */
  if (!make_frame(x, c, h, &fc)) {
    not_measurable(m, AVM_MEASURE_STJ, "the commissures C01 C12 C20 are collinear (no plane)");
  } else {
    avm_scale3(fc.n, -1.0, fc.n);
    avm_scale3(fc.e2, -1.0, fc.e2); /* keeps e1 x e2 = n */
    if (wall_contour(x, wall, &fc, 0, "commissure plane", pts, uv, &stj, m->not_measurable[AVM_MEASURE_STJ],
                     AVM_MEASURE_REASON_CAPACITY))
      m->stj_diameter = 2.0 * sqrt(stj.area / AVM_PI);
    m->stj_extrapolated_columns = stj.continued;
    m->stj_extrapolation = stj.longest;
  }
  free(pts);
  free(uv);

  double centre[3];
  if (m->not_measurable[AVM_MEASURE_ANNULUS][0])
    circumcentre(x + 3 * h[0], x + 3 * h[1], x + 3 * h[2], centre);
  else
    memcpy(centre, ann.centroid, sizeof centre);
  sinus_diameters(x, wall, &f, centre, m);

  AvmStatus st = avm_measure_orifice(ctx, mesh, lg, &f, c, m);
  if (st != AVM_OK) return st;
  if (m->closed)
    avm_measure_coaptation(mesh, lg, &f, contact, c, m->coaptation_height);
  else
    not_measurable(m, AVM_MEASURE_COAPTATION,
                   "the valve is open (widest axial passage between the leaflets %.1f mm, closed below %.1f mm)",
                   m->orifice_opening, AVM_MEASURE_CLOSED_MAX_OPENING_MM);

  /* Not-measurable values are NaN, so that nobody reads a 0 as a measurement. */
  const double nan = NAN;
  if (m->not_measurable[AVM_MEASURE_ANNULUS][0]) {
    m->annulus_min_diameter = m->annulus_max_diameter = m->annulus_area = nan;
    m->annulus_area_diameter = m->annulus_perimeter = m->annulus_perimeter_diameter = nan;
  }
  if (m->not_measurable[AVM_MEASURE_SINUS][0])
    m->sinus_diameter = m->sinus_diameters[0] = m->sinus_diameters[1] = m->sinus_diameters[2] = nan;
  if (m->not_measurable[AVM_MEASURE_STJ][0]) m->stj_diameter = nan;
  if (m->not_measurable[AVM_MEASURE_COAPTATION][0])
    m->coaptation_height[0] = m->coaptation_height[1] = m->coaptation_height[2] = nan;
  return AVM_OK;
}
