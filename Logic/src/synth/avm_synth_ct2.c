/* Synthetic cohort, family 2's CT phantom: another appearance than family 1's (avm_synth_ct.c) in
 * the same anatomical pose convention (the valve-to-LPS pose of avm_synth_frame.c, coronary arteries
 * from sinuses 0 and 2), rendered from the geometry on the case's CT grid. Per voxel, in the valve
 * frame (cylindrical r, phi, z; the wall radius rl(phi, z) extends analytically past the rims):
 *   blood       r < rl (the outflow tract, the root, the ascending aorta) and the coronary lumens,
 *               with a linear gradient of the blood HU up the axis;
 *   wall        rl <= r < rl + wall thickness from the inflow rim up;
 *   myocardium  rl <= r < rl + myocardium thickness below the inflow rim;
 *   fat         a layer of fat_layer_mm around both;
 *   tissue      soft tissue elsewhere, and a neighbouring chamber (an ellipsoid of contrast, label
 *               background: it is not part of the valve).
 * Leaflets are mixed in by their fractional occupancy of each voxel (as in family 1, from exact
 * point-to-sheet distances), calcium spheres likewise; then the point spread (Gaussian blur) and
 * noise, part white and part spatially correlated (white noise blurred to the correlation length
 * and rescaled to its share of the variance). Labels are the unblurred classes, a leaflet's label
 * its sheet dilated to at least one voxel. */
#include "avm_synth_internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "avm_internal.h"

typedef struct Scene2 {
  const AvmSynthCase* cs;
  AvmSynthGeometry geom;
  AvmSynthWallTable table;
  AvmSynthGrid grid;
  double z_rim, wall, myo, fat;
  AvmSynthTube coronary[AVM_SYNTH_CORONARY_COUNT]; /* the coronary arteries in the valve frame */
} Scene2;

static void scene_coronaries(Scene2* sc) {
  const AvmSynthCase* cs = sc->cs;
  for (int i = 0; i < AVM_SYNTH_CORONARY_COUNT; ++i) {
    const AvmSynthCoronary* a = &cs->coronary[i];
    double phi = a->phi_deg / AVM_DEG, rise = a->rise_deg / AVM_DEG;
    double z = a->height_fraction * cs->shape2.root_height;
    avm_synth_coronary_tube(a, phi, rise, z, avm_synth2_wall_radius(&cs->shape2, phi, z), sc->wall, &sc->coronary[i]);
  }
}

static int in_chamber(const AvmSynthCt2* e, const double lps[3]) {
  double q = 0;
  for (int d = 0; d < 3; ++d) {
    double x = (lps[d] - e->chamber_centre_lps[d]) / e->chamber_radii_mm[d];
    q += x * x;
  }
  return q < 1.0;
}

/* Tissue class and HU of a voxel at valve point v (LPS point lps). */
static int classify(const Scene2* sc, const double v[3], const double lps[3], float* hu) {
  const AvmSynthCase* cs = sc->cs;
  double blood = cs->hu_blood * (1.0 + cs->ct2.blood_gradient * v[2] / 50.0);
  if (avm_synth_in_tubes(sc->coronary, AVM_SYNTH_CORONARY_COUNT, v)) {
    *hu = (float)blood;
    return AVM_SYNTH_LABEL_BLOOD;
  }
  double r = hypot(v[0], v[1]), rl = avm_synth_wall_table_radius(&sc->table, atan2(v[1], v[0]), v[2]);
  if (r < rl) {
    *hu = (float)blood;
    return AVM_SYNTH_LABEL_BLOOD;
  }
  if (v[2] >= sc->z_rim && r < rl + sc->wall) {
    *hu = (float)cs->hu_wall;
    return AVM_SYNTH_LABEL_WALL;
  }
  if (v[2] < sc->z_rim && r < rl + sc->myo) {
    *hu = (float)cs->hu_myocardium;
    return AVM_SYNTH_LABEL_MYOCARDIUM;
  }
  if (r < rl + (v[2] >= sc->z_rim ? sc->wall : sc->myo) + sc->fat) {
    *hu = (float)cs->hu_fat;
    return AVM_SYNTH_LABEL_BACKGROUND;
  }
  *hu = (float)(in_chamber(&cs->ct2, lps) ? cs->ct2.chamber_hu : cs->ct2.hu_tissue);
  return AVM_SYNTH_LABEL_BACKGROUND;
}

