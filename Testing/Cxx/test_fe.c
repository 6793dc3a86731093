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

/* The solid offset's bars (avm_fe.h "Contract") on one built solid: surface moved <= 0.1 mm,
 * no node below 20 % of nominal, at most max_below_half of the nodes below 50 %, every hex
 * positive at the solver points (checked again here from the nodes) and for Verdict. */
static void check_offset_bars(const char* label, const AvmFeMesh* fe, double max_below_half) {
  const AvmFeSolidReport* r = avm_fe_solid_report(fe);
  const size_t nv = avm_fe_surface_node_count(fe);
  const double* t = avm_fe_node_thickness(fe);
  const double* shift = avm_fe_node_shift(fe);
  AVM_CHECK(t != NULL && shift != NULL);
  if (!t || !shift) return;
  const int32_t* comp = avm_fe_element_components(fe);
  const int32_t* hex = avm_fe_elements(fe);
  /* node -> component from the first layer's hexes */
  double* nominal = (double*)calloc(nv, sizeof(double));
  for (size_t c = 0; c < avm_fe_element_count(fe) && c < nv * 2; ++c)
    for (int k = 0; k < 4; ++k)
      if ((size_t)hex[8 * c + k] < nv) nominal[hex[8 * c + k]] = avm_fe_thickness(fe, comp[c]);
  double worst_fraction = 1.0, max_shift = 0.0;
  size_t below_half = 0;
  for (size_t i = 0; i < nv; ++i) {
    const double f = nominal[i] > 0 ? t[i] / nominal[i] : 1.0;
    worst_fraction = fmin(worst_fraction, f);
    below_half += f < 0.5;
    max_shift = fmax(max_shift, shift[i]);
  }
  double worst_solver = 1.0;
  const double* x = avm_fe_nodes(fe);
  for (size_t e = 0; e < avm_fe_element_count(fe); ++e) {
    double h[24];
    for (int k = 0; k < 8; ++k) memcpy(h + 3 * k, x + 3 * (size_t)hex[8 * e + k], 3 * sizeof(double));
    AvmHexJacobian j;
    avm_fe_hex_jacobian(h, &j);
    worst_solver = fmin(worst_solver, j.min_scaled);
  }
  printf("%s: surface moved max %.4f mm, thinnest %.0f%% of nominal, %zu of %zu nodes below 50%%, solver-point Jacobian "
         "min %.4f (report %.4f), Verdict min %.4f\n",
         label, max_shift, 100.0 * worst_fraction, below_half, nv, worst_solver, r->min_solver_jacobian,
         r->min_scaled_jacobian);
  AVM_CHECK_MSG(max_shift <= AVM_FE_MAX_SURFACE_MOVE + 1e-12, "%s: surface node moved %.4f mm", label, max_shift);
  AVM_CHECK_NEAR(r->max_move, max_shift, 1e-12);
  AVM_CHECK_MSG(worst_fraction >= 0.2 - 1e-9, "%s: a node thinned to %.1f%%", label, 100.0 * worst_fraction);
  AVM_CHECK_MSG((double)below_half <= max_below_half * (double)nv, "%s: %zu nodes below 50%%", label, below_half);
  AVM_CHECK(below_half == r->nodes_below_half);
  AVM_CHECK_MSG(worst_solver > 0.0, "%s: hex with a Jacobian %.4g at a solver point", label, worst_solver);
  AVM_CHECK_NEAR(worst_solver, r->min_solver_jacobian, 1e-12);
  AVM_CHECK(r->min_scaled_jacobian > 0.0);
  free(nominal);
}

/* Valves of many shapes (the template generated on random valve shapes: valid surfaces, as
 * a fit that meets its guarantees gives them): every one exports as a solid meeting the bars,
 * the fitted nodes kept exactly (nothing there is tangled), also with 1 and 4 layers. */
