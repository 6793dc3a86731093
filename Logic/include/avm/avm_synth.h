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
} AvmSynthOptions;

/* Fill options with the defaults listed in AvmSynthOptions. */
AVM_API void avm_synth_options_default(AvmSynthOptions* options);

/* Check options (count 1..100000, noise 0..2 mm, target_triangles 2000..4000000); fails with a message. */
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

/* One calcium nodule: a sphere centred on leaflet `leaflet` at (s, t). */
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

/* Everything sampled for one case (a pure function of seed and case index). */
typedef struct AvmSynthCase {
  uint64_t seed;
  int case_index;
  int male;                        /* sex, 50/50 */
  double annulus_diameter_mm;      /* sampled diameters (FACTS.md, Davis 2014, truncated at mean +- 2 SD) */
  double sinus_diameter_mm;
  double stj_diameter_mm;
  AvmValveShape shape;             /* the valve in its own frame */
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
} AvmSynthCase;

/* Sample the parameters of case case_index of the cohort with this seed (no files, no memory). */
AVM_API void avm_synth_sample_case(uint64_t seed, int case_index, AvmSynthCase* out);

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
} AvmSynthMeasures;

/* Compute the derived measures of a case's clean (noise-free) shape. */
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
 * on the case's CT grid. The caller destroys both volumes. */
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
