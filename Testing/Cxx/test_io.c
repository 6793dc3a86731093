/* Tests of the VTK IO bridges (avm_io.h): surfaces, quad meshes and volumes through every
 * supported format, and bad inputs, each of which must fail with the right status and a
 * message that starts with the file's path, without printing anything.
 * Every file lives in a temporary directory made by the test. */
#define _POSIX_C_SOURCE 200809L
#include <dirent.h>
#include <fcntl.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "avm/avm_io.h"
#include "avm_test.h"

static char g_dir[512];

/* Path of name inside the test's directory (a rotating buffer: several may be alive). */
static const char* tmp_path(const char* name) {
  static char buffers[8][1024];
  static int next = 0;
  char* b = buffers[next++ % 8];
  snprintf(b, sizeof buffers[0], "%s/%s", g_dir, name);
  return b;
}

static void write_bytes(const char* path, const void* data, size_t n) {
  FILE* f = fopen(path, "wb");
  AVM_CHECK(f != NULL);
  if (!f) return;
  AVM_CHECK(fwrite(data, 1, n, f) == n);
  fclose(f);
}

static void write_text(const char* path, const char* text) { write_bytes(path, text, strlen(text)); }

static unsigned char* read_bytes(const char* path, size_t* n) {
  FILE* f = fopen(path, "rb");
  if (!f) return NULL;
  fseek(f, 0, SEEK_END);
  long size = ftell(f);
  fseek(f, 0, SEEK_SET);
  unsigned char* buf = malloc(size > 0 ? (size_t)size : 1);
  *n = fread(buf, 1, (size_t)size, f);
  fclose(f);
  return buf;
}

/* A failed call must give the expected status and a message starting with the path. */
static void check_failure(AvmContext* ctx, AvmStatus got, AvmStatus expected, const char* path) {
  AVM_CHECK_STATUS(got, expected);
  const char* msg = avm_context_message(ctx);
  AVM_CHECK_MSG(strncmp(msg, path, strlen(path)) == 0, "message '%s' does not start with '%s'", msg, path);
}

/* No temporary file of an atomic write may stay behind. */
static int count_temp_files(void) {
  DIR* d = opendir(g_dir);
  int n = 0;
  struct dirent* e;
  while (d && (e = readdir(d)) != NULL) n += strncmp(e->d_name, ".avm-tmp", 8) == 0;
  if (d) closedir(d);
  return n;
}

/* ------------------------------------------------------------------ surfaces */

/* An octahedron with irregular coordinates (6 points, 8 triangles). */
static AvmSurface* make_octahedron(AvmContext* ctx) {
  static const double xyz[] = {10.125, 0.5, -3.25, -9.75, 0.25, -3.0, 0.125, 11.5, -2.75,
                               0.375, -10.25, -3.5, 0.0625, 0.75, 8.875, 0.1875, 0.5, -14.5};
  static const int32_t tri[] = {0, 2, 4, 2, 1, 4, 1, 3, 4, 3, 0, 4, 2, 0, 5, 1, 2, 5, 3, 1, 5, 0, 3, 5};
  return avm_surface_create(ctx, 6, xyz, 8, tri);
}

/* Same triangles, corner by corner (point ids may differ after STL's point merging). */
static void check_same_surface(const AvmSurface* a, const AvmSurface* b, double tol, const char* what) {
  AVM_CHECK_MSG(b != NULL, "%s did not read", what);
  if (!b) return;
  AVM_CHECK_MSG(avm_surface_triangle_count(a) == avm_surface_triangle_count(b), "%s: %zu vs %zu triangles", what,
                avm_surface_triangle_count(a), avm_surface_triangle_count(b));
  AVM_CHECK_MSG(avm_surface_point_count(a) == avm_surface_point_count(b), "%s: %zu vs %zu points", what,
                avm_surface_point_count(a), avm_surface_point_count(b));
  if (avm_surface_triangle_count(a) != avm_surface_triangle_count(b)) return;
  const double *pa = avm_surface_points(a), *pb = avm_surface_points(b);
  const int32_t *ta = avm_surface_triangles(a), *tb = avm_surface_triangles(b);
  double worst = 0;
  for (size_t c = 0; c < 3 * avm_surface_triangle_count(a); ++c)
    for (int k = 0; k < 3; ++k) worst = fmax(worst, fabs(pa[3 * ta[c] + k] - pb[3 * tb[c] + k]));
  AVM_CHECK_MSG(worst <= tol, "%s: corners differ by %g", what, worst);
}

static void test_surface_round_trip(AvmContext* ctx) {
  AvmSurface* s = make_octahedron(ctx);
  AVM_CHECK(s != NULL);
  const char* names[] = {"surface.vtp", "surface.vtk", "surface.stl"};
  const double tols[] = {0.0, 0.0, 1e-6}; /* STL stores float32 */
  for (int f = 0; f < 3; ++f) {
    const char* path = tmp_path(names[f]);
    AVM_CHECK_STATUS(avm_surface_write(ctx, s, path), AVM_OK);
    AvmSurface* back = NULL;
    AVM_CHECK_STATUS(avm_surface_read(ctx, path, &back), AVM_OK);
    AVM_CHECK_CONTAINS(avm_context_message(ctx), "");
    check_same_surface(s, back, tols[f], names[f]);
    avm_surface_destroy(back);
  }
  AVM_CHECK(count_temp_files() == 0);
  avm_surface_destroy(s);
}

/* OBJ and PLY are read only; a quad face must become two triangles, lines are ignored. */
static void test_surface_obj_ply(AvmContext* ctx) {
  const char* obj = tmp_path("quad.obj");
  write_text(obj, "# a unit square and a line\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\nl 1 3\n");
  AvmSurface* s = NULL;
  AVM_CHECK_STATUS(avm_surface_read(ctx, obj, &s), AVM_OK);
  AVM_CHECK(s && avm_surface_triangle_count(s) == 2 && avm_surface_point_count(s) == 4);
  if (s) AVM_CHECK_NEAR(avm_surface_area(s), 1.0, 1e-12);
  avm_surface_destroy(s);

  const char* ply = tmp_path("quad.ply");
  write_text(ply,
             "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
             "element face 1\nproperty list uchar int vertex_indices\nend_header\n"
             "0 0 0\n2 0 0\n2 3 0\n0 3 0\n4 0 1 2 3\n");
  s = NULL;
  AVM_CHECK_STATUS(avm_surface_read(ctx, ply, &s), AVM_OK);
  AVM_CHECK(s && avm_surface_triangle_count(s) == 2);
  if (s) AVM_CHECK_NEAR(avm_surface_area(s), 6.0, 1e-12);
  avm_surface_destroy(s);
}

