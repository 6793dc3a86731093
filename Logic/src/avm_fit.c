/* Template fitting, Algorithm 1: control flow of the five stages (avm_fit.h). Stages 1, 3
 * and 4 solve through the Ceres bridge; stages 2 and 5 are here. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "avm_fit_internal.h"
#include "avm_internal.h"

/* Corner sine below which a quad counts as folded by the safeguard (sin 10 degrees). */
static const double kFoldSine = 0.17;

/* Share of the overall progress per stage. */
static const double kStageShare[AVM_FIT_STAGE_COUNT] = {0.02, 0.03, 0.45, 0.40, 0.10};

static double stage_start(int stage) {
  double f = 0;
  for (int i = 1; i < stage; ++i) f += kStageShare[i - 1];
  return f;
}

int avm_fit_report(AvmFitState* s, int stage, int component, const AvmFitTerms* terms, double mean_distance,
                   double fraction) {
  if (!s->progress) return 0;
  AvmFitProgress p;
  memset(&p, 0, sizeof p);
  p.stage = stage;
  p.stage_name = avm_fit_stage_name(stage);
  p.iteration = s->iteration++;
  p.stage_iteration = s->stage_iteration++;
  p.component = component;
  p.fraction = fraction < 0 ? 0 : fraction > 1 ? 1 : fraction;
  if (terms) {
    p.cost_chamfer = terms->v[AVM_TERM_CHAMFER];
    p.cost_smoothness = terms->v[AVM_TERM_SMOOTHNESS];
    p.cost_flatness = terms->v[AVM_TERM_FLATNESS];
    p.cost_aspect = terms->v[AVM_TERM_ASPECT];
    p.cost_angle = terms->v[AVM_TERM_ANGLE];
    p.cost_boundary = terms->v[AVM_TERM_BOUNDARY];
    for (int i = 0; i < AVM_TERM_COUNT; ++i) p.cost_total += terms->v[i];
  }
  p.mean_distance = mean_distance;
  p.node_count = s->n_nodes;
  p.points = s->x;
  if (s->progress(s->user, &p) != 0) s->cancelled = 1;
  return s->cancelled;
}

double avm_fit_update_closest(AvmFitState* s, int c) {
  double sum = 0;
  const AvmSurface* surf = s->surface[c];
  for (size_t k = 0; k < s->comp_node_count[c]; ++k) {
    int32_t i = s->comp_nodes[c][k];
    size_t tri = 0;
    sum += avm_bvh_closest(s->bvh[c], s->x + 3 * i, s->closest + 3 * i, &tri);
    const int32_t* t = surf->triangles + 3 * tri;
    const double *a = surf->points + 3 * t[0], *b = surf->points + 3 * t[1], *cc = surf->points + 3 * t[2];
    double u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, v[3] = {cc[0] - a[0], cc[1] - a[1], cc[2] - a[2]};
    double n[3] = {u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]};
    double l = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    for (int d = 0; d < 3; ++d) s->normal[3 * i + d] = l > 0 ? n[d] / l : 0.0;
  }
  return s->comp_node_count[c] ? sum / (double)s->comp_node_count[c] : 0.0;
}

/* ------------------------------------------------------------ state set-up */

static void state_free(AvmFitState* s) {
  free(s->x);
  free(s->x_ref);
  free(s->y);
  free(s->umbrella_ref);
  free(s->closest);
  free(s->normal);
  free(s->node_component);
  free(s->quad_component);
  free(s->role);
  free(s->nbr_offset);
  free(s->nbr);
  for (int c = 0; c < AVM_COMPONENT_COUNT; ++c) {
    avm_bvh_destroy(s->bvh[c]);
    free(s->comp_nodes[c]);
    free(s->comp_quads[c]);
  }
}

