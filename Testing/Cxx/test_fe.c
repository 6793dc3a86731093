/* FE meshes and export: hex quality on the default and a deformed template, option
 * parsing and errors, and CalculiX solving a static case on the exported shell and
 * solid .inp (proof the files are valid Abaqus input with working ties). */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "avm/avm_fe.h"
#include "avm/avm_quality.h"
#include "avm/avm_template.h"
#include "avm_test.h"

static double now_s(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* Hex scaled Jacobian of mesh as a solid of `layers` layers: every value > 0; prints stats. */
/* The coarse template (48 wall columns, 15 x 7 leaflet cells) the FE tests use; NULL on failure
 * (checked). */
static AvmQuadMesh* coarse_template(AvmContext* ctx) {
  AvmTemplateParams p;
  avm_template_params_default(&p);
  p.wall_columns = 48;
  p.wall_rows_below = 4;
  p.wall_rows_above = 6;
  p.leaflet_u = 15;
  p.leaflet_v = 7;
  AvmQuadMesh* mesh = NULL;
  AVM_CHECK_STATUS(avm_template_generate(ctx, &p, NULL, &mesh), AVM_OK);
  return mesh;
}

static void check_solid_quality(const char* label, const AvmQuadMesh* mesh, int layers) {
  AvmContext* ctx = avm_context_create();
  AvmFeOptions o;
  avm_fe_options_default(&o);
  o.solid = 1;
  o.layers = layers;
  AvmFeMesh* fe = NULL;
  AVM_CHECK_STATUS(avm_fe_mesh_build(ctx, mesh, &o, &fe), AVM_OK);
  if (!fe) {
    fprintf(stderr, "%s: %s\n", label, avm_context_message(ctx));
    avm_context_destroy(ctx);
    return;
  }
  size_t n = avm_fe_element_count(fe);
  AVM_CHECK(n == avm_quadmesh_quad_count(mesh) * (size_t)layers);
  AVM_CHECK(avm_fe_node_count(fe) == avm_quadmesh_point_count(mesh) * (size_t)(layers + 1));
  double* sj = (double*)malloc(n * sizeof(double));
  AVM_CHECK_STATUS(avm_fe_scaled_jacobian(ctx, fe, sj), AVM_OK);
  AvmStats s = avm_stats(sj, n);
  size_t below = 0;
  for (size_t i = 0; i < n; ++i) below += sj[i] < 0.5;
  printf("%s: %zu hexes (%d layers), scaled Jacobian min %.4f p01 %.4f median %.4f mean %.4f max %.4f; %.2f%% below 0.5\n",
         label, n, layers, s.min, s.p01, s.median, s.mean, s.max, 100.0 * (double)below / (double)n);
  AVM_CHECK_MSG(s.min > 0.0, "%s: inverted hex (min scaled Jacobian %g)", label, s.min);
  free(sj);
  avm_fe_mesh_destroy(fe);
  avm_context_destroy(ctx);
}

static void test_quality(void) {
  AvmContext* ctx = avm_context_create();
  AvmQuadMesh* def = NULL;
  AVM_CHECK_STATUS(avm_template_generate(ctx, NULL, NULL, &def), AVM_OK);
  check_solid_quality("default template", def, 2);
  check_solid_quality("default template", def, 4);
  AvmValveShape shape;
  avm_valve_shape_default(&shape);
  shape.annulus_radius = 10.5;
  shape.stj_radius = 11.5;
  shape.sinus_bulge = 5.0;
  shape.commissure_height = 18.0;
  shape.crown_exponent = 2.0;
  shape.hinge_offset[1] = 1.5;
  shape.commissure_angle[0] += 0.25;
  shape.opening = 0.6;
  shape.belly_sag = 4.0;
  AvmQuadMesh* deformed = NULL;
  AVM_CHECK_STATUS(avm_template_generate(ctx, NULL, &shape, &deformed), AVM_OK);
  check_solid_quality("deformed template", deformed, 2);
  /* Shell elements: the quad scaled Jacobian. */
  AvmFeMesh* shell = NULL;
  AVM_CHECK_STATUS(avm_fe_mesh_build(ctx, def, NULL, &shell), AVM_OK);
  if (shell) {
    size_t n = avm_fe_element_count(shell);
    double* sj = (double*)malloc(n * sizeof(double));
    AVM_CHECK_STATUS(avm_fe_scaled_jacobian(ctx, shell, sj), AVM_OK);
    AvmStats s = avm_stats(sj, n);
    printf("default template shells: %zu S4R, scaled Jacobian min %.4f median %.4f\n", n, s.min, s.median);
    AVM_CHECK(s.min > 0.0);
    AVM_CHECK(avm_fe_nodes_per_element(shell) == 4 && !avm_fe_is_solid(shell));
    free(sj);
  }
  avm_fe_mesh_destroy(shell);
  avm_quadmesh_destroy(def);
  avm_quadmesh_destroy(deformed);
  avm_context_destroy(ctx);
}

/* Crumpled leaflet corners, like the fit makes near a commissure (rows crowded into tens of
 * micrometres with node-scale zigzags; case 2 of the FE benchmark's cohort): rows 1-5 of
 * columns 0-4 of leaflet 0 of the coarse template squeezed to 5% of their distance from the
 * attachment row, plus uniform noise of +-0.3 mm per coordinate (own LCG, 8 seeds). Every
 * one must export as a solid with every Verdict scaled Jacobian > 0 (checked again here),
 * and some need the surface conditioning (before it, those were refused: "surface cells still
 * give folded hexahedra"); the attachment row stays within the tie's tolerance. */
static void test_crumpled_leaflets(void) {
  AvmContext* ctx = avm_context_create();
  AvmQuadMesh* mesh = coarse_template(ctx);
  if (!mesh) {
    avm_context_destroy(ctx);
    return;
  }
  const AvmComponentGrid* g = avm_quadmesh_find_grid(mesh, AVM_COMPONENT_LEAFLET0);
  const size_t n = avm_quadmesh_point_count(mesh);
  double* x0 = (double*)malloc(3 * n * sizeof(double));
  double* x = (double*)malloc(3 * n * sizeof(double));
  memcpy(x0, avm_quadmesh_points(mesh), 3 * n * sizeof(double));
  int exported = 0, conditioned = 0, seeds = 8;
  double worst = 1.0, max_attach_shift = 0.0;
  double t0 = now_s();
  for (int seed = 1; seed <= seeds; ++seed) {
    unsigned long long lcg = (unsigned long long)seed * 2654435761ull + 1;
    memcpy(x, x0, 3 * n * sizeof(double));
    for (int j = 1; j <= 5; ++j)
      for (int i = 0; i <= 4; ++i) {
        double* a = x + 3 * (g->first_node + j * g->nu + i);
        const double* b = x + 3 * (g->first_node + i);
        for (int d = 0; d < 3; ++d) {
          lcg = lcg * 6364136223846793005ull + 1442695040888963407ull;
          double u = 2.0 * (double)(lcg >> 11) / 9007199254740992.0 - 1.0;
          a[d] = b[d] + (a[d] - b[d]) * 0.05 + 0.3 * u;
        }
      }
    AVM_CHECK_STATUS(avm_quadmesh_set_points(ctx, mesh, x), AVM_OK);
    AvmFeOptions o;
    avm_fe_options_default(&o);
    o.solid = 1;
    AvmFeMesh* fe = NULL;
    AvmStatus st = avm_fe_mesh_build(ctx, mesh, &o, &fe);
    AVM_CHECK_MSG(st == AVM_OK, "crumpled seed %d: %s", seed, avm_context_message(ctx));
    if (!fe) continue;
    ++exported;
    const AvmFeSolidReport* r = avm_fe_solid_report(fe);
    conditioned += r->conditioning_rounds > 0;
    size_t ne = avm_fe_element_count(fe);
    double* sj = (double*)malloc(ne * sizeof(double));
    AVM_CHECK_STATUS(avm_fe_scaled_jacobian(ctx, fe, sj), AVM_OK);
    for (size_t e = 0; e < ne; ++e) worst = fmin(worst, sj[e]);
    free(sj);
    /* The attachment row (the tie's slave nodes) stays within the tie's position tolerance
     * (max(1 mm, 2 x the largest thickness), avm_fe.h) of where the input put it. */
    const double* shift = avm_fe_node_shift(fe);
    for (int i = 0; i < g->nu; ++i) max_attach_shift = fmax(max_attach_shift, shift[g->first_node + i]);
    if (r->conditioning_rounds > 0)
      printf("  seed %d: %d conditioning round(s), %zu nodes conditioned\n", seed, r->conditioning_rounds,
             r->nodes_conditioned);
    avm_fe_mesh_destroy(fe);
  }
  printf("crumpled leaflet corners: %d of %d seeds exported (%d needed surface conditioning), scaled Jacobian min %.4f, "
         "attachment nodes moved up to %.3f mm, %.1f s\n", exported, seeds, conditioned, worst, max_attach_shift, now_s() - t0);
  AVM_CHECK_MSG(max_attach_shift <= 3.6, "attachment node moved %.3f mm, beyond the tie tolerance", max_attach_shift);
  AVM_CHECK(exported == seeds);
  AVM_CHECK_MSG(worst > 0.0, "inverted hex (min scaled Jacobian %g)", worst);
  AVM_CHECK_MSG(conditioned >= 1, "no seed needed conditioning: the test no longer exercises it");
  free(x);
  free(x0);
  avm_quadmesh_destroy(mesh);
  avm_context_destroy(ctx);
}

static void test_options_and_errors(void) {
  AvmContext* ctx = avm_context_create();
  AvmFeOptions o;
  avm_fe_options_default(&o);
  AVM_CHECK_STATUS(avm_fe_parse_thickness(ctx, "leaflet=0.3,wall=2.0", &o), AVM_OK);
  AVM_CHECK_NEAR(o.thickness[0], 2.0, 0);
  AVM_CHECK_NEAR(o.thickness[2], 0.3, 0);
  AVM_CHECK_STATUS(avm_fe_parse_thickness(ctx, "leaflet1=0.5", &o), AVM_OK);
  AVM_CHECK_NEAR(o.thickness[2], 0.5, 0);
  AVM_CHECK_NEAR(o.thickness[1], 0.3, 0);
  AVM_CHECK_STATUS(avm_fe_parse_thickness(ctx, "leaflet=abc", &o), AVM_ERR_INVALID_ARGUMENT);
  AVM_CHECK_CONTAINS(avm_context_message(ctx), "leaflet");
  AVM_CHECK_STATUS(avm_fe_parse_thickness(ctx, "valve=1", &o), AVM_ERR_INVALID_ARGUMENT);
  AVM_CHECK_CONTAINS(avm_context_message(ctx), "unknown key 'valve'");
  AVM_CHECK_STATUS(avm_fe_parse_thickness(ctx, "wall", &o), AVM_ERR_INVALID_ARGUMENT);
  AVM_CHECK_CONTAINS(avm_context_message(ctx), "no '='");
  AVM_CHECK_STATUS(avm_fe_parse_thickness(ctx, "wall=-1", &o), AVM_ERR_INVALID_ARGUMENT);
  AVM_CHECK_STATUS(avm_fe_parse_thickness(ctx, "wall=1,,leaflet=2", &o), AVM_ERR_INVALID_ARGUMENT);
  AVM_CHECK_NEAR(o.thickness[2], 0.5, 0); /* failed parses leave the options alone */
  o.solid = 1;
  o.layers = 0;
  AVM_CHECK_STATUS(avm_fe_options_validate(ctx, &o), AVM_ERR_INVALID_ARGUMENT);
  /* A quad mesh without the template's grids and node sets is refused by name. */
  double xyz[12] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0};
  int32_t quad[4] = {0, 1, 2, 3};
  AvmQuadMesh* bare = avm_quadmesh_create(ctx, 4, xyz, 1, quad, NULL);
  AvmFeMesh* fe = NULL;
  AVM_CHECK_STATUS(avm_fe_mesh_build(ctx, bare, NULL, &fe), AVM_ERR_INVALID_ARGUMENT);
  AVM_CHECK_CONTAINS(avm_context_message(ctx), "grid");
  AVM_CHECK(fe == NULL);
  avm_quadmesh_destroy(bare);
  avm_context_destroy(ctx);
}

