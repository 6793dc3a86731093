/* avm evaluate: the paper's accuracy metrics (APPD, Chamfer, Hausdorff per region; landmark
 * errors) and a Verdict quality report of a quad mesh, as a table and as JSON. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "avm/avm_evaluate.h"
#include "avm/avm_io.h"
#include "avm/avm_markups.h"
#include "avm_cli.h"

static const char* const kEvaluateOptions[] = {"mesh=", "reference=", "case=", "landmarks=", "json=",
                                               "distance=", "quiet", "help", NULL};

static void print_help(FILE* out) {
  fprintf(out,
      "usage: avm evaluate --mesh PRED.vtp (--reference GT.vtp | --case DIR) [--landmarks L.mrk.json]\n"
      "                    [--json OUT.json] [--distance surface|points] [--quiet]\n\n"
      "Accuracy of a quad mesh per region (leaflet0, leaflet1, leaflet2, wall, whole), in mm:\n"
      "  APPD     mean_i |p_i - g_i| over the region's nodes (needs the same template)\n"
      "  Chamfer  1/2 (mean_p d(p, G) + mean_g d(g, P)), d = distance to the other surface\n"
      "  HD       max(max_p d(p, G), max_g d(g, P))\n"
      "  landmark errors |p - g| at H0 H1 H2 C01 C12 C20 (and |p - l| against --landmarks)\n"
      "and the Verdict element quality (vtkMeshQuality) of PRED per region.\n\n"
      "  --mesh FILE        the mesh to evaluate (.vtp/.vtk quad mesh with ComponentId)\n"
      "  --reference FILE   ground-truth quad mesh of the same template (same nodes and quads)\n"
      "  --case DIR         a case folder: compare against its target surfaces DIR/wall.vtp,\n"
      "                     leaflet0.vtp .. leaflet2.vtp (no correspondence: APPD is n/a) and\n"
      "                     its DIR/landmarks.mrk.json when present\n"
      "  --landmarks FILE   landmark points (.mrk.json, labels H0 H1 H2 C01 C12 C20)\n"
      "  --json FILE        write every number as JSON (written atomically)\n"
      "  --distance MODE    surface (default: nodes to the other mesh's triangles, exact)\n"
      "                     or points (nodes to the other mesh's nodes)\n"
      "  --quiet            no table on stdout\n\n"
      "Exit status: 0 done, 1 unreadable or mismatched input (the message names the file),\n"
      "2 usage error.\n");
}

static void fmt_num(char* buf, size_t n, double v, int width) {
  if (isfinite(v)) snprintf(buf, n, "%*.3f", width, v);
  else snprintf(buf, n, "%*s", width, "n/a");
}

static void print_accuracy(const AvmEvaluation* ev, const char* mesh, const char* against) {
  printf("Accuracy (mm): %s vs %s (%s)\n", mesh, against,
         ev->distance_mode == AVM_DISTANCE_POINT_TO_POINT ? "node to node" : "node to surface");
  printf("%-9s %7s %8s %9s %9s %9s %9s %9s\n", "region", "nodes", "ref pts", "APPD", "Chamfer", "HD", "P->G max",
         "G->P max");
  for (int r = 0; r < AVM_REGION_COUNT; ++r) {
    const AvmRegionEval* re = &ev->region[r];
    char a[32], c[32], h[32], pg[32], gp[32];
    fmt_num(a, sizeof a, re->appd, 9);
    fmt_num(c, sizeof c, re->chamfer, 9);
    fmt_num(h, sizeof h, re->hausdorff, 9);
    fmt_num(pg, sizeof pg, re->pred_to_ref_max, 9);
    fmt_num(gp, sizeof gp, re->ref_to_pred_max, 9);
    printf("%-9s %7zu %8zu %s %s %s %s %s%s\n", avm_eval_region_name(r), re->pred_nodes, re->ref_points, a, c, h, pg,
           gp, re->available ? "" : "  (no target)");
  }
}

static void print_landmarks(const AvmEvaluation* ev) {
  int any_ref = 0, any_point = 0, any_node = 0;
  for (int k = 0; k < AVM_VALVE_LANDMARK_COUNT; ++k) {
    any_ref |= ev->landmark[k].has_reference;
    any_point |= ev->landmark[k].has_point;
    any_node |= ev->landmark[k].node >= 0;
  }
  if (!any_node) {
    printf("\nLandmarks: the mesh has no landmark nodes\n");
    return;
  }
  printf("\nLandmark errors (mm)\n%-6s %7s %9s %9s\n", "label", "node", "vs ref", "vs point");
  for (int k = 0; k < AVM_VALVE_LANDMARK_COUNT; ++k) {
    const AvmLandmarkEval* e = &ev->landmark[k];
    char a[32], b[32];
    fmt_num(a, sizeof a, e->error, 9);
    fmt_num(b, sizeof b, e->error_to_point, 9);
    if (e->node >= 0) printf("%-6s %7d %s %s\n", e->label, (int)e->node, a, b);
    else printf("%-6s %7s %9s %9s\n", e->label, "-", "n/a", "n/a");
  }
  if (any_ref) {
    char a[32], b[32];
    fmt_num(a, sizeof a, ev->hinge_error_mean, 0);
    fmt_num(b, sizeof b, ev->commissure_error_mean, 0);
    printf("mean   hinges %s, commissures %s\n", a, b);
  }
  if (!any_ref && !any_point) printf("(no reference landmarks given)\n");
}

static void print_quality(const AvmEvaluation* ev) {
  printf("\nElement quality (Verdict via vtkMeshQuality), per region; ok = inside the acceptable range\n");
  printf("%-16s %-9s %9s %9s %9s %9s %9s %7s  %s\n", "metric", "region", "min", "p01", "median", "mean", "max", "ok%",
         "acceptable");
  for (int m = 0; m < AVM_QUAD_METRIC_COUNT; ++m) {
    for (int r = 0; r < AVM_REGION_COUNT; ++r) {
      const AvmRegionEval* re = &ev->region[r];
      if (!re->has_quality) continue;
      const AvmMetricSummary* q = &re->quality[m];
      printf("%-16s %-9s %9.3f %9.3f %9.3f %9.3f %9.3f %6.1f%%  %g..%g\n", avm_quad_metric_name((AvmQuadMetric)m),
             avm_eval_region_name(r), q->stats.min, q->stats.p01, q->stats.median, q->stats.mean, q->stats.max,
             100.0 * q->fraction_acceptable, q->acceptable_lo, q->acceptable_hi);
    }
  }
  const AvmRegionEval* whole = &ev->region[AVM_REGION_WHOLE];
  if (whole->has_quality) printf("inverted cells (scaled Jacobian <= 0): %zu of %zu\n", whole->inverted_cells, whole->cells);
}

static int is_dir(const char* path) {
  struct stat sb;
  return stat(path, &sb) == 0 && S_ISDIR(sb.st_mode);
}

static int is_file(const char* path) {
  struct stat sb;
  return stat(path, &sb) == 0 && S_ISREG(sb.st_mode);
}

/* Read DIR/<component>.{vtp,vtk,stl,ply,obj} for each component; returns the number found or
 * -1 on a read failure (message in ctx). */
