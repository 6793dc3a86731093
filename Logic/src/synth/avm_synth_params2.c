/* Synthetic cohort, family 2's case parameters (AvmSynthShape2, drawn from their documented
 * ranges), its CT grid and its pose. Everything comes from the family's own parameter stream. */
#include "avm_synth_internal.h"

#include <math.h>
#include <string.h>

enum { PHI_SAMPLES = 40, Z_SAMPLES = 40 }; /* the sinus grid: 2 x 41 KB on the stack */

static double log_uniform(AvmRng* rng, double lo, double hi) { return exp(avm_rng_range(rng, log(lo), log(hi))); }

/* Fourier coefficients (m = 0..8) of the sum of three sinus bumps amp_k sin(pi u)^p_k, u running
 * 0 -> 1 across sinus k: the lobes of the cross-sections, smooth by truncation. */
static void fit_lobes(AvmSynthShape2* s, const double amp[3]) {
  enum { N = 1024 };
  memset(s->lobe_cos, 0, sizeof s->lobe_cos);
  memset(s->lobe_sin, 0, sizeof s->lobe_sin);
  for (int i = 0; i < N; ++i) {
    double phi = 2.0 * AVM_PI * i / N, q = 0;
    for (int k = 0; k < 3; ++k) {
      double a, b;
      avm_synth2_sinus_span(s, k, &a, &b);
      double p = phi < a ? phi + 2.0 * AVM_PI : phi;
      if (p >= a && p <= b) {
        double v = sin(AVM_PI * (p - a) / (b - a));
        q += amp[k] * (v > 0 ? pow(v, s->sinus_exponent[k]) : 0.0);
      }
    }
    for (int m = 0; m <= 8; ++m) {
      double w = (m == 0 ? 1.0 : 2.0) / N;
      s->lobe_cos[m] += w * q * cos(m * phi);
      s->lobe_sin[m] += w * q * sin(m * phi);
    }
  }
}

/* Wall radius on a grid over each sinus between the hinge plane and the mean commissure height
 * (3 x (PHI_SAMPLES + 1) x (Z_SAMPLES + 1) values). */
static void sinus_grid(const AvmSynthShape2* s, double* r) {
  double hc = (s->commissure_height[0] + s->commissure_height[1] + s->commissure_height[2]) / 3.0;
  for (int k = 0, n = 0; k < 3; ++k) {
    double a, b;
    avm_synth2_sinus_span(s, k, &a, &b);
    for (int i = 0; i <= PHI_SAMPLES; ++i)
      for (int j = 0; j <= Z_SAMPLES; ++j) r[n++] = avm_synth2_wall_radius(s, a + (b - a) * i / PHI_SAMPLES, hc * j / Z_SAMPLES);
  }
}

/* Scale the lobes so that the sinus diameter about the valve axis (mean over the sinuses of twice
 * the largest wall radius between the hinge plane and the mean commissure height) is
 * sinus_ratio x the annulus diameter. The radius is linear in the scale, so the grid is
 * evaluated twice (scale 0 and 1) and the scale found by bisection on the grid. */
static void scale_lobes(AvmSynthShape2* s, const double asym[3]) {
  enum { PER_SINUS = (PHI_SAMPLES + 1) * (Z_SAMPLES + 1) };
  double r0[3 * PER_SINUS], r1[3 * PER_SINUS];
  double amp[3];
  for (int k = 0; k < 3; ++k) amp[k] = 1.0 + asym[k];
  fit_lobes(s, amp);
  double unit_cos[9], unit_sin[9];
  memcpy(unit_cos, s->lobe_cos, sizeof unit_cos);
  memcpy(unit_sin, s->lobe_sin, sizeof unit_sin);
  sinus_grid(s, r1);
  memset(s->lobe_cos, 0, sizeof s->lobe_cos);
  memset(s->lobe_sin, 0, sizeof s->lobe_sin);
  sinus_grid(s, r0);
  double target = s->sinus_ratio * 2.0 * s->annulus_radius, lo = 0.0, hi = 2.0 * s->annulus_radius;
  for (int iter = 0; iter < 50; ++iter) {
    double base = 0.5 * (lo + hi), diameter = 0;
    for (int k = 0; k < 3; ++k) {
      double best = 0;
      for (int n = k * PER_SINUS; n < (k + 1) * PER_SINUS; ++n) best = fmax(best, r0[n] + base * (r1[n] - r0[n]));
      diameter += 2.0 * best / 3.0;
    }
    if (diameter < target)
      lo = base;
    else
      hi = base;
  }
  double base = 0.5 * (lo + hi);
  for (int m = 0; m <= 8; ++m) {
    s->lobe_cos[m] = base * unit_cos[m];
    s->lobe_sin[m] = base * unit_sin[m];
  }
  for (int k = 0; k < 3; ++k) s->sinus_amplitude[k] = base * amp[k];
}

