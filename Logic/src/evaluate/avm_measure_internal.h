/* Private: the pieces of the valve measurements (avm_measure.h) shared by avm_measure.c
 * (frame, contours, lengths) and avm_measure_leaflets.c (orifice, open/closed, coaptation). */
#ifndef AVM_MEASURE_INTERNAL_H
#define AVM_MEASURE_INTERNAL_H

#include "avm/avm_measure.h"

#ifdef __cplusplus
extern "C" {
#endif

/* The annular frame: origin P, axis n, and in-plane unit vectors e1, e2 (n = e1 x e2). */
typedef struct AvmMeasureFrame {
  double p[3], n[3], e1[3], e2[3];
} AvmMeasureFrame;

/* Height of x above the frame's plane. */
double avm_measure_height(const AvmMeasureFrame* f, const double x[3]);

/* Orifice area and opening seen along f's axis, and closed (avm_measure.h); lg are the three
 * leaflet grids, commissures the node ids of C01 C12 C20. Fails only for memory. */
AvmStatus avm_measure_orifice(AvmContext* ctx, const AvmQuadMesh* mesh, const AvmComponentGrid* const lg[3],
                              const AvmMeasureFrame* f, const int32_t commissures[3], AvmValveMeasures* m);

/* Coaptation heights per leaflet by the contact criterion (avm_measure.h), whatever the valve's state. */
void avm_measure_coaptation(const AvmQuadMesh* mesh, const AvmComponentGrid* const lg[3], const AvmMeasureFrame* f,
                            double contact, const int32_t commissures[3], double coaptation_height[3]);

#ifdef __cplusplus
}
#endif
#endif
