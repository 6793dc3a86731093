/* Helper of bench_fe_solid.py (not a test): fits the cases of both stress families
 * (fit_stress_cases.h, the cohort of bench_fit_stress) with the default template and writes each
 * fitted mesh as DIR/f<family>_<case>.vtp, with one JSON line per case on stdout (the fit's bars
 * as fsc_measure judges them, fit seconds), so that the solid export can be measured on exactly
 * that cohort. Usage: bench_fe_stress_fits DIR [cases_per_family] [triangles] [noise_mm] [first]
 * [name=value ...] (fit parameters overridden as bench_fit_stress takes them, fit_bench_common.h). */
#include "fit_bench_common.h"

#include "avm/avm_io.h"
#include "fit_stress_cases.h"

int main(int argc, char** argv) {
  if (argc < 2) {
    fprintf(stderr,
            "usage: bench_fe_stress_fits DIR [cases_per_family] [triangles] [noise_mm] [first] [name=value ...]\n");
    return 2;
  }
  const int count = argc > 2 ? atoi(argv[2]) : 10, triangles = argc > 3 ? atoi(argv[3]) : 20000;
  const double noise = argc > 4 ? atof(argv[4]) : 0.1;
  const int first = argc > 5 ? atoi(argv[5]) : 0;
  AvmFitParams params;
  avm_fit_params_default(&params);
  if (!fbc_params(argc, argv, 6, NULL, 0, &params)) return 2;
  AvmContext* ctx = avm_context_create();
  AvmQuadMesh* templ = NULL;
  if (avm_template_generate(ctx, NULL, NULL, &templ) != AVM_OK) {
    fprintf(stderr, "bench_fe_stress_fits: %s\n", avm_context_message(ctx));
    return 1;
  }
  for (int i = first; i < first + count; ++i)
    for (int family = 1; family <= 2; ++family) {
      FscInfo info;
      AvmFitTargets* t = fsc_make(ctx, family, i, triangles, noise, NULL, &info);
      if (!t) {
        printf("{\"family\":%d,\"case\":%d,\"made\":false}\n", family, i);
        avm_context_clear(ctx);
        continue;
      }
      AvmQuadMesh* fit = NULL;
      const double t0 = fbc_now();
      AvmStatus st = avm_fit_run(ctx, templ, t, &params, NULL, NULL, &fit);
      const double seconds = fbc_now() - t0;
      FscBars b = fsc_measure(ctx, st == AVM_OK ? fit : NULL, t, 0);
      char path[4096];
      snprintf(path, sizeof path, "%s/f%d_%d.vtp", argv[1], family, i);
      int written = st == AVM_OK && avm_quadmesh_write(ctx, fit, path) == AVM_OK;
      printf("{\"family\":%d,\"case\":%d,\"made\":true,\"fit\":\"%s\",\"fit_seconds\":%.3f,\"mesh\":\"%s\","
             "\"fit_bars\":%s,\"inverted\":%zu,\"folded\":%zu,\"angle_share\":%.5f,\"aspect_worst\":%.4f}\n",
             family, i, avm_status_name(st), seconds, written ? path : "", b.passes ? "true" : "false", b.inverted,
             b.folded, b.angle_share, b.aspect_worst);
      fflush(stdout);
      avm_context_clear(ctx);
      avm_quadmesh_destroy(fit);
      avm_fit_targets_destroy(t);
    }
  avm_quadmesh_destroy(templ);
  avm_context_destroy(ctx);
  return 0;
}
