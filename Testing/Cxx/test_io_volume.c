/* The volume readers and writers (avm_io.h): NIfTI round trips and voxel types, NRRD spaces
 * (detached and attached), MetaImage, DICOM series (LPS geometry from the slices), and bad
 * inputs, each refused with the right status and a message starting with the file's path. */
#define _POSIX_C_SOURCE 200809L
#include "test_io_common.h"
#include "oblique_direction.h"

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

/* Missing files, unknown suffixes and empty files of the volume formats. */
static void test_missing_and_empty(AvmContext* ctx) {
  AvmVolume* v = NULL;
  check_failure(ctx, avm_volume_read(ctx, tmp_path("missing.nii.gz"), &v), AVM_ERR_IO, tmp_path("missing.nii.gz"));
  AVM_CHECK_CONTAINS(avm_context_message(ctx), "cannot open");
  write_text(tmp_path("vol.img"), "x");
  check_failure(ctx, avm_volume_read(ctx, tmp_path("vol.img"), &v), AVM_ERR_INVALID_ARGUMENT, tmp_path("vol.img"));
  write_text(tmp_path("empty.nii"), "");
  check_failure(ctx, avm_volume_read(ctx, tmp_path("empty.nii"), &v), AVM_ERR_FORMAT, tmp_path("empty.nii"));
  write_text(tmp_path("empty.nrrd"), "");
  check_failure(ctx, avm_volume_read(ctx, tmp_path("empty.nrrd"), &v), AVM_ERR_FORMAT, tmp_path("empty.nrrd"));
  AVM_CHECK(v == NULL);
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
static void good_inputs(AvmContext* ctx) {
  test_nifti_round_trip(ctx);
  test_nifti_voxel_types(ctx);
  test_nrrd_spaces(ctx);
  test_nrrd_attached(ctx);
  test_metaimage(ctx);
  test_dicom_series(ctx);
}

static void bad_inputs(AvmContext* ctx) {
  test_missing_and_empty(ctx);
  test_bad_volumes(ctx);
}

int main(void) { return io_test_main("test-io-volume", good_inputs, bad_inputs); }
