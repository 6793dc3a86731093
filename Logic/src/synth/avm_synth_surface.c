/* Synthetic cohort: irregular target surfaces, annotated curves and landmarks.
 *
 * Each component (the wall, each leaflet) is sampled in its parameter rectangle of
 * avm_valve_shape: the wall (u, v) = (phi, z), a leaflet (u, v) = (s, t). Points are drawn
 * with a 3D density that varies smoothly by a factor 3..5 (acceptance proportional to the
 * density times the area element |X_u x X_v|) and kept apart by a variable-radius
 * Poisson-disc test, so triangles are uneven but not slivers. They are triangulated by
 * vtkDelaunay2D in flat coordinates that roughly preserve 3D lengths:
 *   wall    (x, y) = (phi * mean radius, z), periodic in x (points near the seam are
 *           replicated across it and only triangles whose centroid lies in one period kept);
 *   leaflet (x, y) = (arc length of the mid-line t = 1/2 up to s, t * w(s)) with w(s) the
 *           attachment-to-free-edge length, a lens whose two corners are the commissures
 *           (one vertex each, so no degenerate triangles where the parametrisation collapses).
 * Points then get the surface noise (a smooth random normal displacement plus white normal
 * jitter) and the case pose.
 */
#include "avm_synth_internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "avm_internal.h"

#define TAB 512     /* leaflet domain tables along s */
#define GRID_U 129  /* area element and field normalisation grid */
#define GRID_V 65
#define FIELD_TERMS 4
#define DISC_FRACTION 0.55 /* Poisson-disc radius as a fraction of the local target edge length */

/* ================================================================== smooth random fields */

/* value = offset + scale * sum_i amp_i cos(ku_i * a + kv_i * b + phase_i) over field coordinates (a, b). */
typedef struct SmoothField {
  double amp[FIELD_TERMS], ku[FIELD_TERMS], kv[FIELD_TERMS], phase[FIELD_TERMS];
  double offset, scale;
} SmoothField;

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

typedef struct Component {
  const AvmValveShape* shape;
  int id;      /* AVM_COMPONENT_* */
  int leaflet; /* 0..2, -1 for the wall */
  double u0, u1, v0, v1;
  double xs[TAB + 1], ws[TAB + 1]; /* leaflet: flat x(s) and width w(s) at s = i / TAB */
  double width_max;
  double mean_radius, perimeter;   /* wall */
  double jac[GRID_U * GRID_V];     /* |X_u x X_v| at the grid nodes */
  double jac_max, area;
  SmoothField density; /* normalised to [-1, 1] */
  double log_half_factor;
  SmoothField noise;   /* normalised to area-weighted mean 0, SD 1 */
  double density_integral; /* integral of the density over the surface, mm^2 */
} Component;

static void comp_point(const Component* c, double u, double v, double p[3]) {
  if (c->leaflet < 0)
    avm_valve_wall_point(c->shape, u, v, p);
  else
    avm_valve_leaflet_point(c->shape, c->leaflet, u, v, p);
}

static double clampd(double v, double lo, double hi) { return v < lo ? lo : (v > hi ? hi : v); }

static double table_at(const double* table, double s) {
  double f = clampd(s, 0.0, 1.0) * TAB;
  int i = (int)f;
  if (i >= TAB) return table[TAB];
  return table[i] + (f - i) * (table[i + 1] - table[i]);
}

/* Leaflet s of a flat x (xs increases with s). */
static double leaflet_s_of_x(const Component* c, double x) {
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
static void comp_flat(const Component* c, double u, double v, double xy[2]) {
  if (c->leaflet < 0) {
    xy[0] = u * c->mean_radius;
    xy[1] = v;
  } else {
    xy[0] = table_at(c->xs, u);
    xy[1] = v * table_at(c->ws, u);
  }
}

/* Coordinates of the random fields: the flat ones for leaflets, (phi, z) for the periodic wall. */
static void comp_field_coords(const Component* c, double u, double v, double ab[2]) {
  if (c->leaflet < 0) {
    ab[0] = u;
    ab[1] = v;
  } else {
    comp_flat(c, u, v, ab);
  }
}

static double comp_density(const Component* c, double u, double v) {
  double ab[2];
  comp_field_coords(c, u, v, ab);
  return exp(c->log_half_factor * field_value(&c->density, ab[0], ab[1]));
}

static double comp_noise(const Component* c, double u, double v) {
  double ab[2];
  comp_field_coords(c, u, v, ab);
  return field_value(&c->noise, ab[0], ab[1]);
}

/* X_u and X_v by central differences kept inside the rectangle; leaflet s away from the
 * commissure corners where X_v vanishes. */
static void comp_tangents(const Component* c, double u, double v, double tu[3], double tv[3]) {
  const double h = 1e-4;
  if (c->leaflet >= 0) u = clampd(u, 0.01, 0.99);
  double ua = u - h, ub = u + h, va = v - h, vb = v + h;
  if (c->leaflet >= 0) {
    ua = fmax(ua, c->u0);
    ub = fmin(ub, c->u1);
  }
  va = fmax(va, c->v0);
  vb = fmin(vb, c->v1);
  double pa[3], pb[3], qa[3], qb[3];
  comp_point(c, ua, v, pa);
  comp_point(c, ub, v, pb);
  comp_point(c, u, va, qa);
  comp_point(c, u, vb, qb);
  for (int d = 0; d < 3; ++d) {
    tu[d] = (pb[d] - pa[d]) / (ub - ua);
    tv[d] = (qb[d] - qa[d]) / (vb - va);
  }
}

static void cross3(const double a[3], const double b[3], double out[3]) {
  out[0] = a[1] * b[2] - a[2] * b[1];
  out[1] = a[2] * b[0] - a[0] * b[2];
  out[2] = a[0] * b[1] - a[1] * b[0];
}

static double norm3(const double a[3]) { return sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]); }

