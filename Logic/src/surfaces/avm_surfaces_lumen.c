/* The wall's lumen for avm_surfaces_extract (avm_surfaces.c), and the masks' voxel geometry.
 *
 * The lumen is what lies inside the wall label between the two cut planes. The wall mask (its
 * largest component, holes such as coronary ostia closed) is the barrier of a flood fill seeded
 * from the leaflets (which lie in the lumen) and from the valve axis. Beyond each cut plane, for
 * a margin, the barrier is the wall's cross-section just inside the plane carried along the
 * plane's normal, so the lumen continues straight past the plane and the surface can be cut
 * there exactly; further out everything is barrier. A per-angle table of the wall's radius
 * around the axis bridges gaps in the wall label (coronary ostia). Where no planes are given,
 * the ends are the last cross-sections (across the axis) in which the wall label closes all the
 * way round, one voxel inside.
 */
#include "avm_surfaces_internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "avm_vec3.h"

#define SECTORS 36

size_t avm_seg_n_voxels(const AvmSegmentation* seg) {
  return (size_t)seg->dims[0] * (size_t)seg->dims[1] * (size_t)seg->dims[2];
}

static void voxel_lps(const AvmSegmentation* seg, size_t v, double lps[3]) {
  size_t nx = (size_t)seg->dims[0], ny = (size_t)seg->dims[1];
  double ijk[3] = {(double)(v % nx), (double)((v / nx) % ny), (double)(v / (nx * ny))};
  avm_seg_index_to_lps(seg, ijk, lps);
}

/* Nearest voxel's mask value at an LPS point (0 outside the grid). */
int avm_seg_mask_at(const AvmSegmentation* seg, const uint8_t* m, const double lps[3]) {
  double ijk[3];
  avm_seg_lps_to_index(seg, lps, ijk);
  long i = lround(ijk[0]), j = lround(ijk[1]), k = lround(ijk[2]);
  if (i < 0 || j < 0 || k < 0 || i >= seg->dims[0] || j >= seg->dims[1] || k >= seg->dims[2]) return 0;
  return m[(size_t)i + (size_t)seg->dims[0] * ((size_t)j + (size_t)seg->dims[1] * (size_t)k)];
}

void avm_seg_mask_centroid(const AvmSegmentation* seg, const uint8_t* m, double c[3]) {
  double s[3] = {0, 0, 0};
  size_t count = 0, n = avm_seg_n_voxels(seg);
  for (size_t v = 0; v < n; ++v)
    if (m[v]) {
      double p[3];
      voxel_lps(seg, v, p);
      for (int a = 0; a < 3; ++a) s[a] += p[a];
      ++count;
    }
  for (int a = 0; a < 3; ++a) c[a] = count ? s[a] / (double)count : 0;
}

static double plane_side(const AvmCutPlane* pl, const double p[3]) {
  double d[3];
  avm_sub3(p, pl->point, d);
  return avm_dot3(d, pl->normal);
}

/* The ends of the labelled root along the axis: per sector around the axis the lowest and
 * highest wall voxel; the tube is closed round between the highest low and lowest high. */
AvmStatus avm_lumen_find_ends(AvmContext* ctx, const AvmSegmentation* seg, const uint8_t* wall, const double c[3],
                              const double axis[3], double* lo, double* hi) {
  double u[3], w[3], ref[3] = {1, 0, 0};
  if (fabs(axis[0]) > 0.9) ref[0] = 0, ref[1] = 1;
  avm_cross3(axis, ref, u);
  avm_normalize3(u);
  avm_cross3(axis, u, w);
  double smin[SECTORS], smax[SECTORS];
  for (int s = 0; s < SECTORS; ++s) smin[s] = INFINITY, smax[s] = -INFINITY;
  size_t n = avm_seg_n_voxels(seg);
  for (size_t v = 0; v < n; ++v) {
    if (!wall[v]) continue;
    double p[3], d[3];
    voxel_lps(seg, v, p);
    avm_sub3(p, c, d);
    double h = avm_dot3(d, axis), phi = atan2(avm_dot3(d, w), avm_dot3(d, u));
    int s = (int)floor((phi + AVM_PI) / (2 * AVM_PI) * SECTORS);
    if (s < 0) s = 0;
    if (s >= SECTORS) s = SECTORS - 1;
    if (h < smin[s]) smin[s] = h;
    if (h > smax[s]) smax[s] = h;
  }
  *lo = -INFINITY;
  *hi = INFINITY;
  for (int s = 0; s < SECTORS; ++s) {
    if (!isfinite(smin[s]))
      return avm_fail(ctx, AVM_ERR_FORMAT, "the wall label does not go all the way round the valve axis (sector %d of %d is empty)",
                      s, SECTORS);
    if (smin[s] > *lo) *lo = smin[s];
    if (smax[s] < *hi) *hi = smax[s];
  }
  double inset = fmax(seg->spacing[0], fmax(seg->spacing[1], seg->spacing[2]));
  *lo += inset;
  *hi -= inset;
  if (!(*hi - *lo > 2.0))
    return avm_fail(ctx, AVM_ERR_FORMAT, "the wall label is closed round the axis over %.2f mm only", *hi - *lo);
  return AVM_OK;
}

