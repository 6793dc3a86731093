/* The pre-check of VTK XML files before VTK's readers see them (io/avm_io_xml_check.cxx), through the
 * readers that run it (avm_surface_read on .vtp, avm_quadmesh_read on .vtp). Files VTK writes (ASCII,
 * inline base64, appended raw, zlib-compressed) pass and read; every header number that would make VTK
 * allocate more than the file holds or the limits allow is refused before VTK runs, naming the file and
 * the array: the header type, the compressor, a Piece count that is not a number or is over the
 * limits (one piece or all pieces together), an array's type, component count or tuple count, the Points'
 * components, the last connectivity offset (ASCII, raw and zlib), an appended array without an offset,
 * without AppendedData or past its end, a size header or compression header promising more than the
 * file holds. */
#define _POSIX_C_SOURCE 200809L /* mkdtemp */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <zlib.h>

#include "avm/avm_geometry.h"
#include "avm/avm_io.h"
#include "avm_test.h"

static char g_dir[64];
static char g_names[64][40]; /* the files made, removed at the end */
static int g_files = 0;

static void made(const char* name) {
  if (g_files < 64) snprintf(g_names[g_files++], sizeof g_names[0], "%s", name);
}

/* Writes n bytes to a new file of the test folder named name; returns its path (static buffer). */
static const char* put(const char* name, const void* data, size_t n) {
  static char path[256];
  snprintf(path, sizeof path, "%s/%s", g_dir, name);
  FILE* f = fopen(path, "wb");
  AVM_CHECK(f != NULL);
  if (f) {
    AVM_CHECK(fwrite(data, 1, n, f) == n);
    fclose(f);
    made(name);
  }
  return path;
}

/* The surface at path must be refused with status, the message naming the file and saying fault. */
static void check_bad(AvmContext* ctx, const char* path, AvmStatus status, const char* fault) {
  AvmSurface* s = (AvmSurface*)1;
  AVM_CHECK_STATUS(avm_surface_read(ctx, path, &s), status);
  AVM_CHECK(s == NULL);
  AVM_CHECK_CONTAINS(avm_context_message(ctx), path);
  AVM_CHECK_CONTAINS(avm_context_message(ctx), fault);
  if (status == AVM_OK) avm_surface_destroy(s);
}

static void check_good(AvmContext* ctx, const char* path, size_t points, size_t triangles) {
  AvmSurface* s = NULL;
  AvmStatus st = avm_surface_read(ctx, path, &s);
  AVM_CHECK_MSG(st == AVM_OK, "%s", avm_context_message(ctx));
  if (s) AVM_CHECK(avm_surface_point_count(s) == points && avm_surface_triangle_count(s) == triangles);
  avm_surface_destroy(s);
}

/* text with the first occurrence of from replaced by to (static buffer). */
static const char* edit(const char* text, const char* from, const char* to) {
  static char out[8192];
  const char* at = strstr(text, from);
  AVM_CHECK_MSG(at != NULL, "'%s' not in the test file", from);
  if (!at) return text;
  snprintf(out, sizeof out, "%.*s%s%s", (int)(at - text), text, to, at + strlen(from));
  return out;
}

static const char* kAscii =
    "<?xml version=\"1.0\"?>\n"
    "<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt32\">\n"
    "<PolyData>\n<Piece NumberOfPoints=\"4\" NumberOfPolys=\"2\">\n"
    "<Points><DataArray type=\"Float32\" NumberOfComponents=\"3\" format=\"ascii\">0 0 0 1 0 0 1 1 0 0 1 "
    "0</DataArray></Points>\n"
    "<Polys><DataArray type=\"Int32\" Name=\"connectivity\" format=\"ascii\">0 1 2 0 2 3</DataArray>\n"
    "<DataArray type=\"Int32\" Name=\"offsets\" format=\"ascii\">3 6</DataArray></Polys>\n"
    "</Piece>\n</PolyData>\n</VTKFile>\n";

/* kAscii with from replaced by to, written as name, must be refused with status, naming it and saying fault. */
static void check_edit(AvmContext* ctx, const char* name, const char* from, const char* to, AvmStatus status,
                       const char* fault) {
  const char* t = edit(kAscii, from, to);
  check_bad(ctx, put(name, t, strlen(t)), status, fault);
}

