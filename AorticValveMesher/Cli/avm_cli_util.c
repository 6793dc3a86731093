/* Shared helpers of the avm command-line tool. */
#define _POSIX_C_SOURCE 200809L
#include "avm_cli.h"

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

int avm_cli_report(const char* command, const AvmContext* ctx) {
  if (avm_context_status(ctx) == AVM_ERR_LIMIT)
    fprintf(stderr, "avm %s: error: %s; the avm tools raise these limits with the environment variables "
            "AVM_MAX_IMAGE_VOXELS, AVM_MAX_IMAGE_DIMENSION, AVM_MAX_MESH_POINTS, AVM_MAX_MESH_CELLS, "
            "AVM_MAX_POLYLINE_POINTS\n", command, avm_context_message(ctx));
  else
    fprintf(stderr, "avm %s: error: %s\n", command, avm_context_message(ctx));
  return AVM_EXIT_FAILURE;
}

/* One limit from the environment: unset or empty keeps *value; anything but a positive
 * integer ends the process with a usage error (a typo must not silently keep the default). */
static void limit_from_env(const char* name, uint64_t max, uint64_t* value) {
  const char* text = getenv(name);
  if (!text || !*text) return;
  char* end = NULL;
  errno = 0;
  unsigned long long v = strtoull(text, &end, 10);
  if (errno || !end || *end || text[0] == '-' || v == 0 || v > max) {
    fprintf(stderr, "avm: error: environment variable %s must be an integer in 1..%llu, got '%s'\n", name,
            (unsigned long long)max, text);
    exit(AVM_EXIT_USAGE);
  }
  *value = (uint64_t)v;
}

AvmContext* avm_cli_context_create(void) {
  AvmContext* ctx = avm_context_create();
  if (!ctx) {
    fprintf(stderr, "avm: error: out of memory\n");
    exit(AVM_EXIT_FAILURE);
  }
  AvmLimits lim = avm_context_limits(ctx);
  uint64_t dim = (uint64_t)lim.max_image_dimension;
  limit_from_env("AVM_MAX_IMAGE_VOXELS", UINT64_MAX / 8, &lim.max_image_voxels);
  limit_from_env("AVM_MAX_IMAGE_DIMENSION", INT32_MAX, &dim);
  limit_from_env("AVM_MAX_MESH_POINTS", INT32_MAX, &lim.max_mesh_points);
  limit_from_env("AVM_MAX_MESH_CELLS", INT32_MAX, &lim.max_mesh_cells);
  limit_from_env("AVM_MAX_POLYLINE_POINTS", INT32_MAX, &lim.max_polyline_points);
  lim.max_image_dimension = (int32_t)dim;
  avm_context_set_limits(ctx, &lim);
  return ctx;
}

int avm_cli_usage_error(const char* command, const char* fmt, ...) {
  va_list args;
  va_start(args, fmt);
  fprintf(stderr, "avm %s: error: ", command);
  vfprintf(stderr, fmt, args);
  fprintf(stderr, " (see 'avm %s --help')\n", command);
  va_end(args);
  return AVM_EXIT_USAGE;
}

static int option_matches(const char* arg, const char* name, const char** inline_value) {
  if (strncmp(arg, "--", 2) != 0) return 0;
  size_t n = strlen(name);
  if (strncmp(arg + 2, name, n) != 0) return 0;
  if (arg[2 + n] == '\0') {
    *inline_value = NULL;
    return 1;
  }
  if (arg[2 + n] == '=') {
    *inline_value = arg + 3 + n;
    return 1;
  }
  return 0;
}

const char* avm_cli_option(int argc, char** argv, const char* name, int* missing_value) {
  if (missing_value) *missing_value = 0;
  for (int i = 1; i < argc; ++i) {
    const char* inline_value;
    if (!option_matches(argv[i], name, &inline_value)) continue;
    if (inline_value) return inline_value;
    if (i + 1 < argc) return argv[i + 1];
    if (missing_value) *missing_value = 1;
    return NULL;
  }
  return NULL;
}

int avm_cli_flag(int argc, char** argv, const char* name) {
  for (int i = 1; i < argc; ++i) {
    const char* inline_value;
    if (option_matches(argv[i], name, &inline_value) && !inline_value) return 1;
  }
  return 0;
}

