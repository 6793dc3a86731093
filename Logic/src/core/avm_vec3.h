/* Private: the library's one set of 3-vector kernels and angle constants (inline, C11).
 * Convention everywhere: inputs first, the output (if any) last, e.g. avm_sub3(a, b, out) is
 * out = a - b. Outputs may alias inputs. */
#ifndef AVM_VEC3_H
#define AVM_VEC3_H

#include <math.h>

/* pi and the number of degrees in a radian (multiply radians by AVM_DEG to get degrees). */
#define AVM_PI 3.14159265358979323846
#define AVM_DEG (180.0 / AVM_PI)

/* out = a - b. */
static inline void avm_sub3(const double a[3], const double b[3], double out[3]) {
  out[0] = a[0] - b[0];
  out[1] = a[1] - b[1];
  out[2] = a[2] - b[2];
}

/* out = a + b. */
static inline void avm_add3(const double a[3], const double b[3], double out[3]) {
  out[0] = a[0] + b[0];
  out[1] = a[1] + b[1];
  out[2] = a[2] + b[2];
}

/* out = s * a. */
static inline void avm_scale3(const double a[3], double s, double out[3]) {
  out[0] = s * a[0];
  out[1] = s * a[1];
  out[2] = s * a[2];
}

/* a . b */
static inline double avm_dot3(const double a[3], const double b[3]) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

/* out = a x b (out may alias a or b). */
static inline void avm_cross3(const double a[3], const double b[3], double out[3]) {
  double x = a[1] * b[2] - a[2] * b[1];
  double y = a[2] * b[0] - a[0] * b[2];
  double z = a[0] * b[1] - a[1] * b[0];
  out[0] = x;
  out[1] = y;
  out[2] = z;
}

/* |a| */
static inline double avm_norm3(const double a[3]) { return sqrt(avm_dot3(a, a)); }

/* |a - b|^2 */
static inline double avm_sqdist3(const double a[3], const double b[3]) {
  double d[3];
  avm_sub3(a, b, d);
  return avm_dot3(d, d);
}

/* |a - b| */
static inline double avm_dist3(const double a[3], const double b[3]) {
  double d[3];
  avm_sub3(a, b, d);
  return avm_norm3(d);
}

/* Scales a to unit length in place and returns its former length; a zero vector stays zero. */
static inline double avm_normalize3(double a[3]) {
  double n = avm_norm3(a);
  if (n > 0) avm_scale3(a, 1.0 / n, a);
  return n;
}

/* Determinant of the row-major 3x3 matrix m. */
static inline double avm_det3x3(const double m[9]) {
  return m[0] * (m[4] * m[8] - m[5] * m[7]) - m[1] * (m[3] * m[8] - m[5] * m[6]) + m[2] * (m[3] * m[7] - m[4] * m[6]);
}

/* inv = m^-1 for the row-major 3x3 matrix m, by the adjugate (m need not be orthonormal); the
 * caller makes sure det(m) is not zero. */
static inline void avm_inverse3x3(const double m[9], double inv[9]) {
  double det = avm_det3x3(m);
  inv[0] = (m[4] * m[8] - m[5] * m[7]) / det;
  inv[1] = (m[2] * m[7] - m[1] * m[8]) / det;
  inv[2] = (m[1] * m[5] - m[2] * m[4]) / det;
  inv[3] = (m[5] * m[6] - m[3] * m[8]) / det;
  inv[4] = (m[0] * m[8] - m[2] * m[6]) / det;
  inv[5] = (m[2] * m[3] - m[0] * m[5]) / det;
  inv[6] = (m[3] * m[7] - m[4] * m[6]) / det;
  inv[7] = (m[1] * m[6] - m[0] * m[7]) / det;
  inv[8] = (m[0] * m[4] - m[1] * m[3]) / det;
}

#endif