static int read_case_surfaces(AvmContext* ctx, const char* dir, AvmSurface* surfaces[AVM_COMPONENT_COUNT], int quiet) {
  static const char* const exts[] = {".vtp", ".vtk", ".stl", ".ply", ".obj"};
  int found = 0;
  for (int c = 0; c < AVM_COMPONENT_COUNT; ++c) {
    char path[4096];
    surfaces[c] = NULL;
    for (size_t e = 0; e < sizeof exts / sizeof exts[0]; ++e) {
      snprintf(path, sizeof path, "%s/%s%s", dir, avm_component_name(c), exts[e]);
      if (is_file(path)) break;
      path[0] = '\0';
    }
    if (!path[0]) {
      if (!quiet) fprintf(stderr, "avm evaluate: note: %s has no %s surface; that region is skipped\n", dir,
                          avm_component_name(c));
      continue;
    }
    if (avm_surface_read(ctx, path, &surfaces[c]) != AVM_OK) return -1;
    ++found;
  }
  return found;
}

typedef struct EvalArgs {
  const char *mesh, *reference, *case_dir, *landmarks, *json;
  AvmEvalOptions options;
  int quiet;
} EvalArgs;

static int parse_args(int argc, char** argv, EvalArgs* a) {
  memset(a, 0, sizeof *a);
  avm_eval_options_default(&a->options);
  if (!avm_cli_check_options("evaluate", argc, argv, kEvaluateOptions)) return 0;
  for (int i = 1; i < argc; ++i) {
    if (strncmp(argv[i], "--", 2) == 0) {
      if (!strchr(argv[i], '=') && strcmp(argv[i], "--quiet") != 0 && strcmp(argv[i], "--help") != 0) ++i;
      continue;
    }
    avm_cli_usage_error("evaluate", "unexpected argument '%s'", argv[i]);
    return 0;
  }
  a->mesh = avm_cli_option(argc, argv, "mesh", NULL);
  a->reference = avm_cli_option(argc, argv, "reference", NULL);
  a->case_dir = avm_cli_option(argc, argv, "case", NULL);
  a->landmarks = avm_cli_option(argc, argv, "landmarks", NULL);
  a->json = avm_cli_option(argc, argv, "json", NULL);
  a->quiet = avm_cli_flag(argc, argv, "quiet");
  const char* distance = avm_cli_option(argc, argv, "distance", NULL);
  if (!a->mesh || !*a->mesh) return avm_cli_usage_error("evaluate", "--mesh is required"), 0;
  if (!!a->reference == !!a->case_dir)
    return avm_cli_usage_error("evaluate", "give exactly one of --reference FILE and --case DIR"), 0;
  if (distance && strcmp(distance, "surface") == 0) a->options.distance_mode = AVM_DISTANCE_POINT_TO_SURFACE;
  else if (distance && strcmp(distance, "points") == 0) a->options.distance_mode = AVM_DISTANCE_POINT_TO_POINT;
  else if (distance) return avm_cli_usage_error("evaluate", "--distance must be 'surface' or 'points', got '%s'", distance), 0;
  return 1;
}

