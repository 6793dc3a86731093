/* libFuzzer harness: volume headers and voxels (NIfTI .nii, NRRD .nrrd, MetaImage .mha)
 * through avm_volume_read on a temporary file; data[0] % 3 picks the format. The limits
 * of fuzz_context() keep any accepted image at most 2^20 voxels. */
#include "fuzz_common.h"

#include "avm/avm_io.h"

int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const char* const suffixes[] = {".nii", ".nrrd", ".mha"};
  static AvmContext* ctx = NULL;
  if (!ctx) ctx = fuzz_context();
  if (size < 1) return 0;
  const char* path = fuzz_write_temp("volume", suffixes[data[0] % 3], data + 1, size - 1);
  if (!path) return 0;
  AvmVolume* v = NULL;
  AvmStatus st = avm_volume_read(ctx, path, &v);
  fuzz_check_message(ctx, st);
  if (st == AVM_OK) {
    int32_t d[3];
    avm_volume_dims(v, d);
    const float* vox = avm_volume_voxels_const(v);
    volatile float sum = 0;
    for (size_t i = 0; i < (size_t)d[0] * (size_t)d[1] * (size_t)d[2]; ++i) sum += vox[i];
    (void)sum;
  }
  avm_volume_destroy(v);
  unlink(path);
  return 0;
}