/* ------------------------------------------------------------------ quad meshes */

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

/* ------------------------------------------------------------------ volumes */

/* Oblique direction: 30 degrees about z, then 20 about x; flip_k mirrors the k axis. */
static void oblique_direction(double d[9], int flip_k) {
  const double a = 30.0 * 3.14159265358979323846 / 180, b = 20.0 * 3.14159265358979323846 / 180;
  const double rz[9] = {cos(a), -sin(a), 0, sin(a), cos(a), 0, 0, 0, 1};
  const double rx[9] = {1, 0, 0, 0, cos(b), -sin(b), 0, sin(b), cos(b)};
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) {
      d[3 * r + c] = 0;
      for (int k = 0; k < 3; ++k) d[3 * r + c] += rz[3 * r + k] * rx[3 * k + c];
    }
  if (flip_k)
    for (int r = 0; r < 3; ++r) d[3 * r + 2] = -d[3 * r + 2];
}

static float voxel_value(int i, int j, int k) { return (float)(100 * i + 10 * j + k) - 37.25f; }

static AvmVolume* make_volume(AvmContext* ctx, const int32_t dims[3], int flip_k) {
  const double spacing[3] = {0.7, 0.8, 1.5}, origin[3] = {-12.5, 30.25, 100.0};
  double d[9];
  oblique_direction(d, flip_k);
  AvmVolume* v = avm_volume_create(ctx, dims, spacing, origin, d);
  AVM_CHECK(v != NULL);
  float* vox = avm_volume_voxels(v);
  for (int k = 0; k < dims[2]; ++k)
    for (int j = 0; j < dims[1]; ++j)
      for (int i = 0; i < dims[0]; ++i) vox[i + dims[0] * (j + dims[1] * k)] = voxel_value(i, j, k);
  return v;
}

/* Same grid, and the same LPS position for every corner index (what a user relies on). */
static void check_same_geometry(const AvmVolume* a, const AvmVolume* b, double tol, const char* what) {
  int32_t da[3], db[3];
  avm_volume_dims(a, da);
  avm_volume_dims(b, db);
  AVM_CHECK_MSG(memcmp(da, db, sizeof da) == 0, "%s: dims %d %d %d vs %d %d %d", what, da[0], da[1], da[2], db[0],
                db[1], db[2]);
  double worst = 0;
  for (int c = 0; c < 8; ++c) {
    double ijk[3] = {(c & 1) ? da[0] - 1 : 0, (c & 2) ? da[1] - 1 : 0, (c & 4) ? da[2] - 1 : 0}, pa[3], pb[3];
    avm_volume_index_to_lps(a, ijk, pa);
    avm_volume_index_to_lps(b, ijk, pb);
    for (int k = 0; k < 3; ++k) worst = fmax(worst, fabs(pa[k] - pb[k]));
  }
  AVM_CHECK_MSG(worst <= tol, "%s: index_to_lps differs by %g mm", what, worst);
}

static void check_same_voxels(const AvmVolume* a, const AvmVolume* b, double tol, const char* what) {
  int32_t d[3];
  avm_volume_dims(a, d);
  size_t n = (size_t)d[0] * d[1] * d[2];
  double worst = 0;
  for (size_t i = 0; i < n; ++i)
    worst = fmax(worst, fabs((double)avm_volume_voxels_const(a)[i] - avm_volume_voxels_const(b)[i]));
  AVM_CHECK_MSG(worst <= tol, "%s: voxels differ by %g", what, worst);
}

static void test_nifti_round_trip(AvmContext* ctx) {
  const int32_t dims[3] = {5, 4, 3};
  const char* names[] = {"vol.nii.gz", "vol.nii", "flipped.nii.gz"};
  for (int f = 0; f < 3; ++f) {
    AvmVolume* v = make_volume(ctx, dims, f == 2);
    const char* path = tmp_path(names[f]);
    AVM_CHECK_STATUS(avm_volume_write(ctx, v, path, AVM_VOXEL_FLOAT32), AVM_OK);
    AvmVolume* back = NULL;
    AVM_CHECK_STATUS(avm_volume_read(ctx, path, &back), AVM_OK);
    if (back) {
      /* NIfTI stores its affine in float32: about 1e-7 relative, 1e-5 mm at 100 mm. */
      check_same_geometry(v, back, 1e-4, names[f]);
      check_same_voxels(v, back, 0.0, names[f]);
      double dv[9], db[9];
      avm_volume_direction(v, dv);
      avm_volume_direction(back, db);
      for (int k = 0; k < 9; ++k) AVM_CHECK_NEAR(dv[k], db[k], 1e-6);
    }
    avm_volume_destroy(back);
    avm_volume_destroy(v);
  }
  AVM_CHECK(count_temp_files() == 0);
}

/* Integer voxel types round and clamp. */
static void test_nifti_voxel_types(AvmContext* ctx) {
  const int32_t dims[3] = {4, 1, 1};
  const double spacing[3] = {1, 1, 1}, origin[3] = {0, 0, 0};
  AvmVolume* v = avm_volume_create(ctx, dims, spacing, origin, NULL);
  float* vox = avm_volume_voxels(v);
  vox[0] = 12.6f, vox[1] = -40000.0f, vox[2] = 300.0f, vox[3] = -5.4f;
  const float want16[4] = {13, -32768, 300, -5}, want8[4] = {13, 0, 255, 0};
  AvmVoxelType types[2] = {AVM_VOXEL_INT16, AVM_VOXEL_UINT8};
  for (int t = 0; t < 2; ++t) {
    const char* path = tmp_path(t == 0 ? "int16.nii.gz" : "uint8.nii.gz");
    AVM_CHECK_STATUS(avm_volume_write(ctx, v, path, types[t]), AVM_OK);
    AvmVolume* back = NULL;
    AVM_CHECK_STATUS(avm_volume_read(ctx, path, &back), AVM_OK);
    for (int i = 0; back && i < 4; ++i)
      AVM_CHECK_NEAR(avm_volume_voxels_const(back)[i], t == 0 ? want16[i] : want8[i], 0.0);
    avm_volume_destroy(back);
  }
  AVM_CHECK_STATUS(avm_volume_write(ctx, v, tmp_path("vol.nrrd"), AVM_VOXEL_FLOAT32), AVM_ERR_INVALID_ARGUMENT);
  AVM_CHECK_CONTAINS(avm_context_message(ctx), "unsupported output format");
  vox[0] = NAN;
  check_failure(ctx, avm_volume_write(ctx, v, tmp_path("nan.nii.gz"), AVM_VOXEL_FLOAT32), AVM_ERR_NUMERIC,
                tmp_path("nan.nii.gz"));
  avm_volume_destroy(v);
}

