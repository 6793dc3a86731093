/* Test and benchmark helper (header-only): fitting cases from two independent valve families
 * and the bars every fit must meet on them (test_fit_stress.c, bench_fit_stress.c).
 *
 * Family 1 is the parametric model (avm_valve_shape.h) with its proportions pushed beyond what
 * `avm synth` draws: the lowest hinge 0.5-10 mm above the inflow rim, uneven hinge heights,
 * commissures moved by up to +-10 degrees (so leaflets differ in width), U to V scallops
 * (crown exponent 1-3), open and closed. Family 2 is `avm synth --family 2` (a lofted root and
 * leaflets; inflow rim 0-10 mm below the lowest hinge; Delaunay or marching-cubes surfaces).
 * Both are made in memory through avm_synth.h, as `avm synth` would write them. */
#ifndef AVM_FIT_STRESS_CASES_H
#define AVM_FIT_STRESS_CASES_H

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "avm/avm_fit.h"
#include "avm/avm_quality.h"
#include "avm/avm_synth.h"
#include "avm/avm_template.h"
#include "avm_bvh.h"
#include "polyline_distance.h"

/* The seed of the stress cohorts (any fixed value; the cases are a pure function of it). */
#define FSC_SEED 20261222u

typedef struct FscInfo {
  int family, index, mesher;
  double hinge_to_rim_mm; /* lowest hinge above the inflow rim */
  double opening;
  double crown;           /* family 1: crown exponent; family 2: mean scallop sharpness */
} FscInfo;

static inline double fsc_uniform(uint64_t* s) {
  *s ^= *s << 13;
  *s ^= *s >> 7;
  *s ^= *s << 17;
  return (double)(*s >> 11) / 9007199254740992.0;
}

/* Perturb family 1's sampled shape as described above (own stream from the case index). */
static inline void fsc_perturb_family1(AvmValveShape* s, int index) {
  uint64_t r = 0x9E3779B97F4A7C15ull ^ (uint64_t)(index + 1) * 0xBF58476D1CE4E5B9ull;
  for (int k = 0; k < 8; ++k) fsc_uniform(&r);
  double lowest = 1e9;
  for (int k = 0; k < 3; ++k) {
    s->hinge_offset[k] = 1.5 * fsc_uniform(&r);
    if (s->hinge_offset[k] < lowest) lowest = s->hinge_offset[k];
    s->commissure_angle[k] += (fsc_uniform(&r) - 0.5) * 2.0 * (10.0 * 3.14159265358979323846 / 180.0);
  }
  const double hinge_to_rim = fsc_uniform(&r) < 0.25 ? 0.5 : 0.5 + 9.5 * fsc_uniform(&r);
  s->lvot_length = hinge_to_rim + lowest;
  s->crown_exponent = 1.0 + 2.0 * fsc_uniform(&r);
  s->opening = fsc_uniform(&r) < 0.5 ? 0.0 : 0.3 + 0.7 * fsc_uniform(&r);
}

/* Targets of stress case (family, index): surfaces of about `triangles` triangles with
 * surface noise noise_mm, the eight curves and the annotated landmarks; *truth (may be NULL)
 * receives the clean landmarks. NULL on failure (message in ctx). */
static inline AvmFitTargets* fsc_make(AvmContext* ctx, int family, int index, int triangles, double noise_mm,
                                      AvmLandmarks** truth, FscInfo* info) {
  AvmSynthOptions o;
  avm_synth_options_default(&o);
  o.seed = FSC_SEED;
  o.family = family;
  o.surface_noise_mm = noise_mm;
  o.target_triangles = triangles;
  o.write_ct = 0;
  AvmSynthCase c;
  avm_synth_sample_options_case(&o, index, &c);
  if (family == 1) fsc_perturb_family1(&c.shape, index);
  if (info) {
    memset(info, 0, sizeof *info);
    info->family = family, info->index = index, info->mesher = c.mesher;
    if (family == 1) {
      double lowest = 1e9;
      for (int k = 0; k < 3; ++k) lowest = c.shape.hinge_offset[k] < lowest ? c.shape.hinge_offset[k] : lowest;
      info->hinge_to_rim_mm = c.shape.lvot_length - lowest;
      info->opening = c.shape.opening, info->crown = c.shape.crown_exponent;
    } else {
      info->hinge_to_rim_mm = c.shape2.inflow_depth, info->opening = c.shape2.opening;
      info->crown = (c.shape2.scallop_sharpness[0] + c.shape2.scallop_sharpness[1] + c.shape2.scallop_sharpness[2]) / 3;
    }
  }
  AvmFitTargets* t = avm_fit_targets_create(ctx);
  if (!t) return NULL;
  AvmPolyline* curves[AVM_SYNTH_CURVE_COUNT] = {0};
  if (avm_synth_case_surfaces(ctx, &o, &c, t->surfaces) != AVM_OK ||
      avm_synth_case_curves(ctx, &o, &c, curves, NULL) != AVM_OK ||
      avm_synth_case_landmarks(ctx, &o, &c, &t->landmarks) != AVM_OK) {
    avm_fit_targets_destroy(t);
    return NULL;
  }
  for (int i = 0; i < AVM_SYNTH_CURVE_COUNT; ++i) {
    int at = avm_fit_curve_index(avm_synth_curve_name(i));
    if (at < 0) {
      avm_polyline_destroy(curves[i]);
      continue;
    }
    t->curves[at] = curves[i];
  }
  if (truth) {
    double xyz[AVM_VALVE_LANDMARK_COUNT][3];
    avm_synth_case_landmarks_clean(&c, xyz);
    *truth = avm_landmarks_create(ctx);
    for (int k = 0; *truth && k < AVM_VALVE_LANDMARK_COUNT; ++k)
      avm_landmarks_set(ctx, *truth, avm_valve_landmark_label(k), xyz[k]);
  }
  return t;
}

