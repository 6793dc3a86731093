/* Shell directors the two solvers share: FEBio 4 computes its own (the unit sum of the facet
 * normals at a node) and reads none from the file, so the .inp gives CalculiX the same ones
 * wherever its expansion along them is valid, split where the shells meet at a crease as
 * CalculiX splits its own normals (avm_fe_write.h, avm_fe_expansion_directors). */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "avm_fe_write.h"
#include "avm_vec3.h"

/* Unit normal of shell e from its diagonals (zero for a degenerate quad). */
static void facet_normal(const AvmFeMesh* fe, size_t e, double n[3]) {
  const int32_t* v = fe->conn + 4 * e;
  double d02[3], d13[3];
  avm_sub3(fe->xyz + 3 * (size_t)v[2], fe->xyz + 3 * (size_t)v[0], d02);
  avm_sub3(fe->xyz + 3 * (size_t)v[3], fe->xyz + 3 * (size_t)v[1], d13);
  avm_cross3(d02, d13, n);
  avm_normalize3(n);
}

void avm_fe_facet_directors(const AvmFeMesh* fe, double* dir) {
  memset(dir, 0, 3 * fe->n_nodes * sizeof(double));
  if (fe->solid) return;
  for (size_t e = 0; e < fe->n_elements; ++e) {
    const int32_t* v = fe->conn + 4 * e;
    double n[3];
    facet_normal(fe, e, n);
    for (int k = 0; k < 4; ++k) avm_add3(dir + 3 * (size_t)v[k], n, dir + 3 * (size_t)v[k]);
  }
  for (size_t i = 0; i < fe->n_nodes; ++i) avm_normalize3(dir + 3 * i);
}

/* The hexahedron CalculiX expands shell e into along its corner directions cdir (3 per
 * corner) with the nodal thickness: the wall from its lumen surface outward (OFFSET=-0.5),
 * leaflets centred. */
static int expansion_valid(const AvmFeMesh* fe, size_t e, const double* cdir) {
  const int32_t* v = fe->conn + 4 * e;
  double x[24];
  for (int k = 0; k < 4; ++k) {
    size_t n = (size_t)v[k];
    double t = fe->node_thickness[n];
    double lo = fe->component[e] == AVM_COMPONENT_WALL ? 0.0 : -0.5 * t;
    const double* d = cdir + 3 * (4 * e + (size_t)k);
    for (int j = 0; j < 3; ++j) {
      x[3 * k + j] = fe->xyz[3 * n + (size_t)j] + lo * d[j];
      x[12 + 3 * k + j] = fe->xyz[3 * n + (size_t)j] + (lo + t) * d[j];
    }
  }
  AvmHexJacobian jac;
  avm_fe_hex_jacobian(x, &jac);
  return jac.min_det > 0 && jac.min_scaled > 0;
}

/* Corner (e, k) lists per node: start[n] .. start[n + 1] in corners[], elements ascending. */
static int node_corners(const AvmFeMesh* fe, size_t** start_out, size_t** corners_out) {
  size_t* start = (size_t*)calloc(fe->n_nodes + 1, sizeof(size_t));
  size_t* corners = (size_t*)malloc(4 * fe->n_elements * sizeof(size_t) + 1);
  size_t* fill = (size_t*)malloc((fe->n_nodes + 1) * sizeof(size_t));
  if (!start || !corners || !fill) {
    free(start);
    free(corners);
    free(fill);
    return 0;
  }
  for (size_t c = 0; c < 4 * fe->n_elements; ++c) ++start[(size_t)fe->conn[c] + 1];
  for (size_t n = 0; n < fe->n_nodes; ++n) start[n + 1] += start[n];
  memcpy(fill, start, (fe->n_nodes + 1) * sizeof(size_t));
  for (size_t c = 0; c < 4 * fe->n_elements; ++c) corners[fill[fe->conn[c]]++] = c;
  free(fill);
  *start_out = start;
  *corners_out = corners;
  return 1;
}

int avm_fe_expansion_directors(const AvmFeMesh* fe, double* cdir, unsigned char* own, size_t* split) {
  memset(own, 0, fe->n_nodes);
  *split = 0;
  if (fe->solid || !fe->shell_expansion) return 1;
  size_t *start = NULL, *corners = NULL;
  double* fn = (double*)malloc(3 * fe->n_elements * sizeof(double) + 1);
  unsigned char* done = (unsigned char*)malloc(4 * fe->n_elements + 1);
  if (!fn || !done || !node_corners(fe, &start, &corners)) {
    free(fn);
    free(done);
    return 0;
  }
  for (size_t e = 0; e < fe->n_elements; ++e) facet_normal(fe, e, fn + 3 * e);
  /* Per node, CalculiX's own grouping: the lowest-numbered element not yet grouped is the
   * reference, every other such element whose normal is within AVM_FE_KNOT_DEG of it joins,
   * and the group's corners take the unit sum of its normals; repeated until every element
   * at the node is grouped. One group: FEBio's director. */
  const double cos_knot = cos(AVM_FE_KNOT_DEG / AVM_DEG);
  memset(done, 0, 4 * fe->n_elements);
  for (size_t n = 0; n < fe->n_nodes; ++n) {
    for (size_t i = start[n]; i < start[n + 1]; ++i) {
      if (done[corners[i]]) continue;
      const double* ref = fn + 3 * (corners[i] / 4);
      double sum[3] = {0, 0, 0};
      for (size_t j = i; j < start[n + 1]; ++j)
        if (!done[corners[j]] && avm_dot3(fn + 3 * (corners[j] / 4), ref) > cos_knot)
          avm_add3(sum, fn + 3 * (corners[j] / 4), sum);
      avm_normalize3(sum);
      for (size_t j = i; j < start[n + 1]; ++j)
        if (!done[corners[j]] && avm_dot3(fn + 3 * (corners[j] / 4), ref) > cos_knot) {
          memcpy(cdir + 3 * corners[j], sum, sizeof sum);
          done[corners[j]] = 1;
        }
    }
  }
  /* A node whose directions leave an expansion invalid takes the offset's direction at every
   * corner (valid by construction, one per node: no knot); repeat until every expansion is
   * valid. Each pass only ever switches nodes to the offset, so it ends; with every node
   * switched it is the offset. */
  for (int changed = 1; changed;) {
    changed = 0;
    for (size_t e = 0; e < fe->n_elements; ++e) {
      if (expansion_valid(fe, e, cdir)) continue;
      for (int k = 0; k < 4; ++k) {
        size_t n = (size_t)fe->conn[4 * e + (size_t)k];
        if (own[n]) continue;
        own[n] = 1;
        for (size_t i = start[n]; i < start[n + 1]; ++i) memcpy(cdir + 3 * corners[i], fe->node_dir + 3 * n, 3 * sizeof(double));
        changed = 1;
      }
    }
  }
  /* Nodes still split (none of their corners switched to the offset). */
  *split = 0;
  for (size_t n = 0; n < fe->n_nodes; ++n) {
    if (own[n] || start[n + 1] - start[n] < 2) continue;
    const double* first = cdir + 3 * corners[start[n]];
    for (size_t i = start[n] + 1; i < start[n + 1]; ++i)
      if (memcmp(cdir + 3 * corners[i], first, 3 * sizeof(double)) != 0) {
        ++*split;
        break;
      }
  }
  free(fn);
  free(done);
  free(start);
  free(corners);
  return 1;
}