/* Writes the test volume's voxels as little-endian float32, in file order. */
static void write_raw_floats(const char* path, const int32_t dims[3]) {
  size_t n = (size_t)dims[0] * dims[1] * dims[2], at = 0;
  float* buf = malloc(n * sizeof(float));
  for (int k = 0; k < dims[2]; ++k)
    for (int j = 0; j < dims[1]; ++j)
      for (int i = 0; i < dims[0]; ++i) buf[at++] = voxel_value(i, j, k);
  write_bytes(path, buf, n * sizeof(float));
  free(buf);
}

/* The NRRD header of the test volume in the named space: signs says which LPS axes the
 * space negates (RAS: x and y; LAS: y). */
static void nrrd_header(char* out, size_t cap, const int32_t dims[3], int flip_k, const char* space,
                        const double signs[3], const char* data_file) {
  double d[9], s[3] = {0.7, 0.8, 1.5}, o[3] = {-12.5, 30.25, 100.0};
  oblique_direction(d, flip_k);
  char dirs[512] = "";
  for (int c = 0; c < 3; ++c) {
    char one[128];
    snprintf(one, sizeof one, " (%.17g,%.17g,%.17g)", signs[0] * d[c] * s[c], signs[1] * d[3 + c] * s[c],
             signs[2] * d[6 + c] * s[c]);
    strcat(dirs, one);
  }
  int n = snprintf(out, cap,
                   "NRRD0004\n# written by test_io\ntype: float\ndimension: 3\nspace: %s\nsizes: %d %d %d\n"
                   "space directions:%s\nkinds: domain domain domain\nendian: little\nencoding: raw\n"
                   "space origin: (%.17g,%.17g,%.17g)\n",
                   space, dims[0], dims[1], dims[2], dirs, signs[0] * o[0], signs[1] * o[1], signs[2] * o[2]);
  if (data_file) snprintf(out + n, cap - (size_t)n, "data file: %s\n", data_file);
}

static void test_nrrd_spaces(AvmContext* ctx) {
  /* 3 x 4 x 5: VTK takes a first axis of 9 or fewer samples for vector components; 11 x 4 x 5
   * makes VTK's own row order matter (it flips rows for LAS). */
  const int32_t small[3] = {3, 4, 5}, wide[3] = {11, 4, 5};
  struct {
    const char* space;
    double signs[3];
    const int32_t* dims;
    int flip_k;
  } cases[] = {
      {"left-posterior-superior", {1, 1, 1}, small, 0}, {"LPS", {1, 1, 1}, wide, 1},
      {"right-anterior-superior", {-1, -1, 1}, small, 0}, {"RAS", {-1, -1, 1}, wide, 0},
      {"left-anterior-superior", {1, -1, 1}, wide, 0},
  };
  for (size_t c = 0; c < sizeof cases / sizeof cases[0]; ++c) {
    char name[64], raw[64], header[2048];
    snprintf(name, sizeof name, "space%zu.nhdr", c);
    snprintf(raw, sizeof raw, "space%zu.raw", c);
    write_raw_floats(tmp_path(raw), cases[c].dims);
    nrrd_header(header, sizeof header, cases[c].dims, cases[c].flip_k, cases[c].space, cases[c].signs, raw);
    write_text(tmp_path(name), header);
    AvmVolume* expected = make_volume(ctx, cases[c].dims, cases[c].flip_k);
    AvmVolume* got = NULL;
    AVM_CHECK_STATUS(avm_volume_read(ctx, tmp_path(name), &got), AVM_OK);
    if (!got) fprintf(stderr, "  %s\n", avm_context_message(ctx));
    if (got) {
      check_same_geometry(expected, got, 1e-9, cases[c].space);
      check_same_voxels(expected, got, 0.0, cases[c].space);
    }
    avm_volume_destroy(got);
    avm_volume_destroy(expected);
  }
}

/* A .nrrd with the data attached after the header's blank line. */
static void test_nrrd_attached(AvmContext* ctx) {
  const int32_t dims[3] = {12, 3, 2};
  const double signs[3] = {-1, -1, 1};
  char header[2048];
  nrrd_header(header, sizeof header, dims, 0, "RAS", signs, NULL);
  strcat(header, "\n");
  size_t hn = strlen(header), n = (size_t)dims[0] * dims[1] * dims[2], at = 0;
  unsigned char* buf = malloc(hn + 4 * n);
  memcpy(buf, header, hn);
  for (int k = 0; k < dims[2]; ++k)
    for (int j = 0; j < dims[1]; ++j)
      for (int i = 0; i < dims[0]; ++i, ++at) {
        float v = voxel_value(i, j, k);
        memcpy(buf + hn + 4 * at, &v, 4);
      }
  write_bytes(tmp_path("attached.nrrd"), buf, hn + 4 * n);
  free(buf);
  AvmVolume *expected = make_volume(ctx, dims, 0), *got = NULL;
  AVM_CHECK_STATUS(avm_volume_read(ctx, tmp_path("attached.nrrd"), &got), AVM_OK);
  if (got) {
    check_same_geometry(expected, got, 1e-9, "attached.nrrd");
    check_same_voxels(expected, got, 0.0, "attached.nrrd");
  }
  avm_volume_destroy(got);
  avm_volume_destroy(expected);
}

/* MetaImage: TransformMatrix lists each index axis' direction in turn (ITK's convention). */
static void test_metaimage(AvmContext* ctx) {
  const int32_t dims[3] = {4, 3, 2};
  double d[9];
  oblique_direction(d, 0);
  char header[1024];
  int hn = snprintf(header, sizeof header,
                    "ObjectType = Image\nNDims = 3\nBinaryData = True\nBinaryDataByteOrderMSB = False\n"
                    "TransformMatrix = %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g\n"
                    "Offset = -12.5 30.25 100\nElementSpacing = 0.7 0.8 1.5\nDimSize = 4 3 2\n"
                    "ElementType = MET_FLOAT\nElementDataFile = LOCAL\n",
                    d[0], d[3], d[6], d[1], d[4], d[7], d[2], d[5], d[8]);
  size_t n = 24, at = 0;
  unsigned char buf[1024 + 96];
  memcpy(buf, header, (size_t)hn);
  for (int k = 0; k < 2; ++k)
    for (int j = 0; j < 3; ++j)
      for (int i = 0; i < 4; ++i, ++at) {
        float v = voxel_value(i, j, k);
        memcpy(buf + hn + 4 * at, &v, 4);
      }
  write_bytes(tmp_path("vol.mha"), buf, (size_t)hn + 4 * n);
  AvmVolume *expected = make_volume(ctx, dims, 0), *got = NULL;
  AVM_CHECK_STATUS(avm_volume_read(ctx, tmp_path("vol.mha"), &got), AVM_OK);
  if (!got) fprintf(stderr, "  %s\n", avm_context_message(ctx));
  if (got) {
    check_same_geometry(expected, got, 1e-9, "vol.mha");
    check_same_voxels(expected, got, 0.0, "vol.mha");
  }
  avm_volume_destroy(got);
  avm_volume_destroy(expected);
}