static double free_edge_length(const AvmSynthShape2* s, int k) {
  double prev[3], cur[3], len = 0;
  avm_synth2_free_edge_raw(s, k, 0.0, prev);
  for (int i = 1; i <= 512; ++i) {
    avm_synth2_free_edge_raw(s, k, i / 512.0, cur);
    len += avm_dist3(prev, cur);
    memcpy(prev, cur, sizeof prev);
  }
  return len;
}

static double free_edge_ratio(const AvmSynthShape2* s) {
  double lo = INFINITY, hi = 0;
  for (int k = 0; k < 3; ++k) {
    double l = free_edge_length(s, k);
    lo = fmin(lo, l);
    hi = fmax(hi, l);
  }
  return hi / lo;
}

/* Leaflet sizes: the coaptation centre, separations and slacks are redrawn until the free-edge
 * lengths differ by at most 20 % (then, failing that, the symmetric choice). */
static void sample_free_edges(AvmRng* rng, AvmSynthShape2* s) {
  for (int tries = 0; tries < 40; ++tries) {
    double r = avm_rng_range(rng, 0.0, 0.08 * s->annulus_radius), a = avm_rng_range(rng, 0.0, 2.0 * AVM_PI);
    s->triple_point[0] = r * cos(a);
    s->triple_point[1] = r * sin(a);
    for (int k = 0; k < 3; ++k) {
      s->coaptation_depth[k] = avm_rng_range(rng, 2.0, 6.0);
      s->leaflet_separation[k] = avm_rng_range(rng, 0.4, 1.0);
      s->free_edge_slack[k] = avm_rng_range(rng, 0.0, 0.15 * s->annulus_radius);
    }
    if (free_edge_ratio(s) <= 1.2) return;
  }
  s->triple_point[0] = s->triple_point[1] = 0.0;
  for (int k = 0; k < 3; ++k) s->free_edge_slack[k] = 0.0;
}

/* Whether every leaflet point away from the attachment line lies inside the wall (at least
 * 0.01 mm inside it at its angle and height; next to the commissures leaflets hug the wall). */
static int leaflets_inside_wall(const AvmSynthCase* c) {
  AvmSynthGeometry g;
  avm_synth_geometry_init(c, &g);
  for (int k = 0; k < 3; ++k)
    for (int i = 1; i < 32; ++i)
      for (int j = 2; j <= 16; ++j) {
        double p[3];
        avm_synth_geom_leaflet_point(&g, k, i / 32.0, j / 16.0, p);
        double r = hypot(p[0], p[1]);
        if (!(r < avm_synth2_wall_radius(&c->shape2, atan2(p[1], p[0]), p[2]) - 0.01)) return 0;
      }
  return 1;
}

