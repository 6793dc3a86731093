/* The target's landmark anchors (avm_fit_internal.h): the given landmarks, the others derived
 * from the target curves; the valve axis from the rims. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "avm/avm_template.h"
#include "avm_fit_internal.h"
#include "avm_internal.h"

#include "avm_vec3.h"

AvmStatus avm_fit_target_anchors(AvmContext* ctx, const AvmFitTargets* t, AvmFitAnchors* a) {
  memset(a, 0, sizeof *a);
  AvmFitCurve in, out_rim;
  const AvmPolyline* pin = t->curves[AVM_FIT_CURVE_WALL_INFLOW];
  const AvmPolyline* pout = t->curves[AVM_FIT_CURVE_WALL_OUTFLOW];
  if (!avm_fit_curve_from_points(&in, pin->n_points, pin->points, 1) ||
      !avm_fit_curve_from_points(&out_rim, pout->n_points, pout->points, 1)) {
    avm_fit_curve_free(&in);
    return avm_fail(ctx, AVM_ERR_NO_MEMORY, "fit: out of memory");
  }
  double cin[3], cout[3];
  avm_fit_curve_centroid(&in, cin);
  avm_fit_curve_centroid(&out_rim, cout);
  avm_fit_curve_free(&in);
  avm_fit_curve_free(&out_rim);
  double ax[3] = {cout[0] - cin[0], cout[1] - cin[1], cout[2] - cin[2]};
  double l = sqrt(ax[0] * ax[0] + ax[1] * ax[1] + ax[2] * ax[2]);
  if (!(l > 1.0))
    return avm_fail(ctx, AVM_ERR_FORMAT,
                    "fit: %s: inflow and outflow rims are %.3g mm apart; cannot find the valve axis", t->source, l);
  for (int d = 0; d < 3; ++d) a->axis[d] = ax[d] / l, a->centre[d] = cin[d];

  /* Given landmarks first. */
  for (int i = 0; i < AVM_VALVE_LANDMARK_COUNT; ++i)
    if (t->landmarks && avm_landmarks_find(t->landmarks, avm_valve_landmark_label(i), a->point[i])) a->given[i] = 1;

  /* Commissure c = nearest pair of endpoints of attachment curves c and c+1. */
  for (int c = 0; c < 3; ++c) {
    if (a->given[3 + c]) continue;
    const AvmPolyline *p = t->curves[AVM_FIT_CURVE_ATTACHMENT0 + c], *q = t->curves[AVM_FIT_CURVE_ATTACHMENT0 + (c + 1) % 3];
    const double* pe[2] = {p->points, p->points + 3 * (p->n_points - 1)};
    const double* qe[2] = {q->points, q->points + 3 * (q->n_points - 1)};
    double best = INFINITY;
    for (int i = 0; i < 2; ++i)
      for (int j = 0; j < 2; ++j) {
        double d = avm_dist3(pe[i], qe[j]);
        if (d < best) {
          best = d;
          for (int k = 0; k < 3; ++k) a->point[3 + c][k] = 0.5 * (pe[i][k] + qe[j][k]);
        }
      }
  }
  /* Hinge k = lowest point of attachment curve k along the axis. */
  for (int k = 0; k < 3; ++k) {
    if (a->given[k]) continue;
    AvmFitCurve att;
    const AvmPolyline* p = t->curves[AVM_FIT_CURVE_ATTACHMENT0 + k];
    if (!avm_fit_curve_from_points(&att, p->n_points, p->points, 0)) return avm_fail(ctx, AVM_ERR_NO_MEMORY, "fit: out of memory");
    double low = INFINITY;
    for (int i = 0; i <= 1000; ++i) {
      double pt[3];
      avm_fit_curve_eval(&att, att.length * i / 1000.0, pt);
      double h = (pt[0] - cin[0]) * a->axis[0] + (pt[1] - cin[1]) * a->axis[1] + (pt[2] - cin[2]) * a->axis[2];
      if (h < low) low = h, memcpy(a->point[k], pt, sizeof pt);
    }
    avm_fit_curve_free(&att);
  }
  return AVM_OK;
}