/* The lumen's radius around the axis per (angle, height): the first wall voxel met going out
 * from the axis. Where the wall has a hole (a coronary ostium) the ray runs on far beyond its
 * neighbours; such bins take the radius interpolated round the axis from the nearest good
 * bins, so that the lumen, star-shaped about the axis as a root's is, cannot leak. */
#define RT_PHI 720
#define HOLE_JUMP_MM 1.0  /* a ray this much beyond its neighbourhood's median passed through a hole */
#define HOLE_WIDEN_BINS 4 /* 2 degrees */
typedef struct RadialTable {
  double c[3], axis[3], u[3], w[3];
  double h0, dh, r_max, pad;
  int nh;
  double* radius; /* nh x RT_PHI */
} RadialTable;

static int cmp_dbl(const void* a, const void* b) {
  double x = *(const double*)a, y = *(const double*)b;
  return (x > y) - (x < y);
}

static AvmStatus radial_table(AvmContext* ctx, const AvmSegmentation* seg, const uint8_t* wall,
                              const AvmCutPlane planes[2], const double c[3], const double axis[3], double margin,
                              RadialTable* rt) {
  memset(rt, 0, sizeof *rt);
  double smin = fmin(seg->spacing[0], fmin(seg->spacing[1], seg->spacing[2]));
  double smax = fmax(seg->spacing[0], fmax(seg->spacing[1], seg->spacing[2]));
  memcpy(rt->c, c, sizeof rt->c);
  memcpy(rt->axis, axis, sizeof rt->axis);
  double ref[3] = {1, 0, 0};
  if (fabs(axis[0]) > 0.9) ref[0] = 0, ref[1] = 1;
  avm_cross3(axis, ref, rt->u);
  avm_normalize3(rt->u);
  avm_cross3(axis, rt->u, rt->w);
  /* heights: the planes' points along the axis, widened by the margin and the planes' tilt */
  double h_lo = INFINITY, h_hi = -INFINITY;
  for (int k = 0; k < 2; ++k) {
    double d[3];
    avm_sub3(planes[k].point, c, d);
    double h = avm_dot3(d, axis);
    h_lo = fmin(h_lo, h);
    h_hi = fmax(h_hi, h);
  }
  double bounds = 0; /* the volume's half diagonal: how far a ray may go */
  for (int a = 0; a < 3; ++a) bounds += pow(seg->dims[a] * seg->spacing[a], 2);
  rt->r_max = 0.5 * sqrt(bounds);
  rt->pad = 0.5 * smax;
  h_lo -= margin + 0.5 * rt->r_max;
  h_hi += margin + 0.5 * rt->r_max;
  rt->dh = 0.5 * smin;
  rt->h0 = h_lo;
  rt->nh = (int)ceil((h_hi - h_lo) / rt->dh) + 1;
  if (rt->nh > 4000) rt->nh = 4000, rt->dh = (h_hi - h_lo) / 3999.0;
  rt->radius = (double*)malloc((size_t)rt->nh * RT_PHI * sizeof(double));
  if (!rt->radius) return avm_fail(ctx, AVM_ERR_NO_MEMORY, "out of memory for the lumen radius table");
  const double step = 0.25 * smin;
  for (int ih = 0; ih < rt->nh; ++ih) {
    double h = rt->h0 + ih * rt->dh;
    double* row = rt->radius + (size_t)ih * RT_PHI;
    for (int ip = 0; ip < RT_PHI; ++ip) {
      double phi = 2 * AVM_PI * ip / RT_PHI, dir[3];
      for (int a = 0; a < 3; ++a) dir[a] = cos(phi) * rt->u[a] + sin(phi) * rt->w[a];
      row[ip] = INFINITY;
      for (double r = 0; r <= rt->r_max; r += step) {
        double q[3] = {c[0] + h * axis[0] + r * dir[0], c[1] + h * axis[1] + r * dir[1], c[2] + h * axis[2] + r * dir[2]};
        if (avm_seg_mask_at(seg, wall, q)) {
          row[ip] = r;
          break;
        }
      }
    }
    /* bins far beyond the median of their neighbourhood are holes: interpolate round the axis */
    double* good = (double*)malloc(RT_PHI * sizeof(double));
    unsigned char* hole = (unsigned char*)calloc(RT_PHI, 1);
    if (!good || !hole) {
      free(good);
      free(hole);
      free(rt->radius);
      rt->radius = NULL;
      return avm_fail(ctx, AVM_ERR_NO_MEMORY, "out of memory for the lumen radius table");
    }
    int n_good = 0;
    for (int ip = 0; ip < RT_PHI; ++ip) {
      double win[61];
      int m = 0;
      for (int k = -30; k <= 30; ++k) {
        double x = row[(ip + k + RT_PHI) % RT_PHI];
        if (isfinite(x)) win[m++] = x;
      }
      double med = INFINITY;
      if (m > 10) {
        qsort(win, (size_t)m, sizeof *win, cmp_dbl);
        med = win[m / 2];
      }
      hole[ip] = !isfinite(row[ip]) || !isfinite(med) || row[ip] > med + HOLE_JUMP_MM;
    }
    /* a ray grazing the hole's edge meets the wall obliquely, farther out: widen the holes */
    for (int pass = 0; pass < HOLE_WIDEN_BINS; ++pass) {
      unsigned char prev = hole[RT_PHI - 1], first = hole[0];
      for (int ip = 0; ip < RT_PHI; ++ip) {
        unsigned char here = hole[ip], next = ip + 1 < RT_PHI ? hole[ip + 1] : first;
        if (!here && (prev == 1 || next == 1)) hole[ip] = 2;
        prev = here;
      }
      for (int ip = 0; ip < RT_PHI; ++ip) hole[ip] = hole[ip] ? 1 : 0;
    }
    for (int ip = 0; ip < RT_PHI; ++ip) n_good += !hole[ip];
    if (n_good == 0) {
      for (int ip = 0; ip < RT_PHI; ++ip) row[ip] = INFINITY; /* no wall at this height: no limit */
    } else if (n_good < RT_PHI) {
      for (int ip = 0; ip < RT_PHI; ++ip) good[ip] = row[ip];
      for (int ip = 0; ip < RT_PHI; ++ip) {
        if (!hole[ip]) continue;
        int a = 1, b = 1;
        while (hole[(ip - a + RT_PHI) % RT_PHI]) ++a;
        while (hole[(ip + b) % RT_PHI]) ++b;
        double ra = good[(ip - a + RT_PHI) % RT_PHI], rb = good[(ip + b) % RT_PHI];
        row[ip] = ra + (rb - ra) * (double)a / (double)(a + b);
      }
    }
    free(good);
    free(hole);
  }
  return AVM_OK;
}

