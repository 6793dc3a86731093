/* The working state of one fit (avm_fit_internal.h): set-up and release, progress reports,
 * closest points, and the mesh adjacency and normals the stages share. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "avm_fit_internal.h"
#include "avm_internal.h"
#include "avm_vec3.h"

/* Share of the overall progress per stage. */
static const double kStageShare[AVM_FIT_STAGE_COUNT] = {0.02, 0.03, 0.45, 0.35, 0.08, 0.07};

double avm_fit_stage_start(int stage) {
  double f = 0;
  for (int i = 1; i < stage; ++i) f += kStageShare[i - 1];
  return f;
}

double avm_fit_stage_share(int stage) { return stage >= 1 && stage <= AVM_FIT_STAGE_COUNT ? kStageShare[stage - 1] : 0.0; }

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
  p.invalid_corners = p.corners_lost = p.steps_tried = p.steps_rejected = p.unreached_nodes = p.nodes_pulled_back = -1;
  if (s->report_stats) { /* a report that opens or closes a stage with the corner barrier's counts */
    const AvmFitCornerStats* c = s->report_stats;
    p.invalid_corners = c->invalid_end >= 0 ? c->invalid_end : c->invalid_start;
    p.corners_lost = c->lost;
    p.steps_tried = c->steps;
    p.steps_rejected = c->rejected_steps;
    p.unreached_nodes = c->unreached;
    p.nodes_pulled_back = c->pulled;
    s->report_stats = NULL;
  }
  if (s->progress(s->user, &p) != 0) s->cancelled = 1;
  return s->cancelled;
}

int avm_fit_report_corners(AvmFitState* s, int stage, double fraction) {
  if (stage < 1 || stage > AVM_FIT_STAGE_COUNT) return s->cancelled;
  s->report_stats = s->corner_stats + stage;
  const int cancelled = avm_fit_report(s, stage, -1, NULL, -1.0, fraction);
  s->report_stats = NULL;
  return cancelled;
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
    double u[3], v[3], n[3];
    avm_sub3(b, a, u);
    avm_sub3(cc, a, v);
    avm_cross3(u, v, n);
    const double l = avm_norm3(n);
    for (int d = 0; d < 3; ++d) s->normal[3 * i + d] = l > 0 ? n[d] / l : 0.0;
  }
  return s->comp_node_count[c] ? sum / (double)s->comp_node_count[c] : 0.0;
}

/* ------------------------------------------------------------ state set-up */

void avm_fit_state_free(AvmFitState* s) {
  free(s->unresolved);
  free(s->unreached);
  avm_fit_guard_free(&s->guard);
  free(s->angle_from_shape);
  free(s->x);
  free(s->x_ref);
  free(s->shape_ref);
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

AvmStatus avm_fit_state_init(AvmFitState* s, AvmContext* ctx, const AvmQuadMesh* templ, const AvmFitTargets* t,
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
  s->shape_ref = (double*)malloc(3 * n * sizeof(double) + 1);
  s->y = (double*)calloc(3 * n, sizeof(double));
  s->umbrella_ref = (double*)calloc(3 * n, sizeof(double));
  s->closest = (double*)calloc(3 * n, sizeof(double));
  s->normal = (double*)calloc(3 * n, sizeof(double));
  s->node_component = (int32_t*)malloc(n * sizeof(int32_t));
  s->quad_component = (int32_t*)malloc((s->n_quads + 1) * sizeof(int32_t));
  s->role = (uint8_t*)calloc(n, 1);
  if (!s->x || !s->x_ref || !s->shape_ref || !s->y || !s->umbrella_ref || !s->closest || !s->normal || !s->node_component || !s->quad_component || !s->role)
    return avm_fail(ctx, AVM_ERR_NO_MEMORY, "fit: out of memory for %zu nodes", n);
  for (int k = 0; k <= AVM_FIT_STAGE_COUNT; ++k) {
    AvmFitCornerStats* c = s->corner_stats + k;
    c->invalid_start = c->invalid_end = c->lost = c->rejected_steps = c->steps = c->unreached = c->pulled = -1;
  }
  memcpy(s->x, s->x0, 3 * n * sizeof(double));
  memcpy(s->shape_ref, s->x0, 3 * n * sizeof(double));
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

/* Area-weighted mesh normal per node (sum of the diagonal cross products of its quads),
 * unit length; nodes of the template's consistently oriented grids get consistent normals. */
void avm_fit_mesh_normals(const AvmFitState* s, const double* x, double* mn) {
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

/* Node -> quads adjacency (CSR). */
AvmStatus avm_fit_node_quads(const AvmFitState* s, int32_t** offset, int32_t** list) {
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
