/* Reading segmentations (surfaces/avm_segmentation.c, avm_seg_nrrd.c; avm_surfaces.h): a label map
 * through the volume readers and a 3D Slicer .seg.nrrd read by hand (one layer or several, raw or gzip,
 * LPS or RAS, little or big endian), each structure's voxels exactly the ones written, its geometry
 * kept, its source named; the segments matched by name (numbered cusps in their numbers' order) or by
 * the map. Every bad input refused with the file named and the fault said: not a NRRD, no end of
 * header, truncated raw or gzip data, a detached data file, an unsupported space, type, encoding or
 * dimension, a segment missing, empty, on a layer the file lacks or chosen twice, a label map without
 * a structure's label or with two structures on one label. And the private helpers: the largest
 * 26-connected component, voxel index <-> LPS on an oblique grid. */
#define _POSIX_C_SOURCE 200809L /* mkdtemp */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <zlib.h>

#include "avm/avm_io.h"
#include "avm/avm_surfaces.h"
#include "avm/avm_volume.h"
#include "avm_surfaces_internal.h"
#include "avm_test.h"
#include "avm_vec3.h"

enum { NX = 6, NY = 5, NZ = 4, NV = NX * NY * NZ };

static char g_dir[64];

/* The test labels: wall 1 on slice k = 0, leaflets 2, 3, 4 on rows j = 1, 2, 3 of slice k = 2 (i >= 1),
 * voxel index i + NX (j + NY k). */
static int label_of(int i, int j, int k) {
  if (k == 0) return 1;
  if (k == 2 && i >= 1 && j >= 1 && j <= 3) return 1 + j;
  return 0;
}

static size_t count_of(int label) {
  size_t n = 0;
  for (int k = 0; k < NZ; ++k)
    for (int j = 0; j < NY; ++j)
      for (int i = 0; i < NX; ++i) n += label_of(i, j, k) == label;
  return n;
}

/* Every mask is exactly its label's voxels. */
static void check_masks(const AvmSegmentation* seg, const int labels[4]) {
  for (int s = 0; s < AVM_SEG_STRUCTURE_COUNT; ++s) {
    size_t wrong = 0;
    for (int k = 0; k < NZ; ++k)
      for (int j = 0; j < NY; ++j)
        for (int i = 0; i < NX; ++i) wrong += seg->mask[s][i + NX * (j + NY * k)] != (label_of(i, j, k) == labels[s]);
    AVM_CHECK_MSG(wrong == 0, "%s: %zu voxels wrong", avm_seg_structure_name(s), wrong);
    AVM_CHECK(avm_segmentation_voxel_count(seg, s) == count_of(labels[s]));
  }
}

static char g_names[64][40]; /* the files made, removed at the end */
static int g_files = 0;

static void path_of(char* out, size_t cap, const char* name) {
  snprintf(out, cap, "%s/%s", g_dir, name);
  if (g_files < 64) snprintf(g_names[g_files++], sizeof g_names[0], "%s", name);
}

static void write_bytes(const char* path, const void* data, size_t n) {
  FILE* f = fopen(path, "wb");
  AVM_CHECK(f != NULL);
  if (!f) return;
  AVM_CHECK(fwrite(data, 1, n, f) == n);
  fclose(f);
}

/* gzip of n bytes into out (capacity cap); returns the length. */
static size_t gzip(const unsigned char* in, size_t n, unsigned char* out, size_t cap) {
  z_stream z;
  memset(&z, 0, sizeof z);
  AVM_CHECK(deflateInit2(&z, 6, Z_DEFLATED, 16 + MAX_WBITS, 8, Z_DEFAULT_STRATEGY) == Z_OK);
  z.next_in = (Bytef*)in;
  z.avail_in = (uInt)n;
  z.next_out = out;
  z.avail_out = (uInt)cap;
  AVM_CHECK(deflate(&z, Z_FINISH) == Z_STREAM_END);
  size_t len = cap - z.avail_out;
  deflateEnd(&z);
  return len;
}

typedef struct SegFile {
  const char* header_fields; /* "type: ...\n" etc. after the geometry, before the segments */
  const char* segments;      /* Segment{N}_* lines */
  int layers;                /* 0: a 3D file; >= 1: 4D with that many layers (the leaflets on layer 1 when 2) */
  int bytes;                 /* voxel size: 1 (uint8) or 2 (int16) */
  int big;                   /* big-endian 2-byte values */
  int gz;                    /* gzip encoding */
  long cut;                  /* bytes of data left out at the end (truncated files) */
  const char* space;         /* NULL: left-posterior-superior */
  const char* directions;    /* the spatial axes' space directions; NULL: (0.5,0,0) (0,0.6,0) (0,0,0.7) */
} SegFile;

