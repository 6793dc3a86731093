/* Synthetic cohort: the case model and its Delaunay target surfaces (noise, pose), and the clean
 * leaflet grid the CT renders. */
#include "avm_synth_component.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "avm_internal.h"

/* ================================================================== one surface */

/* Surface point of (u, v) with the smooth noise (no white jitter), in the valve frame. */
void synth_noisy_point(const Component* c, double sigma_smooth, double u, double v, double p[3], double n[3]) {
  synth_comp_point(c, u, v, p);
  synth_comp_normal(c, u, v, n);
  double d = sigma_smooth * synth_comp_noise(c, u, v);
  for (int k = 0; k < 3; ++k) p[k] += d * n[k];
}

/* Area-weighted vertex normals of the clean mesh (oriented like X_u x X_v, as the triangles
 * are); cheaper than differentiating the shape at every vertex. */
static void vertex_normals(const double* P, size_t np, const int32_t* tris, size_t nt, double* N) {
  memset(N, 0, sizeof(double) * 3 * np);
  for (size_t t = 0; t < nt; ++t) {
    const double *a = P + 3 * tris[3 * t], *b = P + 3 * tris[3 * t + 1], *c = P + 3 * tris[3 * t + 2];
    double u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, v[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]}, n[3];
    avm_cross3(u, v, n);
    for (int k = 0; k < 3; ++k)
      for (int d = 0; d < 3; ++d) N[3 * tris[3 * t + k] + d] += n[d];
  }
  for (size_t i = 0; i < np; ++i) {
    double len = avm_norm3(N + 3 * i);
    for (int d = 0; d < 3; ++d) N[3 * i + d] = len > 0 ? N[3 * i + d] / len : (d == 2);
  }
}

/* Compact the used points, add the noise (smooth field + white, along the normal), map to LPS
 * and make the surface. clean holds the noise-free valve-frame points. */
static AvmSurface* finish_surface(AvmContext* ctx, const Component* c, const AvmSynthCase* cs, double sigma, AvmRng* rng,
                                  const SampleList* pts, const double* clean, int32_t* tris, size_t n_tris) {
  size_t np = pts->n ? pts->n : 1;
  int32_t* remap = (int32_t*)malloc(sizeof(int32_t) * np);
  double* xyz = (double*)malloc(sizeof(double) * 3 * np);
  double* normals = (double*)malloc(sizeof(double) * 3 * np);
  AvmSurface* s = NULL;
  if (!remap || !xyz || !normals) {
    avm_fail(ctx, AVM_ERR_NO_MEMORY, "synth: out of memory");
    goto done;
  }
  vertex_normals(clean, pts->n, tris, n_tris, normals);
  for (size_t i = 0; i < pts->n; ++i) remap[i] = -1;
  for (size_t t = 0; t < 3 * n_tris; ++t) remap[tris[t]] = 0;
  int32_t used = 0;
  for (size_t i = 0; i < pts->n; ++i) {
    if (remap[i] < 0) continue;
    remap[i] = used;
    double d = 0.8 * sigma * synth_comp_noise(c, pts->a[i].u, pts->a[i].v) + 0.6 * sigma * avm_rng_normal(rng), p[3];
    for (int k = 0; k < 3; ++k) p[k] = clean[3 * i + k] + d * normals[3 * i + k];
    avm_synth_valve_to_lps(cs, p, xyz + 3 * used);
    ++used;
  }
  for (size_t t = 0; t < 3 * n_tris; ++t) tris[t] = remap[tris[t]];
  s = avm_surface_create(ctx, (size_t)used, xyz, n_tris, tris);
done:
  free(remap);
  free(xyz);
  free(normals);
  return s;
}

