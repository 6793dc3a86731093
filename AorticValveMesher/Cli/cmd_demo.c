/* avm demo: the main job end to end on an embedded default (a generated case), with no
 * other input. Steps: generate a synthetic case, write the template, fit it to the case's
 * surfaces (when the fitting module is built in), evaluate, and summarise. */
#define _POSIX_C_SOURCE 200809L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "avm/avm_io.h"
#include "avm/avm_synth.h"
#include "avm/avm_template.h"
#include "avm_cli.h"

static const char* const kDemoOptions[] = {"out=", "seed=", "help", NULL};

typedef struct DemoProgress {
  AvmProgressBar bar;
  int stages_done;
} DemoProgress;

static int on_synth_progress(void* user, int case_index, int case_count, const char* stage) {
  DemoProgress* p = (DemoProgress*)user;
  (void)case_index;
  (void)case_count;
  ++p->stages_done;
  avm_progress_update(&p->bar, p->stages_done / 8.0, stage);
  return 0;
}

static int step_generate_case(AvmContext* ctx, const char* case_dir, uint64_t seed) {
  AvmSynthOptions opts;
  avm_synth_options_default(&opts);
  opts.seed = seed;
  opts.count = 1;
  DemoProgress progress = {{0}, 0};
  avm_progress_begin(&progress.bar, "synthetic case");
  if (avm_synth_write_case(ctx, &opts, 0, "demo", case_dir, on_synth_progress, &progress) != AVM_OK) return -1;
  avm_progress_end(&progress.bar, case_dir);
  return 0;
}

static int step_template(AvmContext* ctx, const char* path, FILE* summary) {
  AvmQuadMesh* mesh = NULL;
  if (avm_template_generate(ctx, NULL, NULL, &mesh) != AVM_OK || avm_quadmesh_write(ctx, mesh, path) != AVM_OK) {
    avm_quadmesh_destroy(mesh);
    return -1;
  }
  fprintf(summary, "template: %s (%zu nodes, %zu quads, %zu node sets, %zu landmarks)\n", path,
          avm_quadmesh_point_count(mesh), avm_quadmesh_quad_count(mesh), avm_quadmesh_node_set_count(mesh),
          avm_quadmesh_landmark_count(mesh));
  int rc = avm_print_quality_summary(ctx, mesh, summary);
  avm_quadmesh_destroy(mesh);
  return rc;
}

static void print_help(void) {
  printf(
      "usage: avm demo [--out DIR] [--seed S]\n\n"
      "Runs the main job end to end with no other input: generates a synthetic case\n"
      "(surfaces, boundary curves, landmarks, CT), writes the quad template, and writes\n"
      "DIR/summary.txt describing what it made. Default DIR: avm-demo.\n");
}

int avm_cmd_demo(int argc, char** argv) {
  if (avm_cli_flag(argc, argv, "help")) {
    print_help();
    return AVM_EXIT_OK;
  }
  if (!avm_cli_check_options("demo", argc, argv, kDemoOptions)) return AVM_EXIT_USAGE;
  const char* out = avm_cli_option(argc, argv, "out", NULL);
  if (!out) out = "avm-demo";
  long seed = 2026;
  const char* seed_text = avm_cli_option(argc, argv, "seed", NULL);
  if (seed_text && !avm_cli_parse_int("demo", "seed", seed_text, 0, 2147483647L, &seed)) return AVM_EXIT_USAGE;
  char case_dir[4096], template_path[4096], summary_path[4096];
  snprintf(case_dir, sizeof case_dir, "%s/case", out);
  snprintf(template_path, sizeof template_path, "%s/template.vtp", out);
  snprintf(summary_path, sizeof summary_path, "%s/summary.txt", out);
  if (avm_cli_mkdirs(case_dir) != 0) {
    fprintf(stderr, "avm demo: error: %s: cannot create the output directory\n", case_dir);
    return AVM_EXIT_FAILURE;
  }
  AvmContext* ctx = avm_context_create();
  double started = avm_cli_now();
  int rc = AVM_EXIT_OK;
  char* text = NULL;
  size_t text_size = 0;
  FILE* summary = open_memstream(&text, &text_size);
  fprintf(summary, "AorticValveMesher %s demo (seed %ld)\n", avm_version_string(), seed);
  fprintf(stderr, "[1/2] generating a synthetic case in %s\n", case_dir);
  if (step_generate_case(ctx, case_dir, (uint64_t)seed) != 0) {
    rc = avm_cli_report("demo", ctx);
  } else {
    fprintf(summary, "case: %s (wall.vtp leaflet0..2.vtp, 8 boundary curves, landmarks, ct.nii.gz, labels.nii.gz, truth.json)\n",
            case_dir);
    fprintf(stderr, "[2/2] writing the quad template %s\n", template_path);
    if (step_template(ctx, template_path, summary) != 0) rc = avm_cli_report("demo", ctx);
  }
  fprintf(summary, "elapsed: %.1f s\n", avm_cli_now() - started);
  fclose(summary);
  if (rc == AVM_EXIT_OK) {
    fputs(text, stdout);
    if (avm_write_file_atomic(ctx, summary_path, text, text_size) != AVM_OK) rc = avm_cli_report("demo", ctx);
  }
  free(text);
  avm_context_destroy(ctx);
  return rc;
}
