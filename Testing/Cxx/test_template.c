#define _POSIX_C_SOURCE 200809L
/* The structured quad template: layout, node sets, landmarks, quality, determinism, and
 * that the shipped Resources/Templates file is exactly what the generator makes. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "avm/avm_io.h"
#include "avm/avm_quality.h"
#include "avm/avm_template.h"
#include "avm_test.h"

static double distance(const double* a, const double* b) {
  double d[3] = {a[0] - b[0], a[1] - b[1], a[2] - b[2]};
  return sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
}

static void test_layout(const AvmQuadMesh* m) {
  AvmTemplateParams p;
  avm_template_params_default(&p);
  const size_t wall_nodes = (size_t)p.wall_columns * (size_t)(p.wall_rows_below + p.wall_rows_above + 1);
  AVM_CHECK(avm_quadmesh_point_count(m) == wall_nodes + 3u * (size_t)(p.leaflet_u * p.leaflet_v));
  AVM_CHECK_MSG(avm_quadmesh_point_count(m) > 9000 && avm_quadmesh_point_count(m) < 11000, "%zu nodes",
                avm_quadmesh_point_count(m));
  AVM_CHECK(avm_quadmesh_grid_count(m) == 4);
  const int32_t* comp = avm_quadmesh_components(m);
  size_t per[4] = {0, 0, 0, 0};
  for (size_t c = 0; c < avm_quadmesh_quad_count(m); ++c) per[comp[c]]++;
  AVM_CHECK(per[0] == (size_t)p.wall_columns * (size_t)(p.wall_rows_below + p.wall_rows_above));
  for (int k = 1; k < 4; ++k) AVM_CHECK(per[k] == (size_t)((p.leaflet_u - 1) * (p.leaflet_v - 1)));
  static const char* const sets[] = {"wall_inflow", "wall_outflow", "wall_attachment0", "wall_attachment1",
                                     "wall_attachment2", "leaflet0_attachment", "leaflet1_free_edge",
                                     "leaflet2_side_end"};
  for (size_t i = 0; i < sizeof sets / sizeof sets[0]; ++i) {
    size_t n = 0;
    AVM_CHECK_MSG(avm_quadmesh_find_node_set(m, sets[i], &n) && n > 0, "node set %s", sets[i]);
  }
  for (int i = 0; i < AVM_VALVE_LANDMARK_COUNT; ++i)
    AVM_CHECK_MSG(avm_quadmesh_find_landmark(m, avm_valve_landmark_label(i)) >= 0, "landmark %s",
                  avm_valve_landmark_label(i));
}

/* Landmarks are where the anatomy says: hinges lowest on their attachment line,
 * commissures the shared end of two wall attachment curves, on the crown. */