static AvmStatus build_neighbours(AvmFitState* s) {
  const size_t n = s->n_nodes;
  int32_t* cap = (int32_t*)calloc(n + 1, sizeof(int32_t));
  if (!cap) return avm_fail(s->ctx, AVM_ERR_NO_MEMORY, "fit: out of memory");
  for (size_t q = 0; q < s->n_quads; ++q)
    for (int k = 0; k < 4; ++k) cap[s->quads[4 * q + k] + 1] += 2;
  for (size_t i = 0; i < n; ++i) cap[i + 1] += cap[i];
  int32_t* deg = (int32_t*)calloc(n, sizeof(int32_t));
  int32_t* tmp = (int32_t*)malloc(((size_t)cap[n] + 1) * sizeof(int32_t));
  s->nbr_offset = (int32_t*)malloc((n + 1) * sizeof(int32_t));
  s->nbr = (int32_t*)malloc(((size_t)cap[n] + 1) * sizeof(int32_t));
  if (!deg || !tmp || !s->nbr_offset || !s->nbr) {
    free(cap), free(deg), free(tmp);
    return avm_fail(s->ctx, AVM_ERR_NO_MEMORY, "fit: out of memory");
  }
  for (size_t q = 0; q < s->n_quads; ++q)
    for (int k = 0; k < 4; ++k) {
      int32_t a = s->quads[4 * q + k], b = s->quads[4 * q + (k + 1) % 4];
      int32_t ends[2][2] = {{a, b}, {b, a}};
      for (int e = 0; e < 2; ++e) {
        int32_t i = ends[e][0], j = ends[e][1], found = 0;
        for (int32_t m = 0; m < deg[i]; ++m) found |= tmp[cap[i] + m] == j;
        if (!found) tmp[cap[i] + deg[i]++] = j;
      }
    }
  s->nbr_offset[0] = 0;
  for (size_t i = 0; i < n; ++i) {
    memcpy(s->nbr + s->nbr_offset[i], tmp + cap[i], (size_t)deg[i] * sizeof(int32_t));
    s->nbr_offset[i + 1] = s->nbr_offset[i] + deg[i];
  }
  free(cap), free(deg), free(tmp);
  return AVM_OK;
}

static AvmStatus state_init(AvmFitState* s, AvmContext* ctx, const AvmQuadMesh* templ, const AvmFitTargets* t,
                            const AvmFitParams* p) {
  memset(s, 0, sizeof *s);
  s->ctx = ctx;
  s->params = p;
  s->n_nodes = templ->n_points;
  s->n_quads = templ->n_quads;
  s->x0 = templ->points;
  s->quads = templ->quads;
  const size_t n = s->n_nodes;
  s->x = (double*)calloc(3 * n, sizeof(double));
  s->x_ref = (double*)calloc(3 * n, sizeof(double));
  s->y = (double*)calloc(3 * n, sizeof(double));
  s->umbrella_ref = (double*)calloc(3 * n, sizeof(double));
  s->closest = (double*)calloc(3 * n, sizeof(double));
  s->normal = (double*)calloc(3 * n, sizeof(double));
  s->node_component = (int32_t*)malloc(n * sizeof(int32_t));
  s->quad_component = (int32_t*)malloc((s->n_quads + 1) * sizeof(int32_t));
  s->role = (uint8_t*)calloc(n, 1);
  if (!s->x || !s->x_ref || !s->y || !s->umbrella_ref || !s->closest || !s->normal || !s->node_component || !s->quad_component || !s->role)
    return avm_fail(ctx, AVM_ERR_NO_MEMORY, "fit: out of memory for %zu nodes", n);
  memcpy(s->x, s->x0, 3 * n * sizeof(double));
  for (size_t i = 0; i < n; ++i) s->node_component[i] = -1;
  for (size_t q = 0; q < s->n_quads; ++q) {
    int32_t c = templ->component ? templ->component[q] : 0;
    if (c < 0 || c >= AVM_COMPONENT_COUNT)
      return avm_fail(ctx, AVM_ERR_FORMAT, "fit: template quad %zu has component id %d; expected 0..3", q, c);
    s->quad_component[q] = c;
    for (int k = 0; k < 4; ++k) {
      int32_t i = s->quads[4 * q + k];
      if (s->node_component[i] >= 0 && s->node_component[i] != c)
        return avm_fail(ctx, AVM_ERR_FORMAT, "fit: template node %d is shared by components %d and %d", i,
                        s->node_component[i], c);
      s->node_component[i] = c;
    }
  }
  for (int c = 0; c < AVM_COMPONENT_COUNT; ++c) {
    size_t nn = 0, nq = 0;
    for (size_t i = 0; i < n; ++i) nn += s->node_component[i] == c;
    for (size_t q = 0; q < s->n_quads; ++q) nq += s->quad_component[q] == c;
    if (nn == 0)
      return avm_fail(ctx, AVM_ERR_FORMAT, "fit: template has no %s component", avm_component_name(c));
    s->comp_nodes[c] = (int32_t*)malloc(nn * sizeof(int32_t));
    s->comp_quads[c] = (int32_t*)malloc(nq * sizeof(int32_t));
    if (!s->comp_nodes[c] || !s->comp_quads[c]) return avm_fail(ctx, AVM_ERR_NO_MEMORY, "fit: out of memory");
    for (size_t i = 0; i < n; ++i)
      if (s->node_component[i] == c) s->comp_nodes[c][s->comp_node_count[c]++] = (int32_t)i;
    for (size_t q = 0; q < s->n_quads; ++q)
      if (s->quad_component[q] == c) s->comp_quads[c][s->comp_quad_count[c]++] = (int32_t)q;
    const AvmSurface* surf = t->surfaces[c];
    s->surface[c] = surf;
    s->bvh[c] = avm_bvh_build(ctx, surf->points, surf->n_points, surf->triangles, surf->n_triangles);
    if (!s->bvh[c]) return avm_context_status(ctx);
  }
  for (size_t i = 0; i < n; ++i)
    if (s->node_component[i] < 0) return avm_fail(ctx, AVM_ERR_FORMAT, "fit: template node %zu is in no quad", i);
  return build_neighbours(s);
}

