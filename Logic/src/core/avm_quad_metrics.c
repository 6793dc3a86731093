/* Quad and hex quality kernels (definitions in avm_quad_metrics.h). */
#include "avm_quad_metrics.h"

#include <math.h>
#include <stddef.h>

#include "avm_vec3.h"

void avm_quad_diagonal_cross(const double* xyz, const int32_t q[4], double out[3]) {
  double d1[3], d2[3];
  avm_sub3(xyz + 3 * q[2], xyz + 3 * q[0], d1);
  avm_sub3(xyz + 3 * q[3], xyz + 3 * q[1], d2);
  avm_cross3(d1, d2, out);
}

double avm_quad_diagonal_normal(const double* xyz, const int32_t q[4], double n[3]) {
  avm_quad_diagonal_cross(xyz, q, n);
  double l = avm_norm3(n);
  /* divided, not multiplied by 1/l: the callers' results depend on the last bit */
  for (int k = 0; k < 3; ++k) n[k] = l > 0 ? n[k] / l : 0.0;
  return l;
}

double avm_quad_corner_sine(const double* xyz, const int32_t q[4], int k, const double dir[3]) {
  const double* o = xyz + 3 * q[k];
  double e_next[3], e_prev[3], c[3];
  avm_sub3(xyz + 3 * q[(k + 1) & 3], o, e_next);
  avm_sub3(xyz + 3 * q[(k + 3) & 3], o, e_prev);
  avm_cross3(e_next, e_prev, c);
  double l = avm_norm3(e_next) * avm_norm3(e_prev);
  return l > 0 ? avm_dot3(c, dir) / l : -1.0;
}

double avm_quad_min_corner_sine(const double* xyz, const int32_t q[4], const double n[3]) {
  double worst = 1.0;
  for (int k = 0; k < 4; ++k) {
    double s = avm_quad_corner_sine(xyz, q, k, n);
    if (s < worst) worst = s;
  }
  return worst;
}

double avm_quad_min_corner_sine_nodes(const double* xyz, const int32_t q[4], const double* dirs) {
  double worst = 1.0;
  for (int k = 0; k < 4; ++k) {
    double s = avm_quad_corner_sine(xyz, q, k, dirs + 3 * q[k]);
    if (s < worst) worst = s;
  }
  return worst;
}

double avm_quad_node_normal(const double* xyz, const int32_t* quads, const int32_t* node_quads, int32_t count,
                            double n[3]) {
  n[0] = n[1] = n[2] = 0;
  for (int32_t a = 0; a < count; ++a) {
    double c[3];
    avm_quad_diagonal_cross(xyz, quads + 4 * node_quads[a], c);
    for (int d = 0; d < 3; ++d) n[d] += c[d];
  }
  double l = avm_norm3(n);
  for (int d = 0; d < 3; ++d) n[d] = l > 0 ? n[d] / l : 0.0;
  return l;
}

double avm_quad_corner_margin(const double* xyz, const int32_t q[4], int k, const double node_normal[3]) {
  double own[3];
  avm_quad_diagonal_normal(xyz, q, own);
  const double a = avm_quad_corner_sine(xyz, q, k, node_normal), b = avm_quad_corner_sine(xyz, q, k, own);
  return a < b ? a : b;
}

void avm_quad_angle_range(const double* xyz, const int32_t q[4], double* min_deg, double* max_deg) {
  double cmax = -1.0, cmin = 1.0; /* the corners' cosines */
  for (int k = 0; k < 4; ++k) {
    const double* o = xyz + 3 * q[k];
    double e_next[3], e_prev[3];
    avm_sub3(xyz + 3 * q[(k + 1) & 3], o, e_next);
    avm_sub3(xyz + 3 * q[(k + 3) & 3], o, e_prev);
    double ln = avm_norm3(e_next), lp = avm_norm3(e_prev);
    double c = ln > 0 && lp > 0 ? avm_dot3(e_next, e_prev) / (ln * lp) : 1.0;
    c = c > 1 ? 1 : c < -1 ? -1 : c;
    if (c > cmax) cmax = c;
    if (c < cmin) cmin = c;
  }
  if (min_deg) *min_deg = acos(cmax) * AVM_DEG;
  if (max_deg) *max_deg = acos(cmin) * AVM_DEG;
}

/* Reference coordinates (xi, eta, zeta) of the 8 hex nodes in VTK order. */
static const double kHexNode[8][3] = {{-1, -1, -1}, {1, -1, -1}, {1, 1, -1}, {-1, 1, -1},
                                      {-1, -1, 1},  {1, -1, 1},  {1, 1, 1},  {-1, 1, 1}};

void avm_hex_map_jacobian(const double* xyz, const int32_t hex[8], double a, double b, double c, double J[3][3]) {
  for (int col = 0; col < 3; ++col) J[col][0] = J[col][1] = J[col][2] = 0.0;
  for (int k = 0; k < 8; ++k) {
    const double* r = kHexNode[k];
    const double fa = 1.0 + r[0] * a, fb = 1.0 + r[1] * b, fc = 1.0 + r[2] * c;
    const double g[3] = {0.125 * r[0] * fb * fc, 0.125 * r[1] * fa * fc, 0.125 * r[2] * fa * fb};
    const double* x = xyz + 3 * hex[k];
    for (int col = 0; col < 3; ++col)
      for (int d = 0; d < 3; ++d) J[col][d] += g[col] * x[d];
  }
}

void avm_hex_point(int point, double ref[3]) {
  const double g = 0.57735026918962576; /* 1 / sqrt(3), the 2-point Gauss-Legendre abscissa */
  for (int d = 0; d < 3; ++d)
    ref[d] = point < 8 ? g * kHexNode[point][d] : point < 16 ? kHexNode[point - 8][d] : 0.0;
}

double avm_hex_point_jacobian(const double* xyz, const int32_t hex[8], int point, double* det) {
  double r[3], J[3][3], cr[3];
  avm_hex_point(point, r);
  avm_hex_map_jacobian(xyz, hex, r[0], r[1], r[2], J);
  avm_cross3(J[0], J[1], cr);
  const double dj = avm_dot3(cr, J[2]);
  if (det) *det = dj;
  const double lengths = avm_norm3(J[0]) * avm_norm3(J[1]) * avm_norm3(J[2]);
  return lengths > 0 ? dj / lengths : -1.0;
}

double avm_hex_scaled_jacobian(const double* xyz, const int32_t hex[8]) {
  /* Verdict's corner Jacobians are the trilinear map's at the corner nodes (its columns there
   * are half the corner's edges, in Verdict's right-handed order), its centre Jacobian the map's
   * at the centre (the principal axes over four). */
  double worst = 1.0;
  for (int p = AVM_HEX_CORNER_POINT; p < AVM_HEX_POINTS; ++p) {
    const double sj = avm_hex_point_jacobian(xyz, hex, p, NULL);
    if (sj < worst || sj != sj) worst = sj;
  }
  return worst;
}
