/* Synthetic cohort: random streams, case parameters, derived measures, splits, and the
 * writing of case folders and cohort files. Surfaces and curves: avm_synth_surface.c;
 * CT phantom: avm_synth_ct.c. */
#define _POSIX_C_SOURCE 200809L
#include "avm_synth_internal.h"

#include <cjson/cJSON.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "avm/avm_io.h"
#include "avm/avm_markups.h"
#include "avm_internal.h"

/* ================================================================== random streams */

/* splitmix64 step: turns any 64-bit seed into well-mixed state words. */
static uint64_t splitmix64(uint64_t* x) {
  uint64_t z = (*x += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

static uint64_t rotl64(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }

void avm_rng_init(AvmRng* rng, uint64_t seed, uint64_t case_index, uint64_t stream) {
  /* Hash the three keys separately so nearby seeds/cases/streams give unrelated states. */
  uint64_t a = seed, b = case_index ^ 0x5851F42D4C957F2Dull, c = stream ^ 0x14057B7EF767814Full;
  uint64_t x = splitmix64(&a) ^ rotl64(splitmix64(&b), 21) ^ rotl64(splitmix64(&c), 42);
  for (int i = 0; i < 4; ++i) rng->s[i] = splitmix64(&x);
  rng->has_spare = 0;
  rng->spare = 0.0;
}

uint64_t avm_rng_next(AvmRng* rng) { /* xoshiro256** (Blackman & Vigna 2018) */
  uint64_t* s = rng->s;
  const uint64_t result = rotl64(s[1] * 5, 7) * 9;
  const uint64_t t = s[1] << 17;
  s[2] ^= s[0];
  s[3] ^= s[1];
  s[1] ^= s[2];
  s[0] ^= s[3];
  s[2] ^= t;
  s[3] = rotl64(s[3], 45);
  return result;
}

double avm_rng_uniform(AvmRng* rng) { return (double)(avm_rng_next(rng) >> 11) * 0x1.0p-53; }

double avm_rng_range(AvmRng* rng, double lo, double hi) { return lo + (hi - lo) * avm_rng_uniform(rng); }

int avm_rng_int(AvmRng* rng, int lo, int hi) {
  uint64_t span = (uint64_t)((int64_t)hi - (int64_t)lo + 1);
  return lo + (int)(avm_rng_next(rng) % span); /* bias < span / 2^64, irrelevant here */
}

double avm_rng_normal(AvmRng* rng) {
  if (rng->has_spare) {
    rng->has_spare = 0;
    return rng->spare;
  }
  double u, v, q;
  do {
    u = 2.0 * avm_rng_uniform(rng) - 1.0;
    v = 2.0 * avm_rng_uniform(rng) - 1.0;
    q = u * u + v * v;
  } while (q >= 1.0 || q == 0.0);
  double f = sqrt(-2.0 * log(q) / q);
  rng->spare = v * f;
  rng->has_spare = 1;
  return u * f;
}

/* ================================================================== options */

void avm_synth_options_default(AvmSynthOptions* o) {
  if (!o) return;
  memset(o, 0, sizeof *o);
  o->seed = 1;
  o->count = 172;
  o->surface_noise_mm = 0.2;
  o->target_triangles = 100000;
  o->write_ct = 1;
}

AvmStatus avm_synth_options_validate(AvmContext* ctx, const AvmSynthOptions* o) {
  if (!o) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "synth: NULL options");
  if (o->count < 1 || o->count > 100000)
    return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "synth: count %d out of range 1..100000", o->count);
  if (!isfinite(o->surface_noise_mm) || o->surface_noise_mm < 0 || o->surface_noise_mm > 2)
    return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "synth: surface noise %g mm out of range 0..2", o->surface_noise_mm);
  if (o->target_triangles < 2000 || o->target_triangles > 4000000)
    return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "synth: target triangles %d out of range 2000..4000000",
                    o->target_triangles);
  return AVM_OK;
}

/* ================================================================== case parameters */

/* Normal deviate truncated to [lo, hi] by resampling (no pile-up at the bounds). */
static double truncated_normal(AvmRng* rng, double mean, double sd, double lo, double hi) {
  for (int tries = 0; tries < 1000; ++tries) {
    double v = mean + sd * avm_rng_normal(rng);
    if (v >= lo && v <= hi) return v;
  }
  return avm_rng_range(rng, lo, hi);
}

/* Diameters by sex (Davis et al. JCMR 2014: mean, 1 SD = half the published 2 SD), truncated
 * at mean +- 2 SD; the sinus is redrawn until it exceeds max(annulus, STJ) + 3 mm. */
static void sample_diameters(AvmRng* rng, AvmSynthCase* c) {
  double mean_a = c->male ? 24.4 : 21.0, sd_a = c->male ? 2.7 : 1.8;
  double mean_s = c->male ? 32.4 : 27.6, sd_s = c->male ? 3.85 : 2.9;
  double mean_j = c->male ? 25.0 : 21.8, sd_j = c->male ? 3.7 : 2.7;
  c->annulus_diameter_mm = truncated_normal(rng, mean_a, sd_a, mean_a - 2 * sd_a, mean_a + 2 * sd_a);
  c->stj_diameter_mm = truncated_normal(rng, mean_j, sd_j, mean_j - 2 * sd_j, mean_j + 2 * sd_j);
  double floor_s = fmax(c->annulus_diameter_mm, c->stj_diameter_mm) + 3.0;
  double lo = fmax(mean_s - 2 * sd_s, floor_s), hi = mean_s + 2 * sd_s;
  c->sinus_diameter_mm = truncated_normal(rng, mean_s, sd_s, lo, hi); /* lo < hi: see avm_synth.h ranges */
}

