/* Synthetic cohort: the segmentation-style mesher. The case's clean geometry is rasterised into a
 * label map on an axis-aligned LPS grid (voxels 0.3..0.6 mm): 1 the lumen (inside the wall,
 * 3 mm past each rim), 2 + k leaflet k as a slab of max(thickness, 1.5 voxels) around its sheet
 * (a voxel takes the nearest leaflet, so touching leaflets share the space between them), inside
 * the lumen. Then, as a segmentation pipeline does (VTK, avm_synth_segmesh_vtk.cxx):
 *   wall     flying edges of labels 1..4 (the lumen boundary), windowed-sinc smoothing, cut open
 *            at its two rim planes, the largest piece, decimation;
 *   leaflet  flying edges of its label: a closed two-sided slab, smoothed. The open mid-surface
 *            is made from it: a ray from each slab triangle inwards along its normal measures
 *            the slab's thickness there; triangles whose ray is longer than twice the slab or
 *            meets the other side obliquely (the rounded rim, where the ray runs along the
 *            sheet) are dropped; of the rest, the side facing the aorta is kept (told apart by
 *            the sign of the exact sheet's normal at the nearest point: which way the aorta lies
 *            is what the generator, like a segmentation's user, knows; no position comes from
 *            it) and every vertex moved back half the thickness its own ray measured; small
 *            holes filled, smoothed, decimated. Its boundary falls short of the leaflet's by
 *            about the slab's rounding (truth.json: sheet_uncovered_max).
 * Every surface is then repaired into an open manifold sheet (edges on more than two triangles and
 * pinched vertices cut away, the largest piece kept) and oriented as the fit expects (wall normals
 * outward, leaflet normals towards the aorta). The mesher's settings are drawn per case from the
 * mesher stream; the triangle total is options->target_triangles x 0.05..2 (log-uniform),
 * clamped to 5k..200k. */
#include "avm_synth_component.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "avm_bvh.h"
#include "avm_internal.h"

#define RIM_PAD 3.0 /* mm of lumen past each rim, so the isosurface crosses the rim planes */

/* The VTK steps (avm_synth_segmesh_vtk.cxx). */
AvmStatus avm_synth_vtk_isosurface(AvmContext* ctx, const uint8_t* mask, const int32_t dims[3], const double origin[3],
                                   const double spacing[3], int iterations, double passband, const char* what,
                                   AvmSurface** out);
AvmStatus avm_synth_vtk_clip(AvmContext* ctx, const AvmSurface* in, const double point[3], const double normal[3],
                             const char* what, AvmSurface** out);
AvmStatus avm_synth_vtk_decimate(AvmContext* ctx, const AvmSurface* in, long target, int pro, const char* what,
                                 AvmSurface** out);
AvmStatus avm_synth_vtk_smooth_sheet(AvmContext* ctx, const AvmSurface* in, int iterations, double passband,
                                     double hole_size, const char* what, AvmSurface** out);
AvmStatus avm_synth_vtk_ray_distances(AvmContext* ctx, const AvmSurface* s, size_t n, const double* origins,
                                      const double* dirs, const int32_t* skip_cell, double max_length, double* out,
                                      int32_t* hit_cell);

/* ================================================================== settings */

void avm_synth_segmesh_settings(const AvmSynthCase* cs, const AvmSynthOptions* o, AvmSynthSegmeshSettings* p) {
  AvmRng rng;
  avm_rng_init(&rng, cs->seed, (uint64_t)cs->case_index, AVM_STREAM_MESHER);
  p->voxel_mm = avm_rng_range(&rng, 0.3, 0.6);
  p->smoothing_iterations = avm_rng_int(&rng, 10, 30);
  p->passband = exp(avm_rng_range(&rng, log(0.02), log(0.15)));
  p->decimate_pro = avm_rng_uniform(&rng) < 0.5;
  double f = exp(avm_rng_range(&rng, log(0.05), log(2.0)));
  double total = o->target_triangles * f;
  p->total_triangles = (long)floor(fmin(200000.0, fmax(5000.0, total)) + 0.5);
}

/* ================================================================== the label map */

typedef struct Raster {
  int32_t dims[3];
  double origin[3], spacing[3];
  uint8_t* labels;
} Raster;

static void valve_axis(const AvmSynthCase* cs, double axis[3]) {
  for (int i = 0; i < 3; ++i) axis[i] = cs->rotation[3 * i + 2];
}

