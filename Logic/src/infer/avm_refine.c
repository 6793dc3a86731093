/* Test-time refinement of a predicted mesh onto its CT (avm_refine.h): node normals, CT profiles along
 * them, the wall's edge and the leaflets' valley with their evidence, the image's own levels, the
 * template's regulariser terms; the solve is avm_refine_ceres.cxx. */
#define _POSIX_C_SOURCE 200809L /* clock_gettime */
#include "avm/avm_refine.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "avm_internal.h"
#include "avm_refine_internal.h"
#include "avm_vec3.h"

/* Profile sampling: step along the normal, the padding beyond the search range that the side windows
 * and the smoothing read, the parallel rays' offset and the smoothing's Gaussian sigma (mm). */
#define STEP_MM 0.25
#define PAD_MM 2.5
#define RAY_OFFSET_MM 0.8
#define RAYS 9
#define SMOOTH_SIGMA_MM 0.5
/* Windows (mm) beside a candidate: the wall edge's bright inside and dark outside, the leaflet
 * valley's bright sides. */
#define EDGE_WINDOW_MM 1.5
#define VALLEY_WINDOW_MM 2.0
/* Fractions of (blood - dark): a candidate's bright side must reach BRIGHT_FRACTION; an edge needs a
 * drop of EDGE_FLOOR (full evidence at EDGE_FULL), a valley a depth of VALLEY_FLOOR (full at
 * VALLEY_FULL). A leaflet is a thin sheet, blurred by the scanner: its valley is shallower than the
 * wall's edge, hence the lower fractions. */
#define BRIGHT_FRACTION 0.6
#define EDGE_FLOOR 0.2
#define EDGE_FULL 0.5
#define VALLEY_FLOOR 0.05
/* A valley must also be NOISE_FACTOR times deeper than the profiles' own noise (avm_refine.h). */
#define NOISE_FACTOR 2.0
#define VALLEY_FULL 0.3

enum { ROLE_NONE = 0, ROLE_WALL, ROLE_LEAFLET, ROLE_ATTACHMENT };

static double now_s(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

void avm_refine_params_default(AvmRefineParams* p) {
  if (!p) return;
  p->iterations = 3;
  p->wall_search_mm = 3.0;
  p->leaflet_search_mm = 2.5;
  p->smoothness = 6.0;
  p->prior = 0.02;
  p->attachment = 10.0;
  p->robust_mm = 1.0;
}

AvmStatus avm_refine_params_validate(AvmContext* ctx, const AvmRefineParams* p) {
  if (!p) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "refine: NULL parameters");
  if (p->iterations < 1 || p->iterations > 20)
    return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "refine: iterations %d is outside 1..20", (int)p->iterations);
  const struct { const char* name; double v, lo, hi; } r[] = {
      {"wall_search_mm", p->wall_search_mm, 0.5, 10}, {"leaflet_search_mm", p->leaflet_search_mm, 0.5, 10},
      {"smoothness", p->smoothness, 0, 1e4},          {"prior", p->prior, 0, 1e4},
      {"attachment", p->attachment, 0, 1e4},          {"robust_mm", p->robust_mm, 0.05, 10}};
  for (size_t k = 0; k < sizeof r / sizeof r[0]; ++k)
    if (!(r[k].v >= r[k].lo && r[k].v <= r[k].hi))
      return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "refine: %s %g is outside %g..%g", r[k].name, r[k].v, r[k].lo,
                      r[k].hi);
  if (p->smoothness == 0 && p->prior == 0)
    return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "refine: smoothness and prior are both 0: nodes without evidence "
                    "would be unconstrained");
  return AVM_OK;
}

/* Area-weighted node normals of the quads (each quad's diagonal cross product), unit or zero. */
static void node_normals(const AvmQuadMesh* m, const double* x, double* nrm) {
  memset(nrm, 0, 3 * m->n_points * sizeof(double));
  for (size_t q = 0; q < m->n_quads; ++q) {
    const int32_t* v = m->quads + 4 * q;
    double d0[3], d1[3], c[3];
    avm_sub3(x + 3 * v[2], x + 3 * v[0], d0);
    avm_sub3(x + 3 * v[3], x + 3 * v[1], d1);
    avm_cross3(d0, d1, c);
    for (int k = 0; k < 4; ++k) avm_add3(nrm + 3 * v[k], c, nrm + 3 * v[k]);
  }
  for (size_t i = 0; i < m->n_points; ++i) avm_normalize3(nrm + 3 * i);
}

