/* Synthetic cohort: the CT phantom and its label map.
 *
 * Tissue classes are decided per voxel in the valve frame (cylindrical r, phi, z):
 *   blood       r < lumen(phi, z): the root lumen (the wall surface r_wall(phi, z)) between the
 *               rims, a cylinder of the STJ radius above (ascending aorta) and below the inflow
 *               rim a left-ventricular cavity widening by 0.5 mm per mm (up to +12 mm);
 *   wall        a shell of wall_thickness outside the lumen from the inflow rim upwards;
 *   myocardium  a sleeve of myocardium_thickness around the outflow tract below the hinge plane;
 *   fat         everything else.
 * Leaflets are thinner than a voxel, so they are mixed in by fractional occupancy
 * clamp(0.5 + (thickness/2 - d) / voxel, 0, 1) with d the exact distance to the clean leaflet
 * surface, stamped per triangle over the voxels of its bounding box (no global queries).
 * Calcium spheres are mixed the same way. Then a separable Gaussian blur (the scanner's point
 * spread) and white Gaussian noise. Labels are the unblurred classes; a leaflet's label is
 * its sheet dilated to at least one voxel (|d| <= max(thickness, largest spacing) / 2) so it
 * has no holes along any axis.
 */
#include "avm_synth_internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "avm_closest_point.h"
#include "avm_internal.h"
#include "avm_vec3.h"

/* ================================================================== the scene */

typedef struct Scene {
  const AvmSynthCase* cs;
  double z0, z1, ra, stj, wall, myo;
  double table_r[AVM_SYNTH_TABLE_Z * AVM_SYNTH_TABLE_PHI]; /* r_wall(phi, z) between the rims */
  AvmSynthWallTable table;                                 /* over table_r, z in [z0, z1] */
  double r_max;                               /* beyond this radius everything is fat */
  /* voxel index -> LPS: lps = origin + M ijk; voxel index -> valve: A ijk + b */
  double M[9], A[9], b[3];
  int32_t dims[3];
  double spacing[3], voxel_size, max_spacing;
  AvmSynthTube coronary[AVM_SYNTH_CORONARY_COUNT]; /* the coronary arteries in the valve frame */
} Scene;

static void scene_coronaries(Scene* sc) {
  const AvmSynthCase* cs = sc->cs;
  for (int i = 0; i < AVM_SYNTH_CORONARY_COUNT; ++i) {
    const AvmSynthCoronary* a = &cs->coronary[i];
    double phi = a->phi_deg * AVM_SYNTH_PI / 180.0, rise = a->rise_deg * AVM_SYNTH_PI / 180.0;
    double z = a->height_fraction * cs->shape.commissure_height;
    avm_synth_coronary_tube(a, phi, rise, z, avm_valve_wall_radius(&cs->shape, phi, z), sc->wall, &sc->coronary[i]);
  }
}

static void scene_tables(Scene* sc) {
  const AvmValveShape* s = &sc->cs->shape;
  double r_top = 0;
  sc->table.z0 = sc->z0, sc->table.z1 = sc->z1, sc->table.r = sc->table_r;
  for (int j = 0; j < AVM_SYNTH_TABLE_Z; ++j) {
    double z = sc->z0 + (sc->z1 - sc->z0) * j / (AVM_SYNTH_TABLE_Z - 1);
    for (int i = 0; i < AVM_SYNTH_TABLE_PHI; ++i) {
      double* r = sc->table_r + j * AVM_SYNTH_TABLE_PHI + i;
      *r = avm_valve_wall_radius(s, 2 * AVM_SYNTH_PI * i / AVM_SYNTH_TABLE_PHI, z);
      r_top = fmax(r_top, *r);
    }
  }
  double lumen_max = fmax(r_top, fmax(sc->stj, sc->ra + 12.0));
  sc->r_max = lumen_max + fmax(sc->wall, sc->myo) + 1.0;
}

static void scene_transforms(Scene* sc) {
  const AvmSynthCase* cs = sc->cs;
  for (int r = 0; r < 3; ++r)
    for (int col = 0; col < 3; ++col) sc->M[3 * r + col] = cs->ct_direction[3 * r + col] * cs->ct_spacing[col];
  /* valve = R^T (lps - t) = R^T M ijk + R^T (origin - t) */
  double d[3] = {cs->ct_origin[0] - cs->translation[0], cs->ct_origin[1] - cs->translation[1], cs->ct_origin[2] - cs->translation[2]};
  for (int r = 0; r < 3; ++r) {
    sc->b[r] = 0;
    for (int k = 0; k < 3; ++k) sc->b[r] += cs->rotation[3 * k + r] * d[k];
    for (int col = 0; col < 3; ++col) {
      sc->A[3 * r + col] = 0;
      for (int k = 0; k < 3; ++k) sc->A[3 * r + col] += cs->rotation[3 * k + r] * sc->M[3 * k + col];
    }
  }
}

