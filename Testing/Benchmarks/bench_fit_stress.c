/* Fit stress benchmark (not a test): avm_fit_run() with the default template on cases of both
 * stress families (fit_stress_cases.h) against every bar of issue 17 part 1, one JSON line per
 * case. Usage: bench_fit_stress OUT.jsonl [cases_per_family] [triangles] [noise_mm] [first]
 * [adapt_wall_rows] [quality_sweeps] [quality_boundary] [quality_untangle] [quality_target_normal]
 * [name=value ...] (the parameters after `first` override the defaults, positionally or by name,
 * for A/B runs; fit_bench_common.h). fit_stress_report.py turns the lines into results/fit_stress.md. */
#include "fit_bench_common.h"

/* The wall clock at the last stage-5 progress report: stage 6 runs from there to the end. */
static int note_stage5(void* user, const AvmFitProgress* p) {
  if (p->stage == AVM_FIT_STAGE_PROJECTION) *(double*)user = fbc_now();
  return 0;
}

/* One case: the fit, its wall clock and stage 6's, the bars (with the noise-free Hausdorff distance
 * split by where it arises, fsc_measure) and what the valve allows the template (avm_fit_reach: the
 * median aspect of the evenly spaced layout), as one JSON line. */
static void run_case(const FbcCase* cs) {
  AvmContext* ctx = cs->ctx;
  const AvmFitTargets* t = cs->targets;
  const int family = cs->family, i = cs->index;
  const double noise = cs->noise_mm;
  FILE* out = cs->out;
  if (!t) {
    fprintf(out, "{\"family\":%d,\"case\":%d,\"made\":false,\"message\":\"%s\"}\n", family, i, avm_context_message(ctx));
    return;
  }
  size_t tris = 0;
  for (int k = 0; k < AVM_COMPONENT_COUNT; ++k) tris += t->surfaces[k]->n_triangles;
  AvmQuadMesh* fit = NULL;
  const double t0 = fbc_now();
  double t5 = t0;
  AvmStatus st = avm_fit_run(ctx, cs->templ, t, cs->params, note_stage5, &t5, &fit);
  const double seconds = fbc_now() - t0, quality_seconds = fbc_now() - t5;
  FscBars b = fsc_measure(ctx, st == AVM_OK ? fit : NULL, t, noise == 0);
  AvmFitReach r; /* what the valve's proportions and curves allow the template */
  memset(&r, 0, sizeof r);
  if (st == AVM_OK) avm_fit_reach(ctx, fit, t, &r);
  fprintf(out,
          "{\"family\":%d,\"case\":%d,\"made\":true,\"mesher\":%d,\"hinge_to_rim_mm\":%.3f,\"opening\":%.3f,"
          "\"crown\":%.3f,\"triangles\":%zu,\"noise_mm\":%.3g,\"status\":\"%s\",\"message\":\"%s\",\"fit_seconds\":%.3f,\"quality_seconds\":%.3f,"
          "\"inverted\":%zu,\"sj_min\":%.4f,\"folded\":%zu,\"fold_min\":%.4f,\"angle_share\":%.5f,"
          "\"aspect_median\":[%.4f,%.4f,%.4f,%.4f],\"aspect_worst\":%.4f,\"curve_max_mm\":%.3g,"
          "\"surface_max_mm\":%.3g,\"landmark_max_mm\":%.4f,\"hausdorff_mm\":%.4f,\"hausdorff_covered_mm\":%.4f,"
          "\"boundary_surface_mm\":%.4f,\"target_inside_mm\":%.4f,\"target_beyond_mm\":%.4f,"
          "\"aspect_layout\":[%.4f,%.4f,%.4f,%.4f],\"aspect_proportions\":[%.4f,%.4f,%.4f,%.4f],\"passes\":%s}\n",
          family, i, cs->info.mesher, cs->info.hinge_to_rim_mm, cs->info.opening, cs->info.crown, tris, noise, avm_status_name(st),
          st == AVM_OK ? "" : avm_context_message(ctx), seconds, quality_seconds, b.inverted, b.sj_min, b.folded, b.fold_min,
          b.angle_share, b.aspect_median[0], b.aspect_median[1], b.aspect_median[2], b.aspect_median[3],
          b.aspect_worst, b.curve_max, b.surface_max, b.landmark_max, noise == 0 ? b.hausdorff : -1.0,
          noise == 0 ? b.hausdorff_covered : -1.0, b.boundary_surface, noise == 0 ? b.target_inside : -1.0,
          noise == 0 ? b.target_beyond : -1.0, r.aspect_layout[0], r.aspect_layout[1], r.aspect_layout[2],
          r.aspect_layout[3], r.aspect_proportions[0], r.aspect_proportions[1], r.aspect_proportions[2],
          r.aspect_proportions[3],
          b.passes ? "true" : "false");
  fflush(out);
  avm_quadmesh_destroy(fit);
}

int main(int argc, char** argv) {
  static const char* const kPositional[] = {"adapt_wall_rows", "quality_sweeps", "quality_boundary", "quality_untangle",
                                            "quality_target_normal"};
  static const FbcSpec kSpec = {"bench_fit_stress",
                                "usage: bench_fit_stress OUT.jsonl [cases_per_family] [triangles] [noise_mm] [first] "
                                "[adapt_wall_rows] [quality_sweeps] [quality_boundary] [quality_untangle] "
                                "[quality_target_normal] [name=value ...]",
                                100, 0.1, kPositional, 5, 0};
  return fbc_main(argc, argv, &kSpec, run_case, NULL);
}
