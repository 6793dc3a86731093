/* Synthetic cohort: the annotated curves and landmarks of a case. */
#include "avm_synth_component.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "avm_internal.h"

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
  synth_noisy_point(c, 0.8 * sigma, u, v, p, n);
  synth_comp_tangents(c, u, v, tu, tv);
  double lu = avm_norm3(tu);
  for (int k = 0; k < 3; ++k) tu[k] = lu > 0 ? tu[k] / lu : 0.0;
  double along = tv[0] * tu[0] + tv[1] * tu[1] + tv[2] * tu[2];
  for (int k = 0; k < 3; ++k) tv[k] -= along * tu[k];
  double lv = avm_norm3(tv);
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
  synth_comp_point(c, 0.0, v_fixed, prev);
  for (int i = 1; i <= M; ++i) {
    synth_comp_point(c, (double)i / M, v_fixed, cur);
    double d[3] = {cur[0] - prev[0], cur[1] - prev[1], cur[2] - prev[2]};
    len[i] = len[i - 1] + avm_norm3(d);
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
    double target = synth_clampd((i + jitter) / (n - 1), 0, 1) * len[M];
    seg = 0;
    while (seg < M - 1 && len[seg + 1] < target) ++seg;
    double span = len[seg + 1] - len[seg];
    double s = (seg + (span > 0 ? synth_clampd((target - len[seg]) / span, 0, 1) : 0)) / M;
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
  AvmSynthGeometry g;
  avm_synth_geometry_init(cs, &g);
  for (int i = 0; i < AVM_VALVE_LANDMARK_COUNT; ++i) {
    double p[3];
    if (i < 3)
      avm_synth_geom_hinge_point(&g, i, p);
    else
      avm_synth_geom_commissure_point(&g, i - 3, p);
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