/* Runs ccx on dir/job.inp; returns its exit status, sets *seconds, fills log. */
static int run_ccx(const char* dir, const char* job, double* seconds, char* log, size_t cap) {
  char cmd[1024];
  snprintf(cmd, sizeof cmd, "cd '%s' && OMP_NUM_THREADS=1 ccx -i %s > %s.log 2>&1", dir, job, job);
  double t0 = now_s();
  int rc = system(cmd);
  *seconds = now_s() - t0;
  snprintf(cmd, sizeof cmd, "%s/%s.log", dir, job);
  FILE* f = fopen(cmd, "r");
  size_t n = f ? fread(log, 1, cap - 1, f) : 0;
  log[n] = '\0';
  if (f) fclose(f);
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

/* Largest |U| of the nodes printed in the .dat's block "displacements (vx,vy,vz) for set NAME". */
static double max_displacement(const char* dat_path, const char* set_upper, int* found) {
  FILE* f = fopen(dat_path, "r");
  *found = 0;
  if (!f) return -1;
  char line[512];
  int in = 0;
  double best = 0;
  while (fgets(line, sizeof line, f)) {
    if (strstr(line, "displacements")) {
      in = strstr(line, set_upper) != NULL;
      continue;
    }
    if (!in) continue;
    int id;
    double u[3];
    if (sscanf(line, "%d %lf %lf %lf", &id, &u[0], &u[1], &u[2]) == 4) {
      double m = sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]);
      if (!isfinite(m)) best = NAN;
      if (m > best) best = m;
      ++*found;
    }
  }
  fclose(f);
  return best;
}

