/* Private helpers shared by the synthetic cohort sources (avm_synth*.c, avm_synth_delaunay.cxx). */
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
  AVM_STREAM_SURFACE = 16, /* + component (0 wall, 1..3 leaflets) */
  AVM_STREAM_CURVES = 32,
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

/* A clean structured triangulation of leaflet k in the valve frame (ns x nt grid over (s, t),
 * zero-area triangles at the commissure corners dropped), for rendering the CT. */
AvmStatus avm_synth_leaflet_grid(AvmContext* ctx, const AvmValveShape* shape, int k, int ns, int nt, double** xyz,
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
