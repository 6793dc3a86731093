/* The parametric aortic root and valve (see avm_valve_shape.h for the formulas). */
#include "avm/avm_valve_shape.h"

#include <math.h>

#include "avm_vec3.h"

void avm_valve_shape_default(AvmValveShape* s) {
  s->annulus_radius = 12.2; /* annulus diameter 24.4 mm (Davis 2014, men) */
  s->stj_radius = 12.5;     /* STJ 25.0 mm */
  s->sinus_bulge = 3.9;     /* sinus diameter ~32.4 mm at mid-height */
  s->commissure_height = 15.0;
  for (int k = 0; k < 3; ++k) {
    s->hinge_offset[k] = 0.0;
    s->commissure_angle[k] = AVM_PI / 2.0 + (2.0 * AVM_PI / 3.0) * k;
  }
  s->crown_exponent = 1.25;
  s->lvot_length = 5.0;
  s->aorta_length = 5.0;
  s->opening = 0.0;
  s->coaptation_depth = 3.0;
  s->belly_sag = 3.0;
  s->leaflet_thickness = 0.4; /* Hosny 2018 */
  s->wall_thickness = 1.8;
}

static int in_range(double v, double lo, double hi) { return isfinite(v) && v >= lo && v <= hi; }

AvmStatus avm_valve_shape_validate(AvmContext* ctx, const AvmValveShape* s) {
  if (!s) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "valve shape: NULL");
  if (!in_range(s->annulus_radius, 5, 30) || !in_range(s->stj_radius, 5, 30) || !in_range(s->sinus_bulge, 0, 15))
    return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "valve shape: radii out of range (annulus %g, STJ %g, bulge %g mm)",
                    s->annulus_radius, s->stj_radius, s->sinus_bulge);
  if (!in_range(s->commissure_height, 5, 40) || !in_range(s->crown_exponent, 1.0, 4.0))
    return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "valve shape: commissure height %g mm or crown exponent %g out of range",
                    s->commissure_height, s->crown_exponent);
  for (int k = 0; k < 3; ++k) {
    if (!in_range(s->hinge_offset[k], -0.4 * s->commissure_height, 0.4 * s->commissure_height))
      return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "valve shape: hinge offset %d = %g mm out of range", k, s->hinge_offset[k]);
    double a, b;
    avm_valve_sinus_span(s, k, &a, &b);
    if (!(b - a > 0.35 * AVM_PI) || !(b - a < 1.2 * AVM_PI))
      return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "valve shape: sinus %d spans %g degrees; expected 63..216", k,
                      (b - a) * 180 / AVM_PI);
  }
  if (!in_range(s->lvot_length, 0.5, 40) || !in_range(s->aorta_length, 0.5, 60) || !in_range(s->opening, 0, 1) ||
      !in_range(s->coaptation_depth, 0, 15) || !in_range(s->belly_sag, -10, 10) ||
      !in_range(s->leaflet_thickness, 0.05, 3) || !in_range(s->wall_thickness, 0.1, 6))
    return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "valve shape: lengths, opening or thicknesses out of range");
  return AVM_OK;
}

static double wrap_angle(double a) {
  a = fmod(a, 2.0 * AVM_PI);
  return a < 0 ? a + 2.0 * AVM_PI : a;
}

void avm_valve_sinus_span(const AvmValveShape* s, int k, double* start, double* end) {
  double a = wrap_angle(s->commissure_angle[(k + 2) % 3]);
  double b = wrap_angle(s->commissure_angle[k]);
  if (b <= a) b += 2.0 * AVM_PI;
  *start = a;
  *end = b;
}

double avm_valve_local_phi(const AvmValveShape* s, double phi, int* sinus) {
  for (int k = 0; k < 3; ++k) {
    double a, b;
    avm_valve_sinus_span(s, k, &a, &b);
    double p = wrap_angle(phi);
    if (p < a) p += 2.0 * AVM_PI;
    if (p <= b) {
      if (sinus) *sinus = k;
      return 2.0 * (p - a) / (b - a) - 1.0;
    }
  }
  if (sinus) *sinus = 0;
  return 1.0; /* only reached through rounding at a commissure */
}