static void sample_shape2_once(AvmRng* rng, AvmSynthCase* c) {
  AvmSynthShape2* s = &c->shape2;
  double da = c->male ? avm_rng_range(rng, 20.0, 30.0) : avm_rng_range(rng, 18.0, 27.0);
  s->annulus_radius = 0.5 * da;
  s->ellipticity = avm_rng_range(rng, 0.0, 0.08);
  s->ellipse_angle = avm_rng_range(rng, 0.0, AVM_PI);
  s->lvot_radius_ratio = avm_rng_range(rng, 0.9, 1.05);
  double stj_ratio = avm_rng_range(rng, 0.85, 1.2);
  s->stj_radius = stj_ratio * s->annulus_radius;
  s->sinus_ratio = avm_rng_range(rng, fmax(1.15, stj_ratio + 0.08), 1.5);
  s->root_height = avm_rng_range(rng, 14.0, 24.0);
  s->inflow_depth = avm_rng_uniform(rng) < 0.2 ? 0.0 : avm_rng_range(rng, 0.0, 10.0);
  s->outflow_extension = avm_rng_range(rng, 1.0, 8.0);
  s->aorta_taper = avm_rng_range(rng, 0.0, 0.08);
  s->sinus_peak_fraction = avm_rng_range(rng, 0.35, 0.55);
  for (int k = 0; k < 3; ++k) {
    s->commissure_angle[k] = AVM_PI / 2.0 + (2.0 * AVM_PI / 3.0) * k + avm_rng_range(rng, -10.0, 10.0) / AVM_DEG;
    s->commissure_height[k] = avm_rng_range(rng, 0.9, 1.0) * s->root_height;
    s->hinge_height[k] = avm_rng_range(rng, -1.0, 1.0);
    s->hinge_angle_fraction[k] = avm_rng_range(rng, 0.42, 0.58);
    s->scallop_sharpness[k] = log_uniform(rng, 0.4, 3.0);
    s->sinus_exponent[k] = avm_rng_range(rng, 1.2, 3.0);
  }
  double asym[3];
  for (int k = 0; k < 3; ++k) asym[k] = avm_rng_range(rng, -0.3, 0.3);
  scale_lobes(s, asym);
  s->opening = avm_rng_uniform(rng) < 0.55 ? avm_rng_range(rng, 0.0, 0.1) : avm_rng_range(rng, 0.5, 1.0);
  s->open_radius_fraction = avm_rng_range(rng, 0.6, 0.85);
  sample_free_edges(rng, s);
  for (int k = 0; k < 3; ++k) {
    s->belly_depth[k] = avm_rng_range(rng, 0.0, 5.0);
    s->belly_exponent_s[k] = avm_rng_range(rng, 1.0, 2.0);
    s->belly_exponent_t[k] = avm_rng_range(rng, 1.0, 2.0);
    s->belly_skew[k] = avm_rng_range(rng, -0.5, 0.5);
    s->belly_tilt[k] = avm_rng_range(rng, -0.25, 0.35);
  }
  /* A belly that would push a leaflet through the wall is made shallower (by construction, no draw). */
  for (int tries = 0; tries < 12 && !leaflets_inside_wall(c); ++tries)
    for (int k = 0; k < 3; ++k) s->belly_depth[k] *= 0.75;
  s->leaflet_thickness = avm_rng_range(rng, 0.3, 0.8);
  s->wall_thickness = avm_rng_range(rng, 1.2, 2.5);
}

/* The shape is drawn again (from the continuing stream) until its free-edge lengths differ by at
 * most 20 % (open valves' free edges follow the uneven sinus spans, which the slack cannot
 * compensate); the last draw is kept after 30 tries. */
static void sample_shape2(AvmRng* rng, AvmSynthCase* c) {
  for (int tries = 0; tries < 30; ++tries) {
    sample_shape2_once(rng, c);
    if (free_edge_ratio(&c->shape2) <= 1.2) return;
  }
}

/* Round to a multiple of step (a power of two): the value then survives NIfTI's float32 header. */
static double round_to(double v, double step) { return step * floor(v / step + 0.5); }

/* CT grid: in-plane 0.3..1.0 mm, slices 0.5..1.25 mm (anisotropic), a field of view of
 * 90..120 mm across and 80..100 mm along z, axial with an arbitrary origin. */
