/* The library's own PLY reader (io/avm_ply.c, avm_ply.h). Files read as written: ASCII, binary little
 * and big endian, with the vertex's x y z among other properties (of other types, in another order),
 * faces as vertex_indices or vertex_index lists of any integer types, other elements read and dropped,
 * comments and obj_info. Every damaged file refused with the file named and the fault said (the header
 * line, or the element and item): not a PLY, no end_header, an unknown keyword, a format twice, a
 * property before any element or twice, face indices of a real type, binary bytes in the header, an
 * element without properties, a vertex without z, a face without its index list, values that are not
 * numbers, a face of fewer than 3 vertices, a negative or out-of-range vertex id, a file cut short; and
 * counts over the context's AvmLimits refused as AVM_ERR_LIMIT before anything is allocated. */
#define _POSIX_C_SOURCE 200809L /* mkdtemp */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "avm_ply.h"
#include "avm_test.h"

static AvmStatus parse(AvmContext* ctx, const char* text, size_t n, AvmPlyMesh* m) {
  memset(m, 0, sizeof *m);
  return avm_ply_parse(ctx, "mesh.ply", text, n, m);
}

static void check_bad(AvmContext* ctx, const char* text, AvmStatus status, const char* fault) {
  AvmPlyMesh m;
  AVM_CHECK_STATUS(parse(ctx, text, strlen(text), &m), status);
  AVM_CHECK_CONTAINS(avm_context_message(ctx), "mesh.ply: ");
  AVM_CHECK_CONTAINS(avm_context_message(ctx), fault);
  avm_ply_free(&m);
}

/* The test mesh: a unit square as two faces, a quad and a triangle over 5 vertices. */
static void check_square(const AvmPlyMesh* m) {
  AVM_CHECK(m->n_vertices == 5 && m->xyz && m->xyz[3] == 1 && m->xyz[7] == 1 && m->xyz[14] == -0.5);
  AVM_CHECK(m->n_faces == 2 && m->offsets && m->offsets[0] == 0 && m->offsets[1] == 4 && m->offsets[2] == 7);
  AVM_CHECK(m->conn && m->conn[0] == 0 && m->conn[3] == 3 && m->conn[6] == 4);
}

#define HEAD "ply\nformat ascii 1.0\ncomment written by hand\nobj_info none\n"

static void test_ascii(AvmContext* ctx) {
  const char* text = HEAD
      "element vertex 5\nproperty float y\nproperty uchar red\nproperty float x\nproperty double z\n"
      "element face 2\nproperty list uchar int vertex_indices\nproperty int flags\n"
      "element edge 1\nproperty int vertex1\nproperty int vertex2\nend_header\n"
      "0 9 0 0\n0 9 1 0\n1 9 1 0\n1 9 0 0\n0.5 9 0.5 -0.5\n"
      "4 0 1 2 3 7\n3 0 1 4 8\n0 1\n";
  AvmPlyMesh m;
  AvmStatus st = parse(ctx, text, strlen(text), &m);
  AVM_CHECK_MSG(st == AVM_OK, "%s", avm_context_message(ctx));
  check_square(&m);
  avm_ply_free(&m);
  /* vertex_index (VTK's own writer's name), CRLF line ends, no trailing newline */
  const char* crlf =
      "ply\r\nformat ascii 1.0\r\nelement vertex 5\r\nproperty float x\r\nproperty float y\r\nproperty float z\r\n"
      "element face 2\r\nproperty list uint8 int32 vertex_index\r\nend_header\r\n"
      "0 0 0\r\n1 0 0\r\n1 1 0\r\n0 1 0\r\n0.5 0.5 -0.5\r\n4 0 1 2 3\r\n3 0 1 4";
  st = parse(ctx, crlf, strlen(crlf), &m);
  AVM_CHECK_MSG(st == AVM_OK, "%s", avm_context_message(ctx));
  AVM_CHECK(m.n_vertices == 5 && m.n_faces == 2 && m.conn[6] == 4 && m.xyz[14] == -0.5);
  avm_ply_free(&m);
}

