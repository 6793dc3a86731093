/* Synthetic cohort: a component's tables (flat map, area element) and random fields. */
#include "avm_synth_component.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "avm_internal.h"

/* ================================================================== smooth random fields */

static double field_value(const SmoothField* f, double a, double b) {
  double sum = 0;
  for (int i = 0; i < FIELD_TERMS; ++i) sum += f->amp[i] * cos(f->ku[i] * a + f->kv[i] * b + f->phase[i]);
  return f->offset + f->scale * sum;
}

/* Wavelengths in mm between lo and hi, random directions. On the wall the first coordinate is
 * phi, so its wave numbers are integers (periodic) from 0..max_m. */
static void field_draw(SmoothField* f, AvmRng* rng, int periodic_u, int max_m, double lo, double hi) {
  for (int i = 0; i < FIELD_TERMS; ++i) {
    double k = 2.0 * AVM_SYNTH_PI / avm_rng_range(rng, lo, hi);
    double dir = avm_rng_range(rng, 0.0, 2.0 * AVM_SYNTH_PI);
    f->amp[i] = avm_rng_range(rng, 0.5, 1.0);
    f->phase[i] = avm_rng_range(rng, 0.0, 2.0 * AVM_SYNTH_PI);
    if (periodic_u) {
      f->ku[i] = (double)avm_rng_int(rng, i == 0 ? 1 : 0, max_m);
      f->kv[i] = k * (avm_rng_uniform(rng) < 0.5 ? -1.0 : 1.0);
    } else {
      f->ku[i] = k * cos(dir);
      f->kv[i] = k * sin(dir);
    }
  }
  f->offset = 0.0;
  f->scale = 1.0;
}

/* ================================================================== components */

void synth_comp_point(const Component* c, double u, double v, double p[3]) {
  if (c->leaflet < 0)
    avm_synth_geom_wall_point(c->geom, u, v, p);
  else
    avm_synth_geom_leaflet_point(c->geom, c->leaflet, u, v, p);
}

double synth_clampd(double v, double lo, double hi) { return v < lo ? lo : (v > hi ? hi : v); }

double synth_table_at(const double* table, double s) {
  double f = synth_clampd(s, 0.0, 1.0) * TAB;
  int i = (int)f;
  if (i >= TAB) return table[TAB];
  return table[i] + (f - i) * (table[i + 1] - table[i]);
}

/* Leaflet s of a flat x (xs increases with s). */
double synth_leaflet_s_of_x(const Component* c, double x) {
  if (x <= c->xs[0]) return 0.0;
  if (x >= c->xs[TAB]) return 1.0;
  int lo = 0, hi = TAB;
  while (hi - lo > 1) {
    int mid = (lo + hi) / 2;
    if (c->xs[mid] <= x) lo = mid; else hi = mid;
  }
  double span = c->xs[hi] - c->xs[lo];
  return (lo + (span > 0 ? (x - c->xs[lo]) / span : 0.0)) / TAB;
}

/* Flat coordinates used for triangulation and the Poisson-disc test (about mm). */
void synth_comp_flat(const Component* c, double u, double v, double xy[2]) {
  if (c->leaflet < 0) {
    xy[0] = u * c->mean_radius;
    xy[1] = v;
  } else {
    xy[0] = synth_table_at(c->xs, u);
    xy[1] = v * synth_table_at(c->ws, u);
  }
}

/* Coordinates of the random fields: the flat ones for leaflets, (phi, z) for the periodic wall. */
static void comp_field_coords(const Component* c, double u, double v, double ab[2]) {
  if (c->leaflet < 0) {
    ab[0] = u;
    ab[1] = v;
  } else {
    synth_comp_flat(c, u, v, ab);
  }
}

double synth_comp_density(const Component* c, double u, double v) {
  double ab[2];
  comp_field_coords(c, u, v, ab);
  return exp(c->log_half_factor * field_value(&c->density, ab[0], ab[1]));
}

double synth_comp_noise(const Component* c, double u, double v) {
  double ab[2];
  comp_field_coords(c, u, v, ab);
  return field_value(&c->noise, ab[0], ab[1]);
}

/* X_u and X_v by central differences kept inside the rectangle; leaflet s away from the
 * commissure corners where X_v vanishes. */
void synth_comp_tangents(const Component* c, double u, double v, double tu[3], double tv[3]) {
  const double h = 1e-4;
  if (c->leaflet >= 0) u = synth_clampd(u, 0.01, 0.99);
  double ua = u - h, ub = u + h, va = v - h, vb = v + h;
  if (c->leaflet >= 0) {
    ua = fmax(ua, c->u0);
    ub = fmin(ub, c->u1);
  }
  va = fmax(va, c->v0);
  vb = fmin(vb, c->v1);
  double pa[3], pb[3], qa[3], qb[3];
  synth_comp_point(c, ua, v, pa);
  synth_comp_point(c, ub, v, pb);
  synth_comp_point(c, u, va, qa);
  synth_comp_point(c, u, vb, qb);
  for (int d = 0; d < 3; ++d) {
    tu[d] = (pb[d] - pa[d]) / (ub - ua);
    tv[d] = (qb[d] - qa[d]) / (vb - va);
  }
}