/* Whether p lies beyond the lumen radius of its (angle, height) bin. */
static int beyond_radius(const RadialTable* rt, const double p[3]) {
  double d[3];
  avm_sub3(p, rt->c, d);
  double h = avm_dot3(d, rt->axis), x = avm_dot3(d, rt->u), y = avm_dot3(d, rt->w);
  int ih = (int)lround((h - rt->h0) / rt->dh);
  if (ih < 0 || ih >= rt->nh) return 0;
  double phi = atan2(y, x);
  if (phi < 0) phi += 2 * AVM_PI;
  int ip = (int)lround(phi / (2 * AVM_PI) * RT_PHI) % RT_PHI;
  return sqrt(x * x + y * y) > rt->radius[(size_t)ih * RT_PHI + ip] + rt->pad;
}

/* 6-connected flood through voxels that are not barrier, from the stack's voxels (marked). */
static void flood(const AvmSegmentation* seg, const uint8_t* barrier, uint8_t* region, size_t* stack, size_t top) {
  size_t nx = (size_t)seg->dims[0], ny = (size_t)seg->dims[1], nz = (size_t)seg->dims[2];
  while (top) {
    size_t v = stack[--top];
    size_t i = v % nx, j = (v / nx) % ny, k = v / (nx * ny);
    size_t nb[6];
    int m = 0;
    if (i > 0) nb[m++] = v - 1;
    if (i + 1 < nx) nb[m++] = v + 1;
    if (j > 0) nb[m++] = v - nx;
    if (j + 1 < ny) nb[m++] = v + nx;
    if (k > 0) nb[m++] = v - nx * ny;
    if (k + 1 < nz) nb[m++] = v + nx * ny;
    for (int q = 0; q < m; ++q)
      if (!barrier[nb[q]] && !region[nb[q]]) {
        region[nb[q]] = 1;
        stack[top++] = nb[q];
      }
  }
}