static void sample_shape(AvmRng* rng, AvmSynthCase* c) {
  AvmValveShape* s = &c->shape;
  avm_valve_shape_default(s);
  s->annulus_radius = 0.5 * c->annulus_diameter_mm;
  s->stj_radius = 0.5 * c->stj_diameter_mm;
  /* The wall's mid-sinus radius at mid-height is base(1/2) + bulge, base linear annulus->STJ. */
  s->sinus_bulge = 0.5 * c->sinus_diameter_mm - 0.5 * (s->annulus_radius + s->stj_radius);
  s->commissure_height = avm_rng_range(rng, 13.0, 19.0);
  for (int k = 0; k < 3; ++k) s->hinge_offset[k] = avm_rng_range(rng, -1.5, 1.5);
  /* Each commissure moves by up to 6 degrees, so each sinus spans 120 +- 12 degrees. */
  for (int k = 0; k < 3; ++k)
    s->commissure_angle[k] = AVM_SYNTH_PI / 2.0 + (2.0 * AVM_SYNTH_PI / 3.0) * k +
                             avm_rng_range(rng, -6.0, 6.0) * AVM_SYNTH_PI / 180.0;
  s->crown_exponent = avm_rng_range(rng, 1.2, 1.8);
  s->opening = avm_rng_uniform(rng) < 0.6 ? avm_rng_range(rng, 0.0, 0.15) : avm_rng_range(rng, 0.6, 1.0);
  s->coaptation_depth = avm_rng_range(rng, 2.0, 5.0);
  s->belly_sag = avm_rng_range(rng, 1.5, 4.0);
  s->leaflet_thickness = avm_rng_range(rng, 0.3, 0.5);
  s->wall_thickness = avm_rng_range(rng, 1.5, 2.2);
  s->lvot_length = avm_rng_range(rng, 4.0, 7.0);
  s->aorta_length = avm_rng_range(rng, 4.0, 7.0);
}

/* Rotation Rz(azimuth) * Ry(tilt) * Rz(twist): the valve axis ends up tilt degrees from LPS +z. */
static void pose_rotation(double tilt, double azimuth, double twist, double r[9]) {
  double ct = cos(tilt), st = sin(tilt), ca = cos(azimuth), sa = sin(azimuth), cw = cos(twist), sw = sin(twist);
  double rz_a[9] = {ca, -sa, 0, sa, ca, 0, 0, 0, 1};
  double ry_t[9] = {ct, 0, st, 0, 1, 0, -st, 0, ct};
  double rz_w[9] = {cw, -sw, 0, sw, cw, 0, 0, 0, 1};
  double m[9];
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      m[3 * i + j] = 0;
      for (int k = 0; k < 3; ++k) m[3 * i + j] += rz_a[3 * i + k] * ry_t[3 * k + j];
    }
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      r[3 * i + j] = 0;
      for (int k = 0; k < 3; ++k) r[3 * i + j] += m[3 * i + k] * rz_w[3 * k + j];
    }
}

/* Round to a multiple of step (a power of two): the value then survives NIfTI's float32 header. */
static double round_to(double v, double step) { return step * floor(v / step + 0.5); }

/* CT grid: about 100 x 100 x 90 mm, in-plane 0.5..0.8 mm, slices 0.6..1.0 mm, axial (identity
 * direction) with an arbitrary origin, as a scanner reconstructs a cardiac CT. */
static void sample_ct_geometry(AvmRng* rng, AvmSynthCase* c) {
  double in_plane = round_to(avm_rng_range(rng, 0.5, 0.8), 1.0 / 512.0);
  double slice = round_to(avm_rng_range(rng, 0.6, 1.0), 1.0 / 512.0);
  c->ct_spacing[0] = c->ct_spacing[1] = in_plane;
  c->ct_spacing[2] = slice;
  c->ct_dims[0] = c->ct_dims[1] = (int32_t)floor(100.0 / in_plane + 0.5);
  c->ct_dims[2] = (int32_t)floor(90.0 / slice + 0.5);
  c->ct_origin[0] = round_to(avm_rng_range(rng, -150.0, -50.0), 1.0 / 64.0);
  c->ct_origin[1] = round_to(avm_rng_range(rng, -220.0, -120.0), 1.0 / 64.0);
  c->ct_origin[2] = round_to(avm_rng_range(rng, -400.0, -100.0), 1.0 / 64.0);
  for (int i = 0; i < 9; ++i) c->ct_direction[i] = (i % 4 == 0) ? 1.0 : 0.0;
}

/* Pose, anatomically oriented as in a cardiac CT: the root's axis (ventricle -> aorta) tilted
 * 20..50 degrees from +z towards patient right-anterior (azimuth 225 +- 30 degrees in LPS), and the
 * cusps in their usual places (sinus 0 left coronary: left-posterior; sinus 1 non-coronary:
 * right-posterior; sinus 2 right coronary: anterior) within +-20 degrees: twist = -azimuth + delta
 * makes Rz(az) Ry(tilt) Rz(twist) a pure tilt plus a small in-plane turn. A uniformly random
 * twist would make the cusps' identity invisible in the image (a network could only learn their
 * rotational average). The valve centre (mid wall height on the axis) sits at a random place at
 * least 25 mm (and at least the valve's bounding radius + 2 mm) inside every face of the CT. */
static void sample_pose(AvmRng* rng, AvmSynthCase* c) {
  c->tilt_deg = avm_rng_range(rng, 20.0, 50.0);
  c->azimuth_deg = avm_rng_range(rng, 195.0, 255.0);
  c->twist_deg = fmod(360.0 - c->azimuth_deg + avm_rng_range(rng, -20.0, 20.0), 360.0);
  pose_rotation(c->tilt_deg * AVM_SYNTH_PI / 180.0, c->azimuth_deg * AVM_SYNTH_PI / 180.0,
                c->twist_deg * AVM_SYNTH_PI / 180.0, c->rotation);
  const AvmValveShape* s = &c->shape;
  double z0 = -s->lvot_length, z1 = s->commissure_height + s->aorta_length;
  double half = 0.5 * (z1 - z0), radius = 0.5 * c->sinus_diameter_mm + s->wall_thickness + 1.0;
  double margin = fmax(25.0, sqrt(half * half + radius * radius) + 2.0);
  double centre_valve[3] = {0, 0, 0.5 * (z0 + z1)};
  double centre_lps[3];
  for (int d = 0; d < 3; ++d) {
    double lo = c->ct_origin[d] + margin;
    double hi = c->ct_origin[d] + (c->ct_dims[d] - 1) * c->ct_spacing[d] - margin;
    centre_lps[d] = hi > lo ? avm_rng_range(rng, lo, hi) : 0.5 * (lo + hi);
  }
  for (int i = 0; i < 3; ++i) {
    double rc = 0;
    for (int j = 0; j < 3; ++j) rc += c->rotation[3 * i + j] * centre_valve[j];
    c->translation[i] = centre_lps[i] - rc;
  }
}

/* Coronary arteries: the left main leaves sinus 0 and the right coronary artery sinus 2, near
 * mid-sinus and a little below the sinotubular junction, as contrast-filled tubes (left main
 * 3.5..5 mm, right 3..4.5 mm across). They are what tells the cusps apart in a real CT. */
