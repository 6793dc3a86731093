/* Where the fit's bad quads are (not a test): avm_fit_run() on stress cases (fit_stress_cases.h)
 * with the default template, and per region of the template the quads that fail the fold bar
 * (a corner sine about the area-weighted node normals < FSC_FOLD_MARGIN) or the angle bar (a
 * corner outside [30, 150] degrees), one JSON line per case. Regions: the wall's rows below the
 * crown (inflow rim to attachment row) and above it, each split into columns near a commissure
 * (within 1/6 of a sinus), near a hinge (within 1/6 of the sinus middle) and between; the
 * leaflets' rows beside the attachment line (the first quarter) and the rest, split into the
 * columns near the commissures (first and last sixth) and the middle.
 * Also per case: invalid corners of the fold definition (fsc_corner_validity) at the end of stage 2
 * and of stage 5 (the positions those stages last reported), what stage 2's placement did
 * (avm_fit_run_report), and with noise_mm 0 the two-sided Hausdorff distance to the targets.
 * Usage: bench_fit_where OUT.jsonl [cases_per_family] [triangles] [noise_mm] [first] [adapt_wall_rows]
 * [adapt_leaflet_rows] [name=value ...]: the parameters after `first` override the defaults, for A/B
 * runs (fit_bench_common.h; place_template=1: stage 2 by placement). */
#include "fit_bench_common.h"

enum { kRegions = 12 };
static const char* const kRegionName[kRegions] = {
    "wall_below_commissure", "wall_below_hinge", "wall_below_between", "wall_above_commissure",
    "wall_above_hinge",      "wall_above_between", "leaflet_attach_side", "leaflet_attach_middle",
    "leaflet_rest_side",     "leaflet_rest_middle", "other", "all"};

/* With AVM_WHERE_DUMP: the last positions each stage reported, kept by the progress callback. */
typedef struct StageDump {
  double* x[AVM_FIT_STAGE_COUNT + 1];
  size_t n;
} StageDump;

static int keep_stages(void* user, const AvmFitProgress* p) {
  StageDump* d = (StageDump*)user;
  if (!p->points || p->stage < 1 || p->stage > AVM_FIT_STAGE_COUNT) return 0;
  if (!d->x[p->stage]) d->x[p->stage] = (double*)malloc(3 * p->node_count * sizeof(double));
  if (d->x[p->stage]) memcpy(d->x[p->stage], p->points, 3 * p->node_count * sizeof(double));
  d->n = p->node_count;
  return 0;
}

/* Region of quad q (its grid cell from the component grids). */
static int region_of(const AvmQuadMesh* m, size_t q) {
  const int32_t comp = avm_quadmesh_components(m)[q];
  const AvmComponentGrid* g = avm_quadmesh_find_grid(m, comp);
  if (!g) return 10;
  const int32_t local = (int32_t)q - g->first_cell;
  const int32_t cu = g->periodic_u ? g->nu : g->nu - 1, cv = g->nv - 1;
  if (local < 0 || local >= cu * cv) return 10;
  const int32_t i = local % cu, j = local / cu;
  if (comp == AVM_COMPONENT_WALL) {
    const int32_t crown = cv / 2, m3 = g->nu / 3, in_sinus = i % m3;
    const int32_t from_c = in_sinus < m3 - in_sinus ? in_sinus : m3 - in_sinus - 1;
    const int32_t from_h = abs(2 * in_sinus + 1 - m3) / 2;
    const int band = from_c < m3 / 6 ? 0 : from_h < m3 / 6 ? 1 : 2;
    return (j < crown ? 0 : 3) + band;
  }
  const int side = i < cu / 6 || i >= cu - cu / 6;
  return (j < (cv + 3) / 4 ? 6 : 8) + (side ? 0 : 1);
}

