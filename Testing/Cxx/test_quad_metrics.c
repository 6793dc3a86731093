/* The quad and hex quality kernels (core/avm_quad_metrics.c) against Verdict through
 * vtkMeshQuality (avm_quad_quality for quads, avm_fe_scaled_jacobian for hexes), on random
 * and degenerate cells, and the "folded corner" property of the per-node corner sine. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "avm/avm_quality.h"
#include "avm_fe_internal.h"
#include "avm_quad_metrics.h"
#include "avm_test.h"

static unsigned g_seed = 2024u;

/* Uniform in [lo, hi) from a fixed LCG (reproducible on every platform). */
static double uniform(double lo, double hi) {
  g_seed = g_seed * 1103515245u + 12345u;
  return lo + (hi - lo) * (double)((g_seed >> 8) % 1000003u) / 1000003.0;
}

enum { kQuads = 600 };

/* Quad families, 4 nodes each at xyz + 12 c: a jittered unit square (small to large jitter,
 * so warped, skewed, concave and bow-tie quads all occur), a rotated and stretched square,
 * and fully random points. */
static void random_quads(double* xyz, int32_t* quads, size_t n) {
  for (size_t c = 0; c < n; ++c) {
    double* p = xyz + 12 * c;
    int family = (int)(c % 3);
    const double sq[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
    double jitter = family == 0 ? 0.05 + 0.5 * (double)c / (double)n : 0.1;
    double sx = uniform(0.2, 3.0), sy = uniform(0.2, 3.0), a = uniform(0, 6.283), b = uniform(0, 3.14);
    for (int k = 0; k < 4; ++k) {
      if (family == 2) {
        for (int d = 0; d < 3; ++d) p[3 * k + d] = uniform(-1, 1);
        continue;
      }
      double u = sx * (sq[k][0] + uniform(-jitter, jitter)), v = sy * (sq[k][1] + uniform(-jitter, jitter));
      double w = uniform(-jitter, jitter);
      /* rotate about z by a, then about x by b */
      double x = cos(a) * u - sin(a) * v, y = sin(a) * u + cos(a) * v;
      p[3 * k + 0] = x + 5.0;
      p[3 * k + 1] = cos(b) * y - sin(b) * w;
      p[3 * k + 2] = sin(b) * y + cos(b) * w - 2.0;
    }
    for (int k = 0; k < 4; ++k) quads[4 * c + k] = (int32_t)(4 * c + (size_t)k);
  }
}

/* Verdict's value of metric for each quad (vtkMeshQuality). */
static double* verdict_quads(AvmContext* ctx, const double* xyz, const int32_t* quads, size_t n, AvmQuadMetric metric) {
  AvmQuadMesh* m = avm_quadmesh_create(ctx, 4 * n, xyz, n, quads, NULL);
  AVM_CHECK_MSG(m != NULL, "%s", avm_context_message(ctx));
  double* v = (double*)calloc(n, sizeof(double));
  if (m) AVM_CHECK_STATUS(avm_quad_quality(ctx, m, metric, v), AVM_OK);
  avm_quadmesh_destroy(m);
  return v;
}

static void test_quads_against_verdict(AvmContext* ctx) {
  double* xyz = (double*)malloc(12 * kQuads * sizeof(double));
  int32_t* quads = (int32_t*)malloc(4 * kQuads * sizeof(int32_t));
  random_quads(xyz, quads, kQuads);
  double* sj = verdict_quads(ctx, xyz, quads, kQuads, AVM_QUAD_SCALED_JACOBIAN);
  double* amin = verdict_quads(ctx, xyz, quads, kQuads, AVM_QUAD_MIN_ANGLE);
  double* amax = verdict_quads(ctx, xyz, quads, kQuads, AVM_QUAD_MAX_ANGLE);
  int bad_sj = 0, bad_min = 0, bad_max = 0, inverted = 0, convex = 0;
  double worst_sj = 0, worst_angle = 0;
  for (size_t c = 0; c < kQuads; ++c) {
    const int32_t* q = quads + 4 * c;
    double n[3], lo, hi;
    double len = avm_quad_diagonal_normal(xyz, q, n);
    AVM_CHECK(len > 0 && fabs(n[0] * n[0] + n[1] * n[1] + n[2] * n[2] - 1.0) < 1e-12);
    double s = avm_quad_min_corner_sine(xyz, q, n);
    avm_quad_angle_range(xyz, q, &lo, &hi);
    if (s <= 0) ++inverted;
    worst_sj = fmax(worst_sj, fabs(s - sj[c]));
    if (fabs(s - sj[c]) > 1e-9) ++bad_sj;
    worst_angle = fmax(worst_angle, fabs(lo - amin[c]));
    if (fabs(lo - amin[c]) > 1e-7) ++bad_min;
    if (s > 0) { /* convex: the largest angle is Verdict's maximum angle */
      ++convex;
      if (fabs(hi - amax[c]) > 1e-7) ++bad_max;
    }
    AVM_CHECK(lo <= hi && lo >= 0 && hi <= 180);
    /* the per-node form with every node's direction = the quad normal is the same number */
    double dirs[12];
    for (int k = 0; k < 4; ++k) memcpy(dirs + 3 * k, n, sizeof n);
    int32_t local[4] = {0, 1, 2, 3};
    double pts[12];
    for (int k = 0; k < 4; ++k) memcpy(pts + 3 * k, xyz + 3 * q[k], 3 * sizeof(double));
    AVM_CHECK(avm_quad_min_corner_sine_nodes(pts, local, dirs) == s);
  }
  AVM_CHECK_MSG(bad_sj == 0, "%d of %d scaled Jacobians differ from Verdict (worst %g)", bad_sj, kQuads, worst_sj);
  AVM_CHECK_MSG(bad_min == 0, "%d of %d minimum angles differ from Verdict (worst %g deg)", bad_min, kQuads, worst_angle);
  AVM_CHECK_MSG(bad_max == 0, "%d of %d convex quads' maximum angles differ from Verdict", bad_max, convex);
  /* both families occur, or the comparison proved little */
  AVM_CHECK_MSG(inverted > 20 && convex > 200, "%d inverted, %d convex quads", inverted, convex);
  free(sj);
  free(amin);
  free(amax);
  free(quads);
  free(xyz);
}

static void test_degenerate_quads(AvmContext* ctx) {
  const double up[3] = {0, 0, 1};
  const int32_t q[4] = {0, 1, 2, 3};
  /* the unit square: every corner sine 1, every angle 90 */
  const double square[12] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0};
  double n[3], lo, hi;
  AVM_CHECK(avm_quad_diagonal_normal(square, q, n) == 2.0 && n[2] == 1.0);
  AVM_CHECK(avm_quad_min_corner_sine(square, q, up) == 1.0);
  avm_quad_angle_range(square, q, &lo, &hi);
  AVM_CHECK_NEAR(lo, 90.0, 1e-12);
  AVM_CHECK_NEAR(hi, 90.0, 1e-12);
  /* seen from below, every corner is folded */
  const double down[3] = {0, 0, -1};
  AVM_CHECK(avm_quad_min_corner_sine(square, q, down) == -1.0);
  /* two coincident nodes: a zero-length edge counts as folded (-1) and as a 0-degree corner */
  const double collapsed[12] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 1, 1, 0};
  AVM_CHECK(avm_quad_min_corner_sine(collapsed, q, up) == -1.0);
  avm_quad_angle_range(collapsed, q, &lo, &hi);
  AVM_CHECK(lo == 0.0);
  /* all four nodes in one point: no normal, folded, no crash */
  const double point[12] = {1, 2, 3, 1, 2, 3, 1, 2, 3, 1, 2, 3};
  AVM_CHECK(avm_quad_diagonal_normal(point, q, n) == 0.0 && n[0] == 0 && n[1] == 0 && n[2] == 0);
  AVM_CHECK(avm_quad_min_corner_sine(point, q, up) == -1.0);
  /* a bow-tie (nodes 2 and 3 swapped) and a concave dart: Verdict calls both not valid (<= 0),
   * and so does the corner sine about the diagonal normal */
  const double bowtie[12] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0};
  const double dart[12] = {0, 0, 0, 2, 0, 0, 0.5, 0.5, 0, 0, 2, 0};
  const double* cells[2] = {bowtie, dart};
  for (int i = 0; i < 2; ++i) {
    double* sj = verdict_quads(ctx, cells[i], q, 1, AVM_QUAD_SCALED_JACOBIAN);
    avm_quad_diagonal_normal(cells[i], q, n);
    double s = avm_quad_min_corner_sine(cells[i], q, n);
    AVM_CHECK_MSG(s <= 0 && sj[0] <= 0, "cell %d: ours %g, Verdict %g", i, s, sj[0]);
    free(sj);
  }
  /* collinear nodes: a zero corner sine, a straight (180 degree) corner */
  const double flat[12] = {0, 0, 0, 1, 0, 0, 2, 0, 0, 1, 1, 0};
  avm_quad_diagonal_normal(flat, q, n);
  AVM_CHECK(fabs(avm_quad_min_corner_sine(flat, q, n)) < 1e-15);
  avm_quad_angle_range(flat, q, &lo, &hi);
  AVM_CHECK_NEAR(hi, 180.0, 1e-6);
}

