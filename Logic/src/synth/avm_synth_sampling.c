/* Synthetic cohort: a component's blue-noise points (boundary lines, Poisson-disc interior). */
#include "avm_synth_component.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "avm_internal.h"

/* ================================================================== point sampling */

int synth_samples_push(SampleList* l, double u, double v, const double xy[2]) {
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
  return sqrt(2.0 / (sqrt(3.0) * rho_scale * synth_comp_density(c, u, v)));
}

/* Points along the boundary line v = v_fixed, spaced by the local target edge length with
 * +-20% jitter. Open lines exclude their ends (the leaflet corners); closed ones wrap. */
int synth_boundary_line(const Component* c, AvmRng* rng, double rho_scale, double v_fixed, int closed, SampleList* out) {
  enum { M = 1024 };
  double q[M + 1], prev[3], cur[3];
  q[0] = 0;
  synth_comp_point(c, c->u0, v_fixed, prev);
  for (int i = 1; i <= M; ++i) {
    double u = c->u0 + (c->u1 - c->u0) * i / M, um = c->u0 + (c->u1 - c->u0) * (i - 0.5) / M;
    synth_comp_point(c, u, v_fixed, cur);
    double d[3] = {cur[0] - prev[0], cur[1] - prev[1], cur[2] - prev[2]};
    q[i] = q[i - 1] + avm_norm3(d) / target_edge(c, rho_scale, um, v_fixed);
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
    double f = span > 0 ? synth_clampd((target - q[seg]) / span, 0, 1) : 0;
    double u = c->u0 + (c->u1 - c->u0) * (seg + f) / M, xy[2];
    synth_comp_flat(c, u, v_fixed, xy);
    if (!synth_samples_push(out, u, v_fixed, xy)) return 0;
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
int synth_interior_points(const Component* c, AvmRng* rng, double rho_scale, size_t wanted, SampleList* pts) {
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
    double dens = synth_comp_density(c, u, v);
    if (accept * bound >= dens * synth_comp_jacobian(c, u, v)) continue;
    double xy[2];
    synth_comp_flat(c, u, v, xy);
    double h = sqrt(2.0 / (sqrt(3.0) * rho_scale * dens));
    double lo = c->leaflet < 0 ? xy[1] - c->v0 : xy[1];
    double hi = c->leaflet < 0 ? c->v1 - xy[1] : synth_table_at(c->ws, u) - xy[1];
    if (lo < 0.5 * h || hi < 0.5 * h) continue;
    if (grid_conflict(&g, pts, xy[0], xy[1], DISC_FRACTION * h)) continue;
    ok = synth_samples_push(pts, u, v, xy) && grid_insert(&g, pts, pts->n - 1);
    ++accepted;
  }
  grid_free(&g);
  return ok;
}
