/* Node triples of the grading term (stage 3): consecutive nodes along each column of
 * each leaflet's grid, attachment line to free edge.
 *
 * Only the leaflet columns: measured on the 20 benchmark cases (Testing/Benchmarks/results/fit.md), this is where the
 * bounded aspect and angle terms let one row take a commissure's whole shear. Adding the
 * leaflet rows, the wall columns or the wall rows made the median aspect ratio the same or
 * worse (wall columns: case 14 1.491 -> 1.511) for up to 3x the residual blocks. */
#include <stdlib.h>

#include "avm_fit_internal.h"

/* Append triple (a, b, d) when at least one of its nodes is free to move (interior). */
static void add_line(AvmFitState* s, int c, int32_t a, int32_t b, int32_t d) {
  if (s->role[a] != AVM_NODE_INTERIOR && s->role[b] != AVM_NODE_INTERIOR && s->role[d] != AVM_NODE_INTERIOR) return;
  int32_t* t = s->comp_lines[c] + 3 * s->comp_line_count[c]++;
  t[0] = a, t[1] = b, t[2] = d;
}

AvmStatus avm_fit_build_lines(AvmFitState* s, const AvmQuadMesh* templ) {
  for (int c = AVM_COMPONENT_LEAFLET0; c < AVM_COMPONENT_COUNT; ++c) {
    const AvmComponentGrid* g = avm_quadmesh_find_grid(templ, c);
    if (!g) continue; /* a template without grids: no grading term for this leaflet */
    const int64_t nu = g->nu, nv = g->nv;
    if (nu < 1 || nv < 1 || g->first_node < 0 || (int64_t)g->first_node + nu * nv > (int64_t)s->n_nodes)
      return avm_fail(s->ctx, AVM_ERR_FORMAT, "fit: template grid of %s (%lld x %lld from node %d) does not fit its %zu nodes",
                      avm_component_name(c), (long long)nu, (long long)nv, g->first_node, s->n_nodes);
    for (int64_t k = 0; k < nu * nv; ++k)
      if (s->node_component[g->first_node + k] != c)
        return avm_fail(s->ctx, AVM_ERR_FORMAT, "fit: template grid of %s holds node %lld of another component",
                        avm_component_name(c), (long long)(g->first_node + k));
    if (nv < 3) continue;
    s->comp_lines[c] = (int32_t*)malloc(3 * (size_t)(nu * (nv - 2)) * sizeof(int32_t));
    if (!s->comp_lines[c]) return avm_fail(s->ctx, AVM_ERR_NO_MEMORY, "fit: out of memory");
    for (int64_t i = 0; i < nu; ++i)
      for (int64_t j = 1; j + 1 < nv; ++j)
        add_line(s, c, (int32_t)(g->first_node + (j - 1) * nu + i), (int32_t)(g->first_node + j * nu + i),
                 (int32_t)(g->first_node + (j + 1) * nu + i));
  }
  return AVM_OK;
}
