/* Quad and hex quality kernels (definitions in avm_quad_metrics.h). */
#include "avm_quad_metrics.h"

#include <math.h>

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

/* det[a b c], expanded along a. */
static double det3(const double a[3], const double b[3], const double c[3]) {
  return a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0]) + a[2] * (b[0] * c[1] - b[1] * c[0]);
}

double avm_hex_scaled_jacobian(const double* xyz, const int32_t hex[8]) {
  /* Verdict's corner edges (VTK order): the corner node, then its three neighbours. */
  static const int kCorner[8][4] = {{0, 1, 3, 4}, {1, 2, 0, 5}, {2, 3, 1, 6}, {3, 0, 2, 7},
                                    {4, 7, 5, 0}, {5, 4, 6, 1}, {6, 5, 7, 2}, {7, 6, 4, 3}};
  double worst = 1.0;
  for (int c = 0; c < 8; ++c) {
    const double* o = xyz + 3 * hex[kCorner[c][0]];
    double e[3][3], len[3];
    for (int k = 0; k < 3; ++k) {
      avm_sub3(xyz + 3 * hex[kCorner[c][k + 1]], o, e[k]);
      len[k] = avm_norm3(e[k]);
    }
    double denom = len[0] * len[1] * len[2];
    double sj = denom > 0 ? det3(e[0], e[1], e[2]) / denom : -1.0;
    if (sj < worst) worst = sj;
  }
  /* The centre: the principal axes, each the sum of the four edges along one direction. */
  static const int kAxis[3][8] = {{1, 2, 5, 6, 0, 3, 4, 7}, {2, 3, 6, 7, 0, 1, 4, 5}, {4, 5, 6, 7, 0, 1, 2, 3}};
  double ax[3][3], len[3];
  for (int a = 0; a < 3; ++a) {
    for (int d = 0; d < 3; ++d) {
      double v = 0;
      for (int k = 0; k < 4; ++k) v += xyz[3 * hex[kAxis[a][k]] + d] - xyz[3 * hex[kAxis[a][k + 4]] + d];
      ax[a][d] = v;
    }
    len[a] = avm_norm3(ax[a]);
  }
  double denom = len[0] * len[1] * len[2];
  double sj = denom > 0 ? det3(ax[0], ax[1], ax[2]) / denom : -1.0;
  return sj < worst ? sj : worst;
}
