/* The oblique direction matrix the volume IO tests and the NIfTI fixture write: 30 degrees about z,
 * then 20 degrees about x (row-major, columns = the i, j, k axes in LPS); flip_k mirrors the k axis,
 * a direction of negative determinant. Test-only. */
#ifndef AVM_TEST_OBLIQUE_DIRECTION_H
#define AVM_TEST_OBLIQUE_DIRECTION_H

#include <math.h>

static inline void oblique_direction(double d[9], int flip_k) {
  const double a = 30.0 * 3.14159265358979323846 / 180, b = 20.0 * 3.14159265358979323846 / 180;
  const double rz[9] = {cos(a), -sin(a), 0, sin(a), cos(a), 0, 0, 0, 1};
  const double rx[9] = {1, 0, 0, 0, cos(b), -sin(b), 0, sin(b), cos(b)};
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) {
      d[3 * r + c] = 0;
      for (int k = 0; k < 3; ++k) d[3 * r + c] += rz[3 * r + k] * rx[3 * k + c];
    }
  if (flip_k)
    for (int r = 0; r < 3; ++r) d[3 * r + 2] = -d[3 * r + 2];
}

#endif
