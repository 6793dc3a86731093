/* avm synth: generate a synthetic cohort (or regenerate one case of it). */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "avm/avm_synth.h"
#include "avm_cli.h"

static const char* const kSynthOptions[] = {"out=", "count=", "seed=", "noise=", "triangles=", "case=", "family=", "mesher=", "no-ct", "help", NULL};

static void print_help(void) {
  printf(
      "usage: avm synth --out DIR [--count N] [--seed S] [--noise MM] [--triangles N] [--family 1|2]\n"
      "                 [--mesher auto|delaunay|segmentation] [--no-ct] [--case I]\n"
      "\n"
      "Generates a synthetic cohort of aortic valves in DIR: DIR/case_0000 ... each with\n"
      "  wall.vtp leaflet0.vtp leaflet1.vtp leaflet2.vtp     irregular triangle surfaces (LPS mm)\n"
      "  leaflet{0,1,2}_{attachment,free_edge}.mrk.json       boundary curves (Slicer markups)\n"
      "  wall_inflow.mrk.json wall_outflow.mrk.json           wall rims (closed curves)\n"
      "  landmarks.mrk.json                                   H0 H1 H2 C01 C12 C20\n"
      "  ct.nii.gz labels.nii.gz                              CT phantom (int16 HU) and labels (uint8)\n"
      "  truth.json                                           every parameter and derived measure\n"
      "and DIR/cohort.json (seed, options, train/val/test lists) and DIR/manifest.csv.\n"
      "The same seed gives byte-identical files; case i depends only on (seed, i).\n"
      "\n"
      "options:\n"
      "  --out DIR        output directory (created when missing)          required\n"
      "  --count N        number of cases, 1..100000                       default 172\n"
      "  --seed S         cohort seed, 0..9007199254740991                 default 1\n"
      "  --noise MM       surface noise SD in mm, 0..2                     default 0.2\n"
      "  --triangles N    about N triangles over the 4 surfaces, 2000..4000000  default 100000\n"
      "  --no-ct          skip ct.nii.gz and labels.nii.gz (much faster, smaller)\n"
      "  --case I         regenerate only case I (0..N-1) of the cohort; no cohort files\n"
      "  --family F       1: the parametric valve the shipped models were trained on (default;\n"
      "                   byte-identical files); 2: a valve built differently (lofted Fourier root,\n"
      "                   lofted leaflets, wider ranges: annulus 18-30 mm, hinge-to-rim 0-10 mm, ...)\n"
      "  --mesher M       target surfaces from: delaunay (irregular Delaunay triangulations) or\n"
      "                   segmentation (label map -> flying edges -> smoothing -> decimation);\n"
      "                   auto (default): family 1 delaunay, family 2 chosen per case\n"
      "\n"
      "Splits follow the paper's 121/19/32 of 172 in proportion, assigned by a seeded shuffle.\n"
      "Exit codes: 0 done, 1 generation or writing failed, 2 bad command line.\n");
}

typedef struct SynthProgress {
  AvmProgressBar bar;
} SynthProgress;

/* Fraction of a case done when a stage starts (the CT dominates the time). */
static double stage_fraction(const char* stage) {
  if (strcmp(stage, "curves") == 0) return 0.25;
  if (strcmp(stage, "landmarks") == 0) return 0.3;
  if (strcmp(stage, "ct") == 0) return 0.35;
  if (strcmp(stage, "truth") == 0) return 0.95;
  return 0.0;
}

static int on_progress(void* user, int case_index, int case_count, const char* stage) {
  SynthProgress* p = (SynthProgress*)user;
  char detail[64];
  if (case_index >= case_count) {
    snprintf(detail, sizeof detail, "%s", stage);
    avm_progress_update(&p->bar, 1.0, detail);
    return 0;
  }
  snprintf(detail, sizeof detail, "case %d/%d %s", case_index + 1, case_count, stage);
  avm_progress_update(&p->bar, (case_index + stage_fraction(stage)) / case_count, detail);
  return 0;
}

typedef struct SynthArgs {
  const char* out;
  AvmSynthOptions options;
  long single_case; /* -1: the whole cohort */
} SynthArgs;

/* Parse one optional numeric option; 0 on a usage error (already reported). */
static int parse_long_option(int argc, char** argv, const char* name, long lo, long hi, long* value) {
  int missing = 0;
  const char* text = avm_cli_option(argc, argv, name, &missing);
  if (missing) {
    avm_cli_usage_error("synth", "option '--%s' needs a value", name);
    return 0;
  }
  return !text || avm_cli_parse_int("synth", name, text, lo, hi, value);
}

/* Non-zero when arg is "--name" for a valued option of kSynthOptions (its value follows). */
static int takes_separate_value(const char* arg) {
  if (strncmp(arg, "--", 2) != 0 || strchr(arg, '=')) return 0;
  for (const char* const* k = kSynthOptions; *k; ++k) {
    size_t n = strlen(*k);
    if ((*k)[n - 1] == '=' && strlen(arg + 2) == n - 1 && strncmp(arg + 2, *k, n - 1) == 0) return 1;
  }
  return 0;
}