static void sample_coronaries(AvmRng* rng, AvmSynthCase* c) {
  static const int sinus_of[AVM_SYNTH_CORONARY_COUNT] = {0, 2};
  static const double diameter_lo[AVM_SYNTH_CORONARY_COUNT] = {3.5, 3.0}, diameter_hi[AVM_SYNTH_CORONARY_COUNT] = {5.0, 4.5};
  for (int i = 0; i < AVM_SYNTH_CORONARY_COUNT; ++i) {
    AvmSynthCoronary* a = &c->coronary[i];
    double lo, hi;
    avm_valve_sinus_span(&c->shape, sinus_of[i], &lo, &hi);
    a->sinus = sinus_of[i];
    a->phi_deg = fmod((0.5 * (lo + hi) + avm_rng_range(rng, -0.15, 0.15) * (hi - lo)) * 180.0 / AVM_SYNTH_PI + 720.0, 360.0);
    a->height_fraction = avm_rng_range(rng, 0.55, 0.8);
    a->diameter_mm = avm_rng_range(rng, diameter_lo[i], diameter_hi[i]);
    a->rise_deg = avm_rng_range(rng, 0.0, 30.0);
    a->length_mm = avm_rng_range(rng, 12.0, 20.0);
  }
}

/* Intensities (FACTS.md): blood 300..350, wall and leaflet 60..110, myocardium 79..104,
 * fat -100..-50 HU; noise SD one of 11/18/37.5/80 HU (MBIR/hybrid/FBP/low dose); blur
 * 0.4..0.8 mm; 0..3 calcium nodules on the leaflets in about 30% of cases. */
static void sample_ct_contents(AvmRng* rng, AvmSynthCase* c) {
  static const double noise_levels[4] = {11.0, 18.0, 37.5, 80.0};
  c->hu_blood = avm_rng_range(rng, 300.0, 350.0);
  c->hu_wall = avm_rng_range(rng, 60.0, 110.0);
  c->hu_leaflet = avm_rng_range(rng, 60.0, 110.0);
  c->hu_myocardium = avm_rng_range(rng, 79.0, 104.0);
  c->hu_fat = avm_rng_range(rng, -100.0, -50.0);
  c->noise_sd_hu = noise_levels[avm_rng_int(rng, 0, 3)];
  c->blur_sigma_mm = avm_rng_range(rng, 0.4, 0.8);
  c->myocardium_thickness_mm = avm_rng_range(rng, 8.0, 12.0);
  c->calcium_count = avm_rng_uniform(rng) < 0.3 ? avm_rng_int(rng, 1, AVM_SYNTH_MAX_CALCIUM) : 0;
  for (int i = 0; i < c->calcium_count; ++i) {
    AvmSynthCalcium* n = &c->calcium[i];
    n->leaflet = avm_rng_int(rng, 0, 2);
    n->s = avm_rng_range(rng, 0.2, 0.8);
    n->t = avm_rng_range(rng, 0.05, 0.7); /* calcium sits towards the attachment and belly */
    n->radius_mm = avm_rng_range(rng, 0.8, 2.5);
    n->hu = avm_rng_range(rng, 400.0, 1200.0);
    double p[3];
    avm_valve_leaflet_point(&c->shape, n->leaflet, n->s, n->t, p);
    avm_synth_valve_to_lps(c, p, n->centre_lps);
  }
  sample_coronaries(rng, c);
}

void avm_synth_sample_case(uint64_t seed, int case_index, AvmSynthCase* c) {
  memset(c, 0, sizeof *c);
  c->seed = seed;
  c->case_index = case_index;
  AvmRng rng;
  avm_rng_init(&rng, seed, (uint64_t)case_index, AVM_STREAM_PARAMETERS);
  c->male = avm_rng_uniform(&rng) < 0.5;
  sample_diameters(&rng, c);
  sample_shape(&rng, c);
  for (int k = 0; k < AVM_COMPONENT_COUNT; ++k) c->density_factor[k] = avm_rng_range(&rng, 3.0, 5.0);
  sample_ct_geometry(&rng, c);
  sample_pose(&rng, c);
  sample_ct_contents(&rng, c);
}

void avm_synth_valve_to_lps(const AvmSynthCase* c, const double v[3], double lps[3]) {
  for (int i = 0; i < 3; ++i)
    lps[i] = c->rotation[3 * i] * v[0] + c->rotation[3 * i + 1] * v[1] + c->rotation[3 * i + 2] * v[2] + c->translation[i];
}

void avm_synth_lps_to_valve(const AvmSynthCase* c, const double lps[3], double v[3]) {
  double d[3] = {lps[0] - c->translation[0], lps[1] - c->translation[1], lps[2] - c->translation[2]};
  for (int j = 0; j < 3; ++j) v[j] = c->rotation[j] * d[0] + c->rotation[3 + j] * d[1] + c->rotation[6 + j] * d[2];
}

/* ================================================================== derived measures */

static double dist3(const double a[3], const double b[3]) {
  double dx = a[0] - b[0], dy = a[1] - b[1], dz = a[2] - b[2];
  return sqrt(dx * dx + dy * dy + dz * dz);
}

/* Arc length of leaflet k along s (t fixed) or along t (s fixed). */
static double leaflet_arc_length(const AvmValveShape* s, int k, int along_s, double fixed) {
  const int n = 1000;
  double prev[3], cur[3], len = 0;
  for (int i = 0; i <= n; ++i) {
    double a = (double)i / n;
    avm_valve_leaflet_point(s, k, along_s ? a : fixed, along_s ? fixed : a, cur);
    if (i > 0) len += dist3(prev, cur);
    memcpy(prev, cur, sizeof prev);
  }
  return len;
}