/* Axis-aligned LPS box of the wall (RIM_PAD past its rims) plus 2 mm, at the mesher's voxel size. */
static AvmStatus raster_grid(AvmContext* ctx, const AvmSynthModel* m, double voxel, Raster* r) {
  const AvmSynthGeometry* g = &m->geom;
  double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
  for (int i = 0; i < 72; ++i)
    for (int j = 0; j <= 40; ++j) {
      double phi = 2.0 * AVM_PI * i / 72, z = g->wall_z0 - RIM_PAD + (g->wall_z1 - g->wall_z0 + 2 * RIM_PAD) * j / 40;
      double rad = avm_synth_geom_wall_radius(g, phi, z) + 1.0, v[3] = {rad * cos(phi), rad * sin(phi), z}, p[3];
      avm_synth_valve_to_lps(&m->cs, v, p);
      for (int d = 0; d < 3; ++d) {
        lo[d] = fmin(lo[d], p[d]);
        hi[d] = fmax(hi[d], p[d]);
      }
    }
  for (int d = 0; d < 3; ++d) {
    r->origin[d] = lo[d] - 2.0;
    r->spacing[d] = voxel;
    r->dims[d] = (int32_t)ceil((hi[d] - lo[d] + 4.0) / voxel) + 1;
  }
  size_t n = (size_t)r->dims[0] * (size_t)r->dims[1] * (size_t)r->dims[2];
  if (n > (size_t)60000000)
    return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "synth (segmentation mesher): %zu voxels is too many", n);
  r->labels = (uint8_t*)calloc(n, 1);
  return r->labels ? AVM_OK : avm_fail(ctx, AVM_ERR_NO_MEMORY, "synth (segmentation mesher): out of memory for %zu voxels", n);
}

/* Lumen: every voxel within RIM_PAD of the wall's z range and inside the wall. */
static AvmStatus raster_lumen(AvmContext* ctx, const AvmSynthModel* m, Raster* r) {
  const AvmSynthGeometry* g = &m->geom;
  AvmSynthWallTable table;
  AvmStatus st = avm_synth_wall_table_create(ctx, g, g->wall_z0 - RIM_PAD, g->wall_z1 + RIM_PAD, &table);
  if (st != AVM_OK) return st;
  AvmSynthGrid grid;
  memcpy(grid.dims, r->dims, sizeof grid.dims);
  memcpy(grid.origin, r->origin, sizeof grid.origin);
  memcpy(grid.spacing, r->spacing, sizeof grid.spacing);
  double A[9], b[3];
  avm_synth_grid_to_valve(&m->cs, &grid, A, b);
  size_t idx = 0;
  for (int k = 0; k < r->dims[2]; ++k)
    for (int j = 0; j < r->dims[1]; ++j) {
      double v[3];
      for (int row = 0; row < 3; ++row) v[row] = A[3 * row + 1] * j + A[3 * row + 2] * k + b[row];
      for (int i = 0; i < r->dims[0]; ++i, ++idx) {
        if (v[2] >= table.z0 && v[2] <= table.z1) {
          double rw = avm_synth_wall_table_radius(&table, atan2(v[1], v[0]), v[2]);
          if (v[0] * v[0] + v[1] * v[1] < rw * rw) r->labels[idx] = 1;
        }
        for (int row = 0; row < 3; ++row) v[row] += A[3 * row];
      }
    }
  avm_synth_wall_table_destroy(&table);
  return AVM_OK;
}

/* Leaflet slabs: each lumen voxel within half_thickness of a leaflet sheet takes the nearest one. */
static AvmStatus raster_leaflets(AvmContext* ctx, const AvmSynthModel* m, Raster* r, double half_thickness) {
  size_t n = (size_t)r->dims[0] * (size_t)r->dims[1] * (size_t)r->dims[2];
  float* dist = (float*)malloc(sizeof(float) * n);
  uint8_t* which = (uint8_t*)calloc(n, 1);
  AvmStatus st = (dist && which) ? AVM_OK : avm_fail(ctx, AVM_ERR_NO_MEMORY, "synth (segmentation mesher): out of memory");
  AvmSynthGrid grid;
  memcpy(grid.dims, r->dims, sizeof grid.dims);
  memcpy(grid.origin, r->origin, sizeof grid.origin);
  memcpy(grid.spacing, r->spacing, sizeof grid.spacing);
  if (st == AVM_OK) st = avm_synth_leaflet_distances(ctx, &m->cs, &m->geom, &grid, half_thickness + r->spacing[0], dist, which);
  for (size_t i = 0; st == AVM_OK && i < n; ++i)
    if (r->labels[i] && dist[i] <= half_thickness) r->labels[i] = (uint8_t)(2 + which[i]);
  free(dist);
  free(which);
  return st;
}