/* Unit normal X_u x X_v: outward on the wall, towards the aorta on the leaflets. */
void synth_comp_normal(const Component* c, double u, double v, double n[3]) {
  double tu[3], tv[3];
  synth_comp_tangents(c, u, v, tu, tv);
  avm_cross3(tu, tv, n);
  double len = avm_norm3(n);
  if (len > 0) {
    for (int d = 0; d < 3; ++d) n[d] /= len;
  } else {
    n[0] = n[1] = 0;
    n[2] = 1;
  }
}

static double grid_u(const Component* c, int i) { return c->u0 + (c->u1 - c->u0) * i / (GRID_U - 1); }
static double grid_v(const Component* c, int j) { return c->v0 + (c->v1 - c->v0) * j / (GRID_V - 1); }

/* Area element at (u, v), bilinear in the grid table. */
double synth_comp_jacobian(const Component* c, double u, double v) {
  double fu = synth_clampd((u - c->u0) / (c->u1 - c->u0), 0, 1) * (GRID_U - 1);
  double fv = synth_clampd((v - c->v0) / (c->v1 - c->v0), 0, 1) * (GRID_V - 1);
  int i = (int)fu, j = (int)fv;
  if (i >= GRID_U - 1) i = GRID_U - 2;
  if (j >= GRID_V - 1) j = GRID_V - 2;
  double a = fu - i, b = fv - j;
  const double* J = c->jac;
  return (1 - a) * (1 - b) * J[j * GRID_U + i] + a * (1 - b) * J[j * GRID_U + i + 1] + (1 - a) * b * J[(j + 1) * GRID_U + i] +
         a * b * J[(j + 1) * GRID_U + i + 1];
}

static void leaflet_tables(Component* c) {
  double prev[3], cur[3];
  c->width_max = 0;
  for (int i = 0; i <= TAB; ++i) {
    double s = (double)i / TAB;
    avm_synth_geom_leaflet_point(c->geom, c->leaflet, s, 0.5, cur);
    c->xs[i] = i == 0 ? 0.0 : c->xs[i - 1] + sqrt((cur[0] - prev[0]) * (cur[0] - prev[0]) + (cur[1] - prev[1]) * (cur[1] - prev[1]) +
                                                   (cur[2] - prev[2]) * (cur[2] - prev[2]));
    memcpy(prev, cur, sizeof prev);
    double w = 0, a[3], b[3];
    avm_synth_geom_leaflet_point(c->geom, c->leaflet, s, 0.0, a);
    for (int j = 1; j <= 32; ++j) {
      avm_synth_geom_leaflet_point(c->geom, c->leaflet, s, j / 32.0, b);
      w += sqrt((b[0] - a[0]) * (b[0] - a[0]) + (b[1] - a[1]) * (b[1] - a[1]) + (b[2] - a[2]) * (b[2] - a[2]));
      memcpy(a, b, sizeof a);
    }
    c->ws[i] = w;
    c->width_max = fmax(c->width_max, w);
  }
}

static void wall_tables(Component* c) {
  double sum = 0;
  int n = 0;
  for (int i = 0; i < 64; ++i)
    for (int j = 0; j <= 16; ++j, ++n) sum += avm_synth_geom_wall_radius(c->geom, 2 * AVM_SYNTH_PI * i / 64, c->v0 + (c->v1 - c->v0) * j / 16);
  c->mean_radius = sum / n;
  c->perimeter = 2 * AVM_SYNTH_PI * c->mean_radius;
}

/* Area element |X_u x X_v| at the grid nodes, by differences of the grid points themselves (one
 * shape evaluation per node; the table only steers the sampling density). Leaflet corners
 * (s = 0, 1) have zero area element. */
