/* The quad mesh readers and writers (avm_io.h): .vtp/.vtk/.vtu round trips with the template's
 * arrays (components, grids, node sets, landmarks), plain meshes without them, and bad inputs. */
#define _POSIX_C_SOURCE 200809L
#include "test_io_common.h"

/* A periodic wall (6 x 3 nodes, 12 cells) and one leaflet (3 x 3 nodes, 4 cells). */
static AvmQuadMesh* make_quadmesh(AvmContext* ctx) {
  double xyz[3 * 27];
  int32_t quads[4 * 16], comp[16];
  int n = 0, c = 0;
  for (int j = 0; j < 3; ++j)
    for (int i = 0; i < 6; ++i, ++n) {
      double a = i * 2.0 * 3.14159265358979 / 6;
      xyz[3 * n] = 12.5 * cos(a) + 0.001 * j, xyz[3 * n + 1] = 12.5 * sin(a), xyz[3 * n + 2] = 7.25 * j - 0.3;
    }
  for (int j = 0; j < 3; ++j)
    for (int i = 0; i < 3; ++i, ++n) xyz[3 * n] = 0.1 * i + 1e-9, xyz[3 * n + 1] = 2.0 * j / 3.0, xyz[3 * n + 2] = 0.5;
  for (int j = 0; j < 2; ++j)
    for (int i = 0; i < 6; ++i, ++c) {
      int i1 = (i + 1) % 6;
      quads[4 * c] = j * 6 + i, quads[4 * c + 1] = j * 6 + i1, quads[4 * c + 2] = (j + 1) * 6 + i1,
      quads[4 * c + 3] = (j + 1) * 6 + i, comp[c] = AVM_COMPONENT_WALL;
    }
  for (int j = 0; j < 2; ++j)
    for (int i = 0; i < 2; ++i, ++c) {
      int b = 18 + j * 3 + i;
      quads[4 * c] = b, quads[4 * c + 1] = b + 1, quads[4 * c + 2] = b + 4, quads[4 * c + 3] = b + 3,
      comp[c] = AVM_COMPONENT_LEAFLET0;
    }
  AvmQuadMesh* m = avm_quadmesh_create(ctx, 27, xyz, 16, quads, comp);
  AVM_CHECK(m != NULL);
  AvmComponentGrid wall = {AVM_COMPONENT_WALL, 0, 0, 6, 3, 1}, leaflet = {AVM_COMPONENT_LEAFLET0, 18, 12, 3, 3, 0};
  AVM_CHECK_STATUS(avm_quadmesh_set_grid(ctx, m, &wall), AVM_OK);
  AVM_CHECK_STATUS(avm_quadmesh_set_grid(ctx, m, &leaflet), AVM_OK);
  const int32_t inflow[] = {0, 1, 2, 3, 4, 5}, free_edge[] = {24, 25, 26};
  AVM_CHECK_STATUS(avm_quadmesh_add_node_set(ctx, m, "wall_inflow", 6, inflow), AVM_OK);
  AVM_CHECK_STATUS(avm_quadmesh_add_node_set(ctx, m, "leaflet0_free_edge", 3, free_edge), AVM_OK);
  AVM_CHECK_STATUS(avm_quadmesh_set_landmark(ctx, m, "H0", 19), AVM_OK);
  AVM_CHECK_STATUS(avm_quadmesh_set_landmark(ctx, m, "C01", 14), AVM_OK);
  return m;
}

