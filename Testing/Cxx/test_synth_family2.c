/* Family 2 of the synthetic cohort (AvmSynthShape2): its parameters stay in their documented
 * ranges over many seeds, its measures (truth.json) follow from its geometry, its case files
 * are valid open sheets with the curves on them and the landmarks where truth says, measured
 * again on the written surfaces, and the same seed gives the same bytes. About 25 s of CPU (the
 * segmentation mesher's cases and one coarse CT dominate); the wall time grows with the load. */
#define _POSIX_C_SOURCE 200809L
#include <dirent.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cjson/cJSON.h>

#include "avm/avm_io.h"
#include "avm/avm_markups.h"
#include "avm/avm_synth.h"
#include "avm/avm_volume.h"
#include "avm_test.h"
#include "test_files.h"
#include "synth_checks.h"

#define DEG (180.0 / 3.14159265358979323846)

static char g_dir[] = "/tmp/avm_test_synth2_XXXXXX";

static int in(double v, double lo, double hi) { return v >= lo - 1e-9 && v <= hi + 1e-9; }

/* ------------------------------------------------------------ parameters over many seeds */

static void test_ranges(void) {
  int zero_inflow = 0, open = 0, closed = 0, segmentation = 0, big_size_difference = 0;
  double sharp_lo = 10, sharp_hi = 0, belly_hi = 0;
  for (int i = 0; i < 240; ++i) {
    AvmSynthCase c, again;
    uint64_t seed = 1000 + (uint64_t)(i % 8);
    avm_synth_sample_family_case(seed, 2, i, &c);
    avm_synth_sample_family_case(seed, 2, i, &again);
    AVM_CHECK_MSG(memcmp(&c, &again, sizeof c) == 0, "case %d is not a pure function of (seed, index)", i);
    const AvmSynthShape2* s = &c.shape2;
    AVM_CHECK(c.family == 2);
    AVM_CHECK_MSG(in(2 * s->annulus_radius, 18, 30), "annulus %g", 2 * s->annulus_radius);
    AVM_CHECK_MSG(in(s->sinus_ratio, 1.15, 1.5) && in(s->stj_radius / s->annulus_radius, 0.85, 1.2) &&
                      s->sinus_ratio >= s->stj_radius / s->annulus_radius + 0.08 - 1e-9,
                  "sinus %g, STJ %g x annulus", s->sinus_ratio, s->stj_radius / s->annulus_radius);
    AVM_CHECK(in(s->root_height, 14, 24) && in(s->inflow_depth, 0, 10) && in(s->outflow_extension, 1, 8));
    zero_inflow += s->inflow_depth == 0.0;
    for (int k = 0; k < 3; ++k) {
      double nominal = 90.0 + 120.0 * k;
      AVM_CHECK_MSG(in(s->commissure_angle[k] * DEG, nominal - 10, nominal + 10), "commissure %d at %g deg", k,
                    s->commissure_angle[k] * DEG);
      AVM_CHECK(in(s->commissure_height[k] / s->root_height, 0.9, 1.0));
      AVM_CHECK(in(s->scallop_sharpness[k], 0.4, 3.0) && in(s->belly_depth[k], 0, 5) && in(s->hinge_height[k], -1, 1));
      sharp_lo = fmin(sharp_lo, s->scallop_sharpness[k]);
      sharp_hi = fmax(sharp_hi, s->scallop_sharpness[k]);
      belly_hi = fmax(belly_hi, s->belly_depth[k]);
    }
    AVM_CHECK(in(s->opening, 0, 0.1) || in(s->opening, 0.5, 1.0));
    open += s->opening >= 0.5;
    closed += s->opening <= 0.1;
    segmentation += c.mesher == AVM_SYNTH_MESHER_SEGMENTATION;
    AVM_CHECK(c.mesher == AVM_SYNTH_MESHER_DELAUNAY || c.mesher == AVM_SYNTH_MESHER_SEGMENTATION);
    AVM_CHECK(c.ct_spacing[0] >= 0.3 - 1e-3 && c.ct_spacing[0] <= 1.0 + 1e-3 && c.ct_spacing[2] >= 0.5 - 1e-3 &&
              c.ct_spacing[2] <= 1.25 + 1e-3);
    if (i % 4 != 0) continue; /* the measures take a few milliseconds each */
    AvmSynthMeasures m;
    avm_synth_measures(&c, &m);
    double lo = INFINITY, hi = 0;
    for (int k = 0; k < 3; ++k) {
      lo = fmin(lo, m.free_edge_length_mm[k]);
      hi = fmax(hi, m.free_edge_length_mm[k]);
      AVM_CHECK_MSG(in(m.commissure_height_mm[k], 0.8 * s->root_height, 1.1 * s->root_height), "commissure height %g of %g",
                    m.commissure_height_mm[k], s->root_height);
      AVM_CHECK(m.geometric_height_mm[k] > 5 && m.effective_height_mm[k] > 0);
    }
    AVM_CHECK_MSG(hi / lo <= 1.2 + 0.01, "case %d: free edges %g..%g mm differ by more than 20 %%", i, lo, hi);
    big_size_difference += hi / lo > 1.08;
    /* The measured annulus is the oval section by the (tilted) hinge plane: within 1 mm of the nominal. */
    AVM_CHECK_MSG(fabs(m.annulus_area_diameter_mm - 2 * s->annulus_radius) < 1.0, "annulus %g measured, %g nominal",
                  m.annulus_area_diameter_mm, 2 * s->annulus_radius);
    AVM_CHECK(m.annulus_min_diameter_mm <= m.annulus_area_diameter_mm + 1e-6 &&
              m.annulus_max_diameter_mm >= m.annulus_area_diameter_mm - 1e-6);
    /* The sampled ratio is about the valve axis, truth's about the hinge plane's normal through the annulus centroid. */
    AVM_CHECK_MSG(fabs(m.sinus_diameter_mm - s->sinus_ratio * 2 * s->annulus_radius) < 2.0, "sinus %g measured, %g sampled",
                  m.sinus_diameter_mm, s->sinus_ratio * 2 * s->annulus_radius);
    AVM_CHECK(m.closed == (s->opening < 0.3));
  }
  /* every kind the family promises occurs */
  AVM_CHECK_MSG(zero_inflow >= 20 && open >= 60 && closed >= 60, "inflow at the hinges %d, open %d, closed %d", zero_inflow,
                open, closed);
  AVM_CHECK_MSG(segmentation >= 60 && segmentation <= 180, "%d of 240 cases chose the segmentation mesher", segmentation);
  AVM_CHECK_MSG(sharp_lo < 0.5 && sharp_hi > 2.5 && belly_hi > 4.5, "sharpness %g..%g, belly up to %g", sharp_lo, sharp_hi,
                belly_hi);
  AVM_CHECK_MSG(big_size_difference >= 3, "only %d cases with free edges differing by more than 8 %%", big_size_difference);
}