/* ---------------------------------------------------------------- the bars */

/* Every corner's signed sine about its node's direction must be at least this: the node
 * directions are the fitted mesh's area-weighted node normals (fsc_node_directions), the
 * direction a solid offset can grow every corner of the node along, so a positive margin means
 * no fold. */
#define FSC_FOLD_MARGIN 0.05
#define FSC_ANGLE_LO 30.0
#define FSC_ANGLE_HI 150.0
#define FSC_ANGLE_SHARE 0.99
#define FSC_ASPECT_MEDIAN 1.5

typedef struct FscBars {
  int status_ok;
  size_t inverted;         /* Verdict scaled Jacobian <= 0 */
  double sj_min;
  size_t folded;           /* quads with a corner sine about the node directions < FSC_FOLD_MARGIN */
  double fold_min;         /* smallest such corner sine */
  double angle_share;      /* share of quads with every corner angle in [30, 150] */
  double aspect_median[AVM_COMPONENT_COUNT];
  double aspect_worst;     /* the largest of the four medians */
  double curve_max;        /* boundary node to its polyline (the nearer of two at a commissure), mm */
  double surface_max;      /* interior node to its surface, mm */
  double landmark_max;     /* landmark node to the annotated landmark, mm */
  double hausdorff;        /* two-sided, nodes and target vertices, mm */
  /* The two-sided distance split by where it arises (with_hausdorff): */
  double boundary_surface; /* boundary node to its component's surface, mm: the annotated curve's own
                              distance from the surface there (polyline chords between clicks) */
  double target_inside;    /* target vertex to the fitted surface where its nearest fitted point is
                              inside the fitted patch, mm */
  double target_beyond;    /* target vertex to the fitted surface where its nearest fitted point is on
                              the patch's boundary: target beyond the curves or the leaflets' commissure
                              gaps, which the template does not cover, mm */
  double hausdorff_covered; /* the surface_max and target_inside, the larger: the fit against the
                               part of the target it covers, mm */
  int passes;              /* every bar met */
} FscBars;

/* Area-weighted node normals of m's quads at positions x: the unit sum of the diagonal cross
 * products of each node's quads. */
static inline void fsc_node_directions_at(const AvmQuadMesh* m, const double* x, double* dirs) {
  const size_t n = avm_quadmesh_point_count(m), nq = avm_quadmesh_quad_count(m);
  const int32_t* q = avm_quadmesh_quads(m);
  memset(dirs, 0, 3 * n * sizeof(double));
  for (size_t k = 0; k < nq; ++k) {
    const double *a = x + 3 * q[4 * k], *b = x + 3 * q[4 * k + 1], *c = x + 3 * q[4 * k + 2], *d = x + 3 * q[4 * k + 3];
    double d1[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]}, d2[3] = {d[0] - b[0], d[1] - b[1], d[2] - b[2]};
    double nn[3] = {d1[1] * d2[2] - d1[2] * d2[1], d1[2] * d2[0] - d1[0] * d2[2], d1[0] * d2[1] - d1[1] * d2[0]};
    for (int j = 0; j < 4; ++j)
      for (int e = 0; e < 3; ++e) dirs[3 * q[4 * k + j] + e] += nn[e];
  }
  for (size_t i = 0; i < n; ++i) {
    double* v = dirs + 3 * i;
    double l = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    if (l > 0) v[0] /= l, v[1] /= l, v[2] /= l;
  }
}

