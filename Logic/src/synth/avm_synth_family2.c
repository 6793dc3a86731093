/* Synthetic cohort, family 2's shape: the root lofted through cross-sections whose radius is a
 * Fourier series in the angle with height-dependent coefficients, the leaflets lofted between a
 * U-shaped attachment line on that wall and an arc-length parametrised free edge. The formulas
 * are documented once, at AvmSynthShape2 in avm_synth.h. */
#include "avm_synth_internal.h"

#include <math.h>
#include <string.h>

static double wrap_angle(double a) {
  a = fmod(a, 2.0 * AVM_PI);
  return a < 0 ? a + 2.0 * AVM_PI : a;
}

/* sin(x)^p for the bumps; sin is clamped at 0 so that rounding at the ends never gives NaN. */
static double sin_pow(double x, double p) {
  double v = sin(x);
  return v > 0 ? pow(v, p) : 0.0;
}

void avm_synth2_sinus_span(const AvmSynthShape2* s, int k, double* start, double* end) {
  double a = wrap_angle(s->commissure_angle[(k + 2) % 3]);
  double b = wrap_angle(s->commissure_angle[k]);
  if (b <= a) b += 2.0 * AVM_PI;
  *start = a;
  *end = b;
}

/* R(z): annulus -> STJ by a smoothstep over the root, a smooth approach to the LVOT radius below
 * the hinge plane (defined for any z, so the wall extends analytically past its inflow rim). */
static double base_radius(const AvmSynthShape2* s, double z) {
  double H = s->root_height;
  if (z < 0) {
    double f = 1.0 - exp(-(z / 7.0) * (z / 7.0));
    return s->annulus_radius * (1.0 + (s->lvot_radius_ratio - 1.0) * f);
  }
  if (z > H) return s->stj_radius + s->aorta_taper * (z - H);
  double x = z / H;
  return s->annulus_radius + (s->stj_radius - s->annulus_radius) * x * x * (3.0 - 2.0 * x);
}

/* L(z / H): the sinus lobes' height envelope, C1 at the annulus and at the STJ. */
static double lobe_envelope(const AvmSynthShape2* s, double z) {
  double x = z / s->root_height;
  if (!(x > 0.0) || !(x < 1.0)) return 0.0;
  double g = log(0.5) / log(s->sinus_peak_fraction);
  double q = sin(AVM_PI * pow(x, g));
  return q * q;
}

static double lobe_profile(const AvmSynthShape2* s, double phi) {
  double sum = 0;
  for (int m = 0; m <= 8; ++m) sum += s->lobe_cos[m] * cos(m * phi) + s->lobe_sin[m] * sin(m * phi);
  return sum;
}

double avm_synth2_wall_radius(const AvmSynthShape2* s, double phi, double z) {
  double e = s->ellipticity * exp(-(z / (0.35 * s->root_height)) * (z / (0.35 * s->root_height)));
  return base_radius(s, z) * (1.0 + e * cos(2.0 * (phi - s->ellipse_angle))) + lobe_envelope(s, z) * lobe_profile(s, phi);
}

void avm_synth2_wall_point(const AvmSynthShape2* s, double phi, double z, double xyz[3]) {
  double r = avm_synth2_wall_radius(s, phi, z);
  xyz[0] = r * cos(phi);
  xyz[1] = r * sin(phi);
  xyz[2] = z;
}

double avm_synth2_wall_z0(const AvmSynthShape2* s) {
  double h = fmin(s->hinge_height[0], fmin(s->hinge_height[1], s->hinge_height[2]));
  return h - s->inflow_depth;
}

double avm_synth2_wall_z1(const AvmSynthShape2* s) { return s->root_height + s->outflow_extension; }

void avm_synth2_attachment_point(const AvmSynthShape2* s, int k, double sp, double xyz[3]) {
  double a, b;
  avm_synth2_sinus_span(s, k, &a, &b);
  double f = s->hinge_angle_fraction[k];
  double phi = a + (b - a) * (sp + (f - 0.5) * sin(AVM_PI * sp));
  double ha = s->commissure_height[(k + 2) % 3], hb = s->commissure_height[k], h = s->hinge_height[k];
  double zc = ha + (hb - ha) * sp;
  double z = h + (zc - h) * (1.0 - sin_pow(AVM_PI * sp, s->scallop_sharpness[k]));
  avm_synth2_wall_point(s, phi, z, xyz);
}

