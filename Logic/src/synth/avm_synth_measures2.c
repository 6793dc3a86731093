/* Synthetic cohort, family 2's derived measures (and family 1's hinge-plane fields):
 * avm_measure.h's definitions evaluated on the exact (clean) geometry instead of a mesh's nodes. The hinge plane passes through the centroid
 * of H0 H1 H2 with its normal n towards the commissures; heights are along n; the annulus is the
 * wall's section by the hinge plane (the virtual basal ring; the wall's formula extends below its
 * inflow rim, so the section exists whatever the rim's height), the STJ its section by the plane
 * through C01 C12 C20. Sections are sampled at SECTION_POINTS angles, each point found by
 * bisection along the wall's z at that angle. */
#include "avm_synth_internal.h"

#include <float.h>
#include <math.h>
#include <string.h>

enum { SECTION_POINTS = 1440 };

typedef struct Plane {
  double p[3], n[3], e1[3], e2[3];
} Plane;

/* Plane through the centroid of a, b, c with normal unit((b - a) x (c - a)) turned towards `towards`. */
static void plane_through(const double a[3], const double b[3], const double c[3], const double towards[3], Plane* f) {
  double u[3], v[3], d[3];
  avm_sub3(b, a, u);
  avm_sub3(c, a, v);
  avm_cross3(u, v, f->n);
  avm_normalize3(f->n);
  for (int i = 0; i < 3; ++i) f->p[i] = (a[i] + b[i] + c[i]) / 3.0;
  avm_sub3(towards, f->p, d);
  if (avm_dot3(d, f->n) < 0) avm_scale3(f->n, -1.0, f->n);
  double x[3] = {1, 0, 0};
  if (fabs(f->n[0]) > 0.9) x[0] = 0, x[1] = 1;
  avm_cross3(f->n, x, f->e1);
  avm_normalize3(f->e1);
  avm_cross3(f->n, f->e1, f->e2);
}

static double height_of(const Plane* f, const double x[3]) {
  double d[3];
  avm_sub3(x, f->p, d);
  return avm_dot3(d, f->n);
}

/* The wall's section by a plane: at each angle the z where the wall point's height crosses 0. */
static void section(const AvmSynthGeometry* g, const Plane* f, double* pts) {
  for (int i = 0; i < SECTION_POINTS; ++i) {
    double phi = 2.0 * AVM_PI * i / SECTION_POINTS, lo = g->wall_z0 - 20.0, hi = g->wall_z1 + 20.0, p[3];
    for (int it = 0; it < 80; ++it) {
      double mid = 0.5 * (lo + hi);
      avm_synth_geom_wall_point(g, phi, mid, p);
      if (height_of(f, p) < 0)
        lo = mid;
      else
        hi = mid;
    }
    avm_synth_geom_wall_point(g, phi, 0.5 * (lo + hi), pts + 3 * i);
  }
}

typedef struct Section {
  double area, perimeter, dmin, dmax, centroid[3];
} Section;

/* Distance from the origin along (dx, dy) to the polygon uv (n points), -1 when no hit. */
static double ray_hit(const double* uv, int n, double dx, double dy) {
  double best = -1;
  for (int i = 0; i < n; ++i) {
    const double *a = uv + 2 * i, *b = uv + 2 * ((i + 1) % n);
    double ex = b[0] - a[0], ey = b[1] - a[1], det = -dx * ey + dy * ex;
    if (fabs(det) < 1e-15) continue;
    double t = (-a[0] * ey + a[1] * ex) / det, s = (dx * a[1] - dy * a[0]) / det;
    if (t > 0 && s >= 0 && s <= 1 && (best < 0 || t < best)) best = t;
  }
  return best;
}

/* Area (shoelace in the plane), area centroid, perimeter, and the shortest and longest chord
 * through the centroid towards a section point. */
static void analyse(const Plane* f, const double* pts, Section* out) {
  static const int n = SECTION_POINTS;
  double uv[2 * SECTION_POINTS], a2 = 0, cx = 0, cy = 0;
  for (int i = 0; i < n; ++i) {
    double d[3];
    avm_sub3(pts + 3 * i, f->p, d);
    uv[2 * i] = avm_dot3(d, f->e1);
    uv[2 * i + 1] = avm_dot3(d, f->e2);
  }
  for (int i = 0; i < n; ++i) {
    const double *p = uv + 2 * i, *q = uv + 2 * ((i + 1) % n);
    double w = p[0] * q[1] - q[0] * p[1];
    a2 += w;
    cx += (p[0] + q[0]) * w;
    cy += (p[1] + q[1]) * w;
  }
  cx /= 3.0 * a2;
  cy /= 3.0 * a2;
  out->area = 0.5 * fabs(a2);
  for (int d = 0; d < 3; ++d) out->centroid[d] = f->p[d] + cx * f->e1[d] + cy * f->e2[d];
  for (int i = 0; i < n; ++i) {
    uv[2 * i] -= cx;
    uv[2 * i + 1] -= cy;
  }
  out->perimeter = 0;
  out->dmin = DBL_MAX;
  out->dmax = 0;
  for (int i = 0; i < n; ++i) {
    const double *p = uv + 2 * i, *q = uv + 2 * ((i + 1) % n);
    out->perimeter += hypot(q[0] - p[0], q[1] - p[1]);
    double r = hypot(p[0], p[1]);
    if (r < 1e-12) continue;
    double back = ray_hit(uv, n, -p[0] / r, -p[1] / r);
    if (back < 0) continue;
    out->dmin = fmin(out->dmin, r + back);
    out->dmax = fmax(out->dmax, r + back);
  }
}

