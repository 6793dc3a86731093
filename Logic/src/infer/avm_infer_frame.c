/* The valve's frame from template nodes (avm_infer_frame.h): the crop of a frame model
 * (sidecar "crop_frame") is taken in it, so its network sees every valve in one pose. */
#include "avm_infer_frame.h"

#include <math.h>
#include <string.h>

#include "avm_internal.h"
#include "avm_vec3.h"

/* Eigenvector of the smallest eigenvalue of the symmetric 3 x 3 matrix a (cyclic Jacobi). */
static void smallest_eigenvector(const double a_in[3][3], double out[3]) {
  double a[3][3], v[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  memcpy(a, a_in, sizeof a);
  for (int sweep = 0; sweep < 50; ++sweep) {
    double off = fabs(a[0][1]) + fabs(a[0][2]) + fabs(a[1][2]);
    if (off < 1e-15 * (fabs(a[0][0]) + fabs(a[1][1]) + fabs(a[2][2]) + 1e-300)) break;
    for (int p = 0; p < 2; ++p)
      for (int q = p + 1; q < 3; ++q) {
        if (a[p][q] == 0.0) continue;
        double theta = 0.5 * (a[q][q] - a[p][p]) / a[p][q];
        double t = (theta >= 0 ? 1.0 : -1.0) / (fabs(theta) + sqrt(theta * theta + 1.0));
        double c = 1.0 / sqrt(t * t + 1.0), s = t * c;
        for (int k = 0; k < 3; ++k) { /* a <- J^T a J */
          double akp = a[k][p], akq = a[k][q];
          a[k][p] = c * akp - s * akq;
          a[k][q] = s * akp + c * akq;
        }
        for (int k = 0; k < 3; ++k) {
          double apk = a[p][k], aqk = a[q][k];
          a[p][k] = c * apk - s * aqk;
          a[q][k] = s * apk + c * aqk;
        }
        for (int k = 0; k < 3; ++k) {
          double vkp = v[k][p], vkq = v[k][q];
          v[k][p] = c * vkp - s * vkq;
          v[k][q] = s * vkp + c * vkq;
        }
      }
  }
  int best = 0;
  for (int i = 1; i < 3; ++i)
    if (a[i][i] < a[best][best]) best = i;
  for (int k = 0; k < 3; ++k) out[k] = v[k][best];
}

static void row_centroid(const double* xyz, int32_t first, int32_t nu, int32_t row, double out[3]) {
  out[0] = out[1] = out[2] = 0.0;
  for (int32_t i = 0; i < nu; ++i)
    avm_add3(out, xyz + 3 * ((size_t)first + (size_t)row * nu + i), out);
  avm_scale3(out, 1.0 / nu, out);
}

void avm_infer_bbox_centre(const double* xyz, size_t n, double c[3]) {
  double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
  for (size_t i = 0; i < n; ++i)
    for (int a = 0; a < 3; ++a) {
      lo[a] = fmin(lo[a], xyz[3 * i + a]);
      hi[a] = fmax(hi[a], xyz[3 * i + a]);
    }
  for (int a = 0; a < 3; ++a) c[a] = 0.5 * (lo[a] + hi[a]);
}

AvmStatus avm_infer_frame_from_nodes(AvmContext* ctx, const AvmQuadMesh* templ, const double* xyz, double centre[3],
                                     double R[9]) {
  if (!templ || !xyz || !centre || !R) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "valve frame: NULL argument");
  const AvmComponentGrid* wall = avm_quadmesh_find_grid(templ, AVM_COMPONENT_WALL);
  int32_t c20 = avm_quadmesh_find_landmark(templ, "C20");
  if (!wall || wall->nu < 3 || wall->nv < 2)
    return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "valve frame: the template has no wall grid (a frame model needs one)");
  if (c20 < wall->first_node || c20 >= wall->first_node + wall->nu * wall->nv || (c20 - wall->first_node) % wall->nu != 0)
    return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "valve frame: the template's landmark C20 is not on column 0 of its "
                    "wall grid (a frame model needs it there)");
  const int32_t nu = wall->nu, crown = (c20 - wall->first_node) / nu;
  size_t n = avm_quadmesh_point_count(templ);
  avm_infer_bbox_centre(xyz, n, centre);

  double g[3], in[3], out[3], cov[3][3] = {{0}};
  row_centroid(xyz, wall->first_node, nu, crown, g);
  row_centroid(xyz, wall->first_node, nu, 0, in);
  row_centroid(xyz, wall->first_node, nu, wall->nv - 1, out);
  for (int32_t i = 0; i < nu; ++i) {
    double q[3];
    avm_sub3(xyz + 3 * ((size_t)wall->first_node + (size_t)crown * nu + i), g, q);
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) cov[r][c] += q[r] * q[c];
  }
  double z[3], flow[3], e1[3], e2[3], x[3], y[3];
  smallest_eigenvector(cov, z);
  avm_sub3(out, in, flow);
  if (avm_dot3(z, flow) < 0) avm_scale3(z, -1.0, z);
  if (avm_normalize3(z) == 0.0) return avm_fail(ctx, AVM_ERR_NUMERIC, "valve frame: degenerate crown row");
  const double ex[3] = {1, 0, 0}, ey[3] = {0, 1, 0};
  avm_cross3(z, ex, e1);
  if (avm_norm3(e1) < 0.5) avm_cross3(z, ey, e1);
  avm_normalize3(e1);
  avm_cross3(z, e1, e2);
  double sc = 0.0, ss = 0.0;
  for (int32_t j = 0; j < nu; ++j) {
    double q[3];
    avm_sub3(xyz + 3 * ((size_t)wall->first_node + (size_t)crown * nu + j), g, q);
    double alpha = atan2(avm_dot3(q, e2), avm_dot3(q, e1)) - 2.0 * AVM_PI * j / nu;
    sc += cos(alpha);
    ss += sin(alpha);
  }
  double phi = atan2(ss, sc);
  for (int a = 0; a < 3; ++a) x[a] = cos(phi) * e1[a] + sin(phi) * e2[a];
  avm_cross3(z, x, y);
  for (int r = 0; r < 3; ++r) {
    R[3 * r + 0] = x[r];
    R[3 * r + 1] = y[r];
    R[3 * r + 2] = z[r];
  }
  if (!avm_all_finite(R, 9) || !avm_all_finite(centre, 3))
    return avm_fail(ctx, AVM_ERR_NUMERIC, "valve frame: non-finite nodes");
  return AVM_OK;
}
