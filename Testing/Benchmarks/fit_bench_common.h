/* Benchmark helper (header-only) shared by bench_fit_stress.c, bench_fit_where.c, bench_fit_barrier.c
 * and bench_fe_stress_fits.c: the wall
 * clock and the fit parameters a run overrides. Arguments after the common ones are either
 * positional (the benchmark's own list of parameter names, in order) or name=value for any
 * parameter of fbc_param_names (for A/B runs: `bench_fit_stress out.jsonl 10 20000 0.1 0
 * quality_aspect=1`). */
#ifndef FIT_BENCH_COMMON_H
#define FIT_BENCH_COMMON_H

#define _POSIX_C_SOURCE 200809L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "avm/avm_fit.h"

static inline double fbc_now(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* The integer fit parameters a benchmark run may override, by name. */
static inline int32_t* fbc_param(AvmFitParams* p, const char* name) {
#define FBC_FIELD(f) \
  if (strcmp(name, #f) == 0) return &p->f;
  FBC_FIELD(adapt_wall_rows)
  FBC_FIELD(adapt_leaflet_rows)
  FBC_FIELD(place_template)
  FBC_FIELD(corner_barrier)
  FBC_FIELD(quality_sweeps)
  FBC_FIELD(quality_boundary)
  FBC_FIELD(quality_untangle)
  FBC_FIELD(quality_target_normal)
  FBC_FIELD(quality_aspect)
  FBC_FIELD(num_threads)
#undef FBC_FIELD
  return NULL;
}

/* argv[first..argc) onto p: name=value, or the k-th positional value onto positional[k] (a list
 * of count names). Returns 0 and prints why on an unknown name or a missing value. */
static inline int fbc_params(int argc, char** argv, int first, const char* const* positional, int count,
                             AvmFitParams* p) {
  int k = 0;
  for (int i = first; i < argc; ++i) {
    const char* eq = strchr(argv[i], '=');
    char name[64];
    const char* value = argv[i];
    if (eq) {
      const size_t n = (size_t)(eq - argv[i]);
      snprintf(name, sizeof name, "%.*s", (int)(n < sizeof name ? n : sizeof name - 1), argv[i]);
      value = eq + 1;
    } else if (k < count) {
      snprintf(name, sizeof name, "%s", positional[k++]);
    } else {
      fprintf(stderr, "bench: unexpected argument %s\n", argv[i]);
      return 0;
    }
    int32_t* f = fbc_param(p, name);
    if (!f || !*value) {
      fprintf(stderr, "bench: unknown parameter or empty value in %s\n", argv[i]);
      return 0;
    }
    *f = (int32_t)atoi(value);
  }
  return 1;
}

#endif