/* Verdict's hex scaled Jacobian of each hex (vtkMeshQuality through the FE bridge). */
static double* verdict_hexes(AvmContext* ctx, double* xyz, int32_t* conn, size_t n) {
  AvmFeMesh fe;
  memset(&fe, 0, sizeof fe);
  fe.solid = 1;
  fe.nodes_per_element = 8;
  fe.n_nodes = 8 * n;
  fe.n_elements = n;
  fe.xyz = xyz;
  fe.conn = conn;
  double* v = (double*)calloc(n, sizeof(double));
  AVM_CHECK_STATUS(avm_fe_scaled_jacobian(ctx, &fe, v), AVM_OK);
  return v;
}

enum { kHexes = 400 };

static void test_hexes_against_verdict(AvmContext* ctx) {
  double* xyz = (double*)malloc(24 * kHexes * sizeof(double));
  int32_t* conn = (int32_t*)malloc(8 * kHexes * sizeof(int32_t));
  const double cube[8][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}};
  for (size_t h = 0; h < kHexes; ++h) {
    double jitter = 0.02 + 0.6 * (double)h / kHexes; /* from nearly cubes to tangled hexes */
    double s[3] = {uniform(0.1, 2), uniform(0.1, 2), uniform(0.05, 1)};
    for (int k = 0; k < 8; ++k) {
      for (int d = 0; d < 3; ++d) xyz[24 * h + 3 * k + d] = s[d] * (cube[k][d] + uniform(-jitter, jitter)) + (double)d;
      conn[8 * h + k] = (int32_t)(8 * h + (size_t)k);
    }
  }
  double* sj = verdict_hexes(ctx, xyz, conn, kHexes);
  int bad = 0, folded = 0;
  double worst = 0;
  for (size_t h = 0; h < kHexes; ++h) {
    double ours = avm_hex_scaled_jacobian(xyz, conn + 8 * h);
    worst = fmax(worst, fabs(ours - sj[h]));
    if (fabs(ours - sj[h]) > 1e-9) ++bad;
    folded += ours <= 0;
  }
  AVM_CHECK_MSG(bad == 0, "%d of %d hex scaled Jacobians differ from Verdict (worst %g)", bad, kHexes, worst);
  AVM_CHECK_MSG(folded > 10 && folded < kHexes - 100, "%d of %d hexes folded", folded, kHexes);
  /* the unit cube is 1; a hex with its top face on its bottom face is folded */
  int32_t ids[8] = {0, 1, 2, 3, 4, 5, 6, 7};
  double c[24];
  memcpy(c, cube, sizeof c);
  AVM_CHECK_NEAR(avm_hex_scaled_jacobian(c, ids), 1.0, 1e-15);
  for (int k = 4; k < 8; ++k) c[3 * k + 2] = 0.0;
  AVM_CHECK(avm_hex_scaled_jacobian(c, ids) == -1.0);
  free(sj);
  free(conn);
  free(xyz);
}

