/* The template adapted to the valve's proportions (avm_fit_internal.h, avm_fit_adapt_wall). */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "avm_fit_internal.h"
#include "avm_internal.h"
#include "avm_vec3.h"

/* A band whose rows are flatter than this fraction of their column's width takes its adapted
 * corners as the angle term's reference: the boundary's slant across such a band is a shear that
 * the interior nodes could only undo by bending the column, which in rows this thin folds them. */
static const double kThinBand = 0.5;

int32_t avm_fit_wall_crown_row(const AvmQuadMesh* templ, const AvmComponentGrid* g) {
  for (size_t k = 0; k < avm_quadmesh_node_set_count(templ); ++k) {
    size_t count;
    const int32_t* ids;
    const char* name = avm_quadmesh_node_set(templ, k, &count, &ids);
    if (strcmp(name, "wall_attachment0") != 0 || count == 0) continue;
    int32_t row = (ids[0] - g->first_node) / g->nu;
    for (size_t i = 0; i < count; ++i)
      if ((ids[i] - g->first_node) / g->nu != row) return -1;
    return row > 0 && row < g->nv - 1 ? row : -1;
  }
  return -1;
}

/* Nodes of column i between rows j0 and j1 (inclusive ends fixed) moved to equal arc-length
 * steps along the polyline the column's nodes form now. scratch: j1 - j0 + 1 doubles. */
static void even_column(double* x, const AvmComponentGrid* g, int32_t i, int32_t j0, int32_t j1, double* arc,
                        double* path) {
  const int32_t n = j1 - j0 + 1;
  for (int32_t j = 0; j < n; ++j) memcpy(path + 3 * j, x + 3 * (g->first_node + (j0 + j) * g->nu + i), 3 * sizeof(double));
  arc[0] = 0;
  for (int32_t j = 1; j < n; ++j) arc[j] = arc[j - 1] + avm_dist3(path + 3 * j, path + 3 * (j - 1));
  const double total = arc[n - 1];
  if (!(total > 0)) return;
  int32_t seg = 0;
  for (int32_t j = 1; j + 1 < n; ++j) {
    const double want = total * (double)j / (double)(n - 1);
    while (seg + 2 < n && arc[seg + 1] < want) ++seg;
    const double len = arc[seg + 1] - arc[seg], f = len > 0 ? (want - arc[seg]) / len : 0.0;
    double* out = x + 3 * (g->first_node + (j0 + j) * g->nu + i);
    for (int d = 0; d < 3; ++d) out[d] = path[3 * seg + d] + f * (path[3 * (seg + 1) + d] - path[3 * seg + d]);
  }
}

/* Nodes of column i strictly between rows j0 and j1 placed on the wall's target surface under the
 * chord between the column's end nodes (closest points of evenly spaced chord points). A chord
 * runs inside the root from rim to crown, so its closest points on the wall keep their order along
 * the column: the column cannot fold back on itself, however thin the band, whereas stage 2's
 * smoothed layout folds it where the crown sits much nearer the rim than in the template. */
static void chord_column(AvmFitState* s, const AvmComponentGrid* g, int32_t i, int32_t j0, int32_t j1) {
  const double *a = s->x + 3 * (g->first_node + j0 * g->nu + i), *b = s->x + 3 * (g->first_node + j1 * g->nu + i);
  for (int32_t j = j0 + 1; j < j1; ++j) {
    const double f = (double)(j - j0) / (double)(j1 - j0);
    double p[3];
    for (int d = 0; d < 3; ++d) p[d] = a[d] + f * (b[d] - a[d]);
    double* out = s->x + 3 * (g->first_node + j * g->nu + i);
    if (s->bvh[AVM_COMPONENT_WALL])
      avm_bvh_closest(s->bvh[AVM_COMPONENT_WALL], p, out, NULL);
    else
      memcpy(out, p, sizeof p);
  }
}

AvmStatus avm_fit_adapt_wall(AvmFitState* s, const AvmQuadMesh* templ, int relayout) {
  const AvmComponentGrid* g = avm_quadmesh_find_grid(templ, AVM_COMPONENT_WALL);
  memcpy(s->shape_ref, s->x0, 3 * s->n_nodes * sizeof(double));
  if (!g || g->nv < 3 || g->nu < 3 || g->first_node < 0 ||
      (size_t)g->first_node + (size_t)g->nu * (size_t)g->nv > s->n_nodes)
    return AVM_OK; /* no wall grid: the template's own shapes stay the reference */
  const int32_t crown = avm_fit_wall_crown_row(templ, g);
  if (crown < 0) return AVM_OK;
  double* arc = (double*)malloc(4 * (size_t)g->nv * sizeof(double));
  if (!arc) return avm_fail(s->ctx, AVM_ERR_NO_MEMORY, "fit: out of memory");
  for (int32_t i = 0; relayout && i < g->nu; ++i) {
    chord_column(s, g, i, 0, crown);
    chord_column(s, g, i, crown, g->nv - 1);
    even_column(s->x, g, i, 0, crown, arc, arc + g->nv);
    even_column(s->x, g, i, crown, g->nv - 1, arc, arc + g->nv);
  }
  free(arc);
  { /* the thin bands */
    free(s->angle_from_shape);
    s->angle_from_shape = (uint8_t*)calloc(s->n_quads + 1, 1);
    if (!s->angle_from_shape) return avm_fail(s->ctx, AVM_ERR_NO_MEMORY, "fit: out of memory");
    for (int32_t i = 0; i < g->nu; ++i)
      for (int band = 0; band < 2; ++band) {
        const int32_t j0 = band ? crown : 0, j1 = band ? g->nv - 1 : crown;
        double height = 0, width = 0;
        for (int32_t j = j0; j < j1; ++j) {
          const double* a = s->x + 3 * (g->first_node + j * g->nu + i);
          height += avm_dist3(a, a + 3 * g->nu);
          width += avm_dist3(a, s->x + 3 * (g->first_node + j * g->nu + (i + 1) % g->nu)) / (j1 - j0);
        }
        if (!(height / (j1 - j0) < kThinBand * width)) continue;
        for (int32_t j = j0; j < j1; ++j) {
          s->angle_from_shape[g->first_cell + j * g->nu + i] = 1;
          s->angle_from_shape[g->first_cell + j * g->nu + (i + g->nu - 1) % g->nu] = 1;
        }
      }
  }
  for (int32_t j = 0; j < g->nv; ++j)
    for (int32_t i = 0; i < g->nu; ++i) {
      const size_t id = (size_t)g->first_node + (size_t)j * g->nu + i;
      memcpy(s->shape_ref + 3 * id, s->x + 3 * id, 3 * sizeof(double));
    }
  return AVM_OK;
}

AvmStatus avm_fit_adapt_leaflets(AvmFitState* s) {
  if (!s->angle_from_shape) s->angle_from_shape = (uint8_t*)calloc(s->n_quads + 1, 1);
  if (!s->angle_from_shape) return avm_fail(s->ctx, AVM_ERR_NO_MEMORY, "fit: out of memory");
  for (int c = AVM_COMPONENT_LEAFLET0; c < AVM_COMPONENT_COUNT; ++c) {
    for (size_t k = 0; k < s->comp_node_count[c]; ++k) {
      const int32_t i = s->comp_nodes[c][k];
      memcpy(s->shape_ref + 3 * i, s->x + 3 * i, 3 * sizeof(double));
    }
    for (size_t k = 0; k < s->comp_quad_count[c]; ++k) s->angle_from_shape[s->comp_quads[c][k]] = 1;
  }
  return AVM_OK;
}
