/* The corner barrier of stages 3-5 (not a test): avm_fit_run() with the default template on stress
 * cases of both families (fit_stress_cases.h), params.corner_barrier as given, one JSON line per
 * case: the corner counts each of stages 3, 4 and 5 reports when it opens and closes (invalid at
 * the start, at the end, valid ones lost), Ceres steps tried and rejected, the nodes stage 5 left
 * off their surface, each stage's wall-clock time (between its opening and closing reports), the
 * valid corners lost over stages 3-5 and over stages 3-6 measured here independently
 * (fsc_corner_validity on the positions of stage 3's opening report, stage 5's closing report and
 * the fitted mesh), and the bars of fsc_measure (Hausdorff when the noise is 0).
 * Usage: bench_fit_barrier OUT.jsonl [cases_per_family] [triangles] [noise_mm] [first] [corner_barrier]
 * [name=value ...] (fit_bench_common.h: e.g. place_template=1 for the barrier with the placement). */
#include "fit_bench_common.h"

typedef struct StageLog {
  long long invalid_start, invalid_end, lost, steps, rejected, unreached, pulled;
  double t_open, t_close;
} StageLog;

typedef struct Run {
  StageLog st[AVM_FIT_STAGE_COUNT + 1];
  double* x3;  /* positions when stage 3 opened */
  double* x5;  /* positions when stage 5 closed */
  size_t n;
} Run;

static int on_progress(void* user, const AvmFitProgress* p) {
  Run* r = (Run*)user;
  if (p->stage < 1 || p->stage > AVM_FIT_STAGE_COUNT || p->invalid_corners < 0) return 0;
  StageLog* s = r->st + p->stage;
  double** keep = NULL;
  if (p->corners_lost < 0) { /* opening report */
    s->invalid_start = p->invalid_corners, s->t_open = fbc_now();
    if (p->stage == AVM_FIT_STAGE_BOUNDARY) keep = &r->x3;
  } else {
    s->invalid_end = p->invalid_corners, s->lost = p->corners_lost, s->t_close = fbc_now();
    s->steps = p->steps_tried, s->rejected = p->steps_rejected, s->unreached = p->unreached_nodes;
    s->pulled = p->nodes_pulled_back;
    if (p->stage == AVM_FIT_STAGE_PROJECTION) keep = &r->x5;
  }
  if (keep) {
    if (!*keep) *keep = (double*)malloc(3 * p->node_count * sizeof(double));
    if (*keep) memcpy(*keep, p->points, 3 * p->node_count * sizeof(double));
    r->n = p->node_count;
  }
  return 0;
}

/* Corners valid at a and invalid at b (margins 1e-9 apart absorb rounding). */
static size_t lost_between(const AvmQuadMesh* m, const double* a, const double* b) {
  const size_t nq = avm_quadmesh_quad_count(m);
  unsigned char* va = (unsigned char*)malloc(4 * nq);
  unsigned char* vb = (unsigned char*)malloc(4 * nq);
  fsc_corner_validity(m, a, FSC_FOLD_MARGIN + 1e-9, va);
  fsc_corner_validity(m, b, FSC_FOLD_MARGIN - 1e-9, vb);
  size_t lost = 0;
  for (size_t k = 0; k < 4 * nq; ++k) lost += va[k] && !vb[k];
  free(va), free(vb);
  return lost;
}

/* One case: the fit with the progress log, one JSON line. */
static void run_case(const FbcCase* cs) {
  AvmContext* ctx = cs->ctx;
  const AvmFitTargets* t = cs->targets;
  const int family = cs->family, i = cs->index;
  const double noise = cs->noise_mm;
  FILE* out = cs->out;
  if (!t) return;
  Run run;
  memset(&run, 0, sizeof run);
  AvmQuadMesh* fit = NULL;
  const double t0 = fbc_now();
  AvmStatus st = avm_fit_run(ctx, cs->templ, t, cs->params, on_progress, &run, &fit);
  const double seconds = fbc_now() - t0;
  if (st != AVM_OK) {
    fprintf(out, "{\"family\":%d,\"case\":%d,\"barrier\":%d,\"status\":\"%s\",\"message\":\"%s\"}\n", family, i,
            cs->params->corner_barrier, avm_status_name(st), avm_context_message(ctx));
  } else {
    FscBars b = fsc_measure(ctx, fit, t, noise == 0);
    const long long lost35 = run.x3 && run.x5 ? (long long)lost_between(fit, run.x3, run.x5) : -1;
    const long long lost36 = run.x3 ? (long long)lost_between(fit, run.x3, avm_quadmesh_points(fit)) : -1;
    fprintf(out,
            "{\"family\":%d,\"case\":%d,\"barrier\":%d,\"mesher\":%d,\"hinge_to_rim_mm\":%.3f,\"noise_mm\":%.3g,"
            "\"fit_seconds\":%.3f,\"lost_3_5\":%lld,\"lost_3_6\":%lld,\"inverted\":%zu,\"folded\":%zu,"
            "\"angle_share\":%.5f,\"aspect_median\":[%.4f,%.4f,%.4f,%.4f],\"aspect_worst\":%.4f,"
            "\"hausdorff_mm\":%.4f,\"surface_max_mm\":%.3g,\"curve_max_mm\":%.3g,\"landmark_max_mm\":%.4f,\"stages\":{",
            family, i, cs->params->corner_barrier, cs->info.mesher, cs->info.hinge_to_rim_mm, noise, seconds, lost35, lost36,
            b.inverted, b.folded, b.angle_share, b.aspect_median[0], b.aspect_median[1], b.aspect_median[2],
            b.aspect_median[3], b.aspect_worst, noise == 0 ? b.hausdorff : -1.0, b.surface_max, b.curve_max,
            b.landmark_max);
    for (int s = AVM_FIT_STAGE_BOUNDARY; s <= AVM_FIT_STAGE_PROJECTION; ++s) {
      const StageLog* l = run.st + s;
      fprintf(out,
              "%s\"%d\":{\"invalid_start\":%lld,\"invalid_end\":%lld,\"lost\":%lld,\"steps\":%lld,\"rejected\":%lld,"
              "\"unreached\":%lld,\"pulled\":%lld,\"seconds\":%.3f}",
              s > AVM_FIT_STAGE_BOUNDARY ? "," : "", s, l->invalid_start, l->invalid_end, l->lost, l->steps,
              l->rejected, l->unreached, l->pulled, l->t_close - l->t_open);
    }
    fprintf(out, "}}\n");
  }
  fflush(out);
  free(run.x3), free(run.x5);
  avm_quadmesh_destroy(fit);
}

int main(int argc, char** argv) {
  static const char* const kPositional[] = {"corner_barrier"};
  static const FbcSpec kSpec = {"bench_fit_barrier",
                                "usage: bench_fit_barrier OUT.jsonl [cases_per_family] [triangles] [noise_mm] [first] "
                                "[corner_barrier] [name=value ...]",
                                10, 0.0, kPositional, 1, 0};
  return fbc_main(argc, argv, &kSpec, run_case, NULL);
}