static void check_same_quadmesh(const AvmQuadMesh* a, const AvmQuadMesh* b, const char* what) {
  AVM_CHECK_MSG(b != NULL, "%s did not read", what);
  if (!b) return;
  size_t np = avm_quadmesh_point_count(a), nq = avm_quadmesh_quad_count(a);
  AVM_CHECK_MSG(avm_quadmesh_point_count(b) == np && avm_quadmesh_quad_count(b) == nq, "%s: sizes differ", what);
  if (avm_quadmesh_point_count(b) != np || avm_quadmesh_quad_count(b) != nq) return;
  AVM_CHECK_MSG(memcmp(avm_quadmesh_points(a), avm_quadmesh_points(b), 3 * np * sizeof(double)) == 0,
                "%s: points differ", what);
  AVM_CHECK_MSG(memcmp(avm_quadmesh_quads(a), avm_quadmesh_quads(b), 4 * nq * sizeof(int32_t)) == 0, "%s: quads differ",
                what);
  AVM_CHECK_MSG(memcmp(avm_quadmesh_components(a), avm_quadmesh_components(b), nq * sizeof(int32_t)) == 0,
                "%s: components differ", what);
  AVM_CHECK_MSG(avm_quadmesh_grid_count(b) == avm_quadmesh_grid_count(a), "%s: grid count", what);
  for (size_t g = 0; g < avm_quadmesh_grid_count(a); ++g) {
    const AvmComponentGrid *ga = avm_quadmesh_grid(a, g), *gb = avm_quadmesh_find_grid(b, ga->component);
    AVM_CHECK_MSG(gb && memcmp(ga, gb, sizeof *ga) == 0, "%s: grid of component %d", what, ga->component);
  }
  AVM_CHECK_MSG(avm_quadmesh_node_set_count(b) == avm_quadmesh_node_set_count(a), "%s: node set count", what);
  for (size_t s = 0; s < avm_quadmesh_node_set_count(a); ++s) {
    size_t na = 0, nb = 0;
    const int32_t *ia = NULL, *ib = NULL;
    const char* name = avm_quadmesh_node_set(a, s, &na, &ia);
    ib = avm_quadmesh_find_node_set(b, name, &nb);
    AVM_CHECK_MSG(ib && na == nb && memcmp(ia, ib, na * sizeof(int32_t)) == 0, "%s: node set %s", what, name);
  }
  AVM_CHECK_MSG(avm_quadmesh_landmark_count(b) == avm_quadmesh_landmark_count(a), "%s: landmark count", what);
  for (size_t l = 0; l < avm_quadmesh_landmark_count(a); ++l) {
    int32_t node = -1;
    const char* name = avm_quadmesh_landmark(a, l, &node);
    AVM_CHECK_MSG(avm_quadmesh_find_landmark(b, name) == node, "%s: landmark %s", what, name);
  }
}

static int same_file_bytes(const char* p, const char* q) {
  size_t n = 0, m = 0;
  unsigned char *a = read_bytes(p, &n), *b = read_bytes(q, &m);
  int same = a && b && n == m && n > 0 && memcmp(a, b, n) == 0;
  free(a);
  free(b);
  return same;
}

static void test_quadmesh_round_trip(AvmContext* ctx) {
  AvmQuadMesh* m = make_quadmesh(ctx);
  const char* names[] = {"mesh.vtp", "mesh.vtk", "mesh.vtu"};
  for (int f = 0; f < 3; ++f) {
    const char* path = tmp_path(names[f]);
    AVM_CHECK_STATUS(avm_quadmesh_write(ctx, m, path), AVM_OK);
    AvmQuadMesh* back = NULL;
    AVM_CHECK_STATUS(avm_quadmesh_read(ctx, path, &back), AVM_OK);
    if (!back) fprintf(stderr, "  %s\n", avm_context_message(ctx));
    check_same_quadmesh(m, back, names[f]);
    avm_quadmesh_destroy(back);
  }
  /* Determinism: the same mesh written twice (to two names, and over itself) gives the same bytes. */
  AVM_CHECK_STATUS(avm_quadmesh_write(ctx, m, tmp_path("mesh_again.vtp")), AVM_OK);
  AVM_CHECK(same_file_bytes(tmp_path("mesh.vtp"), tmp_path("mesh_again.vtp")));
  AVM_CHECK_STATUS(avm_quadmesh_write(ctx, m, tmp_path("mesh_again.vtp")), AVM_OK);
  AVM_CHECK(same_file_bytes(tmp_path("mesh.vtp"), tmp_path("mesh_again.vtp")));
  AVM_CHECK(count_temp_files() == 0);
  AVM_CHECK_STATUS(avm_quadmesh_write(ctx, m, tmp_path("mesh.obj")), AVM_ERR_INVALID_ARGUMENT);
  avm_quadmesh_destroy(m);
}

static const char* const kSquareHeader =
    "# vtk DataFile Version 4.2\nsquare\nASCII\nDATASET POLYDATA\nPOINTS 4 double\n0 0 0 1 0 0 1 1 0 0 1 0\n";

