/* Valve measurements on fitted valves of both synthetic families against their truth.json:
 * CASES_PER_FAMILY seeded cases of each family are generated (surfaces and curves, no CT; the
 * default surface noise), the shipped template is fitted with the default parameters
 * (avm_fit_run), the fit is measured (avm_measure_valve), and every measure is compared with the
 * case's truth.json "measures" (computed by the generator from its exact geometry with
 * avm_measure.h's definitions). Open or closed must match the truth in every case.
 *
 * The errors are the fit's, not the measure's (on exact meshes the measure is exact to the mesh's
 * discretisation, see test_measure): the target surfaces carry 0.2 mm of noise, the drawn curves
 * and landmarks jitter on them, and a hinge a few tenths of a mm off tilts the annular plane,
 * which moves every height. Testing/Benchmarks/results/measure.md has the distributions.
 *
 * About 75 s of CPU time (24 fits of about 2 s on 2 threads each): roughly a minute on the idle
 * 2-core machine, 2.3-2.9 min at load 19. */
#define _XOPEN_SOURCE 700
#include <ftw.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cjson/cJSON.h>

#include "avm/avm_fit.h"
#include "avm/avm_measure.h"
#include "avm/avm_synth.h"
#include "avm/avm_template.h"
#include "avm_test.h"
#include "test_files.h"

enum { CASES_PER_FAMILY = 12 };
#define SEED 4242

/* Tolerances against truth.json, mm. Largest errors seen in this test's 24 cases (seed 4242, 0.2 mm
 * noise) are in brackets; the margin covers other loads' fits (the fit is deterministic, but a
 * different seed draws other valves). */
#define TOL_ANNULUS 0.75        /* area/perimeter-derived (0.38) */
#define TOL_ANNULUS_MINMAX 1.0  /* (0.62) */
#define TOL_SINUS 1.0           /* (0.57) */
#define TOL_STJ 0.75            /* (0.36) */
#define TOL_HEIGHT 1.0          /* commissure (0.82) and effective (0.63) heights */
#define TOL_ICD 1.0             /* intercommissural distances, landmark to landmark (0.75) */
#define TOL_GEOMETRIC 1.0       /* geometric heights (0.71) */
/* Free-edge lengths (1.27): the annotated free-edge curves carry 0.1 mm jitter on a surface with
 * 0.2 mm noise, and a noisy polyline is longer than the curve (the drawn curves alone are up to
 * 0.64 mm longer than the truth in these cases); the fit follows them. */
#define TOL_FREE_EDGE 1.5

static double jnum(const cJSON* o, const char* key) {
  const cJSON* v = cJSON_GetObjectItemCaseSensitive(o, key);
  return cJSON_IsNumber(v) ? v->valuedouble : NAN;
}

static void jtriple(const cJSON* o, const char* key, double out[3]) {
  const cJSON* a = cJSON_GetObjectItemCaseSensitive(o, key);
  for (int k = 0; k < 3; ++k) {
    const cJSON* v = cJSON_GetArrayItem(a, k);
    out[k] = cJSON_IsNumber(v) ? v->valuedouble : NAN;
  }
}

typedef struct Worst {
  double e[9];
  int closed_right, cases;
} Worst;

static const char* const kWorstNames[9] = {"annulus area/perimeter", "annulus min/max", "sinus", "STJ",
                                           "commissure height", "intercommissural", "geometric height",
                                           "effective height", "free edge"};

static void check_near(Worst* w, int slot, double got, double want, double tol, const char* what, int family, int i) {
  double e = fabs(got - want);
  AVM_CHECK_MSG(isfinite(got) && isfinite(want) && e <= tol, "family %d case %d %s: %.3f vs truth %.3f (tolerance %.2f)",
                family, i, what, got, want, tol);
  if (isfinite(e) && e > w->e[slot]) w->e[slot] = e;
}

