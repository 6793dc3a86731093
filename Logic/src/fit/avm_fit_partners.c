/* Boundary partners (avm_fit_internal.h): the anchored arc-length correspondence of the template's
 * boundary node sets with the target curves (open sets from commissure to commissure, through a
 * hinge; rims anchored at the commissures' azimuths), and the leaflets' side columns. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "avm/avm_template.h"
#include "avm_fit_internal.h"
#include "avm_internal.h"

#include "avm_vec3.h"

/* A frame about the valve axis: e1, e2 orthonormal, perpendicular to axis. */
typedef struct AxisFrame {
  double centre[3], axis[3], e1[3], e2[3];
} AxisFrame;

static void frame_make(AxisFrame* f, const double centre[3], const double axis[3]) {
  memcpy(f->centre, centre, sizeof f->centre);
  memcpy(f->axis, axis, sizeof f->axis);
  double helper[3] = {1, 0, 0};
  if (fabs(axis[0]) > 0.8) helper[0] = 0, helper[1] = 1;
  double dot = helper[0] * axis[0] + helper[1] * axis[1] + helper[2] * axis[2];
  for (int d = 0; d < 3; ++d) f->e1[d] = helper[d] - dot * axis[d];
  double l = sqrt(f->e1[0] * f->e1[0] + f->e1[1] * f->e1[1] + f->e1[2] * f->e1[2]);
  for (int d = 0; d < 3; ++d) f->e1[d] /= l;
  f->e2[0] = axis[1] * f->e1[2] - axis[2] * f->e1[1];
  f->e2[1] = axis[2] * f->e1[0] - axis[0] * f->e1[2];
  f->e2[2] = axis[0] * f->e1[1] - axis[1] * f->e1[0];
}

static double frame_azimuth(const AxisFrame* f, const double p[3]) {
  double v[3] = {p[0] - f->centre[0], p[1] - f->centre[1], p[2] - f->centre[2]};
  return atan2(v[0] * f->e2[0] + v[1] * f->e2[1] + v[2] * f->e2[2], v[0] * f->e1[0] + v[1] * f->e1[1] + v[2] * f->e1[2]);
}

static double wrap_pi(double a) {
  while (a > AVM_PI) a -= 2 * AVM_PI;
  while (a <= -AVM_PI) a += 2 * AVM_PI;
  return a;
}

/* Arc length on a loop where its azimuth equals that of q (the crossing nearest to q). */
static double curve_param_of_azimuth(const AvmFitCurve* c, const AxisFrame* f, const double q[3]) {
  double target = frame_azimuth(f, q), best = INFINITY, best_s = avm_fit_curve_param_of_point(c, q);
  for (size_t i = 0; i + 1 < c->n; ++i) {
    double a0 = frame_azimuth(f, c->p + 3 * i), d = wrap_pi(frame_azimuth(f, c->p + 3 * (i + 1)) - a0);
    double t = wrap_pi(target - a0);
    if (d == 0 || t / d < 0 || t / d > 1) continue;
    double s = c->cum[i] + (t / d) * (c->cum[i + 1] - c->cum[i]), pt[3];
    avm_fit_curve_eval(c, s, pt);
    double dq = avm_dist3(pt, q);
    if (dq < best) best = dq, best_s = s;
  }
  return best_s;
}

static const char* const kCommissure[3] = {"C01", "C12", "C20"}; /* commissure c: leaflets c, c+1 */

/* ------------------------------------------------------- correspondences */

/* Piecewise-linear map u -> s through anchor pairs (U[i], S[i]), i < count, U increasing. */
static double map_anchored(double u, const double* U, const double* S, int count) {
  int i = 0;
  while (i + 2 < count && u > U[i + 1]) ++i;
  double du = U[i + 1] - U[i];
  return S[i] + (du > 0 ? (u - U[i]) / du : 0) * (S[i + 1] - S[i]);
}

static AvmStatus find_set(AvmContext* ctx, const AvmQuadMesh* templ, const char* name, size_t* count, const int32_t** ids) {
  *ids = avm_quadmesh_find_node_set(templ, name, count);
  if (!*ids || *count < 2) return avm_fail(ctx, AVM_ERR_FORMAT, "fit: template has no node set '%s'", name);
  return AVM_OK;
}

static AvmStatus template_landmark(AvmContext* ctx, const AvmQuadMesh* templ, const char* name, int32_t* node) {
  *node = avm_quadmesh_find_landmark(templ, name);
  if (*node < 0 || (size_t)*node >= templ->n_points)
    return avm_fail(ctx, AVM_ERR_FORMAT, "fit: template has no landmark '%s'", name);
  return AVM_OK;
}

