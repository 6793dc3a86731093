/* Offset of the solid FE mesh: the surface conditioned for an offset, the offset directions
 * and the per-node thickness (see avm_fe_solid_offset in avm_fe_internal.h and avm_fe.h). */
#include <math.h>
#include <stdlib.h>
#include <stdio.h>
#include <string.h>

#include "avm_fe_internal.h"

/* The three edges Verdict uses at each hex corner (VTK order), for the corner Jacobians. */
static const int kCorner[8][4] = {{0, 1, 3, 4}, {1, 2, 0, 5}, {2, 3, 1, 6}, {3, 0, 2, 7},
                                  {4, 7, 5, 0}, {5, 4, 6, 1}, {6, 5, 7, 2}, {7, 6, 4, 3}};

double avm_fe_hex_min_corner_jacobian(const double* x, const int32_t* hex) {
  double worst = 1.0;
  for (int c = 0; c < 8; ++c) {
    const double* o = x + 3 * hex[kCorner[c][0]];
    double e[3][3], len[3];
    for (int k = 0; k < 3; ++k) {
      const double* p = x + 3 * hex[kCorner[c][k + 1]];
      for (int d = 0; d < 3; ++d) e[k][d] = p[d] - o[d];
      len[k] = sqrt(e[k][0] * e[k][0] + e[k][1] * e[k][1] + e[k][2] * e[k][2]);
    }
    double det = e[0][0] * (e[1][1] * e[2][2] - e[1][2] * e[2][1]) - e[0][1] * (e[1][0] * e[2][2] - e[1][2] * e[2][0]) +
                 e[0][2] * (e[1][0] * e[2][1] - e[1][1] * e[2][0]);
    double denom = len[0] * len[1] * len[2];
    double sj = denom > 0 ? det / denom : -1.0;
    if (sj < worst) worst = sj;
  }
  /* Verdict also takes the Jacobian at the centre, from the principal axes. */
  static const int kAxis[3][8] = {{1, 2, 5, 6, 0, 3, 4, 7}, {2, 3, 6, 7, 0, 1, 4, 5}, {4, 5, 6, 7, 0, 1, 2, 3}};
  double ax[3][3], len[3];
  for (int a = 0; a < 3; ++a) {
    for (int d = 0; d < 3; ++d) {
      double v = 0;
      for (int k = 0; k < 4; ++k) v += x[3 * hex[kAxis[a][k]] + d] - x[3 * hex[kAxis[a][k + 4]] + d];
      ax[a][d] = v;
    }
    len[a] = sqrt(ax[a][0] * ax[a][0] + ax[a][1] * ax[a][1] + ax[a][2] * ax[a][2]);
  }
  double det = ax[0][0] * (ax[1][1] * ax[2][2] - ax[1][2] * ax[2][1]) - ax[0][1] * (ax[1][0] * ax[2][2] - ax[1][2] * ax[2][0]) +
               ax[0][2] * (ax[1][0] * ax[2][1] - ax[1][1] * ax[2][0]);
  double denom = len[0] * len[1] * len[2];
  double sj = denom > 0 ? det / denom : -1.0;
  return sj < worst ? sj : worst;
}

/* ------------------------------------------------------------------ small vector helpers */

