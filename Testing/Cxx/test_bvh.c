/* The closest-point BVH (core/avm_bvh.c) and the closest-point kernel it uses
 * (core/avm_closest_point.c): exact against brute force, line hits, degenerate triangles. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "avm/avm_template.h"
#include "avm_bvh.h"
#include "avm_closest_point.h"
#include "avm_quad_metrics.h"
#include "avm_test.h"
#include "small_template.h"

static double dist(const double a[3], const double b[3]) {
  return sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) + (a[2] - b[2]) * (a[2] - b[2]));
}

/* The spatial index is exact: it agrees with brute force on random queries near the template. */
static void test_bvh_exact(AvmContext* ctx) {
  AvmQuadMesh* m = small_template(ctx, 36);
  const double* x = avm_quadmesh_points(m);
  size_t nq = avm_quadmesh_quad_count(m), np = avm_quadmesh_point_count(m);
  int32_t* tris = (int32_t*)malloc(6 * nq * sizeof(int32_t));
  for (size_t c = 0; c < nq; ++c) {
    const int32_t* q = avm_quadmesh_quads(m) + 4 * c;
    int32_t t6[6] = {q[0], q[1], q[2], q[0], q[2], q[3]};
    memcpy(tris + 6 * c, t6, sizeof t6);
  }
  AvmBvh* tri_tree = avm_bvh_build(ctx, x, np, tris, 2 * nq);
  AvmBvh* pt_tree = avm_bvh_build(ctx, x, np, NULL, 0);
  AVM_CHECK(tri_tree && pt_tree);
  unsigned seed = 12345u;
  int bad = 0;
  for (int i = 0; i < 300; ++i) {
    double q[3];
    for (int k = 0; k < 3; ++k) {
      seed = seed * 1103515245u + 12345u;
      q[k] = ((seed >> 8) % 100000) / 100000.0 * 50.0 - 25.0;
    }
    q[2] = q[2] * 0.8 + 8.0;
    double best_t = INFINITY, best_p = INFINITY;
    for (size_t t = 0; t < 2 * nq; ++t) {
      double c[3];
      avm_closest_point_on_triangle(q, x + 3 * tris[3 * t], x + 3 * tris[3 * t + 1], x + 3 * tris[3 * t + 2], c);
      double d = sqrt((c[0] - q[0]) * (c[0] - q[0]) + (c[1] - q[1]) * (c[1] - q[1]) + (c[2] - q[2]) * (c[2] - q[2]));
      if (d < best_t) best_t = d;
    }
    for (size_t v = 0; v < np; ++v) {
      const double* p = x + 3 * v;
      double d = sqrt((p[0] - q[0]) * (p[0] - q[0]) + (p[1] - q[1]) * (p[1] - q[1]) + (p[2] - q[2]) * (p[2] - q[2]));
      if (d < best_p) best_p = d;
    }
    if (fabs(avm_bvh_closest(tri_tree, q, NULL, NULL) - best_t) > 1e-12) ++bad;
    if (fabs(avm_bvh_closest(pt_tree, q, NULL, NULL) - best_p) > 1e-12) ++bad;
  }
  AVM_CHECK_MSG(bad == 0, "%d of 600 queries disagree with brute force", bad);
  /* Line hits: the line through a point 0.25 mm off a quad's centre along its normal, in
   * the opposite direction, hits the triangles within |t| <= t_max, on them, nearest |t| first. */
  int line_bad = 0;
  for (size_t c = 0; c < nq; c += 5) {
    const int32_t* quad = avm_quadmesh_quads(m) + 4 * c;
    double n[3], o[3], d[3], hit[3];
    avm_quad_diagonal_normal(x, quad, n);
    for (int k = 0; k < 3; ++k) {
      o[k] = 0.25 * (x[3 * quad[0] + k] + x[3 * quad[1] + k] + x[3 * quad[2] + k] + x[3 * quad[3] + k]) + 0.25 * n[k];
      d[k] = -n[k];
    }
    double t = avm_bvh_line_hit(tri_tree, o, d, 5.0, hit, NULL);
    if (!isfinite(t) || fabs(t) > 0.5 || avm_bvh_closest(tri_tree, hit, NULL, NULL) > 1e-9) ++line_bad;
  }
  AVM_CHECK_MSG(line_bad == 0, "%d line hits off the mesh", line_bad);
  const double far_o[3] = {1000, 1000, 1000}, far_d[3] = {1, 0, 0};
  AVM_CHECK(!isfinite(avm_bvh_line_hit(tri_tree, far_o, far_d, 10.0, NULL, NULL)));
  AVM_CHECK(!isfinite(avm_bvh_line_hit(pt_tree, x, far_d, 10.0, NULL, NULL)));
  /* Closest point on a triangle: face, edge and vertex regions, and a degenerate triangle. */
  const double a[3] = {0, 0, 0}, b[3] = {2, 0, 0}, c[3] = {0, 2, 0}, e[3] = {4, 0, 0};
  double out[3];
  avm_closest_point_on_triangle((const double[3]){0.5, 0.5, 3}, a, b, c, out);
  AVM_CHECK(out[0] == 0.5 && out[1] == 0.5 && out[2] == 0.0);
  avm_closest_point_on_triangle((const double[3]){2, 2, 0}, a, b, c, out);
  AVM_CHECK_NEAR(out[0], 1.0, 1e-15);
  AVM_CHECK_NEAR(out[1], 1.0, 1e-15);
  avm_closest_point_on_triangle((const double[3]){-1, -1, 1}, a, b, c, out);
  AVM_CHECK(out[0] == 0.0 && out[1] == 0.0 && out[2] == 0.0);
  avm_closest_point_on_triangle((const double[3]){3, 1, 0}, a, b, e, out);
  AVM_CHECK_NEAR(out[0], 3.0, 1e-15);
  AVM_CHECK_NEAR(out[1], 0.0, 1e-15);
  avm_bvh_destroy(tri_tree);
  avm_bvh_destroy(pt_tree);
  free(tris);
  avm_quadmesh_destroy(m);
}

