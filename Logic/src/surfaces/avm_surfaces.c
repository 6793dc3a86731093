/* Segmentation -> the four fit surfaces (avm_surfaces.h).
 *
 * Wall: the lumen is what lies inside the wall label between the two cut planes. The wall
 * mask (its largest component, holes such as coronary ostia closed) is the barrier of a
 * flood fill seeded from the leaflets (which lie in the lumen) and from the valve axis.
 * Beyond each cut plane, for a margin, the barrier is the wall's cross-section just inside
 * the plane carried along the plane's normal, so the lumen continues straight past the
 * plane and the surface can be cut there exactly; further out everything is barrier. The
 * lumen's boundary (discrete flying edges) is smoothed, clipped at the planes, its largest
 * piece kept, small holes filled, decimated, and its normals made to point out of the lumen.
 * The valve axis is the normal of the plane through the three leaflets' centroids; where no
 * planes are given, the ends are the last cross-sections (across the axis) in which the wall
 * label closes all the way round, one voxel inside.
 *
 * Leaflets: the largest component of each label, closed by a voxel, blurred, and its
 * iso-surface's mid-surface (avm_surfaces_sheet.c), finished like the wall, with normals
 * facing the outflow.
 */
#define _POSIX_C_SOURCE 200809L /* clock_gettime */
#include "avm_surfaces_internal.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <cjson/cJSON.h>

#include "avm_vec3.h"

#define SECTORS 36
#define LEAFLET_BLUR_VOXELS 0.5
#define LEAFLET_LEVEL 0.15

void avm_surfaces_params_default(AvmSurfacesParams* p) {
  if (!p) return;
  memset(p, 0, sizeof *p);
  p->wall_closing_mm = 3.0;
  p->smoothing_iterations = 20;
  p->smoothing_passband = 0.05;
  p->wall_target_triangles = 40000;
  p->leaflet_target_triangles = 8000;
  p->max_hole_mm = 2.0;
}