/* Sample, triangulate and finish component c with about target triangles. */
static AvmSurface* make_surface(AvmContext* ctx, const Component* c, const AvmSynthCase* cs, double sigma, int target,
                                AvmRng* rng) {
  SampleList pts = {0, 0, NULL};
  int32_t* tris = NULL;
  double* clean = NULL;
  size_t n_tris = 0;
  AvmSurface* s = NULL;
  /* A disc has T = 2V - B - 2 triangles, a tube T = 2V - B; V ~ T/2 sets the density first. */
  double rho_scale = 0.5 * target / c->density_integral;
  int ok = 1;
  if (c->leaflet >= 0) {
    double xy[2];
    synth_comp_flat(c, 0.0, 0.0, xy);
    ok = synth_samples_push(&pts, 0.0, 0.0, xy);
    synth_comp_flat(c, 1.0, 0.0, xy);
    ok = ok && synth_samples_push(&pts, 1.0, 0.0, xy);
    ok = ok && synth_boundary_line(c, rng, rho_scale, 0.0, 0, &pts) && synth_boundary_line(c, rng, rho_scale, 1.0, 0, &pts);
  } else {
    ok = synth_boundary_line(c, rng, rho_scale, c->v0, 1, &pts) && synth_boundary_line(c, rng, rho_scale, c->v1, 1, &pts);
  }
  long boundary = (long)pts.n;
  long wanted = c->leaflet >= 0 ? (target - boundary + 2) / 2 : (target - boundary) / 2;
  if (wanted < 1) wanted = 1;
  ok = ok && synth_interior_points(c, rng, rho_scale, (size_t)wanted, &pts);
  if (!ok) {
    avm_fail(ctx, AVM_ERR_NO_MEMORY, "synth: out of memory sampling %s", avm_component_name(c->id));
    goto done;
  }
  double h_max = sqrt(2.0 / (sqrt(3.0) * rho_scale * exp(-c->log_half_factor)));
  AvmStatus st = c->leaflet >= 0 ? synth_triangulate_leaflet(ctx, c, &pts, &tris, &n_tris)
                                 : synth_triangulate_wall(ctx, c, &pts, 6.0 * h_max, &tris, &n_tris);
  if (st != AVM_OK) goto done;
  if (n_tris == 0) {
    avm_fail(ctx, AVM_ERR_INTERNAL, "synth: %s triangulation is empty", avm_component_name(c->id));
    goto done;
  }
  clean = (double*)malloc(sizeof(double) * 3 * pts.n);
  if (!clean) {
    avm_fail(ctx, AVM_ERR_NO_MEMORY, "synth: out of memory");
    goto done;
  }
  for (size_t i = 0; i < pts.n; ++i) synth_comp_point(c, pts.a[i].u, pts.a[i].v, clean + 3 * i);
  if (!synth_flip_to_3d_delaunay(clean, &pts, c->leaflet < 0 ? c->perimeter : 0.0, tris, n_tris)) {
    avm_fail(ctx, AVM_ERR_NO_MEMORY, "synth: out of memory");
    goto done;
  }
  s = finish_surface(ctx, c, cs, sigma, rng, &pts, clean, tris, n_tris);
done:
  free(pts.a);
  free(tris);
  free(clean);
  return s;
}

void avm_synth_model_destroy(AvmSynthModel* m) {
  if (!m) return;
  for (int k = 0; k < AVM_COMPONENT_COUNT; ++k) free(m->comps[k]);
  free(m);
}

AvmStatus avm_synth_model_create(AvmContext* ctx, const AvmSynthCase* cs, AvmSynthModel** out) {
  *out = NULL;
  if (!cs) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "synth: NULL case");
  AvmStatus st = avm_synth_geometry_validate(ctx, cs);
  if (st != AVM_OK) return st;
  AvmSynthModel* m = (AvmSynthModel*)calloc(1, sizeof *m);
  if (!m) return avm_fail(ctx, AVM_ERR_NO_MEMORY, "synth: out of memory");
  m->cs = *cs;
  avm_synth_geometry_init(&m->cs, &m->geom);
  for (int k = 0; k < AVM_COMPONENT_COUNT; ++k) {
    avm_rng_init(&m->after_fields[k], cs->seed, (uint64_t)cs->case_index, AVM_STREAM_SURFACE + (uint64_t)k);
    m->comps[k] = synth_component_create(&m->cs, &m->geom, k, &m->after_fields[k]);
    if (!m->comps[k]) {
      avm_synth_model_destroy(m);
      return avm_fail(ctx, AVM_ERR_NO_MEMORY, "synth: out of memory");
    }
  }
  *out = m;
  return AVM_OK;
}

AvmStatus avm_synth_model_surfaces(AvmContext* ctx, const AvmSynthModel* m, const AvmSynthOptions* options,
                                   AvmSurface* out[AVM_COMPONENT_COUNT]) {
  return avm_synth_model_surfaces_report(ctx, m, options, out, NULL);
}