double avm_valve_crown_z(const AvmValveShape* s, double phi) {
  int k;
  double local = avm_valve_local_phi(s, phi, &k);
  double h = s->hinge_offset[k];
  return h + (s->commissure_height - h) * pow(fabs(local), s->crown_exponent);
}

double avm_valve_wall_radius(const AvmValveShape* s, double phi, double z) {
  double f = z / s->commissure_height;
  if (f < 0) f = 0;
  if (f > 1) f = 1;
  double base = s->annulus_radius + (s->stj_radius - s->annulus_radius) * f;
  double local = avm_valve_local_phi(s, phi, NULL);
  double c = cos(0.5 * AVM_PI * local);
  return base + s->sinus_bulge * sin(AVM_PI * f) * c * c;
}

void avm_valve_wall_point(const AvmValveShape* s, double phi, double z, double xyz[3]) {
  double r = avm_valve_wall_radius(s, phi, z);
  xyz[0] = r * cos(phi);
  xyz[1] = r * sin(phi);
  xyz[2] = z;
}

void avm_valve_commissure_point(const AvmValveShape* s, int k, double xyz[3]) {
  avm_valve_wall_point(s, s->commissure_angle[k], s->commissure_height, xyz);
}

void avm_valve_hinge_point(const AvmValveShape* s, int k, double xyz[3]) {
  double a, b;
  avm_valve_sinus_span(s, k, &a, &b);
  double phi = 0.5 * (a + b);
  avm_valve_wall_point(s, phi, avm_valve_crown_z(s, phi), xyz);
}

/* Free edge of leaflet k at s: closed, two radial arms meeting near the axis (a small
 * offset towards the sinus keeps adjacent leaflets apart); open, an arc pulled towards
 * the wall. The two are blended by the opening parameter. */
static void free_edge_point(const AvmValveShape* s, int k, double u, double xyz[3]) {
  double a, b;
  avm_valve_sinus_span(s, k, &a, &b);
  double mid = 0.5 * (a + b);
  double ca[3], cb[3];
  avm_valve_wall_point(s, a, s->commissure_height, ca);
  avm_valve_wall_point(s, b, s->commissure_height, cb);
  double centre[3] = {0.6 * cos(mid), 0.6 * sin(mid), s->commissure_height - s->coaptation_depth};
  double closed[3];
  double w = u <= 0.5 ? 2.0 * u : 2.0 * (1.0 - u);
  const double* c = u <= 0.5 ? ca : cb;
  for (int d = 0; d < 2; ++d) closed[d] = (1.0 - w) * c[d] + w * centre[d];
  closed[2] = s->commissure_height - s->coaptation_depth * sin(0.5 * AVM_PI * w);
  double phi = a + u * (b - a);
  double r_open = s->stj_radius * (1.0 - 0.3 * sin(AVM_PI * u));
  double open[3] = {r_open * cos(phi), r_open * sin(phi), s->commissure_height - 1.0 * sin(AVM_PI * u)};
  for (int d = 0; d < 3; ++d) xyz[d] = (1.0 - s->opening) * closed[d] + s->opening * open[d];
}

void avm_valve_leaflet_point(const AvmValveShape* s, int k, double u, double t, double xyz[3]) {
  double a, b;
  avm_valve_sinus_span(s, k, &a, &b);
  double phi = a + u * (b - a);
  double att[3], fe[3];
  avm_valve_wall_point(s, phi, avm_valve_crown_z(s, phi), att);
  free_edge_point(s, k, u, fe);
  double sag = s->belly_sag * (1.0 - 0.7 * s->opening) * sin(AVM_PI * t) * sin(AVM_PI * u);
  for (int d = 0; d < 3; ++d) xyz[d] = (1.0 - t) * att[d] + t * fe[d];
  xyz[2] -= sag;
}
