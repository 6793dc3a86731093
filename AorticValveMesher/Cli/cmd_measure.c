/* avm measure: clinical measurements of a template-layout valve mesh (table + JSON). */
#include <stdio.h>
#include <stdlib.h>

#include "avm/avm_io.h"
#include "avm/avm_measure.h"
#include "avm_cli.h"
#include "slicer_measure_xml.h"

static const char* const kMeasureOptions[] = {"mesh=", "json=", "contact=", "returnparameterfile=", "help", NULL};

/* Slicer's return parameters (the "Results" group of slicer/measure.xml): "name = value" lines.
 * A value that is not measurable is written as nan (the JSON and the table say why). */
static AvmStatus write_return_parameters(AvmContext* ctx, const AvmValveMeasures* m, const char* path) {
  char text[2048];
  int n = snprintf(text, sizeof text,
                   "annulusMinDiameter = %.6g\nannulusMaxDiameter = %.6g\nannulusAreaDiameter = %.6g\n"
                   "annulusPerimeterDiameter = %.6g\nsinusDiameter = %.6g\nstjDiameter = %.6g\n"
                   "commissureHeights = %.6g,%.6g,%.6g\ngeometricHeights = %.6g,%.6g,%.6g\n"
                   "effectiveHeights = %.6g,%.6g,%.6g\ncoaptationHeights = %.6g,%.6g,%.6g\nclosed = %s\n",
                   m->annulus_min_diameter, m->annulus_max_diameter, m->annulus_area_diameter,
                   m->annulus_perimeter_diameter, m->sinus_diameter, m->stj_diameter, m->commissure_height[0],
                   m->commissure_height[1], m->commissure_height[2], m->geometric_height[0], m->geometric_height[1],
                   m->geometric_height[2], m->effective_height[0], m->effective_height[1], m->effective_height[2],
                   m->coaptation_height[0], m->coaptation_height[1], m->coaptation_height[2],
                   m->closed ? "true" : "false");
  return avm_write_file_atomic(ctx, path, text, (size_t)n);
}

static void print_help(void) {
  printf(
      "usage: avm measure --mesh M [--json out.json] [--contact MM]\n"
      "       avm measure M [options]      (the 3D Slicer module's order; --xml: its description)\n\n"
      "Measures a fitted, predicted or template mesh (template layout: fixed node ids):\n"
      "annulus diameters (min, max, area- and perimeter-derived, at the hinge plane through\n"
      "H0 H1 H2), sinus and STJ diameters, commissure heights, intercommissural distances,\n"
      "leaflet geometric heights, free-edge lengths, effective heights, the orifice seen along\n"
      "the axis (open or closed) and, for a closed valve, coaptation heights.\n"
      "A measure the mesh cannot give (e.g. a wall that stops short of the annular plane) is\n"
      "reported as not measurable with the reason (table and JSON); the others are still written.\n"
      "Definitions and sources: Logic/include/avm/avm_measure.h.\n\n"
      "  --mesh M       input quad mesh (.vtp/.vtk)\n"
      "  --json F       also write the measures as JSON\n"
      "  --contact MM   leaflet contact distance for coaptation (default 1.0 mm)\n"
      "  --returnparameterfile F   write the main measures as 'name = value' lines (3D Slicer's\n"
      "                 return parameters, passed by Slicer itself)\n");
}

int avm_cmd_measure(int argc, char** argv) {
  static const char* const positional[] = {"mesh", NULL}; /* <index> 0 of slicer/measure.xml */
  int slicer_exit;
  if (!avm_cli_slicer_args("measure", avm_slicer_xml_measure, kMeasureOptions, positional, &argc, &argv, &slicer_exit))
    return slicer_exit;
  if (avm_cli_flag(argc, argv, "help")) {
    print_help();
    return AVM_EXIT_OK;
  }
  if (!avm_cli_check_options("measure", argc, argv, kMeasureOptions)) return AVM_EXIT_USAGE;
  const char* mesh_path = avm_cli_option(argc, argv, "mesh", NULL);
  if (!mesh_path) return avm_cli_usage_error("measure", "--mesh is required");
  double contact = AVM_MEASURE_DEFAULT_CONTACT_MM;
  const char* contact_text = avm_cli_option(argc, argv, "contact", NULL);
  if (contact_text && !avm_cli_parse_double("measure", "contact", contact_text, 0.01, 20.0, &contact))
    return AVM_EXIT_USAGE;
  const char* json = avm_cli_option(argc, argv, "json", NULL);
  AvmContext* ctx = avm_cli_context_create();
  AvmQuadMesh* mesh = NULL;
  AvmValveMeasures m;
  int rc = AVM_EXIT_OK;
  if (avm_quadmesh_read(ctx, mesh_path, &mesh) != AVM_OK) {
    rc = avm_cli_report("measure", ctx);
  } else if (avm_measure_valve(ctx, mesh, contact, &m) != AVM_OK) {
    fprintf(stderr, "avm measure: error: %s: %s\n", mesh_path, avm_context_message(ctx));
    rc = AVM_EXIT_FAILURE;
  } else {
    char table[4096];
    avm_measure_format_table(&m, table, sizeof table);
    printf("%s: valve measurements\n%s", mesh_path, table);
    if (json && avm_measure_write_json(ctx, &m, json) != AVM_OK)
      rc = avm_cli_report("measure", ctx);
    else if (json)
      printf("wrote %s\n", json);
    const char* returns = avm_cli_option(argc, argv, "returnparameterfile", NULL);
    if (rc == AVM_EXIT_OK && returns && write_return_parameters(ctx, &m, returns) != AVM_OK)
      rc = avm_cli_report("measure", ctx);
  }
  avm_quadmesh_destroy(mesh);
  avm_context_destroy(ctx);
  return rc;
}