static void run_case(AvmContext* ctx, const AvmQuadMesh* templ, const char* root, int family, int i, Worst* w) {
  AvmSynthOptions opt;
  avm_synth_options_default(&opt);
  opt.seed = SEED;
  opt.count = CASES_PER_FAMILY;
  opt.family = family;
  opt.write_ct = 0;
  opt.target_triangles = 30000;
  char dir[512];
  snprintf(dir, sizeof dir, "%s/family%d_case%02d", root, family, i);
  AVM_CHECK_STATUS(avm_synth_write_case(ctx, &opt, i, "test", dir, NULL, NULL), AVM_OK);
  AvmFitTargets* t = NULL;
  AVM_CHECK_STATUS(avm_fit_load_case(ctx, dir, &t), AVM_OK);
  AvmQuadMesh* fit = NULL;
  if (t) AVM_CHECK_STATUS(avm_fit_run(ctx, templ, t, NULL, NULL, NULL, &fit), AVM_OK);
  char path[600];
  snprintf(path, sizeof path, "%s/truth.json", dir);
  char* text = avm_test_read_file(path, NULL);
  cJSON* truth = text ? cJSON_Parse(text) : NULL;
  const cJSON* tm = cJSON_GetObjectItemCaseSensitive(truth, "measures");
  AVM_CHECK_MSG(tm != NULL, "%s: no measures", path);
  AvmValveMeasures m;
  if (fit && tm && avm_measure_valve(ctx, fit, 0, &m) == AVM_OK) {
    const cJSON* closed = cJSON_GetObjectItemCaseSensitive(tm, "closed");
    AVM_CHECK_MSG(cJSON_IsBool(closed), "%s: no 'closed'", path);
    int truth_closed = cJSON_IsTrue(closed);
    AVM_CHECK_MSG(m.closed == truth_closed, "family %d case %d: read %s (widest passage %.2f mm), truth %s", family, i,
                  m.closed ? "closed" : "open", m.orifice_opening, truth_closed ? "closed" : "open");
    w->closed_right += m.closed == truth_closed;
    ++w->cases;
    for (int g = 0; g < AVM_MEASURE_ITEM_COUNT; ++g)
      if (g != AVM_MEASURE_COAPTATION || m.closed)
        AVM_CHECK_MSG(!m.not_measurable[g][0], "family %d case %d: %s not measurable: %s", family, i,
                      avm_measure_item_name((AvmMeasureItem)g), m.not_measurable[g]);
    check_near(w, 0, m.annulus_area_diameter, jnum(tm, "annulus_area_diameter_mm"), TOL_ANNULUS, "annulus (area)", family, i);
    check_near(w, 0, m.annulus_perimeter_diameter, jnum(tm, "annulus_perimeter_diameter_mm"), TOL_ANNULUS,
               "annulus (perimeter)", family, i);
    check_near(w, 1, m.annulus_min_diameter, jnum(tm, "annulus_min_diameter_mm"), TOL_ANNULUS_MINMAX, "annulus min", family, i);
    check_near(w, 1, m.annulus_max_diameter, jnum(tm, "annulus_max_diameter_mm"), TOL_ANNULUS_MINMAX, "annulus max", family, i);
    check_near(w, 2, m.sinus_diameter, jnum(tm, "sinus_diameter_mm"), TOL_SINUS, "sinus", family, i);
    check_near(w, 3, m.stj_diameter, jnum(tm, "stj_diameter_mm"), TOL_STJ, "STJ", family, i);
    double ch[3], icd[3], gh[3], fe[3], eh[3];
    jtriple(tm, "commissure_heights_mm", ch);
    jtriple(tm, "intercommissural_distance_mm", icd);
    jtriple(tm, "geometric_height_mm", gh);
    jtriple(tm, "free_edge_length_mm", fe);
    jtriple(tm, "effective_height_mm", eh);
    for (int k = 0; k < 3; ++k) {
      check_near(w, 4, m.commissure_height[k], ch[k], TOL_HEIGHT, "commissure height", family, i);
      check_near(w, 5, m.intercommissural_distance[k], icd[k], TOL_ICD, "intercommissural distance", family, i);
      check_near(w, 6, m.geometric_height[k], gh[k], TOL_GEOMETRIC, "geometric height", family, i);
      check_near(w, 8, m.free_edge_length[k], fe[k], TOL_FREE_EDGE, "free-edge length", family, i);
      check_near(w, 7, m.effective_height[k], eh[k], TOL_HEIGHT, "effective height", family, i);
    }
  } else {
    AVM_CHECK_MSG(0, "family %d case %d: no fit or no measures: %s", family, i, avm_context_message(ctx));
  }
  cJSON_Delete(truth);
  free(text);
  avm_quadmesh_destroy(fit);
  avm_fit_targets_destroy(t);
}

static int remove_entry(const char* path, const struct stat* sb, int flag, struct FTW* ftw) {
  (void)sb, (void)flag, (void)ftw;
  return remove(path);
}

/* Remove the folder this test wrote, depth first. */
static void remove_tree(const char* root) {
  if (nftw(root, remove_entry, 16, FTW_DEPTH | FTW_PHYS) != 0) fprintf(stderr, "could not remove %s\n", root);
}

int main(void) {
  char root[] = "/tmp/avm_test_measure_cohort_XXXXXX";
  if (!mkdtemp(root)) {
    perror("mkdtemp");
    return 1;
  }
  AvmContext* ctx = avm_context_create();
  AvmQuadMesh* templ = NULL;
  AVM_CHECK_STATUS(avm_template_generate(ctx, NULL, NULL, &templ), AVM_OK);
  for (int family = 1; family <= 2 && templ; ++family) {
    Worst w;
    memset(&w, 0, sizeof w);
    for (int i = 0; i < CASES_PER_FAMILY; ++i) run_case(ctx, templ, root, family, i, &w);
    printf("family %d, %d fitted cases: open/closed right %d/%d; worst |error| mm:", family, w.cases, w.closed_right,
           w.cases);
    for (int s = 0; s < 9; ++s) printf("%s %s %.3f", s ? "," : "", kWorstNames[s], w.e[s]);
    printf("\n");
  }
  avm_quadmesh_destroy(templ);
  avm_context_destroy(ctx);
  remove_tree(root);
  return AVM_TEST_EXIT_CODE();
}