/* The square in binary: x y z floats, faces as uchar count + int32 (or ushort) ids. */
static size_t binary_square(unsigned char* buf, int big, int short_ids) {
  char head[512];
  int len = snprintf(head, sizeof head,
                     "ply\nformat %s 1.0\nelement vertex 5\nproperty float x\nproperty float y\nproperty float z\n"
                     "element face 2\nproperty list uchar %s vertex_indices\nend_header\n",
                     big ? "binary_big_endian" : "binary_little_endian", short_ids ? "ushort" : "int");
  memcpy(buf, head, (size_t)len);
  size_t n = (size_t)len;
  const float xyz[15] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0, 0.5f, 0.5f, -0.5f};
  for (int i = 0; i < 15; ++i) {
    unsigned char b[4];
    memcpy(b, &xyz[i], 4); /* the machine is little-endian (x86-64, aarch64) */
    for (int k = 0; k < 4; ++k) buf[n++] = b[big ? 3 - k : k];
  }
  const int faces[2][5] = {{4, 0, 1, 2, 3}, {3, 0, 1, 4, -1}};
  for (int f = 0; f < 2; ++f) {
    buf[n++] = (unsigned char)faces[f][0];
    for (int i = 1; i <= faces[f][0]; ++i) {
      const uint32_t v = (uint32_t)faces[f][i];
      const int size = short_ids ? 2 : 4;
      for (int k = 0; k < size; ++k) buf[n++] = (unsigned char)(v >> (8 * (big ? size - 1 - k : k)));
    }
  }
  return n;
}

static void test_binary(AvmContext* ctx) {
  unsigned char buf[1024];
  AvmPlyMesh m;
  for (int big = 0; big < 2; ++big)
    for (int short_ids = 0; short_ids < 2; ++short_ids) {
      size_t n = binary_square(buf, big, short_ids);
      AvmStatus st = parse(ctx, (const char*)buf, n, &m);
      AVM_CHECK_MSG(st == AVM_OK, "%s endian, %s ids: %s", big ? "big" : "little", short_ids ? "ushort" : "int",
                    avm_context_message(ctx));
      check_square(&m);
      avm_ply_free(&m);
      /* cut inside the last face */
      AVM_CHECK_STATUS(parse(ctx, (const char*)buf, n - 3, &m), AVM_ERR_FORMAT);
      AVM_CHECK_CONTAINS(avm_context_message(ctx), "mesh.ply: binary PLY face 2 of 2");
      AVM_CHECK_CONTAINS(avm_context_message(ctx), "truncated");
      avm_ply_free(&m);
    }
  /* cut inside the vertices: refused from the declared count before reading them */
  size_t n = binary_square(buf, 0, 0);
  const char* end = strstr((const char*)buf, "end_header\n");
  const size_t body = (size_t)(end - (const char*)buf) + 11;
  AVM_CHECK_STATUS(parse(ctx, (const char*)buf, body + 30, &m), AVM_ERR_FORMAT);
  AVM_CHECK_CONTAINS(avm_context_message(ctx),
                     "PLY element vertex declares 5 items, which need at least 60 bytes, but 30 are left");
  avm_ply_free(&m);
  /* a vertex id past the vertices */
  buf[n - 4] = 9;
  AVM_CHECK_STATUS(parse(ctx, (const char*)buf, n, &m), AVM_ERR_FORMAT);
  AVM_CHECK_CONTAINS(avm_context_message(ctx), "PLY face 2 uses vertex 9 but the file has 5 vertices");
  avm_ply_free(&m);
}

