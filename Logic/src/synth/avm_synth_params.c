/* Synthetic cohort: family 1's case parameters (avm_valve_shape.h), and the family dispatch. */
#include "avm_synth_internal.h"

#include <math.h>
#include <string.h>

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

/* Pose (avm_synth_sample_pose): the valve centre (mid wall height on the axis) sits at a random place at least 25 mm (and at
 * least the valve's bounding radius + 2 mm) inside every face of the CT. */
static void sample_pose(AvmRng* rng, AvmSynthCase* c) {
  const AvmValveShape* s = &c->shape;
  double z0 = -s->lvot_length, z1 = s->commissure_height + s->aorta_length;
  double half = 0.5 * (z1 - z0), radius = 0.5 * c->sinus_diameter_mm + s->wall_thickness + 1.0;
  double margin = fmax(25.0, sqrt(half * half + radius * radius) + 2.0);
  avm_synth_sample_pose(rng, c, 0.5 * (z0 + z1), margin);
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

/* Intensities: contrast blood 300..350 HU (Kawaguchi et al., Circ J 2014 report 299 +- 45 and
 * 346 +- 24 HU), wall and leaflet 60..110, myocardium 79..104,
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
  c->family = 1;
  c->mesher = AVM_SYNTH_MESHER_DELAUNAY;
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

void avm_synth_sample_family_case(uint64_t seed, int family, int case_index, AvmSynthCase* c) {
  if (family == 2)
    avm_synth2_sample_case(seed, case_index, c);
  else
    avm_synth_sample_case(seed, case_index, c);
}

void avm_synth_sample_options_case(const AvmSynthOptions* o, int case_index, AvmSynthCase* c) {
  avm_synth_sample_family_case(o->seed, o->family, case_index, c);
  if (o->mesher == AVM_SYNTH_MESHER_DELAUNAY || o->mesher == AVM_SYNTH_MESHER_SEGMENTATION) c->mesher = o->mesher;
}
