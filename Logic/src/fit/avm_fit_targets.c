/* Fit targets: ownership, the case-folder reader and the consistency checks (avm_fit.h). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "avm/avm_io.h"
#include "avm/avm_markups.h"
#include "avm_closest_point.h"
#include "avm_fit_internal.h"
#include "avm_internal.h"
#include "avm_vec3.h"

AvmFitTargets* avm_fit_targets_create(AvmContext* ctx) {
  AvmFitTargets* t = (AvmFitTargets*)calloc(1, sizeof *t);
  if (!t) avm_fail(ctx, AVM_ERR_NO_MEMORY, "fit: out of memory for targets");
  return t;
}

void avm_fit_targets_destroy(AvmFitTargets* t) {
  if (!t) return;
  for (int c = 0; c < AVM_COMPONENT_COUNT; ++c) avm_surface_destroy(t->surfaces[c]);
  for (int i = 0; i < AVM_FIT_CURVE_COUNT; ++i) avm_polyline_destroy(t->curves[i]);
  avm_landmarks_destroy(t->landmarks);
  free(t);
}

static int file_exists(const char* path) { return access(path, R_OK) == 0; }

AvmStatus avm_fit_load_case(AvmContext* ctx, const char* dir, AvmFitTargets** out) {
  if (!dir || !out) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "fit: NULL case folder or output");
  *out = NULL;
  AvmFitTargets* t = avm_fit_targets_create(ctx);
  if (!t) return AVM_ERR_NO_MEMORY;
  snprintf(t->source, sizeof t->source, "%s", dir);
  char path[4096];
  AvmStatus st = AVM_OK;
  for (int c = 0; c < AVM_COMPONENT_COUNT && st == AVM_OK; ++c) {
    snprintf(path, sizeof path, "%s/%s.vtp", dir, avm_component_name(c));
    if (!file_exists(path))
      st = avm_fail(ctx, AVM_ERR_IO, "%s: missing target surface of component %s", path, avm_component_name(c));
    else
      st = avm_surface_read(ctx, path, &t->surfaces[c]);
  }
  for (int i = 0; i < AVM_FIT_CURVE_COUNT && st == AVM_OK; ++i) {
    snprintf(path, sizeof path, "%s/%s.mrk.json", dir, avm_fit_curve_name(i));
    if (!file_exists(path))
      st = avm_fail(ctx, AVM_ERR_IO, "%s: missing target curve %s", path, avm_fit_curve_name(i));
    else
      st = avm_markups_read_curve(ctx, path, &t->curves[i]);
  }
  snprintf(path, sizeof path, "%s/landmarks.mrk.json", dir);
  if (st == AVM_OK && file_exists(path)) {
    st = avm_markups_read_landmarks(ctx, path, &t->landmarks);
    if (st == AVM_OK) st = avm_landmarks_require_valve_labels(ctx, path, t->landmarks, 1);
  }
  if (st != AVM_OK) {
    avm_fit_targets_destroy(t);
    return st;
  }
  *out = t;
  return AVM_OK;
}

/* Which surfaces a curve must lie on: rims the wall; attachments leaflet k and the wall;
 * free edges leaflet k. */
static int curve_surfaces(int i, int out[2]) {
  if (i <= AVM_FIT_CURVE_WALL_OUTFLOW) {
    out[0] = AVM_COMPONENT_WALL;
    return 1;
  }
  if (i < AVM_FIT_CURVE_FREE_EDGE0) {
    out[0] = AVM_COMPONENT_LEAFLET0 + (i - AVM_FIT_CURVE_ATTACHMENT0);
    out[1] = AVM_COMPONENT_WALL;
    return 2;
  }
  out[0] = AVM_COMPONENT_LEAFLET0 + (i - AVM_FIT_CURVE_FREE_EDGE0);
  return 1;
}

static const char* source_of(const AvmFitTargets* t) { return t->source[0] ? t->source : "targets"; }