static Scene* scene_create(const AvmSynthCase* cs) {
  Scene* sc = (Scene*)calloc(1, sizeof *sc);
  if (!sc) return NULL;
  const AvmValveShape* s = &cs->shape;
  sc->cs = cs;
  sc->z0 = -s->lvot_length;
  sc->z1 = s->commissure_height + s->aorta_length;
  sc->ra = s->annulus_radius;
  sc->stj = s->stj_radius;
  sc->wall = s->wall_thickness;
  sc->myo = cs->myocardium_thickness_mm;
  memcpy(sc->dims, cs->ct_dims, sizeof sc->dims);
  memcpy(sc->spacing, cs->ct_spacing, sizeof sc->spacing);
  sc->voxel_size = cbrt(cs->ct_spacing[0] * cs->ct_spacing[1] * cs->ct_spacing[2]);
  sc->max_spacing = fmax(cs->ct_spacing[0], fmax(cs->ct_spacing[1], cs->ct_spacing[2]));
  scene_tables(sc);
  scene_transforms(sc);
  scene_coronaries(sc);
  return sc;
}

/* Lumen radius at (phi, z); bilinear in the wall table between the rims (family 2's lookup). */
static double lumen_radius(const Scene* sc, double phi, double z) {
  if (z < sc->z0) return sc->ra + fmin(12.0, 0.5 * (sc->z0 - z));
  if (z > sc->z1) return sc->stj;
  return avm_synth_wall_table_radius(&sc->table, phi, z);
}

/* Tissue class and HU of a valve-frame point. */
static int classify(const Scene* sc, const double v[3], float* hu) {
  const AvmSynthCase* cs = sc->cs;
  if (avm_synth_in_tubes(sc->coronary, AVM_SYNTH_CORONARY_COUNT, v)) {
    *hu = (float)cs->hu_blood;
    return AVM_SYNTH_LABEL_BLOOD;
  }
  double r2 = v[0] * v[0] + v[1] * v[1];
  if (r2 < sc->r_max * sc->r_max) {
    double r = sqrt(r2), rl = lumen_radius(sc, atan2(v[1], v[0]), v[2]);
    if (r < rl) {
      *hu = (float)cs->hu_blood;
      return AVM_SYNTH_LABEL_BLOOD;
    }
    if (v[2] >= sc->z0 && r < rl + sc->wall) {
      *hu = (float)cs->hu_wall;
      return AVM_SYNTH_LABEL_WALL;
    }
    if (v[2] < 0 && r < rl + sc->myo) {
      *hu = (float)cs->hu_myocardium;
      return AVM_SYNTH_LABEL_MYOCARDIUM;
    }
  }
  *hu = (float)cs->hu_fat;
  return AVM_SYNTH_LABEL_BACKGROUND;
}

static void render_tissue(const Scene* sc, float* hu, float* labels) {
  const int32_t* n = sc->dims;
  size_t idx = 0;
  for (int k = 0; k < n[2]; ++k)
    for (int j = 0; j < n[1]; ++j) {
      double v[3];
      for (int r = 0; r < 3; ++r) v[r] = sc->A[3 * r + 1] * j + sc->A[3 * r + 2] * k + sc->b[r];
      for (int i = 0; i < n[0]; ++i, ++idx) {
        float value;
        labels[idx] = (float)classify(sc, v, &value);
        hu[idx] = value;
        for (int r = 0; r < 3; ++r) v[r] += sc->A[3 * r];
      }
    }
}

/* ================================================================== leaflets and calcium */

/* Voxel index box (inclusive) of an LPS box grown by margin, clipped to the volume; 0 when empty. */
static int index_box(const AvmVolume* vol, const Scene* sc, const double lo[3], const double hi[3], double margin,
                     int32_t b0[3], int32_t b1[3]) {
  double fmin_[3] = {INFINITY, INFINITY, INFINITY}, fmax_[3] = {-INFINITY, -INFINITY, -INFINITY};
  for (int corner = 0; corner < 8; ++corner) {
    double p[3] = {(corner & 1 ? hi[0] : lo[0]) + (corner & 1 ? margin : -margin),
                   (corner & 2 ? hi[1] : lo[1]) + (corner & 2 ? margin : -margin),
                   (corner & 4 ? hi[2] : lo[2]) + (corner & 4 ? margin : -margin)};
    double ijk[3];
    avm_volume_lps_to_index(vol, p, ijk);
    for (int d = 0; d < 3; ++d) {
      fmin_[d] = fmin(fmin_[d], ijk[d]);
      fmax_[d] = fmax(fmax_[d], ijk[d]);
    }
  }
  for (int d = 0; d < 3; ++d) {
    double a = ceil(fmin_[d]), b = floor(fmax_[d]);
    if (a < 0) a = 0;
    if (b > sc->dims[d] - 1) b = sc->dims[d] - 1;
    if (a > b) return 0;
    b0[d] = (int32_t)a;
    b1[d] = (int32_t)b;
  }
  return 1;
}

