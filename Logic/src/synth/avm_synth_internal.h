/* Private helpers shared by the synthetic cohort sources. Layers, lowest first (each uses only
 * those above it in this list):
 *   avm_synth_rng.c       the random streams; avm_synth_options.c: options, splits, names
 *   avm_synth_frame.c     the valve-to-LPS pose
 *   avm_synth_family2.c   family 2's shape; avm_synth_geometry.c: either family's geometry
 *   avm_synth_component.c, _sampling.c, _triangulate.c, avm_synth_delaunay.cxx: one surface
 *   avm_synth_surface.c (the case model, its surfaces), avm_synth_curves.c (curves, landmarks),
 *   avm_synth_segmesh.c + avm_synth_segmesh_vtk.cxx + avm_synth_sheet.c (the segmentation mesher)
 *   avm_synth_params.c, avm_synth_params2.c (case sampling), avm_synth_measures*.c (truth),
 *   avm_synth_raster.c (the geometry on a voxel grid), avm_synth_filter.c (blur),
 *   avm_synth_ct.c (family 1's CT phantom), avm_synth_ct2.c (family 2's)
 *   avm_synth_truth*.c (truth.json), avm_synth.c (options, case folders, cohort files). */
#ifndef AVM_SYNTH_INTERNAL_H
#define AVM_SYNTH_INTERNAL_H

#include "avm/avm_synth.h"

