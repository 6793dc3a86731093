/* avm demo: the main job end to end on an embedded default (a generated case), with no
 * other input. Steps: generate a synthetic case, write the template, fit it to the case's
 * surfaces and curves (Algorithm 1), evaluate the fit, export FE meshes and measure. */
#define _POSIX_C_SOURCE 200809L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "avm/avm_evaluate.h"
#include "avm/avm_fit.h"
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

static int on_fit_progress(void* user, const AvmFitProgress* p) {
  AvmProgressBar* bar = (AvmProgressBar*)user;
  char detail[96];
  snprintf(detail, sizeof detail, "stage %d %s", p->stage, p->stage_name);
  avm_progress_update(bar, p->fraction, detail);
  return 0;
}

static int step_fit(AvmContext* ctx, const char* case_dir, const char* template_path, const char* fitted_path,
                    AvmFitTargets** targets, AvmQuadMesh** fitted, FILE* summary) {
  AvmQuadMesh* templ = NULL;
  if (avm_quadmesh_read(ctx, template_path, &templ) != AVM_OK || avm_fit_load_case(ctx, case_dir, targets) != AVM_OK) {
    avm_quadmesh_destroy(templ);
    return -1;
  }
  AvmProgressBar bar;
  avm_progress_begin(&bar, "fit");
  double started = avm_cli_now();
  AvmStatus st = avm_fit_run(ctx, templ, *targets, NULL, on_fit_progress, &bar, fitted);
  avm_quadmesh_destroy(templ);
  if (st != AVM_OK || avm_quadmesh_write(ctx, *fitted, fitted_path) != AVM_OK) return -1;
  avm_progress_end(&bar, fitted_path);
  fprintf(summary, "fit: %s (Algorithm 1 and the quality stage, %.2f s)\n", fitted_path, avm_cli_now() - started);
  return 0;
}

static int step_evaluate(AvmContext* ctx, const AvmQuadMesh* fitted, const AvmFitTargets* targets, const char* json_path,
                         FILE* summary) {
  AvmEvaluation eval;
  const AvmSurface* surfaces[AVM_COMPONENT_COUNT];
  for (int c = 0; c < AVM_COMPONENT_COUNT; ++c) surfaces[c] = targets->surfaces[c];
  if (avm_evaluate_surfaces(ctx, fitted, surfaces, targets->landmarks, NULL, &eval) != AVM_OK ||
      avm_evaluation_write_json(ctx, &eval, json_path) != AVM_OK)
    return -1;
  fprintf(summary, "fit fidelity against the case's surfaces (%s):\n  %-9s %9s %9s %9s %9s\n", json_path, "region",
          "Chamfer", "HD", "max n->S", "inverted");
  for (int r = 0; r < AVM_REGION_COUNT; ++r) {
    const AvmRegionEval* e = &eval.region[r];
    if (!e->available) continue;
    fprintf(summary, "  %-9s %9.3f %9.3f %9.3f %9zu\n", avm_eval_region_name(r), e->chamfer, e->hausdorff,
            e->pred_to_ref_max, e->inverted_cells);
  }
  fprintf(summary, "  landmark node to annotated point (mm):");
  for (int i = 0; i < AVM_VALVE_LANDMARK_COUNT; ++i)
    if (eval.landmark[i].has_point) fprintf(summary, " %s %.2f", eval.landmark[i].label, eval.landmark[i].error_to_point);
  fprintf(summary, "\n");
  return 0;
}

static void print_help(void) {
  printf(
      "usage: avm demo [--out DIR] [--seed S]\n\n"
      "Runs the main job end to end with no other input: generates a synthetic case\n"
      "(surfaces, boundary curves, landmarks, CT), writes the quad template, fits it to the\n"
      "case (Algorithm 1), evaluates the fit, exports shell and solid FE meshes (.inp, .feb, .vtu),\n"
      "measures the valve and writes DIR/summary.txt. Default DIR: avm-demo.\n");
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
  char case_dir[4096], template_path[4096], summary_path[4096], fitted_path[4096], eval_path[4096];
  snprintf(case_dir, sizeof case_dir, "%s/case", out);
  snprintf(template_path, sizeof template_path, "%s/template.vtp", out);
  snprintf(summary_path, sizeof summary_path, "%s/summary.txt", out);
  snprintf(fitted_path, sizeof fitted_path, "%s/fitted.vtp", out);
  snprintf(eval_path, sizeof eval_path, "%s/evaluation.json", out);
  if (avm_cli_mkdirs(case_dir) != 0) {
    fprintf(stderr, "avm demo: error: %s: cannot create the output directory\n", case_dir);
    return AVM_EXIT_FAILURE;
  }
  AvmContext* ctx = avm_cli_context_create();
  double started = avm_cli_now();
  int rc = AVM_EXIT_OK;
  char* text = NULL;
  size_t text_size = 0;
  FILE* summary = open_memstream(&text, &text_size);
  AvmFitTargets* targets = NULL;
  AvmQuadMesh* fitted = NULL;
  fprintf(summary, "AorticValveMesher %s demo (seed %ld)\n", avm_version_string(), seed);
  fprintf(stderr, "[1/5] generating a synthetic case in %s\n", case_dir);
  int failed = step_generate_case(ctx, case_dir, (uint64_t)seed) != 0;
  if (!failed) {
    fprintf(summary, "case: %s (wall.vtp leaflet0..2.vtp, 8 boundary curves, landmarks, ct.nii.gz, labels.nii.gz, truth.json)\n",
            case_dir);
    fprintf(stderr, "[2/5] writing the quad template %s\n", template_path);
    failed = step_template(ctx, template_path, summary) != 0;
  }
  if (!failed) {
    fprintf(stderr, "[3/5] fitting the template to the case (Algorithm 1)\n");
    failed = step_fit(ctx, case_dir, template_path, fitted_path, &targets, &fitted, summary) != 0;
  }
  if (!failed) {
    fprintf(stderr, "[4/5] evaluating the fit\n");
    failed = step_evaluate(ctx, fitted, targets, eval_path, summary) != 0;
  }
  if (!failed) { /* the networks, when a model ships (demo_infer_step.c) */
    fprintf(stderr, "[+] CT -> localiser -> crop -> UNet-Disp -> mesh, evaluated against the fit\n");
    failed = avm_demo_infer_step(ctx, case_dir, template_path, fitted, out, summary) != 0;
  }
  if (!failed) { /* last, as the issue asks: what an FE engineer takes away */
    fprintf(stderr, "[5/5] exporting FE meshes (.inp, .feb, .vtu) and measuring the valve\n");
    failed = avm_demo_fe_and_measure(ctx, fitted, out, summary) != 0;
  }
  if (failed) rc = avm_cli_report("demo", ctx);
  avm_fit_targets_destroy(targets);
  avm_quadmesh_destroy(fitted);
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