/* ------------------------------------------------------------------ DICOM */

/* Minimal explicit-VR little-endian DICOM writer, just enough for a CT slice. */
typedef struct {
  unsigned char data[4096];
  size_t n;
} Buf;

static void put(Buf* b, const void* p, size_t n) {
  memcpy(b->data + b->n, p, n);
  b->n += n;
}
static void put16(Buf* b, unsigned v) {
  unsigned char c[2] = {(unsigned char)(v & 255), (unsigned char)(v >> 8)};
  put(b, c, 2);
}
static void put32(Buf* b, unsigned long v) {
  for (int i = 0; i < 4; ++i) {
    unsigned char c = (unsigned char)((v >> (8 * i)) & 255);
    put(b, &c, 1);
  }
}
/* A short-form element (VR with a 16-bit length); text values are padded to even length. */
static void element(Buf* b, unsigned group, unsigned elem, const char* vr, const void* value, size_t n) {
  put16(b, group);
  put16(b, elem);
  put(b, vr, 2);
  size_t padded = n + (n & 1);
  put16(b, (unsigned)padded);
  put(b, value, n);
  if (n & 1) put(b, vr[0] == 'U' && vr[1] == 'I' ? "\0" : " ", 1);
}
static void text(Buf* b, unsigned group, unsigned elem, const char* vr, const char* s) {
  element(b, group, elem, vr, s, strlen(s));
}
static void ushort_el(Buf* b, unsigned group, unsigned elem, unsigned v) {
  unsigned char c[2] = {(unsigned char)(v & 255), (unsigned char)(v >> 8)};
  element(b, group, elem, "US", c, 2);
}

/* One 4 x 3 slice (columns x rows); pixel (c, r) stores 100*c + 10*r + slice - 1000 before
 * the rescale intercept of -1000. */
static void write_dicom_slice(const char* path, int slice, const double position[3]) {
  Buf b = {{0}, 0};
  unsigned char preamble[128] = {0};
  put(&b, preamble, 128);
  put(&b, "DICM", 4);
  Buf meta = {{0}, 0};
  text(&meta, 0x0002, 0x0010, "UI", "1.2.840.10008.1.2.1");
  put16(&b, 0x0002), put16(&b, 0x0000), put(&b, "UL", 2), put16(&b, 4), put32(&b, (unsigned long)meta.n);
  put(&b, meta.data, meta.n);
  char s[256];
  text(&b, 0x0008, 0x0060, "CS", "CT");
  text(&b, 0x0020, 0x000D, "UI", "1.2.3.4");
  text(&b, 0x0020, 0x000E, "UI", "1.2.3.4.5");
  snprintf(s, sizeof s, "%d", slice + 1);
  text(&b, 0x0020, 0x0013, "IS", s);
  snprintf(s, sizeof s, "%.6f\\%.6f\\%.6f", position[0], position[1], position[2]);
  text(&b, 0x0020, 0x0032, "DS", s);
  text(&b, 0x0020, 0x0037, "DS", "0.866025\\0.5\\0\\-0.5\\0.866025\\0");
  ushort_el(&b, 0x0028, 0x0002, 1);
  text(&b, 0x0028, 0x0004, "CS", "MONOCHROME2");
  ushort_el(&b, 0x0028, 0x0010, 3); /* rows */
  ushort_el(&b, 0x0028, 0x0011, 4); /* columns */
  text(&b, 0x0028, 0x0030, "DS", "0.75\\0.5"); /* row spacing (j), column spacing (i) */
  ushort_el(&b, 0x0028, 0x0100, 16);
  ushort_el(&b, 0x0028, 0x0101, 16);
  ushort_el(&b, 0x0028, 0x0102, 15);
  ushort_el(&b, 0x0028, 0x0103, 1);
  text(&b, 0x0028, 0x1052, "DS", "-1000");
  text(&b, 0x0028, 0x1053, "DS", "1");
  put16(&b, 0x7FE0), put16(&b, 0x0010), put(&b, "OW", 2), put16(&b, 0), put32(&b, 24);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) put16(&b, (unsigned)(100 * c + 10 * r + slice));
  write_bytes(path, b.data, b.n);
}

static void test_dicom_series(AvmContext* ctx) {
  const char* dir = tmp_path("dicom");
  mkdir(dir, 0755);
  const double first[3] = {-20.0, 15.0, 40.0};
  /* File names out of position order: the slices must be sorted by position, not by name. */
  const int file_number[3] = {5, 9, 1};
  for (int slice = 0; slice < 3; ++slice) {
    char name[256];
    snprintf(name, sizeof name, "dicom/im%d.dcm", file_number[slice]);
    double p[3] = {first[0], first[1], first[2] + 2.5 * slice};
    write_dicom_slice(tmp_path(name), slice, p);
  }
  AvmVolume* v = NULL;
  AVM_CHECK_STATUS(avm_volume_read(ctx, dir, &v), AVM_OK);
  if (!v) {
    fprintf(stderr, "  %s\n", avm_context_message(ctx));
    return;
  }
  int32_t dims[3];
  double sp[3], o[3], d[9];
  avm_volume_dims(v, dims);
  avm_volume_spacing(v, sp);
  avm_volume_origin(v, o);
  avm_volume_direction(v, d);
  AVM_CHECK(dims[0] == 4 && dims[1] == 3 && dims[2] == 3);
  AVM_CHECK_NEAR(sp[0], 0.5, 1e-6);
  AVM_CHECK_NEAR(sp[1], 0.75, 1e-6);
  AVM_CHECK_NEAR(sp[2], 2.5, 1e-5);
  for (int k = 0; k < 3; ++k) AVM_CHECK_NEAR(o[k], first[k], 1e-5);
  const double want_d[9] = {0.866025, -0.5, 0, 0.5, 0.866025, 0, 0, 0, 1};
  for (int k = 0; k < 9; ++k) AVM_CHECK_NEAR(d[k], want_d[k], 1e-5);
  const float* vox = avm_volume_voxels_const(v);
  int bad = 0;
  for (int k = 0; k < 3; ++k)
    for (int j = 0; j < 3; ++j)
      for (int i = 0; i < 4; ++i) bad += vox[i + 4 * (j + 3 * k)] != (float)(100 * i + 10 * j + k - 1000);
  AVM_CHECK_MSG(bad == 0, "%d DICOM voxels differ from their file's pixel (column, row, slice)", bad);
  avm_volume_destroy(v);
}