/* ================================================================== the leaflet mid-surface */


/* Leaflet k's exact sheet in LPS (a fine structured triangulation), its BVH and its triangles'
 * unit normals, which point towards the aorta (X_s x X_t). */
typedef struct ExactSheet {
  double* xyz;
  int32_t* tris;
  size_t np, nt;
  double* normals;
  AvmBvh* bvh;
} ExactSheet;

static void exact_sheet_free(ExactSheet* e) {
  avm_bvh_destroy(e->bvh);
  free(e->xyz);
  free(e->tris);
  free(e->normals);
  memset(e, 0, sizeof *e);
}

static AvmStatus exact_sheet(AvmContext* ctx, const AvmSynthModel* m, int k, ExactSheet* e) {
  memset(e, 0, sizeof *e);
  AvmStatus st = avm_synth_leaflet_grid(ctx, &m->geom, k, 200, 80, &e->xyz, &e->np, &e->tris, &e->nt);
  if (st != AVM_OK) return st;
  for (size_t i = 0; i < e->np; ++i) {
    double p[3];
    avm_synth_valve_to_lps(&m->cs, e->xyz + 3 * i, p);
    memcpy(e->xyz + 3 * i, p, sizeof p);
  }
  e->normals = (double*)malloc(sizeof(double) * 3 * (e->nt ? e->nt : 1));
  if (e->normals) e->bvh = avm_bvh_build(ctx, e->xyz, e->np, e->tris, e->nt);
  if (!e->normals || !e->bvh) {
    exact_sheet_free(e);
    return avm_context_status(ctx) != AVM_OK ? avm_context_status(ctx) : avm_fail(ctx, AVM_ERR_NO_MEMORY, "synth: out of memory");
  }
  for (size_t i = 0; i < e->nt; ++i) {
    double u[3], v[3];
    avm_sub3(e->xyz + 3 * e->tris[3 * i + 1], e->xyz + 3 * e->tris[3 * i], u);
    avm_sub3(e->xyz + 3 * e->tris[3 * i + 2], e->xyz + 3 * e->tris[3 * i], v);
    avm_cross3(u, v, e->normals + 3 * i);
    avm_normalize3(e->normals + 3 * i);
  }
  return AVM_OK;
}

/* Area-weighted vertex normals (unit; the triangles' orientation). */
static double* vertex_normals(const AvmSurface* s) {
  size_t np = avm_surface_point_count(s), nt = avm_surface_triangle_count(s);
  const double* x = avm_surface_points(s);
  const int32_t* t = avm_surface_triangles(s);
  double* n = (double*)calloc(3 * np, sizeof(double));
  if (!n) return NULL;
  for (size_t i = 0; i < nt; ++i) {
    double u[3], v[3], c[3];
    avm_sub3(x + 3 * t[3 * i + 1], x + 3 * t[3 * i], u);
    avm_sub3(x + 3 * t[3 * i + 2], x + 3 * t[3 * i], v);
    avm_cross3(u, v, c);
    for (int k = 0; k < 3; ++k) avm_add3(n + 3 * t[3 * i + k], c, n + 3 * t[3 * i + k]);
  }
  for (size_t i = 0; i < np; ++i) avm_normalize3(n + 3 * i);
  return n;
}