/* A plain mesh from another tool: no arrays, component 0, no sets. */
static void test_quadmesh_plain(AvmContext* ctx) {
  const char* path = tmp_path("plain.vtk");
  char text[1024];
  snprintf(text, sizeof text, "%sPOLYGONS 1 5\n4 0 1 2 3\n", kSquareHeader);
  write_text(path, text);
  AvmQuadMesh* m = NULL;
  AVM_CHECK_STATUS(avm_quadmesh_read(ctx, path, &m), AVM_OK);
  AVM_CHECK(m && avm_quadmesh_quad_count(m) == 1 && avm_quadmesh_components(m)[0] == 0);
  AVM_CHECK(m && avm_quadmesh_node_set_count(m) == 0 && avm_quadmesh_landmark_count(m) == 0);
  avm_quadmesh_destroy(m);
}

/* Damaged meshes: each must be refused with a message naming the file. */
static void test_quadmesh_bad(AvmContext* ctx) {
  struct {
    const char* name;
    const char* body;
    AvmStatus status;
    const char* says;
  } cases[] = {
      {"triangle.vtk", "POLYGONS 1 4\n3 0 1 2\n", AVM_ERR_FORMAT, "quad"},
      {"offsets.vtk",
       "POLYGONS 1 5\n4 0 1 2 3\nFIELD FieldData 3\nNodeSetNames 1 1 string\ns1\nNodeSetOffsets 1 2 int\n0 7\n"
       "NodeSetIds 1 2 int\n0 1\n",
       AVM_ERR_FORMAT, "NodeSetOffsets"},
      {"setid.vtk",
       "POLYGONS 1 5\n4 0 1 2 3\nFIELD FieldData 3\nNodeSetNames 1 1 string\ns1\nNodeSetOffsets 1 2 int\n0 2\n"
       "NodeSetIds 1 2 int\n0 9\n",
       AVM_ERR_FORMAT, "node id 9"},
      {"halfsets.vtk", "POLYGONS 1 5\n4 0 1 2 3\nFIELD FieldData 1\nNodeSetIds 1 2 int\n0 1\n", AVM_ERR_FORMAT,
       "NodeSetNames"},
      {"landmark.vtk",
       "POLYGONS 1 5\n4 0 1 2 3\nFIELD FieldData 2\nLandmarkNames 1 1 string\nH0\nLandmarkNodeIds 1 1 int\n4\n",
       AVM_ERR_FORMAT, "landmark H0"},
      {"grid.vtk", "POLYGONS 1 5\n4 0 1 2 3\nFIELD FieldData 1\nComponentGrids 6 1 int\n0 0 0 3 3 0\n", AVM_ERR_FORMAT,
       "grid"},
      {"component.vtk", "POLYGONS 1 5\n4 0 1 2 3\nCELL_DATA 1\nSCALARS ComponentId int 1\nLOOKUP_TABLE default\n-3\n",
       AVM_ERR_FORMAT, "component id"},
      {"reordered.vtk", "POLYGONS 1 5\n4 0 1 2 3\nPOINT_DATA 4\nSCALARS NodeId int 1\nLOOKUP_TABLE default\n1 0 2 3\n",
       AVM_ERR_FORMAT, "reordered"},
  };
  for (size_t i = 0; i < sizeof cases / sizeof cases[0]; ++i) {
    const char* path = tmp_path(cases[i].name);
    char text[2048];
    snprintf(text, sizeof text, "%s%s", kSquareHeader, cases[i].body);
    write_text(path, text);
    AvmQuadMesh* m = NULL;
    check_failure(ctx, avm_quadmesh_read(ctx, path, &m), cases[i].status, path);
    AVM_CHECK_CONTAINS(avm_context_message(ctx), cases[i].says);
    AVM_CHECK(m == NULL);
  }
}

/* A missing and an empty quad mesh file. */
static void test_missing_and_empty(AvmContext* ctx) {
  AvmQuadMesh* m = NULL;
  check_failure(ctx, avm_quadmesh_read(ctx, tmp_path("missing.vtp"), &m), AVM_ERR_IO, tmp_path("missing.vtp"));
  write_text(tmp_path("empty.vtp"), "");
  check_failure(ctx, avm_quadmesh_read(ctx, tmp_path("empty.vtp"), &m), AVM_ERR_FORMAT, tmp_path("empty.vtp"));
  AVM_CHECK(m == NULL);
}

static void good_inputs(AvmContext* ctx) {
  test_quadmesh_round_trip(ctx);
  test_quadmesh_plain(ctx);
}

static void bad_inputs(AvmContext* ctx) {
  test_missing_and_empty(ctx);
  test_quadmesh_bad(ctx);
}

int main(void) { return io_test_main("test-io-quadmesh", good_inputs, bad_inputs); }