/* The lumen between the planes (see the file comment). */
AvmStatus avm_lumen_flood(AvmContext* ctx, const AvmSegmentation* seg, const uint8_t* wall,
                          const uint8_t* const leaflets[3], const AvmCutPlane planes[2], const double c[3],
                          const double axis[3], uint8_t* lumen, size_t* lumen_voxels) {
  size_t n = avm_seg_n_voxels(seg), nx = (size_t)seg->dims[0], ny = (size_t)seg->dims[1], nz = (size_t)seg->dims[2];
  double smax = fmax(seg->spacing[0], fmax(seg->spacing[1], seg->spacing[2]));
  /* Within band of a plane, on either side, the barrier is the wall's cross-section at depth band: the
   * label may end ragged at the plane (the inflow rim is where it starts), and the lumen must not leak
   * through that rim. Beyond margin everything is barrier. */
  double margin = 3.0 * smax, band = 1.5 * smax;
  uint8_t* barrier = (uint8_t*)malloc(n);
  uint8_t* seeds = (uint8_t*)calloc(n, 1);
  size_t* stack = (size_t*)malloc(n * sizeof *stack);
  if (!barrier || !stack || !seeds) {
    free(barrier);
    free(stack);
    free(seeds);
    return avm_fail(ctx, AVM_ERR_NO_MEMORY, "out of memory for the lumen");
  }
  RadialTable rt;
  AvmStatus st = radial_table(ctx, seg, wall, planes, c, axis, margin, &rt);
  if (st != AVM_OK) {
    free(barrier);
    free(stack);
    free(seeds);
    return st;
  }
  for (size_t v = 0; v < n; ++v) {
    double p[3];
    voxel_lps(seg, v, p);
    double s0 = plane_side(&planes[0], p), s1 = plane_side(&planes[1], p);
    if (beyond_radius(&rt, p)) barrier[v] = 1;
    else if (s0 < -margin || s1 < -margin || (s0 < 0 && s1 < 0)) barrier[v] = 1;
    else if (s0 >= band && s1 >= band) barrier[v] = wall[v];
    else {
      const AvmCutPlane* pl = s0 < s1 ? &planes[0] : &planes[1];
      double s = s0 < s1 ? s0 : s1, q[3];
      for (int a = 0; a < 3; ++a) q[a] = p[a] + (band - s) * pl->normal[a];
      barrier[v] = (uint8_t)avm_seg_mask_at(seg, wall, q);
    }
  }
  memset(lumen, 0, n);
  size_t top = 0;
  for (int k = 0; k < 3; ++k)
    for (size_t v = 0; v < n; ++v)
      if (leaflets[k][v] && !barrier[v] && !lumen[v]) {
        double p[3];
        voxel_lps(seg, v, p);
        if (plane_side(&planes[0], p) < 0 || plane_side(&planes[1], p) < 0) continue;
        lumen[v] = seeds[v] = 1;
        stack[top++] = v;
      }
  { /* the axis between the planes */
    double step = 0.5 * smax;
    for (double t = -200; t <= 200; t += step) {
      double p[3] = {c[0] + t * axis[0], c[1] + t * axis[1], c[2] + t * axis[2]}, ijk[3];
      if (plane_side(&planes[0], p) < 0 || plane_side(&planes[1], p) < 0) continue;
      avm_seg_lps_to_index(seg, p, ijk);
      long i = lround(ijk[0]), j = lround(ijk[1]), k = lround(ijk[2]);
      if (i < 0 || j < 0 || k < 0 || i >= (long)nx || j >= (long)ny || k >= (long)nz) continue;
      size_t v = (size_t)i + nx * ((size_t)j + ny * (size_t)k);
      if (!barrier[v] && !lumen[v]) {
        lumen[v] = seeds[v] = 1;
        stack[top++] = v;
      }
    }
  }
  if (!top) {
    free(barrier);
    free(stack);
    free(seeds);
    return avm_fail(ctx, AVM_ERR_FORMAT, "no lumen between the cut planes (the leaflets and the axis lie in the wall label)");
  }
  flood(seg, barrier, lumen, stack, top);
  free(barrier);
  free(stack);
  free(seeds);
  free(rt.radius);
  size_t count = 0, border_voxel = 0;
  int touches_border = 0;
  for (size_t v = 0; v < n; ++v) {
    if (!lumen[v]) continue;
    ++count;
    size_t i = v % nx, j = (v / nx) % ny, k = v / (nx * ny);
    if (!touches_border && (i == 0 || j == 0 || k == 0 || i == nx - 1 || j == ny - 1 || k == nz - 1)) {
      border_voxel = v;
      touches_border = 1;
    }
  }
  *lumen_voxels = count;
  if (touches_border) {
    double p[3];
    voxel_lps(seg, border_voxel, p);
    return avm_fail(ctx, AVM_ERR_FORMAT,
                    "the lumen leaks out of the wall label to the edge of the volume (at LPS %.1f, %.1f, %.1f): the "
                    "wall has a gap wider than the closing fills, or a cut plane lies outside the wall (raise the "
                    "closing radius, move the plane or mend the label)",
                    p[0], p[1], p[2]);
  }
  return AVM_OK;
}
