/* Strict safetensors reader for float32 tensors (format and checks in avm_safetensors.h). */
#include "avm_safetensors.h"

#include <cjson/cJSON.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "avm_internal.h"

typedef struct AvmStTensor {
  char* name;
  int ndim;
  int64_t dims[AVM_ST_MAX_DIMS];
  uint64_t begin, end;
  float* data;
} AvmStTensor;

struct AvmSafetensors {
  char* path;
  size_t count;
  AvmStTensor* t;
  cJSON* meta; /* the "__metadata__" object (detached), or NULL */
};

void avm_st_destroy(AvmSafetensors* st) {
  if (!st) return;
  for (size_t i = 0; i < st->count; ++i) {
    free(st->t[i].name);
    free(st->t[i].data);
  }
  free(st->t);
  cJSON_Delete(st->meta);
  free(st->path);
  free(st);
}

size_t avm_st_count(const AvmSafetensors* st) { return st ? st->count : 0; }
const char* avm_st_name(const AvmSafetensors* st, size_t i) { return st && i < st->count ? st->t[i].name : NULL; }

const char* avm_st_metadata(const AvmSafetensors* st, const char* key) {
  const cJSON* v = st && st->meta ? cJSON_GetObjectItemCaseSensitive(st->meta, key) : NULL;
  return cJSON_IsString(v) ? v->valuestring : NULL;
}

/* A JSON number that is an integer in [0, 2^53]. */
static int json_uint(const cJSON* v, uint64_t* out) {
  if (!cJSON_IsNumber(v) || !(v->valuedouble >= 0 && v->valuedouble <= 9007199254740992.0) ||
      v->valuedouble != floor(v->valuedouble))
    return 0;
  *out = (uint64_t)v->valuedouble;
  return 1;
}

static void shape_text(char* buf, size_t cap, int ndim, const int64_t* dims) {
  size_t n = (size_t)snprintf(buf, cap, "[");
  for (int i = 0; i < ndim && n < cap; ++i) n += (size_t)snprintf(buf + n, cap - n, "%s%lld", i ? "," : "", (long long)dims[i]);
  if (n < cap) snprintf(buf + n, cap - n, "]");
}

/* 1..max characters of printable ASCII (so messages may quote it). */
static int printable(const char* s, size_t max) {
  size_t n = 0;
  for (; s[n]; ++n)
    if (n >= max || (unsigned char)s[n] < 0x20 || (unsigned char)s[n] > 0x7e) return 0;
  return n > 0;
}

/* One header entry -> t (name, shape, offsets; data not yet read). */
static AvmStatus parse_entry(AvmContext* ctx, const char* path, const cJSON* e, uint64_t data_len, AvmStTensor* t) {
  const char* name = e->string;
  if (!printable(name, 255))
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: a tensor name is empty, not printable ASCII or over 255 characters", path);
  if (!cJSON_IsObject(e)) return avm_fail(ctx, AVM_ERR_FORMAT, "%s: tensor \"%s\" is not a JSON object", path, name);
  const cJSON* dtype = cJSON_GetObjectItemCaseSensitive(e, "dtype");
  const cJSON* shape = cJSON_GetObjectItemCaseSensitive(e, "shape");
  const cJSON* offs = cJSON_GetObjectItemCaseSensitive(e, "data_offsets");
  if (!cJSON_IsString(dtype))
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: tensor \"%s\" has no \"dtype\" string", path, name);
  if (strcmp(dtype->valuestring, "F32") != 0 && !printable(dtype->valuestring, 16))
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: tensor \"%s\" has an unreadable dtype, only F32 (float32) is supported",
                    path, name);
  if (strcmp(dtype->valuestring, "F32") != 0)
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: tensor \"%s\" has dtype %s, only F32 (float32) is supported", path,
                    name, dtype->valuestring);
  if (!cJSON_IsArray(shape) || cJSON_GetArraySize(shape) > AVM_ST_MAX_DIMS)
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: tensor \"%s\": \"shape\" is not an array of at most %d integers", path,
                    name, AVM_ST_MAX_DIMS);
  uint64_t count = 1;
  t->ndim = 0;
  for (const cJSON* d = shape->child; d; d = d->next) {
    uint64_t v = 0;
    if (!json_uint(d, &v) || v > ((uint64_t)1 << 40))
      return avm_fail(ctx, AVM_ERR_FORMAT, "%s: tensor \"%s\": shape entry is not a non-negative integer", path, name);
    t->dims[t->ndim++] = (int64_t)v;
    if (v && count > ((uint64_t)1 << 50) / v)
      return avm_fail(ctx, AVM_ERR_FORMAT, "%s: tensor \"%s\": shape too large", path, name);
    count *= v;
  }
  uint64_t b = 0, en = 0;
  if (!cJSON_IsArray(offs) || cJSON_GetArraySize(offs) != 2 || !json_uint(offs->child, &b) ||
      !json_uint(offs->child->next, &en))
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: tensor \"%s\": \"data_offsets\" is not two non-negative integers", path,
                    name);
  if (en < b || en > data_len)
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: tensor \"%s\": data_offsets [%llu, %llu] outside the %llu data bytes "
                    "(truncated file or bad offsets)", path, name, (unsigned long long)b, (unsigned long long)en,
                    (unsigned long long)data_len);
  if (en - b != 4 * count)
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: tensor \"%s\": data_offsets span %llu bytes but the shape needs %llu "
                    "(4 x %llu floats)", path, name, (unsigned long long)(en - b), (unsigned long long)(4 * count),
                    (unsigned long long)count);
  t->begin = b;
  t->end = en;
  if (!(t->name = malloc(strlen(name) + 1))) return avm_fail(ctx, AVM_ERR_NO_MEMORY, "%s: out of memory", path);
  memcpy(t->name, name, strlen(name) + 1);
  return AVM_OK;
}

