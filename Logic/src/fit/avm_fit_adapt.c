/* The template adapted to the valve's proportions (avm_fit_internal.h, avm_fit_adapt_wall). */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "avm_fit_internal.h"
#include "avm_internal.h"
#include "avm_vec3.h"

/* Row of the wall grid that holds the attachment (crown) nodes, from the wall_attachment0
 * node set; -1 when the template has none or it is not one row of the grid. */
static int32_t crown_row(const AvmQuadMesh* templ, const AvmComponentGrid* g) {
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

AvmStatus avm_fit_adapt_wall(AvmFitState* s, const AvmQuadMesh* templ) {
  const AvmComponentGrid* g = avm_quadmesh_find_grid(templ, AVM_COMPONENT_WALL);
  memcpy(s->shape_ref, s->x0, 3 * s->n_nodes * sizeof(double));
  if (!g || g->nv < 3 || g->first_node < 0 || (size_t)g->first_node + (size_t)g->nu * (size_t)g->nv > s->n_nodes)
    return AVM_OK; /* no wall grid: the template's own shapes stay the reference */
  const int32_t crown = crown_row(templ, g);
  if (crown < 0) return AVM_OK;
  double* arc = (double*)malloc(4 * (size_t)g->nv * sizeof(double));
  if (!arc) return avm_fail(s->ctx, AVM_ERR_NO_MEMORY, "fit: out of memory");
  for (int32_t i = 0; i < g->nu; ++i) {
    even_column(s->x, g, i, 0, crown, arc, arc + g->nv);
    even_column(s->x, g, i, crown, g->nv - 1, arc, arc + g->nv);
  }
  free(arc);
  for (int32_t j = 0; j < g->nv; ++j)
    for (int32_t i = 0; i < g->nu; ++i) {
      const size_t id = (size_t)g->first_node + (size_t)j * g->nu + i;
      memcpy(s->shape_ref + 3 * id, s->x + 3 * id, 3 * sizeof(double));
    }
  return AVM_OK;
}
