/* Test and benchmark helper (header-only): fitting targets with a known truth, made from
 * the parametric valve (avm_valve_shape.h) the way a segmentation export looks: irregular
 * (jittered, random-diagonal) triangles, optional Gaussian noise and a hole, curves from
 * the analytic boundary curves with a chosen point count and direction, landmarks, all
 * moved by a rigid transform into "patient" coordinates. */
#ifndef AVM_FIT_TEST_TARGETS_H
#define AVM_FIT_TEST_TARGETS_H

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "avm/avm_fit.h"
#include "avm/avm_valve_shape.h"

#define FTT_PI 3.14159265358979323846

typedef struct FitTargetSpec {
  AvmValveShape shape;
  uint64_t seed;
  size_t triangles;      /* about this many target triangles in total */
  double noise_mm;       /* Gaussian sigma of vertex noise */
  double hole_radius_mm; /* > 0: a hole of this radius in the wall and in leaflet 0 */
  int curve_points;      /* points per curve (0: random 20..300) */
  int reverse_mask;      /* bit i reverses curve i (AVM_FIT_CURVE_*); -1 random */
  int with_landmarks;
  double rotation[3];    /* rigid transform: rotation vector (rad) and translation (mm) */
  double translation[3];
} FitTargetSpec;

static inline double ftt_uniform(uint64_t* s) {
  *s ^= *s << 13;
  *s ^= *s >> 7;
  *s ^= *s << 17;
  return (double)(*s >> 11) / 9007199254740992.0;
}

static inline double ftt_gauss(uint64_t* s) {
  double u = ftt_uniform(s) + 1e-12, v = ftt_uniform(s);
  return sqrt(-2 * log(u)) * cos(2 * FTT_PI * v);
}

static inline void ftt_default_shape(AvmValveShape* s) {
  avm_valve_shape_default(s);
  s->annulus_radius = 11.4;
  s->stj_radius = 13.1;
  s->sinus_bulge = 3.2;
  s->commissure_height = 16.5;
  s->hinge_offset[0] = 0.6;
  s->hinge_offset[1] = -0.5;
  s->hinge_offset[2] = 0.2;
  s->commissure_angle[0] += 0.08;
  s->commissure_angle[1] -= 0.05;
  s->crown_exponent = 1.4;
  s->belly_sag = 2.4;
  s->coaptation_depth = 3.6;
}

static inline void ftt_spec_default(FitTargetSpec* spec) {
  memset(spec, 0, sizeof *spec);
  ftt_default_shape(&spec->shape);
  spec->seed = 12345;
  spec->triangles = 40000;
  spec->curve_points = 0;
  spec->reverse_mask = -1;
  spec->with_landmarks = 1;
  spec->rotation[0] = 0.3, spec->rotation[1] = -0.2, spec->rotation[2] = 0.5;
  spec->translation[0] = 10, spec->translation[1] = -120, spec->translation[2] = 40;
}

static inline void ftt_rotate(const FitTargetSpec* sp, const double in[3], double out[3]) {
  const double* r = sp->rotation;
  double th = sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]);
  double k[3] = {0, 0, 1};
  if (th > 0) k[0] = r[0] / th, k[1] = r[1] / th, k[2] = r[2] / th;
  double c = cos(th), s = sin(th), d = k[0] * in[0] + k[1] * in[1] + k[2] * in[2];
  double cx[3] = {k[1] * in[2] - k[2] * in[1], k[2] * in[0] - k[0] * in[2], k[0] * in[1] - k[1] * in[0]};
  for (int i = 0; i < 3; ++i) out[i] = in[i] * c + cx[i] * s + k[i] * d * (1 - c) + sp->translation[i];
}

/* Case i of the fitting benchmark (bench_fit.c) and of test_fit.c: a random valve shape and
 * pose from seed 977 + 31 i, `triangles` irregular target triangles, Gaussian vertex noise. */
