/* Fit parameters: the one place the defaults live (documented in avm_fit.h), and names. */
#include <math.h>
#include <string.h>

#include "avm/avm_fit.h"

void avm_fit_params_default(AvmFitParams* p) {
  memset(p, 0, sizeof *p);
  p->affine_iterations = 20;
  p->landmark_weight = 10.0;
  p->smoothing_sweeps = 150;
  p->boundary_rounds = 4;
  p->boundary_iterations = 4;
  p->boundary_weight = 100.0;
  p->relax_rounds = 1;
  p->relax_iterations = 2;
  p->chamfer_weight = 1.0;
  p->chamfer_tangential = 0.1;
  p->smoothness_weight = 0.05;
  p->flatness_weight = 0.1;
  p->aspect_weight = 0.5;
  p->angle_weight = 0.5;
  p->grading_weight = 0.5;
  p->corner_barrier = 0;
  p->projection_rounds = 8;
  p->projection_relaxation = 0.5;
  p->quality_sweeps = 12;
  p->quality_boundary = 1;
  p->quality_untangle = 1;
  p->quality_target_normal = 0;
  p->quality_aspect = 0;
  p->max_curve_distance = 3.0;
  p->num_threads = 2;
  p->adapt_wall_rows = 0;
  p->adapt_leaflet_rows = 1;
  p->place_template = 0;
}

static AvmStatus check_count(AvmContext* ctx, const char* name, int32_t v, int32_t lo, int32_t hi) {
  if (v < lo || v > hi)
    return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "fit parameters: %s = %d must be in %d..%d", name, v, lo, hi);
  return AVM_OK;
}

static AvmStatus check_weight(AvmContext* ctx, const char* name, double v, double hi) {
  if (!isfinite(v) || v < 0 || v > hi)
    return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "fit parameters: %s = %g must be finite in 0..%g", name, v, hi);
  return AVM_OK;
}

AvmStatus avm_fit_params_validate(AvmContext* ctx, const AvmFitParams* p) {
  if (!p) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "fit parameters: NULL");
  AvmStatus st = AVM_OK;
#define COUNT(f, lo, hi) \
  if (st == AVM_OK) st = check_count(ctx, #f, p->f, lo, hi)
#define WEIGHT(f, hi) \
  if (st == AVM_OK) st = check_weight(ctx, #f, p->f, hi)
  COUNT(affine_iterations, 1, 1000);
  COUNT(smoothing_sweeps, 0, 100000);
  COUNT(boundary_rounds, 0, 1000);
  COUNT(boundary_iterations, 1, 1000);
  COUNT(relax_rounds, 0, 1000);
  COUNT(relax_iterations, 1, 1000);
  COUNT(projection_rounds, 0, 1000);
  COUNT(quality_sweeps, 0, 1000);
  COUNT(quality_boundary, 0, 1);
  COUNT(quality_untangle, 0, 1);
  COUNT(quality_target_normal, 0, 1);
  COUNT(quality_aspect, 0, 1);
  COUNT(num_threads, 1, 256);
  COUNT(adapt_wall_rows, 0, 1);
  COUNT(adapt_leaflet_rows, 0, 1);
  COUNT(place_template, 0, 1);
  COUNT(corner_barrier, 0, 1);
  WEIGHT(landmark_weight, 1e6);
  WEIGHT(boundary_weight, 1e8);
  WEIGHT(chamfer_weight, 1e6);
  WEIGHT(chamfer_tangential, 1.0);
  WEIGHT(smoothness_weight, 1e6);
  WEIGHT(flatness_weight, 1e6);
  WEIGHT(aspect_weight, 1e6);
  WEIGHT(angle_weight, 1e6);
  WEIGHT(grading_weight, 1e6);
  WEIGHT(projection_relaxation, 1.0);
#undef COUNT
#undef WEIGHT
  if (st == AVM_OK && !(isfinite(p->max_curve_distance) && p->max_curve_distance > 0))
    st = avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "fit parameters: max_curve_distance = %g must be > 0",
                  p->max_curve_distance);
  return st;
}

const char* avm_fit_stage_name(int stage) {
  static const char* const names[] = {"affine", "smoothing", "boundary", "relaxation", "projection", "quality"};
  return stage >= 1 && stage <= AVM_FIT_STAGE_COUNT ? names[stage - 1] : NULL;
}

static const char* const kCurveNames[AVM_FIT_CURVE_COUNT] = {
    "wall_inflow",        "wall_outflow",       "leaflet0_attachment", "leaflet1_attachment",
    "leaflet2_attachment", "leaflet0_free_edge", "leaflet1_free_edge",  "leaflet2_free_edge"};

const char* avm_fit_curve_name(int index) {
  return index >= 0 && index < AVM_FIT_CURVE_COUNT ? kCurveNames[index] : NULL;
}

int avm_fit_curve_index(const char* name) {
  if (!name) return -1;
  for (int i = 0; i < AVM_FIT_CURVE_COUNT; ++i)
    if (strcmp(name, kCurveNames[i]) == 0) return i;
  return -1;
}
