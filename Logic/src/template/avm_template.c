/* The structured quad template (layout documented in avm_template.h). */
#include "avm/avm_template.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "avm_internal.h"

#include "avm_vec3.h"

void avm_template_params_default(AvmTemplateParams* p) {
  p->wall_columns = 144;
  p->wall_rows_below = 20;
  p->wall_rows_above = 20;
  p->leaflet_u = 69;
  p->leaflet_v = 19;
  p->commissure_gap = 0.018;
}

AvmStatus avm_template_params_validate(AvmContext* ctx, const AvmTemplateParams* p) {
  if (!p) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "template: NULL parameters");
  if (p->wall_columns < 12 || p->wall_columns > 3000 || p->wall_columns % 6 != 0)
    return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "template: wall columns %d must be a multiple of 6 in 12..3000",
                    p->wall_columns);
  if (p->wall_rows_below < 1 || p->wall_rows_below > 1000 || p->wall_rows_above < 1 || p->wall_rows_above > 1000)
    return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "template: wall rows below/above (%d, %d) must be 1..1000",
                    p->wall_rows_below, p->wall_rows_above);
  if (p->leaflet_u < 5 || p->leaflet_u > 2001 || p->leaflet_u % 2 == 0)
    return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "template: leaflet u %d must be odd in 5..2001 (a middle node is the hinge)",
                    p->leaflet_u);
  if (p->leaflet_v < 3 || p->leaflet_v > 1000)
    return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "template: leaflet v %d must be 3..1000", p->leaflet_v);
  if (!(p->commissure_gap >= 0.005 && p->commissure_gap <= 0.1))
    return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "template: commissure gap %g must be 0.005..0.1", p->commissure_gap);
  return AVM_OK;
}

/* Leaflet grading. Columns: leaflet parameter s in [gap, 1 - gap], mirror-symmetric about
 * s = 1/2 (the middle column is the hinge); rows: t in [0, 1], attachment to free edge.
 * The start is the closed form s(u) with ds proportional to sin(pi s) (the leaflet's width
 * between attachment and free edge shrinks like that towards the commissures) and uniform t.
 * Then kGradingPasses passes equalise the cells' width/height ratio over the grid: with
 * r_ij = (mean length of cell ij's two edges along s) / (mean of its two edges along t),
 * every column interval is scaled by exp(-kGradingStep (log-mean over its cells of r - mean
 * over the grid)) and every row interval by exp(+kGradingStep (...)), then renormalised.
 * So rows are thinner towards the free edge (it is shorter than the attachment line) and
 * the commissural columns grade geometrically into the narrow leaflet tip, cells near the
 * same shape everywhere. Deterministic (fixed pass count). */
enum { kGradingPasses = 60 };
static const double kGradingStep = 0.5;

static double closed_form_s(double u, double gap) {
  double t_end = log(tan(0.5 * AVM_PI * gap));
  return (2.0 / AVM_PI) * atan(exp(t_end * (1.0 - 2.0 * u)));
}

