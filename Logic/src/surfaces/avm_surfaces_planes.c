/* The wall's cut planes from its rim curves (avm_surfaces.h): centroid and Newell normal of
 * each closed rim, oriented so that the two planes keep the tube between them. */
#include "avm_surfaces_internal.h"

#include <math.h>

#include "avm_vec3.h"

/* Centroid and unit Newell normal of a closed curve of n >= 3 points; 0 when it spans no plane. */
static int rim_plane(size_t n, const double* x, double centre[3], double normal[3]) {
  for (int k = 0; k < 3; ++k) centre[k] = normal[k] = 0;
  for (size_t i = 0; i < n; ++i) {
    const double* a = x + 3 * i;
    const double* b = x + 3 * ((i + 1) % n);
    normal[0] += (a[1] - b[1]) * (a[2] + b[2]);
    normal[1] += (a[2] - b[2]) * (a[0] + b[0]);
    normal[2] += (a[0] - b[0]) * (a[1] + b[1]);
    for (int k = 0; k < 3; ++k) centre[k] += a[k] / (double)n;
  }
  double len = avm_norm3(normal);
  if (!(len > 0) || !isfinite(len)) return 0;
  for (int k = 0; k < 3; ++k) normal[k] /= len; /* a division, as the callers did before this function */
  return isfinite(centre[0]) && isfinite(centre[1]) && isfinite(centre[2]);
}

AvmStatus avm_surfaces_cut_planes_from_rims(AvmContext* ctx, size_t n_inflow, const double* inflow,
                                            size_t n_outflow, const double* outflow, AvmCutPlane planes[2]) {
  if (!inflow || !outflow || !planes)
    return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "rim cut planes: NULL argument");
  double ci[3], ni[3], co[3], no[3];
  if (n_inflow < 3 || !rim_plane(n_inflow, inflow, ci, ni))
    return avm_fail(ctx, AVM_ERR_FORMAT, "inflow rim: the curve (%zu points) spans no plane", n_inflow);
  if (n_outflow < 3 || !rim_plane(n_outflow, outflow, co, no))
    return avm_fail(ctx, AVM_ERR_FORMAT, "outflow rim: the curve (%zu points) spans no plane", n_outflow);
  double dir[3];
  avm_sub3(co, ci, dir);
  double si = avm_dot3(ni, dir), so = avm_dot3(no, dir);
  for (int k = 0; k < 3; ++k) {
    planes[0].point[k] = ci[k];
    planes[0].normal[k] = si >= 0 ? ni[k] : -ni[k]; /* towards the outflow */
    planes[1].point[k] = co[k];
    planes[1].normal[k] = so <= 0 ? no[k] : -no[k]; /* towards the inflow */
  }
  return AVM_OK;
}
