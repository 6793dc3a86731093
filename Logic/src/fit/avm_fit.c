/* Template fitting, Algorithm 1: control flow of the five stages (avm_fit.h). Stages 1, 3
 * and 4 solve through the Ceres bridge; stages 2 and 5 are here. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "avm_fit_internal.h"
#include "avm_internal.h"
#include "avm_vec3.h"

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
    p.cost_grading = terms->v[AVM_TERM_GRADING];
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
    free(s->comp_lines[c]);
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

/* Stages 3 and 4: one Ceres problem per component (avm_fit_ceres_stage). */
static AvmStatus stage_optimise(AvmFitState* s, int stage) {
  const AvmFitParams* p = s->params;
  const int rounds = stage == AVM_FIT_STAGE_BOUNDARY ? p->boundary_rounds : p->relax_rounds;
  const int iterations = stage == AVM_FIT_STAGE_BOUNDARY ? p->boundary_iterations : p->relax_iterations;
  s->stage_iteration = 0;
  if (rounds > 0) {
    AvmStatus st = avm_fit_ceres_stage(s, stage, rounds, iterations, stage == AVM_FIT_STAGE_RELAXATION,
                                       stage_start(stage), kStageShare[stage - 1]);
    if (st != AVM_OK) return st;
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

/* Safeguard of stage 4: a quad that a stage folded (a corner whose signed sine about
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

/* Area-weighted mesh normal per node (sum of the diagonal cross products of its quads),
 * unit length; nodes of the template's consistently oriented grids get consistent normals. */
static void mesh_normals(const AvmFitState* s, const double* x, double* mn) {
  memset(mn, 0, 3 * s->n_nodes * sizeof(double));
  for (size_t q = 0; q < s->n_quads; ++q) {
    const int32_t* quad = s->quads + 4 * q;
    const double *a = x + 3 * quad[0], *b = x + 3 * quad[1], *c = x + 3 * quad[2], *d = x + 3 * quad[3];
    double d1[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]}, d2[3] = {d[0] - b[0], d[1] - b[1], d[2] - b[2]};
    double n[3] = {d1[1] * d2[2] - d1[2] * d2[1], d1[2] * d2[0] - d1[0] * d2[2], d1[0] * d2[1] - d1[1] * d2[0]};
    for (int k = 0; k < 4; ++k)
      for (int e = 0; e < 3; ++e) mn[3 * quad[k] + e] += n[e];
  }
  for (size_t i = 0; i < s->n_nodes; ++i) {
    double* n = mn + 3 * i;
    double l = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    for (int e = 0; e < 3; ++e) n[e] = l > 0 ? n[e] / l : 0.0;
  }
}

/* Projection of p (a node of component c) onto S_c along the line p + t n: the hit with
 * the smallest |t|, when it is not much farther than the closest point (|t| <= 2 d + 0.5
 * mm, d the closest-point distance); otherwise, and when the line misses (near the
 * surface's border), the closest point. The result lies on S_c either way. Returns 1 for
 * a line hit, 0 for the closest-point fallback. */
static int project_point(const AvmFitState* s, int c, const double p[3], const double n[3], double out[3]) {
  double cp[3];
  if (n[0] != 0 || n[1] != 0 || n[2] != 0) {
    /* a hit within 0.5 mm is always accepted (0.5 <= 2 d + 0.5); only a farther one needs d */
    double t = avm_bvh_line_hit(s->bvh[c], p, n, 0.5, out, NULL);
    if (isfinite(t)) return 1;
    double dist = avm_bvh_closest(s->bvh[c], p, cp, NULL);
    t = avm_bvh_line_hit(s->bvh[c], p, n, 2.0 * dist + 0.5, out, NULL);
    if (isfinite(t)) return 1;
  } else {
    avm_bvh_closest(s->bvh[c], p, cp, NULL);
  }
  memcpy(out, cp, sizeof cp);
  return 0;
}

/* Node -> quads adjacency (CSR). */
static AvmStatus node_quads(const AvmFitState* s, int32_t** offset, int32_t** list) {
  const size_t n = s->n_nodes;
  *offset = (int32_t*)calloc(n + 1, sizeof(int32_t));
  *list = (int32_t*)malloc(4 * s->n_quads * sizeof(int32_t) + 1);
  int32_t* fill = (int32_t*)calloc(n, sizeof(int32_t));
  if (!*offset || !*list || !fill) {
    free(fill);
    return avm_fail(s->ctx, AVM_ERR_NO_MEMORY, "fit: out of memory");
  }
  for (size_t q = 0; q < 4 * s->n_quads; ++q) ++(*offset)[s->quads[q] + 1];
  for (size_t i = 0; i < n; ++i) (*offset)[i + 1] += (*offset)[i];
  for (size_t q = 0; q < s->n_quads; ++q)
    for (int k = 0; k < 4; ++k) {
      int32_t i = s->quads[4 * q + k];
      (*list)[(*offset)[i] + fill[i]++] = (int32_t)q;
    }
  free(fill);
  return AVM_OK;
}

/* Quality of quad q at x for the repair: the smaller of Verdict's scaled Jacobian (corner
 * sines about the quad's own diagonal normal) and the corner sines about the quad's
 * reference normal ref_n (negative for a quad flipped over as a whole; continuous, so that
 * the repair sees progress while unfolding it). A quad inverted by Verdict's measure scores
 * its scaled Jacobian - 2, below every valid one, so that no repair move trades a valid
 * quad for a better corner elsewhere. */
static double quad_repair_quality(const double* x, const int32_t* quad, const double* ref_n) {
  double n[3];
  quad_diagonal_normal(x, quad, n);
  double own = quad_min_corner_sine(x, quad, n), ref = quad_min_corner_sine(x, quad, ref_n);
  if (own <= 0) return own - 2.0; /* Verdict-inverted: below every quad that is only tilted */
  return own < ref ? own : ref;
}

/* A quad counts as inverted when Verdict's scaled Jacobian (about its own normal) is <= 0
 * or that normal has turned against its reference normal (flipped over as a whole). */
static int quad_valid(const double* x, const int32_t* quad, const double* ref_n) {
  double n[3];
  quad_diagonal_normal(x, quad, n);
  return n[0] * ref_n[0] + n[1] * ref_n[1] + n[2] * ref_n[2] > 0 && quad_min_corner_sine(x, quad, n) > 0;
}

/* Scaled Jacobian below which the repair of stage 5 works on a quad. */
static const double kRepairQuality = 0.1;

/* Smallest corner angle of quad q at x, degrees: Verdict's quad minimum angle (unsigned
 * angles between the two edges at each corner, in 3D). */
/* Smallest and largest corner angle of quad q at x, degrees (unsigned angles between the
 * two edges at each corner, in 3D). */
static void quad_angle_range(const double* x, const int32_t* q, double* lo, double* hi) {
  double cmax = -1.0, cmin = 1.0; /* corner cosines */
  for (int k = 0; k < 4; ++k) {
    const double *p = x + 3 * q[k], *a = x + 3 * q[(k + 1) % 4], *b = x + 3 * q[(k + 3) % 4];
    double u[3] = {a[0] - p[0], a[1] - p[1], a[2] - p[2]}, v[3] = {b[0] - p[0], b[1] - p[1], b[2] - p[2]};
    double lu = sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]), lv = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    double c = lu > 0 && lv > 0 ? (u[0] * v[0] + u[1] * v[1] + u[2] * v[2]) / (lu * lv) : 1.0;
    c = c > 1 ? 1 : c < -1 ? -1 : c;
    if (c > cmax) cmax = c;
    if (c < cmin) cmin = c;
  }
  *lo = acos(cmax) * AVM_DEG;
  *hi = acos(cmin) * AVM_DEG;
}

