/* What the valve allows the template (avm_fit.h, avm_fit_reach): the median aspect ratio of the
 * template's grid with its rows evenly spaced between the fitted boundary rows, and how far the
 * annotated curves lie from their surfaces; and the account of the bars a fit fails in those terms. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "avm/avm_fit.h"
#include "avm/avm_quality.h"
#include "avm/avm_template.h"
#include "avm_bvh.h"
#include "avm_internal.h"
#include "avm_vec3.h"

static const char* const kComponentNames[AVM_COMPONENT_COUNT] = {"wall", "leaflet0", "leaflet1", "leaflet2"};

/* Row of the wall's crown (the wall_attachment0 node set's row in grid g), or -1. */
static int32_t crown_row(const AvmQuadMesh* m, const AvmComponentGrid* g) {
  for (size_t k = 0; k < avm_quadmesh_node_set_count(m); ++k) {
    size_t count;
    const int32_t* ids;
    if (strcmp(avm_quadmesh_node_set(m, k, &count, &ids), "wall_attachment0") != 0 || !count) continue;
    const int32_t row = (ids[0] - g->first_node) / g->nu;
    for (size_t i = 0; i < count; ++i)
      if ((ids[i] - g->first_node) / g->nu != row) return -1;
    return row > 0 && row < g->nv - 1 ? row : -1;
  }
  return -1;
}

/* The evenly spaced layout of grid g's cells: each fitted column's nodes moved along the column (its
 * polyline through the fitted nodes) to even arc-length spacing between the band's boundary rows (r0,
 * r1: the rims and the crown for the wall, the attachment line and the free edge for a leaflet), the
 * columns and boundary rows as fitted; per cell its aspect ratio (Verdict's, Lmax (L0 + L1 + L2 + L3)
 * / (4 A) with A half the diagonals' cross product: the same on a planar quad), row height and column
 * width into a, h, w (one per cell, in cell order). y: scratch of 3 nu nv doubles. */
static void layout_cells(const double* x, const AvmComponentGrid* g, int32_t crown, double* y, double* a, double* ar,
                         double* h, double* w) {
  const int32_t nu = g->nu, nv = g->nv, cols = g->periodic_u ? nu : nu - 1;
  const double* base = x + 3 * (size_t)g->first_node;
  for (int band = 0; band < (crown > 0 ? 2 : 1); ++band) {
    const int32_t r0 = crown > 0 && band ? crown : 0, r1 = crown > 0 && !band ? crown : nv - 1;
    for (int32_t j = 0; j < nu; ++j) {
      double total = 0;
      for (int32_t k = r0; k < r1; ++k) total += avm_dist3(base + 3 * ((k + 1) * nu + j), base + 3 * (k * nu + j));
      int32_t seg = r0;
      double at = 0; /* arc length at node seg */
      for (int32_t k = r0; k <= r1; ++k) {
        const double want = total * (k - r0) / (double)(r1 - r0);
        double l = seg < r1 ? avm_dist3(base + 3 * ((seg + 1) * nu + j), base + 3 * (seg * nu + j)) : 0;
        while (seg < r1 - 1 && at + l < want) at += l, ++seg, l = avm_dist3(base + 3 * ((seg + 1) * nu + j), base + 3 * (seg * nu + j));
        const double f = l > 0 ? (want - at) / l : 0, t = f < 0 ? 0 : f > 1 ? 1 : f;
        const double *p = base + 3 * (seg * nu + j), *q = base + 3 * ((seg < r1 ? seg + 1 : seg) * nu + j);
        for (int d = 0; d < 3; ++d) y[3 * (k * nu + j) + d] = p[d] + t * (q[d] - p[d]);
      }
    }
  }
  for (int32_t r = 0; r + 1 < nv; ++r)
    for (int32_t j = 0; j < cols; ++j) {
      const double* c[4] = {y + 3 * (r * nu + j), y + 3 * (r * nu + (j + 1) % nu), y + 3 * ((r + 1) * nu + (j + 1) % nu),
                            y + 3 * ((r + 1) * nu + j)};
      double lmax = 0, sum = 0, d1[3], d2[3], cr[3];
      for (int k = 0; k < 4; ++k) {
        const double l = avm_dist3(c[k], c[(k + 1) & 3]);
        sum += l, lmax = l > lmax ? l : lmax;
      }
      avm_sub3(c[2], c[0], d1);
      avm_sub3(c[3], c[1], d2);
      avm_cross3(d1, d2, cr);
      const double area = 0.5 * avm_norm3(cr);
      const size_t cell = (size_t)r * (size_t)cols + (size_t)j;
      a[cell] = area > 0 ? lmax * sum / (4.0 * area) : INFINITY;
      /* the same cell as a rectangle: its row height, the column widths at the band's boundary rows
       * interpolated; Verdict's aspect ratio of a rectangle of side ratio s is (1 + s) / 2 */
      const int32_t r0 = crown > 0 && r >= crown ? crown : 0, r1 = crown > 0 && r < crown ? crown : nv - 1;
      const double* b0[2] = {y + 3 * (r0 * nu + j), y + 3 * (r0 * nu + (j + 1) % nu)};
      const double* b1[2] = {y + 3 * (r1 * nu + j), y + 3 * (r1 * nu + (j + 1) % nu)};
      const double f = (r - r0 + 0.5) / (double)(r1 - r0);
      const double width = avm_dist3(b0[1], b0[0]) + f * (avm_dist3(b1[1], b1[0]) - avm_dist3(b0[1], b0[0]));
      const double height = 0.5 * (avm_dist3(c[3], c[0]) + avm_dist3(c[2], c[1]));
      const double lo = height < width ? height : width, hi = height < width ? width : height;
      ar[cell] = lo > 0 ? 0.5 * (1.0 + hi / lo) : INFINITY;
      h[cell] = height, w[cell] = width;
    }
}

