/* The demo's closing steps, ready for cmd_demo.c: FE export and measurements of a mesh. */
#include <stdio.h>
#include <stdlib.h>

#include "avm/avm_fe.h"
#include "avm/avm_measure.h"
#include "avm/avm_quality.h"
#include "avm_cli.h"

/* What the solid offset did to avoid inverted hexes (never silent; see avm_fe.h). */
static void report_offset(const AvmFeMesh* fe, FILE* summary) {
  const AvmFeSolidReport* r = avm_fe_solid_report(fe);
  fprintf(summary, "  offset: %zu surface nodes moved (max %.4f mm), %zu directions repaired (max tilt %.1f deg), "
          "min Jacobian at the solver points %.4f\n",
          r->nodes_moved, r->max_move, r->directions_turned, r->max_tilt_deg, r->min_solver_jacobian);
  size_t thinned = 0;
  for (int c = 0; c < AVM_COMPONENT_COUNT; ++c) thinned += r->nodes_thinned[c];
  if (thinned) {
    fprintf(summary, "  warning: thickness reduced at %zu nodes (%zu hexes, element set THINNED):", thinned, r->elements_thinned);
    for (int c = 0; c < AVM_COMPONENT_COUNT; ++c)
      if (r->nodes_thinned[c])
        fprintf(summary, " %s %zu down to %.0f%%", avm_component_name(c), r->nodes_thinned[c],
                100.0 * r->min_thickness_fraction[c]);
    fprintf(summary, "\n");
  }
}

static int export_one(AvmContext* ctx, const AvmQuadMesh* mesh, int solid, const char* out_dir, FILE* summary) {
  AvmFeOptions o;
  avm_fe_options_default(&o);
  o.solid = solid;
  AvmFeMesh* fe = NULL;
  if (avm_fe_mesh_build(ctx, mesh, &o, &fe) != AVM_OK) return -1;
  char inp[4096], feb[4096], vtu[4096];
  snprintf(inp, sizeof inp, "%s/valve_%s.inp", out_dir, solid ? "solid" : "shell");
  snprintf(feb, sizeof feb, "%s/valve_%s.feb", out_dir, solid ? "solid" : "shell");
  snprintf(vtu, sizeof vtu, "%s/valve_%s.vtu", out_dir, solid ? "solid" : "shell");
  int rc = avm_fe_write_inp(ctx, fe, &o, inp) == AVM_OK && avm_fe_write_feb(ctx, fe, &o, feb) == AVM_OK &&
                   avm_fe_write_vtu(ctx, fe, vtu) == AVM_OK
               ? 0
               : -1;
  size_t n = avm_fe_element_count(fe);
  double* sj = (double*)malloc(n * sizeof(double));
  if (rc == 0 && sj && avm_fe_scaled_jacobian(ctx, fe, sj) == AVM_OK) {
    AvmStats s = avm_stats(sj, n);
    fprintf(summary, "FE %s: %s, %s, %s (%zu nodes, %zu %s; scaled Jacobian min %.3f p01 %.3f median %.3f)\n",
            solid ? "solid" : "shell", inp, feb, vtu, avm_fe_node_count(fe), n, solid ? "C3D8R" : "S4", s.min, s.p01, s.median);
    if (solid) report_offset(fe, summary);
  }
  free(sj);
  avm_fe_mesh_destroy(fe);
  return rc;
}

int avm_demo_fe_and_measure(AvmContext* ctx, const struct AvmQuadMesh* mesh, const char* out_dir, FILE* summary) {
  if (export_one(ctx, mesh, 0, out_dir, summary) != 0) return -1;
  /* The solid export untangles and thins locally (reported above); should it still refuse
   * (it never writes inverted hexes), the demo says so and goes on, since the shell export
   * and the measurements still hold. */
  if (export_one(ctx, mesh, 1, out_dir, summary) != 0) {
    fprintf(summary, "FE solid: not written: %s\n", avm_context_message(ctx));
    fprintf(stderr, "avm demo: warning: solid FE export refused: %s\n", avm_context_message(ctx));
    avm_context_clear(ctx);
  }
  AvmValveMeasures m;
  char json[4096], table[4096];
  snprintf(json, sizeof json, "%s/measurements.json", out_dir);
  if (avm_measure_valve(ctx, mesh, 0, &m) != AVM_OK || avm_measure_write_json(ctx, &m, json) != AVM_OK) return -1;
  avm_measure_format_table(&m, table, sizeof table);
  fprintf(summary, "measurements: %s\n%s", json, table);
  return 0;
}