static double quad_min_angle_deg(const double* x, const int32_t* q) {
  double lo, hi;
  quad_angle_range(x, q, &lo, &hi);
  return lo;
}

/* What a local search of stage 5 raises: REPAIR_FOLDS the repair quality of a node's quads
 * (quad_repair_quality), REPAIR_ANGLES their smallest corner angle (with kAngleSlack,
 * capped at kAngleCap) while every one of them stays valid (quad_valid). */
typedef enum { REPAIR_FOLDS = 0, REPAIR_ANGLES = 1, REPAIR_TANGLES = 2 } RepairGoal;

/* Corner angle (degrees) below which the angle repair of stage 5 works on a quad (Verdict's
 * minimum angle >= 30 is the quality goal; one degree of margin), and the angle above which
 * it stops counting as a gain. */
static const double kAngleTarget = 31.0, kAngleCap = 45.0;

/* The angle repair scores a valid quad by min(smallest angle, asin(repair quality) +
 * kAngleSlack) in degrees, so that it cannot buy small-angle gains with nearly straight or
 * warped corners (for a planar quad: a largest angle of 165 degrees counts as a smallest
 * of 30; a scaled Jacobian below sin 15 degrees as below 30). */
static const double kAngleSlack = 15.0;

/* Smallest sine of the corners of quad q at x about their nodes' directions dirs: <= 0 where
 * the quad is tangled against the node normal (avm_fe_normals.c's corner margin). */