static int parse_args(int argc, char** argv, SynthArgs* a) {
  if (!avm_cli_check_options("synth", argc, argv, kSynthOptions)) return 0;
  for (int i = 1; i < argc; ++i) {
    if (takes_separate_value(argv[i])) {
      ++i;
    } else if (strncmp(argv[i], "--", 2) != 0) {
      avm_cli_usage_error("synth", "unexpected argument '%s'", argv[i]);
      return 0;
    }
  }
  avm_synth_options_default(&a->options);
  int missing = 0;
  a->out = avm_cli_option(argc, argv, "out", &missing);
  if (!a->out || !*a->out) {
    avm_cli_usage_error("synth", missing ? "option '--out' needs a value" : "--out DIR is required");
    return 0;
  }
  long count = a->options.count, seed = (long)a->options.seed, triangles = a->options.target_triangles;
  a->single_case = -1;
  if (!parse_long_option(argc, argv, "count", 1, 100000, &count) ||
      !parse_long_option(argc, argv, "seed", 0, 9007199254740991L, &seed) ||
      !parse_long_option(argc, argv, "triangles", 2000, 4000000, &triangles) ||
      !parse_long_option(argc, argv, "case", 0, 99999, &a->single_case))
    return 0;
  const char* noise = avm_cli_option(argc, argv, "noise", &missing);
  if (missing) {
    avm_cli_usage_error("synth", "option '--noise' needs a value");
    return 0;
  }
  if (noise && !avm_cli_parse_double("synth", "noise", noise, 0.0, 2.0, &a->options.surface_noise_mm)) return 0;
  if (a->single_case >= count) {
    avm_cli_usage_error("synth", "--case %ld is not below --count %ld", a->single_case, count);
    return 0;
  }
  a->options.count = (int)count;
  a->options.seed = (uint64_t)seed;
  a->options.target_triangles = (int)triangles;
  a->options.write_ct = !avm_cli_flag(argc, argv, "no-ct");
  long family = 1;
  if (!parse_long_option(argc, argv, "family", 1, 2, &family)) return 0;
  a->options.family = (int)family;
  const char* mesher = avm_cli_option(argc, argv, "mesher", &missing);
  if (missing) {
    avm_cli_usage_error("synth", "option '--mesher' needs a value");
    return 0;
  }
  if (mesher) {
    int found = -1;
    for (int m = AVM_SYNTH_MESHER_AUTO; m <= AVM_SYNTH_MESHER_SEGMENTATION; ++m)
      if (strcmp(mesher, avm_synth_mesher_name(m)) == 0) found = m;
    if (found < 0) {
      avm_cli_usage_error("synth", "--mesher '%s' is not auto, delaunay or segmentation", mesher);
      return 0;
    }
    a->options.mesher = found;
  }
  return 1;
}

/* Regenerate case I alone: the split comes from the cohort's shuffle, so it matches a full run. */
static AvmStatus run_single_case(AvmContext* ctx, const SynthArgs* a, SynthProgress* progress) {
  int* split = (int*)malloc(sizeof(int) * (size_t)a->options.count);
  if (!split) return avm_fail(ctx, AVM_ERR_NO_MEMORY, "out of memory");
  AvmStatus st = avm_synth_assign_splits(ctx, a->options.seed, a->options.count, split);
  char name[32], dir[4096];
  avm_synth_case_name((int)a->single_case, name, sizeof name);
  int n = snprintf(dir, sizeof dir, "%s/%s", a->out, name);
  if (st == AVM_OK && (n < 0 || (size_t)n >= sizeof dir))
    st = avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "%s: output path too long", a->out);
  if (st == AVM_OK)
    st = avm_synth_write_case(ctx, &a->options, (int)a->single_case, avm_synth_split_name(split[a->single_case]), dir,
                              on_progress, progress);
  free(split);
  return st;
}

int avm_cmd_synth(int argc, char** argv) {
  if (avm_cli_flag(argc, argv, "help")) {
    print_help();
    return AVM_EXIT_OK;
  }
  SynthArgs args;
  if (!parse_args(argc, argv, &args)) return AVM_EXIT_USAGE;
  AvmContext* ctx = avm_cli_context_create();
  if (!ctx) {
    fprintf(stderr, "avm synth: error: out of memory\n");
    return AVM_EXIT_FAILURE;
  }
  SynthProgress progress;
  avm_progress_begin(&progress.bar, "avm synth");
  AvmStatus st = args.single_case >= 0 ? run_single_case(ctx, &args, &progress)
                                       : avm_synth_cohort(ctx, &args.options, args.out, on_progress, &progress);
  int rc = AVM_EXIT_OK;
  if (st != AVM_OK) {
    if (progress.bar.is_tty) fputc('\n', stderr);
    rc = avm_cli_report("synth", ctx);
  } else {
    char detail[4200];
    snprintf(detail, sizeof detail, "%s", args.out);
    avm_progress_end(&progress.bar, detail);
  }
  avm_context_destroy(ctx);
  return rc;
}
