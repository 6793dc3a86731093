/* The file utilities (private: core/avm_fileutil.c): atomic writes leave the old file or the
 * whole new one and no temporary beside it; bounded whole-file reads; the temporary path keeps
 * the destination's folder and name; suffixes match whatever their case. */
#define _POSIX_C_SOURCE 200809L /* mkdtemp */
#include <dirent.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "avm_internal.h"
#include "avm_test.h"

static size_t entries(const char* dir) {
  size_t n = 0;
  DIR* d = opendir(dir);
  if (!d) return 0;
  for (struct dirent* e; (e = readdir(d));)
    if (strcmp(e->d_name, ".") && strcmp(e->d_name, "..")) ++n;
  closedir(d);
  return n;
}

int main(void) {
  AvmContext* ctx = avm_context_create();
  char dir[] = "/tmp/avm_test_fileutil_XXXXXX";
  AVM_CHECK(mkdtemp(dir) != NULL);
  char path[256], missing[256], big[4096];
  snprintf(path, sizeof path, "%s/out.txt", dir);
  snprintf(missing, sizeof missing, "%s/no/such/out.txt", dir);

  /* write, read back, replace */
  AVM_CHECK_STATUS(avm_write_file_atomic(ctx, path, "first", 5), AVM_OK);
  char* data = NULL;
  size_t size = 0;
  AVM_CHECK_STATUS(avm_read_file(ctx, path, 100, &data, &size), AVM_OK);
  AVM_CHECK(size == 5 && data && strcmp(data, "first") == 0); /* NUL-terminated */
  free(data);
  for (size_t i = 0; i < sizeof big; ++i) big[i] = (char)('a' + i % 26);
  AVM_CHECK_STATUS(avm_write_file_atomic(ctx, path, big, sizeof big), AVM_OK);
  AVM_CHECK_STATUS(avm_read_file(ctx, path, sizeof big, &data, &size), AVM_OK);
  AVM_CHECK(size == sizeof big && data && memcmp(data, big, sizeof big) == 0);
  free(data);
  AVM_CHECK(entries(dir) == 1); /* no temporary left beside it */

  /* refusals name the file and leave nothing behind */
  AVM_CHECK_STATUS(avm_read_file(ctx, path, sizeof big - 1, &data, &size), AVM_ERR_LIMIT);
  AVM_CHECK(data == NULL && size == 0);
  AVM_CHECK_CONTAINS(avm_context_message(ctx), path);
  AVM_CHECK_STATUS(avm_write_file_atomic(ctx, missing, "x", 1), AVM_ERR_IO);
  AVM_CHECK_CONTAINS(avm_context_message(ctx), missing);
  AVM_CHECK_STATUS(avm_read_file(ctx, missing, 100, &data, &size), AVM_ERR_IO);
  AVM_CHECK_STATUS(avm_read_file(ctx, dir, 100, &data, &size), AVM_ERR_IO);
  AVM_CHECK_CONTAINS(avm_context_message(ctx), "directory");
  char slash[300];
  snprintf(slash, sizeof slash, "%s/", dir);
  AVM_CHECK_STATUS(avm_write_file_atomic(ctx, slash, "x", 1), AVM_ERR_INVALID_ARGUMENT);
  AVM_CHECK(entries(dir) == 1);
  AVM_CHECK_STATUS(avm_read_file(ctx, path, sizeof big, &data, &size), AVM_OK); /* the file as it was */
  AVM_CHECK(size == sizeof big);
  free(data);

  /* the temporary beside the destination, ending in its name */
  char temp[512];
  AVM_CHECK_STATUS(avm_make_temp_path(ctx, path, temp, sizeof temp), AVM_OK);
  AVM_CHECK(strncmp(temp, dir, strlen(dir)) == 0 && strrchr(temp, '/') - temp == (long)strlen(dir));
  AVM_CHECK(strlen(temp) > 7 && strcmp(temp + strlen(temp) - 7, "out.txt") == 0);
  AVM_CHECK_STATUS(avm_make_temp_path(ctx, path, temp, 10), AVM_ERR_INVALID_ARGUMENT);

  AVM_CHECK(avm_path_has_suffix("case/CT.NII.GZ", ".nii.gz"));
  AVM_CHECK(!avm_path_has_suffix("case/ct.nii", ".nii.gz") && !avm_path_has_suffix(NULL, ".vtk"));

  unlink(path);
  rmdir(dir);
  avm_context_destroy(ctx);
  return AVM_TEST_EXIT_CODE();
}
