/* Family 1 of the synthetic cohort is pinned: the shipped models were trained on it, so its
 * files must not change when the generator's code does. The CRC-32 (zlib) of every file of a
 * small case without CT, and of the voxels of a case's ct.nii.gz and labels.nii.gz as read back
 * (not of the compressed bytes, which depend on the zlib version), were recorded from the
 * generator before family 2 was added (commit e57b07d). truth.json is left out: it carries the
 * project version. A deliberate change to family 1 must update these numbers and say why. */
#define _POSIX_C_SOURCE 200809L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#include <zlib.h>

#include "avm/avm_io.h"
#include "avm/avm_synth.h"
#include "avm/avm_volume.h"
#include "avm_test.h"

static const struct {
  const char* name;
  unsigned long crc;
} kPinned[] = {
    {"landmarks.mrk.json", 0x71324637u},           {"leaflet0.vtp", 0x0cd88f44u},
    {"leaflet0_attachment.mrk.json", 0x78e631efu}, {"leaflet0_free_edge.mrk.json", 0x3a2068e8u},
    {"leaflet1.vtp", 0x21cf025fu},                 {"leaflet1_attachment.mrk.json", 0xac0773a1u},
    {"leaflet1_free_edge.mrk.json", 0xc51c7bbfu},  {"leaflet2.vtp", 0x58f93cf4u},
    {"leaflet2_attachment.mrk.json", 0x20bfc2d7u}, {"leaflet2_free_edge.mrk.json", 0x04c50316u},
    {"wall.vtp", 0x1dbd90dbu},                     {"wall_inflow.mrk.json", 0x34663f17u},
    {"wall_outflow.mrk.json", 0x590f23adu},
};

static unsigned long file_crc(const char* path, int* ok) {
  FILE* f = fopen(path, "rb");
  *ok = f != NULL;
  unsigned long crc = crc32(0L, Z_NULL, 0);
  unsigned char buf[65536];
  size_t n;
  while (f && (n = fread(buf, 1, sizeof buf, f)) > 0) crc = crc32(crc, buf, (uInt)n);
  if (f) fclose(f);
  return crc;
}

static unsigned long voxel_crc(const AvmVolume* v) {
  int32_t d[3];
  avm_volume_dims(v, d);
  size_t n = (size_t)d[0] * (size_t)d[1] * (size_t)d[2];
  return crc32(crc32(0L, Z_NULL, 0), (const Bytef*)avm_volume_voxels_const(v), (uInt)(n * sizeof(float)));
}

int main(void) {
  char dir[] = "/tmp/avm_test_synth_pin_XXXXXX";
  if (!mkdtemp(dir)) return 1;
  AvmContext* ctx = avm_context_create();
  /* avm synth --count 4 --seed 5 --no-ct --triangles 20000, case 0 */
  AvmSynthOptions o;
  avm_synth_options_default(&o);
  o.seed = 5;
  o.count = 4;
  o.target_triangles = 20000;
  o.write_ct = 0;
  char case_dir[4200], path[4400];
  snprintf(case_dir, sizeof case_dir, "%s/case_0000", dir);
  AVM_CHECK_STATUS(avm_synth_write_case(ctx, &o, 0, "train", case_dir, NULL, NULL), AVM_OK);
  for (size_t i = 0; i < sizeof kPinned / sizeof kPinned[0]; ++i) {
    snprintf(path, sizeof path, "%s/%s", case_dir, kPinned[i].name);
    int ok = 0;
    unsigned long crc = file_crc(path, &ok);
    AVM_CHECK_MSG(ok && crc == kPinned[i].crc, "%s: CRC-32 %08lx, pinned %08lx", kPinned[i].name, crc, kPinned[i].crc);
    unlink(path);
  }
  snprintf(path, sizeof path, "%s/truth.json", case_dir);
  unlink(path);
  rmdir(case_dir);
  /* avm synth --count 2 --seed 11 (with CT), case 0: the phantom's voxels (the CT does not
   * depend on the triangle count, so the surfaces are made small here) */
  o.seed = 11;
  o.count = 2;
  o.write_ct = 1;
  AVM_CHECK_STATUS(avm_synth_write_case(ctx, &o, 0, "train", case_dir, NULL, NULL), AVM_OK);
  static const char* const volumes[2] = {"ct.nii.gz", "labels.nii.gz"};
  static const unsigned long pinned[2] = {0x452a9df4u, 0x830d4cfcu};
  for (int i = 0; i < 2; ++i) {
    AvmVolume* v = NULL;
    snprintf(path, sizeof path, "%s/%s", case_dir, volumes[i]);
    AVM_CHECK_STATUS(avm_volume_read(ctx, path, &v), AVM_OK);
    unsigned long crc = v ? voxel_crc(v) : 0;
    AVM_CHECK_MSG(crc == pinned[i], "%s voxels: CRC-32 %08lx, pinned %08lx", volumes[i], crc, pinned[i]);
    avm_volume_destroy(v);
  }
  char cmd[4300];
  snprintf(cmd, sizeof cmd, "rm -rf '%s'", case_dir);
  if (system(cmd) != 0) fprintf(stderr, "could not remove %s\n", case_dir);
  avm_context_destroy(ctx);
  rmdir(dir);
  return AVM_TEST_EXIT_CODE();
}
