/* Test fixture for Testing/Python/check_nifti_lps.py, which checks our NIfTI geometry
 * against nibabel's in both directions. Output is JSON on stdout.
 *
 *   io_nifti_fixture write OUT.nii.gz rotated|mirrored
 *       writes an oblique volume with avm_volume_write() and prints the LPS geometry the
 *       C side meant and (index, LPS position, value) samples; "mirrored" negates the k
 *       axis (a direction with negative determinant, written with qfac -1).
 *   io_nifti_fixture read IN.nii[.gz] i j k [i j k ...]
 *       reads a volume with avm_volume_read() and prints its dims and, for each index,
 *       its LPS position and voxel value. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "avm/avm_io.h"
#include "oblique_direction.h"

static void print_array(const char* name, const double* v, int n, const char* tail) {
  printf("\"%s\": [", name);
  for (int i = 0; i < n; ++i) printf("%s%.17g", i ? ", " : "", v[i]);
  printf("]%s", tail);
}

static void print_dims(const AvmVolume* v) {
  int32_t dims[3];
  avm_volume_dims(v, dims);
  const double dd[3] = {dims[0], dims[1], dims[2]};
  print_array("dims", dd, 3, ", ");
}

static void print_sample(const AvmVolume* v, const int ijk[3], int first) {
  int32_t dims[3];
  avm_volume_dims(v, dims);
  double index[3] = {ijk[0], ijk[1], ijk[2]}, lps[3];
  avm_volume_index_to_lps(v, index, lps);
  printf("%s{", first ? "" : ", ");
  print_array("ijk", index, 3, ", ");
  print_array("lps", lps, 3, ", ");
  printf("\"value\": %.9g}", avm_volume_voxels_const(v)[ijk[0] + dims[0] * (ijk[1] + dims[1] * ijk[2])]);
}

static int read_mode(int argc, char** argv) {
  AvmContext* ctx = avm_context_create();
  AvmVolume* v = NULL;
  if (avm_volume_read(ctx, argv[2], &v) != AVM_OK) {
    fprintf(stderr, "%s\n", avm_context_message(ctx));
    return 1;
  }
  printf("{");
  print_dims(v);
  printf("\"samples\": [");
  for (int a = 3; a + 2 < argc; a += 3) {
    int ijk[3] = {atoi(argv[a]), atoi(argv[a + 1]), atoi(argv[a + 2])};
    print_sample(v, ijk, a == 3);
  }
  printf("]}\n");
  avm_volume_destroy(v);
  avm_context_destroy(ctx);
  return 0;
}

static int write_mode(const char* path, int mirrored) {
  const int32_t dims[3] = {5, 4, 3};
  const double spacing[3] = {0.7, 0.8, 1.5}, origin[3] = {-12.5, 30.25, 100.0};
  double d[9];
  oblique_direction(d, mirrored);
  AvmContext* ctx = avm_context_create();
  AvmVolume* v = avm_volume_create(ctx, dims, spacing, origin, d);
  if (!v) {
    fprintf(stderr, "%s\n", avm_context_message(ctx));
    return 1;
  }
  float* vox = avm_volume_voxels(v);
  for (int k = 0; k < dims[2]; ++k)
    for (int j = 0; j < dims[1]; ++j)
      for (int i = 0; i < dims[0]; ++i) vox[i + dims[0] * (j + dims[1] * k)] = (float)(100 * i + 10 * j + k);
  if (avm_volume_write(ctx, v, path, AVM_VOXEL_FLOAT32) != AVM_OK) {
    fprintf(stderr, "%s\n", avm_context_message(ctx));
    return 1;
  }
  printf("{");
  print_dims(v);
  print_array("spacing", spacing, 3, ", ");
  print_array("origin", origin, 3, ", ");
  print_array("direction", d, 9, ", ");
  printf("\"samples\": [");
  const int ijk[4][3] = {{0, 0, 0}, {4, 0, 0}, {1, 3, 2}, {4, 3, 2}};
  for (int s = 0; s < 4; ++s) print_sample(v, ijk[s], s == 0);
  printf("]}\n");
  avm_volume_destroy(v);
  avm_context_destroy(ctx);
  return 0;
}

int main(int argc, char** argv) {
  if (argc >= 3 && strcmp(argv[1], "read") == 0) return read_mode(argc, argv);
  if (argc == 4 && strcmp(argv[1], "write") == 0 && (strcmp(argv[3], "rotated") == 0 || strcmp(argv[3], "mirrored") == 0))
    return write_mode(argv[2], strcmp(argv[3], "mirrored") == 0);
  fprintf(stderr, "usage: %s write OUT.nii.gz rotated|mirrored | read IN.nii.gz i j k ...\n", argv[0]);
  return 2;
}