int avm_cli_check_options(const char* command, int argc, char** argv, const char* const* known) {
  for (int i = 1; i < argc; ++i) {
    if (strncmp(argv[i], "--", 2) != 0) continue;
    int found = 0, takes_value = 0;
    for (const char* const* k = known; *k; ++k) {
      size_t n = strlen(*k);
      int valued = n > 0 && (*k)[n - 1] == '=';
      size_t base = valued ? n - 1 : n;
      if (strncmp(argv[i] + 2, *k, base) == 0 && (argv[i][2 + base] == '\0' || (valued && argv[i][2 + base] == '='))) {
        found = 1;
        takes_value = valued && argv[i][2 + base] == '\0';
        break;
      }
    }
    if (!found) {
      avm_cli_usage_error(command, "unknown option '%s'", argv[i]);
      return 0;
    }
    if (takes_value) {
      if (i + 1 >= argc) {
        avm_cli_usage_error(command, "option '%s' needs a value", argv[i]);
        return 0;
      }
      ++i;
    }
  }
  return 1;
}

int avm_cli_parse_int(const char* command, const char* option, const char* text, long lo, long hi, long* out) {
  char* end = NULL;
  errno = 0;
  long v = strtol(text, &end, 10);
  if (errno || !end || *end || end == text || v < lo || v > hi) {
    avm_cli_usage_error(command, "--%s must be an integer in %ld..%ld, got '%s'", option, lo, hi, text);
    return 0;
  }
  *out = v;
  return 1;
}

int avm_cli_parse_double(const char* command, const char* option, const char* text, double lo, double hi, double* out) {
  char* end = NULL;
  errno = 0;
  double v = strtod(text, &end);
  if (errno || !end || *end || end == text || !isfinite(v) || v < lo || v > hi) {
    avm_cli_usage_error(command, "--%s must be a number in %g..%g, got '%s'", option, lo, hi, text);
    return 0;
  }
  *out = v;
  return 1;
}

double avm_cli_now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

void avm_progress_begin(AvmProgressBar* bar, const char* label) {
  bar->label = label;
  bar->is_tty = isatty(STDERR_FILENO);
  bar->last_decile = -1;
  bar->started = avm_cli_now();
  avm_progress_update(bar, 0.0, "");
}

void avm_progress_update(AvmProgressBar* bar, double fraction, const char* detail) {
  if (fraction < 0) fraction = 0;
  if (fraction > 1) fraction = 1;
  double elapsed = avm_cli_now() - bar->started;
  if (bar->is_tty) {
    char cells[31];
    int filled = (int)(fraction * 30 + 0.5);
    for (int i = 0; i < 30; ++i) cells[i] = i < filled ? '#' : '.';
    cells[30] = '\0';
    fprintf(stderr, "\r%-14s [%s] %3d%% %6.1fs %s\033[K", bar->label, cells, (int)(fraction * 100 + 0.5), elapsed,
            detail ? detail : "");
    fflush(stderr);
    return;
  }
  int decile = (int)(fraction * 10);
  if (decile > bar->last_decile) {
    bar->last_decile = decile;
    fprintf(stderr, "%s: %3d%% (%.1fs) %s\n", bar->label, decile * 10, elapsed, detail ? detail : "");
  }
}

void avm_progress_end(AvmProgressBar* bar, const char* detail) {
  double elapsed = avm_cli_now() - bar->started;
  if (bar->is_tty) fprintf(stderr, "\r\033[K");
  fprintf(stderr, "%s: done in %.1fs %s\n", bar->label, elapsed, detail ? detail : "");
}

int avm_cli_mkdirs(const char* path) {
  char buf[4096];
  size_t n = strlen(path);
  if (n == 0 || n >= sizeof buf) return -1;
  memcpy(buf, path, n + 1);
  for (size_t i = 1; i <= n; ++i) {
    if (buf[i] == '/' || buf[i] == '\0') {
      char saved = buf[i];
      buf[i] = '\0';
      if (mkdir(buf, 0755) != 0 && errno != EEXIST) return -1;
      buf[i] = saved;
    }
  }
  struct stat sb;
  return (stat(path, &sb) == 0 && S_ISDIR(sb.st_mode)) ? 0 : -1;
}

const char* avm_cli_resources_dir(void) {
  const char* env = getenv("AVM_RESOURCES");
  if (env && *env) return env;
  return AVM_RESOURCES_DIR_DEFAULT;
}
