/* avm fit: fit the quad template onto one case (Algorithm 1), write the fitted mesh, a
 * JSON-lines progress log and a progress bar. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "avm/avm_fit.h"
#include "avm/avm_io.h"
#include "avm/avm_markups.h"
#include "avm/avm_template.h"
#include "avm_cli.h"
#include "slicer_fit_xml.h"

static const char* const kFitOptions[] = {"case=", "template=", "out=", "log=", "wall=", "leaflet0=", "leaflet1=",
                                          "leaflet2=", "curves-dir=", "landmarks=", "quiet", "help", NULL};

static void print_help(void) {
  printf(
      "usage: avm fit --case DIR --out mesh.vtp [options]\n\n"
      "Fits the structured quad template onto a patient's four surfaces, boundary curves and\n"
      "(optional) landmarks with the five stages of Algorithm 1 (affine, smoothing,\n"
      "boundary-constrained optimisation, interior relaxation, projection) and a quality\n"
      "stage that untangles and smooths corners without ever making a valid one invalid.\n\n"
      "  --case DIR        case folder: wall.vtp leaflet{0,1,2}.vtp, <curve>.mrk.json for\n"
      "                    wall_inflow wall_outflow leaflet{k}_attachment leaflet{k}_free_edge,\n"
      "                    landmarks.mrk.json (optional)\n"
      "  --template FILE   quad template (default Resources/Templates/avm_template_default.vtp)\n"
      "  --out FILE        fitted mesh (.vtp/.vtk/.vtu), arrays kept\n"
      "  --log FILE        JSON lines: stage, iteration, cost terms, elapsed seconds (and the\n"
      "                    corner counts where a stage opens and closes); last, the fitted\n"
      "                    mesh's quality against the FE-surface guarantees\n"
      "  --wall F --leaflet0 F --leaflet1 F --leaflet2 F   surfaces instead of (or over) the case's\n"
      "  --curves-dir D    folder of the eight curve files instead of the case's\n"
      "  --landmarks F     landmarks file instead of the case's\n"
      "  --quiet           no progress bar\n"
      "  --xml             print the 3D Slicer CLI module description (slicer/fit.xml)\n\n"
      "The fitted mesh is checked against the guarantees of a valid FE surface (no inverted\n"
      "or folded quad, 99 %% of quads with every angle in [30, 150] degrees, median aspect\n"
      "ratio <= 1.5 per component, interior nodes within 0.01 mm of their surface, boundary\n"
      "nodes within 0.025 mm of their curve); when it does not meet them the mesh is written and a\n"
      "warning on stderr (and the log's last line, \"meets\": false) says which quads fail,\n"
      "where and why, and which of them this valve's proportions or curves put out of the\n"
      "template's reach. Exit codes: 0 written, 1 failed (nothing written), 2 bad command line.\n");
}

typedef struct FitRun {
  FILE* log;
  AvmProgressBar bar;
  int show_bar; /* 1 progress bar, -1 Slicer <filter-progress>, 0 none */
  double started, last_bar;
  long long quality_open, quality_close, quality_unreached; /* stage 6's corner counts (-1: not reported) */
} FitRun;

