/* AorticValveMesher logic library: context, status codes, limits.
 *
 * Every function of the library that can fail takes an AvmContext* as its first
 * argument and returns an AvmStatus. On failure the context holds a message naming
 * the file (when there is one) and the fault; read it with avm_context_message().
 * The library keeps no global mutable state, never prints and never exits: one
 * context per thread is the rule.
 */
#ifndef AVM_CORE_H
#define AVM_CORE_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define AVM_VERSION_MAJOR 0
#define AVM_VERSION_MINOR 1
#define AVM_VERSION_PATCH 0

#if defined(__GNUC__)
#define AVM_API __attribute__((visibility("default")))
#else
#define AVM_API
#endif

/* Status of a library call. AVM_OK is zero; every other value is a failure class. */
typedef enum AvmStatus {
  AVM_OK = 0,
  AVM_ERR_INVALID_ARGUMENT = 1, /* a caller error: NULL pointer, bad index, bad option */
  AVM_ERR_IO = 2,               /* file missing, unreadable or unwritable */
  AVM_ERR_FORMAT = 3,           /* file content truncated, corrupt or not what was expected */
  AVM_ERR_LIMIT = 4,            /* input exceeds a configured AvmLimits value */
  AVM_ERR_NO_MEMORY = 5,
  AVM_ERR_CANCELLED = 6,        /* a progress callback asked to stop */
  AVM_ERR_NUMERIC = 7,          /* NaN/Inf in data or a solver that diverged */
  AVM_ERR_INTERNAL = 8
} AvmStatus;

/* Upper bounds on what one input may cost; inputs beyond them are refused up front. */
typedef struct AvmLimits {
  uint64_t max_image_voxels;     /* default 512^3 */
  int32_t max_image_dimension;   /* per axis, default 4096 */
  uint64_t max_mesh_points;      /* default 20 million */
  uint64_t max_mesh_cells;       /* default 40 million */
  uint64_t max_polyline_points;  /* default 1 million */
} AvmLimits;

/* Opaque per-thread context: last error and limits. */
typedef struct AvmContext AvmContext;

/* Create a context with default limits; returns NULL only when out of memory. */
AVM_API AvmContext* avm_context_create(void);

/* Destroy a context created by avm_context_create(); NULL is allowed. */
AVM_API void avm_context_destroy(AvmContext* ctx);

/* Message of the last failure on this context ("" when the last call succeeded). */
AVM_API const char* avm_context_message(const AvmContext* ctx);

/* Status of the last failure on this context (AVM_OK when none). */
AVM_API AvmStatus avm_context_status(const AvmContext* ctx);

/* Forget the last failure. */
AVM_API void avm_context_clear(AvmContext* ctx);

/* Record a failure: sets status and a printf-style message; returns status for
 * "return avm_fail(...)" chains. Library code and bridges use it; callers may too. With a NULL
 * context nothing is recorded and status is still returned (the context functions above accept
 * NULL too); the library itself never passes NULL to silence a failure: a call whose failure is
 * expected and handled runs on a scratch context of its own (avm_context_create). */
AVM_API AvmStatus avm_fail(AvmContext* ctx, AvmStatus status, const char* fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;

/* Current limits of the context. */
AVM_API AvmLimits avm_context_limits(const AvmContext* ctx);

/* Replace the limits of the context (e.g. to accept a larger image). */
AVM_API void avm_context_set_limits(AvmContext* ctx, const AvmLimits* limits);

/* Fill limits with the library defaults. */
AVM_API void avm_limits_default(AvmLimits* limits);

/* Write size bytes to path atomically: a temporary file beside it, fsync, then rename, so
 * path is either its old content or the complete new one. */
AVM_API AvmStatus avm_write_file_atomic(AvmContext* ctx, const char* path, const void* data, size_t size);

/* Short constant name of a status ("ok", "io", "format", ...). */
AVM_API const char* avm_status_name(AvmStatus status);

/* Library version as "MAJOR.MINOR.PATCH". */
AVM_API const char* avm_version_string(void);

#ifdef __cplusplus
}
#endif
#endif /* AVM_CORE_H */