static void test_refusals(AvmContext* ctx) {
  check_bad(ctx, "", AVM_ERR_FORMAT, "not a PLY file");
  check_bad(ctx, "# vtk DataFile Version 4.2\n", AVM_ERR_FORMAT, "not a PLY file");
  check_bad(ctx, "ply\nformat ascii 1.0\nelement vertex 1\n", AVM_ERR_FORMAT, "no end_header line");
  check_bad(ctx, HEAD "vertex 3\nend_header\n", AVM_ERR_FORMAT, "PLY header line 5: 'vertex' is not a PLY keyword");
  check_bad(ctx, "ply\nformat ascii 1.0\nformat ascii 1.0\nend_header\n", AVM_ERR_FORMAT,
            "PLY header line 3: not 'format");
  check_bad(ctx, "ply\nformat ascii 1.0\nproperty float x\nend_header\n", AVM_ERR_FORMAT,
            "a property before any element");
  check_bad(ctx, "ply\nend_header\n", AVM_ERR_FORMAT, "end_header before a format line");
  check_bad(ctx, HEAD "element vertex x\nend_header\n", AVM_ERR_FORMAT, "not 'element <name> <count>'");
  check_bad(ctx, HEAD "element vertex 1\nelement vertex 1\nend_header\n", AVM_ERR_FORMAT, "a second element 'vertex'");
  check_bad(ctx, HEAD "element vertex 1\nproperty float x\nproperty float x\nend_header\n", AVM_ERR_FORMAT,
            "a second property 'x'");
  check_bad(ctx, HEAD "element vertex 1\nproperty quad x\nend_header\n", AVM_ERR_FORMAT,
            "not 'property <type> <name>'");
  check_bad(ctx, HEAD "element face 1\nproperty list uchar float vertex_indices\nend_header\n", AVM_ERR_FORMAT,
            "face vertex indices of a real type (float)");
  check_bad(ctx, HEAD "element face 1\nproperty list float int vertex_indices\nend_header\n", AVM_ERR_FORMAT,
            "not 'property list <integer count type>");
  check_bad(ctx, "ply\nformat ascii 1.0\ncomment \x01 here\nend_header\n", AVM_ERR_FORMAT, "a binary byte (0x01)");
  check_bad(ctx, HEAD "element vertex 1\nend_header\n0 0 0\n", AVM_ERR_FORMAT,
            "PLY element vertex has 1 items but no properties");
  check_bad(ctx, HEAD "element vertex 1\nproperty float x\nproperty float y\nend_header\n0 0\n", AVM_ERR_FORMAT,
            "the PLY vertex element has no property z");
  check_bad(ctx,
            HEAD
            "element vertex 1\nproperty float x\nproperty float y\nproperty float z\nelement face 1\n"
            "property int n\nend_header\n0 0 0\n3\n",
            AVM_ERR_FORMAT, "the PLY face element has no 'property list ... vertex_indices'");
  check_bad(ctx, HEAD "element face 1\nproperty list uchar int vertex_indices\nend_header\n3 0 1 2\n", AVM_ERR_FORMAT,
            "PLY face 1 uses vertex 0 but the file has 0 vertices");
  check_bad(ctx, HEAD "element edge 1\nproperty int vertex1\nend_header\n3\n", AVM_ERR_FORMAT,
            "the PLY header declares no vertex element");
  const char* verts = HEAD
      "element vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
      "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n";
  char text[1024];
  snprintf(text, sizeof text, "%s%s", verts, "3 0 1 3\n");
  check_bad(ctx, text, AVM_ERR_FORMAT, "PLY face 1 uses vertex 3 but the file has 3 vertices");
  snprintf(text, sizeof text, "%s%s", verts, "3 0 -1 2\n");
  check_bad(ctx, text, AVM_ERR_FORMAT, "the negative vertex id -1");
  snprintf(text, sizeof text, "%s%s", verts, "2 0 1\n");
  check_bad(ctx, text, AVM_ERR_FORMAT, "a face of 2 vertices (at least 3)");
  snprintf(text, sizeof text, "%s%s", verts, "3 0 one 2\n");
  check_bad(ctx, text, AVM_ERR_FORMAT, "'one' is not an int");
  snprintf(text, sizeof text, "%s%s", verts, "3 0 1\n");
  check_bad(ctx, text, AVM_ERR_FORMAT, "truncated");
  /* the line of an ASCII fault is named */
  snprintf(text, sizeof text, "%s",
           HEAD
           "element vertex 2\nproperty float x\nproperty float y\nproperty float z\nend_header\n"
           "0 0 0\n1 zero 0\n");
  check_bad(ctx, text, AVM_ERR_FORMAT, "ASCII PLY line 11 (vertex 2 of 2): 'zero' is not a float");
}

