/* Valve measurements against meshes generated from avm_valve_shape with known parameters
 * (the truth is computed from the shape model itself, densely sampled), invariance under a
 * rigid motion, open versus closed coaptation, JSON output and errors. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "avm/avm_measure.h"
#include "avm/avm_synth.h"
#include "avm/avm_template.h"
#include "avm/avm_valve_shape.h"
#include "avm_test.h"
#include "avm_vec3.h"

#define PI 3.14159265358979323846

/* Tolerances (mm): contour diameters carry the mesh's discretisation of the shape model's
 * creases at the hinge plane and at the commissure level (the wall's radius profile has a
 * kink there; a wall column's straight segment across it overestimates the radius by up to
 * 0.06 mm: measured errors +0.05..+0.12 mm in diameter); lengths the chord error of 19 rows /
 * 69 columns (measured < 0.005 mm). */
#define TOL_DIAMETER 0.15
#define TOL_EXACT 1e-6
#define TOL_LENGTH 0.25

static double dist(const double* a, const double* b) {
  return sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) + (a[2] - b[2]) * (a[2] - b[2]));
}

static double leaflet_curve_length(const AvmValveShape* s, int k, int along_free_edge) {
  double len = 0, prev[3], cur[3];
  const int n = 4000;
  for (int i = 0; i <= n; ++i) {
    double u = (double)i / n;
    if (along_free_edge)
      avm_valve_leaflet_point(s, k, u, 1.0, cur);
    else
      avm_valve_leaflet_point(s, k, 0.5, u, cur);
    if (i) len += dist(prev, cur);
    memcpy(prev, cur, sizeof cur);
  }
  return len;
}

static double sinus_diameter_truth(const AvmValveShape* s) {
  double a, b, best = 0;
  avm_valve_sinus_span(s, 0, &a, &b);
  for (int i = 0; i <= 4000; ++i) {
    double r = avm_valve_wall_radius(s, 0.5 * (a + b), s->commissure_height * i / 4000.0);
    best = r > best ? r : best;
  }
  return 2 * best;
}