#ifdef __cplusplus
extern "C" {
#endif

#include "avm_vec3.h"
#define AVM_SYNTH_PI AVM_PI

/* xoshiro256** state seeded through splitmix64; lives on the caller's stack (no globals). */
typedef struct AvmRng {
  uint64_t s[4];
  int has_spare;
  double spare;
} AvmRng;

/* Independent random streams of one case: each purpose draws from its own stream so that,
 * e.g., turning the CT off does not change the surfaces. */
enum AvmSynthStream {
  AVM_STREAM_PARAMETERS = 1,
  AVM_STREAM_SPLIT = 2,
  AVM_STREAM_PARAMETERS_FAMILY2 = 3,
  AVM_STREAM_SURFACE = 16, /* + component (0 wall, 1..3 leaflets) */
  AVM_STREAM_CURVES = 32,
  AVM_STREAM_MESHER = 40, /* the segmentation mesher's settings */
  AVM_STREAM_LANDMARKS = 33,
  AVM_STREAM_CT_NOISE = 48
};

/* Seed a stream from (seed, case_index, stream). */
void avm_rng_init(AvmRng* rng, uint64_t seed, uint64_t case_index, uint64_t stream);
/* Next 64 random bits. */
uint64_t avm_rng_next(AvmRng* rng);
/* Uniform double in [0, 1) with 53 random bits. */
double avm_rng_uniform(AvmRng* rng);
/* Uniform double in [lo, hi). */
double avm_rng_range(AvmRng* rng, double lo, double hi);
/* Uniform integer in lo..hi inclusive. */
int avm_rng_int(AvmRng* rng, int lo, int hi);
/* Standard normal deviate (Marsaglia polar method, the spare kept in the state). */
double avm_rng_normal(AvmRng* rng);

/* Delaunay triangulation of n 2D points (xy interleaved) by vtkDelaunay2D. *triangles is
 * malloc'ed (3 ids per triangle, free() it); points closer than about 1e-9 of the bounds may
 * be left unused. */
AvmStatus avm_synth_triangulate_2d(AvmContext* ctx, size_t n_points, const double* xy, int32_t** triangles,
                                   size_t* n_triangles);

/* ------------------------------------------------------------------ geometry of either family */

enum { AVM_SYNTH2_FE_TABLE = 256 };

/* The clean valve of a case in its frame, whichever family made it. Family 2 keeps its free
 * edges' arc-length tables here (built once by avm_synth_geometry_init). */
typedef struct AvmSynthGeometry {
  int family;
  const AvmValveShape* shape;   /* family 1 */
  const AvmSynthShape2* shape2; /* family 2 */
  double wall_z0, wall_z1;      /* inflow and outflow rims */
  double fe_u[3][AVM_SYNTH2_FE_TABLE + 1]; /* family 2: free-edge parameter at arc-length fraction i / TABLE */
} AvmSynthGeometry;

/* Fill g for case c (which must outlive g: g points into it). */
void avm_synth_geometry_init(const AvmSynthCase* c, AvmSynthGeometry* g);
/* Check the case's shape parameters (either family); fails with a message. */
AvmStatus avm_synth_geometry_validate(AvmContext* ctx, const AvmSynthCase* c);
double avm_synth_geom_wall_radius(const AvmSynthGeometry* g, double phi, double z);
void avm_synth_geom_wall_point(const AvmSynthGeometry* g, double phi, double z, double xyz[3]);
void avm_synth_geom_leaflet_point(const AvmSynthGeometry* g, int k, double s, double t, double xyz[3]);
void avm_synth_geom_hinge_point(const AvmSynthGeometry* g, int k, double xyz[3]);
void avm_synth_geom_commissure_point(const AvmSynthGeometry* g, int k, double xyz[3]);
/* Angles of leaflet k's start (s = 0) and end (s = 1) commissures, end > start. */
void avm_synth_geom_sinus_span(const AvmSynthGeometry* g, int k, double* phi_start, double* phi_end);

/* A coronary artery's lumen in the valve frame (both families' CT phantoms): the cylinder of the
 * given radius around the segment from start along the unit direction dir, length long. */
typedef struct AvmSynthTube {
  double start[3], dir[3], length, radius;
} AvmSynthTube;
/* Coronary a's lumen: from the axis at height z (inside the lumen, so that the ostium opens into the
 * sinus) at azimuth phi and rise (radians) through the wall (its radius wall_radius there, its
 * thickness wall) and a->length_mm beyond it, a->diameter_mm wide. */
void avm_synth_coronary_tube(const AvmSynthCoronary* a, double phi, double rise, double z, double wall_radius,
                             double wall, AvmSynthTube* tube);
/* Whether the valve-frame point v lies inside one of the n tubes. */
int avm_synth_in_tubes(const AvmSynthTube* tubes, int n, const double v[3]);

/* Family 2's shape (avm_synth_family2.c; formulas in avm_synth.h at AvmSynthShape2). */
double avm_synth2_wall_radius(const AvmSynthShape2* s, double phi, double z);
void avm_synth2_wall_point(const AvmSynthShape2* s, double phi, double z, double xyz[3]);
void avm_synth2_sinus_span(const AvmSynthShape2* s, int k, double* phi_start, double* phi_end);
void avm_synth2_attachment_point(const AvmSynthShape2* s, int k, double sparam, double xyz[3]);
/* The free edge before its arc-length parametrisation, u in [0, 1]. */
void avm_synth2_free_edge_raw(const AvmSynthShape2* s, int k, double u, double xyz[3]);
/* fe_u[i] = the raw parameter u at arc-length fraction i / AVM_SYNTH2_FE_TABLE of leaflet k's free edge. */
void avm_synth2_free_edge_table(const AvmSynthShape2* s, int k, double fe_u[AVM_SYNTH2_FE_TABLE + 1]);
void avm_synth2_leaflet_point(const AvmSynthShape2* s, const double* fe_u, int k, double sparam, double t, double xyz[3]);
double avm_synth2_wall_z0(const AvmSynthShape2* s);
double avm_synth2_wall_z1(const AvmSynthShape2* s);

/* The pose of a case: the rotation Rz(azimuth) Ry(tilt) Rz(twist) (degrees in c) into c->rotation,
 * and a translation that puts the valve-frame point (0, 0, centre_z) at a random place at least
 * margin mm inside every face of the case's CT grid (avm_synth_frame.c). */
void avm_synth_sample_pose(AvmRng* rng, AvmSynthCase* c, double centre_z, double margin);

/* Family 2's sampling and truth (avm_synth_params2.c, avm_synth_measures2.c). */
void avm_synth2_sample_case(uint64_t seed, int case_index, AvmSynthCase* c);
void avm_synth2_measures(const AvmSynthCase* c, AvmSynthMeasures* m);
/* Diameter of the circle through three points (0 when they are collinear). */
double avm_synth_circumcircle_diameter(const double a[3], const double b[3], const double c[3]);

/* truth.json of a case (avm_synth_truth.c); the JSON writer (root is consumed: deleted here)
 * and the seed field the cohort files share. */
struct AvmSynthSegmeshReport;
AvmStatus avm_synth_write_truth(AvmContext* ctx, const AvmSynthOptions* opt, const AvmSynthCase* c, const char* split,
                                AvmSurface* const surfaces[4], const AvmPolyline* const curves[8], const int reversed[8],
                                const struct AvmSynthSegmeshReport* mesher, const char* path);
struct cJSON;
/* Family 2's valve_shape object, and its measures' extra fields and definitions (avm_synth_truth2.c). */
#define AVM_SYNTH2_GENERATOR "family 2: lofted Fourier root and lofted leaflets, version 1"
struct cJSON* avm_synth2_json_shape(const AvmSynthShape2* s);
/* The segmentation mesher's settings and its errors against the exact geometry. */
struct cJSON* avm_synth_json_segmesh(const struct AvmSynthSegmeshReport* r);
/* Family 2's CT appearance (truth.json "ct"). */
struct cJSON* avm_synth2_json_ct(const AvmSynthCt2* e);
void avm_synth2_json_measures(struct cJSON* o, const AvmSynthMeasures* m);
/* The measures' fields both families have from avm_measure.h's definitions (hinge-plane annulus,
 * sinus diameters, intercommissural distances, closed), without definitions. */
void avm_synth_json_exact_measures(struct cJSON* o, const AvmSynthMeasures* m);
AvmStatus avm_synth_write_json(AvmContext* ctx, struct cJSON* root, const char* path);
void avm_synth_json_add_seed(struct cJSON* obj, uint64_t seed);

/* ------------------------------------------------------------------ rasterising (avm_synth_raster.c) */

/* An axis-aligned LPS voxel grid (identity direction), x fastest. */
typedef struct AvmSynthGrid {
  int32_t dims[3];
  double origin[3], spacing[3];
} AvmSynthGrid;

/* The voxel index box [i0, i1] (inclusive, clamped to the grid) of the LPS box [lo, hi]; 0 when no voxel
 * centre lies in it. */
int avm_synth_grid_box(const AvmSynthGrid* g, const double lo[3], const double hi[3], int32_t i0[3], int32_t i1[3]);

/* Voxel index -> valve frame: v = A ijk + b. */
void avm_synth_grid_to_valve(const AvmSynthCase* cs, const AvmSynthGrid* g, double A[9], double b[3]);

enum { AVM_SYNTH_TABLE_PHI = 512, AVM_SYNTH_TABLE_Z = 256 };
/* The wall radius tabulated over phi in [0, 2 pi) and z in [z0, z1] (clamped outside), row z by
 * row z. avm_synth_wall_table_create fills one from family 2's geometry; family 1's CT fills its
 * own from the shape-1 wall (avm_synth_ct.c); both read it through avm_synth_wall_table_radius. */
typedef struct AvmSynthWallTable {
  double z0, z1;
  double* r;
} AvmSynthWallTable;
AvmStatus avm_synth_wall_table_create(AvmContext* ctx, const AvmSynthGeometry* geom, double z0, double z1, AvmSynthWallTable* t);
void avm_synth_wall_table_destroy(AvmSynthWallTable* t);
double avm_synth_wall_table_radius(const AvmSynthWallTable* t, double phi, double z);

/* Per voxel of g the distance to the nearest leaflet sheet (dist, INFINITY beyond margin) and
 * that leaflet (which, 0..2). */
AvmStatus avm_synth_leaflet_distances(AvmContext* ctx, const AvmSynthCase* cs, const AvmSynthGeometry* geom,
                                      const AvmSynthGrid* g, double margin, float* dist, uint8_t* which);

/* Separable Gaussian blur of sigma_mm (per axis in voxels, radius ceil(3 sigma) up to 32 voxels,
 * edges replicated) in place (avm_synth_filter.c). */
AvmStatus avm_synth_blur(AvmContext* ctx, float* hu, const int32_t dims[3], const double spacing[3], double sigma_mm);

/* Family 2's CT phantom and label map (avm_synth_ct2.c). */
AvmStatus avm_synth2_render_ct(AvmContext* ctx, const AvmSynthCase* cs, AvmVolume** ct, AvmVolume** labels);

/* ------------------------------------------------------------------ the segmentation mesher */

typedef struct AvmSynthModel AvmSynthModel;

/* Its settings, drawn per case (avm_synth_segmesh.c). */
typedef struct AvmSynthSegmeshSettings {
  double voxel_mm;          /* label map voxel, 0.3..0.6 mm */
  int smoothing_iterations; /* windowed sinc, 10..30 */
  double passband;          /* windowed sinc pass band, 0.02..0.15 (log-uniform) */
  int decimate_pro;         /* 1 vtkDecimatePro, 0 vtkQuadricDecimation */
  long total_triangles;     /* over the four surfaces */
} AvmSynthSegmeshSettings;

/* What the segmentation mesher made and how far it is from the exact geometry (for truth.json). */
typedef struct AvmSynthSegmeshReport {
  int valid;                            /* 0 for the Delaunay mesher */
  AvmSynthSegmeshSettings settings;
  double slab_thickness_mm;             /* leaflet label slab, max(thickness, 1.5 voxels) */
  double sheet_mean_mm[3], sheet_p95_mm[3], sheet_max_mm[3]; /* mid-surface vertices -> exact sheet */
  double sheet_uncovered_max_mm[3];     /* exact sheet -> mid-surface (the boundary's shortfall) */
  double wall_mean_mm, wall_max_mm;     /* wall vertices -> exact wall, radially */
} AvmSynthSegmeshReport;

void avm_synth_segmesh_settings(const AvmSynthCase* cs, const AvmSynthOptions* o, AvmSynthSegmeshSettings* p);

/* The four surfaces of a model by the segmentation mesher; report (may be NULL) is filled. */
AvmStatus avm_synth_segmesh_surfaces(AvmContext* ctx, const AvmSynthModel* m, const AvmSynthOptions* options,
                                     AvmSurface* out[AVM_COMPONENT_COUNT], AvmSynthSegmeshReport* report);

/* As avm_synth_model_surfaces, with the mesher's report (zeroed, valid = 0, for Delaunay). */
AvmStatus avm_synth_model_surfaces_report(AvmContext* ctx, const AvmSynthModel* model, const AvmSynthOptions* options,
                                          AvmSurface* out[AVM_COMPONENT_COUNT], AvmSynthSegmeshReport* report);

/* Sheet repairs (avm_synth_sheet.c). A new surface of the triangles with keep[t] != 0. */
AvmSurface* avm_synth_sheet_subset(AvmContext* ctx, const AvmSurface* s, const unsigned char* keep);
/* Cut away edges on more than two triangles and pinched vertices, keep the largest piece;
 * consumes s; NULL (message in ctx) when nothing is left or out of memory. */
AvmSurface* avm_synth_sheet_repair(AvmContext* ctx, AvmSurface* s);
void avm_synth_sheet_vector_area(const AvmSurface* s, double out[3]);
/* Reverse every triangle when want < 0; consumes s. */
AvmSurface* avm_synth_sheet_orient(AvmContext* ctx, AvmSurface* s, double want);
/* Sum over triangles of 2 x area x (normal . direction away from the axis line). */
double avm_synth_sheet_outwardness(const AvmSurface* s, const double axis_point[3], const double axis[3]);

/* A clean structured triangulation of leaflet k in the valve frame (ns x nt grid over (s, t),
 * zero-area triangles at the commissure corners dropped), for rendering the CT. */
AvmStatus avm_synth_leaflet_grid(AvmContext* ctx, const AvmSynthGeometry* g, int k, int ns, int nt, double** xyz,
                                 size_t* n_points, int32_t** triangles, size_t* n_triangles);

/* A case's surface model (component tables and random fields), built once per case and
 * shared by the surfaces, curves and landmarks (avm_synth_surface.c). */
typedef struct AvmSynthModel AvmSynthModel;
AvmStatus avm_synth_model_create(AvmContext* ctx, const AvmSynthCase* c, AvmSynthModel** out);
void avm_synth_model_destroy(AvmSynthModel* model);
/* As avm_synth_case_surfaces / _curves / _landmarks, on a model. */
AvmStatus avm_synth_model_surfaces(AvmContext* ctx, const AvmSynthModel* model, const AvmSynthOptions* options,
                                   AvmSurface* out[AVM_COMPONENT_COUNT]);
AvmStatus avm_synth_model_curves(AvmContext* ctx, const AvmSynthModel* model, const AvmSynthOptions* options,
                                 AvmPolyline* out[AVM_SYNTH_CURVE_COUNT], int reversed[AVM_SYNTH_CURVE_COUNT]);
AvmStatus avm_synth_model_landmarks(AvmContext* ctx, const AvmSynthModel* model, const AvmSynthOptions* options,
                                    AvmLandmarks** out);

#ifdef __cplusplus
}
#endif
#endif