/* ------------------------------------------------------------ case files */

static cJSON* read_json(const char* path) {
  char* text = avm_test_read_file(path, NULL);
  cJSON* j = text ? cJSON_Parse(text) : NULL;
  free(text);
  return j;
}

static const cJSON* jget(const cJSON* o, const char* key) { return cJSON_GetObjectItemCaseSensitive(o, key); }
static double jnum(const cJSON* o, const char* key) { return jget(o, key) ? jget(o, key)->valuedouble : NAN; }
static double jidx(const cJSON* o, const char* key, int i) {
  const cJSON* a = jget(o, key);
  const cJSON* e = a ? cJSON_GetArrayItem(a, i) : NULL;
  return e ? e->valuedouble : NAN;
}

/* valve = R^T (lps - t) with truth.json's pose */
static void to_valve(const cJSON* truth, const double lps[3], double v[3]) {
  const cJSON* pose = jget(truth, "pose");
  double r[9], t[3];
  for (int i = 0; i < 3; ++i) {
    const cJSON* row = cJSON_GetArrayItem(jget(pose, "rotation"), i);
    for (int j = 0; j < 3; ++j) r[3 * i + j] = cJSON_GetArrayItem(row, j)->valuedouble;
    t[i] = jidx(pose, "translation_mm", i);
  }
  double d[3] = {lps[0] - t[0], lps[1] - t[1], lps[2] - t[2]};
  for (int j = 0; j < 3; ++j) v[j] = r[j] * d[0] + r[3 + j] * d[1] + r[6 + j] * d[2];
}