static double now_seconds(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static AvmStatus progress(AvmContext* ctx, const AvmSurfacesParams* p, double f, const char* stage) {
  if (p->progress && p->progress(p->progress_user, f, stage))
    return avm_fail(ctx, AVM_ERR_CANCELLED, "surfaces: cancelled at %s", stage);
  return AVM_OK;
}

static size_t n_voxels(const AvmSegmentation* seg) {
  return (size_t)seg->dims[0] * (size_t)seg->dims[1] * (size_t)seg->dims[2];
}

static void voxel_lps(const AvmSegmentation* seg, size_t v, double lps[3]) {
  size_t nx = (size_t)seg->dims[0], ny = (size_t)seg->dims[1];
  double ijk[3] = {(double)(v % nx), (double)((v / nx) % ny), (double)(v / (nx * ny))};
  avm_seg_index_to_lps(seg, ijk, lps);
}

/* Nearest voxel's mask value at an LPS point (0 outside the grid). */
static int mask_at(const AvmSegmentation* seg, const uint8_t* m, const double lps[3]) {
  double ijk[3];
  avm_seg_lps_to_index(seg, lps, ijk);
  long i = lround(ijk[0]), j = lround(ijk[1]), k = lround(ijk[2]);
  if (i < 0 || j < 0 || k < 0 || i >= seg->dims[0] || j >= seg->dims[1] || k >= seg->dims[2]) return 0;
  return m[(size_t)i + (size_t)seg->dims[0] * ((size_t)j + (size_t)seg->dims[1] * (size_t)k)];
}

static void mask_centroid(const AvmSegmentation* seg, const uint8_t* m, double c[3]) {
  double s[3] = {0, 0, 0};
  size_t count = 0, n = n_voxels(seg);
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
static AvmStatus find_ends(AvmContext* ctx, const AvmSegmentation* seg, const uint8_t* wall, const double c[3],
                           const double axis[3], double* lo, double* hi) {
  double u[3], w[3], ref[3] = {1, 0, 0};
  if (fabs(axis[0]) > 0.9) ref[0] = 0, ref[1] = 1;
  avm_cross3(axis, ref, u);
  avm_normalize3(u);
  avm_cross3(axis, u, w);
  double smin[SECTORS], smax[SECTORS];
  for (int s = 0; s < SECTORS; ++s) smin[s] = INFINITY, smax[s] = -INFINITY;
  size_t n = n_voxels(seg);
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
        if (mask_at(seg, wall, q)) {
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
static AvmStatus flood_lumen(AvmContext* ctx, const AvmSegmentation* seg, const uint8_t* wall,
                             const uint8_t* const leaflets[3], const AvmCutPlane planes[2], const double c[3],
                             const double axis[3], uint8_t* lumen, size_t* lumen_voxels) {
  size_t n = n_voxels(seg), nx = (size_t)seg->dims[0], ny = (size_t)seg->dims[1], nz = (size_t)seg->dims[2];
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
      barrier[v] = (uint8_t)mask_at(seg, wall, q);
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

static AvmSurface* to_surface(AvmContext* ctx, const AvmTriMesh* m) {
  return avm_surface_create(ctx, m->n_points, m->xyz, m->n_triangles, m->tri);
}

static void flip(AvmTriMesh* m) {
  for (size_t t = 0; t < m->n_triangles; ++t) {
    int32_t x = m->tri[3 * t + 1];
    m->tri[3 * t + 1] = m->tri[3 * t + 2];
    m->tri[3 * t + 2] = x;
  }
  if (m->normal)
    for (size_t i = 0; i < 3 * m->n_points; ++i) m->normal[i] = -m->normal[i];
}

/* Area-weighted mean of the triangle normals (by winding) dotted with dir. */
static double mean_facing(const AvmTriMesh* m, const double dir[3]) {
  double s = 0;
  for (size_t t = 0; t < m->n_triangles; ++t) {
    const double* a = m->xyz + 3 * m->tri[3 * t];
    const double* b = m->xyz + 3 * m->tri[3 * t + 1];
    const double* c = m->xyz + 3 * m->tri[3 * t + 2];
    double e1[3], e2[3], nrm[3];
    avm_sub3(b, a, e1);
    avm_sub3(c, a, e2);
    avm_cross3(e1, e2, nrm);
    s += avm_dot3(nrm, dir);
  }
  return s;
}

/* Share of triangles whose winding normal points out of the region (sampled just outside). */
static double share_pointing_out(const AvmSegmentation* seg, const uint8_t* region, const AvmTriMesh* m) {
  double smax = fmax(seg->spacing[0], fmax(seg->spacing[1], seg->spacing[2]));
  size_t out = 0, total = 0;
  for (size_t t = 0; t < m->n_triangles; ++t) {
    const double* a = m->xyz + 3 * m->tri[3 * t];
    const double* b = m->xyz + 3 * m->tri[3 * t + 1];
    const double* c = m->xyz + 3 * m->tri[3 * t + 2];
    double e1[3], e2[3], nrm[3], q[3];
    avm_sub3(b, a, e1);
    avm_sub3(c, a, e2);
    avm_cross3(e1, e2, nrm);
    if (avm_normalize3(nrm) <= 0) continue;
    for (int k = 0; k < 3; ++k) q[k] = (a[k] + b[k] + c[k]) / 3.0 + 1.5 * smax * nrm[k];
    ++total;
    out += !mask_at(seg, region, q);
  }
  return total ? (double)out / (double)total : 1.0;
}

static AvmStatus extract_wall(AvmContext* ctx, const AvmSegmentation* seg, const AvmSurfacesParams* p,
                              uint8_t* const masks[4], const double c[3], const double axis[3], AvmSurfacesReport* rep,
                              AvmTriMesh* out) {
  AvmSurfaceReport* r = &rep->structure[AVM_SEG_WALL];
  size_t n = n_voxels(seg);
  AvmStatus st = avm_vtk_mask_close(ctx, masks[0], seg->dims, seg->spacing, p->wall_closing_mm, &r->voxels_filled);
  if (st != AVM_OK) return st;
  AvmCutPlane planes[2];
  int have_lo = 0, have_hi = 0;
  for (int k = 0; k < p->n_planes && k < 2; ++k) {
    AvmCutPlane pl = p->planes[k];
    if (avm_normalize3(pl.normal) <= 0 || !avm_all_finite(pl.point, 3))
      return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "cut plane %d has no valid normal", k + 1);
    /* a plane keeping the +axis side is the inflow end (lower along the axis) */
    if (avm_dot3(pl.normal, axis) >= 0 && !have_lo) planes[0] = pl, have_lo = 1;
    else if (!have_hi) planes[1] = pl, have_hi = 1;
    else planes[0] = pl, have_lo = 1;
  }
  rep->planes_found = 0;
  if (!have_lo || !have_hi) {
    double lo, hi;
    if ((st = find_ends(ctx, seg, masks[0], c, axis, &lo, &hi)) != AVM_OK) return st;
    if (!have_lo) {
      for (int a = 0; a < 3; ++a) planes[0].point[a] = c[a] + lo * axis[a], planes[0].normal[a] = axis[a];
      rep->planes_found++;
    }
    if (!have_hi) {
      for (int a = 0; a < 3; ++a) planes[1].point[a] = c[a] + hi * axis[a], planes[1].normal[a] = -axis[a];
      rep->planes_found++;
    }
  }
  rep->planes[0] = planes[0];
  rep->planes[1] = planes[1];
  if ((st = progress(ctx, p, 0.25, "wall: lumen")) != AVM_OK) return st;
  uint8_t* lumen = (uint8_t*)malloc(n);
  if (!lumen) return avm_fail(ctx, AVM_ERR_NO_MEMORY, "wall: out of memory");
  const uint8_t* leaflets[3] = {masks[1], masks[2], masks[3]};
  size_t lumen_voxels = 0;
  st = flood_lumen(ctx, seg, masks[0], leaflets, planes, c, axis, lumen, &lumen_voxels);
  AvmTriMesh closed;
  memset(&closed, 0, sizeof closed);
  if (st == AVM_OK) st = progress(ctx, p, 0.35, "wall: surface");
  if (st == AVM_OK)
    st = avm_vtk_isosurface(ctx, seg, lumen, NULL, 0.0, p->smoothing_iterations, p->smoothing_passband, &closed);
  if (st == AVM_OK)
    st = avm_vtk_finish_surface(ctx, &closed, planes, 2, p->max_hole_mm, 0, p->smoothing_passband,
                                p->wall_target_triangles, out, r);
  if (st == AVM_OK && share_pointing_out(seg, lumen, out) < 0.5) flip(out);
  avm_trimesh_free(&closed);
  free(lumen);
  if (st != AVM_OK) {
    char msg[AVM_MESSAGE_CAPACITY];
    snprintf(msg, sizeof msg, "%s", avm_context_message(ctx));
    return avm_fail(ctx, avm_context_status(ctx), "wall: %s", msg);
  }
  return AVM_OK;
}

static AvmStatus extract_leaflet(AvmContext* ctx, const AvmSegmentation* seg, const AvmSurfacesParams* p, int s,
                                 uint8_t* mask, const double axis[3], AvmSurfacesReport* rep, AvmTriMesh* out) {
  AvmSurfaceReport* r = &rep->structure[s];
  size_t n = n_voxels(seg);
  double smax = fmax(seg->spacing[0], fmax(seg->spacing[1], seg->spacing[2]));
  AvmStatus st = avm_vtk_mask_close(ctx, mask, seg->dims, seg->spacing, 1.01 * smax, &r->voxels_filled);
  if (st != AVM_OK) return st;
  float* field = (float*)malloc(n * sizeof *field);
  if (!field) return avm_fail(ctx, AVM_ERR_NO_MEMORY, "%s: out of memory", avm_seg_structure_name(s));
  AvmTriMesh closed, sheet;
  memset(&closed, 0, sizeof closed);
  memset(&sheet, 0, sizeof sheet);
  st = avm_vtk_mask_blur(ctx, mask, seg->dims, LEAFLET_BLUR_VOXELS, field);
  if (st == AVM_OK) st = avm_vtk_isosurface(ctx, seg, NULL, field, LEAFLET_LEVEL, 10, 0.1, &closed);
  if (st == AVM_OK)
    st = avm_sheet_midsurface(ctx, seg, field, LEAFLET_LEVEL, &closed, &sheet, &r->thickness_mm, &r->paired_fraction);
  if (st == AVM_OK)
    st = avm_vtk_finish_surface(ctx, &sheet, NULL, 0, p->max_hole_mm, p->smoothing_iterations, p->smoothing_passband,
                                p->leaflet_target_triangles, out, r);
  if (st == AVM_OK && mean_facing(out, axis) < 0) flip(out);
  avm_trimesh_free(&closed);
  avm_trimesh_free(&sheet);
  free(field);
  if (st != AVM_OK) {
    char msg[AVM_MESSAGE_CAPACITY];
    snprintf(msg, sizeof msg, "%s", avm_context_message(ctx));
    return avm_fail(ctx, avm_context_status(ctx), "%s: %s", avm_seg_structure_name(s), msg);
  }
  return AVM_OK;
}

AvmStatus avm_surfaces_extract(AvmContext* ctx, const AvmSegmentation* seg, const AvmSurfacesParams* params,
                               AvmSurface* out[AVM_SEG_STRUCTURE_COUNT], AvmSurfacesReport* report) {
  if (!seg || !out) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "surfaces: NULL argument");
  for (int s = 0; s < AVM_SEG_STRUCTURE_COUNT; ++s) out[s] = NULL;
  AvmSurfacesParams defaults;
  avm_surfaces_params_default(&defaults);
  const AvmSurfacesParams* p = params ? params : &defaults;
  AvmSurfacesReport local;
  AvmSurfacesReport* rep = report ? report : &local;
  memset(rep, 0, sizeof *rep);
  double t0 = now_seconds();
  size_t n = n_voxels(seg);
  uint8_t* masks[4] = {NULL, NULL, NULL, NULL};
  AvmTriMesh meshes[4];
  memset(meshes, 0, sizeof meshes);
  AvmStatus st = AVM_OK;
  for (int s = 0; s < 4 && st == AVM_OK; ++s) {
    masks[s] = (uint8_t*)malloc(n);
    if (!masks[s]) {
      st = avm_fail(ctx, AVM_ERR_NO_MEMORY, "surfaces: out of memory for %zu voxels", n);
      break;
    }
    memcpy(masks[s], seg->mask[s], n);
    rep->structure[s].voxels = seg->count[s];
    st = avm_mask_keep_largest(ctx, masks[s], seg->dims, &rep->structure[s].islands_removed,
                               &rep->structure[s].island_voxels);
  }
  if (st == AVM_OK) st = progress(ctx, p, 0.1, "islands");
  double c[3] = {0, 0, 0}, axis[3] = {0, 0, 1};
  if (st == AVM_OK) {
    double lc[3][3], e1[3], e2[3];
    for (int k = 0; k < 3; ++k) mask_centroid(seg, masks[1 + k], lc[k]);
    avm_sub3(lc[1], lc[0], e1);
    avm_sub3(lc[2], lc[0], e2);
    avm_cross3(e1, e2, axis);
    if (avm_normalize3(axis) <= 1e-6)
      st = avm_fail(ctx, AVM_ERR_FORMAT, "surfaces: the three leaflets' centres are in a line; the valve axis is undefined");
    for (int a = 0; a < 3; ++a) c[a] = (lc[0][a] + lc[1][a] + lc[2][a]) / 3.0;
  }
  if (st == AVM_OK) st = extract_wall(ctx, seg, p, masks, c, axis, rep, &meshes[0]);
  for (int s = 1; s < 4 && st == AVM_OK; ++s) {
    char stage[32];
    snprintf(stage, sizeof stage, "%s", avm_seg_structure_name(s));
    if ((st = progress(ctx, p, 0.4 + 0.18 * (s - 1), stage)) != AVM_OK) break;
    st = extract_leaflet(ctx, seg, p, s, masks[s], axis, rep, &meshes[s]);
  }
  for (int s = 0; s < 4 && st == AVM_OK; ++s)
    if (!(out[s] = to_surface(ctx, &meshes[s]))) st = avm_context_status(ctx);
  if (st != AVM_OK)
    for (int s = 0; s < 4; ++s) {
      avm_surface_destroy(out[s]);
      out[s] = NULL;
    }
  for (int s = 0; s < 4; ++s) {
    avm_trimesh_free(&meshes[s]);
    free(masks[s]);
  }
  rep->seconds = now_seconds() - t0;
  if (st == AVM_OK) st = progress(ctx, p, 1.0, "done");
  return st;
}

char* avm_surfaces_report_json(const AvmSurfacesReport* rep, const AvmSegmentation* seg) {
  cJSON* root = cJSON_CreateObject();
  if (!root) return NULL;
  cJSON* structures = cJSON_AddObjectToObject(root, "structures");
  for (int s = 0; s < AVM_SEG_STRUCTURE_COUNT; ++s) {
    const AvmSurfaceReport* r = &rep->structure[s];
    cJSON* o = cJSON_AddObjectToObject(structures, avm_seg_structure_name(s));
    if (!o) break;
    if (seg) cJSON_AddStringToObject(o, "source", avm_segmentation_source(seg, s));
    cJSON_AddNumberToObject(o, "voxels", (double)r->voxels);
    cJSON_AddNumberToObject(o, "islands_removed", (double)r->islands_removed);
    cJSON_AddNumberToObject(o, "island_voxels", (double)r->island_voxels);
    cJSON_AddNumberToObject(o, "voxels_filled", (double)r->voxels_filled);
    cJSON_AddNumberToObject(o, "surface_holes_filled", (double)r->surface_holes_filled);
    cJSON_AddNumberToObject(o, "pieces_removed", (double)r->pieces_removed);
    cJSON_AddNumberToObject(o, "points", (double)r->points);
    cJSON_AddNumberToObject(o, "triangles", (double)r->triangles);
    cJSON_AddNumberToObject(o, "boundary_loops", (double)r->boundary_loops);
    cJSON_AddNumberToObject(o, "area_mm2", r->area_mm2);
    if (s > 0) {
      cJSON_AddNumberToObject(o, "chord_thickness_mm", r->thickness_mm);
      cJSON_AddNumberToObject(o, "paired_fraction", r->paired_fraction);
    }
  }
  cJSON* planes = cJSON_AddArrayToObject(root, "wall_cut_planes");
  for (int k = 0; k < 2 && planes; ++k) {
    cJSON* o = cJSON_CreateObject();
    cJSON_AddItemToObject(o, "point", cJSON_CreateDoubleArray(rep->planes[k].point, 3));
    cJSON_AddItemToObject(o, "normal", cJSON_CreateDoubleArray(rep->planes[k].normal, 3));
    cJSON_AddItemToArray(planes, o);
  }
  cJSON_AddNumberToObject(root, "planes_found_from_label", rep->planes_found);
  cJSON_AddNumberToObject(root, "seconds", rep->seconds);
  char* text = cJSON_Print(root);
  cJSON_Delete(root);
  return text;
}