/* ------------------------------------------------------------------ bad inputs */

static void test_missing_and_empty(AvmContext* ctx) {
  AvmSurface* s = NULL;
  AvmQuadMesh* m = NULL;
  AvmVolume* v = NULL;
  check_failure(ctx, avm_surface_read(ctx, tmp_path("missing.stl"), &s), AVM_ERR_IO, tmp_path("missing.stl"));
  AVM_CHECK_CONTAINS(avm_context_message(ctx), "cannot open");
  check_failure(ctx, avm_quadmesh_read(ctx, tmp_path("missing.vtp"), &m), AVM_ERR_IO, tmp_path("missing.vtp"));
  check_failure(ctx, avm_volume_read(ctx, tmp_path("missing.nii.gz"), &v), AVM_ERR_IO, tmp_path("missing.nii.gz"));
  AVM_CHECK_CONTAINS(avm_context_message(ctx), "cannot open");
  check_failure(ctx, avm_surface_read(ctx, tmp_path("mesh.xyz"), &s), AVM_ERR_INVALID_ARGUMENT, tmp_path("mesh.xyz"));
  write_text(tmp_path("vol.img"), "x");
  check_failure(ctx, avm_volume_read(ctx, tmp_path("vol.img"), &v), AVM_ERR_INVALID_ARGUMENT, tmp_path("vol.img"));
  const char* empties[] = {"empty.stl", "empty.vtp", "empty.vtk", "empty.obj", "empty.ply"};
  for (int i = 0; i < 5; ++i) {
    write_text(tmp_path(empties[i]), "");
    check_failure(ctx, avm_surface_read(ctx, tmp_path(empties[i]), &s), AVM_ERR_FORMAT, tmp_path(empties[i]));
  }
  check_failure(ctx, avm_quadmesh_read(ctx, tmp_path("empty.vtp"), &m), AVM_ERR_FORMAT, tmp_path("empty.vtp"));
  write_text(tmp_path("empty.nii"), "");
  check_failure(ctx, avm_volume_read(ctx, tmp_path("empty.nii"), &v), AVM_ERR_FORMAT, tmp_path("empty.nii"));
  write_text(tmp_path("empty.nrrd"), "");
  check_failure(ctx, avm_volume_read(ctx, tmp_path("empty.nrrd"), &v), AVM_ERR_FORMAT, tmp_path("empty.nrrd"));
  AVM_CHECK(s == NULL && m == NULL && v == NULL);
}

/* A binary STL: 80-byte header, triangle count, 50 bytes per triangle. */
static size_t binary_stl(unsigned char* out, uint32_t declared, int written, float nan_at) {
  memset(out, 0, 80);
  memcpy(out, "binary stl written by test_io", 29);
  memcpy(out + 80, &declared, 4);
  size_t n = 84;
  for (int t = 0; t < written; ++t) {
    float f[12] = {0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 0};
    f[3] = (float)t;
    if (t == 1) f[7] = nan_at;
    memcpy(out + n, f, 48);
    memset(out + n + 48, 0, 2);
    n += 50;
  }
  return n;
}

static void test_bad_surfaces(AvmContext* ctx) {
  unsigned char buf[84 + 50 * 10];
  AvmSurface* s = NULL;
  size_t n = binary_stl(buf, 10, 2, 0.0f);
  write_bytes(tmp_path("truncated.stl"), buf, n);
  check_failure(ctx, avm_surface_read(ctx, tmp_path("truncated.stl"), &s), AVM_ERR_FORMAT, tmp_path("truncated.stl"));
  n = binary_stl(buf, 3, 3, NAN);
  write_bytes(tmp_path("nan.stl"), buf, n);
  check_failure(ctx, avm_surface_read(ctx, tmp_path("nan.stl"), &s), AVM_ERR_NUMERIC, tmp_path("nan.stl"));
  write_text(tmp_path("garbage.vtp"), "<VTKFile type=\"PolyData\"> this is not XML at all <<<");
  check_failure(ctx, avm_surface_read(ctx, tmp_path("garbage.vtp"), &s), AVM_ERR_FORMAT, tmp_path("garbage.vtp"));
  AvmQuadMesh* m = NULL;
  check_failure(ctx, avm_quadmesh_read(ctx, tmp_path("garbage.vtp"), &m), AVM_ERR_FORMAT, tmp_path("garbage.vtp"));
  write_text(tmp_path("nopoints.vtk"), "# vtk DataFile Version 4.2\nempty\nASCII\nDATASET POLYDATA\nPOINTS 0 float\n");
  check_failure(ctx, avm_surface_read(ctx, tmp_path("nopoints.vtk"), &s), AVM_ERR_FORMAT, tmp_path("nopoints.vtk"));
  check_failure(ctx, avm_quadmesh_read(ctx, tmp_path("nopoints.vtk"), &m), AVM_ERR_FORMAT, tmp_path("nopoints.vtk"));
  write_text(tmp_path("grid.vtk"),
             "# vtk DataFile Version 4.2\ng\nASCII\nDATASET STRUCTURED_POINTS\nDIMENSIONS 2 2 2\nSPACING 1 1 1\n"
             "ORIGIN 0 0 0\n");
  check_failure(ctx, avm_surface_read(ctx, tmp_path("grid.vtk"), &s), AVM_ERR_FORMAT, tmp_path("grid.vtk"));
  /* A VTK XML file larger than the mesh limits allow is refused before it is read (the cap of
   * the legacy and PLY parsers): with limits of 1 point and 1 cell, a sparse 65 MB file. */
  AvmLimits saved = avm_context_limits(ctx), tiny = saved;
  tiny.max_mesh_points = 1;
  tiny.max_mesh_cells = 1;
  avm_context_set_limits(ctx, &tiny);
  const char* big = tmp_path("big.vtp");
  write_text(big, "<VTKFile type=\"PolyData\">");
  AVM_CHECK(truncate(big, 65 << 20) == 0);
  check_failure(ctx, avm_surface_read(ctx, big, &s), AVM_ERR_LIMIT, big);
  AVM_CHECK_CONTAINS(avm_context_message(ctx), "more than the limit");
  check_failure(ctx, avm_quadmesh_read(ctx, big, &m), AVM_ERR_LIMIT, big);
  avm_context_set_limits(ctx, &saved);
  unlink(big);
  AVM_CHECK(s == NULL && m == NULL);
}

