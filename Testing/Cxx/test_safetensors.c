/* The strict safetensors reader (infer/avm_safetensors.c): a good file read back exactly
 * (tensors sorted by name, shapes, values, metadata, zero-size tensors), a shipped model's
 * weights, and every malformed-header case the reader documents refused with AVM_ERR_FORMAT
 * (AVM_ERR_NUMERIC for a non-finite value, AVM_ERR_LIMIT beyond max_bytes) and a message that
 * names the file and the fault. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "avm_safetensors.h"
#include "avm_test.h"

static char g_path[512];

/* Writes an 8-byte little-endian length, the header text (its length unless header_len is
 * given, >= 0) and data_len bytes of data. */
static void write_st(const char* header, long long header_len, const void* data, size_t data_len) {
  FILE* f = fopen(g_path, "wb");
  AVM_CHECK(f != NULL);
  if (!f) return;
  uint64_t n = header_len >= 0 ? (uint64_t)header_len : strlen(header);
  unsigned char len[8];
  for (int i = 0; i < 8; ++i) len[i] = (unsigned char)(n >> (8 * i));
  fwrite(len, 1, 8, f);
  fwrite(header, 1, strlen(header), f);
  if (data_len) fwrite(data, 1, data_len, f);
  fclose(f);
}

/* Reading must fail with status and a message holding the path and needle. */
static void expect_refused(AvmContext* ctx, AvmStatus status, const char* needle, const char* what) {
  AvmSafetensors* st = (AvmSafetensors*)1;
  AvmStatus got = avm_st_read(ctx, g_path, 1 << 20, &st);
  AVM_CHECK_MSG(got == status, "%s: got %s, expected %s (%s)", what, avm_status_name(got), avm_status_name(status),
                avm_context_message(ctx));
  AVM_CHECK_MSG(st == NULL, "%s: output not NULL on failure", what);
  AVM_CHECK_CONTAINS(avm_context_message(ctx), g_path);
  AVM_CHECK_MSG(strstr(avm_context_message(ctx), needle) != NULL, "%s: message '%s' lacks '%s'", what,
                avm_context_message(ctx), needle);
  avm_context_clear(ctx);
}

static void test_good_file(AvmContext* ctx) {
  const float data[7] = {1.5f, -2.0f, 3.25f, 4.0f, 5.0f, 6.0f, -7.5f};
  /* "b" (2 x 3) after "a" (1) in the data, "z" empty; listed out of order in the header */
  write_st("{\"b\":{\"dtype\":\"F32\",\"shape\":[2,3],\"data_offsets\":[4,28]},"
           "\"__metadata__\":{\"format\":\"pt\",\"setting\":\"quad\"},"
           "\"z\":{\"dtype\":\"F32\",\"shape\":[0,5],\"data_offsets\":[28,28]},"
           "\"a\":{\"dtype\":\"F32\",\"shape\":[1],\"data_offsets\":[0,4]}}",
           -1, data, sizeof data);
  AvmSafetensors* st = NULL;
  AVM_CHECK_STATUS(avm_st_read(ctx, g_path, 1 << 20, &st), AVM_OK);
  if (!st) return;
  AVM_CHECK(avm_st_count(st) == 3);
  AVM_CHECK(strcmp(avm_st_name(st, 0), "a") == 0 && strcmp(avm_st_name(st, 1), "b") == 0 &&
            strcmp(avm_st_name(st, 2), "z") == 0);
  const float* v = NULL;
  const int64_t db[2] = {2, 3}, da[1] = {1}, dz[2] = {0, 5};
  AVM_CHECK_STATUS(avm_st_get(ctx, st, "b", 2, db, &v), AVM_OK);
  AVM_CHECK(v && memcmp(v, data + 1, 6 * sizeof(float)) == 0);
  AVM_CHECK_STATUS(avm_st_get(ctx, st, "a", 1, da, &v), AVM_OK);
  AVM_CHECK(v && v[0] == 1.5f);
  AVM_CHECK_STATUS(avm_st_get(ctx, st, "z", 2, dz, &v), AVM_OK);
  AVM_CHECK(strcmp(avm_st_metadata(st, "setting"), "quad") == 0 && avm_st_metadata(st, "none") == NULL);
  /* a shape the model does not expect, a tensor it lacks: refused naming both */
  const int64_t wrong[2] = {3, 2};
  AVM_CHECK_STATUS(avm_st_get(ctx, st, "b", 2, wrong, &v), AVM_ERR_FORMAT);
  AVM_CHECK_CONTAINS(avm_context_message(ctx), "\"b\" has shape");
  AVM_CHECK_STATUS(avm_st_get(ctx, st, "c", 1, da, &v), AVM_ERR_FORMAT);
  AVM_CHECK_CONTAINS(avm_context_message(ctx), "no tensor \"c\"");
  avm_st_destroy(st);
  avm_st_destroy(NULL);
}

