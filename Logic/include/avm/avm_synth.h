/* AorticValveMesher synthetic cohort: random but plausible aortic roots and valves
 * (avm_valve_shape.h), rendered as the inputs the fitting and the networks expect:
 *
 *   case_NNNN/wall.vtp, leaflet0.vtp, leaflet1.vtp, leaflet2.vtp
 *       irregular triangle surfaces in patient LPS mm, as a segmentation/annotation tool
 *       gives them: Delaunay triangulations of blue-noise points whose density varies
 *       smoothly (a factor 3..5) over each surface, optional noise (a smooth normal
 *       displacement plus white jitter). Leaflets are open discs (normals towards the
 *       aorta), the wall an open tube from the inflow rim (z = -lvot_length in the valve
 *       frame) to the outflow rim (z = commissure_height + aorta_length), normals outward.
 *   case_NNNN/leaflet{k}_attachment.mrk.json, leaflet{k}_free_edge.mrk.json  (Curve)
 *   case_NNNN/wall_inflow.mrk.json, wall_outflow.mrk.json                     (ClosedCurve)
 *       curves as a human annotator draws them: 12..60 points, either direction,
 *       0.1 mm tangential jitter, on the (noisy) surface.
 *   case_NNNN/landmarks.mrk.json   Fiducial H0 H1 H2 C01 C12 C20
 *   case_NNNN/ct.nii.gz (int16 HU), labels.nii.gz (uint8, see AvmSynthLabel)
 *   case_NNNN/truth.json           every parameter, the pose, CT geometry and intensities,
 *                                  derived measures; written last, so a case folder with
 *                                  truth.json is complete.
 *   cohort.json, manifest.csv      seed, options, split lists (written after all cases).
 *
 * Reproducibility: everything about case i derives from (seed, i) alone through a small
 * local PRNG (splitmix64 + xoshiro256**), so one case can be regenerated on its own and
 * the same seed gives byte-identical files. No file holds a timestamp.
 *
 * Families. Family 1 (the default) is the parametric model of avm_valve_shape.h; the shipped
 * models were trained on it and its files stay byte-identical (its truth.json and cohort.json
 * have no "family" key: absent means family 1). Family 2 is built differently (AvmSynthShape2):
 * the root is lofted through cross-sections whose radius is a Fourier series in the angle with
 * height-dependent coefficients (three uneven sinus lobes), the leaflets are lofted between a
 * U-shaped attachment line of random sharpness and a free edge, with wider ranges (see
 * AvmSynthShape2), and its truth.json says "family": 2. Family 2's target surfaces come from
 * one of two meshers per case (AvmSynthMesher): the Delaunay mesher above, or a segmentation
 * pipeline (label map rasterised from the geometry -> VTK flying edges -> windowed-sinc smoothing
 * -> decimation, the wall cut open at its rims, each leaflet's open mid-surface made from its
 * closed slab; 5k..200k triangles at the default target). truth.json's "surfaces" then holds the
 * mesher's settings and its errors against the exact geometry.
 */
#ifndef AVM_SYNTH_H
#define AVM_SYNTH_H

#include "avm_geometry.h"
#include "avm_valve_shape.h"
#include "avm_volume.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Options of a cohort. Fill with avm_synth_options_default() then change fields. */
typedef struct AvmSynthOptions {
  uint64_t seed;           /* cohort seed (default 1) */
  int count;               /* number of cases (default 172, the paper's cohort size) */
  double surface_noise_mm; /* SD of the normal surface noise, smooth + white (default 0.2) */
  int target_triangles;    /* about this many triangles over the 4 surfaces, split by area (default 100000) */
  int write_ct;            /* non-zero: write ct.nii.gz and labels.nii.gz (default 1) */
  int family;              /* valve family: 1 (default) or 2 */
  int mesher;              /* AvmSynthMesher: AVM_SYNTH_MESHER_AUTO (default) or a forced one */
} AvmSynthOptions;

/* Which mesher makes a case's target surfaces. AUTO: family 1 always Delaunay (its files stay
 * byte-identical), family 2 chosen per case (half each, from the case's parameter stream). */
typedef enum AvmSynthMesher {
  AVM_SYNTH_MESHER_AUTO = 0,
  AVM_SYNTH_MESHER_DELAUNAY = 1,     /* irregular Delaunay triangulations of blue-noise points */
  AVM_SYNTH_MESHER_SEGMENTATION = 2  /* label map -> flying edges -> smoothing -> decimation */
} AvmSynthMesher;

/* "auto", "delaunay", "segmentation"; NULL when out of range. */
AVM_API const char* avm_synth_mesher_name(int mesher);