static int by_begin(const void* a, const void* b) {
  const AvmStTensor *x = a, *y = b;
  return x->begin < y->begin ? -1 : (x->begin > y->begin ? 1 : (x->end < y->end ? -1 : x->end > y->end));
}

static int by_name(const void* a, const void* b) { return strcmp(((const AvmStTensor*)a)->name, ((const AvmStTensor*)b)->name); }

/* Tensors tile the data exactly: sorted by offset, each starts where the previous ended. */
static AvmStatus check_tiling(AvmContext* ctx, const char* path, AvmSafetensors* st, uint64_t data_len) {
  qsort(st->t, st->count, sizeof *st->t, by_begin);
  uint64_t at = 0;
  for (size_t i = 0; i < st->count; ++i) {
    const AvmStTensor* t = &st->t[i];
    if (t->begin < at)
      return avm_fail(ctx, AVM_ERR_FORMAT, "%s: tensor \"%s\" overlaps the data of tensor \"%s\"", path, t->name,
                      st->t[i - 1].name);
    if (t->begin > at)
      return avm_fail(ctx, AVM_ERR_FORMAT, "%s: data bytes %llu..%llu belong to no tensor (a hole in the data)", path,
                      (unsigned long long)at, (unsigned long long)t->begin);
    at = t->end;
  }
  if (at != data_len)
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: %llu data bytes after the last tensor (a hole or trailing garbage)", path,
                    (unsigned long long)(data_len - at));
  return AVM_OK;
}

