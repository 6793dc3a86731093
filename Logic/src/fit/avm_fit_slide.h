/* Private to stage 6 (avm_fit_barrier.c): the target curves along which the quality stage slides
 * boundary nodes (avm_fit_slide.c). Not installed. */
#ifndef AVM_FIT_SLIDE_H
#define AVM_FIT_SLIDE_H

#include "avm_fit_internal.h"

#ifdef __cplusplus
extern "C" {
#endif

/* The target curves as given (the raw polylines, duplicates dropped; a loop repeats its first point
 * at the end; avm_fit_internal.h's AvmFitCurve, evaluated by avm_fit_curve_eval and
 * avm_fit_curve_param_of_point), and which node slides along which. */
typedef struct AvmFitSlide {
  AvmFitCurve curve[AVM_FIT_CURVE_COUNT];
  int8_t* node_curve; /* per node: the curve it slides along (AVM_FIT_CURVE_*), or -1: it does not */
} AvmFitSlide;

/* Which nodes slide along which curve: every node of a template node set with a target curve
 * (avm_template_target_curve) except the two end nodes of an open set (commissure ends), nodes in
 * two such sets and landmark nodes (hinges, commissures), which stay. The rims are loops. Each
 * curve is put in a canonical order from the nodes' positions x (3 per node), so that the result
 * does not depend on the direction the curve was drawn in or on a loop's first point. Fails
 * only when out of memory; a curve missing from t gives no sliding nodes. avm_fit_slide_free()
 * releases it (also after a failure). */
AvmStatus avm_fit_slide_init(AvmFitSlide* sl, AvmContext* ctx, size_t n_nodes, const double* x,
                             const AvmQuadMesh* templ, const AvmFitTargets* t);
void avm_fit_slide_free(AvmFitSlide* sl);

#ifdef __cplusplus
}
#endif
#endif