/* Diameter of the circle through three points. */
static double circumcircle_diameter(const double a[3], const double b[3], const double c[3]) {
  double la = dist3(b, c), lb = dist3(a, c), lc = dist3(a, b);
  double u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, v[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
  double cx = u[1] * v[2] - u[2] * v[1], cy = u[2] * v[0] - u[0] * v[2], cz = u[0] * v[1] - u[1] * v[0];
  double area2 = sqrt(cx * cx + cy * cy + cz * cz);
  return area2 > 0 ? la * lb * lc / area2 : 0.0; /* 2R = abc / (2 * area) */
}

void avm_synth_measures(const AvmSynthCase* c, AvmSynthMeasures* m) {
  const AvmValveShape* s = &c->shape;
  memset(m, 0, sizeof *m);
  double h[3][3], cm[3][3];
  for (int k = 0; k < 3; ++k) {
    avm_valve_hinge_point(s, k, h[k]);
    avm_valve_commissure_point(s, k, cm[k]);
  }
  m->annulus_diameter_mm = 2.0 * avm_valve_wall_radius(s, 0.0, 0.0);
  m->hinge_ring_diameter_mm = circumcircle_diameter(h[0], h[1], h[2]);
  m->stj_diameter_mm = 2.0 * avm_valve_wall_radius(s, s->commissure_angle[0], s->commissure_height);
  double sinus = 0;
  for (int k = 0; k < 3; ++k) {
    double a, b, best = 0;
    avm_valve_sinus_span(s, k, &a, &b);
    for (int i = 0; i <= 2000; ++i) best = fmax(best, avm_valve_wall_radius(s, 0.5 * (a + b), s->commissure_height * i / 2000.0));
    sinus += 2.0 * best / 3.0;
  }
  m->sinus_diameter_mm = sinus;
  /* Hinge plane through H0 H1 H2, normal towards the aorta. */
  double u[3], v[3], n[3];
  for (int d = 0; d < 3; ++d) {
    u[d] = h[1][d] - h[0][d];
    v[d] = h[2][d] - h[0][d];
  }
  n[0] = u[1] * v[2] - u[2] * v[1];
  n[1] = u[2] * v[0] - u[0] * v[2];
  n[2] = u[0] * v[1] - u[1] * v[0];
  double len = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
  double sign = n[2] < 0 ? -1.0 : 1.0;
  for (int d = 0; d < 3; ++d) n[d] *= sign / len;
  double sum = 0;
  for (int k = 0; k < 3; ++k) {
    double fe[3];
    m->commissure_height_mm[k] = (cm[k][0] - h[0][0]) * n[0] + (cm[k][1] - h[0][1]) * n[1] + (cm[k][2] - h[0][2]) * n[2];
    sum += m->commissure_height_mm[k] / 3.0;
    avm_valve_leaflet_point(s, k, 0.5, 1.0, fe);
    m->effective_height_mm[k] = (fe[0] - h[0][0]) * n[0] + (fe[1] - h[0][1]) * n[1] + (fe[2] - h[0][2]) * n[2];
    m->geometric_height_mm[k] = leaflet_arc_length(s, k, 0, 0.5);
    m->free_edge_length_mm[k] = leaflet_arc_length(s, k, 1, 1.0);
    m->attachment_length_mm[k] = leaflet_arc_length(s, k, 1, 0.0);
  }
  m->mean_commissure_height_mm = sum;
}

/* ================================================================== splits and names */

void avm_synth_split_counts(int count, int* n_train, int* n_val, int* n_test) {
  long n = count > 0 ? count : 0;
  long train = (n * 121 + 86) / 172; /* round(n * 121/172), halves up */
  long val = (n * 19 + 86) / 172;
  if (train > n) train = n;
  if (val > n - train) val = n - train;
  *n_train = (int)train;
  *n_val = (int)val;
  *n_test = (int)(n - train - val);
}

AvmStatus avm_synth_assign_splits(AvmContext* ctx, uint64_t seed, int count, int* split) {
  if (count < 1 || !split) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "synth: split of %d cases", count);
  int* order = (int*)malloc(sizeof(int) * (size_t)count);
  if (!order) return avm_fail(ctx, AVM_ERR_NO_MEMORY, "synth: out of memory for the split of %d cases", count);
  for (int i = 0; i < count; ++i) order[i] = i;
  AvmRng rng;
  avm_rng_init(&rng, seed, (uint64_t)count, AVM_STREAM_SPLIT);
  for (int i = count - 1; i > 0; --i) { /* Fisher-Yates */
    int j = avm_rng_int(&rng, 0, i);
    int t = order[i];
    order[i] = order[j];
    order[j] = t;
  }
  int n_train, n_val, n_test;
  avm_synth_split_counts(count, &n_train, &n_val, &n_test);
  for (int i = 0; i < count; ++i) split[order[i]] = i < n_train ? 0 : (i < n_train + n_val ? 1 : 2);
  free(order);
  return AVM_OK;
}

const char* avm_synth_split_name(int split) {
  static const char* const names[3] = {"train", "val", "test"};
  return split >= 0 && split < 3 ? names[split] : NULL;
}

const char* avm_synth_label_name(int label) {
  static const char* const names[AVM_SYNTH_LABEL_COUNT] = {"background", "wall",    "leaflet0", "leaflet1",
                                                           "leaflet2",   "blood_pool", "calcium", "myocardium"};
  return label >= 0 && label < AVM_SYNTH_LABEL_COUNT ? names[label] : NULL;
}

int avm_synth_case_name(int case_index, char* buffer, size_t capacity) {
  return snprintf(buffer, capacity, "case_%04d", case_index);
}

/* ================================================================== truth.json */

static cJSON* json_vec(const double* v, int n) { return cJSON_CreateDoubleArray(v, n); }

static cJSON* json_mat3(const double m[9]) {
  cJSON* rows = cJSON_CreateArray();
  for (int i = 0; i < 3; ++i) cJSON_AddItemToArray(rows, json_vec(m + 3 * i, 3));
  return rows;
}

/* Seeds above 2^53 do not survive a JSON number; they are written as decimal strings. */
static void json_add_seed(cJSON* obj, uint64_t seed) {
  if (seed <= (1ull << 53)) {
    cJSON_AddNumberToObject(obj, "seed", (double)seed);
  } else {
    char text[32];
    snprintf(text, sizeof text, "%llu", (unsigned long long)seed);
    cJSON_AddStringToObject(obj, "seed", text);
  }
}

static cJSON* json_shape(const AvmValveShape* s) {
  cJSON* o = cJSON_CreateObject();
  double deg[3];
  for (int k = 0; k < 3; ++k) deg[k] = s->commissure_angle[k] * 180.0 / AVM_SYNTH_PI;
  cJSON_AddNumberToObject(o, "annulus_radius_mm", s->annulus_radius);
  cJSON_AddNumberToObject(o, "stj_radius_mm", s->stj_radius);
  cJSON_AddNumberToObject(o, "sinus_bulge_mm", s->sinus_bulge);
  cJSON_AddNumberToObject(o, "commissure_height_mm", s->commissure_height);
  cJSON_AddItemToObject(o, "hinge_offset_mm", json_vec(s->hinge_offset, 3));
  cJSON_AddItemToObject(o, "commissure_angle_rad", json_vec(s->commissure_angle, 3));
  cJSON_AddItemToObject(o, "commissure_angle_deg", json_vec(deg, 3));
  cJSON_AddNumberToObject(o, "crown_exponent", s->crown_exponent);
  cJSON_AddNumberToObject(o, "lvot_length_mm", s->lvot_length);
  cJSON_AddNumberToObject(o, "aorta_length_mm", s->aorta_length);
  cJSON_AddNumberToObject(o, "opening", s->opening);
  cJSON_AddNumberToObject(o, "coaptation_depth_mm", s->coaptation_depth);
  cJSON_AddNumberToObject(o, "belly_sag_mm", s->belly_sag);
  cJSON_AddNumberToObject(o, "leaflet_thickness_mm", s->leaflet_thickness);
  cJSON_AddNumberToObject(o, "wall_thickness_mm", s->wall_thickness);
  return o;
}