/* A .seg.nrrd of the test labels: spacing 0.5, 0.6, 0.7 mm along i, j, k, origin (10, 20, 30); with two
 * layers the wall is label 1 on layer 0 and the leaflets labels 2-4 on layer 1. */
static void write_seg(const char* path, const SegFile* f) {
  char header[4096];
  const int layered = f->layers > 0;
  const int layers = layered ? f->layers : 1;
  int len = snprintf(
      header, sizeof header,
      "NRRD0004\n# Complete NRRD file format specification at: http://teem.sourceforge.net/nrrd/format.html\n"
      "type: %s\ndimension: %d\nspace: %s\n",
      f->bytes == 2 ? "short" : "unsigned char", layered ? 4 : 3, f->space ? f->space : "left-posterior-superior");
  const char* dirs = f->directions ? f->directions : "(0.5,0,0) (0,0.6,0) (0,0,0.7)";
  if (layered)
    len += snprintf(header + len, sizeof header - len,
                    "sizes: %d %d %d %d\nspace directions: none %s\nkinds: list domain domain domain\n", layers, NX, NY,
                    NZ, dirs);
  else
    len += snprintf(header + len, sizeof header - len,
                    "sizes: %d %d %d\nspace directions: %s\nkinds: domain domain domain\n", NX, NY, NZ, dirs);
  len += snprintf(header + len, sizeof header - len, "endian: %s\nencoding: %s\nspace origin: (10,20,30)\n%s%s\n",
                  f->big ? "big" : "little", f->gz ? "gzip" : "raw", f->header_fields ? f->header_fields : "",
                  f->segments ? f->segments : "");
  const size_t n = (size_t)NV * layers * f->bytes;
  unsigned char* data = (unsigned char*)calloc(n, 1);
  unsigned char* out = (unsigned char*)malloc((size_t)len + 2 * n + 256);
  if (!data || !out) {
    free(data), free(out);
    AVM_CHECK(0);
    return;
  }
  for (int k = 0; k < NZ; ++k)
    for (int j = 0; j < NY; ++j)
      for (int i = 0; i < NX; ++i) {
        const int v = i + NX * (j + NY * k), lab = label_of(i, j, k);
        int layer = layers == 2 && lab >= 2 ? 1 : 0;
        size_t at = ((size_t)v * layers + layer) * f->bytes;
        if (f->bytes == 1)
          data[at] = (unsigned char)lab;
        else
          data[at + (f->big ? 1 : 0)] = (unsigned char)lab;
      }
  memcpy(out, header, (size_t)len);
  size_t total = (size_t)len;
  if (f->gz)
    total += gzip(data, n, out + len, 2 * n + 256);
  else {
    memcpy(out + len, data, n);
    total += n;
  }
  total -= (size_t)f->cut;
  write_bytes(path, out, total);
  free(data);
  free(out);
}

static const char* kFourSegments =
    "Segment0_ID:=Segment_1\nSegment0_Name:=Aortic root\nSegment0_LabelValue:=1\nSegment0_Layer:=0\n"
    "Segment1_ID:=Segment_2\nSegment1_Name:=Cusp 3\nSegment1_LabelValue:=4\nSegment1_Layer:=0\n"
    "Segment2_ID:=Segment_3\nSegment2_Name:=Cusp 1\nSegment2_LabelValue:=2\nSegment2_Layer:=0\n"
    "Segment3_ID:=Segment_4\nSegment3_Name:=Cusp 2\nSegment3_LabelValue:=3\nSegment3_Layer:=0\n";

static const char* kLayeredSegments =
    "Segment0_ID:=Segment_1\nSegment0_Name:=wall\nSegment0_LabelValue:=1\nSegment0_Layer:=0\n"
    "Segment1_ID:=Segment_2\nSegment1_Name:=leaflet0\nSegment1_LabelValue:=2\nSegment1_Layer:=1\n"
    "Segment2_ID:=Segment_3\nSegment2_Name:=leaflet1\nSegment2_LabelValue:=3\nSegment2_Layer:=1\n"
    "Segment3_ID:=Segment_4\nSegment3_Name:=leaflet2\nSegment3_LabelValue:=4\nSegment3_Layer:=1\n";

