/* The hexahedron Jacobian where FE solvers evaluate it, and the solid mesh's check that every
 * hexahedron passes it (see avm_fe_hex_jacobian in avm_fe.h). */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "avm_fe_internal.h"
#include "avm_vec3.h"

/* Reference coordinates (xi, eta, zeta) of the 8 nodes in VTK / Abaqus C3D8 order. */
static const double kNode[8][3] = {{-1, -1, -1}, {1, -1, -1}, {1, 1, -1}, {-1, 1, -1},
                                   {-1, -1, 1},  {1, -1, 1},  {1, 1, 1},  {-1, 1, 1}};

/* The trilinear map's Jacobian columns dX/dxi, dX/deta, dX/dzeta at (a, b, c) of the reference
 * cube [-1, 1]^3: dN_k/dxi = xi_k (1 + eta_k b)(1 + zeta_k c) / 8, and so on. */
static void jacobian_at(const double* x, double a, double b, double c, double J[3][3]) {
  memset(J, 0, 9 * sizeof(double));
  for (int k = 0; k < 8; ++k) {
    const double* r = kNode[k];
    const double fa = 1.0 + r[0] * a, fb = 1.0 + r[1] * b, fc = 1.0 + r[2] * c;
    const double g[3] = {0.125 * r[0] * fb * fc, 0.125 * r[1] * fa * fc, 0.125 * r[2] * fa * fb};
    for (int col = 0; col < 3; ++col)
      for (int d = 0; d < 3; ++d) J[col][d] += g[col] * x[3 * k + d];
  }
}

const char* avm_fe_hex_point_name(int point, char* buffer, size_t size) {
  if (point >= 0 && point < 8)
    snprintf(buffer, size, "Gauss point %d", point + 1);
  else if (point >= 8 && point < 16)
    snprintf(buffer, size, "corner node %d", point - 8 + 1);
  else
    snprintf(buffer, size, "centre");
  return buffer;
}

void avm_fe_hex_jacobian(const double x[24], AvmHexJacobian* out) {
  const double g = 1.0 / sqrt(3.0); /* the 2-point Gauss-Legendre abscissa */
  out->min_det = INFINITY;
  out->min_scaled = INFINITY;
  out->worst_point = -1;
  for (int p = 0; p < AVM_FE_HEX_JACOBIAN_POINTS; ++p) {
    double a = 0, b = 0, c = 0;
    if (p < 8) {
      a = g * kNode[p][0], b = g * kNode[p][1], c = g * kNode[p][2];
    } else if (p < 16) {
      a = kNode[p - 8][0], b = kNode[p - 8][1], c = kNode[p - 8][2];
    }
    double J[3][3], cr[3];
    jacobian_at(x, a, b, c, J);
    avm_cross3(J[0], J[1], cr);
    const double det = avm_dot3(cr, J[2]);
    const double lengths = avm_norm3(J[0]) * avm_norm3(J[1]) * avm_norm3(J[2]);
    const double scaled = lengths > 0 ? det / lengths : -1.0;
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