AvmStatus avm_fit_reach(AvmContext* ctx, const AvmQuadMesh* m, const AvmFitTargets* t, AvmFitReach* out) {
  if (!m || !t || !out) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "fit reach: NULL mesh, targets or output");
  memset(out, 0, sizeof *out);
  const size_t n = avm_quadmesh_point_count(m);
  const double* x = avm_quadmesh_points(m);
  for (int c = 0; c < AVM_COMPONENT_COUNT; ++c) {
    const AvmComponentGrid* g = avm_quadmesh_find_grid(m, c);
    if (!g || g->nu < 2 || g->nv < 2 || (size_t)g->first_node + (size_t)g->nu * (size_t)g->nv > n)
      return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "fit reach: the mesh has no usable %s grid", kComponentNames[c]);
    const size_t cells = (size_t)(g->periodic_u ? g->nu : g->nu - 1) * (size_t)(g->nv - 1);
    double* v = (double*)malloc((4 * cells + 3 * (size_t)g->nu * (size_t)g->nv) * sizeof(double));
    if (!v) return avm_fail(ctx, AVM_ERR_NO_MEMORY, "fit reach: out of memory");
    layout_cells(x, g, c == AVM_COMPONENT_WALL ? crown_row(m, g) : -1, v + 4 * cells, v, v + cells, v + 2 * cells,
                 v + 3 * cells);
    out->aspect_layout[c] = avm_stats(v, cells).median;
    out->aspect_proportions[c] = avm_stats(v + cells, cells).median;
    out->row_height[c] = avm_stats(v + 2 * cells, cells).median;
    out->column_width[c] = avm_stats(v + 3 * cells, cells).median;
    free(v);
  }
  /* boundary nodes (the nodes of the node sets with a target curve) against their surfaces */
  const int32_t* comp = avm_quadmesh_components(m);
  const int32_t* quads = avm_quadmesh_quads(m);
  int32_t* node_comp = (int32_t*)malloc(n * sizeof(int32_t) + 1);
  if (!node_comp) return avm_fail(ctx, AVM_ERR_NO_MEMORY, "fit reach: out of memory");
  for (size_t i = 0; i < n; ++i) node_comp[i] = -1;
  for (size_t q = 0; q < avm_quadmesh_quad_count(m); ++q)
    for (int k = 0; k < 4; ++k) node_comp[quads[4 * q + k]] = comp ? comp[q] : 0;
  AvmStatus st = AVM_OK;
  for (int c = 0; c < AVM_COMPONENT_COUNT && st == AVM_OK; ++c) {
    const AvmSurface* s = t->surfaces[c];
    AvmBvh* bvh = s ? avm_bvh_build(ctx, avm_surface_points(s), avm_surface_point_count(s), avm_surface_triangles(s),
                                    avm_surface_triangle_count(s))
                    : NULL;
    if (!bvh) {
      st = s ? avm_fail(ctx, AVM_ERR_NO_MEMORY, "fit reach: out of memory")
             : avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "fit reach: no target surface for component %d", c);
      break;
    }
    for (size_t k = 0; k < avm_quadmesh_node_set_count(m); ++k) {
      size_t count;
      const int32_t* ids;
      if (!avm_template_target_curve(avm_quadmesh_node_set(m, k, &count, &ids))) continue;
      for (size_t i = 0; i < count; ++i) {
        if (ids[i] < 0 || (size_t)ids[i] >= n || node_comp[ids[i]] != c) continue;
        const double d = avm_bvh_closest(bvh, x + 3 * ids[i], NULL, NULL);
        if (d > out->boundary_surface_max[c]) out->boundary_surface_max[c] = d;
      }
    }
    avm_bvh_destroy(bvh);
  }
  free(node_comp);
  return st;
}