static void voxel_lps(const Scene* sc, const double origin[3], int i, int j, int k, double p[3]) {
  for (int r = 0; r < 3; ++r) p[r] = origin[r] + sc->M[3 * r] * i + sc->M[3 * r + 1] * j + sc->M[3 * r + 2] * k;
}

/* Per-voxel nearest leaflet distance, kept only where some leaflet is within `margin`. */
typedef struct LeafletField {
  float* dist;     /* full volume, INFINITY where no leaflet is near */
  uint8_t* which;  /* leaflet id of the nearest one */
} LeafletField;

static AvmStatus stamp_leaflet(AvmContext* ctx, const Scene* sc, const AvmVolume* vol, int k, double margin, LeafletField* f) {
  const AvmSynthCase* cs = sc->cs;
  double* xyz = NULL;
  int32_t* tris = NULL;
  size_t np = 0, nt = 0;
  AvmSynthGeometry geom;
  avm_synth_geometry_init(cs, &geom);
  AvmStatus st = avm_synth_leaflet_grid(ctx, &geom, k, 96, 40, &xyz, &np, &tris, &nt);
  if (st != AVM_OK) return st;
  for (size_t i = 0; i < np; ++i) {
    double lps[3];
    avm_synth_valve_to_lps(cs, xyz + 3 * i, lps);
    memcpy(xyz + 3 * i, lps, sizeof lps);
  }
  double origin[3];
  avm_volume_origin(vol, origin);
  size_t nx = (size_t)sc->dims[0], nxy = nx * (size_t)sc->dims[1];
  for (size_t t = 0; t < nt; ++t) {
    const double *a = xyz + 3 * tris[3 * t], *b = xyz + 3 * tris[3 * t + 1], *c = xyz + 3 * tris[3 * t + 2];
    double lo[3], hi[3];
    for (int d = 0; d < 3; ++d) {
      lo[d] = fmin(a[d], fmin(b[d], c[d]));
      hi[d] = fmax(a[d], fmax(b[d], c[d]));
    }
    int32_t b0[3], b1[3];
    if (!index_box(vol, sc, lo, hi, margin, b0, b1)) continue;
    for (int z = b0[2]; z <= b1[2]; ++z)
      for (int y = b0[1]; y <= b1[1]; ++y)
        for (int x = b0[0]; x <= b1[0]; ++x) {
          double p[3];
          voxel_lps(sc, origin, x, y, z, p);
          double cp[3];
          avm_closest_point_on_triangle(p, a, b, c, cp);
          double d = avm_dist3(p, cp);
          size_t idx = (size_t)z * nxy + (size_t)y * nx + (size_t)x;
          if (d < margin && d < f->dist[idx]) {
            f->dist[idx] = (float)d;
            f->which[idx] = (uint8_t)k;
          }
        }
  }
  free(xyz);
  free(tris);
  return AVM_OK;
}

static float occupancy(double half_thickness, double d, double voxel) {
  double o = 0.5 + (half_thickness - d) / voxel;
  return (float)(o < 0 ? 0 : (o > 1 ? 1 : o));
}

static AvmStatus render_leaflets(AvmContext* ctx, const Scene* sc, const AvmVolume* vol, float* hu, float* labels) {
  size_t n = (size_t)sc->dims[0] * (size_t)sc->dims[1] * (size_t)sc->dims[2];
  const AvmSynthCase* cs = sc->cs;
  double half = 0.5 * cs->shape.leaflet_thickness;
  double label_half = fmax(half, 0.5 * sc->max_spacing);
  double margin = fmax(half + sc->voxel_size, label_half) + 0.01;
  LeafletField f = {(float*)malloc(sizeof(float) * n), (uint8_t*)calloc(n, 1)};
  AvmStatus st = AVM_OK;
  if (!f.dist || !f.which) st = avm_fail(ctx, AVM_ERR_NO_MEMORY, "synth: out of memory for the leaflet distances");
  for (size_t i = 0; st == AVM_OK && i < n; ++i) f.dist[i] = INFINITY;
  for (int k = 0; st == AVM_OK && k < 3; ++k) st = stamp_leaflet(ctx, sc, vol, k, margin, &f);
  for (size_t i = 0; st == AVM_OK && i < n; ++i) {
    double d = f.dist[i];
    if (!(d < margin)) continue;
    float o = occupancy(half, d, sc->voxel_size);
    hu[i] = hu[i] * (1.0f - o) + o * (float)cs->hu_leaflet;
    if (d <= label_half) labels[i] = (float)(AVM_SYNTH_LABEL_LEAFLET0 + f.which[i]);
  }
  free(f.dist);
  free(f.which);
  return st;
}