static void test_ascii(AvmContext* ctx) {
  const size_t n = strlen(kAscii);
  check_good(ctx, put("good.vtp", kAscii, n), 4, 2);
  check_edit(ctx, "header_type.vtp", "header_type=\"UInt32\"", "header_type=\"UInt16\"", AVM_ERR_FORMAT,
             "VTKFile header_type 'UInt16' is not UInt32 or UInt64");
  check_edit(ctx, "compressor.vtp", "header_type=\"UInt32\"", "compressor=\"vtkSnappyDataCompressor\"", AVM_ERR_FORMAT,
             "compressor 'vtkSnappyDataCompressor' is not");
  check_edit(ctx, "points_word.vtp", "NumberOfPoints=\"4\"", "NumberOfPoints=\"4x\"", AVM_ERR_FORMAT,
             "Piece NumberOfPoints=\"4x\" is not a count");
  check_edit(ctx, "points_limit.vtp", "NumberOfPoints=\"4\"", "NumberOfPoints=\"200000000000\"", AVM_ERR_LIMIT,
             "Piece NumberOfPoints=200000000000 exceeds the limit");
  check_edit(ctx, "polys_negative.vtp", "NumberOfPolys=\"2\"", "NumberOfPolys=\"-2\"", AVM_ERR_FORMAT,
             "Piece NumberOfPolys=\"-2\" is not a count");
  check_edit(ctx, "points_four.vtp", "NumberOfComponents=\"3\"", "NumberOfComponents=\"4\"", AVM_ERR_FORMAT,
             "the Points array has 4 components, not 3");
  check_edit(ctx, "components_zero.vtp", "NumberOfComponents=\"3\"", "NumberOfComponents=\"0\"", AVM_ERR_FORMAT,
             "NumberOfComponents=\"0\" (1..1024 expected)");
  check_edit(ctx, "type.vtp", "type=\"Float32\"", "type=\"Float128\"", AVM_ERR_FORMAT,
             "Points array  has type 'Float128', not a VTK XML type");
  check_edit(ctx, "tuples.vtp", "Name=\"connectivity\"", "Name=\"connectivity\" NumberOfTuples=\"lots\"",
             AVM_ERR_FORMAT, "Polys array connectivity has NumberOfTuples=\"lots\", not a count");
  check_edit(ctx, "tuples_limit.vtp", "Name=\"connectivity\"", "Name=\"connectivity\" NumberOfTuples=\"900000000000\"",
             AVM_ERR_LIMIT, "Polys array connectivity declares 900000000000 values");
  check_edit(ctx, "offsets_last.vtp", "format=\"ascii\">3 6<", "format=\"ascii\">3 1000000000000<", AVM_ERR_LIMIT,
             "Polys connectivity (the last offset) declares 1000000000000 values");
  check_edit(ctx, "appended_no_offset.vtp", "format=\"ascii\">0 1 2 0 2 3<", "format=\"appended\">0 1 2 0 2 3<",
             AVM_ERR_FORMAT, "appended Polys array connectivity has no valid offset");
  check_edit(ctx, "appended_nothing.vtp", "format=\"ascii\">0 1 2 0 2 3<",
             "format=\"appended\" offset=\"0\">0 1 2 0 2 3<", AVM_ERR_FORMAT,
             "is appended but the file has no AppendedData");

  /* several pieces: each within the limits, together over them */
  AvmLimits saved = avm_context_limits(ctx), lim = saved;
  lim.max_mesh_points = 6;
  avm_context_set_limits(ctx, &lim);
  check_good(ctx, put("good_small.vtp", kAscii, n), 4, 2);
  char two[8192];
  const char* piece = strstr(kAscii, "<Piece");
  const char* end = strstr(kAscii, "</PolyData>");
  snprintf(two, sizeof two, "%.*s%.*s%s", (int)(end - kAscii), kAscii, (int)(end - piece), piece, end);
  check_bad(ctx, put("pieces.vtp", two, strlen(two)), AVM_ERR_LIMIT,
            "the pieces hold 8 points and 4 cells, more than the limits of 6");
  avm_context_set_limits(ctx, &saved);
}

static size_t put_u32(unsigned char* b, uint32_t v) {
  for (int i = 0; i < 4; ++i) b[i] = (unsigned char)(v >> (8 * i));
  return 4;
}

