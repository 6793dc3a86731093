/* The demo's closing steps, ready for cmd_demo.c: FE export and measurements of a mesh. */
#include <stdio.h>
#include <stdlib.h>

#include "avm/avm_fe.h"
#include "avm/avm_fit.h"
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

/* Why the solid was not written, for a person: the export's reason, then the fit's own verdict on
 * the mesh (avm_fit_quality: the same check `avm fit` reports), and what was written instead. */
static void report_no_solid(AvmContext* ctx, const AvmQuadMesh* mesh, const char* out_dir, FILE* summary) {
  fprintf(summary, "FE solid: not written (%s/valve_solid.inp, .feb, .vtu do not exist): %s\n", out_dir,
          avm_context_message(ctx));
  AvmFitQuality* q = (AvmFitQuality*)calloc(1, sizeof *q);
  AvmContext* qctx = avm_context_create();
  char text[1024];
  if (q && qctx && avm_fit_quality(qctx, mesh, q) == AVM_OK) {
    if (q->meets) {
      fprintf(summary, "  the fit meets its FE-surface guarantees; the solid offset could not keep its contract there\n");
    } else {
      avm_fit_quality_describe(q, text, sizeof text);
      fprintf(summary, "  the fit's own check (as `avm fit` reports it): %s\n", text);
    }
  }
  fprintf(summary, "  written instead: the shell meshes above (%s/valve_shell.inp, .feb, .vtu), which keep the fitted "
                   "nodes; refit (or repair the surface) for a solid\n", out_dir);
  fprintf(stderr, "avm demo: warning: no solid FE mesh written (the shells are): %s\n", avm_context_message(ctx));
  free(q);
  avm_context_destroy(qctx);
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
    if (!solid && !avm_fe_shell_expansion(fe))
      fprintf(summary, "  warning: the fitted surface is tangled (no valid one-layer offset of it exists), so the shells "
                       "have no normals or nodal thickness and overlap where it folds; CalculiX may refuse their expansion\n");
  }
  free(sj);
  avm_fe_mesh_destroy(fe);
  return rc;
}

int avm_demo_fe_and_measure(AvmContext* ctx, const struct AvmQuadMesh* mesh, const char* out_dir, FILE* summary) {
  if (export_one(ctx, mesh, 0, out_dir, summary) != 0) return -1;
  /* The solid export refuses a surface it cannot grow valid hexahedra from within its contract
   * (avm_fe.h); the demo then says what it wrote, what not and why, and goes on, since the shell
   * export and the measurements still hold. */
  if (export_one(ctx, mesh, 1, out_dir, summary) != 0) {
    report_no_solid(ctx, mesh, out_dir, summary);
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