/* Fill options with the defaults listed in AvmSynthOptions. */
AVM_API void avm_synth_options_default(AvmSynthOptions* options);

/* Check options (count 1..100000, noise 0..2 mm, target_triangles 2000..4000000, family 1..2,
 * mesher 0..2); fails with a message. */
AVM_API AvmStatus avm_synth_options_validate(AvmContext* ctx, const AvmSynthOptions* options);

/* Progress callback: called at the start of every stage of every case ("surfaces", "curves",
 * "landmarks", "ct", "truth") and once with case_index == case_count and stage "cohort" before
 * the cohort files are written. Return non-zero to cancel (the call then fails with
 * AVM_ERR_CANCELLED and the unfinished case's files are removed). */
typedef int (*AvmSynthProgressFn)(void* user, int case_index, int case_count, const char* stage);

/* Label values of labels.nii.gz. */
typedef enum AvmSynthLabel {
  AVM_SYNTH_LABEL_BACKGROUND = 0,
  AVM_SYNTH_LABEL_WALL = 1,       /* aortic wall tissue (root and ascending aorta) */
  AVM_SYNTH_LABEL_LEAFLET0 = 2,   /* leaflet k is 2 + k, dilated to at least one voxel */
  AVM_SYNTH_LABEL_LEAFLET1 = 3,
  AVM_SYNTH_LABEL_LEAFLET2 = 4,
  AVM_SYNTH_LABEL_BLOOD = 5,      /* contrast-filled lumen: LV outflow, root, ascending aorta */
  AVM_SYNTH_LABEL_CALCIUM = 6,
  AVM_SYNTH_LABEL_MYOCARDIUM = 7, /* sleeve around the LV outflow below the hinge plane */
  AVM_SYNTH_LABEL_COUNT = 8
} AvmSynthLabel;

/* Name of a label value ("background", "wall", "leaflet0", ...), NULL when out of range. */
AVM_API const char* avm_synth_label_name(int label);

enum { AVM_SYNTH_MAX_CALCIUM = 3 };

/* One calcium nodule: a sphere centred on leaflet `leaflet` at (s, t) (t = 0: on the annulus, where
 * the leaflet is attached). */
typedef struct AvmSynthCalcium {
  int leaflet;
  double s, t;
  double centre_lps[3];
  double radius_mm;
  double hu;
} AvmSynthCalcium;

/* A coronary artery leaving a sinus, in the valve frame: from the axis at angle phi and height
 * height_fraction * commissure height, outwards and rising by rise_deg, length_mm beyond the wall. */
#define AVM_SYNTH_CORONARY_COUNT 2 /* left main (sinus 0), right coronary (sinus 2) */
typedef struct AvmSynthCoronary {
  int sinus;
  double phi_deg, height_fraction, diameter_mm, rise_deg, length_mm;
} AvmSynthCoronary;

/* Family 2's valve in its own frame (the same frame as AvmValveShape: z the axis from the
 * ventricle to the aorta, z = 0 the hinge plane, angles about z from +x; leaflet k in sinus k
 * between commissure k-1,k and commissure k,k+1). Lengths mm, angles rad. Ranges are those
 * the sampler draws from (avm_synth_sample_family_case).
 *
 * Wall radius r(phi, z) = R(z) (1 + E(z) cos 2(phi - ellipse_angle)) + L(z / H) P(phi):
 *   R(z)  base radius: annulus_radius at z = 0, stj_radius at z = H = root_height (smoothstep
 *         between), towards annulus_radius * lvot_radius_ratio over 10 mm below z = 0, widening
 *         by aorta_taper per mm above H;
 *   E(z)  ellipticity * exp(-(z / (0.35 H))^2), an oval annulus fading upwards;
 *   L(x)  sin^2(pi x^g) on 0 < x < 1 (0 outside), g = ln(1/2) / ln(sinus_peak_fraction): the
 *         sinus lobes rise from the annulus, peak at sinus_peak_fraction H, vanish at the STJ;
 *   P     the Fourier series sum_m lobe_cos[m] cos(m phi) + lobe_sin[m] sin(m phi), m = 0..8,
 *         fitted to three sinus bumps of uneven widths, amplitudes and shapes.
 * The wall runs from z = min(hinge_height) - inflow_depth (inflow rim; 0 = the wall stops at
 * the lowest hinge) to z = H + outflow_extension (outflow rim).
 * Attachment line of leaflet k, s in [0, 1]: phi(s) = phi_a + (phi_b - phi_a)(s + (f - 1/2)
 *   sin(pi s)) with f = hinge_angle_fraction[k], z(s) = h + (zc(s) - h)(1 - sin(pi s)^q) with
 *   h = hinge_height[k], zc linear between the two commissure heights and q =
 *   scallop_sharpness[k] (small q: a wide U with steep sides; large q: a V); on the wall. The
 *   hinge (lowest point) is s = 1/2.
 * Free edge: closed, two arms from each commissure to a point near the triple point (offset
 *   leaflet_separation towards the leaflet's own sinus, coaptation_depth below the lower
 *   commissure), bowed by free_edge_slack towards the sinus; open, an arc at
 *   open_radius_fraction of the wall radius; blended by opening; parametrised by arc length.
 * Leaflet X(s, t) = (1 - t) A(s) + t F(s) - b sin(pi s)^belly_exponent_s sin(pi t')^belly_exponent_t d,
 *   t' = t + belly_skew t (1 - t), b = belly_depth (1 - 0.6 opening), d the unit vector down the
 *   axis tilted by belly_tilt towards it. */
