/* libFuzzer harness: the quad mesh / template reader (.vtp .vtk .vtu and the AVM arrays:
 * ComponentId, ComponentGrids, node sets, landmarks) through avm_quadmesh_read on a
 * temporary file; data[0] % 3 picks the format. An accepted mesh is also checked the way
 * the fit checks a template. */
#include "fuzz_common.h"

#include "avm/avm_io.h"

int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const char* const suffixes[] = {".vtp", ".vtk", ".vtu"};
  static AvmContext* ctx = NULL;
  if (!ctx) ctx = fuzz_context();
  if (size < 1) return 0;
  const char* path = fuzz_write_temp("quadmesh", suffixes[data[0] % 3], data + 1, size - 1);
  if (!path) return 0;
  AvmQuadMesh* m = NULL;
  AvmStatus st = avm_quadmesh_read(ctx, path, &m);
  fuzz_check_message(ctx, st);
  if (st == AVM_OK) {
    /* Every stored id must name a node of the mesh. */
    size_t n = avm_quadmesh_point_count(m), q = avm_quadmesh_quad_count(m);
    const int32_t* quads = avm_quadmesh_quads(m);
    if (q == 0 || n == 0) abort(); /* an empty mesh is refused */
    for (size_t i = 0; i < 4 * q; ++i)
      if (quads[i] < 0 || (size_t)quads[i] >= n) abort();
    for (size_t s = 0; s < avm_quadmesh_node_set_count(m); ++s) {
      size_t count = 0;
      const int32_t* ids = NULL;
      if (!avm_quadmesh_node_set(m, s, &count, &ids)) abort();
      for (size_t i = 0; i < count; ++i)
        if (ids[i] < 0 || (size_t)ids[i] >= n) abort();
    }
  }
  avm_quadmesh_destroy(m);
  unlink(path);
  return 0;
}
