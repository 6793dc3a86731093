/* Context, status and limits. */
#include "avm_internal.h"

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

void avm_limits_default(AvmLimits* limits) {
  if (!limits) return;
  limits->max_image_voxels = (uint64_t)512 * 512 * 512;
  limits->max_image_dimension = 4096;
  limits->max_mesh_points = 20000000u;
  limits->max_mesh_cells = 40000000u;
  limits->max_polyline_points = 1000000u;
}

AvmContext* avm_context_create(void) {
  AvmContext* ctx = (AvmContext*)calloc(1, sizeof(AvmContext));
  if (!ctx) return NULL;
  avm_limits_default(&ctx->limits);
  return ctx;
}

void avm_context_destroy(AvmContext* ctx) { free(ctx); }

const char* avm_context_message(const AvmContext* ctx) { return ctx ? ctx->message : "no context"; }

AvmStatus avm_context_status(const AvmContext* ctx) { return ctx ? ctx->status : AVM_ERR_INVALID_ARGUMENT; }

void avm_context_clear(AvmContext* ctx) {
  if (!ctx) return;
  ctx->status = AVM_OK;
  ctx->message[0] = '\0';
}

AvmStatus avm_fail(AvmContext* ctx, AvmStatus status, const char* fmt, ...) {
  if (!ctx) return status;
  ctx->status = status;
  va_list args;
  va_start(args, fmt);
  vsnprintf(ctx->message, sizeof ctx->message, fmt, args);
  va_end(args);
  return status;
}

AvmLimits avm_context_limits(const AvmContext* ctx) {
  AvmLimits limits;
  if (ctx) return ctx->limits;
  avm_limits_default(&limits);
  return limits;
}

void avm_context_set_limits(AvmContext* ctx, const AvmLimits* limits) {
  if (ctx && limits) ctx->limits = *limits;
}

const char* avm_status_name(AvmStatus status) {
  switch (status) {
    case AVM_OK: return "ok";
    case AVM_ERR_INVALID_ARGUMENT: return "invalid argument";
    case AVM_ERR_IO: return "io";
    case AVM_ERR_FORMAT: return "format";
    case AVM_ERR_LIMIT: return "limit";
    case AVM_ERR_NO_MEMORY: return "no memory";
    case AVM_ERR_CANCELLED: return "cancelled";
    case AVM_ERR_NUMERIC: return "numeric";
    case AVM_ERR_INTERNAL: return "internal";
  }
  return "unknown";
}

#define AVM_STR2(x) #x
#define AVM_STR(x) AVM_STR2(x)
const char* avm_version_string(void) {
  return AVM_STR(AVM_VERSION_MAJOR) "." AVM_STR(AVM_VERSION_MINOR) "." AVM_STR(AVM_VERSION_PATCH);
}