/* A .vtp with its connectivity and offsets appended raw (UInt32 size headers), the Points ASCII.
 * conn_size / offsets_size: the size words written (the true ones are 24 and 8); last: the last offset. */
static size_t appended_raw(unsigned char* out, uint32_t conn_size, uint32_t offsets_size, uint32_t last, size_t cut) {
  const char* head =
      "<?xml version=\"1.0\"?>\n"
      "<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt32\">\n"
      "<PolyData>\n<Piece NumberOfPoints=\"4\" NumberOfPolys=\"2\">\n"
      "<Points><DataArray type=\"Float32\" NumberOfComponents=\"3\" format=\"ascii\">0 0 0 1 0 0 1 1 0 0 1 "
      "0</DataArray></Points>\n"
      "<Polys><DataArray type=\"Int32\" Name=\"connectivity\" format=\"appended\" offset=\"0\"/>\n"
      "<DataArray type=\"Int32\" Name=\"offsets\" format=\"appended\" offset=\"28\"/></Polys>\n"
      "</Piece>\n</PolyData>\n<AppendedData encoding=\"raw\">\n_";
  size_t n = strlen(head);
  memcpy(out, head, n);
  n += put_u32(out + n, conn_size);
  const uint32_t conn[6] = {0, 1, 2, 0, 2, 3};
  for (int i = 0; i < 6; ++i) n += put_u32(out + n, conn[i]);
  n += put_u32(out + n, offsets_size);
  n += put_u32(out + n, 3);
  n += put_u32(out + n, last);
  const char* tail = "\n</AppendedData>\n</VTKFile>\n";
  memcpy(out + n, tail, strlen(tail));
  n += strlen(tail);
  return n - cut;
}

static void test_appended(AvmContext* ctx) {
  unsigned char buf[4096];
  size_t n = appended_raw(buf, 24, 8, 6, 0);
  check_good(ctx, put("raw.vtp", buf, n), 4, 2);
  n = appended_raw(buf, 24, 8, 2000000000u, 0);
  check_bad(ctx, put("raw_last.vtp", buf, n), AVM_ERR_LIMIT,
            "Polys connectivity (the last offset) declares 2000000000 values");
  n = appended_raw(buf, 24, 4000000u, 6, 0);
  check_bad(ctx, put("raw_size.vtp", buf, n), AVM_ERR_FORMAT,
            "Polys array offsets: the size header says 4000000 bytes but the file holds");
  /* cut inside the offsets' size word: the offsets' appended offset is past the data */
  n = appended_raw(buf, 24, 8, 6, 0);
  const char* marker = "<AppendedData encoding=\"raw\">\n_";
  const char* data = strstr((const char*)buf, marker) + strlen(marker);
  const size_t cut_at = (size_t)(data - (const char*)buf) + 27;
  check_bad(ctx, put("raw_cut.vtp", buf, cut_at), AVM_ERR_FORMAT, "appended offset 28 is past the end of the file");
  check_bad(ctx, put("raw_cut2.vtp", buf, cut_at + 2), AVM_ERR_FORMAT, "the binary data ends inside its size header");
}