/* The shipped UNet-GCN weights read and hold finite tensors with the documented names. */
static void test_shipped_weights(AvmContext* ctx) {
  char path[1024];
  snprintf(path, sizeof path, "%s/Models/avm_unetgcn_quad.safetensors", AVM_RESOURCES_DIR);
  if (access(path, R_OK) != 0) {
    printf("no shipped %s: skipped that part\n", path);
    return;
  }
  AvmSafetensors* st = NULL;
  AVM_CHECK_STATUS(avm_st_read(ctx, path, (size_t)1 << 30, &st), AVM_OK);
  AVM_CHECK(st && avm_st_count(st) > 10);
  for (size_t i = 0; st && i < avm_st_count(st); ++i)
    AVM_CHECK_MSG(strncmp(avm_st_name(st, i), "block", 5) == 0, "tensor %s", avm_st_name(st, i));
  avm_st_destroy(st);
}

static void test_malformed(AvmContext* ctx) {
  const float four[4] = {1, 2, 3, 4};
  const float bad[1] = {NAN};
  /* file level */
  FILE* f = fopen(g_path, "wb");
  fwrite("abc", 1, 3, f);
  fclose(f);
  expect_refused(ctx, AVM_ERR_FORMAT, "too short", "3-byte file");
  write_st("{}", 1000, NULL, 0);
  expect_refused(ctx, AVM_ERR_FORMAT, "does not fit", "header longer than the file");
  write_st("{}", 1, NULL, 0);
  expect_refused(ctx, AVM_ERR_FORMAT, "does not fit", "header length 1");
  write_st("[1,2,3]", -1, NULL, 0);
  expect_refused(ctx, AVM_ERR_FORMAT, "not a JSON object", "header an array");
  write_st("{\"a\":", -1, NULL, 0);
  expect_refused(ctx, AVM_ERR_FORMAT, "not a JSON object", "truncated JSON");
  /* entries */
  write_st("{\"a\":[1]}", -1, four, 4);
  expect_refused(ctx, AVM_ERR_FORMAT, "is not a JSON object", "entry not an object");
  write_st("{\"\":{\"dtype\":\"F32\",\"shape\":[1],\"data_offsets\":[0,4]}}", -1, four, 4);
  expect_refused(ctx, AVM_ERR_FORMAT, "tensor name is empty", "empty name");
  write_st("{\"a\":{\"shape\":[1],\"data_offsets\":[0,4]}}", -1, four, 4);
  expect_refused(ctx, AVM_ERR_FORMAT, "no \"dtype\"", "no dtype");
  write_st("{\"a\":{\"dtype\":\"F16\",\"shape\":[2],\"data_offsets\":[0,4]}}", -1, four, 4);
  expect_refused(ctx, AVM_ERR_FORMAT, "dtype F16", "F16");
  write_st("{\"a\":{\"dtype\":\"F32\",\"shape\":\"1\",\"data_offsets\":[0,4]}}", -1, four, 4);
  expect_refused(ctx, AVM_ERR_FORMAT, "\"shape\" is not an array", "shape a string");
  write_st("{\"a\":{\"dtype\":\"F32\",\"shape\":[1,1,1,1,1,1,1,1,1],\"data_offsets\":[0,4]}}", -1, four, 4);
  expect_refused(ctx, AVM_ERR_FORMAT, "\"shape\" is not an array", "9 dimensions");
  write_st("{\"a\":{\"dtype\":\"F32\",\"shape\":[-1],\"data_offsets\":[0,4]}}", -1, four, 4);
  expect_refused(ctx, AVM_ERR_FORMAT, "shape entry", "negative dimension");
  write_st("{\"a\":{\"dtype\":\"F32\",\"shape\":[1.5],\"data_offsets\":[0,4]}}", -1, four, 4);
  expect_refused(ctx, AVM_ERR_FORMAT, "shape entry", "fractional dimension");
  write_st("{\"a\":{\"dtype\":\"F32\",\"shape\":[1048576,1048576,1048576],\"data_offsets\":[0,4]}}", -1, four, 4);
  expect_refused(ctx, AVM_ERR_FORMAT, "shape too large", "2^60 values");
  write_st("{\"a\":{\"dtype\":\"F32\",\"shape\":[1],\"data_offsets\":[0]}}", -1, four, 4);
  expect_refused(ctx, AVM_ERR_FORMAT, "\"data_offsets\" is not two", "one offset");
  write_st("{\"a\":{\"dtype\":\"F32\",\"shape\":[1],\"data_offsets\":[4,0]}}", -1, four, 4);
  expect_refused(ctx, AVM_ERR_FORMAT, "outside the", "reversed offsets");
  write_st("{\"a\":{\"dtype\":\"F32\",\"shape\":[4],\"data_offsets\":[0,16]}}", -1, four, 8);
  expect_refused(ctx, AVM_ERR_FORMAT, "outside the", "truncated data");
  write_st("{\"a\":{\"dtype\":\"F32\",\"shape\":[2],\"data_offsets\":[0,4]}}", -1, four, 4);
  expect_refused(ctx, AVM_ERR_FORMAT, "span 4 bytes but the shape needs 8", "span and shape disagree");
  /* tiling of the data */
  write_st("{\"a\":{\"dtype\":\"F32\",\"shape\":[2],\"data_offsets\":[0,8]},"
           "\"b\":{\"dtype\":\"F32\",\"shape\":[2],\"data_offsets\":[4,12]}}",
           -1, four, 12);
  expect_refused(ctx, AVM_ERR_FORMAT, "overlaps", "overlapping tensors");
  write_st("{\"a\":{\"dtype\":\"F32\",\"shape\":[1],\"data_offsets\":[0,4]},"
           "\"b\":{\"dtype\":\"F32\",\"shape\":[1],\"data_offsets\":[8,12]}}",
           -1, four, 12);
  expect_refused(ctx, AVM_ERR_FORMAT, "belong to no tensor", "hole between tensors");
  write_st("{\"a\":{\"dtype\":\"F32\",\"shape\":[1],\"data_offsets\":[0,4]}}", -1, four, 16);
  expect_refused(ctx, AVM_ERR_FORMAT, "after the last tensor", "trailing bytes");
  write_st("{\"a\":{\"dtype\":\"F32\",\"shape\":[1],\"data_offsets\":[0,4]},"
           "\"a\":{\"dtype\":\"F32\",\"shape\":[1],\"data_offsets\":[4,8]}}",
           -1, four, 8);
  expect_refused(ctx, AVM_ERR_FORMAT, "appears twice", "duplicate name");
  /* metadata */
  write_st("{\"__metadata__\":{\"k\":1},\"a\":{\"dtype\":\"F32\",\"shape\":[1],\"data_offsets\":[0,4]}}", -1, four,
           4);
  expect_refused(ctx, AVM_ERR_FORMAT, "is not a string", "metadata value a number");
  write_st("{\"__metadata__\":[\"k\"],\"a\":{\"dtype\":\"F32\",\"shape\":[1],\"data_offsets\":[0,4]}}", -1, four, 4);
  expect_refused(ctx, AVM_ERR_FORMAT, "\"__metadata__\" is not a JSON object", "metadata an array");
  /* values and size */
  write_st("{\"a\":{\"dtype\":\"F32\",\"shape\":[1],\"data_offsets\":[0,4]}}", -1, bad, 4);
  expect_refused(ctx, AVM_ERR_NUMERIC, "non-finite", "NaN value");
  write_st("{\"a\":{\"dtype\":\"F32\",\"shape\":[1],\"data_offsets\":[0,4]}}", -1, four, 4);
  AvmSafetensors* st = NULL;
  AVM_CHECK_STATUS(avm_st_read(ctx, g_path, 20, &st), AVM_ERR_LIMIT);
  AVM_CHECK(st == NULL);
  unlink(g_path);
  expect_refused(ctx, AVM_ERR_IO, "cannot open", "missing file");
}

int main(void) {
  snprintf(g_path, sizeof g_path, "%s/avm-test-st-%d.safetensors", getenv("TMPDIR") ? getenv("TMPDIR") : "/tmp",
           (int)getpid());
  AvmContext* ctx = avm_context_create();
  test_good_file(ctx);
  test_shipped_weights(ctx);
  test_malformed(ctx);
  unlink(g_path);
  avm_context_destroy(ctx);
  return AVM_TEST_EXIT_CODE();
}
