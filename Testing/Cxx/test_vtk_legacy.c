/* The library's own legacy VTK parser (io/avm_vtk_legacy.c, avm_vtk_legacy.h). Files read as written:
 * ASCII polydata in the pre-5 cell layout and the 5.x OFFSETS / CONNECTIVITY one, BINARY (big-endian
 * points, cells, attributes), an unstructured grid with its cell types, POINT_DATA / CELL_DATA scalars,
 * vectors and FIELD arrays (names %XX-decoded), string arrays. Every damaged file refused with the file
 * and line named and the fault said: empty, not legacy VTK, a bad version or file type, another dataset
 * type, a section twice, a count that is not a number, values or binary bytes cut short, cells that
 * do not add up, a point id out of range or negative, offsets that do not start at 0 or go back,
 * cell types that do not match their cells, attributes of the wrong size; and counts over the
 * context's AvmLimits refused as AVM_ERR_LIMIT before anything is allocated. */
#define _POSIX_C_SOURCE 200809L /* mkdtemp */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "avm_test.h"
#include "avm_vtk_legacy.h"

static AvmStatus parse(AvmContext* ctx, const char* text, size_t n, int accept, AvmLegacyData* d) {
  memset(d, 0, sizeof *d);
  return avm_vtk_legacy_parse(ctx, "mesh.vtk", text, n, accept, d);
}

/* text must be refused with status, the message naming the file, line (0: no line asked) and fault. */
static void check_bad(AvmContext* ctx, const char* text, AvmStatus status, int line, const char* fault) {
  AvmLegacyData d;
  AVM_CHECK_STATUS(parse(ctx, text, strlen(text), AVM_LEGACY_POLYDATA | AVM_LEGACY_UNSTRUCTURED_GRID, &d), status);
  const char* msg = avm_context_message(ctx);
  AVM_CHECK_CONTAINS(msg, "mesh.vtk: ");
  if (line) {
    char at[32];
    snprintf(at, sizeof at, "line %d:", line);
    AVM_CHECK_CONTAINS(msg, at);
  }
  AVM_CHECK_CONTAINS(msg, fault);
  avm_vtk_legacy_free(&d);
}

static const AvmLegacyArray* find_array(const AvmLegacyArrays* a, const char* name) {
  for (size_t i = 0; i < a->count; ++i)
    if (strcmp(a->items[i].name, name) == 0) return &a->items[i];
  return NULL;
}

#define HEAD4 "# vtk DataFile Version 4.2\ntitle line, any bytes: \x01\xff\nASCII\nDATASET POLYDATA\n"
#define HEAD5 "# vtk DataFile Version 5.1\nquads\nASCII\nDATASET POLYDATA\n"