/* A NIfTI-1 header (348 bytes + 4 bytes of extension flag) for a float32 volume. */
static void nifti_header(unsigned char h[352], int nx, int ny, int nz) {
  memset(h, 0, 352);
  int32_t sizeof_hdr = 348;
  memcpy(h, &sizeof_hdr, 4);
  int16_t dim[8] = {3, (int16_t)nx, (int16_t)ny, (int16_t)nz, 1, 1, 1, 1};
  memcpy(h + 40, dim, sizeof dim);
  int16_t datatype = 16, bitpix = 32;
  memcpy(h + 70, &datatype, 2);
  memcpy(h + 72, &bitpix, 2);
  float pixdim[8] = {1, 1, 1, 1, 1, 1, 1, 1};
  memcpy(h + 76, pixdim, sizeof pixdim);
  float vox_offset = 352;
  memcpy(h + 108, &vox_offset, 4);
  memcpy(h + 344, "n+1\0", 4);
}

static void test_bad_volumes(AvmContext* ctx) {
  AvmVolume* v = NULL;
  unsigned char h[352 + 16];
  nifti_header(h, 30000, 30000, 30000);
  memset(h + 352, 0, 16);
  const char* absurd = tmp_path("absurd.nii");
  write_bytes(absurd, h, sizeof h);
  check_failure(ctx, avm_volume_read(ctx, absurd, &v), AVM_ERR_LIMIT, absurd);
  AVM_CHECK_CONTAINS(avm_context_message(ctx), "30000 x 30000 x 30000");
  AVM_CHECK_CONTAINS(avm_context_message(ctx), "raise AvmLimits");

  nifti_header(h, 4, 4, 4); /* 256 bytes of voxels declared, 16 present */
  write_bytes(tmp_path("truncated.nii"), h, sizeof h);
  check_failure(ctx, avm_volume_read(ctx, tmp_path("truncated.nii"), &v), AVM_ERR_FORMAT, tmp_path("truncated.nii"));

  const int32_t dims[3] = {11, 4, 5};
  const double lps[3] = {1, 1, 1};
  char header[2048];
  nrrd_header(header, sizeof header, dims, 0, "LPS", lps, "no_such.raw");
  write_text(tmp_path("nodata.nhdr"), header);
  check_failure(ctx, avm_volume_read(ctx, tmp_path("nodata.nhdr"), &v), AVM_ERR_IO, tmp_path("nodata.nhdr"));
  AVM_CHECK_CONTAINS(avm_context_message(ctx), "no_such.raw");

  const int32_t huge[3] = {100000, 100000, 100000};
  nrrd_header(header, sizeof header, huge, 0, "LPS", lps, "no_such.raw");
  write_text(tmp_path("absurd.nhdr"), header);
  check_failure(ctx, avm_volume_read(ctx, tmp_path("absurd.nhdr"), &v), AVM_ERR_LIMIT, tmp_path("absurd.nhdr"));
  AVM_CHECK_CONTAINS(avm_context_message(ctx), "100000 x 100000 x 100000");
  write_text(tmp_path("absurd.mha"),
             "ObjectType = Image\nNDims = 3\nDimSize = 100000 100000 100000\nElementType = MET_SHORT\n"
             "ElementDataFile = LOCAL\n0123456789");
  check_failure(ctx, avm_volume_read(ctx, tmp_path("absurd.mha"), &v), AVM_ERR_LIMIT, tmp_path("absurd.mha"));

  write_raw_floats(tmp_path("short.raw"), (const int32_t[3]){11, 4, 2}); /* 2 of 5 slices */
  nrrd_header(header, sizeof header, dims, 0, "LPS", lps, "short.raw");
  write_text(tmp_path("short.nhdr"), header);
  check_failure(ctx, avm_volume_read(ctx, tmp_path("short.nhdr"), &v), AVM_ERR_FORMAT, tmp_path("short.nhdr"));

  write_text(tmp_path("notnrrd.nrrd"), "PNG or something\nsizes: 1 2 3\n\n");
  check_failure(ctx, avm_volume_read(ctx, tmp_path("notnrrd.nrrd"), &v), AVM_ERR_FORMAT, tmp_path("notnrrd.nrrd"));

  const char* empty_dir = tmp_path("not_dicom");
  mkdir(empty_dir, 0755);
  write_text(tmp_path("not_dicom/readme.txt"), "no images here\n");
  check_failure(ctx, avm_volume_read(ctx, empty_dir, &v), AVM_ERR_FORMAT, empty_dir);
  AVM_CHECK_CONTAINS(avm_context_message(ctx), "DICOM");
  AVM_CHECK(v == NULL);
}

/* Runs fn with stdout and stderr sent to a file; returns how many bytes were printed. */
static long run_silently(void (*fn)(AvmContext*), AvmContext* ctx, const char* log) {
  fflush(stdout);
  fflush(stderr);
  int saved_out = dup(1), saved_err = dup(2);
  int fd = open(log, O_WRONLY | O_CREAT | O_TRUNC, 0644);
  dup2(fd, 1);
  dup2(fd, 2);
  close(fd);
  fn(ctx);
  fflush(stdout);
  fflush(stderr);
  dup2(saved_out, 1);
  dup2(saved_err, 2);
  close(saved_out);
  close(saved_err);
  struct stat sb;
  return stat(log, &sb) == 0 ? (long)sb.st_size : -1;
}

/* ------------------------------------------------------------------ legacy .vtk (own parser), LZ4 / LZMA VTP */

/* Legacy files the library parses itself (avm_vtk_legacy.c): the 5.x OFFSETS / CONNECTIVITY
 * layout, an unstructured grid of quads, METADATA after an array, attributes; and faults it
 * must refuse with the line and the fault. */