static const char* const kCurves[8] = {"leaflet0_attachment", "leaflet0_free_edge", "leaflet1_attachment",
                                       "leaflet1_free_edge",  "leaflet2_attachment", "leaflet2_free_edge",
                                       "wall_inflow",         "wall_outflow"};

/* Distance from p to the surface's boundary edges (flags from sc_check_sheet). */
static double boundary_distance(const AvmSurface* s, const unsigned char* on_boundary, const double p[3]) {
  const double* x = avm_surface_points(s);
  const int32_t* t = avm_surface_triangles(s);
  double best = INFINITY;
  for (size_t i = 0; i < avm_surface_triangle_count(s); ++i)
    for (int k = 0; k < 3; ++k) {
      int32_t a = t[3 * i + k], b = t[3 * i + (k + 1) % 3];
      if (on_boundary[a] && on_boundary[b]) best = fmin(best, sc_segment_distance(p, x + 3 * a, x + 3 * b));
    }
  return best;
}

static int g_mesher_seen[3];

/* One case folder: sheets, curves on their surfaces and boundaries, landmarks where truth says,
 * and the wall measured again from its points. tol: how far a curve point may be from its surface
 * (the noise); the segmentation mesher's leaflet sheets stop short of the leaflet's boundary by at
 * most the shortfall truth.json states for them (itself asserted below 2.5 mm: bench_synth saw
 * 2.02 mm at worst in 34 cases, at a commissure tip), which is added. */