/* The per-node corner sine says whether a hex column grown along the node directions folds
 * however thin it is: for a thin column (0.001 of the edge length) the hex scaled Jacobian
 * is within 0.01 of the smaller of the per-node corner sine and the centre's value, and it is
 * <= 0 wherever a corner sine is clearly negative. */
static void test_node_directions_predict_folds(void) {
  int bad = 0, folded = 0;
  for (int it = 0; it < 500; ++it) {
    double x[24];
    const double sq[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
    double dirs[12];
    for (int k = 0; k < 4; ++k) {
      x[3 * k] = sq[k][0] + uniform(-0.3, 0.3);
      x[3 * k + 1] = sq[k][1] + uniform(-0.3, 0.3);
      x[3 * k + 2] = uniform(-0.2, 0.2);
      double d[3] = {uniform(-2.5, 2.5), uniform(-2.5, 2.5), 1.0};
      double l = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
      for (int e = 0; e < 3; ++e) dirs[3 * k + e] = d[e] / l;
    }
    for (int k = 0; k < 4; ++k)
      for (int e = 0; e < 3; ++e) x[12 + 3 * k + e] = x[3 * k + e] + 1e-3 * dirs[3 * k + e];
    const int32_t q[4] = {0, 1, 2, 3}, hex[8] = {0, 1, 2, 3, 4, 5, 6, 7};
    double m = avm_quad_min_corner_sine_nodes(x, q, dirs);
    double j = avm_hex_scaled_jacobian(x, hex);
    if (j > m + 0.01) ++bad; /* the hex is never better than its corners */
    if (m < -0.02 && j > 0) ++bad;
    folded += m < 0;
  }
  AVM_CHECK_MSG(bad == 0, "%d of 500 thin columns disagree with their corner sines", bad);
  AVM_CHECK_MSG(folded > 20, "only %d folded corners drawn", folded);
}

/* The fold definition: on a flat 3 x 3 node patch (4 quads around the centre node 4) the node
 * normal is +z and every corner's margin is its sine (1 for the square grid); the centre dragged
 * past its right neighbour folds the corners there (margin < AVM_QUAD_FOLD_MARGIN) while a small
 * move keeps them valid. */
static void test_fold_definition(void) {
  double x[27];
  for (int j = 0; j < 3; ++j)
    for (int i = 0; i < 3; ++i) x[3 * (3 * j + i)] = i, x[3 * (3 * j + i) + 1] = j, x[3 * (3 * j + i) + 2] = 0;
  const int32_t quads[16] = {0, 1, 4, 3, 1, 2, 5, 4, 3, 4, 7, 6, 4, 5, 8, 7};
  const int32_t around[4] = {0, 1, 2, 3};
  double n[3];
  AVM_CHECK(fabs(avm_quad_node_normal(x, quads, around, 4, n) - 8.0) < 1e-12);
  AVM_CHECK(fabs(n[2] - 1.0) < 1e-12 && fabs(n[0]) < 1e-12 && fabs(n[1]) < 1e-12);
  for (int q = 0; q < 4; ++q)
    for (int k = 0; k < 4; ++k) AVM_CHECK(fabs(avm_quad_corner_margin(x, quads + 4 * q, k, n) - 1.0) < 1e-12);
  x[3 * 4] = 1.2; /* a small move: still valid */
  avm_quad_node_normal(x, quads, around, 4, n);
  double worst = 1;
  for (int q = 0; q < 4; ++q)
    for (int k = 0; k < 4; ++k) worst = fmin(worst, avm_quad_corner_margin(x, quads + 4 * q, k, n));
  AVM_CHECK_MSG(worst >= AVM_QUAD_FOLD_MARGIN, "small move: margin %.3f", worst);
  x[3 * 4] = 2.5; /* past node 5: the quads on the right fold over */
  avm_quad_node_normal(x, quads, around, 4, n);
  worst = 1;
  for (int q = 0; q < 4; ++q)
    for (int k = 0; k < 4; ++k) worst = fmin(worst, avm_quad_corner_margin(x, quads + 4 * q, k, n));
  AVM_CHECK_MSG(worst < 0, "folded patch: margin %.3f", worst);
}

int main(void) {
  AvmContext* ctx = avm_context_create();
  test_quads_against_verdict(ctx);
  test_degenerate_quads(ctx);
  test_hexes_against_verdict(ctx);
  test_node_directions_predict_folds();
  test_fold_definition();
  avm_context_destroy(ctx);
  return AVM_TEST_EXIT_CODE();
}