AvmStatus avm_synth_model_surfaces_report(AvmContext* ctx, const AvmSynthModel* m, const AvmSynthOptions* options,
                                          AvmSurface* out[AVM_COMPONENT_COUNT], AvmSynthSegmeshReport* report) {
  if (!m || !options || !out) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "synth: NULL argument");
  for (int k = 0; k < AVM_COMPONENT_COUNT; ++k) out[k] = NULL;
  if (report) memset(report, 0, sizeof *report);
  AvmStatus st = avm_synth_options_validate(ctx, options);
  if (st != AVM_OK) return st;
  if (m->cs.mesher == AVM_SYNTH_MESHER_SEGMENTATION) return avm_synth_segmesh_surfaces(ctx, m, options, out, report);
  double total_area = 0;
  for (int k = 0; k < AVM_COMPONENT_COUNT; ++k) total_area += m->comps[k]->area;
  for (int k = 0; st == AVM_OK && k < AVM_COMPONENT_COUNT; ++k) {
    AvmRng rng = m->after_fields[k];
    int target = (int)floor(options->target_triangles * m->comps[k]->area / total_area + 0.5);
    if (target < 200) target = 200;
    out[k] = make_surface(ctx, m->comps[k], &m->cs, options->surface_noise_mm, target, &rng);
    if (!out[k]) st = avm_context_status(ctx) != AVM_OK ? avm_context_status(ctx) : AVM_ERR_INTERNAL;
  }
  if (st != AVM_OK)
    for (int k = 0; k < AVM_COMPONENT_COUNT; ++k) {
      avm_surface_destroy(out[k]);
      out[k] = NULL;
    }
  return st;
}

AvmStatus avm_synth_case_surfaces(AvmContext* ctx, const AvmSynthOptions* options, const AvmSynthCase* cs,
                                  AvmSurface* out[AVM_COMPONENT_COUNT]) {
  if (!options || !cs || !out) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "synth: NULL argument");
  for (int k = 0; k < AVM_COMPONENT_COUNT; ++k) out[k] = NULL;
  AvmSynthModel* m = NULL;
  AvmStatus st = avm_synth_model_create(ctx, cs, &m);
  if (st == AVM_OK) st = avm_synth_model_surfaces(ctx, m, options, out);
  avm_synth_model_destroy(m);
  return st;
}

/* ================================================================== clean leaflet grid (CT) */

AvmStatus avm_synth_leaflet_grid(AvmContext* ctx, const AvmSynthGeometry* geom, int k, int ns, int nt, double** xyz,
                                 size_t* n_points, int32_t** triangles, size_t* n_triangles) {
  *xyz = NULL;
  *triangles = NULL;
  *n_points = *n_triangles = 0;
  if (ns < 2 || nt < 2) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "synth: leaflet grid %d x %d", ns, nt);
  size_t np = (size_t)ns * (size_t)nt, nq = (size_t)(ns - 1) * (size_t)(nt - 1);
  double* p = (double*)malloc(sizeof(double) * 3 * np);
  int32_t* t = (int32_t*)malloc(sizeof(int32_t) * 6 * nq);
  if (!p || !t) {
    free(p);
    free(t);
    return avm_fail(ctx, AVM_ERR_NO_MEMORY, "synth: out of memory");
  }
  for (int j = 0; j < nt; ++j)
    for (int i = 0; i < ns; ++i)
      avm_synth_geom_leaflet_point(geom, k, (double)i / (ns - 1), (double)j / (nt - 1), p + 3 * ((size_t)j * ns + i));
  size_t count = 0;
  for (int j = 0; j + 1 < nt; ++j)
    for (int i = 0; i + 1 < ns; ++i) {
      int32_t a = j * ns + i, b = a + 1, c = a + ns + 1, d = a + ns;
      int32_t quad[2][3] = {{a, b, c}, {a, c, d}};
      for (int h = 0; h < 2; ++h) {
        double e1[3], e2[3], n[3];
        for (int q = 0; q < 3; ++q) {
          e1[q] = p[3 * quad[h][1] + q] - p[3 * quad[h][0] + q];
          e2[q] = p[3 * quad[h][2] + q] - p[3 * quad[h][0] + q];
        }
        avm_cross3(e1, e2, n);
        if (avm_norm3(n) < 1e-12) continue; /* collapsed at the commissure corners */
        memcpy(t + 3 * count, quad[h], sizeof quad[h]);
        ++count;
      }
    }
  *xyz = p;
  *n_points = np;
  *triangles = t;
  *n_triangles = count;
  return AVM_OK;
}