static void check_case(const char* dir, double tol) {
  AvmContext* ctx = avm_context_create();
  char path[4400];
  snprintf(path, sizeof path, "%s/truth.json", dir);
  cJSON* truth = read_json(path);
  AVM_CHECK_MSG(truth != NULL, "%s: no truth.json", dir);
  if (!truth) {
    avm_context_destroy(ctx);
    return;
  }
  AVM_CHECK(jnum(truth, "family") == 2 && cJSON_IsString(jget(truth, "family_generator")));
  const cJSON* mesher = jget(jget(truth, "surfaces"), "mesher");
  int segmentation = cJSON_IsString(mesher) && strcmp(mesher->valuestring, "segmentation") == 0;
  AVM_CHECK(cJSON_IsString(mesher) && (segmentation || strcmp(mesher->valuestring, "delaunay") == 0));
  g_mesher_seen[segmentation ? 2 : 1]++;
  double shortfall = 0;
  if (segmentation) {
    const cJSON* e = jget(jget(jget(truth, "surfaces"), "segmentation_mesher"), "error_vs_exact_mm");
    for (int k = 0; k < 3; ++k) {
      shortfall = fmax(shortfall, jidx(e, "sheet_uncovered_max", k));
      AVM_CHECK_MSG(jidx(e, "sheet_mean", k) < 0.15 && jidx(e, "sheet_max", k) < 0.8,
                    "%s: leaflet %d mid-surface %.3f mm mean, %.3f mm max from the exact sheet", dir, k, jidx(e, "sheet_mean", k),
                    jidx(e, "sheet_max", k));
    }
    AVM_CHECK_MSG(shortfall < 2.5, "%s: a mid-surface falls %.2f mm short of its leaflet", dir, shortfall);
    AVM_CHECK(jnum(e, "wall_radial_max") < 0.5);
  }
  AvmSurface* surf[4] = {NULL};
  unsigned char* boundary[4] = {NULL};
  for (int k = 0; k < 4; ++k) {
    snprintf(path, sizeof path, "%s/%s.vtp", dir, avm_component_name(k));
    AVM_CHECK_STATUS(avm_surface_read(ctx, path, &surf[k]), AVM_OK);
    if (!surf[k]) goto done;
    boundary[k] = (unsigned char*)calloc(avm_surface_point_count(surf[k]), 1);
    long euler = 0, nb = 0, folds = 0;
    const char* fault = sc_check_sheet(surf[k], &euler, &nb, &folds, boundary[k]);
    AVM_CHECK_MSG(folds == 0, "%s: %ld edges where the surface folds back", path, folds);
    AVM_CHECK_MSG(fault == NULL, "%s: %s", path, fault ? fault : "");
    AVM_CHECK_MSG(euler == (k == 0 ? 0 : 1), "%s: Euler characteristic %ld (a %s)", path, euler, k == 0 ? "tube: 0" : "disc: 1");
    AVM_CHECK(nb > 20);
    /* orientation as the fit expects: wall normals outward, leaflet normals towards the aorta */
    double axis[3], origin[3], lean = 0;
    for (int d = 0; d < 3; ++d) {
      axis[d] = cJSON_GetArrayItem(cJSON_GetArrayItem(jget(jget(truth, "pose"), "rotation"), d), 2)->valuedouble;
      origin[d] = jidx(jget(truth, "pose"), "translation_mm", d);
    }
    const double* x = avm_surface_points(surf[k]);
    const int32_t* t = avm_surface_triangles(surf[k]);
    for (size_t i = 0; i < avm_surface_triangle_count(surf[k]); ++i) {
      const double *a = x + 3 * t[3 * i], *b = x + 3 * t[3 * i + 1], *c = x + 3 * t[3 * i + 2];
      double u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, v[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
      double n[3] = {u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]}, r[3];
      for (int d = 0; d < 3; ++d) r[d] = (a[d] + b[d] + c[d]) / 3.0 - origin[d];
      double along = sc_dot(r, axis);
      for (int d = 0; d < 3; ++d) r[d] -= along * axis[d];
      lean += k == 0 ? sc_dot(n, r) : sc_dot(n, axis);
    }
    AVM_CHECK_MSG(lean > 0, "%s: %s", path, k == 0 ? "wall normals point inwards" : "leaflet normals point towards the ventricle");
  }
  /* curves: on their surface (the attachment lines on the wall too) and on its boundary */
  double fe_length[3] = {0};
  for (int i = 0; i < 8; ++i) {
    AvmPolyline* line = NULL;
    snprintf(path, sizeof path, "%s/%s.mrk.json", dir, kCurves[i]);
    AVM_CHECK_STATUS(avm_markups_read_curve(ctx, path, &line), AVM_OK);
    if (!line) continue;
    int k = i < 6 ? 1 + i / 2 : 0;
    const double* p = avm_polyline_points(line);
    /* Facets cut corners by up to 0.3 x their edge where the shape bends (the closed free edge's
     * centre, the commissures); an attachment point sits on its leaflet, a click's |0.1 mm| jitter
     * (up to 0.4 mm) inside it, so it may be that far from the wall. */
    int bad = 0, bad_wall = 0, bad_edge = 0;
    double worst = 0, worst_wall = 0, worst_edge = 0;
    for (size_t j = 0; j < avm_polyline_point_count(line); ++j) {
      double edge, wall_edge, d = sc_surface_distance(surf[k], p + 3 * j, &edge);
      double b = boundary_distance(surf[k], boundary[k], p + 3 * j);
      worst = fmax(worst, d);
      worst_edge = fmax(worst_edge, b);
      double extra = k > 0 ? shortfall : 0.0;
      bad += d > tol + extra + 0.3 * edge;
      bad_edge += b > tol + extra + 0.4 + 0.3 * edge;
      if (i < 6 && i % 2 == 0) {
        double dw = sc_surface_distance(surf[0], p + 3 * j, &wall_edge);
        worst_wall = fmax(worst_wall, dw);
        bad_wall += dw > 2 * tol + 0.4 + 0.3 * fmax(edge, wall_edge);
      }
    }
    AVM_CHECK_MSG(bad == 0, "%s: %d points off %s (worst %.3f mm)", path, bad, avm_component_name(k), worst);
    AVM_CHECK_MSG(bad_edge == 0, "%s: %d points off the surface's boundary (worst %.3f mm)", path, bad_edge, worst_edge);
    AVM_CHECK_MSG(bad_wall == 0, "%s: %d points off the wall (worst %.3f mm)", path, bad_wall, worst_wall);
    if (i < 6 && i % 2 == 1) fe_length[i / 2] = avm_polyline_length(line);
    avm_polyline_destroy(line);
  }
  /* the annotated free edge is about as long as truth's (a 12-60 point polyline cuts corners) */
  const cJSON* m = jget(truth, "measures");
  for (int k = 0; k < 3; ++k) {
    double want = jidx(m, "free_edge_length_mm", k);
    AVM_CHECK_MSG(fe_length[k] > 0.93 * want && fe_length[k] < 1.03 * want, "free edge %d: curve %.2f mm, truth %.2f mm", k,
                  fe_length[k], want);
  }
  /* the shape truth.json records is inside the family's stated ranges */
  {
    const cJSON* sh = jget(truth, "valve_shape");
    double ra = jnum(sh, "annulus_radius_mm"), root = jnum(sh, "root_height_mm");
    AVM_CHECK(in(2 * ra, 18, 30) && in(jnum(sh, "sinus_ratio"), 1.15, 1.5) && in(jnum(sh, "stj_radius_mm") / ra, 0.85, 1.2));
    AVM_CHECK(in(root, 14, 24) && in(jnum(sh, "inflow_depth_mm"), 0, 10) && in(jnum(sh, "outflow_extension_mm"), 1, 8));
    for (int k = 0; k < 3; ++k) {
      AVM_CHECK(in(jidx(sh, "commissure_height_mm", k) / root, 0.9, 1.0) && in(jidx(sh, "belly_depth_mm", k), 0, 5));
      AVM_CHECK(in(jidx(sh, "commissure_angle_deg", k), 80 + 120 * k, 100 + 120 * k));
    }
  }
  /* landmarks where truth says, and on their surfaces */
  AvmLandmarks* lm = NULL;
  snprintf(path, sizeof path, "%s/landmarks.mrk.json", dir);
  AVM_CHECK_STATUS(avm_markups_read_landmarks(ctx, path, &lm), AVM_OK);
  for (int i = 0; lm && i < 6; ++i) {
    const char* label = avm_valve_landmark_label(i);
    double p[3], want[3];
    AVM_CHECK(avm_landmarks_find(lm, label, p));
    for (int d = 0; d < 3; ++d) want[d] = jidx(jget(truth, "landmarks_lps_mm"), label, d);
    AVM_CHECK_MSG(sc_dist(p, want) < 3 * tol + 0.4, "%s: %.3f mm from truth", label, sc_dist(p, want));
    double edge, d = sc_surface_distance(surf[0], want, &edge);
    AVM_CHECK_MSG(d < tol + 0.3 * edge, "%s (truth) %.3f mm from the wall", label, d);
  }
  avm_landmarks_destroy(lm);
  /* the wall measured from its points in the valve frame: rims and sinus as truth says */
  const cJSON* shape = jget(truth, "valve_shape");
  double z_lo = INFINITY, z_hi = -INFINITY;
  const double* x = avm_surface_points(surf[0]);
  for (size_t j = 0; j < avm_surface_point_count(surf[0]); ++j) {
    double v[3];
    to_valve(truth, x + 3 * j, v);
    z_lo = fmin(z_lo, v[2]);
    z_hi = fmax(z_hi, v[2]);
  }
  AVM_CHECK_MSG(fabs(z_lo - jnum(shape, "wall_inflow_z_mm")) < 3 * tol + 0.2, "inflow rim at z %.2f, truth %.2f", z_lo,
                jnum(shape, "wall_inflow_z_mm"));
  AVM_CHECK_MSG(fabs(z_hi - jnum(shape, "wall_outflow_z_mm")) < 3 * tol + 0.2, "outflow rim at z %.2f, truth %.2f", z_hi,
                jnum(shape, "wall_outflow_z_mm"));
  double hinge_low = INFINITY;
  for (int k = 0; k < 3; ++k) hinge_low = fmin(hinge_low, jidx(shape, "hinge_height_mm", k));
  AVM_CHECK_MSG(fabs(hinge_low - z_lo - jnum(shape, "inflow_depth_mm")) < 3 * tol + 0.2, "hinge %.2f mm above the rim, truth %.2f",
                hinge_low - z_lo, jnum(shape, "inflow_depth_mm"));
done:
  for (int k = 0; k < 4; ++k) {
    avm_surface_destroy(surf[k]);
    free(boundary[k]);
  }
  cJSON_Delete(truth);
  avm_context_destroy(ctx);
}

