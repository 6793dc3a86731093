/* Synthetic cohort: the clean valve of a case, whichever family made it (family 1:
 * avm_valve_shape.h; family 2: avm_synth_family2.c). */
#include "avm_synth_internal.h"

#include <math.h>
#include <string.h>

#include "avm_internal.h"

void avm_synth_geometry_init(const AvmSynthCase* c, AvmSynthGeometry* g) {
  memset(g, 0, sizeof *g);
  if (c->family == 2) {
    g->family = 2;
    g->shape2 = &c->shape2;
    g->wall_z0 = avm_synth2_wall_z0(&c->shape2);
    g->wall_z1 = avm_synth2_wall_z1(&c->shape2);
    for (int k = 0; k < 3; ++k) avm_synth2_free_edge_table(&c->shape2, k, g->fe_u[k]);
  } else {
    g->family = 1;
    g->shape = &c->shape;
    g->wall_z0 = -c->shape.lvot_length;
    g->wall_z1 = c->shape.commissure_height + c->shape.aorta_length;
  }
}

static int in_range(double v, double lo, double hi) { return isfinite(v) && v >= lo && v <= hi; }

/* Family 2's parameters inside the bounds its formulas stay meaningful in (wider than the
 * sampler's ranges, so hand-made shapes may explore). */
static AvmStatus validate2(AvmContext* ctx, const AvmSynthShape2* s) {
  if (!in_range(s->annulus_radius, 5, 30) || !in_range(s->stj_radius, 5, 40) || !in_range(s->root_height, 5, 40) ||
      !in_range(s->inflow_depth, 0, 40) || !in_range(s->outflow_extension, 0, 60) ||
      !in_range(s->sinus_peak_fraction, 0.1, 0.9) || !in_range(s->lvot_radius_ratio, 0.5, 2) ||
      !in_range(s->ellipticity, 0, 0.5) || !in_range(s->aorta_taper, -0.5, 0.5) || !in_range(s->opening, 0, 1) ||
      !in_range(s->open_radius_fraction, 0.1, 1) || !in_range(s->leaflet_thickness, 0.05, 3) ||
      !in_range(s->wall_thickness, 0.1, 6))
    return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "valve shape (family 2): radii, heights or fractions out of range");
  for (int m = 0; m <= 8; ++m)
    if (!in_range(s->lobe_cos[m], -30, 30) || !in_range(s->lobe_sin[m], -30, 30))
      return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "valve shape (family 2): lobe coefficient %d out of range", m);
  for (int k = 0; k < 3; ++k) {
    double a, b;
    avm_synth2_sinus_span(s, k, &a, &b);
    if (!(b - a > 0.35 * AVM_PI) || !(b - a < 1.2 * AVM_PI))
      return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "valve shape (family 2): sinus %d spans %g degrees; expected 63..216", k,
                      (b - a) * AVM_DEG);
    if (!in_range(s->commissure_height[k], 0.3 * s->root_height, 1.5 * s->root_height) ||
        !in_range(s->hinge_height[k], -0.3 * s->root_height, 0.3 * s->root_height) ||
        !in_range(s->hinge_angle_fraction[k], 0.3, 0.7) || !in_range(s->scallop_sharpness[k], 0.1, 10) ||
        !in_range(s->coaptation_depth[k], 0, 15) || !in_range(s->leaflet_separation[k], 0, 5) ||
        !in_range(s->free_edge_slack[k], 0, 10) || !in_range(s->belly_depth[k], 0, 10) ||
        !in_range(s->belly_exponent_s[k], 0.5, 5) || !in_range(s->belly_exponent_t[k], 0.5, 5) ||
        !in_range(s->belly_skew[k], -0.9, 0.9) || !in_range(s->belly_tilt[k], -1, 1))
      return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "valve shape (family 2): leaflet %d parameters out of range", k);
  }
  return AVM_OK;
}

AvmStatus avm_synth_geometry_validate(AvmContext* ctx, const AvmSynthCase* c) {
  if (!c) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "synth: NULL case");
  return c->family == 2 ? validate2(ctx, &c->shape2) : avm_valve_shape_validate(ctx, &c->shape);
}

double avm_synth_geom_wall_radius(const AvmSynthGeometry* g, double phi, double z) {
  return g->family == 2 ? avm_synth2_wall_radius(g->shape2, phi, z) : avm_valve_wall_radius(g->shape, phi, z);
}

void avm_synth_geom_wall_point(const AvmSynthGeometry* g, double phi, double z, double xyz[3]) {
  if (g->family == 2)
    avm_synth2_wall_point(g->shape2, phi, z, xyz);
  else
    avm_valve_wall_point(g->shape, phi, z, xyz);
}

void avm_synth_geom_leaflet_point(const AvmSynthGeometry* g, int k, double s, double t, double xyz[3]) {
  if (g->family == 2)
    avm_synth2_leaflet_point(g->shape2, g->fe_u[k], k, s, t, xyz);
  else
    avm_valve_leaflet_point(g->shape, k, s, t, xyz);
}

void avm_synth_geom_hinge_point(const AvmSynthGeometry* g, int k, double xyz[3]) {
  if (g->family == 2)
    avm_synth2_attachment_point(g->shape2, k, 0.5, xyz);
  else
    avm_valve_hinge_point(g->shape, k, xyz);
}

void avm_synth_geom_commissure_point(const AvmSynthGeometry* g, int k, double xyz[3]) {
  if (g->family == 2)
    avm_synth2_wall_point(g->shape2, g->shape2->commissure_angle[k], g->shape2->commissure_height[k], xyz);
  else
    avm_valve_commissure_point(g->shape, k, xyz);
}

void avm_synth_geom_sinus_span(const AvmSynthGeometry* g, int k, double* phi_start, double* phi_end) {
  if (g->family == 2)
    avm_synth2_sinus_span(g->shape2, k, phi_start, phi_end);
  else
    avm_valve_sinus_span(g->shape, k, phi_start, phi_end);
}

void avm_synth_coronary_tube(const AvmSynthCoronary* a, double phi, double rise, double z, double wall_radius,
                             double wall, AvmSynthTube* tube) {
  tube->start[0] = tube->start[1] = 0.0;
  tube->start[2] = z;
  tube->dir[0] = cos(phi) * cos(rise);
  tube->dir[1] = sin(phi) * cos(rise);
  tube->dir[2] = sin(rise);
  tube->length = wall_radius + wall + a->length_mm;
  tube->radius = 0.5 * a->diameter_mm;
}

int avm_synth_in_tubes(const AvmSynthTube* tubes, int n, const double v[3]) {
  for (int i = 0; i < n; ++i) {
    const AvmSynthTube* c = &tubes[i];
    double d[3];
    avm_sub3(v, c->start, d);
    const double t = avm_dot3(d, c->dir);
    if (t < 0 || t > c->length) continue;
    if (avm_dot3(d, d) - t * t < c->radius * c->radius) return 1;
  }
  return 0;
}