/* Reads path expecting success; checks the geometry (sx, sy: -1 for a RAS file) and the masks. */
static void check_good(AvmContext* ctx, const char* path, const AvmSegMap* map, const int labels[4], double sxy) {
  AvmSegmentation* seg = NULL;
  AVM_CHECK_STATUS(avm_segmentation_read(ctx, path, map, &seg), AVM_OK);
  if (!seg) {
    fprintf(stderr, "%s: %s\n", path, avm_context_message(ctx));
    return;
  }
  int32_t dims[3];
  double spacing[3], origin[3], direction[9];
  avm_segmentation_geometry(seg, dims, spacing, origin, direction);
  AVM_CHECK(dims[0] == NX && dims[1] == NY && dims[2] == NZ);
  /* NIfTI stores the spacing as float32 */
  AVM_CHECK_NEAR(spacing[0], 0.5, 1e-6);
  AVM_CHECK_NEAR(spacing[1], 0.6, 1e-6);
  AVM_CHECK_NEAR(spacing[2], 0.7, 1e-6);
  AVM_CHECK_NEAR(origin[0], sxy * 10, 1e-9);
  AVM_CHECK_NEAR(origin[1], sxy * 20, 1e-9);
  AVM_CHECK_NEAR(origin[2], 30, 1e-9);
  AVM_CHECK(direction[0] == sxy && direction[4] == sxy && direction[8] == 1 && direction[1] == 0 && direction[3] == 0);
  check_masks(seg, labels);
  avm_segmentation_destroy(seg);
}

/* Reads path expecting a refusal naming the file and saying fault. */
static void check_bad(AvmContext* ctx, const char* path, const AvmSegMap* map, const char* fault) {
  AvmSegmentation* seg = (AvmSegmentation*)1;
  AvmStatus st = avm_segmentation_read(ctx, path, map, &seg);
  AVM_CHECK_MSG(st != AVM_OK, "%s read although %s", path, fault);
  AVM_CHECK(seg == NULL);
  AVM_CHECK_CONTAINS(avm_context_message(ctx), path);
  AVM_CHECK_CONTAINS(avm_context_message(ctx), fault);
  if (st == AVM_OK) avm_segmentation_destroy(seg);
}

/* The file t written as name must be refused, naming it and saying fault. */
static void refused(AvmContext* ctx, const SegFile* t, const char* name, const char* fault) {
  char path[256];
  path_of(path, sizeof path, name);
  write_seg(path, t);
  check_bad(ctx, path, NULL, fault);
}

