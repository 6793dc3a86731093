/* Benchmark helper shared by bench_fit_stress.c, bench_fit_where.c, bench_fit_barrier.c and
 * bench_fe_stress_fits.c: the wall clock, the fit parameters a run overrides, and (in
 * fit_bench_common.c) the command line and case loop they all have. Arguments after the common
 * ones are either positional (the benchmark's own list of parameter names, in order) or name=value
 * for any parameter of fbc_param (for A/B runs: `bench_fit_stress out.jsonl 10 20000 0.1 0
 * quality_aspect=1`). */
#ifndef FIT_BENCH_COMMON_H
#define FIT_BENCH_COMMON_H

#define _POSIX_C_SOURCE 200809L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "avm/avm_fit.h"
#include "fit_stress_cases.h"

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

/* One benchmark's command line: NAME OUT [cases_per_family] [triangles] [noise_mm] [first]
 * [positional parameters] [name=value ...]. */
typedef struct FbcSpec {
  const char* name;                 /* program name, in its messages */
  const char* usage;                /* the whole usage line, printed when OUT is missing */
  int default_cases;                /* cases per family when not given */
  double default_noise_mm;          /* target noise when not given */
  const char* const* positional;    /* parameter names taken positionally after `first` */
  int positional_count;
  int out_is_folder;                /* OUT is a folder the benchmark writes into; lines go to stdout */
} FbcSpec;

/* One stress case, as the loop hands it to the benchmark. */
typedef struct FbcCase {
  AvmContext* ctx;
  const AvmQuadMesh* templ;         /* the default template */
  const AvmFitTargets* targets;     /* NULL when fsc_make could not make the case (ctx says why) */
  FscInfo info;
  int family, index, triangles;
  double noise_mm;
  const AvmFitParams* params;       /* the defaults with the run's overrides */
  FILE* out;                        /* OUT opened for writing, or stdout with out_is_folder */
  const char* out_path;             /* OUT as given */
  void* user;
} FbcCase;

/* Parses the command line by spec, makes the default template and calls run_case on cases
 * first..first+count-1 of family 1 then 2 each; the loop destroys each case's targets after it.
 * Returns main's exit code: 2 on a bad command line, 1 when OUT cannot be written or the
 * template cannot be made (both said on stderr), else 0. */
int fbc_main(int argc, char** argv, const FbcSpec* spec, void (*run_case)(const FbcCase* cs), void* user);

#endif