AvmStatus avm_fit_check_targets_with(AvmContext* ctx, const AvmFitTargets* t, const AvmFitParams* p,
                                     AvmBvh* const* bvh) {
  const char* src = source_of(t);
  for (int i = 0; i < AVM_FIT_CURVE_COUNT; ++i) {
    const AvmPolyline* c = t->curves[i];
    double len = avm_polyline_length(c);
    if (c->n_points < 2 || !(len > 1.0))
      return avm_fail(ctx, AVM_ERR_FORMAT, "%s: curve %s is degenerate (%zu points, %.3g mm long)", src,
                      avm_fit_curve_name(i), c->n_points, len);
    if (i <= AVM_FIT_CURVE_WALL_OUTFLOW) {
      /* A rim must go round: its points must not all lie near one spot or one line. */
      double cen[3] = {0, 0, 0}, far = 0;
      for (size_t k = 0; k < c->n_points; ++k)
        for (int d = 0; d < 3; ++d) cen[d] += c->points[3 * k + d] / (double)c->n_points;
      for (size_t k = 0; k < c->n_points; ++k) {
        double dx = c->points[3 * k] - cen[0], dy = c->points[3 * k + 1] - cen[1], dz = c->points[3 * k + 2] - cen[2];
        double r = sqrt(dx * dx + dy * dy + dz * dz);
        if (r > far) far = r;
      }
      if (c->n_points < 3 || !(far > 1.0))
        return avm_fail(ctx, AVM_ERR_FORMAT, "%s: curve %s is degenerate (a rim needs at least 3 points around the wall)",
                        src, avm_fit_curve_name(i));
    }
    int comps[2], nc = curve_surfaces(i, comps);
    for (int k = 0; k < nc; ++k) {
      double d = avm_fit_curve_surface_distance(c, bvh[comps[k]]);
      if (!(d <= p->max_curve_distance))
        return avm_fail(ctx, AVM_ERR_FORMAT,
                        "%s: curve %s lies %.2f mm (mean) from the %s surface; at most %.2f mm expected "
                        "(wrong curve, wrong surface or a different coordinate system?)",
                        src, avm_fit_curve_name(i), d, avm_component_name(comps[k]), p->max_curve_distance);
    }
  }
  if (t->landmarks) {
    AvmStatus st = avm_landmarks_require_valve_labels(ctx, src, t->landmarks, 1);
    if (st != AVM_OK) return st;
    for (int i = 0; i < AVM_VALVE_LANDMARK_COUNT; ++i) {
      double q[3];
      if (!avm_landmarks_find(t->landmarks, avm_valve_landmark_label(i), q)) continue;
      /* H_k lies on attachment k; C_c on attachments c and c+1. */
      int curve = i < 3 ? AVM_FIT_CURVE_ATTACHMENT0 + i : AVM_FIT_CURVE_ATTACHMENT0 + (i - 3);
      const AvmPolyline* c = t->curves[curve];
      double best = INFINITY;
      for (size_t k = 0; k + 1 < c->n_points; ++k) {
        const double *a = c->points + 3 * k, *b = a + 3;
        double pt[3];
        avm_closest_point_on_segment(q, a, b, pt);
        const double d = avm_dist3(pt, q);
        if (d < best) best = d;
      }
      if (!(best <= p->max_curve_distance))
        return avm_fail(ctx, AVM_ERR_FORMAT, "%s: landmark %s lies %.2f mm from curve %s; at most %.2f mm expected", src,
                        avm_valve_landmark_label(i), best, avm_fit_curve_name(curve), p->max_curve_distance);
    }
  }
  return AVM_OK;
}

AvmStatus avm_fit_check_presence(AvmContext* ctx, const AvmFitTargets* t) {
  if (!t) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "fit: NULL targets");
  const char* src = source_of(t);
  for (int c = 0; c < AVM_COMPONENT_COUNT; ++c)
    if (!t->surfaces[c] || t->surfaces[c]->n_triangles == 0)
      return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "%s: target surface of component %s is missing", src,
                      avm_component_name(c));
  for (int i = 0; i < AVM_FIT_CURVE_COUNT; ++i)
    if (!t->curves[i])
      return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "%s: target curve %s is missing", src, avm_fit_curve_name(i));
  return AVM_OK;
}

AvmStatus avm_fit_check_targets(AvmContext* ctx, const AvmFitTargets* t, const AvmFitParams* params) {
  AvmFitParams defaults;
  if (!params) avm_fit_params_default(&defaults), params = &defaults;
  AvmStatus st = avm_fit_check_presence(ctx, t);
  if (st != AVM_OK) return st;
  AvmBvh* bvh[AVM_COMPONENT_COUNT] = {0};
  for (int c = 0; c < AVM_COMPONENT_COUNT && st == AVM_OK; ++c) {
    const AvmSurface* s = t->surfaces[c];
    bvh[c] = avm_bvh_build(ctx, s->points, s->n_points, s->triangles, s->n_triangles);
    if (!bvh[c]) st = avm_context_status(ctx);
  }
  if (st == AVM_OK) st = avm_fit_check_targets_with(ctx, t, params, bvh);
  for (int c = 0; c < AVM_COMPONENT_COUNT; ++c) avm_bvh_destroy(bvh[c]);
  return st;
}
