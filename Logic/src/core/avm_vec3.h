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

#endif
