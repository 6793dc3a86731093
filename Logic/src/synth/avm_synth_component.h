/* Private: one component (the wall or a leaflet) of a synthetic case as the Delaunay mesher
 * samples it, shared by avm_synth_component.c (tables and random fields), avm_synth_sampling.c
 * (points), avm_synth_triangulate.c (triangles), avm_synth_surface.c and avm_synth_curves.c.
 *
 * Each component is sampled in its parameter rectangle: the wall (u, v) = (phi, z), a leaflet
 * (u, v) = (s, t). Points are drawn with a 3D density that varies smoothly by a factor 3..5
 * (acceptance proportional to the density times the area element |X_u x X_v|) and kept apart
 * by a variable-radius Poisson-disc test, so triangles are uneven but not slivers. They are
 * triangulated by vtkDelaunay2D in flat coordinates that roughly preserve 3D lengths:
 *   wall    (x, y) = (phi * mean radius, z), periodic in x (points near the seam are
 *           replicated across it and only triangles whose centroid lies in one period kept);
 *   leaflet (x, y) = (arc length of the mid-line t = 1/2 up to s, t * w(s)) with w(s) the
 *           attachment-to-free-edge length, a lens whose two corners are the commissures
 *           (one vertex each, so no degenerate triangles where the parametrisation collapses).
 * Points then get the surface noise (a smooth random normal displacement plus white normal
 * jitter) and the case pose. The geometry comes from AvmSynthGeometry, so both families use it.
 */
#ifndef AVM_SYNTH_COMPONENT_H
#define AVM_SYNTH_COMPONENT_H

#include "avm_synth_internal.h"

#define TAB 512     /* leaflet domain tables along s */
#define GRID_U 129  /* area element and field normalisation grid */
#define GRID_V 65
#define FIELD_TERMS 4
#define DISC_FRACTION 0.55 /* Poisson-disc radius as a fraction of the local target edge length */

/* value = offset + scale * sum_i amp_i cos(ku_i * a + kv_i * b + phase_i) over field coordinates (a, b). */
typedef struct SmoothField {
  double amp[FIELD_TERMS], ku[FIELD_TERMS], kv[FIELD_TERMS], phase[FIELD_TERMS];
  double offset, scale;
} SmoothField;

typedef struct Component {
  const AvmSynthGeometry* geom;
  int id;      /* AVM_COMPONENT_* */
  int leaflet; /* 0..2, -1 for the wall */
  double u0, u1, v0, v1;
  double xs[TAB + 1], ws[TAB + 1]; /* leaflet: flat x(s) and width w(s) at s = i / TAB */
  double width_max;
  double mean_radius, perimeter;   /* wall */
  double jac[GRID_U * GRID_V];     /* |X_u x X_v| at the grid nodes */
  double jac_max, area;
  SmoothField density; /* normalised to [-1, 1] */
  double log_half_factor;
  SmoothField noise;   /* normalised to area-weighted mean 0, SD 1 */
  double density_integral; /* integral of the density over the surface, mm^2 */
} Component;

typedef struct Sample {
  double u, v, x, y;
} Sample;

typedef struct SampleList {
  size_t n, cap;
  Sample* a;
} SampleList;

/* Component geometry and fields (avm_synth_component.c). */
void synth_comp_point(const Component* c, double u, double v, double p[3]);
double synth_clampd(double v, double lo, double hi);
double synth_table_at(const double* table, double s);
double synth_leaflet_s_of_x(const Component* c, double x);
void synth_comp_flat(const Component* c, double u, double v, double xy[2]);
double synth_comp_density(const Component* c, double u, double v);
double synth_comp_noise(const Component* c, double u, double v);
void synth_comp_tangents(const Component* c, double u, double v, double tu[3], double tv[3]);
void synth_comp_normal(const Component* c, double u, double v, double n[3]);
double synth_comp_jacobian(const Component* c, double u, double v);
/* Build component id of the case; its random fields come first from the component's stream,
 * which the caller continues to use for the points. NULL when out of memory. */
Component* synth_component_create(const AvmSynthCase* cs, const AvmSynthGeometry* geom, int id, AvmRng* rng);

/* Points (avm_synth_sampling.c). */
int synth_samples_push(SampleList* l, double u, double v, const double xy[2]);
int synth_boundary_line(const Component* c, AvmRng* rng, double rho_scale, double v_fixed, int closed, SampleList* out);
int synth_interior_points(const Component* c, AvmRng* rng, double rho_scale, size_t wanted, SampleList* pts);

/* Triangles (avm_synth_triangulate.c). */
AvmStatus synth_triangulate_leaflet(AvmContext* ctx, const Component* c, const SampleList* pts, int32_t** tris, size_t* n_tris);
AvmStatus synth_triangulate_wall(AvmContext* ctx, const Component* c, const SampleList* pts, double band, int32_t** tris,
                                 size_t* n_tris);
int synth_flip_to_3d_delaunay(const double* P, const SampleList* pts, double period, int32_t* tris, size_t nt);

/* Surface point of (u, v) with the smooth noise (no white jitter), in the valve frame (avm_synth_surface.c). */
void synth_noisy_point(const Component* c, double sigma_smooth, double u, double v, double p[3], double n[3]);

/* The four components of a case with their tables and random fields, built once and shared
 * by the surfaces, the curves and the landmarks. */
struct AvmSynthModel {
  AvmSynthCase cs;
  AvmSynthGeometry geom;
  Component* comps[AVM_COMPONENT_COUNT];
  AvmRng after_fields[AVM_COMPONENT_COUNT]; /* each component's stream after its fields */
};

#endif