static void test_ascii_polydata(AvmContext* ctx) {
  const char* v4 = HEAD4
      "POINTS 5 float\n0 0 0  1 0 0  1 1 0\n0 1 0  0.5 0.5 1e-3\n"
      "POLYGONS 2 9\n4 0 1 2 3\n3 0 1 4\n"
      "LINES 1 3\n2 3 4\n"
      "POINT_DATA 5\nSCALARS thick%20ness double 1\nLOOKUP_TABLE default\n0.5 0.6 0.7 0.8 0.9\n"
      "VECTORS dir float\n1 0 0 0 1 0 0 0 1 1 1 1 -1 -2 -3\n"
      "CELL_DATA 3\nFIELD FieldData 2\nid 1 3 int\n7 8 9\nnames 1 3 string\nleaflet%200\nwall\nx\n"; /* strings: one a
                                                                                                        line */
  AvmLegacyData d;
  AvmStatus st = parse(ctx, v4, strlen(v4), AVM_LEGACY_POLYDATA, &d);
  AVM_CHECK_MSG(st == AVM_OK, "%s", avm_context_message(ctx));
  AVM_CHECK(d.kind == AVM_LEGACY_POLYDATA && d.major == 4 && d.minor == 2 && !d.binary);
  AVM_CHECK(d.n_points == 5 && d.points && d.points[3] == 1 && d.points[14] == 1e-3);
  AVM_CHECK(d.polys.present && d.polys.n_cells == 2 && d.polys.offsets[0] == 0 && d.polys.offsets[1] == 4 &&
            d.polys.offsets[2] == 7 && d.polys.conn[6] == 4);
  AVM_CHECK(d.lines.present && d.lines.n_cells == 1 && d.lines.conn[1] == 4 && !d.verts.present && !d.strips.present);
  const AvmLegacyArray* a = find_array(&d.point_data, "thick ness");
  AVM_CHECK(a && a->attribute == AVM_LEGACY_ATTR_SCALARS && a->type == AVM_LEGACY_DOUBLE && a->tuples == 5 &&
            a->components == 1 && a->values[4] == 0.9);
  a = find_array(&d.point_data, "dir");
  AVM_CHECK(a && a->attribute == AVM_LEGACY_ATTR_VECTORS && a->components == 3 && a->values[14] == -3);
  a = find_array(&d.cell_data, "id");
  AVM_CHECK(a && a->attribute == AVM_LEGACY_ATTR_NONE && a->type == AVM_LEGACY_INT && a->values[2] == 9);
  a = find_array(&d.cell_data, "names");
  AVM_CHECK(a && a->type == AVM_LEGACY_STRING && a->strings && strcmp(a->strings[0], "leaflet 0") == 0 &&
            strcmp(a->strings[2], "x") == 0);
  avm_vtk_legacy_free(&d);

  /* the 5.x layout, and case-insensitive keywords */
  const char* v5 = HEAD5
      "points 4 double\n0 0 0 1 0 0 1 1 0 0 1 0\n"
      "POLYGONS 2 4\nOFFSETS vtktypeint64\n0 4\nCONNECTIVITY vtktypeint64\n0 1 2 3\n";
  AVM_CHECK_STATUS(parse(ctx, v5, strlen(v5), AVM_LEGACY_POLYDATA, &d), AVM_OK);
  AVM_CHECK(d.major == 5 && d.polys.n_cells == 1 && d.polys.offsets[1] == 4 && d.polys.conn[3] == 3);
  avm_vtk_legacy_free(&d);
}

static void put_be32(unsigned char* b, uint32_t v) {
  for (int i = 0; i < 4; ++i) b[i] = (unsigned char)(v >> (24 - 8 * i));
}