/* An open node set from commissure cs to commissure ce (and through hinge h when h >= 0):
 * template polyline = [C_s, nodes..., C_e]; the target curve oriented from C_s to C_e. */
static AvmStatus map_open_set(AvmFitState* s, const AvmQuadMesh* templ, const char* set_name, const AvmPolyline* target,
                              const AvmFitAnchors* a, int cs, int ce, int hinge) {
  size_t n;
  const int32_t* ids;
  AvmStatus st = find_set(s->ctx, templ, set_name, &n, &ids);
  int32_t ncs, nce, nh = -1;
  if (st == AVM_OK) st = template_landmark(s->ctx, templ, kCommissure[cs], &ncs);
  if (st == AVM_OK) st = template_landmark(s->ctx, templ, kCommissure[ce], &nce);
  if (st == AVM_OK && hinge >= 0) {
    char h[4] = {'H', (char)('0' + hinge), 0, 0};
    st = template_landmark(s->ctx, templ, h, &nh);
  }
  if (st != AVM_OK) return st;
  const double* x0 = s->x0;
  double* tp = (double*)malloc(3 * (n + 2) * sizeof(double));
  AvmFitCurve tc = {0};
  AvmFitDrawnCurve gc = {{0}, {0}, NULL, 0};
  if (!tp) return avm_fail(s->ctx, AVM_ERR_NO_MEMORY, "fit: out of memory");
  memcpy(tp, x0 + 3 * ncs, 3 * sizeof(double));
  for (size_t i = 0; i < n; ++i) memcpy(tp + 3 * (i + 1), x0 + 3 * ids[i], 3 * sizeof(double));
  memcpy(tp + 3 * (n + 1), x0 + 3 * nce, 3 * sizeof(double));
  /* Template parameters without dropping duplicates: node i is point i + 1. */
  double* u = (double*)malloc((n + 2) * sizeof(double));
  if (!u || !avm_fit_drawn_make(&gc, target->n_points, target->points, 0) || !avm_fit_curve_from_points(&tc, n + 2, tp, 0)) {
    free(tp), free(u), avm_fit_drawn_free(&gc), avm_fit_curve_free(&tc);
    return avm_fail(s->ctx, AVM_ERR_NO_MEMORY, "fit: out of memory");
  }
  u[0] = 0;
  for (size_t i = 1; i < n + 2; ++i) u[i] = u[i - 1] + avm_dist3(tp + 3 * (i - 1), tp + 3 * i);
  /* Orientation: the target curve must run from commissure cs to commissure ce. */
  if (gc.sm.n < 2) {
    free(tp), free(u), avm_fit_drawn_free(&gc), avm_fit_curve_free(&tc);
    return avm_fail(s->ctx, AVM_ERR_FORMAT, "fit: curve %s is degenerate", target->name);
  }
  const double *g0 = gc.raw.p, *g1 = gc.raw.p + 3 * (gc.raw.n - 1);
  if (avm_dist3(g0, a->point[3 + cs]) + avm_dist3(g1, a->point[3 + ce]) > avm_dist3(g0, a->point[3 + ce]) + avm_dist3(g1, a->point[3 + cs]) &&
      !avm_fit_drawn_reverse(&gc)) {
    free(tp), free(u), avm_fit_drawn_free(&gc), avm_fit_curve_free(&tc);
    return avm_fail(s->ctx, AVM_ERR_NO_MEMORY, "fit: out of memory");
  }
  double U[3], S[3];
  int count = 2;
  U[0] = 0, S[0] = 0;
  if (hinge >= 0) {
    U[1] = avm_fit_curve_param_of_point(&tc, x0 + 3 * nh);
    S[1] = avm_fit_curve_param_of_point(&gc.sm, a->point[hinge]);
    count = 3;
  }
  U[count - 1] = u[n + 1], S[count - 1] = gc.sm.length;
  if (hinge >= 0 && !(S[1] > 0.05 * gc.sm.length && S[1] < 0.95 * gc.sm.length)) {
    st = avm_fail(s->ctx, AVM_ERR_FORMAT,
                  "fit: hinge H%d lies at %.0f%% of curve %s; expected it between the commissures", hinge, 100.0 * S[1] / gc.sm.length, target->name);
  }
  for (size_t i = 0; st == AVM_OK && i < n; ++i) {
    double sp = map_anchored(u[i + 1], U, S, count);
    avm_fit_drawn_eval(&gc, sp, s->y + 3 * ids[i]);
    s->role[ids[i]] = AVM_NODE_POLYLINE;
  }
  free(tp), free(u), avm_fit_drawn_free(&gc), avm_fit_curve_free(&tc);
  return st;
}