typedef struct AvmSynthShape2 {
  double annulus_radius;          /* mm; nominal annulus diameter 18..30 mm */
  double ellipticity;             /* 0..0.08 */
  double ellipse_angle;           /* rad */
  double lvot_radius_ratio;       /* 0.9..1.05 */
  double sinus_ratio;             /* sampled sinus / annulus diameter, 1.15..1.5 (>= STJ ratio + 0.08) */
  double stj_radius;              /* mm, 0.85..1.2 x annulus_radius */
  double root_height;             /* H, mm, 14..24: hinge plane to the sinotubular junction */
  double inflow_depth;            /* mm, 0..10 (0 in a fifth of the cases): lowest hinge to the inflow rim */
  double outflow_extension;       /* mm, 1..8: STJ to the outflow rim */
  double aorta_taper;             /* mm per mm, 0..0.08 */
  double sinus_peak_fraction;     /* 0.35..0.55 */
  double sinus_amplitude[3];      /* mm, the bump heights fitted by P (uneven: +-30 %) */
  double sinus_exponent[3];       /* bump shape sin^p, 1.2..3 */
  double lobe_cos[9], lobe_sin[9];/* P's Fourier coefficients, mm */
  double commissure_angle[3];     /* rad, 90 + 120 k degrees +- 10 */
  double commissure_height[3];    /* mm, 0.9..1.0 x root_height */
  double hinge_height[3];         /* mm, -1..1 */
  double hinge_angle_fraction[3]; /* 0.42..0.58: where in its sinus the hinge lies */
  double scallop_sharpness[3];    /* q, 0.4..3 (log-uniform) */
  double opening;                 /* 0..0.1 closed (55 %) or 0.5..1 open */
  double open_radius_fraction;    /* 0.6..0.85 */
  double triple_point[2];         /* mm, xy of the coaptation centre, within 0.08 x annulus_radius of the axis */
  double coaptation_depth[3];     /* mm, 2..6 */
  double leaflet_separation[3];   /* mm, 0.4..1 */
  double free_edge_slack[3];      /* mm, 0..0.15 x annulus_radius; free-edge lengths differ by <= 20 % */
  double belly_depth[3];          /* mm, 0..5 (flat to deep) */
  double belly_exponent_s[3], belly_exponent_t[3]; /* 1..2 */
  double belly_skew[3];           /* -0.5..0.5 */
  double belly_tilt[3];           /* rad, -0.25..0.35 */
  double leaflet_thickness;       /* mm, 0.3..0.8 */
  double wall_thickness;          /* mm, 1.2..2.5 */
} AvmSynthShape2;

/* Family 2's CT appearance, beyond the fields both families share (hu_*, noise, blur, calcium,
 * coronaries): another phantom than family 1's, so that a network trained on one family meets
 * an unseen appearance on the other. */
typedef struct AvmSynthCt2 {
  double blood_gradient;        /* relative change of the blood HU per 50 mm up the valve axis, -0.2..0.2 */
  double hu_tissue;             /* soft tissue around the root, 20..60 HU */
  double fat_layer_mm;          /* fat around the root and the outflow tract, 2..8 mm */
  double chamber_centre_lps[3]; /* a neighbouring chamber (left-atrium-like), posterior to the root */
  double chamber_radii_mm[3];   /* its semi-axes along L, P, S, 12..22 mm */
  double chamber_hu;            /* 0.6..1.0 x blood */
  double correlated_noise;      /* share of the noise variance that is spatially correlated, 0..0.6 */
  double noise_correlation_mm;  /* the correlated part's Gaussian correlation length, 0.4..1.0 mm */
} AvmSynthCt2;

