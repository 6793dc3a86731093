/* avm template: generate the structured quad template and report its element quality. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "avm/avm_io.h"
#include "avm/avm_quality.h"
#include "avm/avm_template.h"
#include "avm_cli.h"

static const char* const kTemplateOptions[] = {"out=", "wall-columns=", "wall-rows-below=", "wall-rows-above=",
                                               "leaflet-u=", "leaflet-v=", "commissure-gap=", "help", NULL};

static void print_help(void) {
  printf(
      "usage: avm template [--out FILE] [resolution options]\n\n"
      "Writes the structured quad template (wall tube + three leaflet grids, node sets,\n"
      "landmarks H0 H1 H2 C01 C12 C20, component ids) and prints its Verdict quality.\n"
      "With no resolution options the output is byte-identical to the shipped\n"
      "Resources/Templates/avm_template_default.vtp.\n\n"
      "  --out FILE              output .vtp/.vtk/.vtu (default: avm_template.vtp)\n"
      "  --wall-columns N        nodes around the wall, multiple of 6 (default 144)\n"
      "  --wall-rows-below N     cell rows from the inflow rim to the crown (default 20)\n"
      "  --wall-rows-above N     cell rows from the crown to the outflow rim (default 20)\n"
      "  --leaflet-u N           nodes along each leaflet, odd (default 69)\n"
      "  --leaflet-v N           nodes from attachment to free edge (default 19)\n"
      "  --commissure-gap F      leaflet parameter left at each commissure (default 0.018)\n");
}

static int parse_int_option(int argc, char** argv, const char* name, int32_t* value) {
  int missing = 0;
  const char* text = avm_cli_option(argc, argv, name, &missing);
  if (!text) return 1;
  long v;
  if (!avm_cli_parse_int("template", name, text, 1, 100000, &v)) return 0;
  *value = (int32_t)v;
  return 1;
}

/* Print one line per metric: min / median / max for the whole template. */
int avm_print_quality_summary(AvmContext* ctx, const AvmQuadMesh* mesh, FILE* out) {
  size_t n = avm_quadmesh_quad_count(mesh);
  double* values = (double*)malloc(n * sizeof(double));
  if (!values) return -1;
  fprintf(out, "%-16s %9s %9s %9s %9s\n", "Verdict metric", "min", "median", "mean", "max");
  for (int m = 0; m < AVM_QUAD_METRIC_COUNT; ++m) {
    if (avm_quad_quality(ctx, mesh, (AvmQuadMetric)m, values) != AVM_OK) {
      free(values);
      return -1;
    }
    AvmStats s = avm_stats(values, n);
    fprintf(out, "%-16s %9.3f %9.3f %9.3f %9.3f\n", avm_quad_metric_name((AvmQuadMetric)m), s.min, s.median, s.mean,
            s.max);
  }
  free(values);
  return 0;
}

int avm_cmd_template(int argc, char** argv) {
  if (avm_cli_flag(argc, argv, "help")) {
    print_help();
    return AVM_EXIT_OK;
  }
  if (!avm_cli_check_options("template", argc, argv, kTemplateOptions)) return AVM_EXIT_USAGE;
  AvmTemplateParams params;
  avm_template_params_default(&params);
  if (!parse_int_option(argc, argv, "wall-columns", &params.wall_columns) ||
      !parse_int_option(argc, argv, "wall-rows-below", &params.wall_rows_below) ||
      !parse_int_option(argc, argv, "wall-rows-above", &params.wall_rows_above) ||
      !parse_int_option(argc, argv, "leaflet-u", &params.leaflet_u) ||
      !parse_int_option(argc, argv, "leaflet-v", &params.leaflet_v))
    return AVM_EXIT_USAGE;
  const char* gap = avm_cli_option(argc, argv, "commissure-gap", NULL);
  if (gap && !avm_cli_parse_double("template", "commissure-gap", gap, 0.0, 1.0, &params.commissure_gap))
    return AVM_EXIT_USAGE;
  const char* out = avm_cli_option(argc, argv, "out", NULL);
  if (!out) out = "avm_template.vtp";

  AvmContext* ctx = avm_cli_context_create();
  AvmQuadMesh* mesh = NULL;
  int rc = AVM_EXIT_OK;
  if (avm_template_generate(ctx, &params, NULL, &mesh) != AVM_OK || avm_quadmesh_write(ctx, mesh, out) != AVM_OK) {
    rc = avm_cli_report("template", ctx);
  } else {
    printf("wrote %s: %zu nodes, %zu quads, %zu node sets, %zu landmarks\n", out, avm_quadmesh_point_count(mesh),
           avm_quadmesh_quad_count(mesh), avm_quadmesh_node_set_count(mesh), avm_quadmesh_landmark_count(mesh));
    if (avm_print_quality_summary(ctx, mesh, stdout) != 0) rc = avm_cli_report("template", ctx);
  }
  avm_quadmesh_destroy(mesh);
  avm_context_destroy(ctx);
  return rc;
}