/* A rim (closed) anchored at the azimuths of C20, C01, C12 (template columns 0, m, 2m). */
static AvmStatus map_rim(AvmFitState* s, const AvmQuadMesh* templ, const char* set_name, const AvmPolyline* target,
                         const AvmFitAnchors* a, const double tframe_centre[3], const double taxis[3]) {
  size_t n;
  const int32_t* ids;
  AvmStatus st = find_set(s->ctx, templ, set_name, &n, &ids);
  int32_t nc[3];
  for (int c = 0; c < 3 && st == AVM_OK; ++c) st = template_landmark(s->ctx, templ, kCommissure[c], &nc[c]);
  if (st != AVM_OK) return st;
  double* tp = (double*)malloc(3 * n * sizeof(double));
  AvmFitCurve tc = {0};
  AvmFitDrawnCurve gd = {{0}, {0}, NULL, 0};
  if (!tp) return avm_fail(s->ctx, AVM_ERR_NO_MEMORY, "fit: out of memory");
  for (size_t i = 0; i < n; ++i) memcpy(tp + 3 * i, s->x0 + 3 * ids[i], 3 * sizeof(double));
  if (!avm_fit_curve_from_points(&tc, n, tp, 1) || !avm_fit_drawn_make(&gd, target->n_points, target->points, 1)) {
    free(tp), avm_fit_curve_free(&tc), avm_fit_drawn_free(&gd);
    return avm_fail(s->ctx, AVM_ERR_NO_MEMORY, "fit: out of memory");
  }
  if (gd.sm.n < 2) {
    free(tp), avm_fit_curve_free(&tc), avm_fit_drawn_free(&gd);
    return avm_fail(s->ctx, AVM_ERR_FORMAT, "fit: curve %s is degenerate", target->name);
  }
  const AvmFitCurve* gcp = &gd.sm;
  AxisFrame tf, gf;
  frame_make(&tf, tframe_centre, taxis);
  frame_make(&gf, a->centre, a->axis);
  /* Anchor order C20 (column 0), C01, C12 as template columns run. */
  static const int order[3] = {2, 0, 1};
  double U[4], S[4];
  for (int r = 0; r < 2; ++r) {
    for (int i = 0; i < 3; ++i) {
      U[i] = curve_param_of_azimuth(&tc, &tf, s->x0 + 3 * nc[order[i]]);
      S[i] = curve_param_of_azimuth(gcp, &gf, a->point[3 + order[i]]);
    }
    double d1 = fmod(S[1] - S[0] + 2 * gcp->length, gcp->length), d2 = fmod(S[2] - S[0] + 2 * gcp->length, gcp->length);
    if (d1 < d2) break;
    if (!avm_fit_drawn_reverse(&gd)) { /* drawn the other way round */
      free(tp), avm_fit_curve_free(&tc), avm_fit_drawn_free(&gd);
      return avm_fail(s->ctx, AVM_ERR_NO_MEMORY, "fit: out of memory");
    }
  }
  for (int i = 1; i < 3; ++i) {
    U[i] = U[0] + fmod(U[i] - U[0] + 2 * tc.length, tc.length);
    S[i] = S[0] + fmod(S[i] - S[0] + 2 * gcp->length, gcp->length);
  }
  U[3] = U[0] + tc.length, S[3] = S[0] + gcp->length;
  if (!(U[0] < U[1] && U[1] < U[2] && S[0] < S[1] && S[1] < S[2]))
    st = avm_fail(s->ctx, AVM_ERR_FORMAT, "fit: curve %s: commissures do not follow each other around the rim",
                  target->name);
  for (size_t i = 0; st == AVM_OK && i < n; ++i) {
    double ui = U[0] + fmod(tc.cum[i] - U[0] + 2 * tc.length, tc.length);
    avm_fit_drawn_eval(&gd, map_anchored(ui, U, S, 4), s->y + 3 * ids[i]);
    s->role[ids[i]] = AVM_NODE_POLYLINE;
  }
  free(tp), avm_fit_curve_free(&tc), avm_fit_drawn_free(&gd);
  return st;
}

