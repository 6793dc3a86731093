/* Synthetic cohort: rasterising a case's clean geometry on an axis-aligned LPS grid, shared by the
 * segmentation mesher and family 2's CT: the wall radius tabulated over (phi, z) and read
 * bilinearly, and each voxel's distance to the nearest leaflet sheet (exact point-to-triangle
 * distances to a fine structured triangulation, stamped per triangle over its bounding box). */
#include "avm_synth_internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "avm_closest_point.h"
#include "avm_internal.h"

void avm_synth_grid_to_valve(const AvmSynthCase* cs, const AvmSynthGrid* g, double A[9], double b[3]) {
  double d[3];
  for (int k = 0; k < 3; ++k) d[k] = g->origin[k] - cs->translation[k];
  for (int row = 0; row < 3; ++row) {
    b[row] = 0;
    for (int k = 0; k < 3; ++k) b[row] += cs->rotation[3 * k + row] * d[k];
    for (int col = 0; col < 3; ++col) A[3 * row + col] = cs->rotation[3 * col + row] * g->spacing[col];
  }
}

AvmStatus avm_synth_wall_table_create(AvmContext* ctx, const AvmSynthGeometry* geom, double z0, double z1, AvmSynthWallTable* t) {
  t->z0 = z0;
  t->z1 = z1;
  t->r = (double*)malloc(sizeof(double) * AVM_SYNTH_TABLE_Z * AVM_SYNTH_TABLE_PHI);
  if (!t->r) return avm_fail(ctx, AVM_ERR_NO_MEMORY, "synth: out of memory for the wall table");
  for (int j = 0; j < AVM_SYNTH_TABLE_Z; ++j)
    for (int i = 0; i < AVM_SYNTH_TABLE_PHI; ++i)
      t->r[j * AVM_SYNTH_TABLE_PHI + i] =
          avm_synth_geom_wall_radius(geom, 2.0 * AVM_PI * i / AVM_SYNTH_TABLE_PHI, z0 + (z1 - z0) * j / (AVM_SYNTH_TABLE_Z - 1));
  return AVM_OK;
}

void avm_synth_wall_table_destroy(AvmSynthWallTable* t) {
  free(t->r);
  t->r = NULL;
}

int avm_synth_grid_box(const AvmSynthGrid* g, const double lo[3], const double hi[3], int32_t i0[3], int32_t i1[3]) {
  int empty = 0;
  for (int d = 0; d < 3; ++d) {
    double f0 = ceil((lo[d] - g->origin[d]) / g->spacing[d]), f1 = floor((hi[d] - g->origin[d]) / g->spacing[d]);
    if (f0 < 0) f0 = 0;
    if (f1 > g->dims[d] - 1) f1 = g->dims[d] - 1;
    empty |= f0 > f1;
    i0[d] = (int32_t)f0;
    i1[d] = (int32_t)f1;
  }
  return !empty;
}

double avm_synth_wall_table_radius(const AvmSynthWallTable* t, double phi, double z) {
  double fz = (z - t->z0) / (t->z1 - t->z0) * (AVM_SYNTH_TABLE_Z - 1);
  if (fz < 0) fz = 0;
  if (fz > AVM_SYNTH_TABLE_Z - 1) fz = AVM_SYNTH_TABLE_Z - 1;
  int jz = (int)fz;
  if (jz >= AVM_SYNTH_TABLE_Z - 1) jz = AVM_SYNTH_TABLE_Z - 2;
  double bz = fz - jz;
  double fp = (phi < 0 ? phi + 2 * AVM_PI : phi) / (2 * AVM_PI) * AVM_SYNTH_TABLE_PHI;
  int ip = (int)fp;
  double ap = fp - ip;
  ip %= AVM_SYNTH_TABLE_PHI;
  int ip1 = (ip + 1) % AVM_SYNTH_TABLE_PHI;
  const double *t0 = t->r + jz * AVM_SYNTH_TABLE_PHI, *t1 = t0 + AVM_SYNTH_TABLE_PHI;
  return (1 - bz) * ((1 - ap) * t0[ip] + ap * t0[ip1]) + bz * ((1 - ap) * t1[ip] + ap * t1[ip1]);
}

AvmStatus avm_synth_leaflet_distances(AvmContext* ctx, const AvmSynthCase* cs, const AvmSynthGeometry* geom,
                                      const AvmSynthGrid* g, double margin, float* dist, uint8_t* which) {
  size_t n = (size_t)g->dims[0] * (size_t)g->dims[1] * (size_t)g->dims[2];
  for (size_t i = 0; i < n; ++i) {
    dist[i] = INFINITY;
    which[i] = 0;
  }
  size_t nx = (size_t)g->dims[0], nxy = nx * (size_t)g->dims[1];
  AvmStatus st = AVM_OK;
  for (int k = 0; st == AVM_OK && k < 3; ++k) {
    double* xyz = NULL;
    int32_t* tris = NULL;
    size_t np = 0, nt = 0;
    st = avm_synth_leaflet_grid(ctx, geom, k, 160, 60, &xyz, &np, &tris, &nt);
    for (size_t i = 0; st == AVM_OK && i < np; ++i) {
      double p[3];
      avm_synth_valve_to_lps(cs, xyz + 3 * i, p);
      memcpy(xyz + 3 * i, p, sizeof p);
    }
    for (size_t t = 0; st == AVM_OK && t < nt; ++t) {
      const double *a = xyz + 3 * tris[3 * t], *b = xyz + 3 * tris[3 * t + 1], *c = xyz + 3 * tris[3 * t + 2];
      int32_t i0[3], i1[3];
      double lo[3], hi[3];
      for (int d = 0; d < 3; ++d) {
        lo[d] = fmin(a[d], fmin(b[d], c[d])) - margin;
        hi[d] = fmax(a[d], fmax(b[d], c[d])) + margin;
      }
      if (!avm_synth_grid_box(g, lo, hi, i0, i1)) continue;
      for (int z = i0[2]; z <= i1[2]; ++z)
        for (int y = i0[1]; y <= i1[1]; ++y)
          for (int x = i0[0]; x <= i1[0]; ++x) {
            double p[3] = {g->origin[0] + x * g->spacing[0], g->origin[1] + y * g->spacing[1], g->origin[2] + z * g->spacing[2]}, q[3];
            avm_closest_point_on_triangle(p, a, b, c, q);
            double d = avm_dist3(p, q);
            size_t idx = (size_t)z * nxy + (size_t)y * nx + (size_t)x;
            if (d < dist[idx]) {
              dist[idx] = (float)d;
              which[idx] = (uint8_t)k;
            }
          }
    }
    free(xyz);
    free(tris);
  }
  return st;
}