static void test_seg_nrrd(AvmContext* ctx) {
  char path[256];
  const int by_number[4] = {1, 2, 3, 4}; /* the cusps ordered by the numbers in their names: Cusp 1 = label 2 */
  SegFile f = {0};
  f.segments = kFourSegments;
  f.bytes = 1;
  path_of(path, sizeof path, "raw.seg.nrrd");
  write_seg(path, &f);
  check_good(ctx, path, NULL, by_number, 1);
  AvmSegmentation* seg = NULL;
  if (avm_segmentation_read(ctx, path, NULL, &seg) == AVM_OK) {
    AVM_CHECK_CONTAINS(avm_segmentation_source(seg, AVM_SEG_WALL),
                       "segment 'Aortic root' (Segment0, layer 0, label 1)");
    AVM_CHECK_CONTAINS(avm_segmentation_source(seg, AVM_SEG_LEAFLET0), "'Cusp 1'");
    AVM_CHECK_CONTAINS(avm_segmentation_source(seg, AVM_SEG_LEAFLET2), "'Cusp 3'");
    avm_segmentation_destroy(seg);
  }

  /* the map chooses segments by name, ID or number, overriding the name matching */
  AvmSegMap map;
  avm_seg_map_default(&map);
  AVM_CHECK_STATUS(avm_seg_map_parse(ctx, "leaflet0=Cusp 3,leaflet1=Segment_3,leaflet2=3", &map), AVM_OK);
  const int mapped[4] = {1, 4, 2, 3};
  check_good(ctx, path, &map, mapped, 1);

  f.gz = 1;
  path_of(path, sizeof path, "gzip.seg.nrrd");
  write_seg(path, &f);
  check_good(ctx, path, NULL, by_number, 1);

  SegFile be = f;
  be.gz = 0, be.bytes = 2, be.big = 1;
  path_of(path, sizeof path, "big16.seg.nrrd");
  write_seg(path, &be);
  check_good(ctx, path, NULL, by_number, 1);

  SegFile ras = f;
  ras.space = "right-anterior-superior";
  path_of(path, sizeof path, "ras.seg.nrrd");
  write_seg(path, &ras);
  check_good(ctx, path, NULL, by_number, -1); /* RAS x, y flipped into LPS */

  SegFile layered = {0};
  layered.segments = kLayeredSegments, layered.layers = 2, layered.bytes = 1;
  path_of(path, sizeof path, "layers.seg.nrrd");
  write_seg(path, &layered);
  check_good(ctx, path, NULL, by_number, 1);
  layered.gz = 1;
  path_of(path, sizeof path, "layers_gz.seg.nrrd");
  write_seg(path, &layered);
  check_good(ctx, path, NULL, by_number, 1);

  /* ---- refusals ---- */
  path_of(path, sizeof path, "text.seg.nrrd");
  write_bytes(path, "hello\n\n", 7);
  check_bad(ctx, path, NULL, "not a NRRD file");

  path_of(path, sizeof path, "noend.seg.nrrd");
  write_bytes(path, "NRRD0004\ntype: uchar\ndimension: 3\n", 34);
  check_bad(ctx, path, NULL, "no blank line before its data");

  SegFile t = f;
  t.gz = 0, t.cut = 7;
  refused(ctx, &t, "truncated.seg.nrrd", "it is truncated");

  t.gz = 1, t.cut = 12;
  refused(ctx, &t, "truncated_gz.seg.nrrd", "gzip voxel data is");

  t = f;
  t.gz = 0, t.header_fields = "data file: voxels.raw\n";
  refused(ctx, &t, "detached.seg.nrrd", "detached .seg.nrrd");

  t.header_fields = "this line has no colon\n";
  refused(ctx, &t, "noline.seg.nrrd", "is not 'field: value'");

  t.header_fields = NULL, t.space = "scanner-xyz";
  refused(ctx, &t, "space.seg.nrrd", "unsupported space 'scanner-xyz'");

  t.space = NULL, t.header_fields = "type: float\n"; /* a later field wins */
  refused(ctx, &t, "float.seg.nrrd", "voxel type 'float' is not an integer type");

  t.header_fields = "encoding: ascii\n";
  refused(ctx, &t, "ascii.seg.nrrd", "encoding 'ascii' is not supported");

  t.header_fields = "dimension: 2\n";
  refused(ctx, &t, "dim2.seg.nrrd", "dimension 2");

  t.header_fields = NULL, t.directions = "(0.5,0,0) (1,0,0) (0,0,0.7)";
  refused(ctx, &t, "degenerate.seg.nrrd", "space directions are degenerate");

  t.directions = "(0.5,0,0) (0,0.6,0)";
  refused(ctx, &t, "twodirs.seg.nrrd", "space directions must give one vector per spatial axis");

  t.directions = NULL;
  t.segments =
      "Segment0_Name:=Aortic root\nSegment0_LabelValue:=1\nSegment1_Name:=Cusp 1\nSegment1_LabelValue:=2\n"
      "Segment2_Name:=Cusp 2\nSegment2_LabelValue:=3\n";
  refused(ctx, &t, "two_cusps.seg.nrrd", "2 segments named leaflet/cusp (3 expected)");

  t.segments =
      "Segment0_Name:=Cusp 1\nSegment0_LabelValue:=2\nSegment1_Name:=Cusp 2\nSegment1_LabelValue:=3\n"
      "Segment2_Name:=Cusp 3\nSegment2_LabelValue:=4\n";
  refused(ctx, &t, "nowall.seg.nrrd", "no segment named wall/root/aorta");

  t.segments =
      "Segment0_Name:=Aortic root\nSegment0_LabelValue:=1\nSegment1_Name:=Cusp 1\nSegment1_LabelValue:=2\n"
      "Segment2_Name:=Cusp 2\nSegment2_LabelValue:=3\nSegment3_Name:=Cusp 3\nSegment3_LabelValue:=9\n";
  refused(ctx, &t, "empty.seg.nrrd", "segment 'Cusp 3' (Segment3, for leaflet2) is empty");

  t.segments =
      "Segment0_Name:=Aortic root\nSegment0_LabelValue:=1\nSegment1_Name:=Cusp 1\nSegment1_LabelValue:=2\n"
      "Segment2_Name:=Cusp 2\nSegment2_LabelValue:=3\nSegment3_Name:=Cusp 3\nSegment3_LabelValue:=4\n"
      "Segment3_Layer:=1\n";
  refused(ctx, &t, "layer.seg.nrrd", "is on layer 1 but the file has 1");

  t.segments = "Segment0_Name:=Aortic root\nSegment0_LabelValue:=x1\n";
  refused(ctx, &t, "label.seg.nrrd", "Segment0_LabelValue 'x1' is not a whole number");

  t.segments = "Segment300_Name:=Aortic root\n";
  refused(ctx, &t, "segnum.seg.nrrd", "segment number 300");

  t.segments = kFourSegments;
  path_of(path, sizeof path, "raw2.seg.nrrd");
  write_seg(path, &t);
  AVM_CHECK_STATUS(avm_seg_map_parse(ctx, "leaflet0=Cusp 7", &map), AVM_OK);
  check_bad(ctx, path, &map, "no segment named 'Cusp 7' (asked for leaflet0)");
  avm_seg_map_default(&map);
  AVM_CHECK_STATUS(avm_seg_map_parse(ctx, "leaflet0=Cusp 1,leaflet1=Cusp 1", &map), AVM_OK);
  check_bad(ctx, path, &map, "is chosen for both leaflet0 and leaflet1");

  path_of(path, sizeof path, "missing.seg.nrrd");
  check_bad(ctx, path, NULL, "missing.seg.nrrd");
}