static AvmStatus parse(AvmContext* ctx, const char* path, const char* raw, size_t size, AvmSafetensors* st) {
  if (size < 8) return avm_fail(ctx, AVM_ERR_FORMAT, "%s: %zu bytes, too short for a safetensors file", path, size);
  uint64_t n = 0;
  for (int i = 7; i >= 0; --i) n = (n << 8) | (unsigned char)raw[i];
  if (n < 2 || n > size - 8)
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: header length %llu does not fit the %zu-byte file (not safetensors, or "
                    "truncated)", path, (unsigned long long)n, size);
  cJSON* j = cJSON_ParseWithLength(raw + 8, (size_t)n);
  if (!cJSON_IsObject(j)) {
    cJSON_Delete(j);
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: the safetensors header is not a JSON object", path);
  }
  uint64_t data_len = size - 8 - n;
  size_t cap = (size_t)cJSON_GetArraySize(j);
  AvmStatus s = AVM_OK;
  if (!(st->t = calloc(cap ? cap : 1, sizeof *st->t))) s = avm_fail(ctx, AVM_ERR_NO_MEMORY, "%s: out of memory", path);
  for (cJSON* e = j->child; s == AVM_OK && e; e = e->next) {
    if (strcmp(e->string, "__metadata__") == 0) {
      for (const cJSON* m = e->child; s == AVM_OK && m && cJSON_IsObject(e); m = m->next)
        if (!cJSON_IsString(m))
          s = avm_fail(ctx, AVM_ERR_FORMAT, "%s: a \"__metadata__\" entry (%s) is not a string", path,
                       printable(m->string, 64) ? m->string : "unprintable key");
      if (s == AVM_OK && !cJSON_IsObject(e))
        s = avm_fail(ctx, AVM_ERR_FORMAT, "%s: \"__metadata__\" is not a JSON object", path);
      continue;
    }
    for (size_t i = 0; s == AVM_OK && i < st->count; ++i)
      if (strcmp(st->t[i].name, e->string) == 0)
        s = avm_fail(ctx, AVM_ERR_FORMAT, "%s: tensor \"%s\" appears twice in the header", path, e->string);
    if (s == AVM_OK && (s = parse_entry(ctx, path, e, data_len, &st->t[st->count])) == AVM_OK) st->count++;
  }
  if (s == AVM_OK) {
    st->meta = cJSON_DetachItemFromObjectCaseSensitive(j, "__metadata__");
    s = check_tiling(ctx, path, st, data_len);
  }
  cJSON_Delete(j);
  const char* data = raw + 8 + n;
  for (size_t i = 0; s == AVM_OK && i < st->count; ++i) {
    AvmStTensor* t = &st->t[i];
    size_t bytes = (size_t)(t->end - t->begin);
    if (!(t->data = malloc(bytes ? bytes : 1))) s = avm_fail(ctx, AVM_ERR_NO_MEMORY, "%s: out of memory", path);
    else memcpy(t->data, data + t->begin, bytes); /* little-endian host (x86-64, arm64) */
    for (size_t k = 0; s == AVM_OK && k < bytes / 4; ++k)
      if (!isfinite(t->data[k]))
        s = avm_fail(ctx, AVM_ERR_NUMERIC, "%s: tensor \"%s\" holds a non-finite value (NaN or Inf)", path, t->name);
  }
  if (s == AVM_OK) qsort(st->t, st->count, sizeof *st->t, by_name);
  return s;
}

AvmStatus avm_st_read(AvmContext* ctx, const char* path, size_t max_bytes, AvmSafetensors** out) {
  if (!path || !out) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "safetensors: NULL argument");
  *out = NULL;
  char* raw = NULL;
  size_t size = 0;
  AvmStatus s = avm_read_file(ctx, path, max_bytes, &raw, &size);
  if (s != AVM_OK) return s;
  AvmSafetensors* st = calloc(1, sizeof *st);
  if (!st || !(st->path = malloc(strlen(path) + 1))) s = avm_fail(ctx, AVM_ERR_NO_MEMORY, "%s: out of memory", path);
  else {
    memcpy(st->path, path, strlen(path) + 1);
    s = parse(ctx, path, raw, size, st);
  }
  free(raw);
  if (s != AVM_OK) {
    avm_st_destroy(st);
    return s;
  }
  *out = st;
  return AVM_OK;
}

AvmStatus avm_st_get(AvmContext* ctx, const AvmSafetensors* st, const char* name, int ndim, const int64_t* dims,
                     const float** data) {
  *data = NULL;
  const AvmStTensor* t = NULL;
  for (size_t i = 0; i < st->count && !t; ++i)
    if (strcmp(st->t[i].name, name) == 0) t = &st->t[i];
  char want[160], got[160];
  shape_text(want, sizeof want, ndim, dims);
  if (!t)
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: no tensor \"%s\" (the model needs it with shape %s)", st->path, name, want);
  int same = t->ndim == ndim;
  for (int i = 0; same && i < ndim; ++i) same = t->dims[i] == dims[i];
  if (!same) {
    shape_text(got, sizeof got, t->ndim, t->dims);
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: tensor \"%s\" has shape %s, the model needs %s", st->path, name, got, want);
  }
  *data = t->data;
  return AVM_OK;
}