static cJSON* json_pose(const AvmSynthCase* c) {
  cJSON* o = cJSON_CreateObject();
  cJSON_AddStringToObject(o, "convention", "lps = rotation * valve + translation; rotation columns are the valve x, y, z axes in LPS");
  cJSON_AddItemToObject(o, "rotation", json_mat3(c->rotation));
  cJSON_AddItemToObject(o, "translation_mm", json_vec(c->translation, 3));
  cJSON_AddNumberToObject(o, "tilt_deg", c->tilt_deg);
  cJSON_AddNumberToObject(o, "azimuth_deg", c->azimuth_deg);
  cJSON_AddNumberToObject(o, "twist_deg", c->twist_deg);
  return o;
}

static cJSON* json_coronaries(const AvmSynthCase* c) {
  static const char* names[AVM_SYNTH_CORONARY_COUNT] = {"left_main", "right"};
  cJSON* o = cJSON_CreateObject();
  for (int i = 0; i < AVM_SYNTH_CORONARY_COUNT; ++i) {
    const AvmSynthCoronary* a = &c->coronary[i];
    cJSON* e = cJSON_CreateObject();
    cJSON_AddNumberToObject(e, "sinus", a->sinus);
    cJSON_AddNumberToObject(e, "phi_deg", a->phi_deg);
    cJSON_AddNumberToObject(e, "height_fraction_of_commissure_height", a->height_fraction);
    cJSON_AddNumberToObject(e, "diameter_mm", a->diameter_mm);
    cJSON_AddNumberToObject(e, "rise_deg", a->rise_deg);
    cJSON_AddNumberToObject(e, "length_mm", a->length_mm);
    cJSON_AddItemToObject(o, names[i], e);
  }
  return o;
}

static cJSON* json_surfaces(const AvmSynthOptions* opt, const AvmSynthCase* c, AvmSurface* const surfaces[4],
                            const AvmPolyline* const curves[8], const int reversed[8]) {
  cJSON* o = cJSON_CreateObject();
  cJSON_AddNumberToObject(o, "noise_sd_mm", opt->surface_noise_mm);
  cJSON_AddNumberToObject(o, "smooth_noise_sd_mm", 0.8 * opt->surface_noise_mm);
  cJSON_AddNumberToObject(o, "white_noise_sd_mm", 0.6 * opt->surface_noise_mm);
  cJSON_AddNumberToObject(o, "target_triangles", opt->target_triangles);
  cJSON_AddStringToObject(o, "normals", "wall outward, leaflets towards the aorta");
  cJSON* tri = cJSON_AddObjectToObject(o, "triangles");
  cJSON* pts = cJSON_AddObjectToObject(o, "points");
  cJSON* dens = cJSON_AddObjectToObject(o, "density_factor");
  for (int k = 0; k < AVM_COMPONENT_COUNT; ++k) {
    cJSON_AddNumberToObject(tri, avm_component_name(k), (double)avm_surface_triangle_count(surfaces[k]));
    cJSON_AddNumberToObject(pts, avm_component_name(k), (double)avm_surface_point_count(surfaces[k]));
    cJSON_AddNumberToObject(dens, avm_component_name(k), c->density_factor[k]);
  }
  cJSON* cv = cJSON_AddObjectToObject(o, "curves");
  for (int i = 0; i < AVM_SYNTH_CURVE_COUNT; ++i) {
    cJSON* e = cJSON_AddObjectToObject(cv, avm_synth_curve_name(i));
    cJSON_AddNumberToObject(e, "points", (double)avm_polyline_point_count(curves[i]));
    cJSON_AddBoolToObject(e, "reversed", reversed[i]);
    cJSON_AddBoolToObject(e, "closed", avm_polyline_is_closed(curves[i]));
  }
  return o;
}

static cJSON* json_ct(const AvmSynthOptions* opt, const AvmSynthCase* c) {
  cJSON* o = cJSON_CreateObject();
  int dims[3] = {c->ct_dims[0], c->ct_dims[1], c->ct_dims[2]};
  cJSON_AddBoolToObject(o, "written", opt->write_ct != 0);
  cJSON_AddItemToObject(o, "dims", cJSON_CreateIntArray(dims, 3));
  cJSON_AddItemToObject(o, "spacing_mm", json_vec(c->ct_spacing, 3));
  cJSON_AddItemToObject(o, "origin_lps_mm", json_vec(c->ct_origin, 3));
  cJSON_AddItemToObject(o, "direction", json_mat3(c->ct_direction));
  cJSON_AddStringToObject(o, "geometry", "voxel (i,j,k) centre = origin + direction * diag(spacing) * (i,j,k), LPS");
  cJSON_AddStringToObject(o, "rendered_from", "the clean (noise-free) shape; the surfaces and curves carry the annotation noise");
  cJSON* hu = cJSON_AddObjectToObject(o, "hu");
  cJSON_AddNumberToObject(hu, "blood", c->hu_blood);
  cJSON_AddNumberToObject(hu, "wall", c->hu_wall);
  cJSON_AddNumberToObject(hu, "leaflet", c->hu_leaflet);
  cJSON_AddNumberToObject(hu, "myocardium", c->hu_myocardium);
  cJSON_AddNumberToObject(hu, "fat", c->hu_fat);
  cJSON_AddNumberToObject(o, "noise_sd_hu", c->noise_sd_hu);
  cJSON_AddNumberToObject(o, "blur_sigma_mm", c->blur_sigma_mm);
  cJSON_AddNumberToObject(o, "myocardium_thickness_mm", c->myocardium_thickness_mm);
  cJSON* ca = cJSON_AddArrayToObject(o, "calcium");
  for (int i = 0; i < c->calcium_count; ++i) {
    cJSON* n = cJSON_CreateObject();
    cJSON_AddNumberToObject(n, "leaflet", c->calcium[i].leaflet);
    cJSON_AddNumberToObject(n, "s", c->calcium[i].s);
    cJSON_AddNumberToObject(n, "t", c->calcium[i].t);
    cJSON_AddItemToObject(n, "centre_lps_mm", json_vec(c->calcium[i].centre_lps, 3));
    cJSON_AddNumberToObject(n, "radius_mm", c->calcium[i].radius_mm);
    cJSON_AddNumberToObject(n, "hu", c->calcium[i].hu);
    cJSON_AddItemToArray(ca, n);
  }
  cJSON* labels = cJSON_AddObjectToObject(o, "labels");
  for (int l = 0; l < AVM_SYNTH_LABEL_COUNT; ++l) {
    char key[8];
    snprintf(key, sizeof key, "%d", l);
    cJSON_AddStringToObject(labels, key, avm_synth_label_name(l));
  }
  return o;
}