static void test_offset_keeps_surface(void) {
  AvmContext* ctx = avm_context_create();
  unsigned long long lcg = 12345;
#define UNIFORM(lo, hi) \
  ((lcg = lcg * 6364136223846793005ull + 1442695040888963407ull), (lo) + ((hi) - (lo)) * (double)(lcg >> 11) / 9007199254740992.0)
  const int cases = 12;
  for (int c = 0; c < cases; ++c) {
    AvmValveShape shape;
    avm_valve_shape_default(&shape);
    shape.annulus_radius = UNIFORM(9.0, 15.0);
    shape.stj_radius = shape.annulus_radius * UNIFORM(0.85, 1.2);
    shape.sinus_bulge = shape.annulus_radius * UNIFORM(0.15, 0.5);
    shape.commissure_height = UNIFORM(14.0, 22.0);
    shape.crown_exponent = UNIFORM(1.0, 2.5);
    for (int k = 0; k < 3; ++k) {
      shape.hinge_offset[k] = UNIFORM(-1.0, 1.0);
      shape.commissure_angle[k] += UNIFORM(-0.17, 0.17);
    }
    shape.opening = UNIFORM(0.0, 1.0);
    shape.belly_sag = UNIFORM(0.0, 5.0);
    AvmQuadMesh* mesh = NULL;
    AVM_CHECK_STATUS(avm_template_generate(ctx, NULL, &shape, &mesh), AVM_OK);
    if (!mesh) continue;
    AvmFeOptions o;
    avm_fe_options_default(&o);
    o.solid = 1;
    o.layers = c % 3 == 0 ? 1 : c % 3 == 1 ? 2 : 4;
    AvmFeMesh* fe = NULL;
    double t0 = now_s();
    AvmStatus st = avm_fe_mesh_build(ctx, mesh, &o, &fe);
    double seconds = now_s() - t0;
    AVM_CHECK_MSG(st == AVM_OK, "shape %d: %s", c, avm_context_message(ctx));
    if (fe) {
      char label[64];
      snprintf(label, sizeof label, "shape %d (%d layers, %.2f s)", c, o.layers, seconds);
      check_offset_bars(label, fe, 0.005);
      AVM_CHECK(avm_fe_solid_report(fe)->nodes_moved == 0);
      /* The shell keeps the fitted nodes too. */
      AvmFeMesh* shell = NULL;
      AVM_CHECK_STATUS(avm_fe_mesh_build(ctx, mesh, NULL, &shell), AVM_OK);
      if (shell) {
        AVM_CHECK(avm_fe_shell_expansion(shell) == 1);
        AVM_CHECK(memcmp(avm_fe_nodes(shell), avm_quadmesh_points(mesh),
                         3 * avm_quadmesh_point_count(mesh) * sizeof(double)) == 0);
      }
      avm_fe_mesh_destroy(shell);
    }
    avm_fe_mesh_destroy(fe);
    avm_quadmesh_destroy(mesh);
  }
#undef UNIFORM
  avm_context_destroy(ctx);
}

/* The default template's solid: the bars, and built well within the 2 s bar (the figure itself
 * comes from bench_fe_solid.py; a loaded machine gets 5x slack here). */
static void test_default_template_solid(void) {
  AvmContext* ctx = avm_context_create();
  AvmQuadMesh* def = NULL;
  AVM_CHECK_STATUS(avm_template_generate(ctx, NULL, NULL, &def), AVM_OK);
  AvmFeOptions o;
  avm_fe_options_default(&o);
  o.solid = 1;
  AvmFeMesh* fe = NULL;
  double t0 = now_s();
  AVM_CHECK_STATUS(avm_fe_mesh_build(ctx, def, &o, &fe), AVM_OK);
  double seconds = now_s() - t0;
  if (fe) {
    check_offset_bars("default template solid", fe, 0.005);
    printf("default template solid: %.2f s\n", seconds);
    AVM_CHECK_MSG(seconds < 10.0, "default template solid took %.1f s", seconds);
  }
  avm_fe_mesh_destroy(fe);
  avm_quadmesh_destroy(def);
  avm_context_destroy(ctx);
}

/* The solvers' check can fail where Verdict's passes: a hex positive at its 8 corners and
 * centre (Verdict's scaled Jacobian > 0) but negative at a Gauss point: a unit cube with nodes
 * 3 and 7 moved (found by a random search over perturbed cubes, coordinates rounded to 0.01). */