static double quad_tangle_margin(const double* x, const int32_t* quad, const double* dirs) {
  double worst = 1.0;
  for (int k = 0; k < 4; ++k) {
    const double *p = x + 3 * quad[k], *a = x + 3 * quad[(k + 1) % 4], *b = x + 3 * quad[(k + 3) % 4];
    const double* d = dirs + 3 * quad[k];
    double u[3] = {a[0] - p[0], a[1] - p[1], a[2] - p[2]}, v[3] = {b[0] - p[0], b[1] - p[1], b[2] - p[2]};
    double c[3] = {u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]};
    double l = sqrt((u[0] * u[0] + u[1] * u[1] + u[2] * u[2]) * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]));
    double sn = l > 0 ? (c[0] * d[0] + c[1] * d[1] + c[2] * d[2]) / l : -1.0;
    if (sn < worst) worst = sn;
  }
  return worst;
}

/* Corner margin (about the node directions) below which the tangle repair works on a quad. */
static const double kTangleTarget = 0.05;

static double quad_score(RepairGoal goal, const double* x, const int32_t* quad, const double* ref_n,
                         const double* dirs) {
  if (goal == REPAIR_FOLDS) return quad_repair_quality(x, quad, ref_n);
  if (!quad_valid(x, quad, ref_n)) return -1000.0;
  if (goal == REPAIR_TANGLES) { /* a quad falling under 30 degrees costs more than any margin gain */
    double m = quad_tangle_margin(x, quad, dirs);
    return (m < kTangleTarget ? m : kTangleTarget) - (quad_min_angle_deg(x, quad) < 30.0 ? 3.0 : 0.0);
  }
  double lo, hi, sj = quad_repair_quality(x, quad, ref_n);
  quad_angle_range(x, quad, &lo, &hi);
  double a = asin(sj > 1 ? 1 : sj) * AVM_DEG + kAngleSlack;
  if (lo < a) a = lo;
  return a < kAngleCap ? a : kAngleCap;
}

/* The smallest quad_score of the quads of node i. */
static double node_score(const AvmFitState* s, RepairGoal goal, int32_t i, const double* ref_normal,
                         const int32_t* nq_off, const int32_t* nq) {
  double best = INFINITY;
  for (int32_t k = nq_off[i]; k < nq_off[i + 1]; ++k) {
    double v = quad_score(goal, s->x, s->quads + 4 * nq[k], ref_normal + 3 * nq[k], s->dirs);
    if (v < best) best = v;
  }
  return best;
}

/* One local search of stage 5 on movable node i: candidate positions on its surface are
 * the projections (line along the node's mesh normal mn_i, and closest point) of
 * x + a (m - x), m the mean of the node's neighbours or the position whose offsets to the
 * neighbours are the stage-4 ones on average, a in {0.25, 0.5, 0.75, 1}, and the line
 * projections of 8 tangential directions x 3 radii (fractions of the mean edge); the node
 * moves to the candidate with the highest node_score when that beats its current one
 * (leave: when it is above -999, i.e. with REPAIR_ANGLES any candidate that keeps the
 * node's quads valid, so that a node off its surface gets onto it). Every candidate lies on
 * the target surface. Returns 1 when the node moved. */