static int same_files(const char* a, const char* b, int* count) {
  DIR* d = opendir(a);
  if (!d) return 0;
  int same = 1, n = 0;
  struct dirent* e;
  while ((e = readdir(d))) {
    if (e->d_name[0] == '.') continue;
    char pa[4400], pb[4400];
    snprintf(pa, sizeof pa, "%s/%s", a, e->d_name);
    snprintf(pb, sizeof pb, "%s/%s", b, e->d_name);
    struct stat sb;
    if (stat(pa, &sb) == 0 && S_ISDIR(sb.st_mode)) {
      int sub = 0;
      same = same && same_files(pa, pb, &sub);
      n += sub;
      continue;
    }
    size_t na = 0, nb = 0;
    char *da = avm_test_read_file(pa, &na), *db = avm_test_read_file(pb, &nb);
    int eq = da && db && na == nb && memcmp(da, db, na) == 0;
    if (!eq) fprintf(stderr, "differs: %s\n", pa);
    same = same && eq;
    free(da);
    free(db);
    ++n;
  }
  closedir(d);
  if (count) *count = n;
  return same;
}

static void test_cases(void) {
  AvmContext* ctx = avm_context_create();
  AvmSynthOptions o;
  avm_synth_options_default(&o);
  o.family = 2;
  o.seed = 31;
  o.count = 3;
  o.target_triangles = 12000;
  o.write_ct = 0;
  o.surface_noise_mm = 0.0;
  char a[4200], b[4200], p[4400];
  snprintf(a, sizeof a, "%s/a", g_dir);
  snprintf(b, sizeof b, "%s/b", g_dir);
  AVM_CHECK_STATUS(avm_synth_cohort(ctx, &o, a, NULL, NULL), AVM_OK);
  AVM_CHECK_STATUS(avm_synth_cohort(ctx, &o, b, NULL, NULL), AVM_OK);
  int files = 0;
  AVM_CHECK_MSG(same_files(a, b, &files), "two runs with the same seed differ");
  AVM_CHECK_MSG(files == 3 * 14 + 2, "%d files", files);
  snprintf(p, sizeof p, "%s/cohort.json", a);
  cJSON* cohort = read_json(p);
  AVM_CHECK(cohort && jnum(cohort, "family") == 2);
  cJSON_Delete(cohort);
  for (int i = 0; i < 3; ++i) {
    snprintf(p, sizeof p, "%s/case_%04d", a, i);
    check_case(p, 0.12);
  }
  /* each mesher forced once */
  for (int mesher = AVM_SYNTH_MESHER_DELAUNAY; mesher <= AVM_SYNTH_MESHER_SEGMENTATION; ++mesher) {
    o.mesher = mesher;
    snprintf(p, sizeof p, "%s/forced_%d", g_dir, mesher);
    AVM_CHECK_STATUS(avm_synth_write_case(ctx, &o, 3, "train", p, NULL, NULL), AVM_OK);
    check_case(p, 0.12);
    if (mesher == AVM_SYNTH_MESHER_SEGMENTATION) { /* VTK's filters too give the same bytes again */
      char again[4400];
      snprintf(again, sizeof again, "%s/forced_%d_again", g_dir, mesher);
      AVM_CHECK_STATUS(avm_synth_write_case(ctx, &o, 3, "train", again, NULL, NULL), AVM_OK);
      AVM_CHECK_MSG(same_files(p, again, NULL), "the segmentation mesher's case differs between runs");
    }
  }
  o.mesher = AVM_SYNTH_MESHER_AUTO;
  AVM_CHECK_MSG(g_mesher_seen[1] >= 1 && g_mesher_seen[2] >= 1, "meshers seen: delaunay %d, segmentation %d", g_mesher_seen[1],
                g_mesher_seen[2]);
  /* With the default surface noise (0.2 mm SD) the curves stay within a noise band of the surfaces. */
  o.surface_noise_mm = 0.2;
  o.count = 2;
  snprintf(p, sizeof p, "%s/noisy", g_dir);
  AVM_CHECK_STATUS(avm_synth_write_case(ctx, &o, 1, "train", p, NULL, NULL), AVM_OK);
  check_case(p, 0.8);
  /* Family 1 and 2 differ: the same seed and index give unrelated valves. */
  AvmSynthCase c1, c2;
  avm_synth_sample_family_case(31, 1, 0, &c1);
  avm_synth_sample_family_case(31, 2, 0, &c2);
  AVM_CHECK(c1.family == 1 && c2.family == 2 && c1.annulus_diameter_mm != c2.annulus_diameter_mm);
  o.family = 3;
  AVM_CHECK_STATUS(avm_synth_options_validate(ctx, &o), AVM_ERR_INVALID_ARGUMENT);
  avm_context_destroy(ctx);
}