/* ------------------------------------------------------------------ stages */

static AvmStatus stage_affine(AvmFitState* s, const AvmQuadMesh* templ, const AvmFitAnchors* a, double* x_affine) {
  size_t n = 0;
  for (size_t i = 0; i < s->n_nodes; ++i) n += s->role[i] == AVM_NODE_POLYLINE;
  n += AVM_VALVE_LANDMARK_COUNT;
  double* src = (double*)malloc(3 * n * sizeof(double));
  double* dst = (double*)malloc(3 * n * sizeof(double));
  double* w = (double*)malloc(n * sizeof(double));
  if (!src || !dst || !w) {
    free(src), free(dst), free(w);
    return avm_fail(s->ctx, AVM_ERR_NO_MEMORY, "fit: out of memory");
  }
  size_t m = 0;
  for (size_t i = 0; i < s->n_nodes; ++i)
    if (s->role[i] == AVM_NODE_POLYLINE) {
      memcpy(src + 3 * m, s->x0 + 3 * i, 3 * sizeof(double));
      memcpy(dst + 3 * m, s->y + 3 * i, 3 * sizeof(double));
      w[m++] = 1.0;
    }
  for (int k = 0; k < AVM_VALVE_LANDMARK_COUNT; ++k) {
    int32_t node = avm_quadmesh_find_landmark(templ, avm_valve_landmark_label(k));
    if (node < 0) continue;
    memcpy(src + 3 * m, s->x0 + 3 * node, 3 * sizeof(double));
    memcpy(dst + 3 * m, a->point[k], 3 * sizeof(double));
    w[m++] = s->params->landmark_weight;
  }
  double A[12];
  AvmStatus st = avm_fit_ceres_affine(s->ctx, m, src, dst, w, s->params->affine_iterations, A);
  if (st == AVM_OK) {
    double det = A[0] * (A[4] * A[8] - A[5] * A[7]) - A[1] * (A[3] * A[8] - A[5] * A[6]) + A[2] * (A[3] * A[7] - A[4] * A[6]);
    if (!(fabs(det) > 1e-6))
      st = avm_fail(s->ctx, AVM_ERR_FORMAT, "fit: the boundary curves collapse the template (affine determinant %.3g)",
                    det);
  }
  if (st == AVM_OK) {
    for (size_t i = 0; i < s->n_nodes; ++i) {
      const double* p = s->x0 + 3 * i;
      for (int r = 0; r < 3; ++r)
        x_affine[3 * i + r] = A[3 * r] * p[0] + A[3 * r + 1] * p[1] + A[3 * r + 2] * p[2] + A[9 + r];
    }
    memcpy(s->x, x_affine, 3 * s->n_nodes * sizeof(double));
    s->stage_iteration = 0;
    avm_fit_report(s, AVM_FIT_STAGE_AFFINE, -1, NULL, -1.0, stage_start(2));
  }
  free(src), free(dst), free(w);
  return st;
}

/* Stage 2: boundary nodes on their partners, interior displacement Laplacian-smoothed by
 * successive over-relaxation (omega 1.8) of D_i <- mean_{j in N(i)} D_j. */