/* Random triangles, degenerate ones among them: the closest point lies on the triangle and no
 * point of a fine barycentric sampling of it is nearer. */
static void test_closest_point_random(void) {
  unsigned seed = 777u;
  int bad = 0;
  for (int it = 0; it < 400; ++it) {
    double v[4][3];
    for (int i = 0; i < 4; ++i)
      for (int k = 0; k < 3; ++k) {
        seed = seed * 1103515245u + 12345u;
        v[i][k] = ((seed >> 8) % 100000) / 100000.0 * 4.0 - 2.0;
      }
    if (it % 4 == 1) memcpy(v[2], v[1], sizeof v[2]); /* two corners coincide */
    if (it % 4 == 2)                                   /* collinear corners */
      for (int k = 0; k < 3; ++k) v[2][k] = 0.3 * v[0][k] + 0.7 * v[1][k];
    double out[3];
    avm_closest_point_on_triangle(v[3], v[0], v[1], v[2], out);
    double d = dist(v[3], out), best = INFINITY;
    for (int i = 0; i <= 60; ++i)
      for (int j = 0; i + j <= 60; ++j) {
        double s = i / 60.0, t = j / 60.0, p[3];
        for (int k = 0; k < 3; ++k) p[k] = v[0][k] + s * (v[1][k] - v[0][k]) + t * (v[2][k] - v[0][k]);
        double dp = dist(v[3], p);
        if (dp < best) best = dp;
      }
    /* out must be no farther than the best sample, and itself near the triangle's samples */
    if (d > best + 1e-12) ++bad;
    if (best - d > 0.2) ++bad; /* 4 mm triangles sampled every 1/60: a sample lies within ~0.1 */
  }
  AVM_CHECK_MSG(bad == 0, "%d of 400 random closest points wrong", bad);
  const double a[3] = {0, 0, 0}, b[3] = {2, 0, 0}, p[3] = {1, 3, 0}, q[3] = {-1, 1, 0};
  double out[3];
  AVM_CHECK(avm_closest_point_on_segment(p, a, b, out) == 0.5); /* the parameter along [a, b] */
  AVM_CHECK(out[0] == 1.0 && out[1] == 0.0 && out[2] == 0.0);
  AVM_CHECK(avm_closest_point_on_segment(q, a, b, out) == 0.0); /* clamped */
  AVM_CHECK(out[0] == 0.0 && out[1] == 0.0);
  const double r[3] = {7, -1, 2};
  AVM_CHECK(avm_closest_point_on_segment(r, a, b, out) == 1.0);
  AVM_CHECK(out[0] == 2.0 && out[1] == 0.0 && out[2] == 0.0);
  AVM_CHECK(avm_closest_point_on_segment(p, a, a, out) == 0.0);
  AVM_CHECK(out[0] == 0.0 && out[1] == 0.0);
}

int main(void) {
  AvmContext* ctx = avm_context_create();
  test_bvh_exact(ctx);
  test_closest_point_random();
  AVM_CHECK(avm_bvh_build(ctx, NULL, 3, NULL, 0) == NULL);
  avm_context_destroy(ctx);
  return AVM_TEST_EXIT_CODE();
}