/* The aorta side of a closed outward slab, moved back half the local thickness (see the top). */
static AvmStatus mid_surface(AvmContext* ctx, const AvmSurface* slab, const ExactSheet* exact, double thickness,
                             AvmSurface** out) {
  *out = NULL;
  size_t np = avm_surface_point_count(slab), nt = avm_surface_triangle_count(slab);
  const double* x = avm_surface_points(slab);
  const int32_t* t = avm_surface_triangles(slab);
  size_t nq = nt > np ? nt : np;
  double* origins = (double*)malloc(sizeof(double) * 3 * nq);
  double* dirs = (double*)malloc(sizeof(double) * 3 * nq);
  double* dist = (double*)malloc(sizeof(double) * nq);
  int32_t* skip = (int32_t*)malloc(sizeof(int32_t) * nt);
  int32_t* hit = (int32_t*)malloc(sizeof(int32_t) * nt);
  double* cell_normal = (double*)malloc(sizeof(double) * 3 * nt);
  unsigned char* keep = (unsigned char*)calloc(nt, 1);
  double* vn = vertex_normals(slab);
  double* moved = (double*)malloc(sizeof(double) * 3 * np);
  AvmStatus st = AVM_OK;
  if (!origins || !dirs || !dist || !skip || !hit || !cell_normal || !keep || !vn || !moved) {
    st = avm_fail(ctx, AVM_ERR_NO_MEMORY, "synth (segmentation mesher): out of memory");
    goto done;
  }
  const double limit = 2.0 * thickness, reach = 4.0 * thickness + 2.0;
  /* 1. the slab's thickness under each triangle */
  for (size_t i = 0; i < nt; ++i) {
    double u[3], v[3], *n = cell_normal + 3 * i;
    const double *a = x + 3 * t[3 * i], *b = x + 3 * t[3 * i + 1], *c = x + 3 * t[3 * i + 2];
    avm_sub3(b, a, u);
    avm_sub3(c, a, v);
    avm_cross3(u, v, n);
    avm_normalize3(n);
    for (int d = 0; d < 3; ++d) {
      origins[3 * i + d] = (a[d] + b[d] + c[d]) / 3.0 - 1e-4 * n[d];
      dirs[3 * i + d] = -n[d];
    }
    skip[i] = (int32_t)i;
  }
  st = avm_synth_vtk_ray_distances(ctx, slab, nt, origins, dirs, skip, reach, dist, hit);
  if (st != AVM_OK) goto done;
  /* a sheet triangle's ray crosses the slab to the other side, whose normal is nearly opposite
   * (within 37 degrees); on the rounded rim the ray runs obliquely or along the sheet */
  for (size_t i = 0; i < nt; ++i) keep[i] = dist[i] <= limit && hit[i] >= 0 && avm_dot3(dirs + 3 * i, cell_normal + 3 * hit[i]) >= 0.8;
  /* 2. the side facing the aorta: the triangles whose normal is within 60 degrees of the exact
   * sheet's aortic normal at the nearest sheet point (only the sign of the side is taken from the
   * generator: what a segmentation's user knows, which way the aorta lies; every position below
   * comes from the slab) */
  for (size_t i = 0; i < nt; ++i) {
    if (!keep[i]) continue;
    size_t tri = 0;
    double c[3];
    for (int d = 0; d < 3; ++d) c[d] = origins[3 * i + d] + 1e-4 * cell_normal[3 * i + d];
    avm_bvh_closest(exact->bvh, c, NULL, &tri);
    keep[i] = avm_dot3(cell_normal + 3 * i, exact->normals + 3 * tri) > 0.5;
  }
  /* 3. each vertex back along its normal by half the thickness its own ray measures */
  for (size_t i = 0; i < np; ++i)
    for (int d = 0; d < 3; ++d) {
      origins[3 * i + d] = x[3 * i + d] - 1e-4 * vn[3 * i + d];
      dirs[3 * i + d] = -vn[3 * i + d];
    }
  st = avm_synth_vtk_ray_distances(ctx, slab, np, origins, dirs, NULL, reach, dist, NULL);
  if (st != AVM_OK) goto done;
  for (size_t i = 0; i < np; ++i) {
    double h = dist[i] <= limit ? 0.5 * dist[i] : 0.5 * thickness; /* a rim vertex: the nominal half */
    for (int d = 0; d < 3; ++d) moved[3 * i + d] = x[3 * i + d] - h * vn[3 * i + d];
  }
  {
    AvmSurface* shifted = avm_surface_create(ctx, np, moved, nt, t);
    if (!shifted) {
      st = avm_context_status(ctx) != AVM_OK ? avm_context_status(ctx) : AVM_ERR_NO_MEMORY;
      goto done;
    }
    *out = avm_synth_sheet_subset(ctx, shifted, keep);
    avm_surface_destroy(shifted);
    if (!*out) st = avm_context_status(ctx) != AVM_OK ? avm_context_status(ctx) : AVM_ERR_INTERNAL;
  }
done:
  free(origins);
  free(dirs);
  free(dist);
  free(skip);
  free(hit);
  free(cell_normal);
  free(keep);
  free(vn);
  free(moved);
  return st;
}

/* ================================================================== errors against the exact geometry */

static int cmp_double(const void* a, const void* b) {
  double x = *(const double*)a, y = *(const double*)b;
  return x < y ? -1 : (x > y);
}