static void test_binary(AvmContext* ctx) {
  /* 3 float points, one triangle (pre-5 layout: int32 count and ids), one float scalar per point */
  unsigned char buf[1024];
  size_t n = 0;
  const char* h1 = "# vtk DataFile Version 3.0\nbinary\nBINARY\nDATASET POLYDATA\nPOINTS 3 float\n";
  memcpy(buf + n, h1, strlen(h1)), n += strlen(h1);
  const float xyz[9] = {0, 0, 0, 2.5f, 0, 0, 0, -1.25f, 3};
  for (int i = 0; i < 9; ++i) {
    uint32_t u;
    memcpy(&u, &xyz[i], 4);
    put_be32(buf + n, u), n += 4;
  }
  const char* h2 = "\nPOLYGONS 1 4\n";
  memcpy(buf + n, h2, strlen(h2)), n += strlen(h2);
  const uint32_t tri[4] = {3, 0, 1, 2};
  for (int i = 0; i < 4; ++i) put_be32(buf + n, tri[i]), n += 4;
  const char* h3 = "\nPOINT_DATA 3\nSCALARS s float\nLOOKUP_TABLE default\n";
  memcpy(buf + n, h3, strlen(h3)), n += strlen(h3);
  for (int i = 0; i < 3; ++i) {
    float s = 0.25f * (float)i;
    uint32_t u;
    memcpy(&u, &s, 4);
    put_be32(buf + n, u), n += 4;
  }
  buf[n++] = '\n';
  AvmLegacyData d;
  AVM_CHECK_STATUS(parse(ctx, (const char*)buf, n, AVM_LEGACY_POLYDATA, &d), AVM_OK);
  AVM_CHECK(d.binary && d.n_points == 3 && d.points[3] == 2.5 && d.points[7] == -1.25 && d.points[8] == 3);
  AVM_CHECK(d.polys.n_cells == 1 && d.polys.conn[2] == 2);
  const AvmLegacyArray* a = find_array(&d.point_data, "s");
  AVM_CHECK(a && a->tuples == 3 && a->values[2] == 0.5);
  avm_vtk_legacy_free(&d);
  /* the same bytes cut inside the points, inside the cells, and with one id past the points */
  AVM_CHECK_STATUS(parse(ctx, (const char*)buf, strlen(h1) + 20, AVM_LEGACY_POLYDATA, &d), AVM_ERR_FORMAT);
  AVM_CHECK_CONTAINS(
      avm_context_message(ctx),
      "POINTS declares 9 values, which need at least 36 bytes, but the file holds 21 after its header: truncated");
  avm_vtk_legacy_free(&d);
  AVM_CHECK_STATUS(parse(ctx, (const char*)buf, strlen(h1) + 36 + strlen(h2) + 10, AVM_LEGACY_POLYDATA, &d),
                   AVM_ERR_FORMAT);
  AVM_CHECK_CONTAINS(avm_context_message(ctx), "truncated");
  avm_vtk_legacy_free(&d);
  put_be32(buf + strlen(h1) + 36 + strlen(h2) + 12, 3);
  AVM_CHECK_STATUS(parse(ctx, (const char*)buf, n, AVM_LEGACY_POLYDATA, &d), AVM_ERR_FORMAT);
  AVM_CHECK_CONTAINS(avm_context_message(ctx), "POLYGONS cell 1 uses point 3 but the file has 3 points");
  avm_vtk_legacy_free(&d);
}

static void test_grid(AvmContext* ctx) {
  const char* grid =
      "# vtk DataFile Version 4.2\ngrid\nASCII\nDATASET UNSTRUCTURED_GRID\n"
      "POINTS 5 float\n0 0 0 1 0 0 1 1 0 0 1 0 0 0 1\n"
      "CELLS 2 9\n4 0 1 2 3\n3 0 1 4\nCELL_TYPES 2\n9\n5\n"
      "CELL_DATA 2\nSCALARS kind int\nLOOKUP_TABLE default\n1 2\n";
  AvmLegacyData d;
  AVM_CHECK_STATUS(parse(ctx, grid, strlen(grid), AVM_LEGACY_UNSTRUCTURED_GRID, &d), AVM_OK);
  AVM_CHECK(d.kind == AVM_LEGACY_UNSTRUCTURED_GRID && d.cells.n_cells == 2 && d.n_cell_types == 2 &&
            d.cell_types[0] == 9 && d.cell_types[1] == 5);
  AVM_CHECK(find_array(&d.cell_data, "kind") && find_array(&d.cell_data, "kind")->values[1] == 2);
  avm_vtk_legacy_free(&d);
  /* a grid where only polydata is read */
  AVM_CHECK_STATUS(parse(ctx, grid, strlen(grid), AVM_LEGACY_POLYDATA, &d), AVM_ERR_FORMAT);
  AVM_CHECK_CONTAINS(avm_context_message(ctx), "only POLYDATA is read here");
  avm_vtk_legacy_free(&d);
  check_bad(
      ctx,
      "# vtk DataFile Version 4.2\ngrid\nASCII\nDATASET UNSTRUCTURED_GRID\nPOINTS 4 float\n0 0 0 1 0 0 1 1 0 0 1 0\n"
      "CELLS 1 5\n4 0 1 2 3\nCELL_TYPES 1\n5\n",
      AVM_ERR_FORMAT, 0, "CELLS cell 1 has 4 points but its cell type 5 takes 3");
  check_bad(
      ctx,
      "# vtk DataFile Version 4.2\ngrid\nASCII\nDATASET UNSTRUCTURED_GRID\nPOINTS 4 float\n0 0 0 1 0 0 1 1 0 0 1 0\n"
      "CELLS 1 5\n4 0 1 2 3\nCELL_TYPES 2\n9 9\n",
      AVM_ERR_FORMAT, 0, "CELL_TYPES gives 2 types for 1 cells");
  check_bad(
      ctx,
      "# vtk DataFile Version 4.2\ngrid\nASCII\nDATASET UNSTRUCTURED_GRID\nPOINTS 4 float\n0 0 0 1 0 0 1 1 0 0 1 0\n"
      "CELLS 1 5\n4 0 1 2 3\n",
      AVM_ERR_FORMAT, 0, "CELLS without CELL_TYPES");
}

