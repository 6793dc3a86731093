/* Atomic writes (temporary file + rename) and bounded whole-file reads. */
#define _GNU_SOURCE
#include "avm_internal.h"

#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

int avm_path_has_suffix(const char* path, const char* suffix) {
  if (!path || !suffix) return 0;
  size_t n = strlen(path), m = strlen(suffix);
  if (m > n) return 0;
  return strcasecmp(path + n - m, suffix) == 0;
}

AvmStatus avm_make_temp_path(AvmContext* ctx, const char* destination, char* temp, size_t capacity) {
  if (!destination || !*destination || !temp)
    return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "no output path given");
  const char* slash = strrchr(destination, '/');
  size_t dir_len = slash ? (size_t)(slash - destination + 1) : 0;
  const char* base = slash ? slash + 1 : destination;
  if (!*base) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "%s: output path names a directory", destination);
  /* The counter-free uniqueness comes from pid + a monotonic nanosecond clock + the
   * address of the caller's buffer; a collision only makes O_EXCL fail below. */
  struct timespec now;
  clock_gettime(CLOCK_MONOTONIC, &now);
  int n = snprintf(temp, capacity, "%.*s.avm-tmp-%ld-%lx-%s", (int)dir_len, destination, (long)getpid(),
                   (unsigned long)(now.tv_nsec ^ (long)(uintptr_t)temp), base);
  if (n < 0 || (size_t)n >= capacity) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "%s: output path too long", destination);
  return AVM_OK;
}

AvmStatus avm_commit_temp(AvmContext* ctx, const char* temp, const char* destination) {
  if (rename(temp, destination) != 0) {
    int err = errno;
    unlink(temp);
    return avm_fail(ctx, AVM_ERR_IO, "%s: cannot move the written file into place: %s", destination, strerror(err));
  }
  return AVM_OK;
}

AvmStatus avm_write_file_atomic(AvmContext* ctx, const char* path, const void* data, size_t size) {
  char temp[4096];
  AvmStatus st = avm_make_temp_path(ctx, path, temp, sizeof temp);
  if (st != AVM_OK) return st;
  int fd = open(temp, O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (fd < 0) return avm_fail(ctx, AVM_ERR_IO, "%s: cannot create file: %s", path, strerror(errno));
  const char* p = (const char*)data;
  size_t left = size;
  while (left > 0) {
    ssize_t w = write(fd, p, left);
    if (w < 0) {
      if (errno == EINTR) continue;
      int err = errno;
      close(fd);
      unlink(temp);
      return avm_fail(ctx, AVM_ERR_IO, "%s: write failed: %s", path, strerror(err));
    }
    p += w;
    left -= (size_t)w;
  }
  if (fsync(fd) != 0 || close(fd) != 0) {
    int err = errno;
    unlink(temp);
    return avm_fail(ctx, AVM_ERR_IO, "%s: cannot flush file: %s", path, strerror(err));
  }
  return avm_commit_temp(ctx, temp, path);
}

AvmStatus avm_read_file(AvmContext* ctx, const char* path, size_t max_bytes, char** data, size_t* size) {
  *data = NULL;
  *size = 0;
  struct stat sb;
  if (stat(path, &sb) != 0) return avm_fail(ctx, AVM_ERR_IO, "%s: cannot open: %s", path, strerror(errno));
  if (S_ISDIR(sb.st_mode)) return avm_fail(ctx, AVM_ERR_IO, "%s: is a directory, expected a file", path);
  if ((uint64_t)sb.st_size > (uint64_t)max_bytes)
    return avm_fail(ctx, AVM_ERR_LIMIT, "%s: file is %lld bytes, more than the limit of %zu bytes", path,
                    (long long)sb.st_size, max_bytes);
  FILE* f = fopen(path, "rb");
  if (!f) return avm_fail(ctx, AVM_ERR_IO, "%s: cannot open: %s", path, strerror(errno));
  char* buf = (char*)malloc((size_t)sb.st_size + 1);
  if (!buf) {
    fclose(f);
    return avm_fail(ctx, AVM_ERR_NO_MEMORY, "%s: out of memory reading file", path);
  }
  size_t got = fread(buf, 1, (size_t)sb.st_size, f);
  int bad = ferror(f);
  fclose(f);
  if (bad) {
    free(buf);
    return avm_fail(ctx, AVM_ERR_IO, "%s: read error", path);
  }
  buf[got] = '\0';
  *data = buf;
  *size = got;
  return AVM_OK;
}

size_t avm_mesh_file_byte_cap(AvmContext* ctx) {
  AvmLimits lim = avm_context_limits(ctx);
  uint64_t a = lim.max_mesh_points * 3, b = lim.max_mesh_cells * 9, cap = (a > b ? a : b);
  uint64_t max_bytes = cap > (UINT64_MAX >> 6) ? UINT64_MAX : cap * 32 + (64u << 20);
  return max_bytes > SIZE_MAX ? SIZE_MAX : (size_t)max_bytes;
}
