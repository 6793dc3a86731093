/* libFuzzer harness: triangle surface readers (STL, OBJ, PLY, legacy VTK, VTP) through
 * avm_surface_read on a temporary file; data[0] % 5 picks the format. */
#include "fuzz_common.h"

#include "avm/avm_io.h"

int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const char* const suffixes[] = {".stl", ".obj", ".ply", ".vtk", ".vtp"};
  static AvmContext* ctx = NULL;
  if (!ctx) ctx = fuzz_context();
  if (size < 1) return 0;
  const char* path = fuzz_write_temp("surface", suffixes[data[0] % 5], data + 1, size - 1);
  if (!path) return 0;
  AvmSurface* s = NULL;
  AvmStatus st = avm_surface_read(ctx, path, &s);
  fuzz_check_message(ctx, st);
  if (st == AVM_OK) {
    double b[6];
    avm_surface_bounds(s, b);
    (void)avm_surface_area(s);
  }
  avm_surface_destroy(s);
  unlink(path);
  return 0;
}