static int on_progress(void* user, const AvmFitProgress* p) {
  FitRun* r = (FitRun*)user;
  double now = avm_cli_now();
  if (r->log)
    fprintf(r->log,
            "{\"stage\":%d,\"stage_name\":\"%s\",\"iteration\":%d,\"stage_iteration\":%d,\"component\":%d,"
            "\"fraction\":%.4f,\"cost_total\":%.9g,\"cost_chamfer\":%.9g,\"cost_smoothness\":%.9g,"
            "\"cost_flatness\":%.9g,\"cost_aspect\":%.9g,\"cost_angle\":%.9g,\"cost_grading\":%.9g,"
            "\"cost_boundary\":%.9g,"
            "\"mean_distance\":%.9g,\"elapsed\":%.4f",
            p->stage, p->stage_name, p->iteration, p->stage_iteration, p->component, p->fraction, p->cost_total,
            p->cost_chamfer, p->cost_smoothness, p->cost_flatness, p->cost_aspect, p->cost_angle, p->cost_grading,
            p->cost_boundary,
            p->mean_distance, now - r->started);
  if (r->log && p->invalid_corners >= 0) /* a stage's opening or closing report: its corner counts */
    fprintf(r->log,
            ",\"invalid_corners\":%lld,\"corners_lost\":%lld,\"steps_tried\":%lld,\"steps_rejected\":%lld,"
            "\"unreached_nodes\":%lld,\"nodes_pulled_back\":%lld",
            (long long)p->invalid_corners, (long long)p->corners_lost, (long long)p->steps_tried,
            (long long)p->steps_rejected, (long long)p->unreached_nodes, (long long)p->nodes_pulled_back);
  if (r->log) fputs("}\n", r->log);
  if (p->stage == AVM_FIT_STAGE_QUALITY && p->invalid_corners >= 0) {
    if (p->corners_lost < 0)
      r->quality_open = p->invalid_corners;
    else
      r->quality_close = p->invalid_corners, r->quality_unreached = p->unreached_nodes;
  }
  if (r->show_bar < 0 && now - r->last_bar > 0.5) { /* inside 3D Slicer: its progress protocol */
    avm_cli_slicer_progress(p->fraction);
    r->last_bar = now;
  } else if (r->show_bar > 0 && now - r->last_bar > 0.1) {
    char detail[96];
    snprintf(detail, sizeof detail, "stage %d %s", p->stage, p->stage_name);
    avm_progress_update(&r->bar, p->fraction, detail);
    r->last_bar = now;
  }
  return 0;
}

static AvmStatus replace_surface(AvmContext* ctx, AvmFitTargets* t, int c, const char* path) {
  if (!path) return AVM_OK;
  AvmSurface* s = NULL;
  AvmStatus st = avm_surface_read(ctx, path, &s);
  if (st != AVM_OK) return st;
  avm_surface_destroy(t->surfaces[c]);
  t->surfaces[c] = s;
  return AVM_OK;
}

static AvmStatus load_targets(AvmContext* ctx, int argc, char** argv, AvmFitTargets** out) {
  const char* case_dir = avm_cli_option(argc, argv, "case", NULL);
  AvmFitTargets* t = NULL;
  AvmStatus st = AVM_OK;
  if (case_dir) {
    st = avm_fit_load_case(ctx, case_dir, &t);
    if (st != AVM_OK) return st;
  } else {
    t = avm_fit_targets_create(ctx);
    if (!t) return AVM_ERR_NO_MEMORY;
    snprintf(t->source, sizeof t->source, "command line");
  }
  static const char* const surface_options[AVM_COMPONENT_COUNT] = {"wall", "leaflet0", "leaflet1", "leaflet2"};
  for (int c = 0; c < AVM_COMPONENT_COUNT && st == AVM_OK; ++c)
    st = replace_surface(ctx, t, c, avm_cli_option(argc, argv, surface_options[c], NULL));
  const char* curves = avm_cli_option(argc, argv, "curves-dir", NULL);
  for (int i = 0; curves && i < AVM_FIT_CURVE_COUNT && st == AVM_OK; ++i) {
    char path[4096];
    snprintf(path, sizeof path, "%s/%s.mrk.json", curves, avm_fit_curve_name(i));
    AvmPolyline* p = NULL;
    if (access(path, R_OK) != 0)
      st = avm_fail(ctx, AVM_ERR_IO, "%s: missing target curve %s", path, avm_fit_curve_name(i));
    else if ((st = avm_markups_read_curve(ctx, path, &p)) == AVM_OK) {
      avm_polyline_destroy(t->curves[i]);
      t->curves[i] = p;
    }
  }
  const char* lm = avm_cli_option(argc, argv, "landmarks", NULL);
  if (lm && st == AVM_OK) {
    AvmLandmarks* l = NULL;
    st = avm_markups_read_landmarks(ctx, lm, &l);
    if (st == AVM_OK) st = avm_landmarks_require_valve_labels(ctx, lm, l, 1);
    if (st == AVM_OK) {
      avm_landmarks_destroy(t->landmarks);
      t->landmarks = l;
    } else {
      avm_landmarks_destroy(l);
    }
  }
  if (st != AVM_OK) {
    avm_fit_targets_destroy(t);
    return st;
  }
  *out = t;
  return AVM_OK;
}