static AvmStatus stage_smoothing(AvmFitState* s, const AvmQuadMesh* templ, const double* xa) {
  const size_t n = s->n_nodes;
  for (size_t i = 0; i < n; ++i)
    if (s->role[i] == AVM_NODE_POLYLINE) memcpy(s->x + 3 * i, s->y + 3 * i, 3 * sizeof(double));
  avm_fit_place_sides(s, templ, xa);
  double* D = (double*)malloc(3 * n * sizeof(double));
  if (!D) return avm_fail(s->ctx, AVM_ERR_NO_MEMORY, "fit: out of memory");
  for (size_t i = 0; i < 3 * n; ++i) D[i] = s->x[i] - xa[i];
  const double omega = 1.8;
  const int sweeps = s->params->smoothing_sweeps, report_every = sweeps / 10 > 0 ? sweeps / 10 : 1;
  s->stage_iteration = 0;
  for (int sweep = 0; sweep < sweeps; ++sweep) {
    for (size_t i = 0; i < n; ++i) {
      if (s->role[i] != AVM_NODE_INTERIOR) continue;
      int32_t b = s->nbr_offset[i], e = s->nbr_offset[i + 1];
      if (e == b) continue;
      for (int d = 0; d < 3; ++d) {
        double m = 0;
        for (int32_t j = b; j < e; ++j) m += D[3 * s->nbr[j] + d];
        m /= (double)(e - b);
        D[3 * i + d] += omega * (m - D[3 * i + d]);
      }
    }
    if ((sweep + 1) % report_every == 0 || sweep + 1 == sweeps) {
      for (size_t i = 0; i < 3 * n; ++i) s->x[i] = xa[i] + D[i];
      if (avm_fit_report(s, AVM_FIT_STAGE_SMOOTHING, -1, NULL, -1.0,
                         stage_start(2) + kStageShare[1] * (sweep + 1) / (double)sweeps)) {
        free(D);
        return avm_fail(s->ctx, AVM_ERR_CANCELLED, "fit: cancelled in stage 2");
      }
    }
  }
  for (size_t i = 0; i < 3 * n; ++i) s->x[i] = xa[i] + D[i];
  free(D);
  for (size_t i = 0; i < n; ++i) { /* reference umbrella vectors of stages 3 and 4 */
    int32_t b = s->nbr_offset[i], e = s->nbr_offset[i + 1];
    for (int d = 0; d < 3; ++d) {
      double m = 0;
      for (int32_t j = b; j < e; ++j) m += s->x[3 * s->nbr[j] + d] - s->x[3 * i + d];
      s->umbrella_ref[3 * i + d] = e > b ? m / (double)(e - b) : 0.0;
    }
  }
  return AVM_OK;
}

/* Stages 3 and 4: one Ceres problem per component, wall first. */
static AvmStatus stage_optimise(AvmFitState* s, int stage) {
  const AvmFitParams* p = s->params;
  const int rounds = stage == AVM_FIT_STAGE_BOUNDARY ? p->boundary_rounds : p->relax_rounds;
  const int iterations = stage == AVM_FIT_STAGE_BOUNDARY ? p->boundary_iterations : p->relax_iterations;
  double f = stage_start(stage);
  s->stage_iteration = 0;
  for (int c = 0; c < AVM_COMPONENT_COUNT && rounds > 0; ++c) {
    s->fraction_base = f;
    s->fraction_span = kStageShare[stage - 1] * (double)s->comp_node_count[c] / (double)s->n_nodes;
    AvmStatus st = avm_fit_ceres_component(s, stage, c, rounds, iterations, stage == AVM_FIT_STAGE_RELAXATION);
    if (st != AVM_OK) return st;
    f += s->fraction_span;
  }
  if (stage == AVM_FIT_STAGE_BOUNDARY) /* the boundary is final from here on */
    for (size_t i = 0; i < s->n_nodes; ++i)
      if (s->role[i] != AVM_NODE_INTERIOR) memcpy(s->x + 3 * i, s->y + 3 * i, 3 * sizeof(double));
  return AVM_OK;
}

/* Smallest signed corner sine of quad q at positions x, about the unit normal n. */
static double quad_min_corner_sine(const double* x, const int32_t* q, const double n[3]) {
  double worst = 1.0;
  for (int k = 0; k < 4; ++k) {
    const double *p = x + 3 * q[k], *a = x + 3 * q[(k + 1) % 4], *b = x + 3 * q[(k + 3) % 4];
    double u[3] = {a[0] - p[0], a[1] - p[1], a[2] - p[2]}, v[3] = {b[0] - p[0], b[1] - p[1], b[2] - p[2]};
    double c[3] = {u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]};
    double lu = sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]), lv = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    double sn = lu > 0 && lv > 0 ? (c[0] * n[0] + c[1] * n[1] + c[2] * n[2]) / (lu * lv) : -1.0;
    if (sn < worst) worst = sn;
  }
  return worst;
}