static void solve_with_ccx(const char* dir, const AvmQuadMesh* coarse, int solid) {
  AvmContext* ctx = avm_context_create();
  AvmFeOptions o;
  avm_fe_options_default(&o);
  o.solid = solid;
  o.layers = 2;
  o.demo_step = 1;
  AvmFeMesh* fe = NULL;
  AVM_CHECK_STATUS(avm_fe_mesh_build(ctx, coarse, &o, &fe), AVM_OK);
  const char* job = solid ? "solid" : "shell";
  char path[1024];
  snprintf(path, sizeof path, "%s/%s.inp", dir, job);
  AVM_CHECK_STATUS(avm_fe_write_inp(ctx, fe, &o, path), AVM_OK);
  double seconds = 0;
  static char log[1 << 16];
  int rc = run_ccx(dir, job, &seconds, log, sizeof log);
  printf("ccx %s: %zu nodes, %zu elements, exit %d, %.2f s\n", job, avm_fe_node_count(fe), avm_fe_element_count(fe), rc,
         seconds);
  AVM_CHECK_MSG(rc == 0, "ccx %s exit %d:\n%s", job, rc, log);
  AVM_CHECK_CONTAINS(log, "Job finished");
  AVM_CHECK_MSG(strstr(log, "*ERROR") == NULL, "ccx %s reported an error:\n%s", job, log);
  snprintf(path, sizeof path, "%s/%s.dat", dir, job);
  int n_free = 0, n_hinge = 0;
  double u_free = max_displacement(path, "LEAFLET0_FREE_EDGE", &n_free);
  double u_hinge = max_displacement(path, "H0", &n_hinge);
  printf("ccx %s: max |U| free edge of leaflet 0 %.4g mm (%d nodes), hinge H0 %.4g mm (%d nodes)\n", job, u_free, n_free,
         u_hinge, n_hinge);
  AVM_CHECK(n_free > 0 && n_hinge > 0);
  AVM_CHECK_MSG(isfinite(u_free) && u_free > 1e-4, "free edge displacement %g", u_free);
  /* The tie holds the hinge to the (stiffer, clamped-near) wall: it moves far less. */
  AVM_CHECK_MSG(u_hinge < 0.5 * u_free, "hinge %g vs free edge %g: leaflet not tied?", u_hinge, u_free);
  avm_fe_mesh_destroy(fe);
  avm_context_destroy(ctx);
}

static void test_calculix(void) {
  if (system("command -v ccx > /dev/null 2>&1") != 0) {
    fprintf(stderr, "ccx (Debian calculix-ccx) is not installed: the CalculiX proof cannot run\n");
    AVM_CHECK(0);
    return;
  }
  char dir[] = "/tmp/avm_test_fe_XXXXXX";
  AVM_CHECK(mkdtemp(dir) != NULL);
  AvmContext* ctx = avm_context_create();
  AvmQuadMesh* coarse = coarse_template(ctx);
  solve_with_ccx(dir, coarse, 0);
  solve_with_ccx(dir, coarse, 1);
  avm_quadmesh_destroy(coarse);
  avm_context_destroy(ctx);
  char cmd[256];
  snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
  if (getenv("AVM_KEEP_TEST_FILES") == NULL && system(cmd) != 0) fprintf(stderr, "could not remove %s\n", dir);
}

int main(void) {
  test_options_and_errors();
  test_quality();
  test_crumpled_leaflets();
  test_calculix();
  return AVM_TEST_EXIT_CODE();
}
