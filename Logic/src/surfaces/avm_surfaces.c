/* Segmentation -> the four fit surfaces (avm_surfaces.h): the driver, the wall's and the
 * leaflets' finishing, the report.
 *
 * Wall: the lumen inside the wall label between the two cut planes (avm_surfaces_lumen.c), its
 * boundary (discrete flying edges) smoothed, clipped at the planes, its largest piece kept,
 * small holes filled, decimated, and its normals made to point out of the lumen. The valve
 * axis is the normal of the plane through the three leaflets' centroids.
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
    out += !avm_seg_mask_at(seg, region, q);
  }
  return total ? (double)out / (double)total : 1.0;
}

static AvmStatus extract_wall(AvmContext* ctx, const AvmSegmentation* seg, const AvmSurfacesParams* p,
                              uint8_t* const masks[4], const double c[3], const double axis[3], AvmSurfacesReport* rep,
                              AvmTriMesh* out) {
  AvmSurfaceReport* r = &rep->structure[AVM_SEG_WALL];
  size_t n = avm_seg_n_voxels(seg);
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
    if ((st = avm_lumen_find_ends(ctx, seg, masks[0], c, axis, &lo, &hi)) != AVM_OK) return st;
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
  st = avm_lumen_flood(ctx, seg, masks[0], leaflets, planes, c, axis, lumen, &lumen_voxels);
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
  size_t n = avm_seg_n_voxels(seg);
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
  size_t n = avm_seg_n_voxels(seg);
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
    for (int k = 0; k < 3; ++k) avm_seg_mask_centroid(seg, masks[1 + k], lc[k]);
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