/* s (nu values) and t (nv values) of leaflet k; scratch: 3 nu nv + nu + nv doubles. */
static void leaflet_grading(const AvmValveShape* shape, int k, int nu, int nv, double gap, double* s, double* t,
                            double* scratch) {
  const int half = (nu - 1) / 2; /* column intervals on [gap, 1/2] */
  double* P = scratch;
  double* lc = P + 3 * (size_t)nu * (size_t)nv;
  double* lr = lc + nu;
  for (int i = 0; i <= half; ++i) s[i] = i == half ? 0.5 : closed_form_s((double)i / (nu - 1), gap);
  for (int j = 0; j < nv; ++j) t[j] = (double)j / (nv - 1);
  for (int pass = 0; pass < kGradingPasses; ++pass) {
    for (int i = 0; i < nu; ++i) {
      double si = i <= half ? s[i] : 1.0 - s[nu - 1 - i];
      for (int j = 0; j < nv; ++j) avm_valve_leaflet_point(shape, k, si, t[j], P + 3 * ((size_t)j * nu + i));
    }
    double total = 0;
    for (int i = 0; i + 1 < nu; ++i) lc[i] = 0;
    for (int j = 0; j + 1 < nv; ++j) lr[j] = 0;
    for (int j = 0; j + 1 < nv; ++j)
      for (int i = 0; i + 1 < nu; ++i) {
        const double *a = P + 3 * ((size_t)j * nu + i), *b = a + 3, *d = a + 3 * nu, *c = d + 3;
        double w = 0.5 * (avm_dist3(a, b) + avm_dist3(d, c)), h = 0.5 * (avm_dist3(a, d) + avm_dist3(b, c));
        double l = log(w / h);
        lc[i] += l / (nv - 1);
        lr[j] += l / (nu - 1);
        total += l;
      }
    total /= (double)(nu - 1) * (nv - 1);
    double sum = 0;
    for (int i = 0; i < half; ++i) {
      double ds = (s[i + 1] - s[i]) * exp(-kGradingStep * (0.5 * (lc[i] + lc[nu - 2 - i]) - total));
      lc[i] = ds; /* reused: new interval */
      sum += ds;
    }
    for (int i = 0; i < half; ++i) s[i + 1] = s[i] + lc[i] * (0.5 - gap) / sum;
    s[half] = 0.5;
    sum = 0;
    for (int j = 0; j + 1 < nv; ++j) {
      lr[j] = (t[j + 1] - t[j]) * exp(kGradingStep * (lr[j] - total));
      sum += lr[j];
    }
    for (int j = 0; j + 1 < nv; ++j) t[j + 1] = t[j] + lr[j] / sum;
    t[nv - 1] = 1.0;
  }
  for (int i = half + 1; i < nu; ++i) s[i] = 1.0 - s[nu - 1 - i];
}

typedef struct TemplateBuilder {
  double* xyz;
  int32_t* quads;
  int32_t* component;
  size_t n_points, n_quads;
} TemplateBuilder;

static void add_quad(TemplateBuilder* b, int32_t a, int32_t c1, int32_t c2, int32_t d, int32_t comp) {
  int32_t* q = b->quads + 4 * b->n_quads;
  q[0] = a;
  q[1] = c1;
  q[2] = c2;
  q[3] = d;
  b->component[b->n_quads++] = comp;
}

static double wall_column_phi(const AvmValveShape* shape, int m, int column) {
  int k = column / m;
  if (k > 2) k = 2;
  double a, e;
  avm_valve_sinus_span(shape, k, &a, &e);
  return a + (e - a) * (double)(column - k * m) / (double)m;
}

static void build_wall(TemplateBuilder* b, const AvmTemplateParams* p, const AvmValveShape* shape) {
  const int nu = p->wall_columns, m = nu / 3;
  const int below = p->wall_rows_below, above = p->wall_rows_above, nv = below + above + 1;
  const double z_in = -shape->lvot_length, z_out = shape->commissure_height + shape->aorta_length;
  for (int j = 0; j < nv; ++j)
    for (int i = 0; i < nu; ++i) {
      double phi = wall_column_phi(shape, m, i);
      double crown = avm_valve_crown_z(shape, phi);
      double z = j <= below ? z_in + (crown - z_in) * (double)j / below
                            : crown + (z_out - crown) * (double)(j - below) / above;
      avm_valve_wall_point(shape, phi, z, b->xyz + 3 * b->n_points++);
    }
  for (int j = 0; j + 1 < nv; ++j)
    for (int i = 0; i < nu; ++i) {
      int i1 = (i + 1) % nu;
      add_quad(b, j * nu + i, j * nu + i1, (j + 1) * nu + i1, (j + 1) * nu + i, AVM_COMPONENT_WALL);
    }
}