static double leaflet_arc(const AvmSynthGeometry* g, int k, int along_s, double fixed) {
  enum { N = 2000 };
  double prev[3], cur[3], len = 0;
  for (int i = 0; i <= N; ++i) {
    double a = (double)i / N;
    avm_synth_geom_leaflet_point(g, k, along_s ? a : fixed, along_s ? fixed : a, cur);
    if (i > 0) len += avm_dist3(prev, cur);
    memcpy(prev, cur, sizeof prev);
  }
  return len;
}

void avm_synth2_measures(const AvmSynthCase* c, AvmSynthMeasures* m) {
  memset(m, 0, sizeof *m);
  AvmSynthGeometry g;
  avm_synth_geometry_init(c, &g);
  double h[3][3], cm[3][3];
  for (int k = 0; k < 3; ++k) {
    avm_synth_geom_hinge_point(&g, k, h[k]);
    avm_synth_geom_commissure_point(&g, k, cm[k]);
  }
  double cm_centre[3];
  for (int d = 0; d < 3; ++d) cm_centre[d] = (cm[0][d] + cm[1][d] + cm[2][d]) / 3.0;
  Plane hinge, top;
  plane_through(h[0], h[1], h[2], cm_centre, &hinge);
  plane_through(cm[0], cm[1], cm[2], cm_centre, &top);
  if (avm_dot3(top.n, hinge.n) < 0) avm_scale3(top.n, -1.0, top.n); /* cm_centre lies on its own plane */
  double pts[3 * SECTION_POINTS];
  Section ann, stj;
  section(&g, &hinge, pts);
  analyse(&hinge, pts, &ann);
  section(&g, &top, pts);
  analyse(&top, pts, &stj);
  m->annulus_area_mm2 = ann.area;
  m->annulus_perimeter_mm = ann.perimeter;
  m->annulus_area_diameter_mm = 2.0 * sqrt(ann.area / AVM_PI);
  m->annulus_perimeter_diameter_mm = ann.perimeter / AVM_PI;
  m->annulus_min_diameter_mm = ann.dmin;
  m->annulus_max_diameter_mm = ann.dmax;
  m->annulus_diameter_mm = m->annulus_area_diameter_mm;
  m->stj_diameter_mm = 2.0 * sqrt(stj.area / AVM_PI);
  m->hinge_ring_diameter_mm = avm_synth_circumcircle_diameter(h[0], h[1], h[2]);
  double hc = 0;
  for (int k = 0; k < 3; ++k) {
    m->commissure_height_mm[k] = height_of(&hinge, cm[k]);
    m->intercommissural_distance_mm[k] = avm_dist3(cm[k], cm[(k + 1) % 3]);
    hc += m->commissure_height_mm[k] / 3.0;
  }
  m->mean_commissure_height_mm = hc;
  /* Sinus k: the largest distance from the axis (through the annulus centroid along n) of a wall
   * point of sinus k between the hinge plane and the mean commissure height. */
  m->sinus_diameter_mm = 0;
  for (int k = 0; k < 3; ++k) {
    double a, b, rmax = 0;
    avm_synth_geom_sinus_span(&g, k, &a, &b);
    for (int i = 0; i <= 120; ++i)
      for (int j = 0; j <= 240; ++j) {
        double p[3], d[3];
        avm_synth_geom_wall_point(&g, a + (b - a) * i / 120, g.wall_z0 - 5.0 + (g.wall_z1 + 5.0 - g.wall_z0) * j / 240, p);
        double hh = height_of(&hinge, p);
        if (hh < 0 || hh > hc) continue;
        avm_sub3(p, ann.centroid, d);
        double along = avm_dot3(d, hinge.n);
        for (int e = 0; e < 3; ++e) d[e] -= along * hinge.n[e];
        rmax = fmax(rmax, avm_norm3(d));
      }
    m->sinus_diameters_mm[k] = 2.0 * rmax;
    m->sinus_diameter_mm += 2.0 * rmax / 3.0;
  }
  for (int k = 0; k < 3; ++k) {
    double fe[3];
    avm_synth_geom_leaflet_point(&g, k, 0.5, 1.0, fe);
    m->effective_height_mm[k] = height_of(&hinge, fe);
    m->geometric_height_mm[k] = leaflet_arc(&g, k, 0, 0.5);
    m->free_edge_length_mm[k] = leaflet_arc(&g, k, 1, 1.0);
    m->attachment_length_mm[k] = leaflet_arc(&g, k, 1, 0.0);
  }
  m->closed = (c->family == 2 ? c->shape2.opening : c->shape.opening) < 0.3;
}