static int search_node(AvmFitState* s, RepairGoal goal, int32_t i, const double* mn, const double* ref_normal,
                       const int32_t* nq_off, const int32_t* nq, int leave) {
  static const double kAlpha[4] = {0.25, 0.5, 0.75, 1.0};
  static const double kRadius[3] = {0.1, 0.25, 0.5};
  double* xi = s->x + 3 * i;
  const int c = s->node_component[i];
  double keep[3], best[3], best_score = leave ? -999.0 : node_score(s, goal, i, ref_normal, nq_off, nq);
  memcpy(keep, xi, sizeof keep);
  memcpy(best, keep, sizeof best);
  double m[2][3] = {{0, 0, 0}, {0, 0, 0}};
  int32_t b = s->nbr_offset[i], e = s->nbr_offset[i + 1];
  if (e == b) return 0;
  for (int32_t j = b; j < e; ++j)
    for (int d = 0; d < 3; ++d) {
      const int32_t nj = s->nbr[j];
      m[0][d] += s->x[3 * nj + d] / (double)(e - b);
      m[1][d] += (s->x[3 * nj + d] + s->x_ref[3 * i + d] - s->x_ref[3 * nj + d]) / (double)(e - b);
    }
  for (int a = 0; a < 8; ++a)
    for (int mode = 0; mode < 2; ++mode) {
      double p[3], cand[3];
      const double* target = m[a / 4];
      for (int d = 0; d < 3; ++d) p[d] = keep[d] + kAlpha[a % 4] * (target[d] - keep[d]);
      if (mode == 0)
        project_point(s, c, p, mn + 3 * i, cand);
      else
        avm_bvh_closest(s->bvh[c], p, cand, NULL);
      memcpy(xi, cand, sizeof cand);
      double score = node_score(s, goal, i, ref_normal, nq_off, nq);
      if (score > best_score + 1e-9) best_score = score, memcpy(best, cand, sizeof best);
    }
  double h = 0, t1[3], t2[3];
  const double* nn = mn + 3 * i;
  for (int32_t j = b; j < e; ++j) {
    const double* xj = s->x + 3 * s->nbr[j];
    h += sqrt((xj[0] - keep[0]) * (xj[0] - keep[0]) + (xj[1] - keep[1]) * (xj[1] - keep[1]) +
              (xj[2] - keep[2]) * (xj[2] - keep[2])) / (double)(e - b);
  }
  int ax = fabs(nn[0]) < fabs(nn[1]) ? (fabs(nn[0]) < fabs(nn[2]) ? 0 : 2) : (fabs(nn[1]) < fabs(nn[2]) ? 1 : 2);
  double ea[3] = {0, 0, 0};
  ea[ax] = 1;
  t1[0] = nn[1] * ea[2] - nn[2] * ea[1], t1[1] = nn[2] * ea[0] - nn[0] * ea[2], t1[2] = nn[0] * ea[1] - nn[1] * ea[0];
  double l1 = sqrt(t1[0] * t1[0] + t1[1] * t1[1] + t1[2] * t1[2]);
  for (int d = 0; d < 3; ++d) t1[d] = l1 > 0 ? t1[d] / l1 : 0;
  t2[0] = nn[1] * t1[2] - nn[2] * t1[1], t2[1] = nn[2] * t1[0] - nn[0] * t1[2], t2[2] = nn[0] * t1[1] - nn[1] * t1[0];
  static const double kWideRadius[8] = {0.03, 0.06, 0.1, 0.17, 0.25, 0.35, 0.5, 0.7};
  const int n_radii = leave ? 8 : 3, n_dirs = leave ? 16 : 8;
  for (int rr = 0; rr < n_radii && h > 0 && l1 > 0; ++rr)
    for (int dir = 0; dir < n_dirs; ++dir) {
      double ang = dir * (6.283185307179586 / n_dirs), p[3], cand[3];
      const double rad = leave ? kWideRadius[rr] : kRadius[rr];
      for (int d = 0; d < 3; ++d) p[d] = keep[d] + rad * h * (cos(ang) * t1[d] + sin(ang) * t2[d]);
      project_point(s, c, p, nn, cand);
      memcpy(xi, cand, sizeof cand);
      double score = node_score(s, goal, i, ref_normal, nq_off, nq);
      if (score > best_score + 1e-9) best_score = score, memcpy(best, cand, sizeof best);
    }
  memcpy(xi, best, sizeof best);
  return best[0] != keep[0] || best[1] != keep[1] || best[2] != keep[2];
}

/* Node directions as the solid offset takes them (avm_fe_normals.c): area-weighted node
 * normals (mesh_normals), then kDirSmoothing Jacobi passes n_i <- unit(sum over the quads
 * around i of their four nodes' directions). scratch: 3 doubles per node. */