static inline FitTargetSpec ftt_bench_case(int i, size_t triangles, double noise) {
  FitTargetSpec sp;
  ftt_spec_default(&sp);
  uint64_t r = 977 + 31 * (uint64_t)i;
  sp.seed = r;
  sp.triangles = triangles;
  sp.noise_mm = noise;
  sp.shape.annulus_radius = 10.5 + 2.5 * ftt_uniform(&r);
  sp.shape.stj_radius = sp.shape.annulus_radius + 0.5 + 1.5 * ftt_uniform(&r);
  sp.shape.sinus_bulge = 2.5 + 1.5 * ftt_uniform(&r);
  sp.shape.commissure_height = 14 + 4 * ftt_uniform(&r);
  for (int k = 0; k < 3; ++k) sp.shape.hinge_offset[k] = (ftt_uniform(&r) - 0.5) * 1.5;
  sp.shape.belly_sag = 2 + 1.5 * ftt_uniform(&r);
  for (int k = 0; k < 3; ++k) sp.rotation[k] = (ftt_uniform(&r) - 0.5) * 1.2;
  return sp;
}

/* Grid surface of nu x nv samples of f(u, v) in [0,1]^2 (u periodic when periodic), jittered. */
typedef void (*FttSurfaceFn)(const AvmValveShape* shape, int k, double u, double v, double xyz[3]);

static inline void ftt_wall_fn(const AvmValveShape* sh, int k, double u, double v, double xyz[3]) {
  (void)k;
  double z0 = -sh->lvot_length, z1 = sh->commissure_height + sh->aorta_length;
  avm_valve_wall_point(sh, 2 * FTT_PI * u, z0 + (z1 - z0) * v, xyz);
}

static inline void ftt_leaflet_fn(const AvmValveShape* sh, int k, double u, double v, double xyz[3]) {
  avm_valve_leaflet_point(sh, k, u, v, xyz);
}

static inline AvmSurface* ftt_surface(AvmContext* ctx, const FitTargetSpec* sp, uint64_t* rng, FttSurfaceFn fn, int k,
                                      int nu, int nv, int periodic, const double* hole_centre) {
  int cols = periodic ? nu : nu;
  size_t np = (size_t)cols * nv;
  double* xyz = (double*)malloc(3 * np * sizeof(double));
  int32_t* tri = (int32_t*)malloc(6 * (size_t)nu * nv * sizeof(int32_t));
  for (int j = 0; j < nv; ++j)
    for (int i = 0; i < cols; ++i) {
      double u = periodic ? (double)i / nu : (double)i / (nu - 1), v = (double)j / (nv - 1);
      int edge_u = !periodic && (i == 0 || i == nu - 1), edge_v = (j == 0 || j == nv - 1);
      if (!edge_u) u += (ftt_uniform(rng) - 0.5) * 0.6 / nu;
      if (!edge_v) v += (ftt_uniform(rng) - 0.5) * 0.6 / (nv - 1);
      double p[3];
      fn(&sp->shape, k, u, v, p);
      if (sp->noise_mm > 0)
        for (int d = 0; d < 3; ++d) p[d] += sp->noise_mm * ftt_gauss(rng);
      ftt_rotate(sp, p, xyz + 3 * ((size_t)j * cols + i));
    }
  size_t nt = 0;
  for (int j = 0; j + 1 < nv; ++j)
    for (int i = 0; i < (periodic ? nu : nu - 1); ++i) {
      int i1 = periodic ? (i + 1) % nu : i + 1;
      int32_t a = j * cols + i, b = j * cols + i1, c = (j + 1) * cols + i1, d = (j + 1) * cols + i;
      if (hole_centre) {
        const double* q = xyz + 3 * a;
        double dx = q[0] - hole_centre[0], dy = q[1] - hole_centre[1], dz = q[2] - hole_centre[2];
        if (dx * dx + dy * dy + dz * dz < sp->hole_radius_mm * sp->hole_radius_mm) continue;
      }
      if (ftt_uniform(rng) < 0.5) {
        int32_t t[6] = {a, b, c, a, c, d};
        memcpy(tri + 3 * nt, t, sizeof t);
      } else {
        int32_t t[6] = {a, b, d, b, c, d};
        memcpy(tri + 3 * nt, t, sizeof t);
      }
      nt += 2;
    }
  AvmSurface* s = avm_surface_create(ctx, np, xyz, nt, tri);
  free(xyz);
  free(tri);
  return s;
}

