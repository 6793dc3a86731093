/* Per-element material axes from the structured grid, and the leaflet fibre material. */
#include "avm_fe_write.h"
#include "avm_vec3.h"

void avm_fe_element_axes(const AvmFeMesh* fe, size_t e, double a[3], double d[3]) {
  const int npe = fe->nodes_per_element;
  const int32_t* v = fe->conn + (size_t)npe * e;
  /* The mid-surface corners: a shell's own nodes, a hex's bottom and top face averaged. */
  double x[4][3];
  for (int k = 0; k < 4; ++k)
    for (int j = 0; j < 3; ++j) {
      double bottom = fe->xyz[3 * (size_t)v[k] + (size_t)j];
      x[k][j] = npe == 8 ? 0.5 * (bottom + fe->xyz[3 * (size_t)v[4 + k] + (size_t)j]) : bottom;
    }
  /* Every quad of the template's grids runs q0 -> q1 along its row (u: circumferential in the
   * wall and the leaflets) and q0 -> q3 along its column (v: the wall's axis from inflow to
   * outflow; a leaflet's radial direction from the attachment to the free edge). */
  double gu[3], gv[3], n[3], t[3];
  avm_sub3(x[1], x[0], gu);
  avm_sub3(x[2], x[3], t);
  avm_add3(gu, t, gu);
  avm_sub3(x[3], x[0], gv);
  avm_sub3(x[2], x[1], t);
  avm_add3(gv, t, gv);
  avm_cross3(gu, gv, n);
  avm_normalize3(gu);
  avm_normalize3(n);
  avm_cross3(n, gu, d);
  avm_normalize3(d);
  a[0] = gu[0];
  a[1] = gu[1];
  a[2] = gu[2];
}

AvmStatus avm_fe_material_axes(AvmContext* ctx, const AvmFeMesh* fe, double* axes) {
  if (!fe || !axes) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "fe: NULL mesh or axes");
  for (size_t e = 0; e < fe->n_elements; ++e) avm_fe_element_axes(fe, e, axes + 6 * e, axes + 6 * e + 3);
  return AVM_OK;
}

/* See avm_fe.h "Materials" for the model and where the constants come from. */
AvmStatus avm_fe_leaflet_hgo(AvmContext* ctx, const AvmFeOptions* o, AvmFeHgo* out) {
  AvmFeHgo m;
  m.c = 0.01;       /* MPa, ground matrix (neo-Hookean c/2 (I1 - 3)) */
  m.k1 = 0.05;      /* MPa, fibre stiffness */
  m.k2 = 20.0;      /* fibre exponential stiffening */
  m.kappa = 0.1;    /* fibre dispersion (0: aligned, 1/3: isotropic) */
  m.gamma_deg = 0;  /* both fibre families along the first axis: circumferential */
  if (o->hgo[0] != 0 || o->hgo[1] != 0 || o->hgo[2] != 0 || o->hgo[3] != 0) {
    if (!(o->hgo[0] > 0 && o->hgo[1] >= 0 && o->hgo[2] >= 0 && o->hgo[3] >= 0 && o->hgo[3] <= 1.0 / 3.0) ||
        !isfinite(o->hgo[0] + o->hgo[1] + o->hgo[2] + o->hgo[3]))
      return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT,
                      "fe: HGO constants c %g, k1 %g, k2 %g, kappa %g out of range (c > 0; k1, k2 >= 0; 0 <= kappa <= 1/3)",
                      o->hgo[0], o->hgo[1], o->hgo[2], o->hgo[3]);
    m.c = o->hgo[0];
    m.k1 = o->hgo[1];
    m.k2 = o->hgo[2];
    m.kappa = o->hgo[3];
  }
  m.bulk = 1000.0 * m.c; /* MPa, nearly incompressible */
  *out = m;
  return AVM_OK;
}