/* Mid-surface vertices -> exact sheet (mean, 95th percentile, max) and exact sheet -> mid-surface
 * (max: where the sheet's boundary falls short of the leaflet's). */
static AvmStatus sheet_errors(AvmContext* ctx, const ExactSheet* e, int k, const AvmSurface* sheet, AvmSynthSegmeshReport* rep) {
  size_t nv = avm_surface_point_count(sheet);
  AvmBvh* mesh = avm_bvh_build(ctx, avm_surface_points(sheet), nv, avm_surface_triangles(sheet), avm_surface_triangle_count(sheet));
  double* d = (double*)malloc(sizeof(double) * (nv ? nv : 1));
  AvmStatus st = AVM_OK;
  if (!mesh || !d) {
    st = avm_context_status(ctx) != AVM_OK ? avm_context_status(ctx) : avm_fail(ctx, AVM_ERR_NO_MEMORY, "synth: out of memory");
  } else {
    double sum = 0;
    for (size_t i = 0; i < nv; ++i) sum += d[i] = avm_bvh_closest(e->bvh, avm_surface_points(sheet) + 3 * i, NULL, NULL);
    qsort(d, nv, sizeof *d, cmp_double);
    rep->sheet_mean_mm[k] = sum / (double)nv;
    rep->sheet_p95_mm[k] = d[(size_t)floor(0.95 * (double)(nv - 1))];
    rep->sheet_max_mm[k] = d[nv - 1];
    double uncovered = 0;
    for (size_t i = 0; i < e->np; ++i) uncovered = fmax(uncovered, avm_bvh_closest(mesh, e->xyz + 3 * i, NULL, NULL));
    rep->sheet_uncovered_max_mm[k] = uncovered;
  }
  free(d);
  avm_bvh_destroy(mesh);
  return st;
}

/* Wall vertices -> exact wall along the radius in the valve frame (an upper bound of the distance). */
static void wall_errors(const AvmSynthModel* m, const AvmSurface* wall, AvmSynthSegmeshReport* rep) {
  const double* x = avm_surface_points(wall);
  size_t n = avm_surface_point_count(wall);
  double sum = 0, worst = 0;
  for (size_t i = 0; i < n; ++i) {
    double v[3];
    avm_synth_lps_to_valve(&m->cs, x + 3 * i, v);
    double e = fabs(hypot(v[0], v[1]) - avm_synth_geom_wall_radius(&m->geom, atan2(v[1], v[0]), v[2]));
    sum += e;
    worst = fmax(worst, e);
  }
  rep->wall_mean_mm = n ? sum / (double)n : 0;
  rep->wall_max_mm = worst;
}

/* ================================================================== the pipeline */

static double leaflet_thickness(const AvmSynthCase* cs) {
  return cs->family == 2 ? cs->shape2.leaflet_thickness : cs->shape.leaflet_thickness;
}