/* Everything sampled for one case (a pure function of seed, family and case index). */
typedef struct AvmSynthCase {
  uint64_t seed;
  int case_index;
  int family;                      /* 1: shape (AvmValveShape) is the valve; 2: shape2 is, shape is unused */
  int mesher;                      /* AVM_SYNTH_MESHER_DELAUNAY or _SEGMENTATION, as drawn for this case */
  AvmSynthShape2 shape2;
  int male;                        /* sex, 50/50 */
  double annulus_diameter_mm;      /* sampled diameters (Davis et al., J Cardiovasc Magn Reson 2014;16:9, per sex, truncated at mean +- 2 SD) */
  double sinus_diameter_mm;
  double stj_diameter_mm;
  AvmValveShape shape;             /* family 1: the valve in its own frame */
  double tilt_deg, azimuth_deg, twist_deg; /* axis tilt from LPS +z (20..50), its azimuth (195..255), twist (-azimuth +- 20) */
  double rotation[9];              /* row-major; columns are the valve frame axes in LPS */
  double translation[3];           /* lps = rotation * valve + translation */
  double density_factor[AVM_COMPONENT_COUNT]; /* max/min triangle density per surface (3..5) */
  /* CT phantom */
  int32_t ct_dims[3];
  double ct_spacing[3], ct_origin[3], ct_direction[9];
  double hu_blood, hu_wall, hu_leaflet, hu_myocardium, hu_fat;
  double noise_sd_hu;              /* one of 11, 18, 37.5, 80 */
  double blur_sigma_mm;
  double myocardium_thickness_mm;
  int calcium_count;
  AvmSynthCalcium calcium[AVM_SYNTH_MAX_CALCIUM];
  AvmSynthCoronary coronary[AVM_SYNTH_CORONARY_COUNT];
  AvmSynthCt2 ct2;                 /* family 2 only */
} AvmSynthCase;

/* Sample the parameters of case case_index of the family-1 cohort with this seed (no files, no memory). */
AVM_API void avm_synth_sample_case(uint64_t seed, int case_index, AvmSynthCase* out);

/* Sample case case_index of the given family (1 or 2; anything else samples family 1). Family 2
 * draws from its own random streams, so its case i is unrelated to family 1's case i. */
AVM_API void avm_synth_sample_family_case(uint64_t seed, int family, int case_index, AvmSynthCase* out);

/* The case a cohort with these options makes at case_index: the family's sample, with
 * options->mesher applied when it forces one. */
AVM_API void avm_synth_sample_options_case(const AvmSynthOptions* options, int case_index, AvmSynthCase* out);

/* Map a valve-frame point to LPS with the case's pose. */
AVM_API void avm_synth_valve_to_lps(const AvmSynthCase* c, const double valve[3], double lps[3]);

/* Map an LPS point to the valve frame (inverse pose). */
AVM_API void avm_synth_lps_to_valve(const AvmSynthCase* c, const double lps[3], double valve[3]);

/* Measures derived from the shape, for checking measurement code against. */
typedef struct AvmSynthMeasures {
  double annulus_diameter_mm;        /* 2 * wall radius at the hinge plane z = 0 */
  double hinge_ring_diameter_mm;     /* diameter of the circle through H0, H1, H2 */
  double sinus_diameter_mm;          /* 2 * the largest wall radius at mid-sinus (all 3 sinuses equal) */
  double stj_diameter_mm;            /* 2 * wall radius at commissure height = circle through C01 C12 C20 */
  double commissure_height_mm[3];    /* distance of C01, C12, C20 above the plane through H0 H1 H2 */
  double mean_commissure_height_mm;
  double geometric_height_mm[3];     /* per leaflet, arc length of the leaflet's mid-line s = 0.5 from hinge to free edge */
  double effective_height_mm[3];     /* per leaflet, height of the free-edge centre above the hinge plane */
  double free_edge_length_mm[3];
  double attachment_length_mm[3];
  /* Both families, with avm_measure.h's definitions on the exact geometry: the annulus as the
   * wall's section by the plane through H0 H1 H2 (the virtual basal ring). */
  double annulus_area_mm2, annulus_perimeter_mm;
  double annulus_area_diameter_mm, annulus_perimeter_diameter_mm;
  double annulus_min_diameter_mm, annulus_max_diameter_mm;
  double sinus_diameters_mm[3];
  double intercommissural_distance_mm[3]; /* C01-C12, C12-C20, C20-C01 */
  int closed;                             /* opening < 0.3 */
} AvmSynthMeasures;

/* Compute the derived measures of a case's clean (noise-free) shape (either family). */
AVM_API void avm_synth_measures(const AvmSynthCase* c, AvmSynthMeasures* out);