static void sample_ct_geometry2(AvmRng* rng, AvmSynthCase* c) {
  double in_plane = round_to(avm_rng_range(rng, 0.3, 1.0), 1.0 / 512.0);
  double slice = round_to(avm_rng_range(rng, 0.5, 1.25), 1.0 / 512.0);
  double fov_xy = avm_rng_range(rng, 90.0, 120.0), fov_z = avm_rng_range(rng, 80.0, 100.0);
  c->ct_spacing[0] = c->ct_spacing[1] = in_plane;
  c->ct_spacing[2] = slice;
  c->ct_dims[0] = c->ct_dims[1] = (int32_t)floor(fov_xy / in_plane + 0.5);
  c->ct_dims[2] = (int32_t)floor(fov_z / slice + 0.5);
  c->ct_origin[0] = round_to(avm_rng_range(rng, -150.0, -50.0), 1.0 / 64.0);
  c->ct_origin[1] = round_to(avm_rng_range(rng, -220.0, -120.0), 1.0 / 64.0);
  c->ct_origin[2] = round_to(avm_rng_range(rng, -400.0, -100.0), 1.0 / 64.0);
  for (int i = 0; i < 9; ++i) c->ct_direction[i] = (i % 4 == 0) ? 1.0 : 0.0;
}

/* The valve (its wall's mid height on the axis) at least its bounding radius + 2 mm, and at least
 * 25 mm, inside every face of the CT. */
static void sample_pose2(AvmRng* rng, AvmSynthCase* c) {
  const AvmSynthShape2* s = &c->shape2;
  double z0 = avm_synth2_wall_z0(s), z1 = avm_synth2_wall_z1(s), r_max = 0;
  for (int i = 0; i < 96; ++i)
    for (int j = 0; j <= 32; ++j) r_max = fmax(r_max, avm_synth2_wall_radius(s, 2.0 * AVM_PI * i / 96, z0 + (z1 - z0) * j / 32));
  double half = 0.5 * (z1 - z0), radius = r_max + s->wall_thickness + 1.0;
  double margin = fmax(25.0, sqrt(half * half + radius * radius) + 2.0);
  avm_synth_sample_pose(rng, c, 0.5 * (z0 + z1), margin);
}

/* Coronary arteries as in family 1 (the left main from sinus 0, the right coronary artery from
 * sinus 2, near mid-sinus): they tell the cusps apart in the image. Heights are fractions of the
 * root height. */
static void sample_coronaries2(AvmRng* rng, AvmSynthCase* c) {
  static const int sinus_of[AVM_SYNTH_CORONARY_COUNT] = {0, 2};
  static const double diameter_lo[AVM_SYNTH_CORONARY_COUNT] = {3.5, 3.0}, diameter_hi[AVM_SYNTH_CORONARY_COUNT] = {5.0, 4.5};
  for (int i = 0; i < AVM_SYNTH_CORONARY_COUNT; ++i) {
    AvmSynthCoronary* a = &c->coronary[i];
    double lo, hi;
    avm_synth2_sinus_span(&c->shape2, sinus_of[i], &lo, &hi);
    a->sinus = sinus_of[i];
    a->phi_deg = fmod((0.5 * (lo + hi) + avm_rng_range(rng, -0.15, 0.15) * (hi - lo)) * AVM_DEG + 720.0, 360.0);
    a->height_fraction = avm_rng_range(rng, 0.5, 0.8);
    a->diameter_mm = avm_rng_range(rng, diameter_lo[i], diameter_hi[i]);
    a->rise_deg = avm_rng_range(rng, -10.0, 35.0);
    a->length_mm = avm_rng_range(rng, 10.0, 25.0);
  }
}

/* Family 2's CT appearance (AvmSynthCt2 and the shared fields): blood 200..600 HU, wall and
 * leaflets 60..120 HU, noise SD 10..60 HU (partly correlated), blur 0.3..1.2 mm, calcium spots
 * of 500..2000 HU on the leaflets or the annulus in 40 % of the cases, a neighbouring chamber. */