/* The same at m's own positions. */
static inline void fsc_node_directions(const AvmQuadMesh* m, double* dirs) {
  fsc_node_directions_at(m, avm_quadmesh_points(m), dirs);
}

/* Validity of every corner (4 per quad) of m's quads at positions x, as the fit's quality stage
 * keeps it: the corner's sine about its node's area-weighted normal and about the quad's own
 * diagonal normal both at least margin (FSC_FOLD_MARGIN, give or take rounding). valid: 4 bytes
 * per quad. Returns the count of invalid corners. */
static inline size_t fsc_corner_validity(const AvmQuadMesh* m, const double* x, double margin, unsigned char* valid) {
  const size_t n = avm_quadmesh_point_count(m), nq = avm_quadmesh_quad_count(m);
  const int32_t* q = avm_quadmesh_quads(m);
  double* dirs = (double*)malloc(3 * n * sizeof(double));
  size_t bad = 0;
  if (!dirs) return memset(valid, 0, 4 * nq), 4 * nq; /* no memory: nothing is known valid */
  fsc_node_directions_at(m, x, dirs);
  for (size_t k = 0; k < nq; ++k) {
    const double *a = x + 3 * q[4 * k], *b = x + 3 * q[4 * k + 1], *c = x + 3 * q[4 * k + 2], *d = x + 3 * q[4 * k + 3];
    double d1[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]}, d2[3] = {d[0] - b[0], d[1] - b[1], d[2] - b[2]};
    double own[3] = {d1[1] * d2[2] - d1[2] * d2[1], d1[2] * d2[0] - d1[0] * d2[2], d1[0] * d2[1] - d1[1] * d2[0]};
    double lo = sqrt(own[0] * own[0] + own[1] * own[1] + own[2] * own[2]);
    for (int j = 0; j < 4; ++j) {
      const double *p = x + 3 * q[4 * k + j], *u0 = x + 3 * q[4 * k + (j + 1) % 4], *w0 = x + 3 * q[4 * k + (j + 3) % 4];
      double u[3] = {u0[0] - p[0], u0[1] - p[1], u0[2] - p[2]}, w[3] = {w0[0] - p[0], w0[1] - p[1], w0[2] - p[2]};
      double cr[3] = {u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2], u[0] * w[1] - u[1] * w[0]};
      double l = sqrt((u[0] * u[0] + u[1] * u[1] + u[2] * u[2]) * (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]));
      const double* dn = dirs + 3 * q[4 * k + j];
      double sn = l > 0 ? (cr[0] * dn[0] + cr[1] * dn[1] + cr[2] * dn[2]) / l : -1;
      double so = l > 0 && lo > 0 ? (cr[0] * own[0] + cr[1] * own[1] + cr[2] * own[2]) / (l * lo) : -1;
      valid[4 * k + j] = sn >= margin && so >= margin;
      bad += !valid[4 * k + j];
    }
  }
  free(dirs);
  return bad;
}

static int fsc_edge_cmp(const void* a, const void* b) {
  const int64_t x = *(const int64_t*)a, y = *(const int64_t*)b;
  return x < y ? -1 : x > y;
}

/* The boundary edges of component c of m (edges of one quad only) as node pairs into edges (2 per
 * edge, malloc'ed); returns their count. */
static inline size_t fsc_boundary_edges(const AvmQuadMesh* m, int c, int32_t** edges) {
  const size_t nq = avm_quadmesh_quad_count(m), n = avm_quadmesh_point_count(m);
  const int32_t* q = avm_quadmesh_quads(m);
  const int32_t* comp = avm_quadmesh_components(m);
  int64_t* key = (int64_t*)malloc(4 * nq * sizeof(int64_t) + 8);
  size_t k = 0, out = 0;
  for (size_t e = 0; e < nq; ++e)
    if (comp[e] == c)
      for (int j = 0; j < 4; ++j) {
        const int64_t a = q[4 * e + j], b = q[4 * e + (j + 1) % 4];
        key[k++] = (a < b ? a : b) * (int64_t)n + (a < b ? b : a);
      }
  qsort(key, k, sizeof *key, fsc_edge_cmp);
  *edges = (int32_t*)malloc(2 * k * sizeof(int32_t) + 8);
  for (size_t i = 0; i < k;) {
    size_t j = i;
    while (j < k && key[j] == key[i]) ++j;
    if (j - i == 1) (*edges)[2 * out] = (int32_t)(key[i] / (int64_t)n), (*edges)[2 * out + 1] = (int32_t)(key[i] % (int64_t)n), ++out;
    i = j;
  }
  free(key);
  return out;
}