static void test_refusals(AvmContext* ctx) {
  check_bad(ctx, "", AVM_ERR_FORMAT, 0, "the file is empty");
  check_bad(ctx, "ply\nformat ascii 1.0\n", AVM_ERR_FORMAT, 0, "not a legacy VTK file");
  check_bad(ctx, "# vtk DataFile Version 7.0\nx\nASCII\n", AVM_ERR_FORMAT, 1, "7.0' is not 1.0 .. 5.x");
  check_bad(ctx, "# vtk DataFile Version 4.2\n", AVM_ERR_FORMAT, 0, "the file ends before its title line");
  check_bad(ctx, "# vtk DataFile Version 4.2\nt\nUTF8\nDATASET POLYDATA\n", AVM_ERR_FORMAT, 3,
            "the file type must be ASCII or BINARY, found 'UTF8'");
  check_bad(ctx, "# vtk DataFile Version 4.2\nt\nASCII\nFIELD f 0\n", AVM_ERR_FORMAT, 4, "only field data");
  check_bad(ctx, "# vtk DataFile Version 4.2\nt\nASCII\nDATASET STRUCTURED_POINTS\n", AVM_ERR_FORMAT, 4,
            "holds a STRUCTURED_POINTS dataset");
  check_bad(ctx, "# vtk DataFile Version 4.2\nt\nASCII\nDATASET BLOB\n", AVM_ERR_FORMAT, 4,
            "'BLOB' is not a legacy VTK dataset type");
  check_bad(ctx, HEAD4 "POINTS x float\n", AVM_ERR_FORMAT, 5, "must be a whole number, found 'x'");
  check_bad(ctx, HEAD4 "POINTS 2 float\n0 0 0 1 0\n", AVM_ERR_FORMAT, 7,
            "the file ends after 5 of the 6 values of POINTS: truncated");
  check_bad(ctx, HEAD4 "POINTS 2 float\n0 0 0 1 zero 0\n", AVM_ERR_FORMAT, 6, "('zero') is not a");
  check_bad(ctx, HEAD4 "POINTS 1 float\n0 0 0\nPOINTS 1 float\n0 0 0\n", AVM_ERR_FORMAT, 7, "POINTS appears twice");
  check_bad(ctx, HEAD4 "POINTS 1 bit\n0 0 0\n", AVM_ERR_FORMAT, 5, "POINTS of type bit");
  check_bad(ctx, HEAD4 "POINTS 1 quaternion\n0 0 0\n", AVM_ERR_FORMAT, 5, "is not a");
  check_bad(ctx, HEAD4 "POINTS 3 float\n0 0 0 1 0 0 0 1 0\nPOLYGONS 1 4\n3 0 1 7\n", AVM_ERR_FORMAT, 0,
            "POLYGONS cell 1 uses point 7 but the file has 3 points");
  check_bad(ctx, HEAD4 "POINTS 3 float\n0 0 0 1 0 0 0 1 0\nPOLYGONS 1 4\n3 0 -1 2\n", AVM_ERR_FORMAT, 0,
            "holds the negative point id -1");
  check_bad(ctx, HEAD4 "POINTS 3 float\n0 0 0 1 0 0 0 1 0\nPOLYGONS 2 4\n3 0 1 2\n", AVM_ERR_FORMAT, 0,
            "POLYGONS: cell 1 of 2 says 3 points but its size leaves room for at most 2");
  check_bad(ctx, HEAD4 "POINTS 3 float\n0 0 0 1 0 0 0 1 0\nPOLYGONS 1 5\n3 0 1 2 0\n", AVM_ERR_FORMAT, 0,
            "its 1 cells take 4 values but its size says 5");
  check_bad(ctx, HEAD4 "POINTS 3 float\n0 0 0 1 0 0 0 1 0\nPOLYGONS 2 1\n", AVM_ERR_FORMAT, 0,
            "a size of 1 cannot hold 2 cells");
  check_bad(ctx, HEAD4 "POINTS 3 float\n0 0 0 1 0 0 0 1 0\nPOLYGONS 1 4\n3 0 1 2\nPOLYGONS 1 4\n3 0 1 2\n",
            AVM_ERR_FORMAT, 0, "POLYGONS appears twice");
  check_bad(ctx, HEAD4 "POINTS 3 float\n0 0 0 1 0 0 0 1 0\nPYRAMIDS 1\n", AVM_ERR_FORMAT, 7,
            "'PYRAMIDS' is not a section of a legacy");
  check_bad(
      ctx,
      HEAD5
      "POINTS 3 float\n0 0 0 1 0 0 0 1 0\nPOLYGONS 2 3\nOFFSETS vtktypeint64\n1 3\nCONNECTIVITY vtktypeint64\n0 1 2\n",
      AVM_ERR_FORMAT, 0, "the first offset is 1, not 0");
  check_bad(ctx,
            HEAD5
            "POINTS 3 float\n0 0 0 1 0 0 0 1 0\nPOLYGONS 3 3\nOFFSETS vtktypeint64\n0 3 2\nCONNECTIVITY "
            "vtktypeint64\n0 1 2\n",
            AVM_ERR_FORMAT, 0, "is below the one before it");
  check_bad(
      ctx,
      HEAD5
      "POINTS 3 float\n0 0 0 1 0 0 0 1 0\nPOLYGONS 2 3\nOFFSETS vtktypeint64\n0 2\nCONNECTIVITY vtktypeint64\n0 1 2\n",
      AVM_ERR_FORMAT, 0, "the last offset is 2 but there are 3 connectivity ids");
  check_bad(ctx,
            HEAD5
            "POINTS 3 float\n0 0 0 1 0 0 0 1 0\nPOLYGONS 2 3\nOFFSETS float\n0 3\nCONNECTIVITY vtktypeint64\n0 1 2\n",
            AVM_ERR_FORMAT, 0, "must be of an integer type, not float");
  check_bad(ctx, HEAD5 "POINTS 3 float\n0 0 0 1 0 0 0 1 0\nPOLYGONS 2 3\nCONNECTIVITY vtktypeint64\n0 1 2\n",
            AVM_ERR_FORMAT, 0, "must be followed by OFFSETS");
  check_bad(ctx, HEAD4 "POINTS 2 float\n0 0 0 1 0 0\nPOINT_DATA 3\nSCALARS s float\nLOOKUP_TABLE default\n1 2 3\n",
            AVM_ERR_FORMAT, 0, "POINT_DATA 3 but the file has 2 points");
  check_bad(ctx, HEAD4 "POINTS 2 float\n0 0 0 1 0 0\nPOINT_DATA 2\nSCALARS s float 7\nLOOKUP_TABLE default\n1 2\n",
            AVM_ERR_FORMAT, 0, "'7' is neither a component count (1..4) nor LOOKUP_TABLE");
  check_bad(ctx, HEAD4 "POINTS 2 float\n0 0 0 1 0 0\nPOINT_DATA 2\nSCALARS s float\n1 2\n", AVM_ERR_FORMAT, 9,
            "SCALARS s must name a LOOKUP_TABLE, found '2'");
  check_bad(ctx, HEAD4 "POINTS 2 float\n0 0 0 1 0 0\nPOINT_DATA 2\nFIELD f 1\na 1 5 float\n1 2 3 4 5\n", AVM_ERR_FORMAT,
            0, "has 5 tuples in a block of 2");
  /* a word longer than VTK's 255 characters */
  char longword[400];
  snprintf(longword, sizeof longword, HEAD4 "POINTS %0300d float\n", 1);
  check_bad(ctx, longword, AVM_ERR_FORMAT, 5, "a word of 300 characters (at most 255)");
}

