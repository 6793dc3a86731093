/* Shell directors the two solvers share: FEBio 4 computes its own (the unit sum of the facet
 * normals at a node) and reads none from the file, so the .inp gives CalculiX the same ones
 * wherever its expansion along them is valid. */
#include <stdlib.h>
#include <string.h>

#include "avm_fe_write.h"
#include "avm_vec3.h"

void avm_fe_facet_directors(const AvmFeMesh* fe, double* dir) {
  memset(dir, 0, 3 * fe->n_nodes * sizeof(double));
  if (fe->solid) return;
  for (size_t e = 0; e < fe->n_elements; ++e) {
    const int32_t* v = fe->conn + 4 * e;
    double d02[3], d13[3], n[3];
    avm_sub3(fe->xyz + 3 * (size_t)v[2], fe->xyz + 3 * (size_t)v[0], d02);
    avm_sub3(fe->xyz + 3 * (size_t)v[3], fe->xyz + 3 * (size_t)v[1], d13);
    avm_cross3(d02, d13, n);
    avm_normalize3(n);
    for (int k = 0; k < 4; ++k) avm_add3(dir + 3 * (size_t)v[k], n, dir + 3 * (size_t)v[k]);
  }
  for (size_t i = 0; i < fe->n_nodes; ++i) avm_normalize3(dir + 3 * i);
}

/* The hexahedron CalculiX expands shell e into along the directors dir with the nodal
 * thickness: the wall from its lumen surface outward (OFFSET=-0.5), leaflets centred. */
static int expansion_valid(const AvmFeMesh* fe, size_t e, const double* dir) {
  const int32_t* v = fe->conn + 4 * e;
  double x[24];
  for (int k = 0; k < 4; ++k) {
    size_t n = (size_t)v[k];
    double t = fe->node_thickness[n];
    double lo = fe->component[e] == AVM_COMPONENT_WALL ? 0.0 : -0.5 * t;
    for (int j = 0; j < 3; ++j) {
      x[3 * k + j] = fe->xyz[3 * n + (size_t)j] + lo * dir[3 * n + (size_t)j];
      x[12 + 3 * k + j] = fe->xyz[3 * n + (size_t)j] + (lo + t) * dir[3 * n + (size_t)j];
    }
  }
  AvmHexJacobian jac;
  avm_fe_hex_jacobian(x, &jac);
  return jac.min_det > 0 && jac.min_scaled > 0;
}

void avm_fe_expansion_directors(const AvmFeMesh* fe, double* dir, unsigned char* own) {
  memset(own, 0, fe->n_nodes);
  if (fe->solid || !fe->shell_expansion) return;
  avm_fe_facet_directors(fe, dir);
  /* A node whose facet director leaves an expansion invalid takes the offset's direction
   * (valid by construction); repeat until every expansion is valid. Each pass only ever
   * switches nodes to the offset, so it ends; with every node switched it is the offset. */
  for (int changed = 1; changed;) {
    changed = 0;
    for (size_t e = 0; e < fe->n_elements; ++e) {
      if (expansion_valid(fe, e, dir)) continue;
      for (int k = 0; k < 4; ++k) {
        size_t n = (size_t)fe->conn[4 * e + (size_t)k];
        if (own[n]) continue;
        own[n] = 1;
        memcpy(dir + 3 * n, fe->node_dir + 3 * n, 3 * sizeof(double));
        changed = 1;
      }
    }
  }
}