/* Distance from p to the nearest of count segments (node pairs of edges at positions x). */
static inline double fsc_edges_distance(const double* x, const int32_t* edges, size_t count, const double p[3]) {
  double best = INFINITY;
  for (size_t e = 0; e < count; ++e) {
    const double *a = x + 3 * edges[2 * e], *b = x + 3 * edges[2 * e + 1];
    double ab[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, ap[3] = {p[0] - a[0], p[1] - a[1], p[2] - a[2]};
    const double l2 = ab[0] * ab[0] + ab[1] * ab[1] + ab[2] * ab[2];
    double f = l2 > 0 ? (ap[0] * ab[0] + ap[1] * ab[1] + ap[2] * ab[2]) / l2 : 0;
    f = f < 0 ? 0 : f > 1 ? 1 : f;
    const double d[3] = {ap[0] - f * ab[0], ap[1] - f * ab[1], ap[2] - f * ab[2]};
    const double dd = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    if (dd < best) best = dd;
  }
  return best;
}

/* Measure fit m (NULL when the fit failed) of targets t against the bars. hausdorff only when
 * with_hausdorff (it costs a tree over the fitted quads per component). */
static inline FscBars fsc_measure(AvmContext* ctx, const AvmQuadMesh* m, const AvmFitTargets* t, int with_hausdorff) {
  FscBars b;
  memset(&b, 0, sizeof b);
  if (!m) return b;
  b.status_ok = 1;
  const size_t n = avm_quadmesh_point_count(m), nq = avm_quadmesh_quad_count(m);
  const double* x = avm_quadmesh_points(m);
  const int32_t* q = avm_quadmesh_quads(m);
  const int32_t* comp = avm_quadmesh_components(m);
  double* v = (double*)malloc(nq * sizeof(double));
  double* w = (double*)malloc(nq * sizeof(double));
  double* dirs = (double*)malloc(3 * n * sizeof(double));
  int* on_curve = (int*)calloc(n, sizeof(int));
  int32_t* node_comp = (int32_t*)calloc(n, sizeof(int32_t));
  avm_quad_quality(ctx, m, AVM_QUAD_SCALED_JACOBIAN, v);
  b.sj_min = 1;
  for (size_t k = 0; k < nq; ++k) {
    b.inverted += !(v[k] > 0);
    if (v[k] < b.sj_min) b.sj_min = v[k];
  }
  avm_quad_quality(ctx, m, AVM_QUAD_MIN_ANGLE, v);
  avm_quad_quality(ctx, m, AVM_QUAD_MAX_ANGLE, w);
  size_t good = 0;
  for (size_t k = 0; k < nq; ++k) good += v[k] >= FSC_ANGLE_LO && w[k] <= FSC_ANGLE_HI;
  b.angle_share = (double)good / (double)nq;
  avm_quad_quality(ctx, m, AVM_QUAD_ASPECT_RATIO, v);
  for (int c = 0; c < AVM_COMPONENT_COUNT; ++c) {
    size_t k = 0;
    for (size_t e = 0; e < nq; ++e)
      if (comp[e] == c) w[k++] = v[e];
    b.aspect_median[c] = avm_stats(w, k).median;
    if (b.aspect_median[c] > b.aspect_worst) b.aspect_worst = b.aspect_median[c];
  }
  fsc_node_directions(m, dirs);
  b.fold_min = 1;
  for (size_t k = 0; k < nq; ++k) {
    double worst = 1;
    for (int j = 0; j < 4; ++j) {
      const double *p = x + 3 * q[4 * k + j], *a = x + 3 * q[4 * k + (j + 1) % 4], *c = x + 3 * q[4 * k + (j + 3) % 4];
      const double* d = dirs + 3 * q[4 * k + j];
      double u[3] = {a[0] - p[0], a[1] - p[1], a[2] - p[2]}, e[3] = {c[0] - p[0], c[1] - p[1], c[2] - p[2]};
      double cr[3] = {u[1] * e[2] - u[2] * e[1], u[2] * e[0] - u[0] * e[2], u[0] * e[1] - u[1] * e[0]};
      double l = sqrt((u[0] * u[0] + u[1] * u[1] + u[2] * u[2]) * (e[0] * e[0] + e[1] * e[1] + e[2] * e[2]));
      double s = l > 0 ? (cr[0] * d[0] + cr[1] * d[1] + cr[2] * d[2]) / l : -1;
      if (s < worst) worst = s;
    }
    b.folded += worst < FSC_FOLD_MARGIN;
    if (worst < b.fold_min) b.fold_min = worst;
  }
  /* A node on two curves (a commissure node ends two attachment curves, which annotated curves
   * end apart) is measured to the nearer one: it cannot lie on both. */
  double* curve_d = (double*)malloc(n * sizeof(double));
  for (size_t i = 0; i < n; ++i) curve_d[i] = INFINITY;
  for (size_t k = 0; k < avm_quadmesh_node_set_count(m); ++k) {
    size_t count;
    const int32_t* ids;
    const char* curve = avm_template_target_curve(avm_quadmesh_node_set(m, k, &count, &ids));
    if (!curve) continue;
    const AvmPolyline* pl = t->curves[avm_fit_curve_index(curve)];
    for (size_t i = 0; i < count; ++i) {
      on_curve[ids[i]] = 1;
      double d = polyline_distance(pl, x + 3 * ids[i]);
      if (d < curve_d[ids[i]]) curve_d[ids[i]] = d;
    }
  }
  for (size_t i = 0; i < n; ++i)
    if (on_curve[i] && curve_d[i] > b.curve_max) b.curve_max = curve_d[i];
  free(curve_d);
  for (size_t e = 0; e < nq; ++e)
    for (int j = 0; j < 4; ++j) node_comp[q[4 * e + j]] = comp[e];
  for (int c = 0; c < AVM_COMPONENT_COUNT; ++c) {
    const AvmSurface* s = t->surfaces[c];
    AvmBvh* bvh = avm_bvh_build(ctx, s->points, s->n_points, s->triangles, s->n_triangles);
    for (size_t i = 0; i < n; ++i) {
      if (node_comp[i] != c) continue;
      double d = avm_bvh_closest(bvh, x + 3 * i, NULL, NULL);
      if (!on_curve[i] && d > b.surface_max) b.surface_max = d;
      if (on_curve[i] && d > b.boundary_surface) b.boundary_surface = d;
      if (d > b.hausdorff) b.hausdorff = d;
    }
    avm_bvh_destroy(bvh);
    if (!with_hausdorff) continue;
    size_t cq = 0;
    for (size_t e = 0; e < nq; ++e) cq += comp[e] == c;
    int32_t* tri = (int32_t*)malloc(6 * cq * sizeof(int32_t));
    size_t nt = 0;
    for (size_t e = 0; e < nq; ++e)
      if (comp[e] == c) {
        const int32_t* r = q + 4 * e;
        int32_t tt[6] = {r[0], r[1], r[2], r[0], r[2], r[3]};
        memcpy(tri + 3 * nt, tt, sizeof tt);
        nt += 2;
      }
    AvmBvh* fb = avm_bvh_build(ctx, x, n, tri, nt);
    int32_t* edges = NULL;
    const size_t n_edges = fsc_boundary_edges(m, c, &edges);
    for (size_t i = 0; i < s->n_points; ++i) {
      double d = avm_bvh_closest(fb, s->points + 3 * i, NULL, NULL);
      if (d > b.hausdorff) b.hausdorff = d;
      /* beyond the patch when the nearest fitted point is on its boundary (to rounding) */
      const int beyond = fsc_edges_distance(x, edges, n_edges, s->points + 3 * i) <= d + 1e-9;
      double* side = beyond ? &b.target_beyond : &b.target_inside;
      if (d > *side) *side = d;
    }
    free(edges);
    avm_bvh_destroy(fb);
    free(tri);
  }
  b.hausdorff_covered = b.surface_max > b.target_inside ? b.surface_max : b.target_inside;
  for (int k = 0; t->landmarks && k < AVM_VALVE_LANDMARK_COUNT; ++k) {
    double want[3];
    int32_t node = avm_quadmesh_find_landmark(m, avm_valve_landmark_label(k));
    if (node < 0 || !avm_landmarks_find(t->landmarks, avm_valve_landmark_label(k), want)) continue;
    const double* g = x + 3 * node;
    double d = sqrt((g[0] - want[0]) * (g[0] - want[0]) + (g[1] - want[1]) * (g[1] - want[1]) +
                    (g[2] - want[2]) * (g[2] - want[2]));
    if (d > b.landmark_max) b.landmark_max = d;
  }
  b.passes = b.inverted == 0 && b.folded == 0 && b.angle_share >= FSC_ANGLE_SHARE &&
             b.aspect_worst <= FSC_ASPECT_MEDIAN && b.curve_max < 1e-6 && b.surface_max < 0.01 && b.landmark_max < 0.5;
  free(v), free(w), free(dirs), free(on_curve), free(node_comp);
  return b;
}

#endif