static int build_leaflet(TemplateBuilder* b, const AvmTemplateParams* p, const AvmValveShape* shape, int k) {
  const int nu = p->leaflet_u, nv = p->leaflet_v;
  const int32_t first = (int32_t)b->n_points;
  double* s = (double*)malloc(((size_t)nu + nv + 3 * (size_t)nu * nv + nu + nv) * sizeof(double));
  if (!s) return 0;
  double* t = s + nu;
  leaflet_grading(shape, k, nu, nv, p->commissure_gap, s, t, t + nv);
  for (int j = 0; j < nv; ++j)
    for (int i = 0; i < nu; ++i) avm_valve_leaflet_point(shape, k, s[i], t[j], b->xyz + 3 * b->n_points++);
  free(s);
  for (int j = 0; j + 1 < nv; ++j)
    for (int i = 0; i + 1 < nu; ++i)
      add_quad(b, first + j * nu + i, first + j * nu + i + 1, first + (j + 1) * nu + i + 1, first + (j + 1) * nu + i,
               AVM_COMPONENT_LEAFLET0 + k);
  return 1;
}

static AvmStatus add_row_set(AvmContext* ctx, AvmQuadMesh* mesh, const char* name, int32_t first, int32_t stride,
                             int32_t count, int32_t wrap_modulo, int32_t wrap_base) {
  int32_t* ids = (int32_t*)malloc((size_t)count * sizeof(int32_t));
  if (!ids) return avm_fail(ctx, AVM_ERR_NO_MEMORY, "template: out of memory");
  for (int32_t i = 0; i < count; ++i) {
    int32_t local = first + i * stride;
    ids[i] = wrap_modulo > 0 ? wrap_base + (local - wrap_base) % wrap_modulo : local;
  }
  AvmStatus st = avm_quadmesh_add_node_set(ctx, mesh, name, (size_t)count, ids);
  free(ids);
  return st;
}

static AvmStatus add_sets_and_landmarks(AvmContext* ctx, AvmQuadMesh* mesh, const AvmTemplateParams* p) {
  const int32_t nu = p->wall_columns, m = nu / 3, crown_row = p->wall_rows_below;
  const int32_t nv = p->wall_rows_below + p->wall_rows_above + 1;
  const int32_t lu = p->leaflet_u, lv = p->leaflet_v;
  const int32_t wall_nodes = nu * nv;
  char name[64];
  AvmStatus st = add_row_set(ctx, mesh, "wall_inflow", 0, 1, nu, 0, 0);
  if (st == AVM_OK) st = add_row_set(ctx, mesh, "wall_outflow", (nv - 1) * nu, 1, nu, 0, 0);
  for (int k = 0; k < 3 && st == AVM_OK; ++k) {
    /* Wall crown nodes from commissure to commissure; the last sinus wraps to column 0. */
    snprintf(name, sizeof name, "wall_attachment%d", k);
    st = add_row_set(ctx, mesh, name, crown_row * nu + k * m, 1, m + 1, nu, crown_row * nu);
    int32_t first = wall_nodes + k * lu * lv;
    if (st == AVM_OK) {
      snprintf(name, sizeof name, "leaflet%d_attachment", k);
      st = add_row_set(ctx, mesh, name, first, 1, lu, 0, 0);
    }
    if (st == AVM_OK) {
      snprintf(name, sizeof name, "leaflet%d_free_edge", k);
      st = add_row_set(ctx, mesh, name, first + (lv - 1) * lu, 1, lu, 0, 0);
    }
    if (st == AVM_OK) {
      snprintf(name, sizeof name, "leaflet%d_side_start", k);
      st = add_row_set(ctx, mesh, name, first, lu, lv, 0, 0);
    }
    if (st == AVM_OK) {
      snprintf(name, sizeof name, "leaflet%d_side_end", k);
      st = add_row_set(ctx, mesh, name, first + lu - 1, lu, lv, 0, 0);
    }
    if (st == AVM_OK) {
      snprintf(name, sizeof name, "H%d", k);
      st = avm_quadmesh_set_landmark(ctx, mesh, name, first + (lu - 1) / 2);
    }
  }
  /* Commissure k,k+1 ends sinus k: C01 at column m, C12 at 2m, C20 at column 0. */
  static const char* const commissures[3] = {"C01", "C12", "C20"};
  for (int k = 0; k < 3 && st == AVM_OK; ++k)
    st = avm_quadmesh_set_landmark(ctx, mesh, commissures[k], crown_row * nu + ((k + 1) * m) % nu);
  return st;
}