static cJSON* json_measures(const AvmSynthCase* c) {
  AvmSynthMeasures m;
  avm_synth_measures(c, &m);
  cJSON* o = cJSON_CreateObject();
  cJSON_AddNumberToObject(o, "annulus_diameter_mm", m.annulus_diameter_mm);
  cJSON_AddNumberToObject(o, "hinge_ring_diameter_mm", m.hinge_ring_diameter_mm);
  cJSON_AddNumberToObject(o, "sinus_diameter_mm", m.sinus_diameter_mm);
  cJSON_AddNumberToObject(o, "stj_diameter_mm", m.stj_diameter_mm);
  cJSON_AddNumberToObject(o, "commissure_height_mm", m.mean_commissure_height_mm);
  cJSON_AddItemToObject(o, "commissure_heights_mm", json_vec(m.commissure_height_mm, 3));
  cJSON_AddItemToObject(o, "geometric_height_mm", json_vec(m.geometric_height_mm, 3));
  cJSON_AddItemToObject(o, "effective_height_mm", json_vec(m.effective_height_mm, 3));
  cJSON_AddItemToObject(o, "free_edge_length_mm", json_vec(m.free_edge_length_mm, 3));
  cJSON_AddItemToObject(o, "attachment_length_mm", json_vec(m.attachment_length_mm, 3));
  cJSON* d = cJSON_AddObjectToObject(o, "definitions");
  cJSON_AddStringToObject(d, "annulus_diameter_mm", "2 x wall radius at the hinge plane z = 0 of the valve frame");
  cJSON_AddStringToObject(d, "hinge_ring_diameter_mm", "diameter of the circle through H0, H1, H2");
  cJSON_AddStringToObject(d, "sinus_diameter_mm", "2 x the largest wall radius on a mid-sinus line");
  cJSON_AddStringToObject(d, "stj_diameter_mm", "2 x wall radius at commissure height (circle through C01, C12, C20)");
  cJSON_AddStringToObject(d, "commissure_height_mm", "mean distance of C01, C12, C20 from the plane through H0, H1, H2 (per commissure in commissure_heights_mm)");
  cJSON_AddStringToObject(d, "geometric_height_mm", "per leaflet, arc length of the leaflet mid-line s = 0.5 from the hinge to the free edge");
  cJSON_AddStringToObject(d, "effective_height_mm", "per leaflet, distance of the free-edge centre above the hinge plane");
  return o;
}

static cJSON* json_landmarks(const AvmSynthCase* c) {
  double xyz[AVM_VALVE_LANDMARK_COUNT][3];
  avm_synth_case_landmarks_clean(c, xyz);
  cJSON* o = cJSON_CreateObject();
  for (int i = 0; i < AVM_VALVE_LANDMARK_COUNT; ++i) cJSON_AddItemToObject(o, avm_valve_landmark_label(i), json_vec(xyz[i], 3));
  return o;
}

static AvmStatus write_json(AvmContext* ctx, cJSON* root, const char* path) {
  if (!root) return avm_fail(ctx, AVM_ERR_NO_MEMORY, "%s: out of memory building the JSON", path);
  char* text = cJSON_Print(root);
  cJSON_Delete(root);
  if (!text) return avm_fail(ctx, AVM_ERR_NO_MEMORY, "%s: out of memory printing the JSON", path);
  size_t n = strlen(text);
  char* buffer = (char*)malloc(n + 2);
  if (!buffer) {
    cJSON_free(text);
    return avm_fail(ctx, AVM_ERR_NO_MEMORY, "%s: out of memory", path);
  }
  memcpy(buffer, text, n);
  buffer[n] = '\n';
  cJSON_free(text);
  AvmStatus st = avm_write_file_atomic(ctx, path, buffer, n + 1);
  free(buffer);
  return st;
}

static AvmStatus write_truth(AvmContext* ctx, const AvmSynthOptions* opt, const AvmSynthCase* c, const char* split,
                             AvmSurface* const surfaces[4], const AvmPolyline* const curves[8], const int reversed[8],
                             const char* path) {
  char name[32];
  avm_synth_case_name(c->case_index, name, sizeof name);
  cJSON* root = cJSON_CreateObject();
  cJSON_AddStringToObject(root, "generator", "AorticValveMesher avm_synth");
  cJSON_AddStringToObject(root, "generator_version", avm_version_string());
  cJSON_AddNumberToObject(root, "format_version", 1);
  json_add_seed(root, c->seed);
  cJSON_AddNumberToObject(root, "case_index", c->case_index);
  cJSON_AddStringToObject(root, "case", name);
  cJSON_AddStringToObject(root, "split", split);
  cJSON_AddStringToObject(root, "sex", c->male ? "male" : "female");
  cJSON_AddStringToObject(root, "coordinates", "patient LPS, millimetres");
  cJSON* sd = cJSON_AddObjectToObject(root, "sampled_diameters_mm");
  cJSON_AddNumberToObject(sd, "annulus", c->annulus_diameter_mm);
  cJSON_AddNumberToObject(sd, "sinus", c->sinus_diameter_mm);
  cJSON_AddNumberToObject(sd, "stj", c->stj_diameter_mm);
  cJSON_AddItemToObject(root, "valve_shape", json_shape(&c->shape));
  cJSON_AddItemToObject(root, "pose", json_pose(c));
  cJSON_AddItemToObject(root, "coronary_arteries", json_coronaries(c));
  cJSON_AddItemToObject(root, "landmarks_lps_mm", json_landmarks(c));
  cJSON_AddItemToObject(root, "surfaces", json_surfaces(opt, c, surfaces, curves, reversed));
  cJSON_AddItemToObject(root, "ct", json_ct(opt, c));
  cJSON_AddItemToObject(root, "measures", json_measures(c));
  return write_json(ctx, root, path);
}

/* ================================================================== case folders */