/* Unit normal X_u x X_v: outward on the wall, towards the aorta on the leaflets. */
static void comp_normal(const Component* c, double u, double v, double n[3]) {
  double tu[3], tv[3];
  comp_tangents(c, u, v, tu, tv);
  cross3(tu, tv, n);
  double len = norm3(n);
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
static double comp_jacobian(const Component* c, double u, double v) {
  double fu = clampd((u - c->u0) / (c->u1 - c->u0), 0, 1) * (GRID_U - 1);
  double fv = clampd((v - c->v0) / (c->v1 - c->v0), 0, 1) * (GRID_V - 1);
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
    avm_valve_leaflet_point(c->shape, c->leaflet, s, 0.5, cur);
    c->xs[i] = i == 0 ? 0.0 : c->xs[i - 1] + sqrt((cur[0] - prev[0]) * (cur[0] - prev[0]) + (cur[1] - prev[1]) * (cur[1] - prev[1]) +
                                                   (cur[2] - prev[2]) * (cur[2] - prev[2]));
    memcpy(prev, cur, sizeof prev);
    double w = 0, a[3], b[3];
    avm_valve_leaflet_point(c->shape, c->leaflet, s, 0.0, a);
    for (int j = 1; j <= 32; ++j) {
      avm_valve_leaflet_point(c->shape, c->leaflet, s, j / 32.0, b);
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
    for (int j = 0; j <= 16; ++j, ++n) sum += avm_valve_wall_radius(c->shape, 2 * AVM_SYNTH_PI * i / 64, c->v0 + (c->v1 - c->v0) * j / 16);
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
    for (int i = 0; i < GRID_U; ++i) comp_point(c, grid_u(c, i), grid_v(c, j), X + 3 * (j * GRID_U + i));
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
      cross3(tu, tv, n);
      double J = (c->leaflet >= 0 && (i == 0 || i == GRID_U - 1)) ? 0.0 : norm3(n);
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
    for (int i = 0; i < GRID_U; ++i) integral += comp_density(c, grid_u(c, i), grid_v(c, j)) * c->jac[j * GRID_U + i] * du * dv;
  c->density_integral = integral;
}

/* Build component id of the case; its random fields come first from the component's stream,
 * which the caller continues to use for the points. */
static Component* component_create(const AvmSynthCase* cs, int id, AvmRng* rng) {
  Component* c = (Component*)calloc(1, sizeof *c);
  if (!c) return NULL;
  c->shape = &cs->shape;
  c->id = id;
  c->leaflet = id == AVM_COMPONENT_WALL ? -1 : id - AVM_COMPONENT_LEAFLET0;
  if (c->leaflet < 0) {
    c->u0 = 0;
    c->u1 = 2 * AVM_SYNTH_PI;
    c->v0 = -cs->shape.lvot_length;
    c->v1 = cs->shape.commissure_height + cs->shape.aorta_length;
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

/* ================================================================== point sampling */

typedef struct Sample {
  double u, v, x, y;
} Sample;

typedef struct SampleList {
  size_t n, cap;
  Sample* a;
} SampleList;

static int samples_push(SampleList* l, double u, double v, const double xy[2]) {
  if (l->n == l->cap) {
    size_t cap = l->cap ? 2 * l->cap : 1024;
    Sample* a = (Sample*)realloc(l->a, cap * sizeof *a);
    if (!a) return 0;
    l->a = a;
    l->cap = cap;
  }
  l->a[l->n++] = (Sample){u, v, xy[0], xy[1]};
  return 1;
}

/* Target edge length at (u, v) for points_per_area = rho_scale * density (equilateral
 * triangles: rho = 2 / (sqrt(3) h^2)). */
static double target_edge(const Component* c, double rho_scale, double u, double v) {
  return sqrt(2.0 / (sqrt(3.0) * rho_scale * comp_density(c, u, v)));
}

/* Points along the boundary line v = v_fixed, spaced by the local target edge length with
 * +-20% jitter. Open lines exclude their ends (the leaflet corners); closed ones wrap. */
static int boundary_line(const Component* c, AvmRng* rng, double rho_scale, double v_fixed, int closed, SampleList* out) {
  enum { M = 1024 };
  double q[M + 1], prev[3], cur[3];
  q[0] = 0;
  comp_point(c, c->u0, v_fixed, prev);
  for (int i = 1; i <= M; ++i) {
    double u = c->u0 + (c->u1 - c->u0) * i / M, um = c->u0 + (c->u1 - c->u0) * (i - 0.5) / M;
    comp_point(c, u, v_fixed, cur);
    double d[3] = {cur[0] - prev[0], cur[1] - prev[1], cur[2] - prev[2]};
    q[i] = q[i - 1] + norm3(d) / target_edge(c, rho_scale, um, v_fixed);
    memcpy(prev, cur, sizeof prev);
  }
  int n = (int)floor(q[M] + 0.5);
  if (n < (closed ? 8 : 4)) n = closed ? 8 : 4;
  double offset = closed ? avm_rng_uniform(rng) : 0.0;
  int seg = 0;
  for (int i = closed ? 0 : 1; i < n; ++i) {
    double target = (i + offset + avm_rng_range(rng, -0.2, 0.2)) / n * q[M];
    while (seg < M - 1 && q[seg + 1] < target) ++seg;
    double span = q[seg + 1] - q[seg];
    double f = span > 0 ? clampd((target - q[seg]) / span, 0, 1) : 0;
    double u = c->u0 + (c->u1 - c->u0) * (seg + f) / M, xy[2];
    comp_flat(c, u, v_fixed, xy);
    if (!samples_push(out, u, v_fixed, xy)) return 0;
  }
  return 1;
}

/* A uniform grid over the flat domain for the Poisson-disc test (cell >= largest radius, so
 * the 3x3 neighbourhood holds every conflicting point). */
typedef struct DiscGrid {
  double x0, y0, cell_x, cell_y;
  int nx, ny, periodic;
  double period;
  int* head;
  int* next;
  size_t next_cap;
} DiscGrid;

static int grid_init(DiscGrid* g, double x0, double x1, double y0, double y1, double cell, int periodic) {
  memset(g, 0, sizeof *g);
  g->x0 = x0;
  g->y0 = y0;
  g->periodic = periodic;
  g->period = x1 - x0;
  g->nx = (int)fmax(1.0, floor((x1 - x0) / cell));
  g->ny = (int)fmax(1.0, floor((y1 - y0) / cell));
  if (g->nx > 4096) g->nx = 4096;
  if (g->ny > 4096) g->ny = 4096;
  g->cell_x = (x1 - x0) / g->nx;
  g->cell_y = (y1 - y0) / g->ny;
  g->head = (int*)malloc(sizeof(int) * (size_t)g->nx * (size_t)g->ny);
  if (!g->head) return 0;
  for (int i = 0; i < g->nx * g->ny; ++i) g->head[i] = -1;
  return 1;
}

static void grid_cell(const DiscGrid* g, double x, double y, int* cx, int* cy) {
  *cx = (int)floor((x - g->x0) / g->cell_x);
  *cy = (int)floor((y - g->y0) / g->cell_y);
  if (g->periodic) *cx = ((*cx % g->nx) + g->nx) % g->nx;
  *cx = *cx < 0 ? 0 : (*cx >= g->nx ? g->nx - 1 : *cx);
  *cy = *cy < 0 ? 0 : (*cy >= g->ny ? g->ny - 1 : *cy);
}

static int grid_insert(DiscGrid* g, const SampleList* l, size_t index) {
  if (index >= g->next_cap) {
    size_t cap = g->next_cap ? 2 * g->next_cap : 4096;
    while (cap <= index) cap *= 2;
    int* next = (int*)realloc(g->next, cap * sizeof *next);
    if (!next) return 0;
    g->next = next;
    g->next_cap = cap;
  }
  int cx, cy;
  grid_cell(g, l->a[index].x, l->a[index].y, &cx, &cy);
  g->next[index] = g->head[cy * g->nx + cx];
  g->head[cy * g->nx + cx] = (int)index;
  return 1;
}

/* Non-zero when some point lies closer than r to (x, y). */
static int grid_conflict(const DiscGrid* g, const SampleList* l, double x, double y, double r) {
  int cx, cy;
  grid_cell(g, x, y, &cx, &cy);
  for (int dy = -1; dy <= 1; ++dy) {
    int yy = cy + dy;
    if (yy < 0 || yy >= g->ny) continue;
    for (int dx = -1; dx <= 1; ++dx) {
      int xx = cx + dx;
      if (g->periodic) xx = ((xx % g->nx) + g->nx) % g->nx;
      else if (xx < 0 || xx >= g->nx) continue;
      for (int k = g->head[yy * g->nx + xx]; k >= 0; k = g->next[k]) {
        double ex = l->a[k].x - x, ey = l->a[k].y - y;
        if (g->periodic) ex -= g->period * floor(ex / g->period + 0.5);
        if (ex * ex + ey * ey < r * r) return 1;
      }
    }
  }
  return 0;
}

static void grid_free(DiscGrid* g) {
  free(g->head);
  free(g->next);
}

/* Interior points: uniform (u, v) accepted with probability density * area element / max,
 * then refused when nearer than half an edge to the boundary or DISC_FRACTION of an edge to
 * an earlier point. Stops at `wanted` points (or when the domain is saturated). */
static int interior_points(const Component* c, AvmRng* rng, double rho_scale, size_t wanted, SampleList* pts) {
  double dens_max = exp(c->log_half_factor), h_max = sqrt(2.0 / (sqrt(3.0) * rho_scale * exp(-c->log_half_factor)));
  double x1 = c->leaflet < 0 ? c->perimeter : c->xs[TAB];
  double y0 = c->leaflet < 0 ? c->v0 : 0.0, y1 = c->leaflet < 0 ? c->v1 : c->width_max;
  DiscGrid g;
  if (!grid_init(&g, 0.0, x1, y0, y1, DISC_FRACTION * h_max, c->leaflet < 0)) return 0;
  int ok = 1;
  for (size_t i = 0; i < pts->n && ok; ++i) ok = grid_insert(&g, pts, i);
  size_t accepted = 0, tries = 0, max_tries = 200 * wanted + 10000;
  double bound = dens_max * c->jac_max;
  while (ok && accepted < wanted && tries++ < max_tries) {
    double u = avm_rng_range(rng, c->u0, c->u1), v = avm_rng_range(rng, c->v0, c->v1);
    double accept = avm_rng_uniform(rng);
    double dens = comp_density(c, u, v);
    if (accept * bound >= dens * comp_jacobian(c, u, v)) continue;
    double xy[2];
    comp_flat(c, u, v, xy);
    double h = sqrt(2.0 / (sqrt(3.0) * rho_scale * dens));
    double lo = c->leaflet < 0 ? xy[1] - c->v0 : xy[1];
    double hi = c->leaflet < 0 ? c->v1 - xy[1] : table_at(c->ws, u) - xy[1];
    if (lo < 0.5 * h || hi < 0.5 * h) continue;
    if (grid_conflict(&g, pts, xy[0], xy[1], DISC_FRACTION * h)) continue;
    ok = samples_push(pts, u, v, xy) && grid_insert(&g, pts, pts->n - 1);
    ++accepted;
  }
  grid_free(&g);
  return ok;
}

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
static AvmStatus triangulate_leaflet(AvmContext* ctx, const Component* c, const SampleList* pts, int32_t** tris, size_t* n_tris) {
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
    if (cy <= 0.0 || cy >= table_at(c->ws, leaflet_s_of_x(c, cx))) continue;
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
static AvmStatus triangulate_wall(AvmContext* ctx, const Component* c, const SampleList* pts, double band, int32_t** tris,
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
  cross3(u, v, c);
  return atan2(norm3(c), u[0] * v[0] + u[1] * v[1] + u[2] * v[2]);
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
static int flip_to_3d_delaunay(const double* P, const SampleList* pts, double period, int32_t* tris, size_t nt) {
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

/* ================================================================== one surface */

/* Surface point of (u, v) with the smooth noise (no white jitter), in the valve frame. */
static void noisy_point(const Component* c, double sigma_smooth, double u, double v, double p[3], double n[3]) {
  comp_point(c, u, v, p);
  comp_normal(c, u, v, n);
  double d = sigma_smooth * comp_noise(c, u, v);
  for (int k = 0; k < 3; ++k) p[k] += d * n[k];
}

/* Area-weighted vertex normals of the clean mesh (oriented like X_u x X_v, as the triangles
 * are); cheaper than differentiating the shape at every vertex. */
static void vertex_normals(const double* P, size_t np, const int32_t* tris, size_t nt, double* N) {
  memset(N, 0, sizeof(double) * 3 * np);
  for (size_t t = 0; t < nt; ++t) {
    const double *a = P + 3 * tris[3 * t], *b = P + 3 * tris[3 * t + 1], *c = P + 3 * tris[3 * t + 2];
    double u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, v[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]}, n[3];
    cross3(u, v, n);
    for (int k = 0; k < 3; ++k)
      for (int d = 0; d < 3; ++d) N[3 * tris[3 * t + k] + d] += n[d];
  }
  for (size_t i = 0; i < np; ++i) {
    double len = norm3(N + 3 * i);
    for (int d = 0; d < 3; ++d) N[3 * i + d] = len > 0 ? N[3 * i + d] / len : (d == 2);
  }
}

/* Compact the used points, add the noise (smooth field + white, along the normal), map to LPS
 * and make the surface. clean holds the noise-free valve-frame points. */
static AvmSurface* finish_surface(AvmContext* ctx, const Component* c, const AvmSynthCase* cs, double sigma, AvmRng* rng,
                                  const SampleList* pts, const double* clean, int32_t* tris, size_t n_tris) {
  size_t np = pts->n ? pts->n : 1;
  int32_t* remap = (int32_t*)malloc(sizeof(int32_t) * np);
  double* xyz = (double*)malloc(sizeof(double) * 3 * np);
  double* normals = (double*)malloc(sizeof(double) * 3 * np);
  AvmSurface* s = NULL;
  if (!remap || !xyz || !normals) {
    avm_fail(ctx, AVM_ERR_NO_MEMORY, "synth: out of memory");
    goto done;
  }
  vertex_normals(clean, pts->n, tris, n_tris, normals);
  for (size_t i = 0; i < pts->n; ++i) remap[i] = -1;
  for (size_t t = 0; t < 3 * n_tris; ++t) remap[tris[t]] = 0;
  int32_t used = 0;
  for (size_t i = 0; i < pts->n; ++i) {
    if (remap[i] < 0) continue;
    remap[i] = used;
    double d = 0.8 * sigma * comp_noise(c, pts->a[i].u, pts->a[i].v) + 0.6 * sigma * avm_rng_normal(rng), p[3];
    for (int k = 0; k < 3; ++k) p[k] = clean[3 * i + k] + d * normals[3 * i + k];
    avm_synth_valve_to_lps(cs, p, xyz + 3 * used);
    ++used;
  }
  for (size_t t = 0; t < 3 * n_tris; ++t) tris[t] = remap[tris[t]];
  s = avm_surface_create(ctx, (size_t)used, xyz, n_tris, tris);
done:
  free(remap);
  free(xyz);
  free(normals);
  return s;
}

/* Sample, triangulate and finish component c with about target triangles. */
static AvmSurface* make_surface(AvmContext* ctx, const Component* c, const AvmSynthCase* cs, double sigma, int target,
                                AvmRng* rng) {
  SampleList pts = {0, 0, NULL};
  int32_t* tris = NULL;
  double* clean = NULL;
  size_t n_tris = 0;
  AvmSurface* s = NULL;
  /* A disc has T = 2V - B - 2 triangles, a tube T = 2V - B; V ~ T/2 sets the density first. */
  double rho_scale = 0.5 * target / c->density_integral;
  int ok = 1;
  if (c->leaflet >= 0) {
    double xy[2];
    comp_flat(c, 0.0, 0.0, xy);
    ok = samples_push(&pts, 0.0, 0.0, xy);
    comp_flat(c, 1.0, 0.0, xy);
    ok = ok && samples_push(&pts, 1.0, 0.0, xy);
    ok = ok && boundary_line(c, rng, rho_scale, 0.0, 0, &pts) && boundary_line(c, rng, rho_scale, 1.0, 0, &pts);
  } else {
    ok = boundary_line(c, rng, rho_scale, c->v0, 1, &pts) && boundary_line(c, rng, rho_scale, c->v1, 1, &pts);
  }
  long boundary = (long)pts.n;
  long wanted = c->leaflet >= 0 ? (target - boundary + 2) / 2 : (target - boundary) / 2;
  if (wanted < 1) wanted = 1;
  ok = ok && interior_points(c, rng, rho_scale, (size_t)wanted, &pts);
  if (!ok) {
    avm_fail(ctx, AVM_ERR_NO_MEMORY, "synth: out of memory sampling %s", avm_component_name(c->id));
    goto done;
  }
  double h_max = sqrt(2.0 / (sqrt(3.0) * rho_scale * exp(-c->log_half_factor)));
  AvmStatus st = c->leaflet >= 0 ? triangulate_leaflet(ctx, c, &pts, &tris, &n_tris)
                                 : triangulate_wall(ctx, c, &pts, 6.0 * h_max, &tris, &n_tris);
  if (st != AVM_OK) goto done;
  if (n_tris == 0) {
    avm_fail(ctx, AVM_ERR_INTERNAL, "synth: %s triangulation is empty", avm_component_name(c->id));
    goto done;
  }
  clean = (double*)malloc(sizeof(double) * 3 * pts.n);
  if (!clean) {
    avm_fail(ctx, AVM_ERR_NO_MEMORY, "synth: out of memory");
    goto done;
  }
  for (size_t i = 0; i < pts.n; ++i) comp_point(c, pts.a[i].u, pts.a[i].v, clean + 3 * i);
  if (!flip_to_3d_delaunay(clean, &pts, c->leaflet < 0 ? c->perimeter : 0.0, tris, n_tris)) {
    avm_fail(ctx, AVM_ERR_NO_MEMORY, "synth: out of memory");
    goto done;
  }
  s = finish_surface(ctx, c, cs, sigma, rng, &pts, clean, tris, n_tris);
done:
  free(pts.a);
  free(tris);
  free(clean);
  return s;
}

/* The four components of a case with their tables and random fields, built once and shared
 * by the surfaces, the curves and the landmarks. */
struct AvmSynthModel {
  AvmSynthCase cs;
  Component* comps[AVM_COMPONENT_COUNT];
  AvmRng after_fields[AVM_COMPONENT_COUNT]; /* each component's stream after its fields */
};

void avm_synth_model_destroy(AvmSynthModel* m) {
  if (!m) return;
  for (int k = 0; k < AVM_COMPONENT_COUNT; ++k) free(m->comps[k]);
  free(m);
}

AvmStatus avm_synth_model_create(AvmContext* ctx, const AvmSynthCase* cs, AvmSynthModel** out) {
  *out = NULL;
  if (!cs) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "synth: NULL case");
  AvmStatus st = avm_valve_shape_validate(ctx, &cs->shape);
  if (st != AVM_OK) return st;
  AvmSynthModel* m = (AvmSynthModel*)calloc(1, sizeof *m);
  if (!m) return avm_fail(ctx, AVM_ERR_NO_MEMORY, "synth: out of memory");
  m->cs = *cs;
  for (int k = 0; k < AVM_COMPONENT_COUNT; ++k) {
    avm_rng_init(&m->after_fields[k], cs->seed, (uint64_t)cs->case_index, AVM_STREAM_SURFACE + (uint64_t)k);
    m->comps[k] = component_create(&m->cs, k, &m->after_fields[k]);
    if (!m->comps[k]) {
      avm_synth_model_destroy(m);
      return avm_fail(ctx, AVM_ERR_NO_MEMORY, "synth: out of memory");
    }
  }
  *out = m;
  return AVM_OK;
}

AvmStatus avm_synth_model_surfaces(AvmContext* ctx, const AvmSynthModel* m, const AvmSynthOptions* options,
                                   AvmSurface* out[AVM_COMPONENT_COUNT]) {
  if (!m || !options || !out) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "synth: NULL argument");
  for (int k = 0; k < AVM_COMPONENT_COUNT; ++k) out[k] = NULL;
  AvmStatus st = avm_synth_options_validate(ctx, options);
  if (st != AVM_OK) return st;
  double total_area = 0;
  for (int k = 0; k < AVM_COMPONENT_COUNT; ++k) total_area += m->comps[k]->area;
  for (int k = 0; st == AVM_OK && k < AVM_COMPONENT_COUNT; ++k) {
    AvmRng rng = m->after_fields[k];
    int target = (int)floor(options->target_triangles * m->comps[k]->area / total_area + 0.5);
    if (target < 200) target = 200;
    out[k] = make_surface(ctx, m->comps[k], &m->cs, options->surface_noise_mm, target, &rng);
    if (!out[k]) st = avm_context_status(ctx) != AVM_OK ? avm_context_status(ctx) : AVM_ERR_INTERNAL;
  }
  if (st != AVM_OK)
    for (int k = 0; k < AVM_COMPONENT_COUNT; ++k) {
      avm_surface_destroy(out[k]);
      out[k] = NULL;
    }
  return st;
}

AvmStatus avm_synth_case_surfaces(AvmContext* ctx, const AvmSynthOptions* options, const AvmSynthCase* cs,
                                  AvmSurface* out[AVM_COMPONENT_COUNT]) {
  if (!options || !cs || !out) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "synth: NULL argument");
  for (int k = 0; k < AVM_COMPONENT_COUNT; ++k) out[k] = NULL;
  AvmSynthModel* m = NULL;
  AvmStatus st = avm_synth_model_create(ctx, cs, &m);
  if (st == AVM_OK) st = avm_synth_model_surfaces(ctx, m, options, out);
  avm_synth_model_destroy(m);
  return st;
}

/* ================================================================== curves */

const char* avm_synth_curve_name(int index) {
  static const char* const names[AVM_SYNTH_CURVE_COUNT] = {
      "leaflet0_attachment", "leaflet0_free_edge", "leaflet1_attachment", "leaflet1_free_edge",
      "leaflet2_attachment", "leaflet2_free_edge", "wall_inflow",         "wall_outflow"};
  return index >= 0 && index < AVM_SYNTH_CURVE_COUNT ? names[index] : NULL;
}

/* An annotator's click on the boundary line v = const of a component: on the smooth-noised
 * surface, moved 0.1 mm (SD) along the line and by |0.1 mm (SD)| across it towards the inside
 * (inward = +1 towards larger v, -1 towards smaller v), so it never leaves the open surface.
 * At a line's end (a leaflet corner) forward = +1 / -1 keeps the move along the line towards
 * larger / smaller u as well; 0 moves either way. */
static void annotated_point(const AvmSynthCase* cs, const Component* c, double sigma, AvmRng* rng, double u, double v,
                            int inward, int forward, double lps[3]) {
  double p[3], n[3], tu[3], tv[3];
  noisy_point(c, 0.8 * sigma, u, v, p, n);
  comp_tangents(c, u, v, tu, tv);
  double lu = norm3(tu);
  for (int k = 0; k < 3; ++k) tu[k] = lu > 0 ? tu[k] / lu : 0.0;
  double along = tv[0] * tu[0] + tv[1] * tu[1] + tv[2] * tu[2];
  for (int k = 0; k < 3; ++k) tv[k] -= along * tu[k];
  double lv = norm3(tv);
  for (int k = 0; k < 3; ++k) tv[k] = lv > 0 ? tv[k] / lv : 0.0;
  double ju = 0.1 * avm_rng_normal(rng), jv = inward * fabs(0.1 * avm_rng_normal(rng));
  if (forward) ju = forward * fabs(ju);
  for (int k = 0; k < 3; ++k) p[k] += ju * tu[k] + jv * tv[k];
  avm_synth_valve_to_lps(cs, p, lps);
}

/* Curve t = v_fixed of a leaflet from s = 0 to 1, n points roughly even in arc length (the
 * ends exactly at the commissures), reversed when *reversed. */
static AvmPolyline* leaflet_curve(AvmContext* ctx, const AvmSynthCase* cs, const Component* c, double sigma, AvmRng* rng,
                                  double v_fixed, const char* name, int* reversed) {
  enum { M = 512 };
  double len[M + 1], prev[3], cur[3];
  len[0] = 0;
  comp_point(c, 0.0, v_fixed, prev);
  for (int i = 1; i <= M; ++i) {
    comp_point(c, (double)i / M, v_fixed, cur);
    double d[3] = {cur[0] - prev[0], cur[1] - prev[1], cur[2] - prev[2]};
    len[i] = len[i - 1] + norm3(d);
    memcpy(prev, cur, sizeof prev);
  }
  int n = avm_rng_int(rng, 12, 60);
  *reversed = avm_rng_uniform(rng) < 0.5;
  double* xyz = (double*)malloc(sizeof(double) * 3 * (size_t)n);
  if (!xyz) {
    avm_fail(ctx, AVM_ERR_NO_MEMORY, "synth: out of memory");
    return NULL;
  }
  int seg = 0;
  for (int i = 0; i < n; ++i) {
    double jitter = (i == 0 || i == n - 1) ? 0.0 : avm_rng_range(rng, -0.3, 0.3);
    double target = clampd((i + jitter) / (n - 1), 0, 1) * len[M];
    seg = 0;
    while (seg < M - 1 && len[seg + 1] < target) ++seg;
    double span = len[seg + 1] - len[seg];
    double s = (seg + (span > 0 ? clampd((target - len[seg]) / span, 0, 1) : 0)) / M;
    int slot = *reversed ? n - 1 - i : i;
    annotated_point(cs, c, sigma, rng, s, v_fixed, v_fixed > 0.5 ? -1 : 1, i == 0 ? 1 : (i == n - 1 ? -1 : 0), xyz + 3 * slot);
  }
  AvmPolyline* line = avm_polyline_create(ctx, name, (size_t)n, xyz, 0);
  free(xyz);
  return line;
}

/* A wall rim z = v_fixed as a closed loop from a random start angle, either way round. */
static AvmPolyline* rim_curve(AvmContext* ctx, const AvmSynthCase* cs, const Component* c, double sigma, AvmRng* rng,
                              double v_fixed, const char* name, int* reversed) {
  int n = avm_rng_int(rng, 12, 60);
  *reversed = avm_rng_uniform(rng) < 0.5;
  double start = avm_rng_range(rng, 0, 2 * AVM_SYNTH_PI), dir = *reversed ? -1.0 : 1.0;
  double* xyz = (double*)malloc(sizeof(double) * 3 * (size_t)n);
  if (!xyz) {
    avm_fail(ctx, AVM_ERR_NO_MEMORY, "synth: out of memory");
    return NULL;
  }
  for (int i = 0; i < n; ++i) {
    double phi = start + dir * 2 * AVM_SYNTH_PI * (i + avm_rng_range(rng, -0.3, 0.3)) / n;
    annotated_point(cs, c, sigma, rng, phi, v_fixed, v_fixed > c->v0 ? -1 : 1, 0, xyz + 3 * i);
  }
  AvmPolyline* line = avm_polyline_create(ctx, name, (size_t)n, xyz, 1);
  free(xyz);
  return line;
}

AvmStatus avm_synth_model_curves(AvmContext* ctx, const AvmSynthModel* m, const AvmSynthOptions* options,
                                 AvmPolyline* out[AVM_SYNTH_CURVE_COUNT], int reversed[AVM_SYNTH_CURVE_COUNT]) {
  if (!m || !options || !out) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "synth: NULL argument");
  for (int i = 0; i < AVM_SYNTH_CURVE_COUNT; ++i) out[i] = NULL;
  const AvmSynthCase* cs = &m->cs;
  AvmRng rng;
  avm_rng_init(&rng, cs->seed, (uint64_t)cs->case_index, AVM_STREAM_CURVES);
  int rev[AVM_SYNTH_CURVE_COUNT] = {0};
  double sigma = options->surface_noise_mm;
  AvmStatus st = AVM_OK;
  for (int i = 0; i < AVM_SYNTH_CURVE_COUNT; ++i) {
    const char* name = avm_synth_curve_name(i);
    if (i < 6) {
      const Component* c = m->comps[AVM_COMPONENT_LEAFLET0 + i / 2];
      out[i] = leaflet_curve(ctx, cs, c, sigma, &rng, (i % 2) ? 1.0 : 0.0, name, &rev[i]);
    } else {
      const Component* w = m->comps[AVM_COMPONENT_WALL];
      out[i] = rim_curve(ctx, cs, w, sigma, &rng, i == 6 ? w->v0 : w->v1, name, &rev[i]);
    }
    if (!out[i]) {
      st = avm_context_status(ctx) != AVM_OK ? avm_context_status(ctx) : AVM_ERR_INTERNAL;
      break;
    }
  }
  if (st != AVM_OK) {
    for (int i = 0; i < AVM_SYNTH_CURVE_COUNT; ++i) {
      avm_polyline_destroy(out[i]);
      out[i] = NULL;
    }
    return st;
  }
  if (reversed) memcpy(reversed, rev, sizeof rev);
  return AVM_OK;
}

AvmStatus avm_synth_case_curves(AvmContext* ctx, const AvmSynthOptions* options, const AvmSynthCase* cs,
                                AvmPolyline* out[AVM_SYNTH_CURVE_COUNT], int reversed[AVM_SYNTH_CURVE_COUNT]) {
  if (!options || !cs || !out) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "synth: NULL argument");
  for (int i = 0; i < AVM_SYNTH_CURVE_COUNT; ++i) out[i] = NULL;
  AvmSynthModel* m = NULL;
  AvmStatus st = avm_synth_model_create(ctx, cs, &m);
  if (st == AVM_OK) st = avm_synth_model_curves(ctx, m, options, out, reversed);
  avm_synth_model_destroy(m);
  return st;
}

/* ================================================================== landmarks */

/* Leaflet and (s, t) where landmark i lies: hinge k at leaflet k (1/2, 0), commissure k,k+1 at
 * the end (1, 0) of leaflet k's attachment line. */
static void landmark_site(int i, int* leaflet, double* s) {
  *leaflet = i % 3;
  *s = i < 3 ? 0.5 : 1.0;
}

void avm_synth_case_landmarks_clean(const AvmSynthCase* cs, double xyz[AVM_VALVE_LANDMARK_COUNT][3]) {
  for (int i = 0; i < AVM_VALVE_LANDMARK_COUNT; ++i) {
    double p[3];
    if (i < 3)
      avm_valve_hinge_point(&cs->shape, i, p);
    else
      avm_valve_commissure_point(&cs->shape, i - 3, p);
    avm_synth_valve_to_lps(cs, p, xyz[i]);
  }
}

AvmStatus avm_synth_model_landmarks(AvmContext* ctx, const AvmSynthModel* m, const AvmSynthOptions* options,
                                    AvmLandmarks** out) {
  if (!m || !options || !out) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "synth: NULL argument");
  *out = NULL;
  const AvmSynthCase* cs = &m->cs;
  AvmRng rng;
  avm_rng_init(&rng, cs->seed, (uint64_t)cs->case_index, AVM_STREAM_LANDMARKS);
  AvmLandmarks* lm = avm_landmarks_create(ctx);
  AvmStatus st = lm ? AVM_OK : (avm_context_status(ctx) != AVM_OK ? avm_context_status(ctx) : AVM_ERR_NO_MEMORY);
  for (int i = 0; st == AVM_OK && i < AVM_VALVE_LANDMARK_COUNT; ++i) {
    int leaflet;
    double s, lps[3];
    landmark_site(i, &leaflet, &s);
    annotated_point(cs, m->comps[AVM_COMPONENT_LEAFLET0 + leaflet], options->surface_noise_mm, &rng, s, 0.0, 1,
                    s >= 1.0 ? -1 : 0, lps);
    st = avm_landmarks_set(ctx, lm, avm_valve_landmark_label(i), lps);
  }
  if (st != AVM_OK) {
    avm_landmarks_destroy(lm);
    return st;
  }
  *out = lm;
  return AVM_OK;
}

