/* Step 2 of the solid offset: bounded untangling of a surface that folds however thin the
 * solid (see avm_fe_untangle in avm_fe_offset.h). */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "avm_fe_offset.h"
#include "avm_quad_metrics.h"
#include "avm_vec3.h"

/* Reference points (xi, eta) of a quad where the thin-limit Jacobian is checked: the 4
 * corners, the 4 Gauss points and the centre, as avm_fe_hex_jacobian does through the
 * thickness. */
#define G 0.57735026918962576 /* 1 / sqrt(3) */
static const double kPoint[9][2] = {{-1, -1}, {1, -1}, {1, 1}, {-1, 1}, {-G, -G}, {G, -G}, {G, G}, {-G, G}, {0, 0}};
#undef G

/* Thin-limit Jacobian numerator of quad v's column at (a, b): (x_xi x x_eta) . sum N_k dir_k
 * with the bilinear shape functions N_k; for a fixed point it is linear in each node's
 * position, which makes the untangling an LP. */
static double thin_det(const AvmFeOffset* s, const int32_t* v, double a, double b) {
  static const double r[4][2] = {{-1, -1}, {1, -1}, {1, 1}, {-1, 1}};
  double xa[3] = {0, 0, 0}, xb[3] = {0, 0, 0}, n[3] = {0, 0, 0}, cr[3];
  for (int k = 0; k < 4; ++k) {
    const double fa = 1.0 + r[k][0] * a, fb = 1.0 + r[k][1] * b;
    const double* x = s->x + 3 * v[k];
    const double* d = s->dir + 3 * v[k];
    for (int j = 0; j < 3; ++j) {
      xa[j] += 0.25 * r[k][0] * fb * x[j];
      xb[j] += 0.25 * r[k][1] * fa * x[j];
      n[j] += 0.25 * fa * fb * d[j];
    }
  }
  avm_cross3(xa, xb, cr);
  return avm_dot3(cr, n);
}

/* Smallest thin-limit scaled Jacobian over the columns around node i. */
static double local_thin_jacobian(const AvmFeOffset* s, size_t i) {
  double worst = INFINITY;
  for (int32_t a = s->inc_start[i]; a < s->inc_start[i + 1]; ++a)
    worst = fmin(worst, avm_fe_column_jacobian(s, (size_t)(s->inc[a] >> 2), AVM_FE_THIN_LIMIT_SCALE));
  return worst;
}

/* Untangling move of free node i in the plane through x_i normal to dir_i: the Chebyshev
 * centre (the point farthest from every degeneration line) of the 2-D region where the
 * thin-limit Jacobian of every column around x_i is positive at the kPoint points, within a
 * box of half-width box. Each of those (thin_det) is linear in x_i, so the problem is
 * a 3-variable LP (y1, y2, r) solved by enumerating its vertices (Chebyshev centre of a
 * polygon: Boyd and Vandenberghe, Convex Optimization, 2004, section 8.5.1). The move is
 * clipped to AVM_FE_MAX_SURFACE_MOVE from the input and kept only if no column around x_i
 * gets worse than min(before, AVM_FE_DIRECTION_FLOOR). Returns 1 when it moved. */
