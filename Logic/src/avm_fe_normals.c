/* Offset directions for the solid mesh: area-weighted node normals, relaxed locally where
 * the offset would fold (see avm_fe_offset_normals in avm_fe_internal.h). */
#include <math.h>
#include <stdlib.h>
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
  return worst;
}

static void area_normals(const AvmQuadMesh* mesh, double* normals) {
  const size_t n_points = avm_quadmesh_point_count(mesh), n_quads = avm_quadmesh_quad_count(mesh);
  const double* x = avm_quadmesh_points(mesh);
  const int32_t* q = avm_quadmesh_quads(mesh);
  memset(normals, 0, 3 * n_points * sizeof(double));
  for (size_t c = 0; c < n_quads; ++c) {
    const int32_t* v = q + 4 * c;
    double d1[3], d2[3];
    for (int d = 0; d < 3; ++d) {
      d1[d] = x[3 * v[2] + d] - x[3 * v[0] + d];
      d2[d] = x[3 * v[3] + d] - x[3 * v[1] + d];
    }
    double a[3] = {0.5 * (d1[1] * d2[2] - d1[2] * d2[1]), 0.5 * (d1[2] * d2[0] - d1[0] * d2[2]),
                   0.5 * (d1[0] * d2[1] - d1[1] * d2[0])};
    for (int k = 0; k < 4; ++k)
      for (int d = 0; d < 3; ++d) normals[3 * v[k] + d] += a[d];
  }
}

static int normalize_all(double* n, size_t count) {
  for (size_t i = 0; i < count; ++i) {
    double* v = n + 3 * i;
    double len = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    if (!(len > 1e-12) || !isfinite(len)) return (int)i;
    for (int d = 0; d < 3; ++d) v[d] /= len;
  }
  return -1;
}

/* Marks the nodes of quads whose hex column folds (min corner Jacobian below the floor in
 * any layer); returns how many quads fold. */
static size_t mark_folds(const AvmFeMesh* fe, const AvmQuadMesh* mesh, double floor_value, unsigned char* mark) {
  const size_t nq = fe->surface_quads;
  const int32_t* q = avm_quadmesh_quads(mesh);
  size_t folds = 0;
  memset(mark, 0, fe->surface_nodes);
  for (size_t c = 0; c < nq; ++c)
    for (int l = 0; l < fe->layers; ++l)
      if (avm_fe_hex_min_corner_jacobian(fe->xyz, fe->conn + 8 * ((size_t)l * nq + c)) < floor_value) {
        for (int k = 0; k < 4; ++k) mark[q[4 * c + k]] = 1;
        ++folds;
        break;
      }
  return folds;
}

/* One Jacobi pass over the marked nodes and their neighbours: n_i <- unit(sum over the
 * quads around i of the quad's corner normals n_j) (a local Laplacian of the direction field). */
static void relax_marked(const AvmQuadMesh* mesh, const unsigned char* mark, double* normals, double* scratch,
                         size_t n_points) {
  const size_t n_quads = avm_quadmesh_quad_count(mesh);
  const int32_t* q = avm_quadmesh_quads(mesh);
  memcpy(scratch, normals, 3 * n_points * sizeof(double));
  for (size_t c = 0; c < n_quads; ++c) {
    const int32_t* v = q + 4 * c;
    int any = mark[v[0]] | mark[v[1]] | mark[v[2]] | mark[v[3]];
    if (!any) continue;
    for (int k = 0; k < 4; ++k) {
      if (!mark[v[k]]) continue;
      for (int j = 0; j < 4; ++j)
        for (int d = 0; d < 3; ++d) scratch[3 * v[k] + d] += normals[3 * v[j] + d];
    }
  }
  for (size_t i = 0; i < n_points; ++i)
    if (mark[i]) memcpy(normals + 3 * i, scratch + 3 * i, 3 * sizeof(double));
  normalize_all(normals, n_points);
}