static void render_calcium(const Scene* sc, const AvmVolume* vol, float* hu, float* labels) {
  const AvmSynthCase* cs = sc->cs;
  double origin[3];
  avm_volume_origin(vol, origin);
  size_t nx = (size_t)sc->dims[0], nxy = nx * (size_t)sc->dims[1];
  for (int c = 0; c < cs->calcium_count; ++c) {
    const AvmSynthCalcium* nod = &cs->calcium[c];
    int32_t b0[3], b1[3];
    if (!index_box(vol, sc, nod->centre_lps, nod->centre_lps, nod->radius_mm + sc->voxel_size, b0, b1)) continue;
    for (int z = b0[2]; z <= b1[2]; ++z)
      for (int y = b0[1]; y <= b1[1]; ++y)
        for (int x = b0[0]; x <= b1[0]; ++x) {
          double p[3];
          voxel_lps(sc, origin, x, y, z, p);
          double d = avm_dist3(p, nod->centre_lps);
          float o = occupancy(nod->radius_mm, d, sc->voxel_size);
          if (o <= 0) continue;
          size_t idx = (size_t)z * nxy + (size_t)y * nx + (size_t)x;
          hu[idx] = hu[idx] * (1.0f - o) + o * (float)nod->hu;
          if (d <= nod->radius_mm) labels[idx] = (float)AVM_SYNTH_LABEL_CALCIUM;
        }
  }
}

/* ================================================================== blur and noise */

static AvmStatus blur(AvmContext* ctx, const Scene* sc, float* hu) {
  return avm_synth_blur(ctx, hu, sc->dims, sc->spacing, sc->cs->blur_sigma_mm);
}

static void add_noise(const Scene* sc, float* hu) {
  size_t n = (size_t)sc->dims[0] * (size_t)sc->dims[1] * (size_t)sc->dims[2];
  AvmRng rng;
  avm_rng_init(&rng, sc->cs->seed, (uint64_t)sc->cs->case_index, AVM_STREAM_CT_NOISE);
  double sd = sc->cs->noise_sd_hu;
  for (size_t i = 0; i < n; ++i) hu[i] += (float)(sd * avm_rng_normal(&rng));
}

/* ================================================================== entry point */

AvmStatus avm_synth_render_ct(AvmContext* ctx, const AvmSynthCase* cs, AvmVolume** ct_out, AvmVolume** labels_out) {
  if (!cs || !ct_out || !labels_out) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "synth: NULL argument");
  *ct_out = *labels_out = NULL;
  if (cs->family == 2) return avm_synth2_render_ct(ctx, cs, ct_out, labels_out);
  AvmStatus st = avm_valve_shape_validate(ctx, &cs->shape);
  if (st != AVM_OK) return st;
  AvmVolume* ct = avm_volume_create(ctx, cs->ct_dims, cs->ct_spacing, cs->ct_origin, cs->ct_direction);
  AvmVolume* labels = ct ? avm_volume_create(ctx, cs->ct_dims, cs->ct_spacing, cs->ct_origin, cs->ct_direction) : NULL;
  Scene* sc = labels ? scene_create(cs) : NULL;
  if (!ct || !labels || !sc) {
    st = avm_context_status(ctx) != AVM_OK ? avm_context_status(ctx) : avm_fail(ctx, AVM_ERR_NO_MEMORY, "synth: out of memory");
  }
  if (st == AVM_OK) {
    float* hu = avm_volume_voxels(ct);
    float* lab = avm_volume_voxels(labels);
    render_tissue(sc, hu, lab);
    st = render_leaflets(ctx, sc, ct, hu, lab);
    if (st == AVM_OK) {
      render_calcium(sc, ct, hu, lab);
      st = blur(ctx, sc, hu);
    }
    if (st == AVM_OK) add_noise(sc, hu);
  }
  free(sc);
  if (st != AVM_OK) {
    avm_volume_destroy(ct);
    avm_volume_destroy(labels);
    return st;
  }
  *ct_out = ct;
  *labels_out = labels;
  return AVM_OK;
}