/* mkdir -p. */
static AvmStatus make_dirs(AvmContext* ctx, const char* path) {
  char buf[4096];
  size_t n = strlen(path);
  if (n == 0 || n >= sizeof buf) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "synth: bad output directory '%s'", path);
  memcpy(buf, path, n + 1);
  for (size_t i = 1; i <= n; ++i) {
    if (buf[i] != '/' && buf[i] != '\0') continue;
    char saved = buf[i];
    buf[i] = '\0';
    if (mkdir(buf, 0755) != 0 && errno != EEXIST)
      return avm_fail(ctx, AVM_ERR_IO, "%s: cannot create directory: %s", buf, strerror(errno));
    buf[i] = saved;
  }
  struct stat sb;
  if (stat(path, &sb) != 0 || !S_ISDIR(sb.st_mode))
    return avm_fail(ctx, AVM_ERR_IO, "%s: not a directory", path);
  if (access(path, W_OK) != 0) return avm_fail(ctx, AVM_ERR_IO, "%s: directory is not writable: %s", path, strerror(errno));
  return AVM_OK;
}

/* The files one case call wrote, removed again when the case fails. */
typedef struct WrittenFiles {
  int count;
  char paths[24][4096];
} WrittenFiles;

static AvmStatus join_path(AvmContext* ctx, const char* dir, const char* name, char* out, size_t capacity) {
  int n = snprintf(out, capacity, "%s/%s", dir, name);
  if (n < 0 || (size_t)n >= capacity) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "%s: path too long", dir);
  return AVM_OK;
}

static void remember(WrittenFiles* w, const char* path) {
  if (w->count < (int)(sizeof w->paths / sizeof w->paths[0])) snprintf(w->paths[w->count++], sizeof w->paths[0], "%s", path);
}

typedef struct CaseRun {
  AvmContext* ctx;
  const AvmSynthOptions* options;
  const char* dir;
  int case_index, case_count;
  AvmSynthProgressFn progress;
  void* user;
  WrittenFiles written;
} CaseRun;

static AvmStatus stage(CaseRun* run, const char* name) {
  if (run->progress && run->progress(run->user, run->case_index, run->case_count, name))
    return avm_fail(run->ctx, AVM_ERR_CANCELLED, "synth: cancelled at case %d (%s)", run->case_index, name);
  return AVM_OK;
}

static AvmStatus write_surfaces(CaseRun* run, AvmSurface* const surfaces[4]) {
  char path[4096], name[64];
  for (int k = 0; k < AVM_COMPONENT_COUNT; ++k) {
    snprintf(name, sizeof name, "%s.vtp", avm_component_name(k));
    AvmStatus st = join_path(run->ctx, run->dir, name, path, sizeof path);
    if (st == AVM_OK) st = avm_surface_write(run->ctx, surfaces[k], path);
    if (st != AVM_OK) return st;
    remember(&run->written, path);
  }
  return AVM_OK;
}

static AvmStatus write_curves(CaseRun* run, AvmPolyline* const curves[8]) {
  char path[4096], name[64];
  for (int i = 0; i < AVM_SYNTH_CURVE_COUNT; ++i) {
    snprintf(name, sizeof name, "%s.mrk.json", avm_synth_curve_name(i));
    AvmStatus st = join_path(run->ctx, run->dir, name, path, sizeof path);
    if (st == AVM_OK) st = avm_markups_write_curve(run->ctx, curves[i], path);
    if (st != AVM_OK) return st;
    remember(&run->written, path);
  }
  return AVM_OK;
}

static AvmStatus write_landmarks(CaseRun* run, const AvmSynthModel* model) {
  char path[4096];
  AvmLandmarks* lm = NULL;
  AvmStatus st = avm_synth_model_landmarks(run->ctx, model, run->options, &lm);
  if (st == AVM_OK) st = join_path(run->ctx, run->dir, "landmarks.mrk.json", path, sizeof path);
  if (st == AVM_OK) st = avm_markups_write_landmarks(run->ctx, lm, "landmarks", path);
  if (st == AVM_OK) remember(&run->written, path);
  avm_landmarks_destroy(lm);
  return st;
}

/* CT and labels; without CT, stale volumes of an earlier run are removed so the folder
 * holds nothing that disagrees with its truth.json. */
static AvmStatus write_ct(CaseRun* run, const AvmSynthCase* c) {
  char ct_path[4096], label_path[4096];
  AvmStatus st = join_path(run->ctx, run->dir, "ct.nii.gz", ct_path, sizeof ct_path);
  if (st == AVM_OK) st = join_path(run->ctx, run->dir, "labels.nii.gz", label_path, sizeof label_path);
  if (st != AVM_OK) return st;
  if (!run->options->write_ct) {
    unlink(ct_path);
    unlink(label_path);
    return AVM_OK;
  }
  AvmVolume *ct = NULL, *labels = NULL;
  st = avm_synth_render_ct(run->ctx, c, &ct, &labels);
  if (st == AVM_OK) st = avm_volume_write(run->ctx, ct, ct_path, AVM_VOXEL_INT16);
  if (st == AVM_OK) {
    remember(&run->written, ct_path);
    st = avm_volume_write(run->ctx, labels, label_path, AVM_VOXEL_UINT8);
  }
  if (st == AVM_OK) remember(&run->written, label_path);
  avm_volume_destroy(ct);
  avm_volume_destroy(labels);
  return st;
}

static AvmStatus run_case(CaseRun* run, const char* split) {
  AvmContext* ctx = run->ctx;
  AvmSynthCase c;
  avm_synth_sample_case(run->options->seed, run->case_index, &c);
  AvmSurface* surfaces[AVM_COMPONENT_COUNT] = {NULL};
  AvmPolyline* curves[AVM_SYNTH_CURVE_COUNT] = {NULL};
  int reversed[AVM_SYNTH_CURVE_COUNT] = {0};
  char truth_path[4096];
  AvmSynthModel* model = NULL;
  AvmStatus st = join_path(ctx, run->dir, "truth.json", truth_path, sizeof truth_path);
  if (st == AVM_OK) st = stage(run, "surfaces");
  if (st == AVM_OK) st = avm_synth_model_create(ctx, &c, &model);
  if (st == AVM_OK) st = avm_synth_model_surfaces(ctx, model, run->options, surfaces);
  if (st == AVM_OK) st = write_surfaces(run, surfaces);
  if (st == AVM_OK) st = stage(run, "curves");
  if (st == AVM_OK) st = avm_synth_model_curves(ctx, model, run->options, curves, reversed);
  if (st == AVM_OK) st = write_curves(run, curves);
  if (st == AVM_OK) st = stage(run, "landmarks");
  if (st == AVM_OK) st = write_landmarks(run, model);
  avm_synth_model_destroy(model);
  if (st == AVM_OK) st = stage(run, "ct");
  if (st == AVM_OK) st = write_ct(run, &c);
  if (st == AVM_OK) st = stage(run, "truth");
  if (st == AVM_OK)
    st = write_truth(ctx, run->options, &c, split, surfaces, (const AvmPolyline* const*)curves, reversed, truth_path);
  for (int k = 0; k < AVM_COMPONENT_COUNT; ++k) avm_surface_destroy(surfaces[k]);
  for (int i = 0; i < AVM_SYNTH_CURVE_COUNT; ++i) avm_polyline_destroy(curves[i]);
  return st;
}