static int untangle_node(AvmFeOffset* s, size_t i, double box) {
  double t1[3], t2[3];
  const double* n = s->dir + 3 * i;
  double a[3] = {1, 0, 0};
  if (fabs(n[0]) > 0.8) a[0] = 0, a[1] = 1;
  avm_cross3(n, a, t1);
  avm_normalize3(t1);
  avm_cross3(n, t1, t2);
  enum { kMax = 48, kPoints = 9 };
  double g[kMax][3], h[kMax]; /* constraint rows: g0*y1 + g1*y2 - g2*r >= h */
  int m = 0;
  double* xi = s->x + 3 * i;
  const double x0[3] = {xi[0], xi[1], xi[2]};
  double current = 1e300;
  for (int32_t b = s->inc_start[i]; b < s->inc_start[i + 1] && m + kPoints <= kMax - 4; ++b) {
    const int32_t* v = s->q + 4 * (s->inc[b] >> 2);
    for (int p = 0; p < kPoints; ++p) {
      double f[3];
      for (int e = 0; e < 3; ++e) {
        const double* step = e == 1 ? t1 : t2;
        for (int d = 0; d < 3; ++d) xi[d] = x0[d] + (e == 0 ? 0.0 : step[d]);
        f[e] = thin_det(s, v, kPoint[p][0], kPoint[p][1]);
      }
      memcpy(xi, x0, sizeof x0);
      double gy1 = f[1] - f[0], gy2 = f[2] - f[0], gl = sqrt(gy1 * gy1 + gy2 * gy2);
      if (!(gl > 1e-14)) continue; /* a point whose Jacobian does not involve x_i */
      g[m][0] = gy1 / gl;
      g[m][1] = gy2 / gl;
      g[m][2] = 1.0;
      h[m] = -f[0] / gl;
      if (f[0] / gl < current) current = f[0] / gl;
      ++m;
    }
  }
  /* The box: -box <= y1, y2 <= box (no r term). */
  const double box_rows[4][3] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}};
  for (int r = 0; r < 4; ++r) {
    memcpy(g[m], box_rows[r], sizeof box_rows[r]);
    h[m] = -box;
    ++m;
  }
  double best_r = current, best_y[2] = {0, 0};
  int moved = 0;
  for (int p = 0; p < m; ++p)
    for (int qq = p + 1; qq < m; ++qq)
      for (int w = qq + 1; w < m; ++w) {
        /* Solve rows p, qq, w as equalities: [g0 g1 -g2] [y1 y2 r]^T = h. */
        const double A[3][3] = {{g[p][0], g[p][1], -g[p][2]}, {g[qq][0], g[qq][1], -g[qq][2]},
                                {g[w][0], g[w][1], -g[w][2]}};
        const double rhs[3] = {h[p], h[qq], h[w]};
        double det = A[0][0] * (A[1][1] * A[2][2] - A[1][2] * A[2][1]) - A[0][1] * (A[1][0] * A[2][2] - A[1][2] * A[2][0]) +
                     A[0][2] * (A[1][0] * A[2][1] - A[1][1] * A[2][0]);
        if (fabs(det) < 1e-12) continue;
        double sol[3];
        for (int col = 0; col < 3; ++col) {
          double M[3][3];
          memcpy(M, A, sizeof M);
          for (int row = 0; row < 3; ++row) M[row][col] = rhs[row];
          sol[col] = (M[0][0] * (M[1][1] * M[2][2] - M[1][2] * M[2][1]) - M[0][1] * (M[1][0] * M[2][2] - M[1][2] * M[2][0]) +
                      M[0][2] * (M[1][0] * M[2][1] - M[1][1] * M[2][0])) /
                     det;
        }
        if (!(sol[2] > best_r + 1e-9)) continue;
        int ok = 1;
        for (int row = 0; row < m && ok; ++row)
          ok = g[row][0] * sol[0] + g[row][1] * sol[1] - g[row][2] * sol[2] >= h[row] - 1e-9;
        if (!ok) continue;
        best_r = sol[2];
        best_y[0] = sol[0];
        best_y[1] = sol[1];
        moved = 1;
      }
  if (!moved) return 0;
  /* The centre rows may be infeasible together with the corners: never trade a corner for them. */
  double before = local_thin_jacobian(s, i);
  for (int d = 0; d < 3; ++d) xi[d] = x0[d] + best_y[0] * t1[d] + best_y[1] * t2[d];
  double away[3];
  avm_sub3(xi, s->x0 + 3 * i, away);
  double dist = avm_norm3(away);
  if (dist > AVM_FE_MAX_SURFACE_MOVE) /* back onto the sphere of the largest move around the input */
    for (int d = 0; d < 3; ++d) xi[d] = s->x0[3 * i + d] + away[d] * (AVM_FE_MAX_SURFACE_MOVE / dist);
  if (local_thin_jacobian(s, i) >= fmin(before, AVM_FE_DIRECTION_FLOOR)) return 1;
  memcpy(xi, x0, sizeof x0);
  return 0;
}

size_t avm_fe_untangle(AvmFeOffset* s, unsigned char* mark) {
  size_t bad = avm_fe_mark_thin_failures(s, AVM_FE_JACOBIAN_ACCEPT, mark), fewest = bad;
  for (int round = 0, stalled = 0; round < AVM_FE_UNTANGLE_ROUNDS && bad && stalled < AVM_FE_UNTANGLE_STALL; ++round) {
    for (size_t i = 0; i < s->nv; ++i) {
      if (!mark[i] || s->fixed[i] >= 2) continue;
      /* Box: half the shortest incident edge, so a move stays local. */
      double shortest = 1e300;
      for (int32_t a = s->inc_start[i]; a < s->inc_start[i + 1]; ++a) {
        const int32_t* v = s->q + 4 * (s->inc[a] >> 2);
        int k = s->inc[a] & 3;
        shortest = fmin(shortest, avm_dist3(s->x + 3 * v[(k + 1) & 3], s->x + 3 * i));
        shortest = fmin(shortest, avm_dist3(s->x + 3 * v[(k + 3) & 3], s->x + 3 * i));
      }
      untangle_node(s, i, fmin(0.5 * shortest, AVM_FE_MAX_SURFACE_MOVE));
    }
    avm_fe_mark_thin_failures(s, AVM_FE_DIRECTION_FLOOR, mark);
    avm_fe_repair_directions(s, AVM_FE_DIRECTION_FLOOR, mark);
    bad = avm_fe_mark_thin_failures(s, AVM_FE_JACOBIAN_ACCEPT, mark);
    stalled = bad < fewest ? 0 : stalled + 1;
    fewest = bad < fewest ? bad : fewest;
  }
  return bad;
}