int avm_fit_reach_describe(const AvmFitQuality* q, const AvmFitReach* r, char* buf, size_t cap) {
  size_t len = 0;
  char none[1];
  if (!buf || cap == 0) buf = none, cap = 1;
  buf[0] = '\0';
#define PUT(...)                                                                                    \
  do {                                                                                              \
    int w_ = snprintf(buf + (len < cap ? len : cap - 1), len < cap ? cap - len : 1, __VA_ARGS__); \
    if (w_ > 0) len += (size_t)w_;                                                                  \
  } while (0)
  if (!q || !r || q->meets) return 0;
  for (int c = 0; c < AVM_COMPONENT_COUNT; ++c) {
    if (!(q->aspect_median[c] > AVM_FIT_ASPECT_MEDIAN)) continue;
    const double hi = r->row_height[c] > r->column_width[c] ? r->row_height[c] : r->column_width[c];
    const double lo = r->row_height[c] > r->column_width[c] ? r->column_width[c] : r->row_height[c];
    if (r->aspect_proportions[c] > AVM_FIT_ASPECT_MEDIAN)
      PUT(" %s median aspect ratio: not reachable with this template at this valve's proportions: its rows evenly "
          "spaced give rectangles of median aspect %.3f (rows %.2f mm tall, columns %.2f mm wide, %.1f : 1);",
          kComponentNames[c], r->aspect_proportions[c], r->row_height[c], r->column_width[c],
          lo > 0 ? hi / lo : INFINITY);
    else
      PUT(" %s median aspect ratio %.3f: the valve's proportions allow %.3f (rows evenly spaced, as rectangles); "
          "the fitted columns with their rows evenly spaced give %.3f: %s;",
          kComponentNames[c], q->aspect_median[c], r->aspect_proportions[c], r->aspect_layout[c],
          r->aspect_layout[c] > AVM_FIT_ASPECT_MEDIAN ? "the columns' shear (at the scallops and commissures), not the "
                                                         "proportions, keeps it above the bar"
                                                       : "the fit's shortfall");
  }
  if (q->placement_checked && q->off_surface) {
    double off_max[AVM_COMPONENT_COUNT] = {0};
    size_t listed[AVM_COMPONENT_COUNT] = {0};
    for (size_t k = 0; k < q->issue_count; ++k) {
      const AvmFitIssue* is = q->issues + k;
      if (is->reason != AVM_FIT_ISSUE_OFF_SURFACE || is->component < 0 || is->component >= AVM_COMPONENT_COUNT) continue;
      ++listed[is->component];
      if (is->value > off_max[is->component]) off_max[is->component] = is->value;
    }
    for (int c = 0; c < AVM_COMPONENT_COUNT; ++c) {
      if (!listed[c]) continue;
      if (r->boundary_surface_max[c] > off_max[c])
        PUT(" %s interior nodes off the surface (up to %.3f mm): its annotated curves lie up to %.3f mm from it, so "
            "the rows beside them cannot all be on it without folding corners;",
            kComponentNames[c], off_max[c], r->boundary_surface_max[c]);
      else
        PUT(" %s interior nodes off the surface (up to %.3f mm; its curves lie within %.3f mm of it): the fit's "
            "shortfall;", kComponentNames[c], off_max[c], r->boundary_surface_max[c]);
    }
  }
#undef PUT
  return (int)len;
}
