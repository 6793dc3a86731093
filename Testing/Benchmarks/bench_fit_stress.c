/* Fit stress benchmark (not a test): avm_fit_run() with the default template on cases of both
 * stress families (fit_stress_cases.h) against every bar of issue 17 part 1, one JSON line per
 * case. Usage: bench_fit_stress OUT.jsonl [cases_per_family] [triangles] [noise_mm] [first]
 * [adapt_wall_rows] [quality_sweeps] [quality_boundary] [quality_untangle] [quality_target_normal]
 * [name=value ...] (the parameters after `first` override the defaults, positionally or by name,
 * for A/B runs; fit_bench_common.h). fit_stress_report.py turns the lines into results/fit_stress.md. */
#include "fit_bench_common.h"
#include "fit_stress_cases.h"

/* The wall clock at the last stage-5 progress report: stage 6 runs from there to the end. */
static int note_stage5(void* user, const AvmFitProgress* p) {
  if (p->stage == AVM_FIT_STAGE_PROJECTION) *(double*)user = fbc_now();
  return 0;
}

int main(int argc, char** argv) {
  if (argc < 2) {
    fprintf(stderr, "usage: bench_fit_stress OUT.jsonl [cases_per_family] [triangles] [noise_mm] [first] "
                    "[adapt_wall_rows] [quality_sweeps] [quality_boundary] [quality_untangle] "
                    "[quality_target_normal] [name=value ...]\n");
    return 2;
  }
  const int count = argc > 2 ? atoi(argv[2]) : 100, triangles = argc > 3 ? atoi(argv[3]) : 20000;
  const double noise = argc > 4 ? atof(argv[4]) : 0.1;
  const int first = argc > 5 ? atoi(argv[5]) : 0;
  AvmFitParams params;
  avm_fit_params_default(&params);
  static const char* const kPositional[] = {"adapt_wall_rows", "quality_sweeps", "quality_boundary", "quality_untangle",
                                            "quality_target_normal"};
  if (!fbc_params(argc, argv, 6, kPositional, 5, &params)) return 2;
  FILE* out = fopen(argv[1], "w");
  if (!out) {
    fprintf(stderr, "bench_fit_stress: cannot write %s\n", argv[1]);
    return 1;
  }
  AvmContext* ctx = avm_context_create();
  AvmQuadMesh* templ = NULL;
  if (avm_template_generate(ctx, NULL, NULL, &templ) != AVM_OK) {
    fprintf(stderr, "bench_fit_stress: %s\n", avm_context_message(ctx));
    return 1;
  }
  for (int i = first; i < first + count; ++i)
    for (int family = 1; family <= 2; ++family) {
      FscInfo info;
      AvmFitTargets* t = fsc_make(ctx, family, i, triangles, noise, NULL, &info);
      if (!t) {
        fprintf(out, "{\"family\":%d,\"case\":%d,\"made\":false,\"message\":\"%s\"}\n", family, i, avm_context_message(ctx));
        continue;
      }
      size_t tris = 0;
      for (int c = 0; c < AVM_COMPONENT_COUNT; ++c) tris += t->surfaces[c]->n_triangles;
      AvmQuadMesh* fit = NULL;
      const double t0 = fbc_now();
      double t5 = t0;
      AvmStatus st = avm_fit_run(ctx, templ, t, &params, note_stage5, &t5, &fit);
      const double seconds = fbc_now() - t0, quality_seconds = fbc_now() - t5;
      FscBars b = fsc_measure(ctx, st == AVM_OK ? fit : NULL, t, noise == 0);
      fprintf(out,
              "{\"family\":%d,\"case\":%d,\"made\":true,\"mesher\":%d,\"hinge_to_rim_mm\":%.3f,\"opening\":%.3f,"
              "\"crown\":%.3f,\"triangles\":%zu,\"noise_mm\":%.3g,\"status\":\"%s\",\"message\":\"%s\",\"fit_seconds\":%.3f,\"quality_seconds\":%.3f,"
              "\"inverted\":%zu,\"sj_min\":%.4f,\"folded\":%zu,\"fold_min\":%.4f,\"angle_share\":%.5f,"
              "\"aspect_median\":[%.4f,%.4f,%.4f,%.4f],\"aspect_worst\":%.4f,\"curve_max_mm\":%.3g,"
              "\"surface_max_mm\":%.3g,\"landmark_max_mm\":%.4f,\"hausdorff_mm\":%.4f,\"passes\":%s}\n",
              family, i, info.mesher, info.hinge_to_rim_mm, info.opening, info.crown, tris, noise, avm_status_name(st),
              st == AVM_OK ? "" : avm_context_message(ctx), seconds, quality_seconds, b.inverted, b.sj_min, b.folded, b.fold_min,
              b.angle_share, b.aspect_median[0], b.aspect_median[1], b.aspect_median[2], b.aspect_median[3],
              b.aspect_worst, b.curve_max, b.surface_max, b.landmark_max, noise == 0 ? b.hausdorff : -1.0,
              b.passes ? "true" : "false");
      fflush(out);
      avm_quadmesh_destroy(fit);
      avm_fit_targets_destroy(t);
    }
  fclose(out);
  avm_quadmesh_destroy(templ);
  avm_context_destroy(ctx);
  return 0;
}