/* The mesh's structure: node roles, grid edges (2 ids each) and the leaflet attachment ties. */
typedef struct Structure {
  unsigned char* role;
  int32_t* edges;
  size_t n_edges;
  AvmRefineTie* ties;
  size_t n_ties;
} Structure;

static void structure_free(Structure* s) {
  free(s->role);
  free(s->edges);
  free(s->ties);
}

/* Closest point of p on the polyline ids[0..n-1] of x: segment (a, b) and parameter s. */
static void closest_on_polyline(const double* x, const int32_t* ids, size_t n, const double p[3], AvmRefineTie* t) {
  double best = INFINITY;
  for (size_t k = 0; k + 1 < n; ++k) {
    const double *a = x + 3 * ids[k], *b = x + 3 * ids[k + 1];
    double ab[3], ap[3];
    avm_sub3(b, a, ab);
    avm_sub3(p, a, ap);
    double len2 = avm_dot3(ab, ab), s = len2 > 0 ? avm_dot3(ap, ab) / len2 : 0.0;
    s = s < 0 ? 0 : (s > 1 ? 1 : s);
    double q[3] = {a[0] + s * ab[0], a[1] + s * ab[1], a[2] + s * ab[2]};
    double d = avm_dist3(p, q);
    if (d < best) best = d, t->wall_a = ids[k], t->wall_b = ids[k + 1], t->s = s;
  }
}

static AvmStatus structure_build(AvmContext* ctx, const AvmQuadMesh* m, Structure* s) {
  memset(s, 0, sizeof *s);
  size_t n_edges = 0;
  for (int c = 0; c < AVM_COMPONENT_COUNT; ++c) {
    const AvmComponentGrid* g = avm_quadmesh_find_grid(m, c);
    if (!g || g->nu < 2 || g->nv < 2)
      return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "refine: the mesh has no %s grid (a mesh of the quad template "
                      "is needed)", avm_component_name(c));
    if (g->first_node < 0 || (size_t)g->first_node + (size_t)g->nu * (size_t)g->nv > m->n_points)
      return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "refine: the %s grid's nodes lie outside the mesh",
                      avm_component_name(c));
    n_edges += (size_t)(g->periodic_u ? g->nu : g->nu - 1) * g->nv + (size_t)g->nu * (g->nv - 1);
  }
  const int32_t* wall_sets[3];
  const int32_t* leaf_sets[3];
  size_t wall_n[3], leaf_n[3], n_ties = 0;
  for (int k = 0; k < 3; ++k) {
    char wn[32], ln[32];
    snprintf(wn, sizeof wn, "wall_attachment%d", k);
    snprintf(ln, sizeof ln, "leaflet%d_attachment", k);
    wall_sets[k] = avm_quadmesh_find_node_set(m, wn, &wall_n[k]);
    leaf_sets[k] = avm_quadmesh_find_node_set(m, ln, &leaf_n[k]);
    if (!wall_sets[k] || wall_n[k] < 2 || !leaf_sets[k] || leaf_n[k] < 1)
      return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "refine: the mesh lacks the node set %s or %s (a mesh of the quad "
                      "template is needed)", wn, ln);
    n_ties += leaf_n[k];
  }
  s->role = calloc(m->n_points, 1);
  s->edges = malloc(2 * n_edges * sizeof(int32_t));
  s->ties = malloc(n_ties * sizeof(AvmRefineTie));
  if (!s->role || !s->edges || !s->ties) return avm_fail(ctx, AVM_ERR_NO_MEMORY, "refine: out of memory");
  for (int c = 0; c < AVM_COMPONENT_COUNT; ++c) {
    const AvmComponentGrid* g = avm_quadmesh_find_grid(m, c);
    for (int32_t j = 0; j < g->nv; ++j)
      for (int32_t i = 0; i < g->nu; ++i) {
        int32_t id = g->first_node + j * g->nu + i;
        s->role[id] = c == AVM_COMPONENT_WALL ? ROLE_WALL : (j == 0 ? ROLE_ATTACHMENT : ROLE_LEAFLET);
        if (i + 1 < g->nu || g->periodic_u) {
          s->edges[2 * s->n_edges] = id;
          s->edges[2 * s->n_edges++ + 1] = g->first_node + j * g->nu + (i + 1) % g->nu;
        }
        if (j + 1 < g->nv) {
          s->edges[2 * s->n_edges] = id;
          s->edges[2 * s->n_edges++ + 1] = id + g->nu;
        }
      }
  }
  for (int k = 0; k < 3; ++k)
    for (size_t l = 0; l < leaf_n[k]; ++l) {
      int32_t id = leaf_sets[k][l];
      if (id < 0 || (size_t)id >= m->n_points) continue;
      AvmRefineTie* t = s->ties + s->n_ties++;
      t->leaflet_node = id;
      closest_on_polyline(m->points, wall_sets[k], wall_n[k], m->points + 3 * id, t);
      s->role[id] = ROLE_ATTACHMENT;
    }
  return AVM_OK;
}

