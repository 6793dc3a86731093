/* Helper of bench_fe_solid.py (not a test): fits the cases of both stress families
 * (fit_stress_cases.h, the cohort of bench_fit_stress) with the default template and writes each
 * fitted mesh as DIR/f<family>_<case>.vtp, with one JSON line per case on stdout (the fit's bars
 * as fsc_measure judges them, fit seconds), so that the solid export can be measured on exactly
 * that cohort. Usage: bench_fe_stress_fits DIR [cases_per_family] [triangles] [noise_mm] [first]
 * [name=value ...] (fit parameters overridden as bench_fit_stress takes them, fit_bench_common.h). */
#include "fit_bench_common.h"

#include "avm/avm_io.h"

/* One case: the fit, the fitted mesh written into the folder, one JSON line on stdout. */
static void run_case(const FbcCase* cs) {
  AvmContext* ctx = cs->ctx;
  const AvmFitTargets* t = cs->targets;
  const int family = cs->family, i = cs->index;
  if (!t) {
    fprintf(cs->out, "{\"family\":%d,\"case\":%d,\"made\":false}\n", family, i);
    avm_context_clear(ctx);
    return;
  }
  AvmQuadMesh* fit = NULL;
  const double t0 = fbc_now();
  AvmStatus st = avm_fit_run(ctx, cs->templ, t, cs->params, NULL, NULL, &fit);
  const double seconds = fbc_now() - t0;
  FscBars b = fsc_measure(ctx, st == AVM_OK ? fit : NULL, t, 0);
  char path[4096];
  snprintf(path, sizeof path, "%s/f%d_%d.vtp", cs->out_path, family, i);
  int written = st == AVM_OK && avm_quadmesh_write(ctx, fit, path) == AVM_OK;
  fprintf(cs->out,
          "{\"family\":%d,\"case\":%d,\"made\":true,\"fit\":\"%s\",\"fit_seconds\":%.3f,\"mesh\":\"%s\","
          "\"fit_bars\":%s,\"inverted\":%zu,\"folded\":%zu,\"angle_share\":%.5f,\"aspect_worst\":%.4f}\n",
          family, i, avm_status_name(st), seconds, written ? path : "", b.passes ? "true" : "false", b.inverted,
          b.folded, b.angle_share, b.aspect_worst);
  fflush(cs->out);
  avm_context_clear(ctx);
  avm_quadmesh_destroy(fit);
}

int main(int argc, char** argv) {
  static const FbcSpec kSpec = {
      "bench_fe_stress_fits",
      "usage: bench_fe_stress_fits DIR [cases_per_family] [triangles] [noise_mm] [first] [name=value ...]", 10, 0.1,
      NULL, 0, 1};
  return fbc_main(argc, argv, &kSpec, run_case, NULL);
}
