/* A parametric aortic root and valve: the one shape model behind the quad template
 * (default parameters, structured sampling) and the synthetic cohort (random
 * parameters, irregular sampling).
 *
 * Valve frame: z is the valve axis from the ventricle (inflow) to the aorta (outflow),
 * z = 0 is the hinge (basal ring) plane, the origin is on the axis. Angles phi are
 * measured about z from +x. Sinus k lies between commissure k-1,k and commissure k,k+1;
 * leaflet k sits in sinus k. Lengths in mm.
 *
 * Wall:      radius r(phi, z) = base radius (annulus -> STJ, linear in z between hinge and
 *            commissure height) + sinus bulge * sin(pi z / Hc) * cos^2(pi/2 * local(phi)),
 *            where local(phi) in [-1, 1] runs commissure -> sinus middle -> commissure.
 * Crown:     the attachment curve z_att(phi) = h_k + (Hc - h_k) * |local(phi)|^crown_exponent,
 *            a scalloped closed loop through the hinges (bottom) and commissures (top).
 * Leaflet k: X(s, t) for s in [0, 1] from commissure k-1,k to commissure k,k+1 and t in [0, 1]
 *            from the attachment curve (t = 0) to the free edge (t = 1), with a belly that
 *            sags towards the ventricle; open valves pull the free edge towards the wall.
 */
#ifndef AVM_VALVE_SHAPE_H
#define AVM_VALVE_SHAPE_H

#include "avm_core.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct AvmValveShape {
  double annulus_radius;        /* mm, radius of the basal ring at z = 0 */
  double stj_radius;            /* mm, sinotubular junction radius at z = commissure_height */
  double sinus_bulge;           /* mm, extra radius at mid-sinus, mid-height */
  double commissure_height;     /* mm, commissures above the hinge plane (Hc) */
  double hinge_offset[3];       /* mm, per-leaflet hinge height h_k (asymmetry), usually ~0 */
  double commissure_angle[3];   /* rad, commissure k,k+1 at angle commissure_angle[k] */
  double crown_exponent;        /* shape of the attachment scallop, 1 = V, 2 = U */
  double lvot_length;           /* mm of wall tube below the hinge plane (inflow rim) */
  double aorta_length;          /* mm of wall tube above the commissures (outflow rim) */
  double opening;               /* 0 closed (coapting) .. 1 fully open */
  double coaptation_depth;      /* mm, free edge centre below the commissure height, closed */
  double belly_sag;             /* mm, leaflet belly displacement towards the ventricle */
  double leaflet_thickness;     /* mm, for CT rendering and FE export */
  double wall_thickness;        /* mm */
} AvmValveShape;

/* A typical adult valve: annulus 24.4 mm, sinus 32.4 mm, STJ 25 mm diameters (the adult male
 * means of Davis et al., J Cardiovasc Magn Reson 2014;16:9). */
AVM_API void avm_valve_shape_default(AvmValveShape* shape);

/* Check parameters are finite and inside plausible bounds; fails with a message. */
AVM_API AvmStatus avm_valve_shape_validate(AvmContext* ctx, const AvmValveShape* shape);

/* Local sinus coordinate of angle phi: sets *sinus (0..2) and returns local in [-1, 1]. */
AVM_API double avm_valve_local_phi(const AvmValveShape* shape, double phi, int* sinus);

/* Height of the attachment (crown) curve at angle phi. */
AVM_API double avm_valve_crown_z(const AvmValveShape* shape, double phi);

/* Wall radius at (phi, z). */
AVM_API double avm_valve_wall_radius(const AvmValveShape* shape, double phi, double z);

/* Wall point at (phi, z) in the valve frame. */
AVM_API void avm_valve_wall_point(const AvmValveShape* shape, double phi, double z, double xyz[3]);

/* Angle of the start (s = 0) and end (s = 1) commissures of sinus/leaflet k, end > start. */
AVM_API void avm_valve_sinus_span(const AvmValveShape* shape, int k, double* phi_start, double* phi_end);

/* Point of leaflet k at (s, t) in the valve frame. */
AVM_API void avm_valve_leaflet_point(const AvmValveShape* shape, int k, double s, double t, double xyz[3]);

/* Landmarks in the valve frame: hinge of leaflet k, commissure k,k+1. */
AVM_API void avm_valve_hinge_point(const AvmValveShape* shape, int k, double xyz[3]);
AVM_API void avm_valve_commissure_point(const AvmValveShape* shape, int k, double xyz[3]);

#ifdef __cplusplus
}
#endif
#endif /* AVM_VALVE_SHAPE_H */