static int jacobian_table(Component* c) {
  double* X = (double*)malloc(sizeof(double) * 3 * GRID_U * GRID_V);
  if (!X) return 0;
  for (int j = 0; j < GRID_V; ++j)
    for (int i = 0; i < GRID_U; ++i) synth_comp_point(c, grid_u(c, i), grid_v(c, j), X + 3 * (j * GRID_U + i));
  double du = (c->u1 - c->u0) / (GRID_U - 1), dv = (c->v1 - c->v0) / (GRID_V - 1);
  int periodic = c->leaflet < 0;
  c->jac_max = 0;
  c->area = 0;
  for (int j = 0; j < GRID_V; ++j)
    for (int i = 0; i < GRID_U; ++i) {
      /* the wall's u = 0 and u = 2 pi columns are the same points: wrap past them */
      int i0 = i > 0 ? i - 1 : (periodic ? GRID_U - 2 : 0), i1 = i < GRID_U - 1 ? i + 1 : (periodic ? 1 : GRID_U - 1);
      int j0 = j > 0 ? j - 1 : 0, j1 = j < GRID_V - 1 ? j + 1 : GRID_V - 1;
      double su = periodic ? 2.0 * du : (i1 - i0) * du, sv = (j1 - j0) * dv;
      const double *pu0 = X + 3 * (j * GRID_U + i0), *pu1 = X + 3 * (j * GRID_U + i1);
      const double *pv0 = X + 3 * (j0 * GRID_U + i), *pv1 = X + 3 * (j1 * GRID_U + i);
      double tu[3], tv[3], n[3];
      for (int d = 0; d < 3; ++d) {
        tu[d] = (pu1[d] - pu0[d]) / su;
        tv[d] = (pv1[d] - pv0[d]) / sv;
      }
      avm_cross3(tu, tv, n);
      double J = (c->leaflet >= 0 && (i == 0 || i == GRID_U - 1)) ? 0.0 : avm_norm3(n);
      c->jac[j * GRID_U + i] = J;
      c->jac_max = fmax(c->jac_max, J);
      double w = (i == 0 || i == GRID_U - 1 ? 0.5 : 1.0) * (j == 0 || j == GRID_V - 1 ? 0.5 : 1.0);
      c->area += w * J * du * dv;
    }
  free(X);
  return 1;
}

/* Rescale the density field to [-1, 1] and the noise field to mean 0, SD 1 (area-weighted). */
static void normalise_fields(Component* c) {
  double lo = INFINITY, hi = -INFINITY, sw = 0, s1 = 0, s2 = 0;
  for (int j = 0; j < GRID_V; ++j)
    for (int i = 0; i < GRID_U; ++i) {
      double ab[2], J = c->jac[j * GRID_U + i];
      comp_field_coords(c, grid_u(c, i), grid_v(c, j), ab);
      double d = field_value(&c->density, ab[0], ab[1]);
      lo = fmin(lo, d);
      hi = fmax(hi, d);
      double q = field_value(&c->noise, ab[0], ab[1]);
      sw += J;
      s1 += J * q;
      s2 += J * q * q;
    }
  double span = hi - lo > 1e-12 ? hi - lo : 1.0;
  c->density.scale = 2.0 / span;
  c->density.offset = -1.0 - 2.0 * lo / span;
  double mean = s1 / sw, var = s2 / sw - mean * mean;
  double sd = var > 1e-24 ? sqrt(var) : 1.0;
  c->noise.scale = 1.0 / sd;
  c->noise.offset = -mean / sd;
  double integral = 0;
  double du = (c->u1 - c->u0) / (GRID_U - 1), dv = (c->v1 - c->v0) / (GRID_V - 1);
  for (int j = 0; j < GRID_V; ++j)
    for (int i = 0; i < GRID_U; ++i) integral += synth_comp_density(c, grid_u(c, i), grid_v(c, j)) * c->jac[j * GRID_U + i] * du * dv;
  c->density_integral = integral;
}

/* Build component id of the case; its random fields come first from the component's stream,
 * which the caller continues to use for the points. */
Component* synth_component_create(const AvmSynthCase* cs, const AvmSynthGeometry* geom, int id, AvmRng* rng) {
  Component* c = (Component*)calloc(1, sizeof *c);
  if (!c) return NULL;
  c->geom = geom;
  c->id = id;
  c->leaflet = id == AVM_COMPONENT_WALL ? -1 : id - AVM_COMPONENT_LEAFLET0;
  if (c->leaflet < 0) {
    c->u0 = 0;
    c->u1 = 2 * AVM_SYNTH_PI;
    c->v0 = geom->wall_z0;
    c->v1 = geom->wall_z1;
    wall_tables(c);
  } else {
    c->u0 = 0;
    c->u1 = 1;
    c->v0 = 0;
    c->v1 = 1;
    leaflet_tables(c);
  }
  if (!jacobian_table(c)) {
    free(c);
    return NULL;
  }
  c->log_half_factor = 0.5 * log(cs->density_factor[id]);
  int wall = c->leaflet < 0;
  field_draw(&c->density, rng, wall, 2, wall ? 25.0 : 20.0, wall ? 60.0 : 50.0);
  field_draw(&c->noise, rng, wall, 5, wall ? 10.0 : 8.0, wall ? 30.0 : 25.0);
  normalise_fields(c);
  return c;
}
