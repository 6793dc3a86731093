/* Shared helpers of the libFuzzer harnesses (Testing/Fuzz/README.md).
 *
 * The readers behind avm_surface_read, avm_quadmesh_read and avm_volume_read take a path
 * (VTK's readers read files), so the file harnesses write the input to one temporary file
 * per process and read it back. The first input byte picks the file name's extension
 * (the format), the rest is the file's content. Each harness tightens the context's
 * AvmLimits so that an input the library accepts cannot exhaust libFuzzer's memory limit. */
#ifndef AVM_FUZZ_COMMON_H
#define AVM_FUZZ_COMMON_H
#define _POSIX_C_SOURCE 200809L
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "avm/avm_core.h"

/* Writes data to "<TMPDIR or /tmp>/avm-fuzz-<pid>-<tag><suffix>" and returns the path
 * (static storage), or NULL when the file cannot be written. */
static inline const char* fuzz_write_temp(const char* tag, const char* suffix, const uint8_t* data, size_t size) {
  static char path[512];
  const char* dir = getenv("TMPDIR");
  snprintf(path, sizeof path, "%s/avm-fuzz-%ld-%s%s", dir && *dir ? dir : "/tmp", (long)getpid(), tag, suffix);
  FILE* f = fopen(path, "wb");
  if (!f) return NULL;
  int ok = size == 0 || fwrite(data, 1, size, f) == size;
  if (fclose(f) != 0 || !ok) return NULL;
  return path;
}

/* A context whose limits keep one accepted input far below libFuzzer's default 2 GB. */
static inline AvmContext* fuzz_context(void) {
  AvmContext* ctx = avm_context_create();
  if (!ctx) abort();
  AvmLimits lim;
  avm_limits_default(&lim);
  lim.max_image_voxels = (uint64_t)1 << 20;
  lim.max_image_dimension = 1024;
  lim.max_mesh_points = 200000;
  lim.max_mesh_cells = 400000;
  lim.max_polyline_points = 100000;
  avm_context_set_limits(ctx, &lim);
  return ctx;
}

/* Every failure must come with a message (the contract of every fallible call). */
static inline void fuzz_check_message(const AvmContext* ctx, AvmStatus st) {
  if (st != AVM_OK && avm_context_message(ctx)[0] == '\0') {
    fprintf(stderr, "failure %d without a message\n", (int)st);
    abort();
  }
}

#endif