static void check_against_shape(const char* label, const AvmValveShape* s, int rigid_motion) {
  AvmContext* ctx = avm_context_create();
  AvmQuadMesh* mesh = NULL;
  AVM_CHECK_STATUS(avm_template_generate(ctx, NULL, s, &mesh), AVM_OK);
  if (!mesh) return;
  if (rigid_motion) { /* rotate 30 deg about (1, 1, 0)/sqrt2 and translate: measures must not change */
    size_t n = avm_quadmesh_point_count(mesh);
    double* x = (double*)malloc(3 * n * sizeof(double));
    memcpy(x, avm_quadmesh_points(mesh), 3 * n * sizeof(double));
    double ax[3] = {1 / sqrt(2.0), 1 / sqrt(2.0), 0}, c = cos(PI / 6), si = sin(PI / 6);
    for (size_t i = 0; i < n; ++i) {
      double* p = x + 3 * i;
      double d = ax[0] * p[0] + ax[1] * p[1] + ax[2] * p[2];
      double cr[3] = {ax[1] * p[2] - ax[2] * p[1], ax[2] * p[0] - ax[0] * p[2], ax[0] * p[1] - ax[1] * p[0]};
      double t[3];
      for (int k = 0; k < 3; ++k) t[k] = p[k] * c + cr[k] * si + ax[k] * d * (1 - c);
      p[0] = t[0] + 40.0;
      p[1] = t[1] - 120.0;
      p[2] = t[2] + 300.0;
    }
    AVM_CHECK_STATUS(avm_quadmesh_set_points(ctx, mesh, x), AVM_OK);
    free(x);
  }
  AvmValveMeasures m;
  AVM_CHECK_STATUS(avm_measure_valve(ctx, mesh, 0, &m), AVM_OK);
  char table[4096];
  avm_measure_format_table(&m, table, sizeof table);
  printf("%s:\n%s", label, table);
  double ann = 2 * s->annulus_radius, sinus = sinus_diameter_truth(s), stj = 2 * s->stj_radius;
  printf("  truth: annulus %.3f sinus %.3f STJ %.3f commissure height %.3f effective height %.3f\n", ann, sinus, stj,
         s->commissure_height, s->commissure_height - s->coaptation_depth);
  printf("  errors: annulus min %+.4f max %+.4f area %+.4f perimeter %+.4f sinus %+.4f STJ %+.4f\n",
         m.annulus_min_diameter - ann, m.annulus_max_diameter - ann, m.annulus_area_diameter - ann,
         m.annulus_perimeter_diameter - ann, m.sinus_diameter - sinus, m.stj_diameter - stj);
  AVM_CHECK_NEAR(m.annulus_min_diameter, ann, TOL_DIAMETER);
  AVM_CHECK_NEAR(m.annulus_max_diameter, ann, TOL_DIAMETER);
  AVM_CHECK_NEAR(m.annulus_area_diameter, ann, TOL_DIAMETER);
  AVM_CHECK_NEAR(m.annulus_perimeter_diameter, ann, TOL_DIAMETER);
  AVM_CHECK_NEAR(m.sinus_diameter, sinus, TOL_DIAMETER);
  AVM_CHECK_NEAR(m.stj_diameter, stj, TOL_DIAMETER);
  for (int k = 0; k < 3; ++k) {
    double ca[3], cb[3];
    avm_valve_commissure_point(s, k, ca);
    avm_valve_commissure_point(s, (k + 1) % 3, cb);
    AVM_CHECK_NEAR(m.commissure_height[k], s->commissure_height, TOL_EXACT);
    AVM_CHECK_NEAR(m.intercommissural_distance[k], dist(ca, cb), TOL_EXACT);
    AVM_CHECK_NEAR(m.effective_height[k], s->commissure_height - s->coaptation_depth * (1 - s->opening) -
                                              s->opening * 1.0, TOL_EXACT);
    double gh = leaflet_curve_length(s, k, 0), fe = leaflet_curve_length(s, k, 1);
    printf("  leaflet %d: geometric height %.3f (truth %.3f, %+.4f), free edge %.3f (truth %.3f, %+.4f)\n", k,
           m.geometric_height[k], gh, m.geometric_height[k] - gh, m.free_edge_length[k], fe, m.free_edge_length[k] - fe);
    AVM_CHECK_NEAR(m.geometric_height[k], gh, TOL_LENGTH);
    AVM_CHECK_NEAR(m.free_edge_length[k], fe, TOL_LENGTH);
  }
  for (int g = 0; g < AVM_MEASURE_ITEM_COUNT; ++g)
    if (g != AVM_MEASURE_COAPTATION) AVM_CHECK_MSG(!m.not_measurable[g][0], "%s: %s", label, m.not_measurable[g]);
  if (s->opening == 0.0) {
    AVM_CHECK(m.closed);
    AVM_CHECK(!m.not_measurable[AVM_MEASURE_COAPTATION][0]);
    for (int k = 0; k < 3; ++k) AVM_CHECK(m.coaptation_height[k] > 0.5);
  } else if (s->opening == 1.0) { /* open: coaptation is not measured, and says why */
    AVM_CHECK(!m.closed);
    AVM_CHECK_CONTAINS(m.not_measurable[AVM_MEASURE_COAPTATION], "open");
    for (int k = 0; k < 3; ++k) AVM_CHECK(isnan(m.coaptation_height[k]));
  }
  avm_quadmesh_destroy(mesh);
  avm_context_destroy(ctx);
}

/* Area- and perimeter-derived diameters of the exact wall section by the plane through the
 * hinges (the measure's annulus definition), from the shape model: 3600 angles, bisection in
 * z over [-10 mm, Hc] (below the inflow rim the model's radius formula continues the wall). */