static void quad_diagonal_normal(const double* x, const int32_t* q, double n[3]) {
  const double *a = x + 3 * q[0], *b = x + 3 * q[1], *c = x + 3 * q[2], *d = x + 3 * q[3];
  double d1[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]}, d2[3] = {d[0] - b[0], d[1] - b[1], d[2] - b[2]};
  n[0] = d1[1] * d2[2] - d1[2] * d2[1];
  n[1] = d1[2] * d2[0] - d1[0] * d2[2];
  n[2] = d1[0] * d2[1] - d1[1] * d2[0];
  double l = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
  for (int k = 0; k < 3; ++k) n[k] = l > 0 ? n[k] / l : 0.0;
}

/* Safeguard of stages 4 and 5: a quad that a stage folded (a corner whose signed sine about
 * the quad's normal before the stage dropped below min_sine while it was above before)
 * gets its interior nodes back from before, repeated until no such quad is left (at most
 * 8 passes). Returns the number of quads restored. */
static size_t restore_folded(AvmFitState* s, const double* before, double min_sine) {
  size_t restored = 0;
  for (int pass = 0; pass < 8; ++pass) {
    size_t now = 0;
    for (size_t q = 0; q < s->n_quads; ++q) {
      const int32_t* quad = s->quads + 4 * q;
      double n[3];
      quad_diagonal_normal(before, quad, n);
      if (quad_min_corner_sine(s->x, quad, n) >= min_sine || quad_min_corner_sine(before, quad, n) < min_sine) continue;
      for (int k = 0; k < 4; ++k)
        if (s->role[quad[k]] == AVM_NODE_INTERIOR) memcpy(s->x + 3 * quad[k], before + 3 * quad[k], 3 * sizeof(double));
      ++now;
    }
    restored += now;
    if (!now) break;
  }
  return restored;
}

/* Stage 5: rounds of a tangential relaxation that restores the stage-4 layout
 * (x_i += lambda * P_t [L(x)_i - L(x_ref)_i], L the umbrella operator, P_t the projection
 * onto the target's tangent plane) followed by the projection of every non-polyline node
 * onto its closest target point. The last operation is a projection. */
static AvmStatus stage_projection(AvmFitState* s) {
  const size_t n = s->n_nodes;
  const double lambda = s->params->projection_relaxation;
  memcpy(s->x_ref, s->x, 3 * n * sizeof(double));
  double* step = (double*)calloc(3 * n, sizeof(double));
  if (!step) return avm_fail(s->ctx, AVM_ERR_NO_MEMORY, "fit: out of memory");
  s->stage_iteration = 0;
  const int rounds = s->params->projection_rounds;
  for (int r = 0; r <= rounds; ++r) {
    if (r > 0) {
      for (size_t i = 0; i < n; ++i) {
        if (s->role[i] != AVM_NODE_INTERIOR) continue;
        int32_t b = s->nbr_offset[i], e = s->nbr_offset[i + 1];
        double delta[3] = {0, 0, 0};
        for (int32_t j = b; j < e; ++j)
          for (int d = 0; d < 3; ++d)
            delta[d] += (s->x[3 * s->nbr[j] + d] - s->x[3 * i + d]) - (s->x_ref[3 * s->nbr[j] + d] - s->x_ref[3 * i + d]);
        const double* nn = s->normal + 3 * i;
        double dn = (delta[0] * nn[0] + delta[1] * nn[1] + delta[2] * nn[2]);
        for (int d = 0; d < 3; ++d) step[3 * i + d] = lambda * (delta[d] - dn * nn[d]) / (double)(e > b ? e - b : 1);
      }
      for (size_t i = 0; i < n; ++i)
        if (s->role[i] == AVM_NODE_INTERIOR)
          for (int d = 0; d < 3; ++d) s->x[3 * i + d] += step[3 * i + d];
    }
    double mean = 0;
    for (int c = 0; c < AVM_COMPONENT_COUNT; ++c)
      mean += avm_fit_update_closest(s, c) * (double)s->comp_node_count[c] / (double)n;
    for (size_t i = 0; i < n; ++i)
      if (s->role[i] != AVM_NODE_POLYLINE) memcpy(s->x + 3 * i, s->closest + 3 * i, 3 * sizeof(double));
    if (avm_fit_report(s, AVM_FIT_STAGE_PROJECTION, -1, NULL, mean,
                       stage_start(5) + kStageShare[4] * (r + 1) / (double)(rounds + 1))) {
      free(step);
      return avm_fail(s->ctx, AVM_ERR_CANCELLED, "fit: cancelled in stage 5");
    }
  }
  free(step);
  return AVM_OK;
}