static void sample_ct_contents2(AvmRng* rng, AvmSynthCase* c) {
  c->hu_blood = avm_rng_range(rng, 200.0, 600.0);
  c->hu_wall = avm_rng_range(rng, 60.0, 120.0);
  c->hu_leaflet = avm_rng_range(rng, 60.0, 120.0);
  c->hu_myocardium = avm_rng_range(rng, 60.0, 120.0);
  c->hu_fat = avm_rng_range(rng, -120.0, -60.0);
  c->noise_sd_hu = avm_rng_range(rng, 10.0, 60.0);
  c->blur_sigma_mm = avm_rng_range(rng, 0.3, 1.2);
  c->myocardium_thickness_mm = avm_rng_range(rng, 7.0, 13.0);
  AvmSynthCt2* e = &c->ct2;
  e->blood_gradient = avm_rng_range(rng, -0.2, 0.2);
  e->hu_tissue = avm_rng_range(rng, 20.0, 60.0);
  e->fat_layer_mm = avm_rng_range(rng, 2.0, 8.0);
  e->chamber_hu = avm_rng_range(rng, 0.6, 1.0) * c->hu_blood;
  e->correlated_noise = avm_rng_range(rng, 0.0, 0.6);
  e->noise_correlation_mm = avm_rng_range(rng, 0.4, 1.0);
  for (int d = 0; d < 3; ++d) e->chamber_radii_mm[d] = avm_rng_range(rng, 12.0, 22.0);
  /* the chamber: posterior (+P in LPS) of the root at mid-root height, clear of the wall */
  AvmSynthGeometry g;
  avm_synth_geometry_init(c, &g);
  double r_max = 0, centre_v[3] = {0, 0, 0.4 * c->shape2.root_height}, centre[3];
  for (int i = 0; i < 64; ++i) r_max = fmax(r_max, avm_synth2_wall_radius(&c->shape2, 2.0 * AVM_PI * i / 64, centre_v[2]));
  avm_synth_valve_to_lps(c, centre_v, centre);
  double gap = r_max + c->shape2.wall_thickness + e->fat_layer_mm + avm_rng_range(rng, 1.0, 5.0);
  e->chamber_centre_lps[0] = centre[0] + avm_rng_range(rng, -6.0, 6.0);
  e->chamber_centre_lps[1] = centre[1] + gap + e->chamber_radii_mm[1];
  e->chamber_centre_lps[2] = centre[2] + avm_rng_range(rng, -8.0, 4.0);
  c->calcium_count = avm_rng_uniform(rng) < 0.4 ? avm_rng_int(rng, 1, AVM_SYNTH_MAX_CALCIUM) : 0;
  for (int i = 0; i < c->calcium_count; ++i) {
    AvmSynthCalcium* n = &c->calcium[i];
    int annulus = avm_rng_uniform(rng) < 0.4;
    n->leaflet = avm_rng_int(rng, 0, 2);
    n->s = avm_rng_range(rng, annulus ? 0.3 : 0.15, annulus ? 0.7 : 0.85);
    n->t = annulus ? 0.0 : avm_rng_range(rng, 0.05, 0.5);
    n->radius_mm = avm_rng_range(rng, 0.6, 2.0);
    n->hu = avm_rng_range(rng, 500.0, 2000.0);
    double p[3];
    avm_synth_geom_leaflet_point(&g, n->leaflet, n->s, n->t, p);
    avm_synth_valve_to_lps(c, p, n->centre_lps);
  }
  sample_coronaries2(rng, c);
}

void avm_synth2_sample_case(uint64_t seed, int case_index, AvmSynthCase* c) {
  memset(c, 0, sizeof *c);
  c->seed = seed;
  c->case_index = case_index;
  c->family = 2;
  AvmRng rng;
  avm_rng_init(&rng, seed, (uint64_t)case_index, AVM_STREAM_PARAMETERS_FAMILY2);
  c->male = avm_rng_uniform(&rng) < 0.5;
  double mesher_draw = avm_rng_uniform(&rng);
  c->mesher = mesher_draw < 0.5 ? AVM_SYNTH_MESHER_DELAUNAY : AVM_SYNTH_MESHER_SEGMENTATION;
  sample_shape2(&rng, c);
  c->annulus_diameter_mm = 2.0 * c->shape2.annulus_radius;
  c->sinus_diameter_mm = c->shape2.sinus_ratio * c->annulus_diameter_mm;
  c->stj_diameter_mm = 2.0 * c->shape2.stj_radius;
  for (int k = 0; k < AVM_COMPONENT_COUNT; ++k) c->density_factor[k] = avm_rng_range(&rng, 3.0, 5.0);
  sample_ct_geometry2(&rng, c);
  sample_pose2(&rng, c);
  sample_ct_contents2(&rng, c);
}
