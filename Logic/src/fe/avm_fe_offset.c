/* The solid offset's driver and its thickness step (step 4); the algorithm and its contract
 * are in avm_fe.h, the settings in avm_fe_offset.h. */
#define _POSIX_C_SOURCE 200809L /* clock_gettime */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <time.h>

#include "avm_fe_offset.h"
#include "avm_vec3.h"

double avm_fe_clock(void) {
  struct timespec t;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* Position of layer-l node of surface node i for thickness t (wall: lumen face on the surface,
 * growing along dir; leaflets: centred on their mid-surface). */
static void solid_node(const AvmFeOffset* s, size_t i, int l, double t, double out[3]) {
  const double o = s->node_comp[i] == AVM_COMPONENT_WALL ? 0.0 : -0.5 * t;
  const double w = o + t * (double)l / (double)s->layers;
  for (int d = 0; d < 3; ++d) out[d] = s->x[3 * i + d] + w * s->dir[3 * i + d];
}

void avm_fe_offset_hex(const AvmFeOffset* s, size_t c, int l, double scale, double x[24]) {
  const int32_t* v = s->q + 4 * c;
  for (int k = 0; k < 4; ++k) {
    solid_node(s, (size_t)v[k], l, scale * s->t[v[k]], x + 3 * k);
    solid_node(s, (size_t)v[k], l + 1, scale * s->t[v[k]], x + 3 * (k + 4));
  }
}

double avm_fe_column_jacobian(const AvmFeOffset* s, size_t c, double scale) {
  double worst = INFINITY;
  for (int l = 0; l < s->layers; ++l) {
    double x[24];
    avm_fe_offset_hex(s, c, l, scale, x);
    AvmHexJacobian j;
    avm_fe_hex_jacobian(x, &j);
    worst = fmin(worst, j.min_scaled);
  }
  return worst;
}

/* "wall cell row 12, column 40" for surface cell c. */
static const char* describe_cell(const AvmQuadMesh* mesh, size_t c, char* buffer, size_t size) {
  const int32_t comp = avm_quadmesh_components(mesh)[c];
  const AvmComponentGrid* g = avm_quadmesh_find_grid(mesh, comp);
  const int32_t per_row = g ? (g->periodic_u ? g->nu : g->nu - 1) : 0;
  if (!g || per_row <= 0)
    snprintf(buffer, size, "%s", avm_component_name(comp));
  else
    snprintf(buffer, size, "%s cell row %d, column %d", avm_component_name(comp), (int)((int32_t)c - g->first_cell) / per_row,
             (int)((int32_t)c - g->first_cell) % per_row);
  return buffer;
}

/* Thickness t graded: t_i <= t_j + AVM_FE_THICKNESS_GRADE |x_i - x_j| over the quad edges
 * (Bellman-Ford passes; stops when nothing changes). */
static void grade(const AvmFeOffset* s, double* t) {
  for (int pass = 0; pass < AVM_FE_GRADE_PASSES; ++pass) {
    int changed = 0;
    for (size_t c = 0; c < s->nq; ++c) {
      const int32_t* v = s->q + 4 * c;
      for (int k = 0; k < 4; ++k) {
        const int32_t a = v[k], b = v[(k + 1) & 3];
        const double slack = AVM_FE_THICKNESS_GRADE * avm_dist3(s->x + 3 * a, s->x + 3 * b);
        if (t[a] > t[b] + slack) t[a] = t[b] + slack, changed = 1;
        if (t[b] > t[a] + slack) t[b] = t[a] + slack, changed = 1;
      }
    }
    if (!changed) break;
  }
}

/* Step 4, thickness: every column whose hexes fall below its target (AVM_FE_JACOBIAN_TARGET,
 * or half its thin limit) gets the largest thickness factor in [floor, 1] that meets the target
 * (bisection; the Jacobian of a column shrinks as its thickness grows past the local curvature
 * radius), applied to its four nodes as a minimum over their columns; repeated because a node
 * is shared by up to four columns. Returns the first column that stays below
 * AVM_FE_JACOBIAN_ACCEPT at the floor, or nq when every column is valid. */
static size_t thickness_step(AvmFeOffset* s, AvmFeSolidReport* rep, double* target, double* want, unsigned char* meets) {
  for (size_t c = 0; c < s->nq; ++c) {
    target[c] = fmin(AVM_FE_JACOBIAN_TARGET, 0.5 * avm_fe_column_jacobian(s, c, AVM_FE_THIN_LIMIT_SCALE));
    meets[c] = 0; /* unknown; 1 once a column is seen to meet its target, until one of its nodes thins */
  }
  int pass = 0;
  for (; pass < AVM_FE_THINNING_PASSES; ++pass) {
    memcpy(want, s->t, s->nv * sizeof(double));
    size_t below = 0;
    for (size_t c = 0; c < s->nq; ++c) {
      if (meets[c] || avm_fe_column_jacobian(s, c, 1.0) >= target[c]) {
        meets[c] = 1;
        continue;
      }
      ++below;
      /* The column's factor relative to its current thickness: at least the floor of its
       * thinnest node's nominal. */
      const int32_t* v = s->q + 4 * c;
      double lo = 0.0, hi = 1.0;
      for (int k = 0; k < 4; ++k)
        lo = fmax(lo, AVM_FE_MIN_THICKNESS_FRACTION * s->nominal[s->node_comp[v[k]]] / s->t[v[k]]);
      if (lo >= 1.0) continue; /* already at the floor */
      if (avm_fe_column_jacobian(s, c, lo) < target[c]) {
        hi = lo;
      } else {
        for (int b = 0; b < AVM_FE_BISECTION_STEPS; ++b) {
          const double mid = 0.5 * (lo + hi);
          if (avm_fe_column_jacobian(s, c, mid) >= target[c])
            lo = mid;
          else
            hi = mid;
        }
      }
      for (int k = 0; k < 4; ++k) want[v[k]] = fmin(want[v[k]], lo * s->t[v[k]]);
    }
    if (below == 0) break;
    grade(s, want);
    int changed = 0;
    for (size_t i = 0; i < s->nv; ++i) {
      const double floor_t = AVM_FE_MIN_THICKNESS_FRACTION * s->nominal[s->node_comp[i]];
      const double t = fmax(want[i], floor_t);
      if (t != s->t[i])
        for (int32_t a = s->inc_start[i]; a < s->inc_start[i + 1]; ++a) meets[s->inc[a] >> 2] = 0;
      changed |= t < s->t[i];
      s->t[i] = t;
    }
    if (!changed) break;
  }
  rep->thinning_passes = pass;
  for (size_t c = 0; c < s->nq; ++c)
    if (!(avm_fe_column_jacobian(s, c, 1.0) > AVM_FE_JACOBIAN_ACCEPT)) return c;
  return s->nq;
}

static AvmStatus build_incidence(AvmContext* ctx, AvmFeOffset* s) {
  s->inc_start = (int32_t*)calloc(s->nv + 1, sizeof(int32_t));
  s->inc = (int32_t*)malloc(4 * s->nq * sizeof(int32_t) + 1);
  int32_t* fill = (int32_t*)malloc(s->nv * sizeof(int32_t) + 1);
  if (!s->inc_start || !s->inc || !fill) {
    free(fill);
    return avm_fail(ctx, AVM_ERR_NO_MEMORY, "fe: out of memory for the offset");
  }
  for (size_t c = 0; c < 4 * s->nq; ++c) ++s->inc_start[s->q[c] + 1];
  for (size_t i = 0; i < s->nv; ++i) s->inc_start[i + 1] += s->inc_start[i];
  memcpy(fill, s->inc_start, s->nv * sizeof(int32_t));
  for (size_t c = 0; c < 4 * s->nq; ++c) s->inc[fill[s->q[c]]++] = (int32_t)c;
  free(fill);
  return AVM_OK;
}

/* The report's thickness and move fields, the solid's nodes and the per-node arrays. */
static void finish(AvmFeOffset* s, AvmFeMesh* fe, double* scratch) {
  AvmFeSolidReport* rep = &fe->report;
  for (int c = 0; c < AVM_COMPONENT_COUNT; ++c) rep->min_thickness_fraction[c] = 1.0;
  for (size_t i = 0; i < s->nv; ++i) {
    const double dist = avm_dist3(s->x + 3 * i, s->x0 + 3 * i);
    fe->node_shift[i] = dist;
    if (dist > 0) ++rep->nodes_moved;
    rep->max_move = fmax(rep->max_move, dist);
    const int c = s->node_comp[i];
    const double frac = s->t[i] / s->nominal[c];
    if (frac < 1.0 - 1e-9) {
      ++rep->nodes_thinned[c];
      rep->min_thickness_fraction[c] = fmin(rep->min_thickness_fraction[c], frac);
      rep->nodes_below_half += frac < 0.5;
    }
  }
  rep->max_tilt_deg = avm_fe_offset_max_tilt_deg(s, scratch);
  memcpy(fe->node_dir, s->dir, 3 * s->nv * sizeof(double));
  for (int l = 0; l <= fe->layers; ++l)
    for (size_t i = 0; i < s->nv; ++i) solid_node(s, i, l, s->t[i], fe->xyz + 3 * ((size_t)l * s->nv + i));
}

AvmStatus avm_fe_solid_offset(AvmContext* ctx, AvmFeMesh* fe, const AvmQuadMesh* mesh, const unsigned char* fixed) {
  AvmFeSolidReport* rep = &fe->report;
  memset(rep, 0, sizeof *rep);
  AvmFeOffset s;
  memset(&s, 0, sizeof s);
  s.nv = fe->surface_nodes;
  s.nq = fe->surface_quads;
  s.layers = fe->layers;
  s.q = avm_quadmesh_quads(mesh);
  s.node_comp = fe->node_component;
  s.x0 = avm_quadmesh_points(mesh);
  s.x = fe->surface_xyz;
  s.dir = fe->node_dir;
  s.t = fe->node_thickness;
  s.fixed = fixed;
  memcpy(s.nominal, fe->thickness, sizeof s.nominal);
  memcpy(s.x, s.x0, 3 * s.nv * sizeof(double));
  for (size_t i = 0; i < s.nv; ++i) s.t[i] = s.nominal[s.node_comp[i]];
  double* scratch = (double*)malloc(3 * s.nv * sizeof(double) + 1);
  double* target = (double*)malloc(s.nq * sizeof(double) + 1);
  unsigned char* mark = (unsigned char*)malloc(2 * s.nv + 1);
  unsigned char* meets = (unsigned char*)malloc(s.nq + 1);
  AvmStatus st = (!scratch || !target || !mark || !meets) ? avm_fail(ctx, AVM_ERR_NO_MEMORY, "fe: out of memory for the offset")
                                                 : build_incidence(ctx, &s);
  char where[96];
  double clock = avm_fe_clock();
  /* 1. Safe directions. */
  if (st == AVM_OK) st = avm_fe_offset_directions(ctx, &s, rep, scratch, mark);
  rep->seconds_directions = avm_fe_clock() - clock;
  clock = avm_fe_clock();
  /* 2. Bounded untangling where the surface folds however thin the solid. */
  if (st == AVM_OK) {
    rep->tangled_columns = avm_fe_mark_thin_failures(&s, AVM_FE_JACOBIAN_ACCEPT, NULL);
    rep->tangled_columns_left = rep->tangled_columns ? avm_fe_untangle(&s, mark) : 0;
    if (rep->tangled_columns_left) {
      size_t c = 0;
      while (c < s.nq && avm_fe_column_jacobian(&s, c, AVM_FE_THIN_LIMIT_SCALE) >= AVM_FE_JACOBIAN_ACCEPT) ++c;
      st = avm_fail(ctx, AVM_ERR_NUMERIC,
                    "fe: %zu surface cells fold however thin the solid, against every offset direction tried and after "
                    "moving their nodes up to %g mm in the tangent plane; the first is surface cell %zu (%s), whose "
                    "thin-limit Jacobian is %.3g. The fitted surface is tangled there (neighbouring quads overlap): "
                    "refit or repair it; the export moves fitted nodes at most %g mm",
                    rep->tangled_columns_left, AVM_FE_MAX_SURFACE_MOVE, c, describe_cell(mesh, c, where, sizeof where),
                    avm_fe_column_jacobian(&s, c, AVM_FE_THIN_LIMIT_SCALE), AVM_FE_MAX_SURFACE_MOVE);
    }
  }
  rep->seconds_untangle = avm_fe_clock() - clock;
  clock = avm_fe_clock();
  /* 3. Directions blended towards the smooth normals as far as every column stays valid. */
  if (st == AVM_OK) st = avm_fe_blend_directions(ctx, &s, rep);
  rep->seconds_blend = avm_fe_clock() - clock;
  clock = avm_fe_clock();
  /* 4. Thickness limited by the local curvature, graded. */
  if (st == AVM_OK) {
    size_t c = thickness_step(&s, rep, target, scratch, meets);
    /* 4b. Where the floor is not enough: a direct search on the directions around the failing
     * columns (and a ring), then thinning again. */
    for (int round = 0; c < s.nq && round < AVM_FE_SEARCH_ROUNDS; ++round) {
      ++rep->search_rounds;
      memset(mark, 0, s.nv);
      for (size_t k = 0; k < s.nq; ++k)
        if (!(avm_fe_column_jacobian(&s, k, 1.0) > AVM_FE_JACOBIAN_ACCEPT))
          for (int j = 0; j < 4; ++j) mark[s.q[4 * k + j]] = 1;
      memcpy(mark + s.nv, mark, s.nv);
      for (size_t k = 0; k < s.nq; ++k) {
        const int32_t* v = s.q + 4 * k;
        if (mark[s.nv + v[0]] | mark[s.nv + v[1]] | mark[s.nv + v[2]] | mark[s.nv + v[3]])
          for (int j = 0; j < 4; ++j) mark[v[j]] = 1;
      }
      avm_fe_search_directions(&s, mark);
      c = thickness_step(&s, rep, target, scratch, meets);
    }
    if (c < s.nq) {
      char why[400];
      if (rep->doubled_back_corners) {
        char worst[96];
        snprintf(why, sizeof why,
                 "the surface doubles back at the scale of the thickness at %zu quad corners (the worst in %s, corner "
                 "sine %.2f about the surface's normal averaged over one thickness): neighbouring quads overlap at that "
                 "scale although each corner passes the fit's fold test against its own node's normal; refit",
                 rep->doubled_back_corners, describe_cell(mesh, (size_t)rep->doubled_back_cell, worst, sizeof worst),
                 rep->doubled_back_sine);
      } else {
        snprintf(why, sizeof why, "the surface curves more tightly there than the thickness allows; export it thinner "
                                  "(--thickness) or refit");
      }
      st = avm_fail(ctx, AVM_ERR_NUMERIC,
                    "fe: surface cell %zu (%s) gives a hexahedron with a scaled Jacobian of %.3g even at %.0f%% of the "
                    "nominal thickness: %s",
                    c, describe_cell(mesh, c, where, sizeof where), avm_fe_column_jacobian(&s, c, 1.0),
                    100.0 * AVM_FE_MIN_THICKNESS_FRACTION, why);
    }
  }
  rep->seconds_thickness = avm_fe_clock() - clock;
  if (st == AVM_OK) finish(&s, fe, scratch);
  free(s.inc_start);
  free(s.inc);
  free(scratch);
  free(target);
  free(mark);
  free(meets);
  return st;
}