/* The smoothed CT profile of ns samples (s_k = (k - (ns - 1) / 2) STEP_MM) along unit n through x, the
 * mean of RAYS parallel rays. Returns 0 when a sample falls outside the CT (no evidence). */
static int sample_profile(const AvmVolume* ct, const double x[3], const double n[3], int ns, const double* kernel,
                          int kr, double* raw, double* out) {
  double a[3] = {fabs(n[0]) < 0.6 ? 1.0 : 0.0, fabs(n[0]) < 0.6 ? 0.0 : 1.0, 0.0}, t1[3], t2[3];
  avm_cross3(n, a, t1);
  avm_normalize3(t1);
  avm_cross3(n, t1, t2);
  double c = 0.5 * (ns - 1);
  for (int k = 0; k < ns; ++k) raw[k] = 0.0;
  for (int r = 0; r < RAYS; ++r) { /* the node's ray and RAYS - 1 around it on a circle */
    double ang = 2.0 * AVM_PI * (r - 1) / (RAYS - 1), o1 = r ? RAY_OFFSET_MM * cos(ang) : 0.0;
    double o2 = r ? RAY_OFFSET_MM * sin(ang) : 0.0;
    for (int k = 0; k < ns; ++k) {
      double s = (k - c) * STEP_MM, p[3];
      for (int d = 0; d < 3; ++d) p[d] = x[d] + s * n[d] + o1 * t1[d] + o2 * t2[d];
      float v = avm_volume_sample_lps(ct, p, NAN);
      if (!isfinite(v)) return 0;
      raw[k] += v / RAYS;
    }
  }
  for (int k = 0; k < ns; ++k) {
    double acc = 0.0;
    for (int q = -kr; q <= kr; ++q) {
      int kk = k + q < 0 ? 0 : (k + q >= ns ? ns - 1 : k + q);
      acc += kernel[q + kr] * raw[kk];
    }
    out[k] = acc;
  }
  return 1;
}

static double window_max(const double* I, int lo, int hi) {
  double v = -INFINITY;
  for (int k = lo; k <= hi; ++k) v = I[k] > v ? I[k] : v;
  return v;
}
static double window_min(const double* I, int lo, int hi) {
  double v = INFINITY;
  for (int k = lo; k <= hi; ++k) v = I[k] < v ? I[k] : v;
  return v;
}

/* Sub-sample position of an extremum at k of f (parabola through k - 1, k, k + 1), in samples. */
static double parabola(double fm, double f0, double fp) {
  double den = fm - 2 * f0 + fp;
  double d = den != 0 ? 0.5 * (fm - fp) / den : 0.0;
  return d < -0.5 ? -0.5 : (d > 0.5 ? 0.5 : d);
}

/* The wall's lumen edge in profile I (ns samples, search half range R mm): the steepest outward
 * bright-to-dark drop whose inside is blood. Writes the offset (mm) and returns the evidence. */
static double wall_edge(const double* I, int ns, double R, double bright, double dark, double* t) {
  int c = (ns - 1) / 2, kr = (int)lround(R / STEP_MM), win = (int)lround(EDGE_WINDOW_MM / STEP_MM);
  double range = bright - dark, best = 0.0, best_e = 0.0;
  for (int k = c - kr; k <= c + kr; ++k) {
    double gm = I[k] - I[k - 2], g0 = I[k + 1] - I[k - 1], gp = I[k + 2] - I[k];
    if (!(g0 < 0 && g0 <= gm && g0 < gp)) continue;
    double in = window_max(I, k - win, k - 1), out = window_min(I, k + 1, k + win);
    if (in < dark + BRIGHT_FRACTION * range || in - out < EDGE_FLOOR * range) continue;
    double e = fmin(1.0, (in - out) / (EDGE_FULL * range));
    double s = (k - c) * STEP_MM, score = e * (1.0 - 0.5 * (s / R) * (s / R));
    if (score > best) best = score, best_e = e, *t = s + parabola(gm, g0, gp) * STEP_MM;
  }
  return best_e;
}

