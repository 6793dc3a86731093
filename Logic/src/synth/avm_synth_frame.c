/* Synthetic cohort: a case's pose, the map between its valve frame and patient LPS. */
#include "avm_synth_internal.h"

#include <math.h>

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


/* Pose, anatomically oriented as in a cardiac CT: the root's axis (ventricle -> aorta) tilted
 * 20..50 degrees from +z towards patient right-anterior (azimuth 225 +- 30 degrees in LPS), and the
 * cusps in their usual places (sinus 0 left coronary: left-posterior; sinus 1 non-coronary:
 * right-posterior; sinus 2 right coronary: anterior) within +-20 degrees: twist = -azimuth + delta
 * makes Rz(az) Ry(tilt) Rz(twist) a pure tilt plus a small in-plane turn. A uniformly random
 * twist would make the cusps' identity invisible in the image (a network could only learn their
 * rotational average). Both families use it. */
void avm_synth_sample_pose(AvmRng* rng, AvmSynthCase* c, double centre_z, double margin) {
  c->tilt_deg = avm_rng_range(rng, 20.0, 50.0);
  c->azimuth_deg = avm_rng_range(rng, 195.0, 255.0);
  c->twist_deg = fmod(360.0 - c->azimuth_deg + avm_rng_range(rng, -20.0, 20.0), 360.0);
  pose_rotation(c->tilt_deg * AVM_SYNTH_PI / 180.0, c->azimuth_deg * AVM_SYNTH_PI / 180.0,
                c->twist_deg * AVM_SYNTH_PI / 180.0, c->rotation);
  double centre_valve[3] = {0, 0, centre_z};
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

void avm_synth_valve_to_lps(const AvmSynthCase* c, const double v[3], double lps[3]) {
  for (int i = 0; i < 3; ++i)
    lps[i] = c->rotation[3 * i] * v[0] + c->rotation[3 * i + 1] * v[1] + c->rotation[3 * i + 2] * v[2] + c->translation[i];
}

void avm_synth_lps_to_valve(const AvmSynthCase* c, const double lps[3], double v[3]) {
  double d[3] = {lps[0] - c->translation[0], lps[1] - c->translation[1], lps[2] - c->translation[2]};
  for (int j = 0; j < 3; ++j) v[j] = c->rotation[j] * d[0] + c->rotation[3 + j] * d[1] + c->rotation[6 + j] * d[2];
}