static AvmStatus write_case_counted(AvmContext* ctx, const AvmSynthOptions* options, int case_index, int case_count,
                                    const char* split, const char* case_dir, AvmSynthProgressFn progress, void* user) {
  AvmStatus st = avm_synth_options_validate(ctx, options);
  if (st != AVM_OK) return st;
  if (case_index < 0) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "synth: negative case index %d", case_index);
  if (!split || !case_dir || !*case_dir) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "synth: no split or case folder given");
  st = make_dirs(ctx, case_dir);
  if (st != AVM_OK) return st;
  CaseRun* run = (CaseRun*)calloc(1, sizeof *run);
  if (!run) return avm_fail(ctx, AVM_ERR_NO_MEMORY, "synth: out of memory");
  run->ctx = ctx;
  run->options = options;
  run->dir = case_dir;
  run->case_index = case_index;
  run->case_count = case_count;
  run->progress = progress;
  run->user = user;
  char truth_path[4096];
  st = join_path(ctx, case_dir, "truth.json", truth_path, sizeof truth_path);
  if (st == AVM_OK && unlink(truth_path) != 0 && errno != ENOENT)
    st = avm_fail(ctx, AVM_ERR_IO, "%s: cannot remove the old file: %s", truth_path, strerror(errno));
  if (st == AVM_OK) st = run_case(run, split);
  if (st != AVM_OK)
    for (int i = 0; i < run->written.count; ++i) unlink(run->written.paths[i]);
  free(run);
  return st;
}

AvmStatus avm_synth_write_case(AvmContext* ctx, const AvmSynthOptions* options, int case_index, const char* split,
                               const char* case_dir, AvmSynthProgressFn progress, void* user) {
  int count = options ? options->count : 1;
  return write_case_counted(ctx, options, case_index, count, split, case_dir, progress, user);
}

/* ================================================================== cohort files */

static AvmStatus write_cohort_json(AvmContext* ctx, const AvmSynthOptions* o, const int* split, const char* path) {
  cJSON* root = cJSON_CreateObject();
  cJSON_AddStringToObject(root, "generator", "AorticValveMesher avm_synth");
  cJSON_AddStringToObject(root, "generator_version", avm_version_string());
  cJSON_AddNumberToObject(root, "format_version", 1);
  json_add_seed(root, o->seed);
  cJSON_AddNumberToObject(root, "count", o->count);
  cJSON* opts = cJSON_AddObjectToObject(root, "options");
  cJSON_AddNumberToObject(opts, "surface_noise_mm", o->surface_noise_mm);
  cJSON_AddNumberToObject(opts, "target_triangles", o->target_triangles);
  cJSON_AddBoolToObject(opts, "write_ct", o->write_ct != 0);
  int counts[3];
  avm_synth_split_counts(o->count, &counts[0], &counts[1], &counts[2]);
  cJSON* sc = cJSON_AddObjectToObject(root, "split_counts");
  cJSON* lists = cJSON_AddObjectToObject(root, "splits");
  for (int s = 0; s < 3; ++s) {
    cJSON_AddNumberToObject(sc, avm_synth_split_name(s), counts[s]);
    cJSON* list = cJSON_AddArrayToObject(lists, avm_synth_split_name(s));
    for (int i = 0; i < o->count; ++i) {
      if (split[i] != s) continue;
      char name[32];
      avm_synth_case_name(i, name, sizeof name);
      cJSON_AddItemToArray(list, cJSON_CreateString(name));
    }
  }
  cJSON* labels = cJSON_AddObjectToObject(root, "labels");
  for (int l = 0; l < AVM_SYNTH_LABEL_COUNT; ++l) {
    char key[8];
    snprintf(key, sizeof key, "%d", l);
    cJSON_AddStringToObject(labels, key, avm_synth_label_name(l));
  }
  return write_json(ctx, root, path);
}

static AvmStatus write_manifest(AvmContext* ctx, int count, const int* split, const char* path) {
  size_t capacity = 32 + (size_t)count * 48, used = 0;
  char* text = (char*)malloc(capacity);
  if (!text) return avm_fail(ctx, AVM_ERR_NO_MEMORY, "%s: out of memory", path);
  used += (size_t)snprintf(text, capacity, "case,split,dir\n");
  for (int i = 0; i < count; ++i) {
    char name[32];
    avm_synth_case_name(i, name, sizeof name);
    used += (size_t)snprintf(text + used, capacity - used, "%s,%s,%s\n", name, avm_synth_split_name(split[i]), name);
  }
  AvmStatus st = avm_write_file_atomic(ctx, path, text, used);
  free(text);
  return st;
}

AvmStatus avm_synth_cohort(AvmContext* ctx, const AvmSynthOptions* options, const char* out_dir,
                           AvmSynthProgressFn progress, void* user) {
  AvmStatus st = avm_synth_options_validate(ctx, options);
  if (st != AVM_OK) return st;
  if (!out_dir || !*out_dir) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "synth: no output directory given");
  st = make_dirs(ctx, out_dir);
  if (st != AVM_OK) return st;
  int* split = (int*)malloc(sizeof(int) * (size_t)options->count);
  if (!split) return avm_fail(ctx, AVM_ERR_NO_MEMORY, "synth: out of memory");
  st = avm_synth_assign_splits(ctx, options->seed, options->count, split);
  char path[4096], name[32];
  for (int i = 0; st == AVM_OK && i < options->count; ++i) {
    avm_synth_case_name(i, name, sizeof name);
    st = join_path(ctx, out_dir, name, path, sizeof path);
    if (st == AVM_OK)
      st = write_case_counted(ctx, options, i, options->count, avm_synth_split_name(split[i]), path, progress, user);
  }
  if (st == AVM_OK && progress && progress(user, options->count, options->count, "cohort"))
    st = avm_fail(ctx, AVM_ERR_CANCELLED, "synth: cancelled before writing the cohort files");
  if (st == AVM_OK) st = join_path(ctx, out_dir, "cohort.json", path, sizeof path);
  if (st == AVM_OK) st = write_cohort_json(ctx, options, split, path);
  if (st == AVM_OK) st = join_path(ctx, out_dir, "manifest.csv", path, sizeof path);
  if (st == AVM_OK) st = write_manifest(ctx, options->count, split, path);
  free(split);
  return st;
}