static void hinge_plane_annulus_truth2(const AvmValveShape* s, double* area_d, double* perim_d) {
  double h[3][3], u[3], v[3], n[3];
  for (int k = 0; k < 3; ++k) avm_valve_hinge_point(s, k, h[k]);
  avm_sub3(h[1], h[0], u);
  avm_sub3(h[2], h[0], v);
  avm_cross3(u, v, n);
  const int N = 3600;
  double area2 = 0, perim = 0, prev[3] = {0, 0, 0}, first[3] = {0, 0, 0};
  for (int i = 0; i <= N; ++i) {
    double phi = 2 * PI * (i % N) / N, lo = -10.0, hi = s->commissure_height, p[3];
    for (int it = 0; it < 80; ++it) {
      double mid = 0.5 * (lo + hi);
      avm_valve_wall_point(s, phi, mid, p);
      double g = (p[0] - h[0][0]) * n[0] + (p[1] - h[0][1]) * n[1] + (p[2] - h[0][2]) * n[2];
      if ((g > 0) == (n[2] > 0)) hi = mid; else lo = mid;
    }
    avm_valve_wall_point(s, phi, 0.5 * (lo + hi), p);
    if (i == 0) memcpy(first, p, sizeof p);
    if (i > 0) { /* vector area of the fan from first: |sum (a x b)| / 2 projected on n */
      double a[3] = {prev[0] - first[0], prev[1] - first[1], prev[2] - first[2]};
      double b[3] = {p[0] - first[0], p[1] - first[1], p[2] - first[2]};
      double c[3] = {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
      area2 += (c[0] * n[0] + c[1] * n[1] + c[2] * n[2]) / sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
      perim += dist(prev, p);
    }
    memcpy(prev, p, sizeof p);
  }
  *area_d = 2 * sqrt(fabs(0.5 * area2) / PI);
  *perim_d = perim / PI;
}

static double hinge_plane_annulus_truth(const AvmValveShape* s) {
  double a, p;
  hinge_plane_annulus_truth2(s, &a, &p);
  return a;
}

/* Every measure other than the listed not-measurable groups is finite. */
static void check_finite_except(const AvmValveMeasures* m, unsigned not_measured_mask, const char* label) {
  for (int g = 0; g < AVM_MEASURE_ITEM_COUNT; ++g)
    AVM_CHECK_MSG((m->not_measurable[g][0] != 0) == ((not_measured_mask >> g) & 1u), "%s: group %s: '%s'", label,
                  avm_measure_item_name((AvmMeasureItem)g), m->not_measurable[g]);
  for (int k = 0; k < 3; ++k)
    AVM_CHECK(isfinite(m->commissure_height[k]) && isfinite(m->intercommissural_distance[k]) &&
              isfinite(m->geometric_height[k]) && isfinite(m->free_edge_length[k]) && isfinite(m->effective_height[k]));
  AVM_CHECK(isfinite(m->orifice_opening) && isfinite(m->orifice_area));
  AVM_CHECK(isfinite(m->annulus_area_diameter) == !((not_measured_mask >> AVM_MEASURE_ANNULUS) & 1u));
  AVM_CHECK(isfinite(m->sinus_diameter) == !((not_measured_mask >> AVM_MEASURE_SINUS) & 1u));
  AVM_CHECK(isfinite(m->stj_diameter) == !((not_measured_mask >> AVM_MEASURE_STJ) & 1u));
}

/* Cut the wall of a template generated in the valve frame at z = cut_z: below it (an inflow
 * rim that stops there) or above it (an outflow rim), every node on the far side moves to its
 * column's crossing of the plane, as a wall looks whose segmentation stopped there. Cutting
 * above keeps the attachment crown (and the commissures on it, whose plane the STJ is measured
 * in): a column whose crown lies above cut_z ends at its crown node. */
static void cut_wall(AvmQuadMesh* mesh, double cut_z, int below) {
  const AvmComponentGrid* w = avm_quadmesh_find_grid(mesh, AVM_COMPONENT_WALL);
  AvmTemplateParams tp;
  avm_template_params_default(&tp);
  const int32_t crown = tp.wall_rows_below;
  size_t n = avm_quadmesh_point_count(mesh);
  double* x = (double*)malloc(3 * n * sizeof(double));
  memcpy(x, avm_quadmesh_points(mesh), 3 * n * sizeof(double));
  for (int32_t i = 0; i < w->nu; ++i) {
    double* crown_node = x + 3 * (size_t)(w->first_node + crown * w->nu + i);
    double level = below ? cut_z : fmax(cut_z, crown_node[2]);
    double cross[3];
    memcpy(cross, crown_node, sizeof cross);
    for (int32_t j = below ? 0 : crown; j + 1 < w->nv; ++j) {
      const double* a = x + 3 * (size_t)(w->first_node + j * w->nu + i);
      const double* b = x + 3 * (size_t)(w->first_node + (j + 1) * w->nu + i);
      if ((a[2] - level) * (b[2] - level) <= 0 && a[2] != b[2]) {
        double t = (level - a[2]) / (b[2] - a[2]);
        for (int d = 0; d < 3; ++d) cross[d] = a[d] + t * (b[d] - a[d]);
        break;
      }
    }
    for (int32_t j = below ? 0 : crown + 1; j < w->nv; ++j) {
      double* p = x + 3 * (size_t)(w->first_node + j * w->nu + i);
      if (below ? p[2] < level : p[2] > level) memcpy(p, cross, sizeof cross);
    }
  }
  AvmContext* ctx = avm_context_create();
  AVM_CHECK_STATUS(avm_quadmesh_set_points(ctx, mesh, x), AVM_OK);
  avm_context_destroy(ctx);
  free(x);
}

/* Walls whose rims do not reach the measuring planes: the annulus is measured by continuing the
 * wall up to 2 mm past its rim, and reported not measurable beyond, while every other measure is
 * still computed. The exact truth continues the shape model's wall below z = 0 (a cylinder of
 * the annulus radius: the model has a crease there), so the continuation, which follows the
 * flaring sinus wall, reads narrow at mid-sinus: tolerance 0.2 mm + 0.5 x the cut height. */
static void test_rims(void) {
  AvmContext* ctx = avm_context_create();
  AvmValveShape s;
  avm_valve_shape_default(&s);
  double ann_area, ann_perim;
  hinge_plane_annulus_truth2(&s, &ann_area, &ann_perim);
  const double cuts[3] = {0.0, 0.5, 1.5};
  for (int c = 0; c < 3; ++c) {
    AvmQuadMesh* mesh = NULL;
    AVM_CHECK_STATUS(avm_template_generate(ctx, NULL, &s, &mesh), AVM_OK);
    cut_wall(mesh, cuts[c], 1);
    AvmValveMeasures m;
    AVM_CHECK_STATUS(avm_measure_valve(ctx, mesh, 0, &m), AVM_OK);
    printf("wall cut %.1f mm above the hinge plane: annulus area-derived %.3f (truth %.3f, %+.3f), perimeter-derived %.3f "
           "(truth %.3f, %+.3f), %d columns continued up to %.2f mm\n",
           cuts[c], m.annulus_area_diameter, ann_area, m.annulus_area_diameter - ann_area, m.annulus_perimeter_diameter,
           ann_perim, m.annulus_perimeter_diameter - ann_perim, m.annulus_extrapolated_columns, m.annulus_extrapolation);
    check_finite_except(&m, 0u, "cut wall");
    AVM_CHECK_NEAR(m.annulus_area_diameter, ann_area, 0.2 + 0.5 * cuts[c]);
    AVM_CHECK_NEAR(m.annulus_perimeter_diameter, ann_perim, 0.2 + 0.5 * cuts[c]);
    if (cuts[c] > 0) AVM_CHECK(m.annulus_extrapolated_columns > 0 && m.annulus_extrapolation <= cuts[c] * 1.5);
    avm_quadmesh_destroy(mesh);
  }
  /* 3 mm short of the plane: not measurable (the reason names the rim and the distance), the rest still is. */
  AvmQuadMesh* mesh = NULL;
  AVM_CHECK_STATUS(avm_template_generate(ctx, NULL, &s, &mesh), AVM_OK);
  cut_wall(mesh, 3.0, 1);
  AvmValveMeasures m;
  AVM_CHECK_STATUS(avm_measure_valve(ctx, mesh, 0, &m), AVM_OK);
  printf("wall cut 3 mm above the hinge plane: annulus: %s\n", m.not_measurable[AVM_MEASURE_ANNULUS]);
  check_finite_except(&m, 1u << AVM_MEASURE_ANNULUS, "cut 3 mm");
  AVM_CHECK_CONTAINS(m.not_measurable[AVM_MEASURE_ANNULUS], "inflow rim stops up to 3.");
  AVM_CHECK(isnan(m.annulus_min_diameter) && isnan(m.annulus_perimeter));
  AVM_CHECK_NEAR(m.sinus_diameter, sinus_diameter_truth(&s), TOL_DIAMETER); /* the axis from the hinges' circle */
  char table[4096];
  avm_measure_format_table(&m, table, sizeof table);
  AVM_CHECK_CONTAINS(table, "not measurable here: the wall's inflow rim");
  avm_quadmesh_destroy(mesh);
  /* Outflow rim below the commissure plane: STJ continued (1 mm) or not measurable (3 mm). */
  const double below[2] = {1.0, 3.0};
  for (int c = 0; c < 2; ++c) {
    mesh = NULL;
    AVM_CHECK_STATUS(avm_template_generate(ctx, NULL, &s, &mesh), AVM_OK);
    cut_wall(mesh, s.commissure_height - below[c], 0);
    AVM_CHECK_STATUS(avm_measure_valve(ctx, mesh, 0, &m), AVM_OK);
    printf("wall cut %.1f mm below the commissures: STJ %.3f (truth %.3f), %d columns continued up to %.2f mm; '%s'\n",
           below[c], m.stj_diameter, 2 * s.stj_radius, m.stj_extrapolated_columns, m.stj_extrapolation,
           m.not_measurable[AVM_MEASURE_STJ]);
    if (c == 0) {
      check_finite_except(&m, 0u, "outflow cut 1 mm");
      AVM_CHECK(m.stj_extrapolated_columns > 0);
      AVM_CHECK_NEAR(m.stj_diameter, 2 * s.stj_radius, 0.7);
    } else {
      check_finite_except(&m, 1u << AVM_MEASURE_STJ, "outflow cut 3 mm");
      AVM_CHECK_CONTAINS(m.not_measurable[AVM_MEASURE_STJ], "outflow rim");
    }
    avm_quadmesh_destroy(mesh);
  }
  avm_context_destroy(ctx);
}

/* Open or closed over the shape model's two regimes (the cohort samples opening 0-0.15 or
 * 0.6-1) and several shapes; the opening printed for each. */
static void test_open_closed(void) {
  AvmContext* ctx = avm_context_create();
  const double openings[8] = {0.0, 0.05, 0.1, 0.15, 0.6, 0.7, 0.85, 1.0};
  for (int variant = 0; variant < 3; ++variant) {
    AvmValveShape s;
    avm_valve_shape_default(&s);
    if (variant == 1) {
      s.annulus_radius = 9.5, s.stj_radius = 10.0, s.sinus_bulge = 3.0, s.coaptation_depth = 5.0;
      s.commissure_angle[1] += 0.2;
    } else if (variant == 2) {
      s.annulus_radius = 14.0, s.stj_radius = 15.0, s.sinus_bulge = 5.0, s.coaptation_depth = 2.0, s.crown_exponent = 1.2;
      s.hinge_offset[0] = 1.5, s.hinge_offset[2] = -1.0;
    }
    printf("shape %d: widest passage by opening:", variant);
    for (int o = 0; o < 8; ++o) {
      s.opening = openings[o];
      AvmQuadMesh* mesh = NULL;
      AVM_CHECK_STATUS(avm_template_generate(ctx, NULL, &s, &mesh), AVM_OK);
      AvmValveMeasures m;
      AVM_CHECK_STATUS(avm_measure_valve(ctx, mesh, 0, &m), AVM_OK);
      printf(" %.2f:%.2f mm", openings[o], m.orifice_opening);
      AVM_CHECK_MSG(m.closed == (openings[o] < 0.5), "shape %d opening %.2f: passage %.2f mm read %s", variant,
                    openings[o], m.orifice_opening, m.closed ? "closed" : "open");
      AVM_CHECK(m.closed ? !m.not_measurable[AVM_MEASURE_COAPTATION][0] : isnan(m.coaptation_height[0]));
      avm_quadmesh_destroy(mesh);
    }
    printf("\n");
  }
  avm_context_destroy(ctx);
}

/* Synthetic cohort cases (avm_synth: random shape, hinge asymmetry, pose in LPS): the template
 * generated from each case's shape and posed like the case, measured, against the case's
 * truth.json measures (avm_synth_measures). Tolerances: lengths and heights 0.25 mm; sinus and
 * STJ diameters 0.3 mm. The cohort's annulus_diameter_mm is taken at z = 0 of the valve frame,
 * ours at the plane through the hinges (tilted when the hinge offsets differ), so the annulus
 * is checked (0.3 mm) against the exact hinge-plane section of the shape instead, and its
 * difference from truth.json is only reported. */
static void test_synthetic_truth(void) {
  AvmContext* ctx = avm_context_create();
  double worst[6] = {0};
  const int n_cases = 6;
  for (int i = 0; i < n_cases; ++i) {
    AvmSynthCase c;
    avm_synth_sample_case(2026, i, &c);
    AvmSynthMeasures t;
    avm_synth_measures(&c, &t);
    AvmQuadMesh* mesh = NULL;
    AVM_CHECK_STATUS(avm_template_generate(ctx, NULL, &c.shape, &mesh), AVM_OK);
    if (!mesh) continue;
    size_t n = avm_quadmesh_point_count(mesh);
    double* x = (double*)malloc(3 * n * sizeof(double));
    for (size_t p = 0; p < n; ++p) avm_synth_valve_to_lps(&c, avm_quadmesh_points(mesh) + 3 * p, x + 3 * p);
    AVM_CHECK_STATUS(avm_quadmesh_set_points(ctx, mesh, x), AVM_OK);
    free(x);
    AvmValveMeasures m;
    AVM_CHECK_STATUS(avm_measure_valve(ctx, mesh, 0, &m), AVM_OK);
    double ann_truth = hinge_plane_annulus_truth(&c.shape);
    printf("case %d: annulus (area) %.3f, hinge-plane truth %.3f, truth.json (z = 0) %.3f\n", i, m.annulus_area_diameter,
           ann_truth, t.annulus_diameter_mm);
    double e[6] = {fabs(m.annulus_area_diameter - ann_truth), fabs(m.sinus_diameter - t.sinus_diameter_mm),
                   fabs(m.stj_diameter - t.stj_diameter_mm), 0, 0, 0};
    for (int k = 0; k < 3; ++k) {
      e[3] = fmax(e[3], fabs(m.commissure_height[k] - t.commissure_height_mm[k]));
      e[4] = fmax(e[4], fmax(fabs(m.geometric_height[k] - t.geometric_height_mm[k]),
                             fabs(m.free_edge_length[k] - t.free_edge_length_mm[k])));
      e[5] = fmax(e[5], fabs(m.effective_height[k] - t.effective_height_mm[k]));
    }
    for (int q = 0; q < 6; ++q) worst[q] = fmax(worst[q], e[q]);
    AVM_CHECK_MSG(e[0] <= 0.3 && e[1] <= 0.3 && e[2] <= 0.3, "case %d diameters: errors %.3f %.3f %.3f", i, e[0], e[1],
                  e[2]);
    AVM_CHECK_MSG(e[3] <= 1e-6 && e[4] <= 0.25 && e[5] <= 1e-6, "case %d heights/lengths: errors %.3g %.3g %.3g", i, e[3],
                  e[4], e[5]);
    avm_quadmesh_destroy(mesh);
  }
  printf("synthetic cases 0..%d vs truth, worst |error| mm: annulus (area-derived, vs hinge-plane section) %.3f, sinus %.3f, STJ %.3f, "
         "commissure height %.2g, geometric height / free edge %.3f, effective height %.2g\n",
         n_cases - 1, worst[0], worst[1], worst[2], worst[3], worst[4], worst[5]);
  avm_context_destroy(ctx);
}

static void test_json_and_errors(void) {
  AvmContext* ctx = avm_context_create();
  AvmQuadMesh* mesh = NULL;
  AVM_CHECK_STATUS(avm_template_generate(ctx, NULL, NULL, &mesh), AVM_OK);
  AvmValveMeasures m;
  AVM_CHECK_STATUS(avm_measure_valve(ctx, mesh, 0, &m), AVM_OK);
  char path[] = "/tmp/avm_test_measure_XXXXXX";
  int fd = mkstemp(path);
  AVM_CHECK(fd >= 0);
  if (fd >= 0) close(fd);
  AVM_CHECK_STATUS(avm_measure_write_json(ctx, &m, path), AVM_OK);
  FILE* f = fopen(path, "r");
  char text[8192] = {0};
  if (f) {
    size_t n = fread(text, 1, sizeof text - 1, f);
    text[n] = '\0';
    fclose(f);
  }
  AVM_CHECK_CONTAINS(text, "\"annulus_min_diameter\"");
  AVM_CHECK_CONTAINS(text, "\"coaptation_height\"");
  AVM_CHECK_CONTAINS(text, "\"closed\":\ttrue");
  /* A group that is not measurable: null values and the reason; the others are numbers. */
  cut_wall(mesh, 3.0, 1);
  AVM_CHECK_STATUS(avm_measure_valve(ctx, mesh, 0, &m), AVM_OK);
  AVM_CHECK_STATUS(avm_measure_write_json(ctx, &m, path), AVM_OK);
  memset(text, 0, sizeof text);
  f = fopen(path, "r");
  if (f) {
    size_t n = fread(text, 1, sizeof text - 1, f);
    text[n] = '\0';
    fclose(f);
  }
  AVM_CHECK_CONTAINS(text, "\"annulus_area_diameter\":\tnull");
  AVM_CHECK_CONTAINS(text, "\"not_measurable\":\t{\n\t\t\"annulus\":\t\"the wall's inflow rim stops");
  AVM_CHECK(!strstr(text, "\"sinus_diameter\":\tnull") && !strstr(text, "\"stj_diameter\":\tnull"));
  remove(path);
  /* Collinear commissures: the STJ alone is not measurable. A non-finite node: refused. */
  {
    AvmQuadMesh* bent = NULL;
    AVM_CHECK_STATUS(avm_template_generate(ctx, NULL, NULL, &bent), AVM_OK);
    size_t np = avm_quadmesh_point_count(bent);
    double* x = (double*)malloc(3 * np * sizeof(double));
    memcpy(x, avm_quadmesh_points(bent), 3 * np * sizeof(double));
    int32_t c01 = avm_quadmesh_find_landmark(bent, "C01"), c12 = avm_quadmesh_find_landmark(bent, "C12"),
            c20 = avm_quadmesh_find_landmark(bent, "C20");
    for (int d = 0; d < 3; ++d) x[3 * c12 + d] = 0.5 * (x[3 * c01 + d] + x[3 * c20 + d]);
    AVM_CHECK_STATUS(avm_quadmesh_set_points(ctx, bent, x), AVM_OK);
    AVM_CHECK_STATUS(avm_measure_valve(ctx, bent, 0, &m), AVM_OK);
    AVM_CHECK_CONTAINS(m.not_measurable[AVM_MEASURE_STJ], "collinear");
    AVM_CHECK(isnan(m.stj_diameter) && isfinite(m.annulus_area_diameter));
    x[3 * 7 + 1] = NAN;
    if (avm_quadmesh_set_points(ctx, bent, x) == AVM_OK) {
      AVM_CHECK_STATUS(avm_measure_valve(ctx, bent, 0, &m), AVM_ERR_NUMERIC);
      AVM_CHECK_CONTAINS(avm_context_message(ctx), "node 7 has a non-finite coordinate");
    }
    free(x);
    avm_quadmesh_destroy(bent);
  }
  double xyz[12] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0};
  int32_t quad[4] = {0, 1, 2, 3};
  AvmQuadMesh* bare = avm_quadmesh_create(ctx, 4, xyz, 1, quad, NULL);
  AVM_CHECK_STATUS(avm_measure_valve(ctx, bare, 0, &m), AVM_ERR_INVALID_ARGUMENT);
  AVM_CHECK_CONTAINS(avm_context_message(ctx), "landmark H0");
  avm_quadmesh_destroy(bare);
  avm_quadmesh_destroy(mesh);
  avm_context_destroy(ctx);
}

int main(void) {
  test_synthetic_truth();
  test_rims();
  test_open_closed();
  AvmValveShape s;
  avm_valve_shape_default(&s);
  check_against_shape("default shape (closed)", &s, 0);
  AvmValveShape other = s;
  other.annulus_radius = 11.0;
  other.stj_radius = 12.0;
  other.sinus_bulge = 4.5;
  other.commissure_height = 17.0;
  other.coaptation_depth = 4.0;
  other.crown_exponent = 1.6;
  other.commissure_angle[1] += 0.2;
  check_against_shape("non-default shape, rotated and translated", &other, 1);
  AvmValveShape open = s;
  open.opening = 1.0;
  check_against_shape("open valve", &open, 0);
  test_json_and_errors();
  return AVM_TEST_EXIT_CODE();
}