enum { kDirSmoothing = 4 };

static void node_directions(const AvmFitState* s, const double* x, double* dirs, double* scratch) {
  mesh_normals(s, x, dirs);
  for (int pass = 0; pass < kDirSmoothing; ++pass) {
    memcpy(scratch, dirs, 3 * s->n_nodes * sizeof(double));
    for (size_t q = 0; q < s->n_quads; ++q) {
      const int32_t* quad = s->quads + 4 * q;
      double sum[3] = {0, 0, 0};
      for (int j = 0; j < 4; ++j)
        for (int d = 0; d < 3; ++d) sum[d] += dirs[3 * quad[j] + d];
      for (int k = 0; k < 4; ++k)
        for (int d = 0; d < 3; ++d) scratch[3 * quad[k] + d] += sum[d];
    }
    for (size_t i = 0; i < s->n_nodes; ++i) {
      double* nn = scratch + 3 * i;
      double l = sqrt(nn[0] * nn[0] + nn[1] * nn[1] + nn[2] * nn[2]);
      if (l > 0)
        for (int d = 0; d < 3; ++d) dirs[3 * i + d] = nn[d] / l;
    }
  }
}

/* Gauss-Seidel repair passes shared by both repairs: mark the nodes of every quad that fails
 * the goal's test (REPAIR_FOLDS: quality about its stage-4 normal under kRepairQuality;
 * REPAIR_ANGLES: a corner under kAngleTarget), search the marked movable nodes, and repeat
 * (at most 30 passes) until no quad fails or no move helps. Returns the failing quads counted
 * at the start of the last pass. */
static size_t repair_passes(AvmFitState* s, RepairGoal goal, const double* ref_normal, const int32_t* nq_off,
                            const int32_t* nq, double* mn, uint8_t* mark) {
  const size_t n = s->n_nodes;
  size_t bad = 0;
  for (int pass = 0; pass < 30; ++pass) {
    memset(mark, 0, n);
    bad = 0;
    if (goal == REPAIR_TANGLES) node_directions(s, s->x, s->dirs, mn);
    for (size_t q = 0; q < s->n_quads; ++q) {
      const int32_t* quad = s->quads + 4 * q;
      int fails = goal == REPAIR_FOLDS    ? quad_repair_quality(s->x, quad, ref_normal + 3 * q) < kRepairQuality
                  : goal == REPAIR_ANGLES ? quad_min_angle_deg(s->x, quad) < kAngleTarget
                                          : quad_tangle_margin(s->x, quad, s->dirs) < kTangleTarget;
      if (fails) {
        ++bad;
        for (int k = 0; k < 4; ++k) mark[quad[k]] = 1;
      }
    }
    if (!bad) break;
    mesh_normals(s, s->x, mn);
    size_t moved = 0;
    for (size_t i = 0; i < n; ++i)
      if (mark[i] && s->role[i] != AVM_NODE_POLYLINE)
        moved += (size_t)search_node(s, goal, (int32_t)i, mn, ref_normal, nq_off, nq, 0);
    if (!moved) break;
  }
  return bad;
}

/* Local repair after the projection: every quad whose quality (quad_repair_quality about
 * its stage-4 normal) is below kRepairQuality has its movable (non-polyline) nodes searched
 * (search_node, REPAIR_FOLDS); Gauss-Seidel passes until no quad is below the threshold or
 * no move helps. Candidates lie on the target surface, so the projection's exactness is
 * kept. Returns the number of quads still inverted (quality <= 0). */