/* Grow the marks by one ring of grid neighbours. */
static void dilate(const AvmQuadMesh* mesh, unsigned char* mark, unsigned char* scratch, size_t n_points) {
  const size_t n_quads = avm_quadmesh_quad_count(mesh);
  const int32_t* q = avm_quadmesh_quads(mesh);
  memcpy(scratch, mark, n_points);
  for (size_t c = 0; c < n_quads; ++c) {
    const int32_t* v = q + 4 * c;
    if (mark[v[0]] | mark[v[1]] | mark[v[2]] | mark[v[3]])
      for (int k = 0; k < 4; ++k) scratch[v[k]] = 1;
  }
  memcpy(mark, scratch, n_points);
}

/* Surface quads folded in themselves: a corner whose cross product (next - corner) x
 * (previous - corner) points against the quad's vector area. No offset can repair them. */
static size_t folded_surface_quads(const AvmQuadMesh* mesh) {
  const double* x = avm_quadmesh_points(mesh);
  const int32_t* q = avm_quadmesh_quads(mesh);
  size_t folded = 0, n_quads = avm_quadmesh_quad_count(mesh);
  for (size_t c = 0; c < n_quads; ++c) {
    const int32_t* v = q + 4 * c;
    double d1[3], d2[3];
    for (int d = 0; d < 3; ++d) {
      d1[d] = x[3 * v[2] + d] - x[3 * v[0] + d];
      d2[d] = x[3 * v[3] + d] - x[3 * v[1] + d];
    }
    double a[3] = {d1[1] * d2[2] - d1[2] * d2[1], d1[2] * d2[0] - d1[0] * d2[2], d1[0] * d2[1] - d1[1] * d2[0]};
    for (int k = 0; k < 4; ++k) {
      const double* o = x + 3 * v[k];
      const double* nx = x + 3 * v[(k + 1) % 4];
      const double* pv = x + 3 * v[(k + 3) % 4];
      double e1[3] = {nx[0] - o[0], nx[1] - o[1], nx[2] - o[2]}, e2[3] = {pv[0] - o[0], pv[1] - o[1], pv[2] - o[2]};
      double cr[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]};
      if (cr[0] * a[0] + cr[1] * a[1] + cr[2] * a[2] <= 0) {
        ++folded;
        break;
      }
    }
  }
  return folded;
}

AvmStatus avm_fe_offset_normals(AvmContext* ctx, AvmFeMesh* fe, const AvmQuadMesh* mesh, double* normals,
                                void (*build)(AvmFeMesh*, const AvmQuadMesh*, const double*), int* relax_passes) {
  const size_t n = fe->surface_nodes;
  area_normals(mesh, normals);
  int bad = normalize_all(normals, n);
  if (bad >= 0) return avm_fail(ctx, AVM_ERR_NUMERIC, "fe: node %d has no normal (degenerate or unused surface node)", bad);
  double* scratch = (double*)malloc(3 * n * sizeof(double));
  unsigned char* mark = (unsigned char*)malloc(2 * n);
  if (!scratch || !mark) {
    free(scratch);
    free(mark);
    return avm_fail(ctx, AVM_ERR_NO_MEMORY, "fe: out of memory for normals");
  }
  const double floor_value = 0.05;
  const int max_passes = 400;
  size_t folds = 0;
  int pass = 0;
  for (; pass <= max_passes; ++pass) {
    build(fe, mesh, normals);
    folds = mark_folds(fe, mesh, floor_value, mark);
    if (folds == 0 || pass == max_passes) break;
    for (int r = 0; r < 3; ++r) dilate(mesh, mark, mark + n, n);
    relax_marked(mesh, mark, normals, scratch, n);
  }
  free(scratch);
  free(mark);
  if (relax_passes) *relax_passes = pass;
  size_t self_folded = folds ? folded_surface_quads(mesh) : 0;
  if (self_folded)
    return avm_fail(ctx, AVM_ERR_NUMERIC,
                    "fe: %zu surface quads are folded in themselves (quad scaled Jacobian <= 0), so %zu cells give "
                    "inverted hexahedra; repair the surface mesh (e.g. refit) before a solid export",
                    self_folded, folds);
  if (folds)
    return avm_fail(ctx, AVM_ERR_NUMERIC,
                    "fe: %zu surface cells still give folded hexahedra after %d normal relaxation passes "
                    "(thickness too large for the local curvature; try a thinner wall or leaflet)",
                    folds, max_passes);
  return AVM_OK;
}
