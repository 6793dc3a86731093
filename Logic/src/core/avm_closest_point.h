/* Private: the library's one closest-point-on-a-triangle kernel (and on a segment), used by
 * the BVH's queries (avm_bvh.c), the CT phantom's leaflet occupancy (synth/avm_synth_ct.c) and the
 * fit's polylines (fit/avm_fit_polyline.c, avm_fit_drawn.c, avm_fit_targets.c, avm_fit_quality.c; stage 6's
 * curves through avm_fit_polyline.c). */
#ifndef AVM_CLOSEST_POINT_H
#define AVM_CLOSEST_POINT_H

#ifdef __cplusplus
extern "C" {
#endif

/* Closest point to p on the segment [a, b] into out: a + t (b - a) with t = (p - a).(b - a) / |b - a|^2
 * clamped to [0, 1], which it returns; a zero-length segment gives a (t = 0). */
double avm_closest_point_on_segment(const double p[3], const double a[3], const double b[3], double out[3]);

/* Closest point to p on triangle (a, b, c) into out, exact up to rounding (C. Ericson,
 * Real-Time Collision Detection, Morgan Kaufmann 2005, section 5.1.5: the Voronoi regions of
 * the vertices, edges and face). A degenerate triangle (|ab x ac|^2 <= 1e-24 (|ab|^2 + |ac|^2)^2)
 * is treated as its three edges: the answer is the nearest point on one of them. */
void avm_closest_point_on_triangle(const double p[3], const double a[3], const double b[3], const double c[3],
                                   double out[3]);

#ifdef __cplusplus
}
#endif
#endif