static void sub3(double* r, const double* a, const double* b) {
  for (int d = 0; d < 3; ++d) r[d] = a[d] - b[d];
}
static void cross3(double* r, const double* a, const double* b) {
  r[0] = a[1] * b[2] - a[2] * b[1];
  r[1] = a[2] * b[0] - a[0] * b[2];
  r[2] = a[0] * b[1] - a[1] * b[0];
}
static double dot3(const double* a, const double* b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
static double norm3(const double* a) { return sqrt(dot3(a, a)); }
static int normalize3(double* a) {
  double l = norm3(a);
  if (!(l > 1e-12) || !isfinite(l)) return 0;
  for (int d = 0; d < 3; ++d) a[d] /= l;
  return 1;
}

/* Working state of one solid offset. */
typedef struct Offset {
  size_t nv, nq;
  const int32_t* q;
  const int32_t* node_comp;
  double* x;             /* conditioned surface, 3 per node */
  const double* x0;      /* the input surface */
  double* cap;           /* per node: the largest distance untangling may move it from x0 */
  double* dir;           /* unit offset directions */
  double* t;             /* applied thickness per node */
  double nominal[AVM_COMPONENT_COUNT];
  unsigned char* fixed;  /* node of a node set or a landmark: never moved */
  int32_t* inc_start;    /* node -> incidences inc[inc_start[i] .. inc_start[i+1]) = 4 * quad + corner */
  int32_t* inc;
} Offset;

/* Normalized corner cross product ((next - o) x (prev - o)) . dir / (|next - o| |prev - o|) of
 * corner k of quad v: the t -> 0 limit of the hex corner Jacobian there when dir is the
 * offset direction of the corner's node (<= 0: the hex folds however thin it is). */
static double corner_margin(const double* x, const int32_t* v, int k, const double* dir) {
  const double* o = x + 3 * v[k];
  double e1[3], e2[3], cr[3];
  sub3(e1, x + 3 * v[(k + 1) & 3], o);
  sub3(e2, x + 3 * v[(k + 3) & 3], o);
  cross3(cr, e1, e2);
  double l = norm3(e1) * norm3(e2);
  return l > 0 ? dot3(cr, dir) / l : -1.0;
}

/* Centre margin of quad v: (a1 x a2) . unit(sum of its nodes' directions) / (|a1||a2|) with
 * the bilinear axes a1 = (x1 + x2) - (x0 + x3), a2 = (x2 + x3) - (x0 + x1): the thin limit of
 * Verdict's centre Jacobian of the hex column (<= 0: the quad is twisted against its directions). */
static double center_margin(const double* x, const int32_t* v, const double* dirs) {
  double a1[3], a2[3], cr[3], n[3];
  for (int d = 0; d < 3; ++d) {
    a1[d] = x[3 * v[1] + d] + x[3 * v[2] + d] - x[3 * v[0] + d] - x[3 * v[3] + d];
    a2[d] = x[3 * v[2] + d] + x[3 * v[3] + d] - x[3 * v[0] + d] - x[3 * v[1] + d];
    n[d] = dirs[3 * v[0] + d] + dirs[3 * v[1] + d] + dirs[3 * v[2] + d] + dirs[3 * v[3] + d];
  }
  cross3(cr, a1, a2);
  double l = norm3(a1) * norm3(a2) * norm3(n);
  return l > 0 ? dot3(cr, n) / l : -1.0;
}

/* Smallest corner margin of node i with direction dir over its incident quad corners. */
static double node_margin(const Offset* s, size_t i, const double* dir) {
  double worst = 1.0;
  for (int32_t a = s->inc_start[i]; a < s->inc_start[i + 1]; ++a) {
    double m = corner_margin(s->x, s->q + 4 * (s->inc[a] >> 2), s->inc[a] & 3, dir);
    if (m < worst) worst = m;
  }
  return worst;
}

static void area_normals(const Offset* s, double* n) {
  memset(n, 0, 3 * s->nv * sizeof(double));
  for (size_t c = 0; c < s->nq; ++c) {
    const int32_t* v = s->q + 4 * c;
    double d1[3], d2[3], a[3];
    sub3(d1, s->x + 3 * v[2], s->x + 3 * v[0]);
    sub3(d2, s->x + 3 * v[3], s->x + 3 * v[1]);
    cross3(a, d1, d2);
    for (int k = 0; k < 4; ++k)
      for (int d = 0; d < 3; ++d) n[3 * v[k] + d] += 0.5 * a[d];
  }
}

/* One Jacobi pass n_i <- unit(sum over the quads around i of the quad's corner directions)
 * over the nodes with mark[i] (all nodes when mark is NULL): a Laplacian of the direction
 * field. With keep_margin > -1, a node whose corner margin would drop below keep_margin
 * keeps its old direction. */
static void smooth_directions(const Offset* s, const unsigned char* mark, double* scratch, double keep_margin) {
  memcpy(scratch, s->dir, 3 * s->nv * sizeof(double));
  for (size_t c = 0; c < s->nq; ++c) {
    const int32_t* v = s->q + 4 * c;
    for (int k = 0; k < 4; ++k) {
      if (mark && !mark[v[k]]) continue;
      for (int j = 0; j < 4; ++j)
        for (int d = 0; d < 3; ++d) scratch[3 * v[k] + d] += s->dir[3 * v[j] + d];
    }
  }
  for (size_t i = 0; i < s->nv; ++i) {
    if (mark && !mark[i]) continue;
    double* n = scratch + 3 * i;
    if (!normalize3(n)) continue;
    if (keep_margin > -1.0 && node_margin(s, i, n) < keep_margin && node_margin(s, i, n) < node_margin(s, i, s->dir + 3 * i))
      continue;
    memcpy(s->dir + 3 * i, n, 3 * sizeof(double));
  }
}

/* Turns dir_i towards the worst corner's cross product until every corner margin of node i
 * reaches target (or 60 steps); keeps the best direction seen. Returns the final margin. */
static double repair_direction(const Offset* s, size_t i, double target) {
  double* d = s->dir + 3 * i;
  double best[3], cur[3];
  memcpy(best, d, sizeof best);
  memcpy(cur, d, sizeof cur);
  double best_m = node_margin(s, i, d);
  for (int it = 0; it < 60 && best_m < target; ++it) {
    double worst = 2.0, u[3] = {0, 0, 0};
    for (int32_t a = s->inc_start[i]; a < s->inc_start[i + 1]; ++a) {
      const int32_t* v = s->q + 4 * (s->inc[a] >> 2);
      int k = s->inc[a] & 3;
      double m = corner_margin(s->x, v, k, cur);
      if (m < worst) {
        double e1[3], e2[3];
        const double* o = s->x + 3 * v[k];
        sub3(e1, s->x + 3 * v[(k + 1) & 3], o);
        sub3(e2, s->x + 3 * v[(k + 3) & 3], o);
        cross3(u, e1, e2);
        worst = m;
      }
    }
    if (!normalize3(u)) break;
    for (int k = 0; k < 3; ++k) cur[k] += 0.15 * u[k];
    if (!normalize3(cur)) break;
    double m = node_margin(s, i, cur);
    if (m > best_m) {
      best_m = m;
      memcpy(best, cur, sizeof best);
    }
  }
  memcpy(d, best, sizeof best);
  return best_m;
}

/* Smallest corner margin (corners only) over the quads around node i. */
static double corner_local_margin(const Offset* s, size_t i) {
  double worst = 1.0;
  for (int32_t a = s->inc_start[i]; a < s->inc_start[i + 1]; ++a) {
    const int32_t* v = s->q + 4 * (s->inc[a] >> 2);
    for (int k = 0; k < 4; ++k) worst = fmin(worst, corner_margin(s->x, v, k, s->dir + 3 * v[k]));
  }
  return worst;
}

/* dir_i <- unit(sum of the directions of the other nodes of the quads around i). */
static void reseed_direction(Offset* s, size_t i) {
  double m[3] = {0, 0, 0};
  for (int32_t a = s->inc_start[i]; a < s->inc_start[i + 1]; ++a) {
    const int32_t* v = s->q + 4 * (s->inc[a] >> 2);
    for (int k = 0; k < 4; ++k)
      if ((size_t)v[k] != i)
        for (int d = 0; d < 3; ++d) m[d] += s->dir[3 * v[k] + d];
  }
  if (normalize3(m)) memcpy(s->dir + 3 * i, m, sizeof m);
}

/* Untangling move of free node i in the plane through x_i normal to dir_i: the Chebyshev
 * centre (the point farthest from every degeneration line) of the 2-D region where every
 * corner touching x_i keeps a positive margin, within a box of half-width box. Each corner
 * margin numerator f = ((p1 - o) x (p2 - o)) . dir_corner is linear in x_i, so the problem is
 * a 3-variable LP (y1, y2, r) solved by enumerating its vertices. Returns 1 when it moved. */
static int untangle_node(Offset* s, size_t i, double box) {
  double t1[3], t2[3];
  const double* n = s->dir + 3 * i;
  double a[3] = {1, 0, 0};
  if (fabs(n[0]) > 0.8) a[0] = 0, a[1] = 1;
  cross3(t1, n, a);
  normalize3(t1);
  cross3(t2, n, t1);
  enum { kMax = 48 };
  double g[kMax][3], h[kMax]; /* constraint rows: g0*y1 + g1*y2 - g2*r >= h */
  int m = 0;
  double* xi = s->x + 3 * i;
  const double x0[3] = {xi[0], xi[1], xi[2]};
  double current = 1e300;
  for (int32_t b = s->inc_start[i]; b < s->inc_start[i + 1] && m + 4 <= kMax - 4; ++b) {
    const int32_t* v = s->q + 4 * (s->inc[b] >> 2);
    int k = s->inc[b] & 3;
    for (int dk = 0; dk < 5; ++dk) {
      if (dk == 2) continue; /* the opposite corner does not involve x_i */
      int c = (k + dk) & 3;
      const double* dc = s->dir + 3 * v[c];
      double f[3];
      for (int e = 0; e < 3; ++e) {
        const double* step = e == 1 ? t1 : t2;
        for (int d = 0; d < 3; ++d) xi[d] = x0[d] + (e == 0 ? 0.0 : step[d]);
        double e1[3], e2[3], cr[3];
        if (dk == 4) { /* the centre: (a1 x a2) . sum of directions, also linear in x_i */
          double sum[3];
          for (int d = 0; d < 3; ++d) {
            e1[d] = s->x[3 * v[1] + d] + s->x[3 * v[2] + d] - s->x[3 * v[0] + d] - s->x[3 * v[3] + d];
            e2[d] = s->x[3 * v[2] + d] + s->x[3 * v[3] + d] - s->x[3 * v[0] + d] - s->x[3 * v[1] + d];
            sum[d] = s->dir[3 * v[0] + d] + s->dir[3 * v[1] + d] + s->dir[3 * v[2] + d] + s->dir[3 * v[3] + d];
          }
          cross3(cr, e1, e2);
          f[e] = 0.25 * dot3(cr, sum);
          continue;
        }
        sub3(e1, s->x + 3 * v[(c + 1) & 3], s->x + 3 * v[c]);
        sub3(e2, s->x + 3 * v[(c + 3) & 3], s->x + 3 * v[c]);
        cross3(cr, e1, e2);
        f[e] = dot3(cr, dc);
      }
      memcpy(xi, x0, sizeof x0);
      double gy1 = f[1] - f[0], gy2 = f[2] - f[0], gl = sqrt(gy1 * gy1 + gy2 * gy2);
      if (!(gl > 1e-14)) continue;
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
  double before = corner_local_margin(s, i);
  for (int d = 0; d < 3; ++d) xi[d] = x0[d] + best_y[0] * t1[d] + best_y[1] * t2[d];
  double away[3];
  sub3(away, xi, s->x0 + 3 * i);
  double dist = norm3(away);
  if (dist > s->cap[i]) /* back onto the sphere of radius cap around the input position */
    for (int d = 0; d < 3; ++d) xi[d] = s->x0[3 * i + d] + away[d] * (s->cap[i] / dist);
  if (corner_local_margin(s, i) >= fmin(before, 0.1)) return 1;
  memcpy(xi, x0, sizeof x0);
  return 0;
}

/* Solid nodes from the current surface, directions and thickness (wall: lumen face at the
 * surface, growing along dir; leaflets: centred on their mid-surface). */
static void place_nodes(const Offset* s, AvmFeMesh* fe) {
  for (int l = 0; l <= fe->layers; ++l)
    for (size_t i = 0; i < s->nv; ++i) {
      double t = s->t[i];
      double o = s->node_comp[i] == AVM_COMPONENT_WALL ? 0.0 : -0.5 * t;
      double w = o + t * (double)l / (double)fe->layers;
      for (int d = 0; d < 3; ++d) fe->xyz[3 * ((size_t)l * s->nv + i) + d] = s->x[3 * i + d] + w * s->dir[3 * i + d];
    }
}

/* Smallest centre margin over the quads around node i. */
static double centre_local_margin(const Offset* s, size_t i) {
  double worst = 1.0;
  for (int32_t a = s->inc_start[i]; a < s->inc_start[i + 1]; ++a)
    worst = fmin(worst, center_margin(s->x, s->q + 4 * (s->inc[a] >> 2), s->dir));
  return worst;
}

/* A tangential umbrella step of free node i (half way to the mean of its edge neighbours,
 * in the plane normal to dir_i), kept only when no corner around it drops below
 * min(before, 0.05). Spreads rows the fit crowded together. Returns 1 when it moved. */
static int spread_node(Offset* s, size_t i) {
  if (s->fixed[i]) return 0;
  double mean[3] = {0, 0, 0};
  int n = 0;
  for (int32_t a = s->inc_start[i]; a < s->inc_start[i + 1]; ++a) {
    const int32_t* v = s->q + 4 * (s->inc[a] >> 2);
    int k = s->inc[a] & 3;
    for (int d = 0; d < 3; ++d) mean[d] += s->x[3 * v[(k + 1) & 3] + d] + s->x[3 * v[(k + 3) & 3] + d];
    n += 2;
  }
  if (n == 0) return 0;
  double* xi = s->x + 3 * i;
  const double* d = s->dir + 3 * i;
  double step[3], old[3] = {xi[0], xi[1], xi[2]};
  for (int k = 0; k < 3; ++k) step[k] = mean[k] / n - xi[k];
  double along = dot3(step, d);
  /* Corners and centres are judged apart: a twisted centre nearby must not license a
   * corner to fold. */
  double corners = corner_local_margin(s, i), centres = centre_local_margin(s, i);
  for (int k = 0; k < 3; ++k) xi[k] += 0.5 * (step[k] - along * d[k]);
  if (corner_local_margin(s, i) >= fmin(corners, 0.05) && centre_local_margin(s, i) >= fmin(centres, 0.05)) return 1;
  memcpy(xi, old, sizeof old);
  return 0;
}

/* Turns the directions of quad v's nodes a step towards the quad's normal (a1 x a2), each
 * kept only if that node's corner margins stay above min(before, 0.05). */
static void untwist_column(Offset* s, const int32_t* v) {
  double a1[3], a2[3], n[3];
  for (int d = 0; d < 3; ++d) {
    a1[d] = s->x[3 * v[1] + d] + s->x[3 * v[2] + d] - s->x[3 * v[0] + d] - s->x[3 * v[3] + d];
    a2[d] = s->x[3 * v[2] + d] + s->x[3 * v[3] + d] - s->x[3 * v[0] + d] - s->x[3 * v[1] + d];
  }
  cross3(n, a1, a2);
  if (!normalize3(n)) return;
  for (int k = 0; k < 4; ++k) {
    double* d = s->dir + 3 * v[k];
    double cand[3] = {d[0] + 0.2 * n[0], d[1] + 0.2 * n[1], d[2] + 0.2 * n[2]};
    if (!normalize3(cand)) continue;
    if (node_margin(s, (size_t)v[k], cand) >= fmin(node_margin(s, (size_t)v[k], d), 0.05)) memcpy(d, cand, sizeof cand);
  }
}

/* quad_floor[c]: what column c must reach: 0.05, or half what its hexes reach in the thin
 * limit (thickness x 1e-3) where that is lower (1e-4 at least). Uses fe->xyz as scratch. */
static void column_floors(Offset* s, AvmFeMesh* fe, double* t_save, double* quad_floor) {
  memcpy(t_save, s->t, s->nv * sizeof(double));
  for (size_t i = 0; i < s->nv; ++i) s->t[i] *= 1e-3;
  place_nodes(s, fe);
  memcpy(s->t, t_save, s->nv * sizeof(double));
  for (size_t c = 0; c < s->nq; ++c)
    quad_floor[c] = fmax(1e-4, fmin(0.05, 0.5 * avm_fe_hex_min_corner_jacobian(fe->xyz, fe->conn + 8 * c)));
}

/* Marks the nodes of surface quads c whose hex column has a Jacobian below min(floor_value[c], cap);
 * returns how many columns. */
static size_t mark_folds(const Offset* s, const AvmFeMesh* fe, const double* floor_value, double cap,
                         unsigned char* mark) {
  size_t folds = 0;
  memset(mark, 0, s->nv);
  for (size_t c = 0; c < s->nq; ++c)
    for (int l = 0; l < fe->layers; ++l)
      if (avm_fe_hex_min_corner_jacobian(fe->xyz, fe->conn + 8 * ((size_t)l * s->nq + c)) < fmin(floor_value[c], cap)) {
        for (int k = 0; k < 4; ++k) mark[s->q[4 * c + k]] = 1;
        ++folds;
        break;
      }
  return folds;
}

static void dilate_marks(size_t nv, size_t nq, const int32_t* q, unsigned char* mark, unsigned char* scratch) {
  memcpy(scratch, mark, nv);
  for (size_t c = 0; c < nq; ++c) {
    const int32_t* v = q + 4 * c;
    if (mark[v[0]] | mark[v[1]] | mark[v[2]] | mark[v[3]])
      for (int k = 0; k < 4; ++k) scratch[v[k]] = 1;
  }
  memcpy(mark, scratch, nv);
}

static void dilate(const Offset* s, unsigned char* mark, unsigned char* scratch) {
  dilate_marks(s->nv, s->nq, s->q, mark, scratch);
}

static AvmStatus build_incidence(AvmContext* ctx, Offset* s) {
  s->inc_start = (int32_t*)calloc(s->nv + 1, sizeof(int32_t));
  s->inc = (int32_t*)malloc(4 * s->nq * sizeof(int32_t));
  if (!s->inc_start || !s->inc) return avm_fail(ctx, AVM_ERR_NO_MEMORY, "fe: out of memory for the offset");
  for (size_t c = 0; c < 4 * s->nq; ++c) ++s->inc_start[s->q[c] + 1];
  for (size_t i = 0; i < s->nv; ++i) s->inc_start[i + 1] += s->inc_start[i];
  int32_t* fill = (int32_t*)malloc(s->nv * sizeof(int32_t));
  if (!fill) return avm_fail(ctx, AVM_ERR_NO_MEMORY, "fe: out of memory for the offset");
  memcpy(fill, s->inc_start, s->nv * sizeof(int32_t));
  for (size_t c = 0; c < 4 * s->nq; ++c) s->inc[fill[s->q[c]]++] = (int32_t)c;
  free(fill);
  return AVM_OK;
}

/* Corners whose margin (with their node's direction) is below floor_value, and with centres
 * also quads whose centre margin is; marks their quads' nodes. */
static size_t mark_bad_corners(const Offset* s, double floor_value, unsigned char* mark, int centres) {
  size_t bad = 0;
  memset(mark, 0, s->nv);
  for (size_t c = 0; c < s->nq; ++c) {
    const int32_t* v = s->q + 4 * c;
    for (int k = 0; k < 4 + centres; ++k)
      if ((k < 4 ? corner_margin(s->x, v, k, s->dir + 3 * v[k]) : center_margin(s->x, v, s->dir)) < floor_value) {
        ++bad;
        for (int j = 0; j < 4; ++j) mark[v[j]] = 1;
      }
  }
  return bad;
}

/* One run of steps 1-3 from the surface base (the input, or the input conditioned by
 * condition_surface). On a fold failure, bad (surface_nodes bytes) marks the nodes of the
 * quads that stay folded and *n_bad counts them; otherwise *n_bad is 0. */
static AvmStatus offset_attempt(AvmContext* ctx, AvmFeMesh* fe, const AvmQuadMesh* mesh, const unsigned char* fixed,
                                const double* base, unsigned char* bad_out, size_t* n_bad) {
  *n_bad = 0;
  AvmFeSolidReport* rep = &fe->report;
  memset(rep, 0, sizeof *rep);
  Offset s;
  memset(&s, 0, sizeof s);
  s.nv = fe->surface_nodes;
  s.nq = fe->surface_quads;
  s.q = avm_quadmesh_quads(mesh);
  s.node_comp = fe->node_component;
  s.x = fe->surface_xyz;
  s.t = fe->node_thickness;
  s.fixed = (unsigned char*)fixed;
  memcpy(s.nominal, fe->thickness, sizeof s.nominal);
  s.x0 = base;
  memcpy(s.x, s.x0, 3 * s.nv * sizeof(double));
  for (size_t i = 0; i < s.nv; ++i) s.t[i] = s.nominal[s.node_comp[i]];
  s.dir = (double*)malloc(3 * s.nv * sizeof(double));
  double* scratch = (double*)malloc(3 * s.nv * sizeof(double));
  double* normals = (double*)malloc(3 * s.nv * sizeof(double));
  unsigned char* mark = (unsigned char*)malloc(2 * s.nv);
  s.cap = (double*)calloc(s.nv ? s.nv : 1, sizeof(double));
  AvmStatus st = (!s.dir || !scratch || !normals || !mark || !s.cap)
                     ? avm_fail(ctx, AVM_ERR_NO_MEMORY, "fe: out of memory for the offset")
                     : build_incidence(ctx, &s);
  /* 1. Area-weighted node normals, then smoothed: the directions of a smoothed surface. */
  if (st == AVM_OK) {
    area_normals(&s, s.dir);
    for (size_t i = 0; i < s.nv && st == AVM_OK; ++i)
      if (!normalize3(s.dir + 3 * i))
        st = avm_fail(ctx, AVM_ERR_NUMERIC, "fe: node %zu has no normal (degenerate or unused surface node)", i);
  }
  /* A node never moves farther than max(its mean incident edge length in the input, 1 mm). */
  if (st == AVM_OK)
    for (size_t i = 0; i < s.nv; ++i) {
      double sum = 0;
      int n = 0;
      for (int32_t a = s.inc_start[i]; a < s.inc_start[i + 1]; ++a) {
        const int32_t* v = s.q + 4 * (s.inc[a] >> 2);
        double e[3];
        sub3(e, s.x0 + 3 * v[((s.inc[a] & 3) + 1) & 3], s.x0 + 3 * i);
        sum += norm3(e);
        ++n;
      }
      s.cap[i] = fmax(n ? sum / n : 0.0, 1.0);
    }
  const double corner_floor = 0.1;   /* corner margin step 2 aims for */
  const double corner_accept = 1e-4; /* ... and must exceed */
  if (st == AVM_OK) {
    rep->smoothing_passes = AVM_FE_SMOOTHING_PASSES;
    for (int p = 0; p < AVM_FE_SMOOTHING_PASSES; ++p) smooth_directions(&s, NULL, scratch, -2.0);
    /* 2. Corners that fold whatever the thickness: first turn the node's direction, then,
     *    where no direction clears every corner (the surface is tangled: neighbouring quads
     *    overlap), move free nodes in their tangent plane (Chebyshev centre of the region
     *    where their corners are valid), then turn the directions again. */
    const int rounds = 300;
    for (int round = 0; round < rounds; ++round) {
      size_t bad = mark_bad_corners(&s, corner_floor, mark, 1);
      if (round == 0) rep->tangled_corners = mark_bad_corners(&s, 0.0, mark + s.nv, 0);
      if (bad == 0) break;
      const int turn_from = 60; /* moves first; turning directions only after 60 rounds */
      for (size_t i = 0; i < s.nv && round >= turn_from; ++i)
        if (mark[i] && node_margin(&s, i, s.dir + 3 * i) < corner_floor) {
          double before[3];
          memcpy(before, s.dir + 3 * i, sizeof before);
          repair_direction(&s, i, corner_floor + 0.05);
          if (dot3(before, s.dir + 3 * i) < 1.0 - 1e-12 && round == turn_from) ++rep->directions_turned;
        }
      if (mark_bad_corners(&s, corner_floor, mark, 1) == 0) break;
      const int last_resort = round >= rounds / 2; /* node set members may move too */
      /* A node whose own corners all sit near zero margin (its direction turned into the
       * tangent plane of a tangle) restarts from its neighbours' mean direction. */
      if (round >= 100 && round % 20 == 0)
        for (size_t i = 0; i < s.nv; ++i)
          if (mark[i] && node_margin(&s, i, s.dir + 3 * i) < corner_accept) reseed_direction(&s, i);
      if (last_resort && !rep->boundary_phase) rep->boundary_phase = 1;
      for (size_t i = 0; i < s.nv; ++i) {
        if (!mark[i] || s.fixed[i] > (last_resort ? 1 : 0)) continue;
        /* Box: half the shortest incident edge, so a move stays local. */
        double shortest = 1e300;
        for (int32_t a = s.inc_start[i]; a < s.inc_start[i + 1]; ++a) {
          const int32_t* v = s.q + 4 * (s.inc[a] >> 2);
          int k = s.inc[a] & 3;
          double e[3];
          sub3(e, s.x + 3 * v[(k + 1) & 3], s.x + 3 * i);
          if (norm3(e) < shortest) shortest = norm3(e);
          sub3(e, s.x + 3 * v[(k + 3) & 3], s.x + 3 * i);
          if (norm3(e) < shortest) shortest = norm3(e);
        }
        untangle_node(&s, i, fmax(0.5 * shortest, 0.02));
      }
    }
    rep->tangled_corners_left = mark_bad_corners(&s, corner_accept, mark, 0);
    if (rep->tangled_corners_left) {
      memcpy(bad_out, mark, s.nv);
      *n_bad = rep->tangled_corners_left;
    }
    if (rep->tangled_corners_left)
      st = avm_fail(ctx, AVM_ERR_NUMERIC,
                    "fe: %zu surface quad corners stay folded (margin < %g) against every offset direction after "
                    "untangling (the surface is tangled where node sets pin it); no solid mesh without inverted hexahedra",
                    rep->tangled_corners_left, corner_accept);
  }
  /* 3. Offset; where a hex column still folds (the thickness exceeds what the local
   *    curvature allows), relax the directions locally, never below the corner floor; after
   *    kRelaxOnly passes also reduce the thickness of the nearly inverted columns' nodes
   *    (Jacobian < 0.01; x 0.85 a pass, x 0.95 on the next ring), never below kMinFraction of
   *    nominal, from pass kDeepFrom kDeepFraction (see avm_fe.h). */
  const double kMinFraction = 0.01, kDeepFraction = 0.001; /* floors before / after pass kDeepFrom */
  const int kDeepFrom = 250;
  const int kRelaxOnly = 60, kMaxPasses = 400;
  size_t folds = 0;
  int pass = 0;
  double* quad_floor = st == AVM_OK ? (double*)malloc(s.nq * sizeof(double)) : NULL;
  if (st == AVM_OK && !quad_floor) st = avm_fail(ctx, AVM_ERR_NO_MEMORY, "fe: out of memory for the offset");
  if (st == AVM_OK) {
    /* A column's hexes cannot beat its surface corners: the target is 0.05, or half the
     * quad's smallest corner margin where that is lower. */
    for (; pass <= kMaxPasses; ++pass) {
      column_floors(&s, fe, normals, quad_floor);
      place_nodes(&s, fe);
      folds = mark_folds(&s, fe, quad_floor, 1.0, mark);
      if (folds == 0) break;
      if (pass == kMaxPasses) {
        /* The floors are targets; what must hold is a positive Jacobian everywhere. */
        memset(quad_floor, 0, s.nq * sizeof(double));
        folds = mark_folds(&s, fe, quad_floor, 1.0, mark);
        break;
      }
      if (pass >= kRelaxOnly / 2)
        for (size_t i = 0; i < s.nv; ++i)
          if (mark[i]) spread_node(&s, i);
      /* Columns that fold even when thin (twisted against their directions: the centre
       * Jacobian) turn their nodes' directions towards the quad's own normal. */
      for (size_t c = 0; c < s.nq; ++c)
        if (quad_floor[c] <= 1e-4) untwist_column(&s, s.q + 4 * c);
      if (pass >= kRelaxOnly) {
        /* Thin only columns that are nearly inverted (Jacobian < 0.01), not those merely
         * below their quality target. */
        mark_folds(&s, fe, quad_floor, 0.01, mark);
        for (size_t i = 0; i < s.nv; ++i)
          if (mark[i]) s.t[i] = fmax(0.85 * s.t[i], (pass >= kDeepFrom ? kDeepFraction : kMinFraction) * s.nominal[s.node_comp[i]]);
        /* one ring of milder reduction so the thickness varies gradually */
        memcpy(mark + s.nv, mark, s.nv);
        dilate(&s, mark + s.nv, (unsigned char*)scratch);
        for (size_t i = 0; i < s.nv; ++i)
          if (mark[s.nv + i] && !mark[i]) s.t[i] = fmax(0.95 * s.t[i], kMinFraction * s.nominal[s.node_comp[i]]);
        mark_folds(&s, fe, quad_floor, 1.0, mark); /* back to every column below its target */
      }
      for (int r = 0; r < 3; ++r) dilate(&s, mark, mark + s.nv);
      smooth_directions(&s, mark, scratch, corner_floor);
    }
    rep->relax_passes = pass;
  }
  if (st == AVM_OK && folds) {
    memcpy(bad_out, mark, s.nv);
    *n_bad = folds;
  }
  if (st == AVM_OK && folds)
    st = avm_fail(ctx, AVM_ERR_NUMERIC,
                  "fe: %zu surface cells still give folded hexahedra after %d passes of direction relaxation and "
                  "thickness reduction (down to %.1f%% of nominal)",
                  folds, kMaxPasses, 100.0 * kDeepFraction);
  if (st == AVM_OK) {
    const double* x0 = avm_quadmesh_points(mesh);
    for (size_t i = 0; i < s.nv; ++i) {
      double e[3];
      sub3(e, s.x + 3 * i, x0 + 3 * i);
      double dist = norm3(e);
      fe->node_shift[i] = dist;
      if (dist > 0) {
        ++rep->nodes_moved;
        if (s.fixed[i]) ++rep->set_nodes_moved;
        if (dist > rep->max_move) rep->max_move = dist;
      }
    }
    if (fe->node_dir) memcpy(fe->node_dir, s.dir, 3 * s.nv * sizeof(double));
    area_normals(&s, normals);
    double worst_cos = 1.0;
    for (size_t i = 0; i < s.nv; ++i) {
      double* n = normals + 3 * i;
      if (normalize3(n)) {
        double c = dot3(n, s.dir + 3 * i);
        if (c < worst_cos) worst_cos = c;
      }
      int c = s.node_comp[i];
      if (s.t[i] < s.nominal[c] * (1.0 - 1e-9)) {
        ++rep->nodes_thinned[c];
        double frac = s.t[i] / s.nominal[c];
        if (rep->nodes_thinned[c] == 1 || frac < rep->min_thickness_fraction[c]) rep->min_thickness_fraction[c] = frac;
      }
    }
    for (int c = 0; c < AVM_COMPONENT_COUNT; ++c)
      if (rep->nodes_thinned[c] == 0) rep->min_thickness_fraction[c] = 1.0;
    rep->max_tilt_deg = acos(fmax(-1.0, fmin(1.0, worst_cos))) * 180.0 / 3.14159265358979323846;
  }
  free(quad_floor);
  free(s.cap);
  free(s.inc_start);
  free(s.inc);
  free(s.dir);
  free(scratch);
  free(normals);
  free(mark);
  return st;
}

/* Nodes the conditioning never moves: landmarks (fixed == 2), the attachment rows (the tie's
 * geometry: leaflet%d_attachment, wall_attachment%d) and grid corners (boundary nodes
 * without exactly two boundary neighbours). */
static void conditioning_pins(const AvmQuadMesh* mesh, const unsigned char* fixed, size_t nv, unsigned char* pinned) {
  for (size_t i = 0; i < nv; ++i) pinned[i] = fixed[i] >= 2;
  for (int k = 0; k < 3; ++k) {
    char name[32];
    for (int w = 0; w < 2; ++w) {
      snprintf(name, sizeof name, w ? "wall_attachment%d" : "leaflet%d_attachment", k);
      size_t n = 0;
      const int32_t* ids = avm_quadmesh_find_node_set(mesh, name, &n);
      for (size_t j = 0; ids && j < n; ++j)
        if (ids[j] >= 0 && (size_t)ids[j] < nv) pinned[ids[j]] = 1;
    }
  }
}

/* Edge neighbours of every node (CSR, unique) with a flag for boundary edges (edges of one quad). */
typedef struct EdgeGraph {
  int32_t* start; /* nv + 1 */
  int32_t* nb;
  unsigned char* boundary;
} EdgeGraph;

static int build_edge_graph(size_t nv, size_t nq, const int32_t* q, EdgeGraph* g) {
  g->start = (int32_t*)calloc(nv + 1, sizeof(int32_t));
  int32_t* raw = (int32_t*)malloc(8 * nq * sizeof(int32_t)); /* two directed half-edges per quad edge */
  int32_t* fill = (int32_t*)malloc((nv + 1) * sizeof(int32_t));
  g->nb = (int32_t*)malloc(8 * nq * sizeof(int32_t));
  g->boundary = (unsigned char*)malloc(nq ? 8 * nq : 1);
  if (!g->start || !raw || !fill || !g->nb || !g->boundary) {
    free(raw);
    free(fill);
    return 0;
  }
  for (size_t c = 0; c < nq; ++c)
    for (int k = 0; k < 4; ++k) {
      ++g->start[q[4 * c + k] + 1];
      ++g->start[q[4 * c + ((k + 1) & 3)] + 1];
    }
  for (size_t i = 0; i < nv; ++i) g->start[i + 1] += g->start[i];
  memcpy(fill, g->start, (nv + 1) * sizeof(int32_t));
  for (size_t c = 0; c < nq; ++c)
    for (int k = 0; k < 4; ++k) {
      int32_t a = q[4 * c + k], b = q[4 * c + ((k + 1) & 3)];
      raw[fill[a]++] = b;
      raw[fill[b]++] = a;
    }
  /* Unique neighbours per node; an edge seen once is a boundary edge. */
  int32_t out = 0;
  for (size_t i = 0; i < nv; ++i) {
    int32_t begin = out;
    for (int32_t a = g->start[i]; a < g->start[i + 1]; ++a) {
      int32_t j = raw[a], seen = 0;
      for (int32_t b = begin; b < out && !seen; ++b)
        if (g->nb[b] == j) {
          seen = 1;
          g->boundary[b] = 0;
        }
      if (!seen) {
        g->nb[out] = j;
        g->boundary[out++] = 1;
      }
    }
    g->start[i] = begin;
  }
  g->start[nv] = out;
  free(raw);
  free(fill);
  return 1;
}

static void free_edge_graph(EdgeGraph* g) {
  free(g->start);
  free(g->nb);
  free(g->boundary);
}

/* Conditions the base surface where the offset failed: the nodes marked in region (the
 * failing quads' nodes, already dilated by the caller) take `passes` Jacobi steps half way
 * to the mean of their edge neighbours (interior nodes) or of their two boundary neighbours
 * (boundary nodes: they slide along the boundary curve), pinned nodes never move, and no
 * node ends farther than limit[i] from the input x0. This is Laplacian smoothing of the
 * structured grid: it spreads rows the fit crowded together and irons out node-scale
 * wrinkles, the surfaces where no offset direction gives valid hexahedra. Returns how many
 * nodes moved. */
static size_t condition_surface(size_t nv, const EdgeGraph* g, const unsigned char* pinned, const unsigned char* region,
                                int passes, const double* x0, const double* limit, double* base, double* scratch) {
  for (int p = 0; p < passes; ++p) {
    memcpy(scratch, base, 3 * nv * sizeof(double));
    for (size_t i = 0; i < nv; ++i) {
      if (!region[i] || pinned[i]) continue;
      int n_boundary = 0;
      for (int32_t a = g->start[i]; a < g->start[i + 1]; ++a) n_boundary += g->boundary[a];
      if (n_boundary != 0 && n_boundary != 2) continue; /* a grid corner or a non-manifold spot */
      double mean[3] = {0, 0, 0};
      int n = 0;
      for (int32_t a = g->start[i]; a < g->start[i + 1]; ++a) {
        if (n_boundary && !g->boundary[a]) continue;
        for (int d = 0; d < 3; ++d) mean[d] += base[3 * g->nb[a] + d];
        ++n;
      }
      if (n == 0) continue;
      double* y = scratch + 3 * i;
      for (int d = 0; d < 3; ++d) y[d] = 0.5 * (base[3 * i + d] + mean[d] / n);
      double away[3];
      sub3(away, y, x0 + 3 * i);
      double dist = norm3(away);
      if (dist > limit[i])
        for (int d = 0; d < 3; ++d) y[d] = x0[3 * i + d] + away[d] * (limit[i] / dist);
    }
    memcpy(base, scratch, 3 * nv * sizeof(double));
  }
  size_t moved = 0;
  for (size_t i = 0; i < nv; ++i)
    moved += base[3 * i] != x0[3 * i] || base[3 * i + 1] != x0[3 * i + 1] || base[3 * i + 2] != x0[3 * i + 2];
  return moved;
}

AvmStatus avm_fe_solid_offset(AvmContext* ctx, AvmFeMesh* fe, const AvmQuadMesh* mesh, const unsigned char* fixed) {
  const size_t nv = fe->surface_nodes, nq = fe->surface_quads;
  const double* x0 = avm_quadmesh_points(mesh);
  const int32_t* q = avm_quadmesh_quads(mesh);
  double* base = (double*)malloc(3 * nv * sizeof(double) + 1);
  double* scratch = (double*)malloc(3 * nv * sizeof(double) + 1);
  double* limit = (double*)malloc(nv * sizeof(double) + 1);
  unsigned char* bad = (unsigned char*)calloc(nv + 1, 1);
  unsigned char* region = (unsigned char*)calloc(nv + 1, 1);
  unsigned char* pinned = (unsigned char*)calloc(nv + 1, 1);
  EdgeGraph g;
  memset(&g, 0, sizeof g);
  AvmStatus st = AVM_OK;
  if (!base || !scratch || !limit || !bad || !region || !pinned || !build_edge_graph(nv, nq, q, &g))
    st = avm_fail(ctx, AVM_ERR_NO_MEMORY, "fe: out of memory for the offset");
  if (st == AVM_OK) {
    memcpy(base, x0, 3 * nv * sizeof(double));
    conditioning_pins(mesh, fixed, nv, pinned);
    /* Conditioning moves a node at most half its mean input edge (so it stays inside its own
     * cells' neighbourhood). */
    for (size_t i = 0; i < nv; ++i) {
      double sum = 0;
      int n = 0;
      for (int32_t a = g.start[i]; a < g.start[i + 1]; ++a) {
        double e[3];
        sub3(e, x0 + 3 * g.nb[a], x0 + 3 * i);
        sum += norm3(e);
        ++n;
      }
      limit[i] = n ? 0.5 * sum / n : 0.0;
    }
    size_t conditioned = 0;
    for (int round = 0;; ++round) {
      const int last = round == AVM_FE_CONDITIONING_ROUNDS;
      size_t n_bad = 0;
      st = offset_attempt(last ? ctx : NULL, fe, mesh, fixed, base, bad, &n_bad);
      if (st == AVM_OK || last || n_bad == 0) {
        /* A failure that conditioning cannot help (a vanishing normal, no memory): run again
         * with the context for its message. */
        if (st != AVM_OK && !last) st = offset_attempt(ctx, fe, mesh, fixed, base, bad, &n_bad);
        fe->report.conditioning_rounds = round;
        fe->report.nodes_conditioned = conditioned;
        break;
      }
      /* Round r: the failing quads' nodes and 2 + r rings around them, 4 (r + 1) passes. */
      memcpy(region, bad, nv);
      for (int r = 0; r < 2 + round; ++r) dilate_marks(nv, nq, q, region, (unsigned char*)scratch);
      conditioned = condition_surface(nv, &g, pinned, region, 4 * (round + 1), x0, limit, base, scratch);
    }
  }
  free_edge_graph(&g);
  free(base);
  free(scratch);
  free(limit);
  free(bad);
  free(region);
  free(pinned);
  return st;
}