static void test_gauss_point_jacobian(void) {
  const double cube[24] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0, 0, 0, 1, 1, 0, 1, 1, 1, 1, 0, 1, 1};
  AvmHexJacobian j;
  avm_fe_hex_jacobian(cube, &j);
  AVM_CHECK_NEAR(j.min_scaled, 1.0, 1e-12);
  AVM_CHECK_NEAR(j.min_det, 0.125, 1e-12); /* (1/2)^3: the reference cube has edge 2 */
  const double tricky[24] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0.31, 0.18, 0.42, 0, 0, 1, 1, 0, 1, 1, 1, 1, 0.95, 0.81, -0.64};
  avm_fe_hex_jacobian(tricky, &j);
  /* Corners: Verdict's corner Jacobians (points 8..15) and the centre, recomputed by hand. */
  static const int corner[8][4] = {{0, 1, 3, 4}, {1, 2, 0, 5}, {2, 3, 1, 6}, {3, 0, 2, 7},
                                   {4, 7, 5, 0}, {5, 4, 6, 1}, {6, 5, 7, 2}, {7, 6, 4, 3}};
  double worst_corner = 1.0;
  for (int c = 0; c < 8; ++c) {
    double e[3][3];
    for (int k = 0; k < 3; ++k)
      for (int d = 0; d < 3; ++d) e[k][d] = tricky[3 * corner[c][k + 1] + d] - tricky[3 * corner[c][0] + d];
    double det = e[0][0] * (e[1][1] * e[2][2] - e[1][2] * e[2][1]) - e[0][1] * (e[1][0] * e[2][2] - e[1][2] * e[2][0]) +
                 e[0][2] * (e[1][0] * e[2][1] - e[1][1] * e[2][0]);
    worst_corner = fmin(worst_corner, det);
  }
  /* Verdict's centre: the principal axes (sum of the +side nodes minus the -side nodes). */
  static const int axis[3][8] = {{1, 2, 5, 6, 0, 3, 4, 7}, {2, 3, 6, 7, 0, 1, 4, 5}, {4, 5, 6, 7, 0, 1, 2, 3}};
  double ax[3][3];
  for (int a = 0; a < 3; ++a)
    for (int d = 0; d < 3; ++d) {
      ax[a][d] = 0;
      for (int k = 0; k < 4; ++k) ax[a][d] += tricky[3 * axis[a][k] + d] - tricky[3 * axis[a][k + 4] + d];
    }
  const double centre = ax[0][0] * (ax[1][1] * ax[2][2] - ax[1][2] * ax[2][1]) -
                        ax[0][1] * (ax[1][0] * ax[2][2] - ax[1][2] * ax[2][0]) +
                        ax[0][2] * (ax[1][0] * ax[2][1] - ax[1][1] * ax[2][0]);
  AVM_CHECK_MSG(centre > 0.0, "the hand-made hex should be positive at its centre (%g)", centre);
  char where[32];
  printf("hand-made hex: corner determinants >= %.4f, solver points min scaled %.4f at the %s\n", worst_corner,
         j.min_scaled, avm_fe_hex_point_name(j.worst_point, where, sizeof where));
  AVM_CHECK_MSG(worst_corner > 0.0, "the hand-made hex should be positive at its corners (%g)", worst_corner);
  AVM_CHECK_MSG(j.min_det < 0.0 && j.min_scaled < 0.0, "the hand-made hex should be negative inside (%g)", j.min_det);
  AVM_CHECK_MSG(j.worst_point >= 0 && j.worst_point < 8, "the worst point should be a Gauss point (%d)", j.worst_point);
}

/* Crumpled leaflet corners, like a fit that misses its guarantees makes near a commissure:
 * rows 1-5 of columns 0-4 of leaflet 0 of the coarse template squeezed to 5% of their distance
 * from the attachment row, plus uniform noise of +-0.3 mm per coordinate (own LCG, 8 seeds).
 * The export keeps the fitted surface, so each is either a solid that meets the bars or
 * refused with the cell named (never a solid whose surface was moved more than 0.1 mm). */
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
  int exported = 0, refused = 0, seeds = 8, shell_plain = 0;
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
    if (st == AVM_OK) {
      ++exported;
      char label[64];
      snprintf(label, sizeof label, "crumpled seed %d", seed);
      check_offset_bars(label, fe, 1.0); /* this input is no valid fit: the 0.5 % bar is not owed */
    } else {
      ++refused;
      AVM_CHECK(st == AVM_ERR_NUMERIC && fe == NULL);
      AVM_CHECK_CONTAINS(avm_context_message(ctx), "surface cell");
      AVM_CHECK_CONTAINS(avm_context_message(ctx), "leaflet0 cell row");
      printf("  crumpled seed %d refused: %.160s...\n", seed, avm_context_message(ctx));
    }
    avm_fe_mesh_destroy(fe);
    /* The shell keeps the input's nodes exactly, tangled or not (its offset holds every node). */
    AvmFeMesh* shell = NULL;
    AVM_CHECK_STATUS(avm_fe_mesh_build(ctx, mesh, NULL, &shell), AVM_OK);
    if (shell) {
      AVM_CHECK_MSG(memcmp(avm_fe_nodes(shell), x, 3 * n * sizeof(double)) == 0, "crumpled seed %d: shell nodes moved", seed);
      AVM_CHECK(avm_fe_solid_report(shell)->nodes_moved == 0);
      if (st != AVM_OK) shell_plain += !avm_fe_shell_expansion(shell);
    }
    avm_fe_mesh_destroy(shell);
  }
  printf("crumpled leaflet corners: %d of %d seeds exported, %d refused naming the cell; shells kept every node "
         "(%d without normals)\n", exported, seeds, refused, shell_plain);
  AVM_CHECK_MSG(refused >= 1, "no seed was refused: the test no longer exercises the refusal");
  free(x);
  free(x0);
  avm_quadmesh_destroy(mesh);
  avm_context_destroy(ctx);
}