AvmStatus avm_synth_segmesh_surfaces(AvmContext* ctx, const AvmSynthModel* m, const AvmSynthOptions* o,
                                     AvmSurface* out[AVM_COMPONENT_COUNT], AvmSynthSegmeshReport* report) {
  for (int k = 0; k < AVM_COMPONENT_COUNT; ++k) out[k] = NULL;
  AvmSynthSegmeshReport rep;
  memset(&rep, 0, sizeof rep);
  rep.valid = 1;
  avm_synth_segmesh_settings(&m->cs, o, &rep.settings);
  const AvmSynthSegmeshSettings* p = &rep.settings;
  double half = fmax(0.5 * leaflet_thickness(&m->cs), 0.75 * p->voxel_mm);
  rep.slab_thickness_mm = 2.0 * half;
  Raster r;
  memset(&r, 0, sizeof r);
  AvmSurface* raw[AVM_COMPONENT_COUNT] = {NULL};
  uint8_t* mask = NULL;
  AvmStatus st = raster_grid(ctx, m, p->voxel_mm, &r);
  if (st == AVM_OK) st = raster_lumen(ctx, m, &r);
  if (st == AVM_OK) st = raster_leaflets(ctx, m, &r, half);
  size_t n = (size_t)r.dims[0] * (size_t)r.dims[1] * (size_t)r.dims[2];
  if (st == AVM_OK && !(mask = (uint8_t*)malloc(n ? n : 1)))
    st = avm_fail(ctx, AVM_ERR_NO_MEMORY, "synth (segmentation mesher): out of memory");
  double axis[3], neg_axis[3], rim0[3], rim1[3];
  valve_axis(&m->cs, axis);
  avm_scale3(axis, -1.0, neg_axis);
  {
    double v0[3] = {0, 0, m->geom.wall_z0}, v1[3] = {0, 0, m->geom.wall_z1};
    avm_synth_valve_to_lps(&m->cs, v0, rim0);
    avm_synth_valve_to_lps(&m->cs, v1, rim1);
  }
  /* wall: the lumen's boundary cut open at the rims */
  if (st == AVM_OK) {
    for (size_t i = 0; i < n; ++i) mask[i] = r.labels[i] >= 1;
    AvmSurface *iso = NULL, *cut = NULL;
    st = avm_synth_vtk_isosurface(ctx, mask, r.dims, r.origin, r.spacing, p->smoothing_iterations, p->passband, "wall", &iso);
    if (st == AVM_OK) st = avm_synth_vtk_clip(ctx, iso, rim0, axis, "wall", &cut);
    if (st == AVM_OK) st = avm_synth_vtk_clip(ctx, cut, rim1, neg_axis, "wall", &raw[0]);
    avm_surface_destroy(iso);
    avm_surface_destroy(cut);
  }
  /* leaflets: the slab's aortic side moved to the mid-surface */
  ExactSheet exact[3];
  memset(exact, 0, sizeof exact);
  for (int k = 0; st == AVM_OK && k < 3; ++k) st = exact_sheet(ctx, m, k, &exact[k]);
  for (int k = 0; st == AVM_OK && k < 3; ++k) {
    for (size_t i = 0; i < n; ++i) mask[i] = r.labels[i] == 2 + k;
    AvmSurface *slab = NULL, *mid = NULL;
    const char* what = avm_component_name(AVM_COMPONENT_LEAFLET0 + k);
    st = avm_synth_vtk_isosurface(ctx, mask, r.dims, r.origin, r.spacing, p->smoothing_iterations, p->passband, what, &slab);
    if (st == AVM_OK) st = mid_surface(ctx, slab, &exact[k], rep.slab_thickness_mm, &mid);
    if (st == AVM_OK) st = avm_synth_vtk_smooth_sheet(ctx, mid, p->smoothing_iterations, p->passband, 1.5, what, &raw[1 + k]);
    avm_surface_destroy(slab);
    avm_surface_destroy(mid);
  }
  free(mask);
  free(r.labels);
  /* the triangle total shared by area, decimated, repaired, oriented */
  double area = 0;
  for (int k = 0; st == AVM_OK && k < AVM_COMPONENT_COUNT; ++k) area += avm_surface_area(raw[k]);
  for (int k = 0; st == AVM_OK && k < AVM_COMPONENT_COUNT; ++k) {
    long target = (long)floor(p->total_triangles * avm_surface_area(raw[k]) / area + 0.5);
    AvmSurface* dec = NULL;
    st = avm_synth_vtk_decimate(ctx, raw[k], target < 200 ? 200 : target, p->decimate_pro, avm_component_name(k), &dec);
    if (st != AVM_OK) break;
    dec = avm_synth_sheet_repair(ctx, dec);
    if (dec) {
      double want;
      if (k == AVM_COMPONENT_WALL) {
        want = avm_synth_sheet_outwardness(dec, m->cs.translation, axis);
      } else {
        double va[3];
        avm_synth_sheet_vector_area(dec, va);
        want = avm_dot3(va, axis);
      }
      dec = avm_synth_sheet_orient(ctx, dec, want);
    }
    if (!dec) {
      st = avm_context_status(ctx) != AVM_OK ? avm_context_status(ctx) : AVM_ERR_INTERNAL;
      break;
    }
    out[k] = dec;
  }
  for (int k = 0; k < AVM_COMPONENT_COUNT; ++k) avm_surface_destroy(raw[k]);
  if (st == AVM_OK) {
    wall_errors(m, out[0], &rep);
    for (int k = 0; st == AVM_OK && k < 3; ++k) st = sheet_errors(ctx, &exact[k], k, out[1 + k], &rep);
  }
  for (int k = 0; k < 3; ++k) exact_sheet_free(&exact[k]);
  if (st != AVM_OK) {
    for (int k = 0; k < AVM_COMPONENT_COUNT; ++k) {
      avm_surface_destroy(out[k]);
      out[k] = NULL;
    }
    return st;
  }
  if (report) *report = rep;
  return AVM_OK;
}