AvmStatus avm_fit_run(AvmContext* ctx, const AvmQuadMesh* templ, const AvmFitTargets* targets,
                      const AvmFitParams* params, AvmFitProgressFn progress, void* user, AvmQuadMesh** out) {
  if (!templ || !out) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "fit: NULL template or output");
  *out = NULL;
  AvmFitParams defaults;
  if (!params) avm_fit_params_default(&defaults), params = &defaults;
  AvmStatus st = avm_fit_params_validate(ctx, params);
  if (st == AVM_OK) st = avm_fit_check_presence(ctx, targets);
  if (st != AVM_OK) return st;

  AvmFitState s;
  st = state_init(&s, ctx, templ, targets, params);
  if (st == AVM_OK) st = avm_fit_check_targets_with(ctx, targets, params, s.bvh);
  AvmFitAnchors anchors;
  if (st == AVM_OK) st = avm_fit_target_anchors(ctx, targets, &anchors);
  if (st == AVM_OK) st = avm_fit_boundary_partners(&s, templ, targets, &anchors);
  s.progress = progress;
  s.user = user;
  double* xa = st == AVM_OK ? (double*)malloc(3 * s.n_nodes * sizeof(double)) : NULL;
  if (st == AVM_OK && !xa) st = avm_fail(ctx, AVM_ERR_NO_MEMORY, "fit: out of memory");
  int started = 0;
  if (st == AVM_OK) {
    st = stage_affine(&s, templ, &anchors, xa);
    started = st == AVM_OK;
    if (st == AVM_OK && s.cancelled) st = avm_fail(ctx, AVM_ERR_CANCELLED, "fit: cancelled in stage 1");
  }
  if (st == AVM_OK) st = stage_smoothing(&s, templ, xa);
  if (st == AVM_OK) st = stage_optimise(&s, AVM_FIT_STAGE_BOUNDARY);
  double* before = st == AVM_OK ? (double*)malloc(3 * s.n_nodes * sizeof(double)) : NULL;
  if (st == AVM_OK && !before) st = avm_fail(ctx, AVM_ERR_NO_MEMORY, "fit: out of memory");
  if (st == AVM_OK) {
    memcpy(before, s.x, 3 * s.n_nodes * sizeof(double));
    st = stage_optimise(&s, AVM_FIT_STAGE_RELAXATION);
    if (st == AVM_OK) restore_folded(&s, before, kFoldSine);
  }
  if (st == AVM_OK) {
    memcpy(before, s.x, 3 * s.n_nodes * sizeof(double));
    st = stage_projection(&s);
    if (st == AVM_OK && restore_folded(&s, before, kFoldSine) > 0) {
      /* restored nodes come from before the projection: put them back on the surface */
      for (int c = 0; c < AVM_COMPONENT_COUNT; ++c) avm_fit_update_closest(&s, c);
      for (size_t i = 0; i < s.n_nodes; ++i)
        if (s.role[i] == AVM_NODE_INTERIOR) memcpy(s.x + 3 * i, s.closest + 3 * i, 3 * sizeof(double));
    }
  }
  free(before);
  if (st == AVM_OK && !avm_all_finite(s.x, 3 * s.n_nodes))
    st = avm_fail(ctx, AVM_ERR_NUMERIC, "fit: node positions became non-finite");
  if ((st == AVM_OK || (st == AVM_ERR_CANCELLED && started)) && avm_all_finite(s.x, 3 * s.n_nodes)) {
    AvmContext* scratch = avm_context_create();
    AvmQuadMesh* mesh = avm_quadmesh_clone(scratch ? scratch : ctx, templ);
    if (mesh && avm_quadmesh_set_points(scratch ? scratch : ctx, mesh, s.x) == AVM_OK)
      *out = mesh;
    else {
      avm_quadmesh_destroy(mesh);
      if (st == AVM_OK) st = avm_fail(ctx, AVM_ERR_NO_MEMORY, "fit: out of memory for the output mesh");
    }
    avm_context_destroy(scratch);
  }
  free(xa);
  state_free(&s);
  return st;
}