static void render_tissue(const Scene2* sc, float* hu, float* labels) {
  const AvmSynthGrid* g = &sc->grid;
  double A[9], b[3];
  avm_synth_grid_to_valve(sc->cs, g, A, b);
  size_t idx = 0;
  for (int k = 0; k < g->dims[2]; ++k)
    for (int j = 0; j < g->dims[1]; ++j) {
      double v[3], lps[3] = {g->origin[0], g->origin[1] + j * g->spacing[1], g->origin[2] + k * g->spacing[2]};
      for (int r = 0; r < 3; ++r) v[r] = A[3 * r + 1] * j + A[3 * r + 2] * k + b[r];
      for (int i = 0; i < g->dims[0]; ++i, ++idx) {
        float value;
        lps[0] = g->origin[0] + i * g->spacing[0];
        labels[idx] = (float)classify(sc, v, lps, &value);
        hu[idx] = value;
        for (int r = 0; r < 3; ++r) v[r] += A[3 * r];
      }
    }
}

static float occupancy(double half_thickness, double d, double voxel) {
  double o = 0.5 + (half_thickness - d) / voxel;
  return (float)(o < 0 ? 0 : (o > 1 ? 1 : o));
}

static AvmStatus render_leaflets(AvmContext* ctx, const Scene2* sc, float* hu, float* labels) {
  const AvmSynthCase* cs = sc->cs;
  const AvmSynthGrid* g = &sc->grid;
  size_t n = (size_t)g->dims[0] * (size_t)g->dims[1] * (size_t)g->dims[2];
  double voxel = cbrt(g->spacing[0] * g->spacing[1] * g->spacing[2]);
  double max_spacing = fmax(g->spacing[0], fmax(g->spacing[1], g->spacing[2]));
  double half = 0.5 * cs->shape2.leaflet_thickness, label_half = fmax(half, 0.5 * max_spacing);
  double margin = fmax(half + voxel, label_half) + 0.01;
  float* dist = (float*)malloc(sizeof(float) * n);
  uint8_t* which = (uint8_t*)malloc(n);
  AvmStatus st = (dist && which) ? AVM_OK : avm_fail(ctx, AVM_ERR_NO_MEMORY, "synth: out of memory for the leaflet distances");
  if (st == AVM_OK) st = avm_synth_leaflet_distances(ctx, cs, &sc->geom, g, margin, dist, which);
  for (size_t i = 0; st == AVM_OK && i < n; ++i) {
    double d = dist[i];
    if (!(d < margin)) continue;
    float o = occupancy(half, d, voxel);
    hu[i] = hu[i] * (1.0f - o) + o * (float)cs->hu_leaflet;
    if (d <= label_half) labels[i] = (float)(AVM_SYNTH_LABEL_LEAFLET0 + which[i]);
  }
  free(dist);
  free(which);
  return st;
}

static void render_calcium(const Scene2* sc, float* hu, float* labels) {
  const AvmSynthCase* cs = sc->cs;
  const AvmSynthGrid* g = &sc->grid;
  double voxel = cbrt(g->spacing[0] * g->spacing[1] * g->spacing[2]);
  size_t nx = (size_t)g->dims[0], nxy = nx * (size_t)g->dims[1];
  for (int c = 0; c < cs->calcium_count; ++c) {
    const AvmSynthCalcium* nod = &cs->calcium[c];
    int32_t i0[3], i1[3];
    double lo[3], hi[3];
    for (int d = 0; d < 3; ++d) {
      lo[d] = nod->centre_lps[d] - nod->radius_mm - voxel;
      hi[d] = nod->centre_lps[d] + nod->radius_mm + voxel;
    }
    if (!avm_synth_grid_box(g, lo, hi, i0, i1)) continue;
    for (int z = i0[2]; z <= i1[2]; ++z)
      for (int y = i0[1]; y <= i1[1]; ++y)
        for (int x = i0[0]; x <= i1[0]; ++x) {
          double p[3] = {g->origin[0] + x * g->spacing[0], g->origin[1] + y * g->spacing[1], g->origin[2] + z * g->spacing[2]};
          double d = avm_dist3(p, nod->centre_lps);
          float o = occupancy(nod->radius_mm, d, voxel);
          if (o <= 0) continue;
          size_t idx = (size_t)z * nxy + (size_t)y * nx + (size_t)x;
          hu[idx] = hu[idx] * (1.0f - o) + o * (float)nod->hu;
          if (d <= nod->radius_mm) labels[idx] = (float)AVM_SYNTH_LABEL_CALCIUM;
        }
  }
}

/* White noise of variance (1 - c) sd^2 plus correlated noise of variance c sd^2 (a white field
 * blurred to the correlation length, rescaled by its measured SD). */