static AvmStatus add_grids(AvmContext* ctx, AvmQuadMesh* mesh, const AvmTemplateParams* p) {
  const int32_t nu = p->wall_columns, nv = p->wall_rows_below + p->wall_rows_above + 1;
  AvmComponentGrid wall = {AVM_COMPONENT_WALL, 0, 0, nu, nv, 1};
  AvmStatus st = avm_quadmesh_set_grid(ctx, mesh, &wall);
  for (int k = 0; k < 3 && st == AVM_OK; ++k) {
    AvmComponentGrid g = {AVM_COMPONENT_LEAFLET0 + k, nu * nv + k * p->leaflet_u * p->leaflet_v,
                          nu * (nv - 1) + k * (p->leaflet_u - 1) * (p->leaflet_v - 1), p->leaflet_u, p->leaflet_v, 0};
    st = avm_quadmesh_set_grid(ctx, mesh, &g);
  }
  return st;
}

AvmStatus avm_template_generate(AvmContext* ctx, const AvmTemplateParams* params, const AvmValveShape* shape_in,
                                AvmQuadMesh** out) {
  if (!out) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "template: NULL output");
  *out = NULL;
  AvmTemplateParams p;
  if (params)
    p = *params;
  else
    avm_template_params_default(&p);
  AvmStatus st = avm_template_params_validate(ctx, &p);
  if (st != AVM_OK) return st;
  AvmValveShape shape;
  if (shape_in)
    shape = *shape_in;
  else
    avm_valve_shape_default(&shape);
  if ((st = avm_valve_shape_validate(ctx, &shape)) != AVM_OK) return st;

  const size_t wall_nv = (size_t)(p.wall_rows_below + p.wall_rows_above + 1);
  const size_t n_points = (size_t)p.wall_columns * wall_nv + 3u * (size_t)p.leaflet_u * (size_t)p.leaflet_v;
  const size_t n_quads = (size_t)p.wall_columns * (wall_nv - 1) + 3u * (size_t)(p.leaflet_u - 1) * (size_t)(p.leaflet_v - 1);
  TemplateBuilder b = {0};
  b.xyz = (double*)malloc(3 * n_points * sizeof(double));
  b.quads = (int32_t*)malloc(4 * n_quads * sizeof(int32_t));
  b.component = (int32_t*)malloc(n_quads * sizeof(int32_t));
  if (!b.xyz || !b.quads || !b.component) {
    st = avm_fail(ctx, AVM_ERR_NO_MEMORY, "template: out of memory for %zu nodes", n_points);
  } else {
    build_wall(&b, &p, &shape);
    int ok = 1;
    for (int k = 0; k < 3 && ok; ++k) ok = build_leaflet(&b, &p, &shape, k);
    AvmQuadMesh* mesh = ok ? avm_quadmesh_create(ctx, b.n_points, b.xyz, b.n_quads, b.quads, b.component) : NULL;
    if (!ok) {
      st = avm_fail(ctx, AVM_ERR_NO_MEMORY, "template: out of memory for the leaflet grading");
    } else if (!mesh) {
      st = avm_context_status(ctx);
    } else if ((st = add_grids(ctx, mesh, &p)) != AVM_OK || (st = add_sets_and_landmarks(ctx, mesh, &p)) != AVM_OK) {
      avm_quadmesh_destroy(mesh);
    } else {
      *out = mesh;
    }
  }
  free(b.xyz);
  free(b.quads);
  free(b.component);
  return st;
}

const char* avm_template_target_curve(const char* set) {
  /* The target curves, as case-folder file stems; returned pointers are static. */
  static const char* const curves[] = {"wall_inflow",         "wall_outflow",        "leaflet0_attachment",
                                       "leaflet1_attachment", "leaflet2_attachment", "leaflet0_free_edge",
                                       "leaflet1_free_edge",  "leaflet2_free_edge"};
  if (!set) return NULL;
  if (strncmp(set, "wall_attachment", 15) == 0 && set[15] >= '0' && set[15] <= '2' && set[16] == '\0')
    return curves[2 + (set[15] - '0')];
  for (size_t i = 0; i < sizeof curves / sizeof curves[0]; ++i)
    if (strcmp(set, curves[i]) == 0) return curves[i];
  return NULL;
}
