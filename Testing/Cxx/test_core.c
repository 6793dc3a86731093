/* Context, limits and the data model's validation. */
#include <math.h>
#include <stdlib.h>

#include "avm/avm_geometry.h"
#include "avm/avm_volume.h"
#include "avm_test.h"

static void test_context(void) {
  AvmContext* ctx = avm_context_create();
  AVM_CHECK(ctx != NULL);
  AVM_CHECK_STATUS(avm_context_status(ctx), AVM_OK);
  AVM_CHECK_STATUS(avm_fail(ctx, AVM_ERR_IO, "%s: cannot open", "x.vtp"), AVM_ERR_IO);
  AVM_CHECK_CONTAINS(avm_context_message(ctx), "x.vtp: cannot open");
  avm_context_clear(ctx);
  AVM_CHECK(avm_context_message(ctx)[0] == '\0');
  AVM_CHECK_CONTAINS(avm_version_string(), ".");
  avm_context_destroy(ctx);
}

static void test_surface_validation(void) {
  AvmContext* ctx = avm_context_create();
  double xyz[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
  int32_t tri[3] = {0, 1, 2};
  AvmSurface* s = avm_surface_create(ctx, 3, xyz, 1, tri);
  AVM_CHECK(s != NULL);
  AVM_CHECK_NEAR(avm_surface_area(s), 0.5, 1e-12);
  avm_surface_destroy(s);
  xyz[4] = NAN;
  AVM_CHECK(avm_surface_create(ctx, 3, xyz, 1, tri) == NULL);
  AVM_CHECK_STATUS(avm_context_status(ctx), AVM_ERR_NUMERIC);
  xyz[4] = 0;
  tri[2] = 3;
  AVM_CHECK(avm_surface_create(ctx, 3, xyz, 1, tri) == NULL);
  AVM_CHECK_CONTAINS(avm_context_message(ctx), "outside");
  AVM_CHECK(avm_surface_create(ctx, 0, xyz, 0, tri) == NULL);
  AVM_CHECK_STATUS(avm_context_status(ctx), AVM_ERR_FORMAT);
  AvmLimits lim;
  avm_limits_default(&lim);
  lim.max_mesh_points = 2;
  avm_context_set_limits(ctx, &lim);
  tri[2] = 2;
  AVM_CHECK(avm_surface_create(ctx, 3, xyz, 1, tri) == NULL);
  AVM_CHECK_STATUS(avm_context_status(ctx), AVM_ERR_LIMIT);
  AVM_CHECK_CONTAINS(avm_context_message(ctx), "max_mesh_points");
  avm_context_destroy(ctx);
}

static void test_quadmesh_sets(void) {
  AvmContext* ctx = avm_context_create();
  double xyz[12] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0};
  int32_t quad[4] = {0, 1, 2, 3};
  AvmQuadMesh* m = avm_quadmesh_create(ctx, 4, xyz, 1, quad, NULL);
  AVM_CHECK(m != NULL);
  int32_t ids[2] = {0, 1};
  AVM_CHECK_STATUS(avm_quadmesh_add_node_set(ctx, m, "edge", 2, ids), AVM_OK);
  ids[1] = 9;
  AVM_CHECK_STATUS(avm_quadmesh_add_node_set(ctx, m, "bad", 2, ids), AVM_ERR_FORMAT);
  AVM_CHECK_STATUS(avm_quadmesh_add_node_set(ctx, m, "bad name", 1, ids), AVM_ERR_INVALID_ARGUMENT);
  AVM_CHECK_STATUS(avm_quadmesh_set_landmark(ctx, m, "H0", 2), AVM_OK);
  AVM_CHECK(avm_quadmesh_find_landmark(m, "H0") == 2);
  AVM_CHECK(avm_quadmesh_find_landmark(m, "H1") == -1);
  size_t count = 0;
  AVM_CHECK(avm_quadmesh_find_node_set(m, "edge", &count) != NULL && count == 2);
  AvmQuadMesh* copy = avm_quadmesh_clone(ctx, m);
  AVM_CHECK(copy && avm_quadmesh_node_set_count(copy) == 1 && avm_quadmesh_landmark_count(copy) == 1);
  AvmComponentGrid g = {0, 0, 0, 2, 2, 0};
  AVM_CHECK_STATUS(avm_quadmesh_set_grid(ctx, m, &g), AVM_OK);
  g.nu = 3;
  AVM_CHECK_STATUS(avm_quadmesh_set_grid(ctx, m, &g), AVM_ERR_FORMAT);
  avm_quadmesh_destroy(copy);
  avm_quadmesh_destroy(m);
  avm_context_destroy(ctx);
}

static void test_polyline_and_landmarks(void) {
  AvmContext* ctx = avm_context_create();
  double xyz[9] = {0, 0, 0, 3, 4, 0, 3, 4, 12};
  AvmPolyline* p = avm_polyline_create(ctx, "curve", 3, xyz, 0);
  AVM_CHECK(p && avm_polyline_point_count(p) == 3);
  AVM_CHECK_NEAR(avm_polyline_length(p), 17.0, 1e-12);
  avm_polyline_destroy(p);
  AVM_CHECK(avm_polyline_create(ctx, "one", 1, xyz, 0) == NULL);
  AVM_CHECK_CONTAINS(avm_context_message(ctx), "at least 2");
  AvmLandmarks* l = avm_landmarks_create(ctx);
  AVM_CHECK_STATUS(avm_landmarks_set(ctx, l, "C01", xyz + 3), AVM_OK);
  double got[3];
  AVM_CHECK(avm_landmarks_find(l, "C01", got) && got[1] == 4.0);
  AVM_CHECK(!avm_landmarks_find(l, "C12", got));
  AVM_CHECK_STATUS(avm_landmarks_set(ctx, l, "", xyz), AVM_ERR_INVALID_ARGUMENT);
  avm_landmarks_destroy(l);
  avm_context_destroy(ctx);
}

static void test_volume_geometry(void) {
  AvmContext* ctx = avm_context_create();
  int32_t dims[3] = {4, 5, 6};
  double spacing[3] = {0.5, 0.7, 1.2}, origin[3] = {10, -20, 30};
  double c = cos(0.3), s = sin(0.3);
  double dir[9] = {c, -s, 0, s, c, 0, 0, 0, 1};
  AvmVolume* v = avm_volume_create(ctx, dims, spacing, origin, dir);
  AVM_CHECK(v != NULL);
  double ijk[3] = {1.5, 2.25, 3}, lps[3], back[3];
  avm_volume_index_to_lps(v, ijk, lps);
  avm_volume_lps_to_index(v, lps, back);
  for (int k = 0; k < 3; ++k) AVM_CHECK_NEAR(back[k], ijk[k], 1e-12);
  float* vox = avm_volume_voxels(v);
  for (int i = 0; i < 4 * 5 * 6; ++i) vox[i] = (float)(i % 4); /* value = i index */
  AVM_CHECK_NEAR(avm_volume_sample_lps(v, lps, -1.0f), 1.5, 1e-5);
  int32_t absurd[3] = {100000, 100000, 100000};
  AVM_CHECK(avm_volume_create(ctx, absurd, spacing, origin, dir) == NULL);
  AVM_CHECK_STATUS(avm_context_status(ctx), AVM_ERR_LIMIT);
  avm_volume_destroy(v);
  avm_context_destroy(ctx);
}

int main(void) {
  test_context();
  test_surface_validation();
  test_quadmesh_sets();
  test_polyline_and_landmarks();
  test_volume_geometry();
  return AVM_TEST_EXIT_CODE();
}