static AvmStatus add_noise(AvmContext* ctx, const Scene2* sc, float* hu) {
  const AvmSynthCase* cs = sc->cs;
  const AvmSynthGrid* g = &sc->grid;
  size_t n = (size_t)g->dims[0] * (size_t)g->dims[1] * (size_t)g->dims[2];
  double c = cs->ct2.correlated_noise, sd = cs->noise_sd_hu;
  AvmRng rng;
  avm_rng_init(&rng, cs->seed, (uint64_t)cs->case_index, AVM_STREAM_CT_NOISE);
  double white = sd * sqrt(1.0 - c);
  for (size_t i = 0; i < n; ++i) hu[i] += (float)(white * avm_rng_normal(&rng));
  if (!(c > 0)) return AVM_OK;
  float* field = (float*)malloc(sizeof(float) * n);
  if (!field) return avm_fail(ctx, AVM_ERR_NO_MEMORY, "synth: out of memory for the correlated noise");
  avm_rng_init(&rng, cs->seed, (uint64_t)cs->case_index, AVM_STREAM_CT_NOISE + 1);
  for (size_t i = 0; i < n; ++i) field[i] = (float)avm_rng_normal(&rng);
  AvmStatus st = avm_synth_blur(ctx, field, g->dims, g->spacing, cs->ct2.noise_correlation_mm);
  if (st == AVM_OK) {
    double s2 = 0;
    for (size_t i = 0; i < n; ++i) s2 += (double)field[i] * field[i];
    double scale = s2 > 0 ? sd * sqrt(c) / sqrt(s2 / (double)n) : 0.0;
    for (size_t i = 0; i < n; ++i) hu[i] += (float)(scale * field[i]);
  }
  free(field);
  return st;
}

AvmStatus avm_synth2_render_ct(AvmContext* ctx, const AvmSynthCase* cs, AvmVolume** ct_out, AvmVolume** labels_out) {
  *ct_out = *labels_out = NULL;
  AvmStatus st = avm_synth_geometry_validate(ctx, cs);
  if (st != AVM_OK) return st;
  for (int i = 0; i < 9; ++i)
    if (cs->ct_direction[i] != (i % 4 == 0 ? 1.0 : 0.0))
      return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "synth: family 2's CT is rendered on an axial grid (identity direction)");
  Scene2* sc = (Scene2*)calloc(1, sizeof *sc);
  if (!sc) return avm_fail(ctx, AVM_ERR_NO_MEMORY, "synth: out of memory");
  sc->cs = cs;
  avm_synth_geometry_init(cs, &sc->geom);
  sc->z_rim = sc->geom.wall_z0;
  sc->wall = cs->shape2.wall_thickness;
  sc->myo = cs->myocardium_thickness_mm;
  sc->fat = cs->ct2.fat_layer_mm;
  memcpy(sc->grid.dims, cs->ct_dims, sizeof sc->grid.dims);
  memcpy(sc->grid.origin, cs->ct_origin, sizeof sc->grid.origin);
  memcpy(sc->grid.spacing, cs->ct_spacing, sizeof sc->grid.spacing);
  scene_coronaries(sc);
  /* the CT's whole extent along the axis: the wall formula holds past the rims */
  st = avm_synth_wall_table_create(ctx, &sc->geom, sc->geom.wall_z0 - 60.0, sc->geom.wall_z1 + 60.0, &sc->table);
  AvmVolume* ct = st == AVM_OK ? avm_volume_create(ctx, cs->ct_dims, cs->ct_spacing, cs->ct_origin, cs->ct_direction) : NULL;
  AvmVolume* labels = ct ? avm_volume_create(ctx, cs->ct_dims, cs->ct_spacing, cs->ct_origin, cs->ct_direction) : NULL;
  if (st == AVM_OK && (!ct || !labels))
    st = avm_context_status(ctx) != AVM_OK ? avm_context_status(ctx) : avm_fail(ctx, AVM_ERR_NO_MEMORY, "synth: out of memory");
  if (st == AVM_OK) {
    float* hu = avm_volume_voxels(ct);
    float* lab = avm_volume_voxels(labels);
    render_tissue(sc, hu, lab);
    st = render_leaflets(ctx, sc, hu, lab);
    if (st == AVM_OK) {
      render_calcium(sc, hu, lab);
      st = avm_synth_blur(ctx, hu, sc->grid.dims, sc->grid.spacing, cs->blur_sigma_mm);
    }
    if (st == AVM_OK) st = add_noise(ctx, sc, hu);
  }
  avm_synth_wall_table_destroy(&sc->table);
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
