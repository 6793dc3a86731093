/* Shared by the IO tests (test_io_surface.c, test_io_quadmesh.c, test_io_volume.c): a temporary
 * directory per test program, file helpers, the failure check (status and a message that starts
 * with the file's path) and the rule that the library prints nothing, even when VTK complains. */
#ifndef AVM_TEST_IO_COMMON_H
#define AVM_TEST_IO_COMMON_H

#include <dirent.h>
#include <fcntl.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "avm/avm_io.h"
#include "avm_test.h"

static char g_dir[512]; /* the test's temporary directory */

/* Path of name inside the test's directory (a rotating buffer: several may be alive). */
static inline const char* tmp_path(const char* name) {
  static char buffers[8][1024];
  static int next = 0;
  char* b = buffers[next++ % 8];
  snprintf(b, sizeof buffers[0], "%s/%s", g_dir, name);
  return b;
}

static inline void write_bytes(const char* path, const void* data, size_t n) {
  FILE* f = fopen(path, "wb");
  AVM_CHECK(f != NULL);
  if (!f) return;
  AVM_CHECK(fwrite(data, 1, n, f) == n);
  fclose(f);
}

static inline void write_text(const char* path, const char* text) { write_bytes(path, text, strlen(text)); }

static inline unsigned char* read_bytes(const char* path, size_t* n) {
  FILE* f = fopen(path, "rb");
  if (!f) return NULL;
  fseek(f, 0, SEEK_END);
  long size = ftell(f);
  fseek(f, 0, SEEK_SET);
  unsigned char* buf = malloc(size > 0 ? (size_t)size : 1);
  *n = fread(buf, 1, (size_t)size, f);
  fclose(f);
  return buf;
}

/* A failed call must give the expected status and a message starting with the path. */
static inline void check_failure(AvmContext* ctx, AvmStatus got, AvmStatus expected, const char* path) {
  AVM_CHECK_STATUS(got, expected);
  const char* msg = avm_context_message(ctx);
  AVM_CHECK_MSG(strncmp(msg, path, strlen(path)) == 0, "message '%s' does not start with '%s'", msg, path);
}

/* No temporary file of an atomic write may stay behind. */
static inline int count_temp_files(void) {
  DIR* d = opendir(g_dir);
  int n = 0;
  struct dirent* e;
  while (d && (e = readdir(d)) != NULL) n += strncmp(e->d_name, ".avm-tmp", 8) == 0;
  if (d) closedir(d);
  return n;
}

static inline long run_silently(void (*fn)(AvmContext*), AvmContext* ctx, const char* log) {
  fflush(stdout);
  fflush(stderr);
  int saved_out = dup(1), saved_err = dup(2);
  int fd = open(log, O_WRONLY | O_CREAT | O_TRUNC, 0644);
  dup2(fd, 1);
  dup2(fd, 2);
  close(fd);
  fn(ctx);
  fflush(stdout);
  fflush(stderr);
  dup2(saved_out, 1);
  dup2(saved_err, 2);
  close(saved_out);
  close(saved_err);
  struct stat sb;
  return stat(log, &sb) == 0 ? (long)sb.st_size : -1;
}

/* The test program: makes the temporary directory, runs good(ctx), then bad(ctx) with stdout and
 * stderr captured (any output is a failure, shown), removes the directory when every check
 * passed. Returns the exit code. */
static inline int io_test_main(const char* name, void (*good)(AvmContext*), void (*bad)(AvmContext*)) {
  snprintf(g_dir, sizeof g_dir, "%s/avm-%s-XXXXXX", getenv("TMPDIR") ? getenv("TMPDIR") : "/tmp", name);
  if (!mkdtemp(g_dir)) {
    perror("mkdtemp");
    return 1;
  }
  AvmContext* ctx = avm_context_create();
  good(ctx);
  /* The library never prints, even when VTK complains: any output here is a failure (and
   * the failed checks of these tests land in the log too, so it is echoed). */
  char log[600];
  snprintf(log, sizeof log, "%s.log", g_dir);
  long printed = run_silently(bad, ctx, log);
  if (printed != 0) {
    size_t n = 0;
    unsigned char* text = read_bytes(log, &n);
    fprintf(stderr, "output during bad-input tests:\n%.*s\n", (int)n, text ? (const char*)text : "");
    free(text);
  }
  AVM_CHECK_MSG(printed == 0, "%ld bytes were printed while reading bad inputs", printed);
  unlink(log);
  avm_context_destroy(ctx);
  if (avm_test_failures == 0) {
    char cmd[700];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", g_dir);
    if (system(cmd) != 0) fprintf(stderr, "could not remove %s\n", g_dir);
  } else {
    fprintf(stderr, "test files kept in %s\n", g_dir);
  }
  return AVM_TEST_EXIT_CODE();
}

#endif
