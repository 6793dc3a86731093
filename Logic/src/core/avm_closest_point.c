/* Closest points on segments and triangles (contracts in avm_closest_point.h). */
#include "avm_closest_point.h"

#include <math.h>
#include <string.h>

#include "avm_vec3.h"


double avm_closest_point_on_segment(const double p[3], const double a[3], const double b[3], double out[3]) {
  double ab[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, ap[3] = {p[0] - a[0], p[1] - a[1], p[2] - a[2]};
  double len2 = avm_dot3(ab, ab), t = len2 > 0.0 ? avm_dot3(ap, ab) / len2 : 0.0;
  t = t < 0.0 ? 0.0 : (t > 1.0 ? 1.0 : t);
  for (int k = 0; k < 3; ++k) out[k] = a[k] + t * ab[k];
  return t;
}

void avm_closest_point_on_triangle(const double p[3], const double a[3], const double b[3], const double c[3],
                                   double out[3]) {
  double ab[3], ac[3], ap[3], bp[3], cp[3], n[3];
  for (int k = 0; k < 3; ++k) {
    ab[k] = b[k] - a[k];
    ac[k] = c[k] - a[k];
    ap[k] = p[k] - a[k];
    bp[k] = p[k] - b[k];
    cp[k] = p[k] - c[k];
  }
  avm_cross3(ab, ac, n);
  double scale = avm_dot3(ab, ab) + avm_dot3(ac, ac);
  if (!(avm_dot3(n, n) > 1e-24 * scale * scale)) { /* degenerate: nearest of the three edges */
    double best[3], cand[3], d = INFINITY;
    const double* e[3][2] = {{a, b}, {b, c}, {c, a}};
    for (int i = 0; i < 3; ++i) {
      avm_closest_point_on_segment(p, e[i][0], e[i][1], cand);
      double di = avm_sqdist3(p, cand);
      if (di < d) {
        d = di;
        memcpy(best, cand, sizeof best);
      }
    }
    memcpy(out, best, sizeof best);
    return;
  }
  double d1 = avm_dot3(ab, ap), d2 = avm_dot3(ac, ap);
  if (d1 <= 0.0 && d2 <= 0.0) { memcpy(out, a, 3 * sizeof(double)); return; }
  double d3 = avm_dot3(ab, bp), d4 = avm_dot3(ac, bp);
  if (d3 >= 0.0 && d4 <= d3) { memcpy(out, b, 3 * sizeof(double)); return; }
  double vc = d1 * d4 - d3 * d2;
  if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0) {
    double v = d1 / (d1 - d3);
    for (int k = 0; k < 3; ++k) out[k] = a[k] + v * ab[k];
    return;
  }
  double d5 = avm_dot3(ab, cp), d6 = avm_dot3(ac, cp);
  if (d6 >= 0.0 && d5 <= d6) { memcpy(out, c, 3 * sizeof(double)); return; }
  double vb = d5 * d2 - d1 * d6;
  if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0) {
    double w = d2 / (d2 - d6);
    for (int k = 0; k < 3; ++k) out[k] = a[k] + w * ac[k];
    return;
  }
  double va = d3 * d6 - d5 * d4;
  if (va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0) {
    double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    for (int k = 0; k < 3; ++k) out[k] = b[k] + w * (c[k] - b[k]);
    return;
  }
  double denom = 1.0 / (va + vb + vc), v = vb * denom, w = vc * denom;
  for (int k = 0; k < 3; ++k) out[k] = a[k] + ab[k] * v + ac[k] * w;
}