/* One case: the fit, its bad quads per region and the stage counts, one JSON line. */
static void run_case(const FbcCase* cs) {
  AvmContext* ctx = cs->ctx;
  const AvmFitTargets* t = cs->targets;
  const int family = cs->family, i = cs->index;
  const double noise = cs->noise_mm;
  FILE* out = cs->out;
  if (!t) return;
  AvmQuadMesh* fit = NULL;
  const double t0 = fbc_now();
  StageDump sd = {{0}, 0};
  const char* dump = getenv("AVM_WHERE_DUMP"); /* folder: the fitted nodes as text, for a closer look */
  AvmFitPlaceReport place;
  AvmStatus st = avm_fit_run_report(ctx, cs->templ, t, cs->params, keep_stages, &sd, &fit, &place);
  const double seconds = fbc_now() - t0;
  if (st != AVM_OK) {
    fprintf(out, "{\"family\":%d,\"case\":%d,\"status\":\"%s\"}\n", family, i, avm_status_name(st));
    for (int stage = 0; stage <= AVM_FIT_STAGE_COUNT; ++stage) free(sd.x[stage]);
    return;
  }
  FscBars b = fsc_measure(ctx, fit, t, noise == 0);
  const size_t n = avm_quadmesh_point_count(fit), nq = avm_quadmesh_quad_count(fit);
  size_t invalid_stage[3] = {0, 0, 0}; /* after stage 2, stage 5, at the end */
  {
    unsigned char* valid = (unsigned char*)malloc(4 * nq);
    const double* at[3] = {sd.x[AVM_FIT_STAGE_SMOOTHING], sd.x[AVM_FIT_STAGE_PROJECTION], avm_quadmesh_points(fit)};
    for (int k = 0; k < 3; ++k) invalid_stage[k] = at[k] ? fsc_corner_validity(fit, at[k], FSC_FOLD_MARGIN, valid) : 0;
    free(valid);
  }
  const double* x = avm_quadmesh_points(fit);
  const int32_t* q = avm_quadmesh_quads(fit);
  double* dirs = (double*)malloc(3 * n * sizeof(double));
  double* lo = (double*)malloc(nq * sizeof(double));
  double* hi = (double*)malloc(nq * sizeof(double));
  for (int stage = 0; dump && stage <= AVM_FIT_STAGE_COUNT; ++stage) {
    const double* xs = stage == 0 ? x : sd.x[stage];
    if (!xs) continue;
    char path[1024];
    snprintf(path, sizeof path, stage ? "%s/f%d_c%d_s%d.txt" : "%s/f%d_c%d.txt", dump, family, i, stage);
    FILE* f = fopen(path, "w");
    for (size_t k = 0; f && k < n; ++k) fprintf(f, "%.6f %.6f %.6f\n", xs[3 * k], xs[3 * k + 1], xs[3 * k + 2]);
    if (f) fclose(f);
  }
  for (int stage = 0; stage <= AVM_FIT_STAGE_COUNT; ++stage) free(sd.x[stage]);
  fsc_node_directions(fit, dirs);
  avm_quad_quality(ctx, fit, AVM_QUAD_MIN_ANGLE, lo);
  avm_quad_quality(ctx, fit, AVM_QUAD_MAX_ANGLE, hi);
  size_t folded[kRegions] = {0}, angle[kRegions] = {0}, quads[kRegions] = {0};
  for (size_t k = 0; k < nq; ++k) {
    double worst = 1;
    for (int j = 0; j < 4; ++j) {
      const double *p = x + 3 * q[4 * k + j], *a = x + 3 * q[4 * k + (j + 1) % 4], *c = x + 3 * q[4 * k + (j + 3) % 4];
      const double* d = dirs + 3 * q[4 * k + j];
      double u[3] = {a[0] - p[0], a[1] - p[1], a[2] - p[2]}, e[3] = {c[0] - p[0], c[1] - p[1], c[2] - p[2]};
      double cr[3] = {u[1] * e[2] - u[2] * e[1], u[2] * e[0] - u[0] * e[2], u[0] * e[1] - u[1] * e[0]};
      double l = sqrt((u[0] * u[0] + u[1] * u[1] + u[2] * u[2]) * (e[0] * e[0] + e[1] * e[1] + e[2] * e[2]));
      double s = l > 0 ? (cr[0] * d[0] + cr[1] * d[1] + cr[2] * d[2]) / l : -1;
      if (s < worst) worst = s;
    }
    const int r = region_of(fit, k);
    ++quads[r], ++quads[kRegions - 1];
    if (worst < FSC_FOLD_MARGIN) ++folded[r], ++folded[kRegions - 1];
    if (!(lo[k] >= FSC_ANGLE_LO && hi[k] <= FSC_ANGLE_HI)) ++angle[r], ++angle[kRegions - 1];
  }
  fprintf(out,
          "{\"family\":%d,\"case\":%d,\"mesher\":%d,\"hinge_to_rim_mm\":%.3f,\"opening\":%.3f,\"crown\":%.3f,"
          "\"fit_seconds\":%.3f,\"inverted\":%zu,\"folded\":%zu,\"angle_share\":%.5f,\"aspect_worst\":%.4f,"
          "\"aspect_median\":[%.4f,%.4f,%.4f,%.4f],\"surface_max_mm\":%.3g,\"curve_max_mm\":%.3g,\"landmark_max_mm\":%.4f,"
          "\"hausdorff_mm\":%.4f,\"invalid_corners\":{\"stage2\":%zu,\"stage5\":%zu,\"end\":%zu},"
          "\"place\":{\"placed\":[%d,%d,%d,%d],\"fallback_nodes\":%zu,\"seconds\":%.3f},"
          "\"regions\":{",
          family, i, cs->info.mesher, cs->info.hinge_to_rim_mm, cs->info.opening, cs->info.crown, seconds, b.inverted, b.folded,
          b.angle_share, b.aspect_worst, b.aspect_median[0], b.aspect_median[1], b.aspect_median[2],
          b.aspect_median[3], b.surface_max, b.curve_max, b.landmark_max, noise == 0 ? b.hausdorff : -1.0,
          invalid_stage[0], invalid_stage[1], invalid_stage[2], place.placed[0], place.placed[1], place.placed[2],
          place.placed[3], place.fallback_nodes[0] + place.fallback_nodes[1] + place.fallback_nodes[2] + place.fallback_nodes[3],
          place.seconds);
  for (int r = 0; r < kRegions; ++r)
    fprintf(out, "%s\"%s\":[%zu,%zu,%zu]", r ? "," : "", kRegionName[r], quads[r], folded[r], angle[r]);
  fprintf(out, "}}\n");
  fflush(out);
  free(dirs), free(lo), free(hi);
  avm_quadmesh_destroy(fit);
}

int main(int argc, char** argv) {
  static const char* const kPositional[] = {"adapt_wall_rows", "adapt_leaflet_rows"};
  static const FbcSpec kSpec = {"bench_fit_where",
                                "usage: bench_fit_where OUT.jsonl [cases_per_family] [triangles] [noise_mm] [first] "
                                "[adapt_wall_rows] [adapt_leaflet_rows] [name=value ...]",
                                10, 0.1, kPositional, 2, 0};
  return fbc_main(argc, argv, &kSpec, run_case, NULL);
}