static size_t repair_inverted(AvmFitState* s, const double* ref_normal, const int32_t* nq_off, const int32_t* nq,
                              double* mn, uint8_t* mark) {
  const size_t n = s->n_nodes;
  repair_passes(s, REPAIR_FOLDS, ref_normal, nq_off, nq, mn, mark);
  /* Last resort, for quads still inverted: their movable nodes go back towards their
   * stage-4 positions (where every quad was valid) by the smallest fraction f in 1/32 ..
   * 1 that leaves all their quads valid; this trades exactness of the projection (the
   * node is then up to f times its stage-4 distance off the surface) for validity. */
  for (int pass = 0; pass < 4; ++pass) {
    memset(mark, 0, n);
    size_t bad = 0;
    for (size_t q = 0; q < s->n_quads; ++q)
      if (!quad_valid(s->x, s->quads + 4 * q, ref_normal + 3 * q)) {
        ++bad;
        for (int k = 0; k < 4; ++k) mark[s->quads[4 * q + k]] = 1;
      }
    if (!bad) break;
    for (size_t i = 0; i < n; ++i) {
      if (!mark[i] || s->role[i] == AVM_NODE_POLYLINE) continue;
      double* xi = s->x + 3 * i;
      double keep[3];
      memcpy(keep, xi, sizeof keep);
      /* the first fraction that makes every quad of the node valid; when none does (the
       * quad was folded in stage 4 already), the one with the best worst quality */
      double best_f = 0, best_q = node_score(s, REPAIR_FOLDS, (int32_t)i, ref_normal, nq_off, nq);
      int found = 0;
      for (double f = 1.0 / 32; f <= 1.0 && !found; f *= 2) {
        for (int d = 0; d < 3; ++d) xi[d] = keep[d] + f * (s->x_ref[3 * i + d] - keep[d]);
        int ok = 1;
        for (int32_t k = nq_off[i]; k < nq_off[i + 1] && ok; ++k) ok = quad_valid(s->x, s->quads + 4 * nq[k], ref_normal + 3 * nq[k]);
        double qv = node_score(s, REPAIR_FOLDS, (int32_t)i, ref_normal, nq_off, nq);
        if (ok) found = 1, best_f = f;
        else if (qv > best_q) best_q = qv, best_f = f;
      }
      for (int d = 0; d < 3; ++d) xi[d] = keep[d] + best_f * (s->x_ref[3 * i + d] - keep[d]);
    }
  }
  size_t inverted = 0;
  for (size_t q = 0; q < s->n_quads; ++q)
    inverted += !quad_valid(s->x, s->quads + 4 * q, ref_normal + 3 * q);
  return inverted;
}


/* Fallback of settle_off_surface for node i, which no candidate of its own puts on its
 * surface with its quads valid: i goes to its closest point on the surface, then its movable
 * neighbours (on the surface already) are searched (search_node, REPAIR_FOLDS) in up to 3
 * passes; kept when every quad of i and of its neighbours is then valid, otherwise all of
 * them are put back. Returns 1 when kept. */
static int settle_with_neighbours(AvmFitState* s, int32_t i, const double* mn, const double* ref_normal,
                                  const int32_t* nq_off, const int32_t* nq) {
  const int32_t b = s->nbr_offset[i], e = s->nbr_offset[i + 1];
  double saved[3 * 9];
  if (e - b > 8) return 0;
  memcpy(saved, s->x + 3 * i, 3 * sizeof(double));
  for (int32_t j = b; j < e; ++j) memcpy(saved + 3 * (1 + j - b), s->x + 3 * s->nbr[j], 3 * sizeof(double));
  double cp[3];
  avm_bvh_closest(s->bvh[s->node_component[i]], s->x + 3 * i, cp, NULL);
  memcpy(s->x + 3 * i, cp, sizeof cp);
  int ok = 0;
  for (int pass = 0; pass < 3 && !ok; ++pass) {
    for (int32_t j = b; j < e; ++j)
      if (s->role[s->nbr[j]] != AVM_NODE_POLYLINE) search_node(s, REPAIR_FOLDS, s->nbr[j], mn, ref_normal, nq_off, nq, 0);
    ok = 1;
    for (int32_t j = b - 1; j < e && ok; ++j) {
      const int32_t v = j < b ? i : s->nbr[j];
      for (int32_t k = nq_off[v]; k < nq_off[v + 1] && ok; ++k) ok = quad_valid(s->x, s->quads + 4 * nq[k], ref_normal + 3 * nq[k]);
    }
  }
  if (!ok) {
    memcpy(s->x + 3 * i, saved, 3 * sizeof(double));
    for (int32_t j = b; j < e; ++j) memcpy(s->x + 3 * s->nbr[j], saved + 3 * (1 + j - b), 3 * sizeof(double));
  }
  return ok;
}

/* Nodes that the last resort of repair_inverted left off their surface (more than 1e-9 mm
 * from it) are put back on it at the best of search_node's candidates that keeps their quads
 * valid (search_node with leave), in up to 4 passes. Returns the nodes still off. */