/* The split sizes for count cases: the paper's 121/19/32 of 172 in proportion
 * (train = round(count*121/172), val = round(count*19/172), test = the rest). */
AVM_API void avm_synth_split_counts(int count, int* n_train, int* n_val, int* n_test);

/* Split of every case (0 train, 1 val, 2 test) into split[0..count-1], by a shuffle seeded
 * with seed; the sizes are those of avm_synth_split_counts(). */
AVM_API AvmStatus avm_synth_assign_splits(AvmContext* ctx, uint64_t seed, int count, int* split);

/* "train", "val", "test" for 0, 1, 2; NULL otherwise. */
AVM_API const char* avm_synth_split_name(int split);

/* The four surfaces of a case in LPS (wall, leaflet0..2, the AVM_COMPONENT_* order), with
 * options->surface_noise_mm and options->target_triangles. out[] receives 4 new surfaces
 * that the caller destroys; on failure none is returned. */
AVM_API AvmStatus avm_synth_case_surfaces(AvmContext* ctx, const AvmSynthOptions* options, const AvmSynthCase* c,
                                          AvmSurface* out[AVM_COMPONENT_COUNT]);

enum { AVM_SYNTH_CURVE_COUNT = 8 };

/* File base name of curve i (0..7): leaflet0_attachment, leaflet0_free_edge, ..., wall_inflow, wall_outflow. */
AVM_API const char* avm_synth_curve_name(int index);

/* The 8 annotated curves of a case in LPS (order of avm_synth_curve_name()); the caller
 * destroys them. reversed (may be NULL) receives 1 for curves drawn against the
 * parameter direction (commissure s=1 to s=0, or clockwise rims). */
AVM_API AvmStatus avm_synth_case_curves(AvmContext* ctx, const AvmSynthOptions* options, const AvmSynthCase* c,
                                        AvmPolyline* out[AVM_SYNTH_CURVE_COUNT], int reversed[AVM_SYNTH_CURVE_COUNT]);

/* The clean landmark positions H0 H1 H2 C01 C12 C20 of a case in LPS (6 x 3 doubles). */
AVM_API void avm_synth_case_landmarks_clean(const AvmSynthCase* c, double xyz[AVM_VALVE_LANDMARK_COUNT][3]);

/* The annotated landmarks (clean position + the surface noise there + 0.1 mm jitter). */
AVM_API AvmStatus avm_synth_case_landmarks(AvmContext* ctx, const AvmSynthOptions* options, const AvmSynthCase* c,
                                           AvmLandmarks** out);

/* Render the CT phantom (HU, float) and its label map (AvmSynthLabel values, float) of a case
 * on the case's CT grid. Family 1: avm_synth_ct.c's phantom; family 2: another appearance
 * (AvmSynthCt2: blood 200-600 HU with a gradient, wall and leaflets 60-120 HU, noise SD 10-60 HU
 * partly correlated, blur 0.3-1.2 mm, voxels 0.3-1.0 x 0.5-1.25 mm, calcium of 500-2000 HU on the
 * leaflets or the annulus in 40 % of cases, fat, soft tissue and a neighbouring chamber), in the
 * same pose convention. The caller destroys both volumes. */
AVM_API AvmStatus avm_synth_render_ct(AvmContext* ctx, const AvmSynthCase* c, AvmVolume** ct, AvmVolume** labels);

/* Folder name of a case: "case_0007" (4 digits at least). Returns snprintf's length. */
AVM_API int avm_synth_case_name(int case_index, char* buffer, size_t capacity);

/* Write one case (all files listed at the top) into case_dir (created when missing). split
 * is "train"/"val"/"test" (recorded in truth.json). A previous truth.json is removed first;
 * on failure the files this call wrote are removed again, so the folder never looks complete
 * when it is not. progress may be NULL. */
AVM_API AvmStatus avm_synth_write_case(AvmContext* ctx, const AvmSynthOptions* options, int case_index,
                                       const char* split, const char* case_dir, AvmSynthProgressFn progress,
                                       void* user);

/* Write a whole cohort into out_dir (created when missing): out_dir/case_0000 ... and then
 * out_dir/cohort.json (seed, count, options, split lists) and out_dir/manifest.csv
 * (case,split,dir). progress may be NULL. */
AVM_API AvmStatus avm_synth_cohort(AvmContext* ctx, const AvmSynthOptions* options, const char* out_dir,
                                   AvmSynthProgressFn progress, void* user);

#ifdef __cplusplus
}
#endif
#endif /* AVM_SYNTH_H */