static void test_limits(AvmContext* ctx) {
  AvmLimits saved = avm_context_limits(ctx), lim = saved;
  lim.max_mesh_points = 4;
  lim.max_mesh_cells = 1;
  avm_context_set_limits(ctx, &lim);
  check_bad(ctx, HEAD "element vertex 5\nproperty float x\nproperty float y\nproperty float z\nend_header\n",
            AVM_ERR_LIMIT,
            "PLY element vertex has 5 items, more than the limit of 4 (raise AvmLimits.max_mesh_points)");
  check_bad(ctx,
            HEAD
            "element vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
            "element face 2\nproperty list uchar int vertex_indices\nend_header\n",
            AVM_ERR_LIMIT, "PLY element face has 2 items, more than the limit of 1 (raise AvmLimits.max_mesh_cells)");
  check_bad(
      ctx,
      HEAD
      "element vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
      "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n9 0 1 2 0 1 2 0 1 2\n",
      AVM_ERR_LIMIT, "a list of 9 items, more than the limit of 4");
  avm_context_set_limits(ctx, &saved);
  check_bad(ctx, HEAD "element vertex 100000000000\nproperty float x\nproperty float y\nproperty float z\nend_header\n",
            AVM_ERR_LIMIT, "more than the limit");
  check_bad(ctx, HEAD "element vertex 1000\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n",
            AVM_ERR_FORMAT, "PLY element vertex declares 1000 items, which need at least 5999 bytes, but 6 are left");
}

static void test_read_file(AvmContext* ctx) {
  char dir[] = "/tmp/avm_test_ply_XXXXXX", path[256];
  AVM_CHECK(mkdtemp(dir) != NULL);
  snprintf(path, sizeof path, "%s/square.ply", dir);
  unsigned char buf[1024];
  size_t n = binary_square(buf, 1, 0);
  FILE* f = fopen(path, "wb");
  AVM_CHECK(f != NULL);
  if (!f) return;
  AVM_CHECK(fwrite(buf, 1, n, f) == n);
  fclose(f);
  AvmPlyMesh m;
  memset(&m, 0, sizeof m);
  AVM_CHECK_STATUS(avm_ply_read(ctx, path, &m), AVM_OK);
  check_square(&m);
  avm_ply_free(&m);
  /* cut short: the file's own name in the message */
  AVM_CHECK(truncate(path, (off_t)(n - 5)) == 0);
  memset(&m, 0, sizeof m);
  AVM_CHECK_STATUS(avm_ply_read(ctx, path, &m), AVM_ERR_FORMAT);
  AVM_CHECK_CONTAINS(avm_context_message(ctx), path);
  avm_ply_free(&m);
  unlink(path);
  memset(&m, 0, sizeof m);
  AVM_CHECK(avm_ply_read(ctx, path, &m) != AVM_OK);
  AVM_CHECK_CONTAINS(avm_context_message(ctx), path);
  avm_ply_free(&m);
  rmdir(dir);
}

int main(void) {
  AvmContext* ctx = avm_context_create();
  test_ascii(ctx);
  test_binary(ctx);
  test_refusals(ctx);
  test_limits(ctx);
  test_read_file(ctx);
  avm_context_destroy(ctx);
  return AVM_TEST_EXIT_CODE();
}