void avm_synth2_free_edge_raw(const AvmSynthShape2* s, int k, double u, double xyz[3]) {
  double a, b;
  avm_synth2_sinus_span(s, k, &a, &b);
  double mid = 0.5 * (a + b), ex = cos(mid), ey = sin(mid);
  double ha = s->commissure_height[(k + 2) % 3], hb = s->commissure_height[k];
  double ca[3], cb[3];
  avm_synth2_wall_point(s, a, ha, ca);
  avm_synth2_wall_point(s, b, hb, cb);
  /* closed: two arms from the commissures to the leaflet's coaptation centre, bowed towards its sinus */
  double centre[3] = {s->triple_point[0] + s->leaflet_separation[k] * ex, s->triple_point[1] + s->leaflet_separation[k] * ey,
                      fmin(ha, hb) - s->coaptation_depth[k]};
  double w = u <= 0.5 ? 2.0 * u : 2.0 * (1.0 - u);
  const double* c = u <= 0.5 ? ca : cb;
  double bow = s->free_edge_slack[k] * sin(AVM_PI * w);
  double closed[3] = {(1.0 - w) * c[0] + w * centre[0] + bow * ex, (1.0 - w) * c[1] + w * centre[1] + bow * ey,
                      c[2] + (centre[2] - c[2]) * sin(0.5 * AVM_PI * w)};
  /* open: an arc at a fraction of the wall radius, dipping a little between the commissures */
  double phi = a + u * (b - a);
  double z = ha + (hb - ha) * u - 0.25 * s->coaptation_depth[k] * sin(AVM_PI * u);
  double rho = 1.0 - (1.0 - s->open_radius_fraction) * sin_pow(AVM_PI * u, 0.6);
  double r = rho * avm_synth2_wall_radius(s, phi, z);
  double open[3] = {r * cos(phi), r * sin(phi), z};
  for (int d = 0; d < 3; ++d) xyz[d] = (1.0 - s->opening) * closed[d] + s->opening * open[d];
}

void avm_synth2_free_edge_table(const AvmSynthShape2* s, int k, double fe_u[AVM_SYNTH2_FE_TABLE + 1]) {
  enum { N = 2048 };
  static const int n = N;
  double len[N + 1], prev[3], cur[3];
  len[0] = 0;
  avm_synth2_free_edge_raw(s, k, 0.0, prev);
  for (int i = 1; i <= n; ++i) {
    avm_synth2_free_edge_raw(s, k, (double)i / n, cur);
    len[i] = len[i - 1] + avm_dist3(prev, cur);
    memcpy(prev, cur, sizeof prev);
  }
  int seg = 0;
  for (int i = 0; i <= AVM_SYNTH2_FE_TABLE; ++i) {
    double target = len[n] * i / AVM_SYNTH2_FE_TABLE;
    while (seg < n - 1 && len[seg + 1] < target) ++seg;
    double span = len[seg + 1] - len[seg];
    double f = span > 0 ? (target - len[seg]) / span : 0.0;
    fe_u[i] = (seg + (f < 0 ? 0 : (f > 1 ? 1 : f))) / n;
  }
  fe_u[0] = 0.0;
  fe_u[AVM_SYNTH2_FE_TABLE] = 1.0;
}

void avm_synth2_leaflet_point(const AvmSynthShape2* s, const double* fe_u, int k, double sp, double t, double xyz[3]) {
  double att[3], fe[3];
  avm_synth2_attachment_point(s, k, sp, att);
  double f = (sp < 0 ? 0 : (sp > 1 ? 1 : sp)) * AVM_SYNTH2_FE_TABLE;
  int i = (int)f;
  if (i >= AVM_SYNTH2_FE_TABLE) i = AVM_SYNTH2_FE_TABLE - 1;
  double u = fe_u[i] + (f - i) * (fe_u[i + 1] - fe_u[i]);
  avm_synth2_free_edge_raw(s, k, u, fe);
  double a, b;
  avm_synth2_sinus_span(s, k, &a, &b);
  double mid = 0.5 * (a + b), tau = s->belly_tilt[k];
  double dir[3] = {-sin(tau) * cos(mid), -sin(tau) * sin(mid), -cos(tau)};
  double tp = t + s->belly_skew[k] * t * (1.0 - t);
  double depth = s->belly_depth[k] * (1.0 - 0.6 * s->opening) * sin_pow(AVM_PI * sp, s->belly_exponent_s[k]) *
                 sin_pow(AVM_PI * tp, s->belly_exponent_t[k]);
  for (int d = 0; d < 3; ++d) xyz[d] = (1.0 - t) * att[d] + t * fe[d] + depth * dir[d];
}