/* zlib-compressed appended offsets (UInt32 headers: blocks, block size, last block size, compressed sizes). */
static void test_compressed(AvmContext* ctx) {
  const char* head =
      "<?xml version=\"1.0\"?>\n"
      "<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt32\" "
      "compressor=\"vtkZLibDataCompressor\">\n"
      "<PolyData>\n<Piece NumberOfPoints=\"4\" NumberOfPolys=\"2\">\n"
      "<Points><DataArray type=\"Float32\" NumberOfComponents=\"3\" format=\"ascii\">0 0 0 1 0 0 1 1 0 0 1 "
      "0</DataArray></Points>\n"
      "<Polys><DataArray type=\"Int32\" Name=\"connectivity\" format=\"ascii\">0 1 2 0 2 3</DataArray>\n"
      "<DataArray type=\"Int32\" Name=\"offsets\" format=\"appended\" offset=\"0\"/></Polys>\n"
      "</Piece>\n</PolyData>\n<AppendedData encoding=\"raw\">\n_";
  const char* tail = "\n</AppendedData>\n</VTKFile>\n";
  for (int variant = 0; variant < 3; ++variant) {
    unsigned char raw[8], z[64], buf[4096];
    uint32_t last = variant == 1 ? 2000000000u : 6; /* Int32: 2e9 is still positive */
    put_u32(raw, 3);
    put_u32(raw + 4, last);
    uLongf zn = sizeof z;
    AVM_CHECK(compress(z, &zn, raw, sizeof raw) == Z_OK);
    size_t n = strlen(head);
    memcpy(buf, head, n);
    n += put_u32(buf + n, variant == 2 ? 100000u : 1); /* blocks */
    n += put_u32(buf + n, 8);                          /* uncompressed block size */
    n += put_u32(buf + n, 8);                          /* last block's size */
    n += put_u32(buf + n, (uint32_t)zn);
    memcpy(buf + n, z, zn);
    n += zn;
    memcpy(buf + n, tail, strlen(tail));
    n += strlen(tail);
    if (variant == 0) check_good(ctx, put("zlib.vtp", buf, n), 4, 2);
    if (variant == 1)
      check_bad(ctx, put("zlib_last.vtp", buf, n), AVM_ERR_LIMIT,
                "Polys connectivity (the last offset) declares 2000000000 values");
    if (variant == 2)
      check_bad(ctx, put("zlib_blocks.vtp", buf, n), AVM_ERR_FORMAT,
                "a compression header of 100000 blocks, more than the file holds");
  }
}

/* A surface VTK itself writes, read back; the quad-mesh reader runs the same check. */
static void test_written(AvmContext* ctx) {
  const double xyz[12] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0};
  const int32_t tri[6] = {0, 1, 2, 0, 2, 3};
  AvmSurface* s = avm_surface_create(ctx, 4, xyz, 2, tri);
  AVM_CHECK(s != NULL);
  char path[256];
  snprintf(path, sizeof path, "%s/written.vtp", g_dir);
  AVM_CHECK_STATUS(avm_surface_write(ctx, s, path), AVM_OK);
  made("written.vtp");
  avm_surface_destroy(s);
  check_good(ctx, path, 4, 2);
  /* its header's point count made huge: refused before VTK reads it */
  FILE* f = fopen(path, "rb");
  char text[65536];
  size_t n = f ? fread(text, 1, sizeof text - 1, f) : 0;
  if (f) fclose(f);
  text[n] = '\0';
  AVM_CHECK(n > 0 && n < sizeof text - 1);
  char* at = strstr(text, "NumberOfPoints=\"4\"");
  AVM_CHECK(at != NULL);
  if (!at) return;
  memcpy(at, "NumberOfPoints=\"9\"", 18); /* same length: the appended offsets stay right */
  AvmLimits saved = avm_context_limits(ctx), lim = saved;
  lim.max_mesh_points = 8;
  avm_context_set_limits(ctx, &lim);
  const char* big = put("written_points.vtp", text, n);
  check_bad(ctx, big, AVM_ERR_LIMIT, "Piece NumberOfPoints=9 exceeds the limit of 8 (raise AvmLimits.max_mesh_points)");
  AvmQuadMesh* q = (AvmQuadMesh*)1;
  AVM_CHECK_STATUS(avm_quadmesh_read(ctx, big, &q), AVM_ERR_LIMIT);
  AVM_CHECK(q == NULL);
  AVM_CHECK_CONTAINS(avm_context_message(ctx), "Piece NumberOfPoints=9 exceeds the limit of 8");
  avm_context_set_limits(ctx, &saved);
}

int main(void) {
  snprintf(g_dir, sizeof g_dir, "/tmp/avm_test_io_xml_check_XXXXXX");
  if (!mkdtemp(g_dir)) {
    perror("mkdtemp");
    return 1;
  }
  AvmContext* ctx = avm_context_create();
  test_ascii(ctx);
  test_appended(ctx);
  test_compressed(ctx);
  test_written(ctx);
  avm_context_destroy(ctx);
  char path[128];
  for (int i = 0; i < g_files; ++i) {
    snprintf(path, sizeof path, "%.63s/%.39s", g_dir, g_names[i]);
    unlink(path);
  }
  AVM_CHECK_MSG(rmdir(g_dir) == 0, "%s: files left behind", g_dir);
  return AVM_TEST_EXIT_CODE();
}