AvmStatus avm_fit_boundary_partners(AvmFitState* s, const AvmQuadMesh* templ, const AvmFitTargets* t,
                                    const AvmFitAnchors* a) {
  char name[64];
  AvmStatus st = AVM_OK;
  for (int k = 0; k < 3 && st == AVM_OK; ++k) {
    int cs = (k + 2) % 3, ce = k; /* leaflet k runs from commissure k-1,k to commissure k,k+1 */
    snprintf(name, sizeof name, "leaflet%d_attachment", k);
    st = map_open_set(s, templ, name, t->curves[AVM_FIT_CURVE_ATTACHMENT0 + k], a, cs, ce, k);
    if (st == AVM_OK) {
      snprintf(name, sizeof name, "wall_attachment%d", k);
      st = map_open_set(s, templ, name, t->curves[AVM_FIT_CURVE_ATTACHMENT0 + k], a, cs, ce, k);
    }
    if (st == AVM_OK) {
      snprintf(name, sizeof name, "leaflet%d_free_edge", k);
      st = map_open_set(s, templ, name, t->curves[AVM_FIT_CURVE_FREE_EDGE0 + k], a, cs, ce, -1);
    }
  }
  if (st != AVM_OK) return st;
  /* Template axis from its own rims. */
  size_t nin, nout;
  const int32_t *in, *out;
  if ((st = find_set(s->ctx, templ, "wall_inflow", &nin, &in)) != AVM_OK) return st;
  if ((st = find_set(s->ctx, templ, "wall_outflow", &nout, &out)) != AVM_OK) return st;
  double cin[3] = {0, 0, 0}, cout[3] = {0, 0, 0}, ax[3];
  for (size_t i = 0; i < nin; ++i)
    for (int d = 0; d < 3; ++d) cin[d] += s->x0[3 * in[i] + d] / (double)nin;
  for (size_t i = 0; i < nout; ++i)
    for (int d = 0; d < 3; ++d) cout[d] += s->x0[3 * out[i] + d] / (double)nout;
  for (int d = 0; d < 3; ++d) ax[d] = cout[d] - cin[d];
  double l = sqrt(ax[0] * ax[0] + ax[1] * ax[1] + ax[2] * ax[2]);
  if (!(l > 0)) return avm_fail(s->ctx, AVM_ERR_FORMAT, "fit: template rims coincide");
  for (int d = 0; d < 3; ++d) ax[d] /= l;
  st = map_rim(s, templ, "wall_inflow", t->curves[AVM_FIT_CURVE_WALL_INFLOW], a, cin, ax);
  if (st == AVM_OK) st = map_rim(s, templ, "wall_outflow", t->curves[AVM_FIT_CURVE_WALL_OUTFLOW], a, cin, ax);
  return st;
}

void avm_fit_place_sides(AvmFitState* s, const AvmQuadMesh* templ, const double* xa) {
  char name[64];
  for (int k = 0; k < 3; ++k)
    for (int side = 0; side < 2; ++side) {
      snprintf(name, sizeof name, side ? "leaflet%d_side_end" : "leaflet%d_side_start", k);
      size_t n;
      const int32_t* ids = avm_quadmesh_find_node_set(templ, name, &n);
      if (!ids || n < 3) continue;
      int32_t a = ids[0], b = ids[n - 1];
      double total = 0, run = 0;
      for (size_t i = 1; i < n; ++i) total += avm_dist3(s->x0 + 3 * ids[i - 1], s->x0 + 3 * ids[i]);
      for (size_t i = 1; i + 1 < n; ++i) {
        run += avm_dist3(s->x0 + 3 * ids[i - 1], s->x0 + 3 * ids[i]);
        double f = total > 0 ? run / total : 0, p[3];
        int32_t id = ids[i];
        for (int d = 0; d < 3; ++d) {
          double da = s->y[3 * a + d] - xa[3 * a + d], db = s->y[3 * b + d] - xa[3 * b + d];
          p[d] = xa[3 * id + d] + (1 - f) * da + f * db;
        }
        if (s->bvh[AVM_COMPONENT_LEAFLET0 + k])
          avm_bvh_closest(s->bvh[AVM_COMPONENT_LEAFLET0 + k], p, s->y + 3 * id, NULL);
        else
          memcpy(s->y + 3 * id, p, sizeof p);
        memcpy(s->x + 3 * id, s->y + 3 * id, 3 * sizeof(double));
        s->role[id] = AVM_NODE_SIDE;
      }
    }
}
