/* The hexahedron Jacobian where FE solvers evaluate it, and the solid mesh's check that every
 * hexahedron passes it (see avm_fe_hex_jacobian in avm_fe.h). */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "avm_fe_internal.h"
#include "avm_quad_metrics.h"

const char* avm_fe_hex_point_name(int point, char* buffer, size_t size) {
  if (point >= 0 && point < 8)
    snprintf(buffer, size, "Gauss point %d", point + 1);
  else if (point >= 8 && point < 16)
    snprintf(buffer, size, "corner node %d", point - 8 + 1);
  else
    snprintf(buffer, size, "centre");
  return buffer;
}

_Static_assert(AVM_FE_HEX_JACOBIAN_POINTS == AVM_HEX_POINTS, "the public point count is core's");

void avm_fe_hex_jacobian(const double x[24], AvmHexJacobian* out) {
  static const int32_t kIds[8] = {0, 1, 2, 3, 4, 5, 6, 7};
  out->min_det = INFINITY;
  out->min_scaled = INFINITY;
  out->worst_point = -1;
  for (int p = 0; p < AVM_FE_HEX_JACOBIAN_POINTS; ++p) {
    double det;
    const double scaled = avm_hex_point_jacobian(x, kIds, p, &det);
    if (det < out->min_det || !isfinite(det)) out->min_det = det;
    if (scaled < out->min_scaled || !isfinite(scaled)) {
      out->min_scaled = scaled;
      out->worst_point = p;
    }
  }
}

/* The 8 node positions of hex e of the FE mesh. */
static void hex_nodes(const AvmFeMesh* fe, size_t e, double x[24]) {
  for (int k = 0; k < 8; ++k) memcpy(x + 3 * k, fe->xyz + 3 * (size_t)fe->conn[8 * e + k], 3 * sizeof(double));
}

AvmStatus avm_fe_check_solver_jacobian(AvmContext* ctx, AvmFeMesh* fe) {
  size_t failing = 0, first = 0;
  AvmHexJacobian first_j = {0, 0, -1};
  double worst = INFINITY;
  for (size_t e = 0; e < fe->n_elements; ++e) {
    double x[24];
    hex_nodes(fe, e, x);
    AvmHexJacobian j;
    avm_fe_hex_jacobian(x, &j);
    if (j.min_scaled < worst || !isfinite(j.min_scaled)) worst = j.min_scaled;
    if (!(j.min_det > 0.0) || !(j.min_scaled > 0.0)) {
      if (failing++ == 0) {
        first = e;
        first_j = j;
      }
    }
  }
  fe->report.min_solver_jacobian = worst;
  if (!failing) return AVM_OK;
  const size_t cell = first % fe->surface_quads;
  const int layer = (int)(first / fe->surface_quads);
  char where[32];
  return avm_fail(ctx, AVM_ERR_NUMERIC,
                  "fe: %zu hexahedra have a Jacobian <= 0 where FEBio and CalculiX evaluate it; the first is element %zu "
                  "(%s, layer %d, surface cell %zu): det J %.3g (scaled %.3g) at its %s. A solver would refuse this mesh "
                  "(FEBio: \"Negative jacobian detected\"), so it is not written",
                  failing, first + 1, avm_component_name(fe->component[first]), layer + 1, cell, first_j.min_det,
                  first_j.min_scaled, avm_fe_hex_point_name(first_j.worst_point, where, sizeof where));
}