/* A leaflet's valley in profile I: the deepest local minimum with blood on both sides. */
static double leaflet_valley(const double* I, int ns, double R, double bright, double dark, double noise, double* t) {
  int c = (ns - 1) / 2, kr = (int)lround(R / STEP_MM), win = (int)lround(VALLEY_WINDOW_MM / STEP_MM);
  double range = bright - dark, best = 0.0, best_e = 0.0;
  for (int k = c - kr; k <= c + kr; ++k) {
    if (!(I[k] <= I[k - 1] && I[k] < I[k + 1])) continue;
    double side = fmin(window_max(I, k - win, k - 1), window_max(I, k + 1, k + win));
    if (side < dark + BRIGHT_FRACTION * range || side - I[k] < fmax(VALLEY_FLOOR * range, NOISE_FACTOR * noise))
      continue;
    double e = fmin(1.0, (side - I[k]) / (VALLEY_FULL * range));
    double s = (k - c) * STEP_MM, score = e * (1.0 - 0.5 * (s / R) * (s / R));
    if (score > best) best = score, best_e = e, *t = s + parabola(I[k - 1], I[k], I[k + 1]) * STEP_MM;
  }
  return best_e;
}

static int cmp_double(const void* a, const void* b) {
  double x = *(const double*)a, y = *(const double*)b;
  return (x > y) - (x < y);
}

/* The image's blood and dark levels: the 90th and 10th percentiles of the wall profiles' samples
 * within the search range (profiles: ns per node, valid[i] marks the sampled ones); and the profiles'
 * noise: the robust standard deviation (1.4826 x median absolute value / sqrt 2) of the differences of
 * samples 0.5 mm apart along every sampled profile, which flat blood dominates. */
static AvmStatus image_levels(AvmContext* ctx, const double* prof, const unsigned char* valid,
                              const unsigned char* role, size_t n, int ns, double R, double* bright, double* dark,
                              double* noise) {
  int c = (ns - 1) / 2, kr = (int)lround(R / STEP_MM);
  size_t count = 0;
  for (size_t i = 0; i < n; ++i) count += (role[i] == ROLE_WALL && valid[i]) ? (size_t)(2 * kr + 1) : 0;
  *bright = *dark = *noise = 0.0;
  size_t n_diff = 0;
  for (size_t i = 0; i < n; ++i) n_diff += valid[i] ? (size_t)(ns - 2) : 0;
  if (count == 0) return AVM_OK;
  double* v = malloc((count > n_diff ? count : n_diff) * sizeof(double));
  if (!v) return avm_fail(ctx, AVM_ERR_NO_MEMORY, "refine: out of memory");
  size_t m = 0;
  for (size_t i = 0; i < n; ++i)
    if (role[i] == ROLE_WALL && valid[i])
      for (int k = c - kr; k <= c + kr; ++k) v[m++] = prof[(size_t)ns * i + k];
  qsort(v, m, sizeof(double), cmp_double);
  *bright = v[(size_t)(0.9 * (double)(m - 1))];
  *dark = v[(size_t)(0.1 * (double)(m - 1))];
  m = 0;
  for (size_t i = 0; i < n; ++i)
    if (valid[i])
      for (int k = 0; k + 2 < ns; ++k) v[m++] = fabs(prof[(size_t)ns * i + k + 2] - prof[(size_t)ns * i + k]);
  qsort(v, m, sizeof(double), cmp_double);
  *noise = 1.4826 * v[m / 2] / sqrt(2.0);
  free(v);
  return AVM_OK;
}