static size_t settle_off_surface(AvmFitState* s, const double* ref_normal, const int32_t* nq_off, const int32_t* nq,
                                 double* mn) {
  size_t off = 0;
  for (int pass = 0; pass < 4; ++pass) {
    off = 0;
    int normals = 0;
    for (size_t i = 0; i < s->n_nodes; ++i) {
      if (s->role[i] == AVM_NODE_POLYLINE) continue;
      if (avm_bvh_closest(s->bvh[s->node_component[i]], s->x + 3 * i, NULL, NULL) <= 1e-9) continue;
      if (!normals) mesh_normals(s, s->x, mn), normals = 1;
      if (search_node(s, REPAIR_ANGLES, (int32_t)i, mn, ref_normal, nq_off, nq, 1)) continue;
      if (!settle_with_neighbours(s, (int32_t)i, mn, ref_normal, nq_off, nq)) ++off;
    }
    if (!off) break;
  }
  return off;
}

/* Angle repair after the fold repair: the movable nodes of every quad whose smallest corner
 * angle is below kAngleTarget are searched (search_node, REPAIR_ANGLES: raise the smallest
 * angle of their quads, never invalidating one); Gauss-Seidel passes until no such quad is
 * left or no move helps. Nodes stay on the target surface. Returns the quads still below. */
static size_t repair_angles(AvmFitState* s, const double* ref_normal, const int32_t* nq_off, const int32_t* nq,
                            double* mn, uint8_t* mark) {
  return repair_passes(s, REPAIR_ANGLES, ref_normal, nq_off, nq, mn, mark);
}

/* Reference normal per quad for stage 5: its stage-4 (x_ref) diagonal normal averaged with
 * those of the quads around it (kRefSmoothing passes quad -> nodes -> quad, unit normals),
 * so that a quad already folded in stage 4 is judged against its neighbourhood's
 * orientation rather than its own (folded) one. scratch: 3 doubles per node. */
enum { kRefSmoothing = 2 };

static void reference_normals(const AvmFitState* s, double* ref_normal, double* scratch) {
  for (size_t q = 0; q < s->n_quads; ++q) quad_diagonal_normal(s->x_ref, s->quads + 4 * q, ref_normal + 3 * q);
  for (int pass = 0; pass < kRefSmoothing; ++pass) {
    memset(scratch, 0, 3 * s->n_nodes * sizeof(double));
    for (size_t q = 0; q < s->n_quads; ++q)
      for (int k = 0; k < 4; ++k)
        for (int d = 0; d < 3; ++d) scratch[3 * s->quads[4 * q + k] + d] += ref_normal[3 * q + d];
    for (size_t q = 0; q < s->n_quads; ++q) {
      double* n = ref_normal + 3 * q;
      n[0] = n[1] = n[2] = 0;
      for (int k = 0; k < 4; ++k)
        for (int d = 0; d < 3; ++d) n[d] += scratch[3 * s->quads[4 * q + k] + d];
      double l = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
      for (int d = 0; d < 3; ++d) n[d] = l > 0 ? n[d] / l : 0.0;
    }
  }
}

/* The projection of stage 5 over a range of nodes (avm_fit_parallel_halves): every
 * non-polyline node onto its surface along its mesh normal; moved[part] sums the distances
 * moved / n. Nodes are independent here, so the split does not change the result. */
typedef struct ProjectJob {
  AvmFitState* s;
  const double* mn;
  double moved[2];
} ProjectJob;

static void project_range(void* user, int part, size_t begin, size_t end) {
  ProjectJob* job = (ProjectJob*)user;
  AvmFitState* s = job->s;
  double sum = 0;
  for (size_t i = begin; i < end; ++i) {
    if (s->role[i] == AVM_NODE_POLYLINE) continue;
    double p[3];
    memcpy(p, s->x + 3 * i, sizeof p);
    project_point(s, s->node_component[i], p, job->mn + 3 * i, s->x + 3 * i);
    sum += sqrt((p[0] - s->x[3 * i]) * (p[0] - s->x[3 * i]) + (p[1] - s->x[3 * i + 1]) * (p[1] - s->x[3 * i + 1]) +
                (p[2] - s->x[3 * i + 2]) * (p[2] - s->x[3 * i + 2])) / (double)s->n_nodes;
  }
  job->moved[part] = sum;
}