static void test_legacy_parser(AvmContext* ctx) {
  const char* v5 =
      "# vtk DataFile Version 5.1\nv5\nASCII\nDATASET POLYDATA\nPOINTS 4 float\n0 0 0 1 0 0 1 1 0 0 1 0\n"
      "METADATA\nINFORMATION 0\n\nPOLYGONS 3 6\nOFFSETS vtktypeint64\n0 3 6\nCONNECTIVITY vtktypeint64\n0 1 2 0 2 3\n"
      "POINT_DATA 4\nSCALARS h double 1\nLOOKUP_TABLE default\n0 1 2 3\nNORMALS n float\n0 0 1 0 0 1 0 0 1 0 0 1\n"
      "CELL_DATA 2\nFIELD f 1\nq 2 2 unsigned_char\n1 2 3 4\n";
  write_text(tmp_path("v5.vtk"), v5);
  AvmSurface* s = NULL;
  AVM_CHECK_STATUS(avm_surface_read(ctx, tmp_path("v5.vtk"), &s), AVM_OK);
  AVM_CHECK(s && avm_surface_triangle_count(s) == 2 && avm_surface_point_count(s) == 4);
  avm_surface_destroy(s);
  s = NULL;
  const char* grid =
      "# vtk DataFile Version 4.2\ng\nASCII\nDATASET UNSTRUCTURED_GRID\nPOINTS 6 double\n"
      "0 0 0 1 0 0 2 0 0 0 1 0 1 1 0 2 1 0\nCELLS 2 10\n4 0 1 4 3\n4 1 2 5 4\nCELL_TYPES 2\n9\n9\n";
  write_text(tmp_path("grid_quads.vtk"), grid);
  AvmQuadMesh* m = NULL;
  AVM_CHECK_STATUS(avm_quadmesh_read(ctx, tmp_path("grid_quads.vtk"), &m), AVM_OK);
  AVM_CHECK(m && avm_quadmesh_quad_count(m) == 2);
  avm_quadmesh_destroy(m);
  m = NULL;
  static const char head[] = "# vtk DataFile Version 4.2\nb\nASCII\nDATASET POLYDATA\nPOINTS 3 float\n0 0 0 1 0 0 0 1 0\n";
  struct {
    const char* name;
    const char* body;
    AvmStatus status;
    const char* says;
  } cases[] = {
      {"sg.vtk", "# vtk DataFile Version 4.2\nb\nASCII\nDATASET STRUCTURED_GRID\nDIMENSIONS 1 1 1\n", AVM_ERR_FORMAT,
       "only POLYDATA"},
      {"short.vtk", "POLYGONS 1 4\n3 0 1\n", AVM_ERR_FORMAT, "truncated"},
      {"id.vtk", "POLYGONS 1 4\n3 0 1 7\n", AVM_ERR_FORMAT, "uses point 7"},
      {"pd.vtk", "POLYGONS 1 4\n3 0 1 2\nPOINT_DATA 5\n", AVM_ERR_FORMAT, "POINT_DATA 5"},
      {"kw.vtk", "POLYGONS 1 4\n3 0 1 2\nFIELD0FieldData 1\n", AVM_ERR_FORMAT, "not a section"},
      {"big.vtk", "POLYGONS 1 4000000000000\n3 0 1 2\n", AVM_ERR_LIMIT, "max_mesh_cells"},
      {"type.vtk", "POLYGONS 1 4\n3 0 1 2\nCELL_DATA 1\nSCALARS c variant 1\nLOOKUP_TABLE default\n1\n",
       AVM_ERR_FORMAT, "variant"},
      {"offsets.vtk", "POLYGONS 2 3\nOFFSETS int\n0 3\nCONNECTIVITY int\n0 1 2\n", AVM_ERR_FORMAT, "OFFSETS"},
  };
  for (size_t i = 0; i < sizeof cases / sizeof cases[0]; ++i) {
    char text[1024];
    snprintf(text, sizeof text, "%s%s", strncmp(cases[i].body, "# vtk", 5) == 0 ? "" : head, cases[i].body);
    const char* path = tmp_path(cases[i].name);
    write_text(path, text);
    check_failure(ctx, avm_surface_read(ctx, path, &s), cases[i].status, path);
    AVM_CHECK_CONTAINS(avm_context_message(ctx), cases[i].says);
    AVM_CHECK(s == NULL);
  }
  /* binary: a points block one byte short */
  static const char bin_head[] = "# vtk DataFile Version 4.2\nb\nBINARY\nDATASET POLYDATA\nPOINTS 3 float\n";
  unsigned char bin[sizeof bin_head - 1 + 35];
  memcpy(bin, bin_head, sizeof bin_head - 1);
  memset(bin + sizeof bin_head - 1, 0, 35);
  write_bytes(tmp_path("bin_short.vtk"), bin, sizeof bin);
  check_failure(ctx, avm_surface_read(ctx, tmp_path("bin_short.vtk"), &s), AVM_ERR_FORMAT, tmp_path("bin_short.vtk"));
  AVM_CHECK_CONTAINS(avm_context_message(ctx), "truncated");
}

/* Binary PLY, both byte orders, with properties and elements the reader must step over
 * (the library's own PLY reader, avm_ply.c). */
static void put_be(unsigned char* at, const void* v, size_t n, int big) {
  const unsigned char* b = (const unsigned char*)v;
  for (size_t i = 0; i < n; ++i) at[i] = big ? b[n - 1 - i] : b[i];
}