static void test_label_map(AvmContext* ctx) {
  const int32_t dims[3] = {NX, NY, NZ};
  const double spacing[3] = {0.5, 0.6, 0.7}, origin[3] = {10, 20, 30};
  AvmVolume* v = avm_volume_create(ctx, dims, spacing, origin, NULL);
  AVM_CHECK(v != NULL);
  if (!v) return;
  float* x = avm_volume_voxels(v);
  for (int k = 0; k < NZ; ++k)
    for (int j = 0; j < NY; ++j)
      for (int i = 0; i < NX; ++i) x[i + NX * (j + NY * k)] = (float)label_of(i, j, k);
  char path[256];
  path_of(path, sizeof path, "labels.nii.gz");
  AVM_CHECK_STATUS(avm_volume_write(ctx, v, path, AVM_VOXEL_UINT8), AVM_OK);
  const int labels[4] = {1, 2, 3, 4};
  check_good(ctx, path, NULL, labels, 1);
  AvmSegmentation* seg = NULL;
  if (avm_segmentation_read(ctx, path, NULL, &seg) == AVM_OK) {
    AVM_CHECK(strcmp(avm_segmentation_source(seg, AVM_SEG_LEAFLET1), "label 3") == 0);
    avm_segmentation_destroy(seg);
  }
  /* other labels by the map */
  AvmSegMap map;
  avm_seg_map_default(&map);
  AVM_CHECK_STATUS(avm_seg_map_parse(ctx, "leaflet0=4,leaflet2=2", &map), AVM_OK);
  const int swapped[4] = {1, 4, 3, 2};
  check_good(ctx, path, &map, swapped, 1);
  /* refusals */
  avm_seg_map_default(&map);
  AVM_CHECK_STATUS(avm_seg_map_parse(ctx, "leaflet2=9", &map), AVM_OK);
  check_bad(ctx, path, &map, "no voxel has label 9 (leaflet2)");
  avm_seg_map_default(&map);
  AVM_CHECK_STATUS(avm_seg_map_parse(ctx, "leaflet2=3", &map), AVM_OK);
  check_bad(ctx, path, &map, "leaflet1 and leaflet2 are both label 3");
  avm_seg_map_default(&map);
  AVM_CHECK_STATUS(avm_seg_map_parse(ctx, "wall=Aortic root", &map), AVM_OK);
  check_bad(ctx, path, &map, "a label map has label values, not segment names");
  path_of(path, sizeof path, "labels_bad.nii.gz");
  write_bytes(path, "\x1f\x8b not really gzip", 18);
  check_bad(ctx, path, NULL, "labels_bad.nii.gz");
  avm_volume_destroy(v);
}