AvmStatus avm_infer_refine(AvmContext* ctx, const AvmVolume* ct, const AvmRefineParams* params, AvmQuadMesh* mesh,
                           AvmRefineReport* report, AvmRefineProgress progress, void* user) {
  if (!ct || !mesh) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "refine: NULL argument");
  double t_start = now_s();
  AvmRefineParams p;
  if (params) p = *params;
  else avm_refine_params_default(&p);
  AvmStatus st = avm_refine_params_validate(ctx, &p);
  if (st != AVM_OK) return st;
  Structure s;
  st = structure_build(ctx, mesh, &s);
  if (st != AVM_OK) {
    structure_free(&s);
    return st;
  }
  const size_t n = mesh->n_points;
  const double R_max = fmax(p.wall_search_mm, p.leaflet_search_mm);
  const int ns = 2 * (int)lround((R_max + PAD_MM) / STEP_MM) + 1;
  const int kr = (int)lround(3 * SMOOTH_SIGMA_MM / STEP_MM);
  double kernel[64], ksum = 0.0;
  for (int q = -kr; q <= kr; ++q) ksum += kernel[q + kr] = exp(-0.5 * pow(q * STEP_MM / SMOOTH_SIGMA_MM, 2));
  for (int q = -kr; q <= kr; ++q) kernel[q + kr] /= ksum;

  double* input = malloc(3 * n * sizeof(double));
  double* x = malloc(3 * n * sizeof(double));
  double* next = malloc(3 * n * sizeof(double));
  double* nrm = malloc(3 * n * sizeof(double));
  double* target = calloc(n, sizeof(double));
  double* weight = calloc(n, sizeof(double));
  double* prof = malloc((size_t)ns * n * sizeof(double));
  double* raw = malloc((size_t)ns * sizeof(double));
  unsigned char* valid = calloc(n, 1);
  if (!input || !x || !next || !nrm || !target || !weight || !prof || !raw || !valid)
    st = avm_fail(ctx, AVM_ERR_NO_MEMORY, "refine: out of memory");
  AvmRefineReport rep;
  memset(&rep, 0, sizeof rep);
  if (st == AVM_OK) {
    memcpy(input, mesh->points, 3 * n * sizeof(double));
    memcpy(x, input, 3 * n * sizeof(double));
  }
  for (int32_t it = 1; st == AVM_OK && it <= p.iterations; ++it) {
    node_normals(mesh, x, nrm);
    for (size_t i = 0; i < n; ++i) {
      valid[i] = (s.role[i] == ROLE_WALL || s.role[i] == ROLE_LEAFLET) && avm_norm3(nrm + 3 * i) > 0.5 &&
                 sample_profile(ct, x + 3 * i, nrm + 3 * i, ns, kernel, kr, raw, prof + (size_t)ns * i);
    }
    if (it == 1)
      st = image_levels(ctx, prof, valid, s.role, n, ns, p.wall_search_mm, &rep.blood_hu, &rep.dark_hu, &rep.noise_hu);
    if (st != AVM_OK) break;
    int contrast = rep.blood_hu - rep.dark_hu > 1e-6 * (1.0 + fabs(rep.blood_hu));
    size_t ev_wall = 0, ev_leaf = 0;
    rep.wall_nodes = rep.leaflet_nodes = 0;
    for (size_t i = 0; i < n; ++i) {
      weight[i] = target[i] = 0.0;
      rep.wall_nodes += s.role[i] == ROLE_WALL;
      rep.leaflet_nodes += s.role[i] == ROLE_LEAFLET;
      if (!valid[i] || !contrast) continue;
      const double* I = prof + (size_t)ns * i;
      if (s.role[i] == ROLE_WALL) weight[i] = wall_edge(I, ns, p.wall_search_mm, rep.blood_hu, rep.dark_hu, &target[i]);
      else
        weight[i] = leaflet_valley(I, ns, p.leaflet_search_mm, rep.blood_hu, rep.dark_hu, rep.noise_hu, &target[i]);
      if (weight[i] > 0) ++*(s.role[i] == ROLE_WALL ? &ev_wall : &ev_leaf);
    }
    AvmRefineProblem q = {n, x, input, nrm, target, weight, s.n_edges, s.edges, s.n_ties, s.ties,
                          p.smoothness, p.prior, p.attachment, p.robust_mm};
    st = avm_refine_solve(ctx, &q, next);
    if (st != AVM_OK) break;
    double moved = 0.0;
    for (size_t i = 0; i < n; ++i) moved += avm_dist3(next + 3 * i, x + 3 * i);
    memcpy(x, next, 3 * n * sizeof(double));
    rep.iterations = it;
    rep.wall_evidence = ev_wall;
    rep.leaflet_evidence = ev_leaf;
    if (progress) progress(user, it, p.iterations, moved / (double)n, ev_wall + ev_leaf);
  }
  if (st == AVM_OK) {
    for (size_t i = 0; i < n; ++i) {
      double d = avm_dist3(x + 3 * i, input + 3 * i);
      rep.mean_move_mm += d / (double)n;
      rep.max_move_mm = fmax(rep.max_move_mm, d);
    }
    st = avm_quadmesh_set_points(ctx, mesh, x);
  }
  rep.seconds = now_s() - t_start;
  if (st == AVM_OK && report) *report = rep;
  free(input);
  free(x);
  free(next);
  free(nrm);
  free(target);
  free(weight);
  free(prof);
  free(raw);
  free(valid);
  structure_free(&s);
  return st;
}