/* Sharp wall kinks, as a fit that meets its guarantees can give where leaflet attachment rows
 * meet the wall: the default template with its profile bent outward by theta over a band of
 * height band just below the lowest leaflet node (a radial scaling r' = r (1 + sigma sin(theta) /
 * r_ref) with sigma the height into the band, z' = z0 + sigma cos(theta) above z0), so the wall
 * turns by theta into the band (the offset's concave side: the columns of a 1.8 mm wall grown
 * outward converge there) and back by theta above it (convex). Angles 70, 80, 90 deg, bands
 * 0.4 and 1.5 mm: each exports as a solid meeting the bars with the fitted nodes kept. */
static void test_kinked_wall(void) {
  AvmContext* ctx = avm_context_create();
  AvmQuadMesh* mesh = NULL;
  AVM_CHECK_STATUS(avm_template_generate(ctx, NULL, NULL, &mesh), AVM_OK);
  if (!mesh) {
    avm_context_destroy(ctx);
    return;
  }
  const size_t n = avm_quadmesh_point_count(mesh);
  const AvmComponentGrid* wall = avm_quadmesh_find_grid(mesh, AVM_COMPONENT_WALL);
  double* x0 = (double*)malloc(3 * n * sizeof(double));
  double* x = (double*)malloc(3 * n * sizeof(double));
  memcpy(x0, avm_quadmesh_points(mesh), 3 * n * sizeof(double));
  double zmin_leaflet = INFINITY, zmin_wall = INFINITY, r_ref = 0.0;
  const int32_t wall_nodes = wall->nu * wall->nv;
  for (size_t i = 0; i < n; ++i) {
    if ((int32_t)i >= wall->first_node && (int32_t)i < wall->first_node + wall_nodes)
      zmin_wall = fmin(zmin_wall, x0[3 * i + 2]);
    else
      zmin_leaflet = fmin(zmin_leaflet, x0[3 * i + 2]);
  }
  const double angles[3] = {70.0, 80.0, 90.0}, bands[2] = {0.4, 1.5};
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 2; ++b) {
      const double theta = angles[a] * acos(-1.0) / 180.0, band = bands[b];
      const double z0 = zmin_leaflet - band - 1.0;
      AVM_CHECK(z0 > zmin_wall + 2.0);
      /* r_ref: the wall's mean radius at z0 (nodes within 1 mm of it). */
      double sum = 0.0;
      int count = 0;
      for (int32_t i = wall->first_node; i < wall->first_node + wall_nodes; ++i)
        if (fabs(x0[3 * i + 2] - z0) < 1.0) sum += hypot(x0[3 * i], x0[3 * i + 1]), ++count;
      r_ref = count ? sum / count : 12.0;
      for (size_t i = 0; i < n; ++i) {
        const double* p = x0 + 3 * i;
        const double sigma = fmin(fmax(p[2] - z0, 0.0), band);
        const double scale = 1.0 + sigma * sin(theta) / r_ref;
        x[3 * i] = p[0] * scale;
        x[3 * i + 1] = p[1] * scale;
        x[3 * i + 2] = p[2] <= z0 ? p[2] : z0 + sigma * cos(theta) + fmax(p[2] - z0 - band, 0.0);
      }
      AVM_CHECK_STATUS(avm_quadmesh_set_points(ctx, mesh, x), AVM_OK);
      AvmFeOptions o;
      avm_fe_options_default(&o);
      o.solid = 1;
      AvmFeMesh* fe = NULL;
      const double t0 = now_s();
      AvmStatus st = avm_fe_mesh_build(ctx, mesh, &o, &fe);
      const double seconds = now_s() - t0;
      AVM_CHECK_MSG(st == AVM_OK, "kink %.0f deg over %.1f mm: %s", angles[a], band, avm_context_message(ctx));
      if (fe) {
        char label[96];
        snprintf(label, sizeof label, "wall kink %.0f deg over %.1f mm (%.2f s)", angles[a], band, seconds);
        check_offset_bars(label, fe, 0.005);
        AVM_CHECK(avm_fe_solid_report(fe)->nodes_moved == 0);
      }
      avm_fe_mesh_destroy(fe);
    }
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
  /* 1/100 of 80 mmHg: the demo step is geometrically nonlinear (NLGEOM), which CalculiX solves
   * in one increment here; at 80 mmHg the shells' nonlinear step does not finish. */
  o.demo_pressure = 1.07e-4;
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
  test_gauss_point_jacobian();
  test_default_template_solid();
  test_offset_keeps_surface();
  test_crumpled_leaflets();
  test_kinked_wall();
  test_calculix();
  return AVM_TEST_EXIT_CODE();
}