/* Runs the evaluation with the inputs read; returns the exit code. */
static int run(AvmContext* ctx, const EvalArgs* a, AvmEvaluation* ev) {
  int rc = AVM_EXIT_FAILURE;
  AvmQuadMesh *pred = NULL, *ref = NULL;
  AvmSurface* surfaces[AVM_COMPONENT_COUNT] = {NULL, NULL, NULL, NULL};
  AvmLandmarks* marks = NULL;
  char case_marks[4096] = "";
  const char* marks_path = a->landmarks;
  if (a->case_dir && !marks_path) {
    snprintf(case_marks, sizeof case_marks, "%s/landmarks.mrk.json", a->case_dir);
    if (is_file(case_marks)) marks_path = case_marks;
  }
  if (avm_quadmesh_read(ctx, a->mesh, &pred) != AVM_OK) goto done;
  if (marks_path && (avm_markups_read_landmarks(ctx, marks_path, &marks) != AVM_OK ||
                     avm_landmarks_require_valve_labels(ctx, marks_path, marks, 1) != AVM_OK))
    goto done;
  AvmStatus st;
  if (a->reference) {
    if (avm_quadmesh_read(ctx, a->reference, &ref) != AVM_OK) goto done;
    st = avm_evaluate_reference(ctx, pred, ref, marks, &a->options, ev);
  } else {
    if (!is_dir(a->case_dir)) {
      avm_fail(ctx, AVM_ERR_IO, "%s: not a directory (--case needs a case folder)", a->case_dir);
      goto done;
    }
    int found = read_case_surfaces(ctx, a->case_dir, surfaces, a->quiet);
    if (found < 0) goto done;
    if (found == 0) {
      avm_fail(ctx, AVM_ERR_IO, "%s: no target surface (wall, leaflet0..2 .vtp/.vtk/.stl/.ply/.obj)", a->case_dir);
      goto done;
    }
    st = avm_evaluate_surfaces(ctx, pred, (const AvmSurface* const*)surfaces, marks, &a->options, ev);
  }
  if (st != AVM_OK) {
    /* name both inputs: the library's message says what differs */
    fprintf(stderr, "avm evaluate: error: %s vs %s: %s\n", a->mesh, a->reference ? a->reference : a->case_dir,
            avm_context_message(ctx));
    rc = AVM_EXIT_FAILURE;
    goto cleanup;
  }
  if (a->json && avm_evaluation_write_json(ctx, ev, a->json) != AVM_OK) goto done;
  if (!a->quiet) {
    print_accuracy(ev, a->mesh, a->reference ? a->reference : a->case_dir);
    print_landmarks(ev);
    print_quality(ev);
    if (a->json) printf("\nwrote %s\n", a->json);
  }
  rc = AVM_EXIT_OK;
  goto cleanup;
done:
  rc = avm_cli_report("evaluate", ctx);
cleanup:
  avm_quadmesh_destroy(pred);
  avm_quadmesh_destroy(ref);
  for (int c = 0; c < AVM_COMPONENT_COUNT; ++c) avm_surface_destroy(surfaces[c]);
  avm_landmarks_destroy(marks);
  return rc;
}

int avm_cmd_evaluate(int argc, char** argv) {
  if (argc < 2) {
    print_help(stderr);
    return AVM_EXIT_USAGE;
  }
  if (avm_cli_flag(argc, argv, "help")) {
    print_help(stdout);
    return AVM_EXIT_OK;
  }
  EvalArgs args;
  if (!parse_args(argc, argv, &args)) return AVM_EXIT_USAGE;
  AvmContext* ctx = avm_cli_context_create();
  if (!ctx) return AVM_EXIT_FAILURE;
  AvmEvaluation* ev = (AvmEvaluation*)calloc(1, sizeof *ev);
  int rc = ev ? run(ctx, &args, ev) : AVM_EXIT_FAILURE;
  free(ev);
  avm_context_destroy(ctx);
  return rc;
}