/* Stage 5: rounds of a tangential relaxation that restores the stage-4 layout
 * (x_i += lambda * P_t [L(x)_i - L(x_ref)_i], L the umbrella operator, P_t the projection
 * onto the tangent plane of the mesh normal) followed by the projection of every
 * non-polyline node onto S_c along its mesh normal (project_point: nodes move only across
 * the surface, so their tangential order, which the closest point on a rough surface does
 * not keep, is kept), then the local repair of inverted quads (repair_inverted). Every
 * operation that ends the stage leaves the nodes on their surfaces. */
static AvmStatus stage_projection(AvmFitState* s) {
  const size_t n = s->n_nodes;
  const double lambda = s->params->projection_relaxation;
  memcpy(s->x_ref, s->x, 3 * n * sizeof(double));
  double* step = (double*)calloc(3 * n, sizeof(double));
  double* mn = (double*)malloc(3 * n * sizeof(double));
  double* ref_normal = (double*)malloc(3 * s->n_quads * sizeof(double) + 1);
  uint8_t* mark = (uint8_t*)malloc(n + 1);
  int32_t *nq_off = NULL, *nq = NULL;
  AvmStatus st = !step || !mn || !ref_normal || !mark ? avm_fail(s->ctx, AVM_ERR_NO_MEMORY, "fit: out of memory")
                                                     : node_quads(s, &nq_off, &nq);
  if (st != AVM_OK) goto done;
  reference_normals(s, ref_normal, step);
  s->stage_iteration = 0;
  const int rounds = s->params->projection_rounds;
  for (int r = 0; r <= rounds; ++r) {
    mesh_normals(s, s->x, mn);
    if (r > 0) {
      for (size_t i = 0; i < n; ++i) {
        if (s->role[i] != AVM_NODE_INTERIOR) continue;
        int32_t b = s->nbr_offset[i], e = s->nbr_offset[i + 1];
        double delta[3] = {0, 0, 0};
        for (int32_t j = b; j < e; ++j)
          for (int d = 0; d < 3; ++d)
            delta[d] += (s->x[3 * s->nbr[j] + d] - s->x[3 * i + d]) - (s->x_ref[3 * s->nbr[j] + d] - s->x_ref[3 * i + d]);
        const double* nn = mn + 3 * i;
        double dn = (delta[0] * nn[0] + delta[1] * nn[1] + delta[2] * nn[2]);
        for (int d = 0; d < 3; ++d) step[3 * i + d] = lambda * (delta[d] - dn * nn[d]) / (double)(e > b ? e - b : 1);
      }
      for (size_t i = 0; i < n; ++i)
        if (s->role[i] == AVM_NODE_INTERIOR)
          for (int d = 0; d < 3; ++d) s->x[3 * i + d] += step[3 * i + d];
    }
    ProjectJob job = {s, mn, {0, 0}};
    avm_fit_parallel_halves(s->params->num_threads, n, project_range, &job);
    const double mean = job.moved[0] + job.moved[1];
    if (r == rounds) {
      repair_inverted(s, ref_normal, nq_off, nq, mn, mark);
      repair_angles(s, ref_normal, nq_off, nq, mn, mark);
      settle_off_surface(s, ref_normal, nq_off, nq, mn);
      /* corners tangled against the node normal (what a solid offset cannot survive) */
      s->dirs = (double*)malloc(3 * n * sizeof(double) + 1);
      if (s->dirs) repair_passes(s, REPAIR_TANGLES, ref_normal, nq_off, nq, mn, mark);
      free(s->dirs);
      s->dirs = NULL;
    }
    if (avm_fit_report(s, AVM_FIT_STAGE_PROJECTION, -1, NULL, mean,
                       stage_start(5) + kStageShare[4] * (r + 1) / (double)(rounds + 1))) {
      st = avm_fail(s->ctx, AVM_ERR_CANCELLED, "fit: cancelled in stage 5");
      goto done;
    }
  }
done:
  free(step);
  free(mn);
  free(ref_normal);
  free(mark);
  free(nq_off);
  free(nq);
  return st;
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
  if (st == AVM_OK) st = avm_fit_build_lines(&s, templ);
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
