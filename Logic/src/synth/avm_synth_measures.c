/* Synthetic cohort: family 1's derived measures (the truth of its clean shape), and the dispatch
 * to family 2's (avm_synth_measures2.c). */
#include "avm_synth_internal.h"

#include <math.h>
#include <string.h>

/* Arc length of leaflet k along s (t fixed) or along t (s fixed). */
static double leaflet_arc_length(const AvmValveShape* s, int k, int along_s, double fixed) {
  const int n = 1000;
  double prev[3], cur[3], len = 0;
  for (int i = 0; i <= n; ++i) {
    double a = (double)i / n;
    avm_valve_leaflet_point(s, k, along_s ? a : fixed, along_s ? fixed : a, cur);
    if (i > 0) len += avm_dist3(prev, cur);
    memcpy(prev, cur, sizeof prev);
  }
  return len;
}

/* Diameter of the circle through three points. */
double avm_synth_circumcircle_diameter(const double a[3], const double b[3], const double c[3]) {
  double la = avm_dist3(b, c), lb = avm_dist3(a, c), lc = avm_dist3(a, b);
  double u[3], v[3], n[3];
  avm_sub3(b, a, u);
  avm_sub3(c, a, v);
  avm_cross3(u, v, n);
  double area2 = avm_norm3(n);
  return area2 > 0 ? la * lb * lc / area2 : 0.0; /* 2R = abc / (2 * area) */
}

void avm_synth_measures(const AvmSynthCase* c, AvmSynthMeasures* m) {
  if (c->family == 2) {
    avm_synth2_measures(c, m);
    return;
  }
  const AvmValveShape* s = &c->shape;
  memset(m, 0, sizeof *m);
  double h[3][3], cm[3][3];
  for (int k = 0; k < 3; ++k) {
    avm_valve_hinge_point(s, k, h[k]);
    avm_valve_commissure_point(s, k, cm[k]);
  }
  m->annulus_diameter_mm = 2.0 * avm_valve_wall_radius(s, 0.0, 0.0);
  m->hinge_ring_diameter_mm = avm_synth_circumcircle_diameter(h[0], h[1], h[2]);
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
  avm_sub3(h[1], h[0], u);
  avm_sub3(h[2], h[0], v);
  avm_cross3(u, v, n);
  double len = avm_norm3(n);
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
  /* The fields avm_measure.h's definitions give on the exact geometry (as family 2's); the
   * family-1 fields above keep their values. */
  AvmSynthMeasures exact;
  avm_synth2_measures(c, &exact);
  m->annulus_area_mm2 = exact.annulus_area_mm2;
  m->annulus_perimeter_mm = exact.annulus_perimeter_mm;
  m->annulus_area_diameter_mm = exact.annulus_area_diameter_mm;
  m->annulus_perimeter_diameter_mm = exact.annulus_perimeter_diameter_mm;
  m->annulus_min_diameter_mm = exact.annulus_min_diameter_mm;
  m->annulus_max_diameter_mm = exact.annulus_max_diameter_mm;
  memcpy(m->sinus_diameters_mm, exact.sinus_diameters_mm, sizeof m->sinus_diameters_mm);
  memcpy(m->intercommissural_distance_mm, exact.intercommissural_distance_mm, sizeof m->intercommissural_distance_mm);
  m->closed = exact.closed;
}

