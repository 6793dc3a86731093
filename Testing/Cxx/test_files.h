/* File helpers shared by the C tests: read a whole file, ask whether a regular file exists, and run
 * the built `avm` binary in a test's temporary folder. Test-only code (header-only, static inline). */
#ifndef AVM_TEST_FILES_H
#define AVM_TEST_FILES_H

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>

/* The whole file as a NUL-terminated malloc'd buffer (size without the NUL in *size when size is not
 * NULL), or NULL when it cannot be opened or read completely. The caller frees it. */
static inline char* avm_test_read_file(const char* path, size_t* size) {
  FILE* f = fopen(path, "rb");
  if (!f) return NULL;
  char* buf = NULL;
  long n = -1;
  if (fseek(f, 0, SEEK_END) == 0) n = ftell(f);
  if (n >= 0 && fseek(f, 0, SEEK_SET) == 0) buf = (char*)malloc((size_t)n + 1);
  if (buf && fread(buf, 1, (size_t)n, f) == (size_t)n) {
    buf[n] = '\0';
    if (size) *size = (size_t)n;
  } else {
    free(buf);
    buf = NULL;
  }
  fclose(f);
  return buf;
}

/* 1 when path names a regular file. */
static inline int avm_test_file_exists(const char* path) {
  struct stat sb;
  return stat(path, &sb) == 0 && S_ISREG(sb.st_mode);
}

#ifdef AVM_BINARY
/* Runs "avm ARGS" with dir as the working folder, stdout into out.txt and stderr into err.txt there;
 * returns the exit code (-1 when the shell did not exit normally). */
static inline int avm_test_run_cli(const char* dir, const char* args) {
  char cmd[4096];
  snprintf(cmd, sizeof cmd, "cd '%s' && '%s' %s >out.txt 2>err.txt", dir, AVM_BINARY, args);
  int st = system(cmd);
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}
#endif

/* The text of file name inside dir, in a buffer this function owns (overwritten by the next call, at most
 * 1 MiB read), or NULL when the file is absent: for the short checks of a CLI test's out.txt and err.txt. */
static inline const char* avm_test_text_in(const char* dir, const char* name) {
  static char buf[1 << 20];
  char path[4096];
  snprintf(path, sizeof path, "%s/%s", dir, name);
  FILE* f = fopen(path, "rb");
  if (!f) return NULL;
  size_t n = fread(buf, 1, sizeof buf - 1, f);
  fclose(f);
  buf[n] = '\0';
  return buf;
}

#endif