static inline AvmPolyline* ftt_curve(AvmContext* ctx, const FitTargetSpec* sp, uint64_t* rng, int index) {
  int n = sp->curve_points > 0 ? sp->curve_points : 20 + (int)(ftt_uniform(rng) * 280);
  int reverse = sp->reverse_mask < 0 ? ftt_uniform(rng) < 0.5 : (sp->reverse_mask >> index) & 1;
  int closed = index <= AVM_FIT_CURVE_WALL_OUTFLOW;
  double* xyz = (double*)malloc(3 * (size_t)n * sizeof(double));
  const AvmValveShape* sh = &sp->shape;
  double phase = closed ? ftt_uniform(rng) : 0; /* loops start anywhere */
  for (int i = 0; i < n; ++i) {
    double u = closed ? (double)i / n + phase : (double)i / (n - 1), p[3];
    if (index == AVM_FIT_CURVE_WALL_INFLOW)
      avm_valve_wall_point(sh, 2 * FTT_PI * u, -sh->lvot_length, p);
    else if (index == AVM_FIT_CURVE_WALL_OUTFLOW)
      avm_valve_wall_point(sh, 2 * FTT_PI * u, sh->commissure_height + sh->aorta_length, p);
    else if (index < AVM_FIT_CURVE_FREE_EDGE0)
      avm_valve_leaflet_point(sh, index - AVM_FIT_CURVE_ATTACHMENT0, u, 0.0, p);
    else
      avm_valve_leaflet_point(sh, index - AVM_FIT_CURVE_FREE_EDGE0, u, 1.0, p);
    ftt_rotate(sp, p, xyz + 3 * (size_t)(reverse ? n - 1 - i : i));
  }
  AvmPolyline* c = avm_polyline_create(ctx, avm_fit_curve_name(index), (size_t)n, xyz, closed);
  free(xyz);
  return c;
}

/* Make targets per spec; NULL on failure. */
static inline AvmFitTargets* ftt_make(AvmContext* ctx, const FitTargetSpec* sp) {
  uint64_t rng = sp->seed * 2654435761u + 88172645463325252ull;
  AvmFitTargets* t = avm_fit_targets_create(ctx);
  if (!t) return NULL;
  /* Wall gets about 3/5 of the triangles; wall cells ~ twice as wide as tall in count. */
  double wall_tris = 0.6 * (double)sp->triangles, leaf_tris = 0.4 * (double)sp->triangles / 3;
  int wnu = (int)sqrt(wall_tris / 2 * 3.0), wnv = (int)(wall_tris / 2 / wnu) + 1;
  int lnu = (int)sqrt(leaf_tris / 2 * 1.6), lnv = (int)(leaf_tris / 2 / lnu) + 1;
  if (wnu < 12) wnu = 12;
  if (wnv < 4) wnv = 4;
  if (lnu < 6) lnu = 6;
  if (lnv < 4) lnv = 4;
  double hc_wall[3], hc_leaf[3], p[3];
  avm_valve_wall_point(&sp->shape, 0.3, 2.0, p);
  ftt_rotate(sp, p, hc_wall);
  avm_valve_leaflet_point(&sp->shape, 0, 0.5, 0.5, p);
  ftt_rotate(sp, p, hc_leaf);
  int holes = sp->hole_radius_mm > 0;
  t->surfaces[0] = ftt_surface(ctx, sp, &rng, ftt_wall_fn, 0, wnu, wnv, 1, holes ? hc_wall : NULL);
  for (int k = 0; k < 3; ++k)
    t->surfaces[1 + k] = ftt_surface(ctx, sp, &rng, ftt_leaflet_fn, k, lnu, lnv, 0, holes && k == 0 ? hc_leaf : NULL);
  for (int i = 0; i < AVM_FIT_CURVE_COUNT; ++i) t->curves[i] = ftt_curve(ctx, sp, &rng, i);
  if (sp->with_landmarks) {
    t->landmarks = avm_landmarks_create(ctx);
    for (int k = 0; k < 3; ++k) {
      double q[3];
      avm_valve_hinge_point(&sp->shape, k, p);
      ftt_rotate(sp, p, q);
      avm_landmarks_set(ctx, t->landmarks, avm_valve_landmark_label(k), q);
      avm_valve_commissure_point(&sp->shape, k, p);
      ftt_rotate(sp, p, q);
      avm_landmarks_set(ctx, t->landmarks, avm_valve_landmark_label(3 + k), q);
    }
  }
  for (int c = 0; c < 4; ++c)
    if (!t->surfaces[c]) return avm_fit_targets_destroy(t), NULL;
  for (int i = 0; i < AVM_FIT_CURVE_COUNT; ++i)
    if (!t->curves[i]) return avm_fit_targets_destroy(t), NULL;
  return t;
}

#endif