static void test_ply_binary(AvmContext* ctx) {
  for (int big = 0; big < 2; ++big) {
    char head[512];
    int h = snprintf(head, sizeof head,
                     "ply\nformat binary_%s_endian 1.0\ncomment avm test\nelement vertex 4\nproperty double x\n"
                     "property uchar red\nproperty float y\nproperty float z\nelement edge 1\nproperty int a\n"
                     "element face 2\nproperty list uchar int vertex_indices\nproperty list ushort float w\nend_header\n",
                     big ? "big" : "little");
    unsigned char buf[1024];
    memcpy(buf, head, (size_t)h);
    size_t n = (size_t)h;
    const double xy[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
    for (int v = 0; v < 4; ++v) {
      float y = (float)xy[v][1], z = 2.5f;
      put_be(buf + n, &xy[v][0], 8, big), n += 8;
      buf[n++] = 200;
      put_be(buf + n, &y, 4, big), n += 4;
      put_be(buf + n, &z, 4, big), n += 4;
    }
    int32_t edge = 7;
    put_be(buf + n, &edge, 4, big), n += 4;
    const int32_t faces[2][3] = {{0, 1, 2}, {0, 2, 3}};
    for (int f = 0; f < 2; ++f) {
      buf[n++] = 3;
      for (int k = 0; k < 3; ++k) put_be(buf + n, &faces[f][k], 4, big), n += 4;
      uint16_t count = 1;
      float w = 0.5f;
      put_be(buf + n, &count, 2, big), n += 2;
      put_be(buf + n, &w, 4, big), n += 4;
    }
    const char* path = tmp_path(big ? "be.ply" : "le.ply");
    write_bytes(path, buf, n);
    AvmSurface* s = NULL;
    AVM_CHECK_STATUS(avm_surface_read(ctx, path, &s), AVM_OK);
    AVM_CHECK(s && avm_surface_point_count(s) == 4 && avm_surface_triangle_count(s) == 2);
    if (s) {
      const double* xyz = avm_surface_points(s);
      AVM_CHECK(xyz[3] == 1.0 && xyz[7] == 1.0 && xyz[11] == 2.5);
    }
    avm_surface_destroy(s);
    /* one byte short: refused as truncated */
    write_bytes(path, buf, n - 1);
    s = NULL;
    check_failure(ctx, avm_surface_read(ctx, path, &s), AVM_ERR_FORMAT, path);
    AVM_CHECK_CONTAINS(avm_context_message(ctx), "truncated");
  }
}

/* VTP files compressed with LZ4 and LZMA (one block per array, as make_corpus.py writes them):
 * read through VTK after the last offset was decompressed ahead of it. */
static void test_vtp_lz4_lzma(AvmContext* ctx) {
  const char* head =
      "<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" "
      "compressor=\"%s\">\n<PolyData>\n<Piece NumberOfPoints=\"3\" NumberOfPolys=\"1\">\n<Points>\n%s</Points>\n"
      "<Polys>\n%s%s</Polys>\n</Piece>\n</PolyData>\n</VTKFile>\n";
  const char* arrays[2][3] = {
      {
          "<DataArray type=\"Float32\" Name=\"Points\" NumberOfComponents=\"3\" format=\"binary\">AQAAACQAAAAkAAAAJgAAAA==8BUAAAAAAAAAAAAAAAAAAIA/AAAAAAAAAAAAAAAAAACAPwAAAAA=</DataArray>\n",
          "<DataArray type=\"Int64\" Name=\"connectivity\" NumberOfComponents=\"1\" format=\"binary\">AQAAABgAAAAYAAAAGgAAAA==8AkAAAAAAAAAAAEAAAAAAAAAAgAAAAAAAAA=</DataArray>\n",
          "<DataArray type=\"Int64\" Name=\"offsets\" NumberOfComponents=\"1\" format=\"binary\">AQAAAAgAAAAIAAAACQAAAA==gAMAAAAAAAAA</DataArray>\n"
      },
      {
          "<DataArray type=\"Float32\" Name=\"Points\" NumberOfComponents=\"3\" format=\"binary\">AQAAACQAAAAkAAAASAAAAA==/Td6WFoAAATm1rRGAgAhARYAAAB0L+Wj4AAjAAtdAABszlC68jL3hAAAAACmaXGOtaCv2gABJySf40DGH7bzfQEAAAAABFla</DataArray>\n",
          "<DataArray type=\"Int64\" Name=\"connectivity\" NumberOfComponents=\"1\" format=\"binary\">AQAAABgAAAAYAAAASAAAAA==/Td6WFoAAATm1rRGAgAhARYAAAB0L+Wj4AAXAApdAABqfrsUbxs9d+AAAACN6XGpD9JucQABJhhZrjTwH7bzfQEAAAAABFla</DataArray>\n",
          "<DataArray type=\"Int64\" Name=\"offsets\" NumberOfComponents=\"1\" format=\"binary\">AQAAAAgAAAAIAAAAQAAAAA==/Td6WFoAAATm1rRGAgAhARYAAAB0L+WjAQAHAwAAAAAAAAAAhTUFpb5icUsAASAIuxnZux+2830BAAAAAARZWg==</DataArray>\n"
      }};
  const char* names[2] = {"vtkLZ4DataCompressor", "vtkLZMADataCompressor"};
  for (int k = 0; k < 2; ++k) {
    char text[4096];
    snprintf(text, sizeof text, head, names[k], arrays[k][0], arrays[k][1], arrays[k][2]);
    const char* path = tmp_path(k ? "lzma.vtp" : "lz4.vtp");
    write_text(path, text);
    AvmSurface* s = NULL;
    AVM_CHECK_STATUS(avm_surface_read(ctx, path, &s), AVM_OK);
    AVM_CHECK(s && avm_surface_triangle_count(s) == 1);
    avm_surface_destroy(s);
  }
}

static void bad_inputs(AvmContext* ctx) {
  test_missing_and_empty(ctx);
  test_bad_surfaces(ctx);
  test_quadmesh_bad(ctx);
  test_legacy_parser(ctx);
  test_bad_volumes(ctx);
}

int main(void) {
  snprintf(g_dir, sizeof g_dir, "%s/avm-test-io-XXXXXX", getenv("TMPDIR") ? getenv("TMPDIR") : "/tmp");
  if (!mkdtemp(g_dir)) {
    perror("mkdtemp");
    return 1;
  }
  AvmContext* ctx = avm_context_create();
  test_surface_round_trip(ctx);
  test_surface_obj_ply(ctx);
  test_quadmesh_round_trip(ctx);
  test_quadmesh_plain(ctx);
  test_vtp_lz4_lzma(ctx);
  test_ply_binary(ctx);
  test_nifti_round_trip(ctx);
  test_nifti_voxel_types(ctx);
  test_nrrd_spaces(ctx);
  test_nrrd_attached(ctx);
  test_metaimage(ctx);
  test_dicom_series(ctx);

  /* The library never prints, even when VTK complains: any output here is a failure (and
   * the failed checks of these tests land in the log too, so it is echoed). */
  char log[600];
  snprintf(log, sizeof log, "%s.log", g_dir);
  long printed = run_silently(bad_inputs, ctx, log);
  if (printed != 0) {
    size_t n = 0;
    unsigned char* text = read_bytes(log, &n);
    fprintf(stderr, "output during bad-input tests:\n%.*s\n", (int)n, text ? (const char*)text : "");
    free(text);
  }
  AVM_CHECK_MSG(printed == 0, "%ld bytes were printed while reading bad inputs", printed);
  unlink(log);
  avm_context_destroy(ctx);

  if (avm_test_failures == 0) {
    char cmd[700];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", g_dir);
    if (system(cmd) != 0) fprintf(stderr, "could not remove %s\n", g_dir);
  } else {
    fprintf(stderr, "test files kept in %s\n", g_dir);
  }
  return AVM_TEST_EXIT_CODE();
}
