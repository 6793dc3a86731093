/* The surface readers and writers (avm_io.h): .vtp .vtk .stl .obj .ply round trips, the
 * library's own legacy .vtk and PLY parsers, LZ4/LZMA-compressed VTK XML, and bad inputs
 * (truncated, non-finite, hostile headers, over the limits), each refused with the right status
 * and a message starting with the file's path, without printing anything. */
#define _POSIX_C_SOURCE 200809L
#include "test_io_common.h"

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

/* Missing files, unknown suffixes and empty files of every surface format. */
static void test_missing_and_empty(AvmContext* ctx) {
  AvmSurface* s = NULL;
  check_failure(ctx, avm_surface_read(ctx, tmp_path("missing.stl"), &s), AVM_ERR_IO, tmp_path("missing.stl"));
  AVM_CHECK_CONTAINS(avm_context_message(ctx), "cannot open");
  check_failure(ctx, avm_surface_read(ctx, tmp_path("mesh.xyz"), &s), AVM_ERR_INVALID_ARGUMENT, tmp_path("mesh.xyz"));
  const char* empties[] = {"empty.stl", "empty.vtp", "empty.vtk", "empty.obj", "empty.ply"};
  for (int i = 0; i < 5; ++i) {
    write_text(tmp_path(empties[i]), "");
    check_failure(ctx, avm_surface_read(ctx, tmp_path(empties[i]), &s), AVM_ERR_FORMAT, tmp_path(empties[i]));
  }
  AVM_CHECK(s == NULL);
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

static void good_inputs(AvmContext* ctx) {
  test_surface_round_trip(ctx);
  test_surface_obj_ply(ctx);
  test_vtp_lz4_lzma(ctx);
  test_ply_binary(ctx);
}

static void bad_inputs(AvmContext* ctx) {
  test_missing_and_empty(ctx);
  test_bad_surfaces(ctx);
  test_legacy_parser(ctx);
}

int main(void) { return io_test_main("test-io-surface", good_inputs, bad_inputs); }