static void test_limits(AvmContext* ctx) {
  AvmLimits saved = avm_context_limits(ctx), lim = saved;
  lim.max_mesh_points = 4;
  lim.max_mesh_cells = 2;
  avm_context_set_limits(ctx, &lim);
  /* counts over the limits are refused from the header, before values a file this short could hold */
  check_bad(ctx, HEAD4 "POINTS 5 float\n", AVM_ERR_LIMIT, 5,
            "POINTS 5 exceeds the limit of 4 (raise AvmLimits.max_mesh_points)");
  check_bad(ctx, HEAD4 "POINTS 3 float\n0 0 0 1 0 0 0 1 0\nPOLYGONS 3 12\n", AVM_ERR_LIMIT, 0,
            "raise AvmLimits.max_mesh_cells");
  avm_context_set_limits(ctx, &saved);
  /* and a huge count with the default limits: refused without allocating it */
  check_bad(ctx, HEAD4 "POINTS 1000000000000 float\n", AVM_ERR_LIMIT, 5, "exceeds the limit");
  check_bad(ctx, HEAD4 "POINTS 1000 float\n0 0 0\n", AVM_ERR_FORMAT, 5,
            "POINTS declares 3000 values, which need at least 5999 bytes, but the file holds 7 after its header");
}

static void test_read_file(AvmContext* ctx) {
  char dir[] = "/tmp/avm_test_vtk_legacy_XXXXXX", path[256];
  AVM_CHECK(mkdtemp(dir) != NULL);
  snprintf(path, sizeof path, "%s/quad.vtk", dir);
  FILE* f = fopen(path, "wb");
  AVM_CHECK(f != NULL);
  if (!f) return;
  fputs(HEAD5
        "POINTS 4 float\n0 0 0 1 0 0 1 1 0 0 1 0\nPOLYGONS 2 4\nOFFSETS vtktypeint64\n0 4\n"
        "CONNECTIVITY vtktypeint64\n0 1 2 3\n",
        f);
  fclose(f);
  AvmLegacyData d;
  memset(&d, 0, sizeof d);
  AVM_CHECK_STATUS(avm_vtk_legacy_read(ctx, path, AVM_LEGACY_POLYDATA, &d), AVM_OK);
  AVM_CHECK(d.n_points == 4 && d.polys.n_cells == 1);
  avm_vtk_legacy_free(&d);
  /* cut after its offsets: the file's own name in the message */
  f = fopen(path, "r+b");
  if (f) {
    AVM_CHECK(ftruncate(fileno(f), (off_t)(strlen(HEAD5) + 80)) == 0);
    fclose(f);
  }
  memset(&d, 0, sizeof d);
  AVM_CHECK_STATUS(avm_vtk_legacy_read(ctx, path, AVM_LEGACY_POLYDATA, &d), AVM_ERR_FORMAT);
  AVM_CHECK_CONTAINS(avm_context_message(ctx), path);
  avm_vtk_legacy_free(&d);
  unlink(path);
  memset(&d, 0, sizeof d);
  AVM_CHECK(avm_vtk_legacy_read(ctx, path, AVM_LEGACY_POLYDATA, &d) != AVM_OK);
  AVM_CHECK_CONTAINS(avm_context_message(ctx), path);
  avm_vtk_legacy_free(&d);
  rmdir(dir);
}

int main(void) {
  AvmContext* ctx = avm_context_create();
  test_ascii_polydata(ctx);
  test_binary(ctx);
  test_grid(ctx);
  test_refusals(ctx);
  test_limits(ctx);
  test_read_file(ctx);
  avm_context_destroy(ctx);
  return AVM_TEST_EXIT_CODE();
}