int avm_cmd_fit(int argc, char** argv) {
  int slicer_exit;
  if (!avm_cli_slicer_args("fit", avm_slicer_xml_fit, kFitOptions, NULL, &argc, &argv, &slicer_exit)) return slicer_exit;
  if (avm_cli_flag(argc, argv, "help")) {
    print_help();
    return AVM_EXIT_OK;
  }
  if (!avm_cli_check_options("fit", argc, argv, kFitOptions)) return AVM_EXIT_USAGE;
  const char* out = avm_cli_option(argc, argv, "out", NULL);
  if (!out) return avm_cli_usage_error("fit", "--out FILE is required (see avm fit --help)");
  if (!avm_cli_option(argc, argv, "case", NULL) &&
      !(avm_cli_option(argc, argv, "wall", NULL) && avm_cli_option(argc, argv, "curves-dir", NULL)))
    return avm_cli_usage_error("fit", "give --case DIR, or --wall/--leaflet0..2 and --curves-dir");
  char template_path[4096];
  const char* templ_opt = avm_cli_option(argc, argv, "template", NULL);
  if (templ_opt)
    snprintf(template_path, sizeof template_path, "%s", templ_opt);
  else
    snprintf(template_path, sizeof template_path, "%s/Templates/avm_template_default.vtp", avm_cli_resources_dir());
  const char* log_path = avm_cli_option(argc, argv, "log", NULL);

  AvmContext* ctx = avm_cli_context_create();
  AvmQuadMesh* templ = NULL;
  AvmFitTargets* targets = NULL;
  AvmQuadMesh* fitted = NULL;
  FitRun run;
  memset(&run, 0, sizeof run);
  run.quality_open = run.quality_close = run.quality_unreached = -1;
  char log_temp[4200] = "";
  int code = AVM_EXIT_FAILURE;
  AvmStatus st;
  if (!templ_opt && access(template_path, R_OK) != 0) /* shipped file absent: the same template, generated */
    st = avm_template_generate(ctx, NULL, NULL, &templ);
  else
    st = avm_quadmesh_read(ctx, template_path, &templ);
  if (st == AVM_OK) st = load_targets(ctx, argc, argv, &targets);
  if (st == AVM_OK && log_path) {
    /* Named like the library's temporary files (.avm-tmp-<pid>-...) so a killed run's leftover
     * is recognisable and never mistaken for a log. */
    const char* slash = strrchr(log_path, '/');
    int dir_len = slash ? (int)(slash - log_path + 1) : 0;
    snprintf(log_temp, sizeof log_temp, "%.*s.avm-tmp-%ld-log-%s", dir_len, log_path, (long)getpid(),
             slash ? slash + 1 : log_path);
    run.log = fopen(log_temp, "w");
    if (!run.log) st = avm_fail(ctx, AVM_ERR_IO, "%s: cannot write the progress log", log_path);
  }
  if (st == AVM_OK) {
    run.show_bar = avm_cli_flag(argc, argv, "quiet") ? 0 : avm_cli_slicer_mode() ? -1 : 1;
    run.started = avm_cli_now();
    if (run.show_bar > 0) avm_progress_begin(&run.bar, "fit");
    st = avm_fit_run(ctx, templ, targets, NULL, on_progress, &run, &fitted);
    /* The fit's template checks say "fit: template ..."; name the template file too. */
    if (st != AVM_OK && strncmp(avm_context_message(ctx), "fit: template", 13) == 0) {
      char message[1024];
      snprintf(message, sizeof message, "%s", avm_context_message(ctx) + 5);
      st = avm_fail(ctx, st, "%s: not a usable template: %s", templ_opt ? template_path : "the generated template", message);
    }
    if (run.show_bar > 0) avm_progress_end(&run.bar, st == AVM_OK ? "done" : "failed");
  }
  AvmFitQuality quality;
  memset(&quality, 0, sizeof quality);
  quality.meets = 1;
  if (st == AVM_OK) st = avm_fit_quality_targets(ctx, fitted, targets, &quality);
  AvmFitReach reach; /* what the valve allows the template, for the bars it fails */
  memset(&reach, 0, sizeof reach);
  if (st == AVM_OK && !quality.meets) st = avm_fit_reach(ctx, fitted, targets, &reach);
  if (st == AVM_OK && run.log) {
    fprintf(run.log,
            "{\"quality\":{\"meets\":%s,\"quads\":%zu,\"inverted\":%zu,\"scaled_jacobian_min\":%.6g,\"folded\":%zu,"
            "\"fold_sine_min\":%.6g,\"angle_share\":%.6g,\"aspect_median\":[%.6g,%.6g,%.6g,%.6g],"
            "\"off_surface\":%zu,\"surface_max_mm\":%.6g,\"off_curve\":%zu,\"curve_max_mm\":%.6g,\"issues\":[",
            quality.meets ? "true" : "false", quality.quads, quality.inverted, quality.scaled_jacobian_min,
            quality.folded, quality.fold_sine_min, quality.angle_share, quality.aspect_median[0],
            quality.aspect_median[1], quality.aspect_median[2], quality.aspect_median[3], quality.off_surface,
            quality.surface_max, quality.off_curve, quality.curve_max);
    for (size_t k = 0; k < quality.issue_count; ++k) {
      const AvmFitIssue* is = quality.issues + k;
      fprintf(run.log,
              "%s{\"reason\":\"%s\",\"quad\":%d,\"node\":%d,\"component\":%d,\"row\":%d,\"column\":%d,"
              "\"position\":[%.4f,%.4f,%.4f],\"value\":%.6g}",
              k ? "," : "", avm_fit_issue_name(is->reason), is->quad, is->node, is->component, is->row, is->column,
              is->position[0], is->position[1], is->position[2], is->value);
    }
    fprintf(run.log,
            "],\"aspect_layout\":[%.6g,%.6g,%.6g,%.6g],\"boundary_surface_max_mm\":[%.6g,%.6g,%.6g,%.6g]}}\n",
            reach.aspect_layout[0], reach.aspect_layout[1], reach.aspect_layout[2], reach.aspect_layout[3],
            reach.boundary_surface_max[0], reach.boundary_surface_max[1], reach.boundary_surface_max[2],
            reach.boundary_surface_max[3]);
  }
  if (st == AVM_OK) st = avm_quadmesh_write(ctx, fitted, out);
  if (run.log) {
    int bad = fclose(run.log) != 0;
    if (st == AVM_OK && bad) st = avm_fail(ctx, AVM_ERR_IO, "%s: cannot write the progress log", log_path);
    if (st == AVM_OK && rename(log_temp, log_path) != 0)
      st = avm_fail(ctx, AVM_ERR_IO, "%s: cannot write the progress log", log_path);
    if (st != AVM_OK) {
      remove(log_temp);
      if (fitted) remove(out); /* no partial result: mesh and log go together */
    }
  }
  if (st == AVM_OK) {
    printf("fitted %zu nodes in %.2f s -> %s\n", avm_quadmesh_point_count(fitted), avm_cli_now() - run.started, out);
    code = AVM_EXIT_OK;
    if (!quality.meets) { /* written (for inspection), and said to be unfit for FE, with where */
      char text[4096], why[2048];
      avm_fit_quality_describe(&quality, text, sizeof text);
      if (avm_fit_reach_describe(&quality, &reach, why, sizeof why) > 0)
        snprintf(text + strlen(text), sizeof text - strlen(text), " Why:%s", why);
      if (run.quality_open >= 0 && run.quality_close > 0) /* the invalid corners: where they come from */
        snprintf(text + strlen(text), sizeof text - strlen(text),
                 " The quality stage began with %lld invalid corners (left by the stages before it) and ended with "
                 "%lld, making no valid corner invalid: the rest it could not untangle without doing so.",
                 run.quality_open, run.quality_close);
      /* Under Slicer on stdout: Slicer shows it in the module's log, while any stderr output
       * marks the whole run "completed with errors" although the mesh was written. */
      fprintf(avm_cli_slicer_mode() ? stdout : stderr, "avm fit: warning: %s: %s\n", out, text);
    }
  } else {
    code = avm_cli_report("fit", ctx);
  }
  avm_quadmesh_destroy(fitted);
  avm_fit_targets_destroy(targets);
  avm_quadmesh_destroy(templ);
  avm_context_destroy(ctx);
  return code;
}