/* ------------------------------------------------------------ CT */

/* Family 2's phantom on a coarse case (the first with voxels of at least 0.8 x 0.8 x 0.9 mm):
 * every class present, intensities as sampled (blood within 30 %: it has a gradient up the axis;
 * wall and leaflets darker than blood; calcium bright), the landmarks on the valve's labels, and
 * the same voxels twice. */
static void test_ct(void) {
  AvmContext* ctx = avm_context_create();
  AvmSynthCase c;
  int index = 0;
  for (; index < 500; ++index) {
    avm_synth_sample_family_case(77, 2, index, &c);
    if (c.ct_spacing[0] >= 0.8 && c.ct_spacing[2] >= 0.9) break;
  }
  AVM_CHECK(index < 500);
  AvmVolume *ct = NULL, *labels = NULL, *ct2 = NULL, *labels2 = NULL;
  AVM_CHECK_STATUS(avm_synth_render_ct(ctx, &c, &ct, &labels), AVM_OK);
  AVM_CHECK_STATUS(avm_synth_render_ct(ctx, &c, &ct2, &labels2), AVM_OK);
  if (!ct || !labels || !ct2 || !labels2) goto done;
  int32_t d[3];
  avm_volume_dims(ct, d);
  AVM_CHECK(d[0] == c.ct_dims[0] && d[1] == c.ct_dims[1] && d[2] == c.ct_dims[2]);
  size_t n = (size_t)d[0] * (size_t)d[1] * (size_t)d[2];
  const float *hu = avm_volume_voxels_const(ct), *lab = avm_volume_voxels_const(labels);
  AVM_CHECK(memcmp(hu, avm_volume_voxels_const(ct2), n * sizeof(float)) == 0 &&
            memcmp(lab, avm_volume_voxels_const(labels2), n * sizeof(float)) == 0);
  double sum[8] = {0};
  size_t count[8] = {0}, bad = 0;
  for (size_t i = 0; i < n; ++i) {
    int l = (int)lab[i];
    if (l < 0 || l >= 8 || lab[i] != (float)l) {
      ++bad;
      continue;
    }
    sum[l] += hu[i];
    count[l]++;
  }
  AVM_CHECK_MSG(bad == 0, "%zu voxels with a label outside 0..7", bad);
  static const int present[6] = {AVM_SYNTH_LABEL_WALL, AVM_SYNTH_LABEL_LEAFLET0, AVM_SYNTH_LABEL_LEAFLET1,
                                 AVM_SYNTH_LABEL_LEAFLET2, AVM_SYNTH_LABEL_BLOOD, AVM_SYNTH_LABEL_MYOCARDIUM};
  for (int i = 0; i < 6; ++i) AVM_CHECK_MSG(count[present[i]] > 50, "label %d: %zu voxels", present[i], count[present[i]]);
  double mean[8];
  for (int l = 0; l < 8; ++l) mean[l] = count[l] ? sum[l] / (double)count[l] : NAN;
  AVM_CHECK_MSG(fabs(mean[AVM_SYNTH_LABEL_BLOOD] - c.hu_blood) < 0.3 * c.hu_blood, "blood %.0f HU, sampled %.0f",
                mean[AVM_SYNTH_LABEL_BLOOD], c.hu_blood);
  AVM_CHECK_MSG(mean[AVM_SYNTH_LABEL_WALL] < mean[AVM_SYNTH_LABEL_BLOOD] - 50, "wall %.0f HU, blood %.0f",
                mean[AVM_SYNTH_LABEL_WALL], mean[AVM_SYNTH_LABEL_BLOOD]);
  for (int k = 0; k < 3; ++k)
    AVM_CHECK_MSG(mean[AVM_SYNTH_LABEL_LEAFLET0 + k] < mean[AVM_SYNTH_LABEL_BLOOD], "leaflet %d %.0f HU, blood %.0f", k,
                  mean[AVM_SYNTH_LABEL_LEAFLET0 + k], mean[AVM_SYNTH_LABEL_BLOOD]);
  AVM_CHECK((count[AVM_SYNTH_LABEL_CALCIUM] > 0) == (c.calcium_count > 0));
  if (count[AVM_SYNTH_LABEL_CALCIUM] > 0) AVM_CHECK_MSG(mean[AVM_SYNTH_LABEL_CALCIUM] > 400, "calcium %.0f HU", mean[AVM_SYNTH_LABEL_CALCIUM]);
  /* the clean landmarks (the pose convention) fall on the valve's labels */
  double lm[AVM_VALVE_LANDMARK_COUNT][3];
  avm_synth_case_landmarks_clean(&c, lm);
  for (int i = 0; i < AVM_VALVE_LANDMARK_COUNT; ++i) {
    double ijk[3];
    avm_volume_lps_to_index(labels, lm[i], ijk);
    int inside = 1;
    size_t idx = 0, stride = 1;
    for (int a = 0; a < 3; ++a) {
      long q = lround(ijk[a]);
      inside &= q >= 0 && q < d[a];
      idx += (size_t)(q < 0 ? 0 : q) * stride;
      stride *= (size_t)d[a];
    }
    AVM_CHECK_MSG(inside, "landmark %d outside the CT", i);
    int l = inside ? (int)lab[idx] : -1;
    AVM_CHECK_MSG(l >= AVM_SYNTH_LABEL_WALL && l <= AVM_SYNTH_LABEL_BLOOD, "landmark %s on label %d", avm_valve_landmark_label(i), l);
  }
done:
  avm_volume_destroy(ct);
  avm_volume_destroy(labels);
  avm_volume_destroy(ct2);
  avm_volume_destroy(labels2);
  avm_context_destroy(ctx);
}

int main(void) {
  if (!mkdtemp(g_dir)) return 1;
  test_ranges();
  test_cases();
  test_ct();
  char cmd[4200];
  snprintf(cmd, sizeof cmd, "rm -rf '%s'", g_dir);
  if (avm_test_failures == 0 && system(cmd) != 0) fprintf(stderr, "could not remove %s\n", g_dir);
  return AVM_TEST_EXIT_CODE();
}