AvmStatus avm_synth_case_landmarks(AvmContext* ctx, const AvmSynthOptions* options, const AvmSynthCase* cs,
                                   AvmLandmarks** out) {
  if (!options || !cs || !out) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "synth: NULL argument");
  *out = NULL;
  AvmSynthModel* m = NULL;
  AvmStatus st = avm_synth_model_create(ctx, cs, &m);
  if (st == AVM_OK) st = avm_synth_model_landmarks(ctx, m, options, out);
  avm_synth_model_destroy(m);
  return st;
}

/* ================================================================== clean leaflet grid (CT) */

AvmStatus avm_synth_leaflet_grid(AvmContext* ctx, const AvmValveShape* shape, int k, int ns, int nt, double** xyz,
                                 size_t* n_points, int32_t** triangles, size_t* n_triangles) {
  *xyz = NULL;
  *triangles = NULL;
  *n_points = *n_triangles = 0;
  if (ns < 2 || nt < 2) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "synth: leaflet grid %d x %d", ns, nt);
  size_t np = (size_t)ns * (size_t)nt, nq = (size_t)(ns - 1) * (size_t)(nt - 1);
  double* p = (double*)malloc(sizeof(double) * 3 * np);
  int32_t* t = (int32_t*)malloc(sizeof(int32_t) * 6 * nq);
  if (!p || !t) {
    free(p);
    free(t);
    return avm_fail(ctx, AVM_ERR_NO_MEMORY, "synth: out of memory");
  }
  for (int j = 0; j < nt; ++j)
    for (int i = 0; i < ns; ++i)
      avm_valve_leaflet_point(shape, k, (double)i / (ns - 1), (double)j / (nt - 1), p + 3 * ((size_t)j * ns + i));
  size_t count = 0;
  for (int j = 0; j + 1 < nt; ++j)
    for (int i = 0; i + 1 < ns; ++i) {
      int32_t a = j * ns + i, b = a + 1, c = a + ns + 1, d = a + ns;
      int32_t quad[2][3] = {{a, b, c}, {a, c, d}};
      for (int h = 0; h < 2; ++h) {
        double e1[3], e2[3], n[3];
        for (int q = 0; q < 3; ++q) {
          e1[q] = p[3 * quad[h][1] + q] - p[3 * quad[h][0] + q];
          e2[q] = p[3 * quad[h][2] + q] - p[3 * quad[h][0] + q];
        }
        cross3(e1, e2, n);
        if (norm3(n) < 1e-12) continue; /* collapsed at the commissure corners */
        memcpy(t + 3 * count, quad[h], sizeof quad[h]);
        ++count;
      }
    }
  *xyz = p;
  *n_points = np;
  *triangles = t;
  *n_triangles = count;
  return AVM_OK;
}