static void test_keep_largest(AvmContext* ctx) {
  /* three components on 8 x 8 x 8: a 3 x 3 x 3 block (27), a diagonal chain of 4 (26-connected, one
   * component) and a single voxel */
  enum { N = 8 };
  uint8_t m[N * N * N];
  memset(m, 0, sizeof m);
#define AT(i, j, k) m[(i) + N * ((j) + N * (k))]
  for (int k = 4; k < 7; ++k)
    for (int j = 4; j < 7; ++j)
      for (int i = 4; i < 7; ++i) AT(i, j, k) = 1;
  for (int d = 0; d < 4; ++d) AT(d, d, 0) = 1;
  AT(0, 7, 7) = 1;
  const int32_t dims[3] = {N, N, N};
  size_t islands = 99, voxels = 99;
  AVM_CHECK_STATUS(avm_mask_keep_largest(ctx, m, dims, &islands, &voxels), AVM_OK);
  AVM_CHECK(islands == 2 && voxels == 5);
  size_t left = 0;
  for (size_t v = 0; v < sizeof m; ++v) left += m[v];
  AVM_CHECK(left == 27 && AT(5, 5, 5) && !AT(1, 1, 0) && !AT(0, 7, 7));
  /* one component: nothing removed; an empty mask: nothing at all */
  AVM_CHECK_STATUS(avm_mask_keep_largest(ctx, m, dims, &islands, &voxels), AVM_OK);
  AVM_CHECK(islands == 0 && voxels == 0);
  memset(m, 0, sizeof m);
  AVM_CHECK_STATUS(avm_mask_keep_largest(ctx, m, dims, &islands, &voxels), AVM_OK);
  AVM_CHECK(islands == 0 && voxels == 0);
#undef AT
}

static void test_index_lps(AvmContext* ctx) {
  /* an oblique grid: direction columns rotated 30 degrees about z, then 20 about x */
  const double c30 = cos(30 * AVM_PI / 180), s30 = sin(30 * AVM_PI / 180), c20 = cos(20 * AVM_PI / 180),
               s20 = sin(20 * AVM_PI / 180);
  const double rz[9] = {c30, -s30, 0, s30, c30, 0, 0, 0, 1}, rx[9] = {1, 0, 0, 0, c20, -s20, 0, s20, c20};
  double dir[9];
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c)
      dir[3 * r + c] = rx[3 * r] * rz[c] + rx[3 * r + 1] * rz[3 + c] + rx[3 * r + 2] * rz[6 + c];
  const int32_t dims[3] = {4, 4, 4};
  const double spacing[3] = {0.5, 0.75, 1.25}, origin[3] = {-3, 7, 11};
  AvmSegmentation* seg = avm_seg_alloc(ctx, "grid", dims, spacing, origin, dir);
  AVM_CHECK(seg != NULL);
  if (!seg) return;
  double worst = 0;
  for (int t = 0; t < 50; ++t) {
    double ijk[3] = {0.37 * t - 4, 1.5 - 0.11 * t, 0.05 * t * t - 7}, lps[3], back[3];
    avm_seg_index_to_lps(seg, ijk, lps);
    /* the definition: origin + D diag(spacing) ijk */
    for (int r = 0; r < 3; ++r) {
      double want = origin[r];
      for (int c = 0; c < 3; ++c) want += dir[3 * r + c] * spacing[c] * ijk[c];
      worst = fmax(worst, fabs(lps[r] - want));
    }
    avm_seg_lps_to_index(seg, lps, back);
    for (int a = 0; a < 3; ++a) worst = fmax(worst, fabs(back[a] - ijk[a]));
  }
  AVM_CHECK_MSG(worst < 1e-9, "index <-> LPS off by %g", worst);
  avm_segmentation_destroy(seg);
}

static void remove_dir(void) {
  char path[128];
  for (int i = 0; i < g_files; ++i) {
    snprintf(path, sizeof path, "%.63s/%.39s", g_dir, g_names[i]);
    unlink(path);
  }
  AVM_CHECK_MSG(rmdir(g_dir) == 0, "%s: files left behind", g_dir);
}

int main(void) {
  snprintf(g_dir, sizeof g_dir, "/tmp/avm_test_segmentation_XXXXXX");
  if (!mkdtemp(g_dir)) {
    perror("mkdtemp");
    return 1;
  }
  AvmContext* ctx = avm_context_create();
  test_seg_nrrd(ctx);
  test_label_map(ctx);
  test_keep_largest(ctx);
  test_index_lps(ctx);
  remove_dir();
  avm_context_destroy(ctx);
  return AVM_TEST_EXIT_CODE();
}