static void test_landmark_geometry(const AvmQuadMesh* m) {
  const double* x = avm_quadmesh_points(m);
  AvmValveShape shape;
  avm_valve_shape_default(&shape);
  for (int k = 0; k < 3; ++k) {
    char name[32];
    snprintf(name, sizeof name, "leaflet%d_attachment", k);
    size_t n = 0;
    const int32_t* ids = avm_quadmesh_find_node_set(m, name, &n);
    char hname[4] = {'H', (char)('0' + k), 0};
    int32_t h = avm_quadmesh_find_landmark(m, hname);
    for (size_t i = 0; i < n; ++i) AVM_CHECK(x[3 * h + 2] <= x[3 * ids[i] + 2] + 1e-9);
    double expect[3];
    avm_valve_hinge_point(&shape, k, expect);
    AVM_CHECK_NEAR(distance(x + 3 * h, expect), 0.0, 1e-9);
    avm_valve_commissure_point(&shape, k, expect);
    static const char* const cnames[3] = {"C01", "C12", "C20"};
    int32_t c = avm_quadmesh_find_landmark(m, cnames[k]);
    AVM_CHECK_MSG(distance(x + 3 * c, expect) < 1e-9, "%s off by %g", cnames[k], distance(x + 3 * c, expect));
    /* C01 ends wall_attachment0 and starts wall_attachment1. */
    snprintf(name, sizeof name, "wall_attachment%d", k);
    const int32_t* wa = avm_quadmesh_find_node_set(m, name, &n);
    snprintf(name, sizeof name, "wall_attachment%d", (k + 1) % 3);
    size_t n2 = 0;
    const int32_t* wb = avm_quadmesh_find_node_set(m, name, &n2);
    AVM_CHECK(wa[n - 1] == c && wb[0] == c);
  }
  /* The leaflet's attachment line lies on the wall's attachment curve (as a curve). */
  size_t n = 0, nw = 0;
  const int32_t* la = avm_quadmesh_find_node_set(m, "leaflet1_attachment", &n);
  const int32_t* wa = avm_quadmesh_find_node_set(m, "wall_attachment1", &nw);
  for (size_t i = 0; i < n; ++i) {
    double best = 1e30;
    for (size_t j = 0; j + 1 < nw; ++j) {
      const double *a = x + 3 * wa[j], *b = x + 3 * wa[j + 1], *q = x + 3 * la[i];
      double ab[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, aq[3] = {q[0] - a[0], q[1] - a[1], q[2] - a[2]};
      double t = (ab[0] * aq[0] + ab[1] * aq[1] + ab[2] * aq[2]) / (ab[0] * ab[0] + ab[1] * ab[1] + ab[2] * ab[2]);
      t = t < 0 ? 0 : (t > 1 ? 1 : t);
      double pnt[3] = {a[0] + t * ab[0], a[1] + t * ab[1], a[2] + t * ab[2]};
      double d = distance(pnt, q);
      if (d < best) best = d;
    }
    AVM_CHECK_MSG(best < 0.05, "leaflet attachment node %zu is %g mm off the wall attachment curve", i, best);
  }
}

/* Leaflet grading: every leaflet cell has about the same width/height ratio (mean lengths of
 * its two edges along the leaflet and across it), within -15% .. +18% of the leaflet's geometric
 * mean (a uniform-row grading spreads 0.62 .. 1.98 row by row), and the leaflet's
 * commissural sides (columns 0 and nu-1) pass within 0.5 mm of their commissure: the noise-free
 * Hausdorff of a fit is set by that uncovered tip, and its goal is 0.5 mm (0.471 mm here; 0.785 mm
 * with the old gap of 0.03). */
static void test_leaflet_grading(const AvmQuadMesh* m) {
  AvmTemplateParams p;
  avm_template_params_default(&p);
  const double* x = avm_quadmesh_points(m);
  const int nu = p.leaflet_u, nv = p.leaflet_v;
  const size_t wall_nodes = (size_t)p.wall_columns * (size_t)(p.wall_rows_below + p.wall_rows_above + 1);
  static const char* const cnames[3] = {"C01", "C12", "C20"};
  for (int k = 0; k < 3; ++k) {
    const double* g = x + 3 * (wall_nodes + (size_t)k * nu * nv);
    double sum = 0, lo = INFINITY, hi = 0;
    for (int j = 0; j + 1 < nv; ++j)
      for (int i = 0; i + 1 < nu; ++i) {
        const double *a = g + 3 * (j * nu + i), *b = a + 3, *d = a + 3 * nu, *c = d + 3;
        double r = (distance(a, b) + distance(d, c)) / (distance(a, d) + distance(b, c));
        sum += log(r);
        lo = r < lo ? r : lo;
        hi = r > hi ? r : hi;
      }
    double mean = exp(sum / ((nu - 1) * (nv - 1)));
    printf("leaflet %d cell width/height: %.3f .. %.3f (geometric mean %.3f)\n", k, lo, hi, mean);
    AVM_CHECK_MSG(lo >= 0.85 * mean && hi <= 1.18 * mean, "leaflet %d width/height %.3f .. %.3f, mean %.3f", k, lo, hi,
                  mean);
    /* leaflet k ends at C(k-1,k) (column 0) and C(k,k+1) (column nu-1) */
    const double* ce = x + 3 * avm_quadmesh_find_landmark(m, cnames[k]);
    const double* cs = x + 3 * avm_quadmesh_find_landmark(m, cnames[(k + 2) % 3]);
    double near_s = INFINITY, near_e = INFINITY;
    for (int j = 0; j < nv; ++j) {
      double ds = distance(g + 3 * (j * nu), cs), de = distance(g + 3 * (j * nu + nu - 1), ce);
      near_s = ds < near_s ? ds : near_s;
      near_e = de < near_e ? de : near_e;
    }
    double worst = near_s > near_e ? near_s : near_e;
    printf("leaflet %d commissural sides to their commissure: %.3f, %.3f mm\n", k, near_s, near_e);
    AVM_CHECK_MSG(worst < 0.5, "leaflet %d side %.3f mm from its commissure", k, worst);
  }
}

static void test_quality(AvmContext* ctx, const AvmQuadMesh* m) {
  size_t n = avm_quadmesh_quad_count(m);
  double* v = (double*)malloc(n * sizeof(double));
  AVM_CHECK_STATUS(avm_quad_quality(ctx, m, AVM_QUAD_SCALED_JACOBIAN, v), AVM_OK);
  AvmStats s = avm_stats(v, n);
  printf("template scaled Jacobian: min %.3f median %.3f max %.3f\n", s.min, s.median, s.max);
  AVM_CHECK_MSG(s.min >= 0.5, "min scaled Jacobian %.3f < 0.5", s.min);
  AVM_CHECK_STATUS(avm_quad_quality(ctx, m, AVM_QUAD_MIN_ANGLE, v), AVM_OK);
  s = avm_stats(v, n);
  printf("template min angle: min %.1f median %.1f deg\n", s.min, s.median);
  AVM_CHECK(s.min >= 30.0);
  AVM_CHECK_STATUS(avm_quad_quality(ctx, m, AVM_QUAD_ASPECT_RATIO, v), AVM_OK);
  s = avm_stats(v, n);
  printf("template aspect ratio: median %.3f max %.3f\n", s.median, s.max);
  AVM_CHECK(s.median <= 1.5);
  free(v);
}

static void test_params_rejected(AvmContext* ctx) {
  AvmTemplateParams p;
  avm_template_params_default(&p);
  p.leaflet_u = 40;
  AvmQuadMesh* m = NULL;
  AVM_CHECK_STATUS(avm_template_generate(ctx, &p, NULL, &m), AVM_ERR_INVALID_ARGUMENT);
  AVM_CHECK_CONTAINS(avm_context_message(ctx), "odd");
  AVM_CHECK(m == NULL);
  avm_template_params_default(&p);
  p.wall_columns = 100;
  AVM_CHECK_STATUS(avm_template_generate(ctx, &p, NULL, &m), AVM_ERR_INVALID_ARGUMENT);
}

static int read_bytes(const char* path, char** data, long* size) {
  FILE* f = fopen(path, "rb");
  if (!f) return 0;
  fseek(f, 0, SEEK_END);
  *size = ftell(f);
  fseek(f, 0, SEEK_SET);
  *data = (char*)malloc((size_t)*size + 1);
  size_t got = fread(*data, 1, (size_t)*size, f);
  fclose(f);
  return got == (size_t)*size;
}

/* The shipped file is byte-identical to a fresh generation, and reads back intact. */
static void test_shipped_file(AvmContext* ctx, const AvmQuadMesh* m) {
  char fresh[] = "/tmp/avm-test-template-XXXXXX";
  AVM_CHECK(mkdtemp(fresh) != NULL);
  char path[512];
  snprintf(path, sizeof path, "%s/t.vtp", fresh);
  AVM_CHECK_STATUS(avm_quadmesh_write(ctx, m, path), AVM_OK);
  const char* shipped = AVM_RESOURCES_DIR "/Templates/avm_template_default.vtp";
  char *a = NULL, *b = NULL;
  long na = 0, nb = 0;
  AVM_CHECK_MSG(read_bytes(path, &a, &na), "cannot read %s", path);
  AVM_CHECK_MSG(read_bytes(shipped, &b, &nb), "cannot read %s", shipped);
  AVM_CHECK_MSG(a && b && na == nb && memcmp(a, b, (size_t)na) == 0,
                "%s differs from a fresh generation (%ld vs %ld bytes): run 'avm template --out %s'", shipped, nb, na,
                shipped);
  free(a);
  free(b);
  AvmQuadMesh* back = NULL;
  AVM_CHECK_STATUS(avm_quadmesh_read(ctx, shipped, &back), AVM_OK);
  if (back) {
    AVM_CHECK(avm_quadmesh_point_count(back) == avm_quadmesh_point_count(m));
    AVM_CHECK(avm_quadmesh_node_set_count(back) == avm_quadmesh_node_set_count(m));
    AVM_CHECK(avm_quadmesh_landmark_count(back) == avm_quadmesh_landmark_count(m));
    AVM_CHECK(avm_quadmesh_grid_count(back) == 4);
    AVM_CHECK(memcmp(avm_quadmesh_points(back), avm_quadmesh_points(m), 3 * sizeof(double) * avm_quadmesh_point_count(m)) == 0);
  }
  avm_quadmesh_destroy(back);
  remove(path);
  remove(fresh);
}

int main(void) {
  AvmContext* ctx = avm_context_create();
  AvmQuadMesh* m = NULL;
  AVM_CHECK_STATUS(avm_template_generate(ctx, NULL, NULL, &m), AVM_OK);
  if (!m) return AVM_TEST_EXIT_CODE();
  AvmQuadMesh* again = NULL;
  AVM_CHECK_STATUS(avm_template_generate(ctx, NULL, NULL, &again), AVM_OK);
  AVM_CHECK(again && memcmp(avm_quadmesh_points(m), avm_quadmesh_points(again),
                            3 * sizeof(double) * avm_quadmesh_point_count(m)) == 0);
  avm_quadmesh_destroy(again);
  test_layout(m);
  test_landmark_geometry(m);
  test_quality(ctx, m);
  test_leaflet_grading(m);
  test_params_rejected(ctx);
  test_shipped_file(ctx, m);
  avm_quadmesh_destroy(m);
  avm_context_destroy(ctx);
  return AVM_TEST_EXIT_CODE();
}
