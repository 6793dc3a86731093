/* Clinical measurements of a valve mesh in the template layout (fitted, predicted or
 * generated: the fixed node ids make every measure a function of named nodes and rows).
 *
 * Frame: the hinge plane passes through the centroid P of the hinges H0 H1 H2 with unit
 *   normal n = unit((H1 - H0) x (H2 - H0)), signed so that the commissures lie on its positive
 *   side ((C - P).n > 0): n is the valve axis direction, inflow to outflow. "Height" of a point
 *   X is (X - P).n. The axis is the line through the annulus centroid along n.
 * Level contour at height h: for every wall column, the point where the column (a polyline
 *   over the wall rows) crosses the plane at height h (linear interpolation), giving a closed
 *   polygon of wall_columns points.
 * Annulus (virtual basal ring): the level contour at height 0 (the hinge plane).
 *   perimeter L, area A (in-plane shoelace), D_perimeter = L / pi, D_area = 2 sqrt(A / pi);
 *   D_min / D_max: over every contour vertex p, the chord through the contour centroid c along
 *   (p - c), |p - c| + distance from c to the opposite crossing of the contour; min and max.
 * Sinus diameters: per sinus k (wall columns between its two commissures), 2 x the largest
 *   distance from the axis of a wall node between the hinge plane and the mean commissure
 *   height (the shape model's sinus diameter, at mid-sinus); sinus_diameter is their mean.
 * STJ diameter: D_area of the wall's contour in the commissure plane (through C01 C12 C20).
 * Commissure heights: (C - P).n for C01, C12, C20.
 * Intercommissural distances: |C01 - C12|, |C12 - C20|, |C20 - C01|.
 * Geometric height of leaflet k: length of the polyline of its middle column, from the hinge
 *   (row 0) to the free-edge centre (last row).
 * Free-edge length of leaflet k: polyline from its start commissure through the free-edge
 *   nodes to its end commissure (leaflet 0: C20 -> C01, 1: C01 -> C12, 2: C12 -> C20); the
 *   mesh's free edge stops commissure_gap short of the commissures, the end segments close it.
 * Effective height of leaflet k: height (along n) of its free-edge centre node above the
 *   hinge plane (Bierbach 2010 measure it to the central coaptation point).
 * Coaptation: a leaflet node coapts when it lies within contact_distance of another leaflet's
 *   surface (closest point on the quads, each split into two triangles) and farther than
 *   AVM_MEASURE_COMMISSURE_ZONE x contact_distance from every commissure landmark (there the
 *   leaflets meet at the wall, open or closed: with the template's commissure gap of 0.018 the
 *   neighbouring leaflets' side columns are within 1 mm of each other). Coaptation height of
 *   leaflet k = (max - min) height of its coapting nodes (the axial extent of its coaptation
 *   zone), 0 when it has none. The valve is reported closed when every leaflet coapts.
 */
#ifndef AVM_MEASURE_H
#define AVM_MEASURE_H

#include "avm_geometry.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct AvmValveMeasures {
  double annulus_min_diameter, annulus_max_diameter;    /* mm */
  double annulus_area, annulus_area_diameter;           /* mm^2, mm */
  double annulus_perimeter, annulus_perimeter_diameter; /* mm */
  double sinus_diameter;                                /* mm, mean of the three sinuses */
  double sinus_diameters[3];                            /* mm per sinus (leaflet) 0, 1, 2 */
  double stj_diameter;                                  /* mm, area-derived at commissure level */
  double commissure_height[3];                          /* mm: C01, C12, C20 */
  double intercommissural_distance[3];                  /* mm: C01-C12, C12-C20, C20-C01 */
  double geometric_height[3];                           /* mm per leaflet */
  double free_edge_length[3];                           /* mm per leaflet */
  double effective_height[3];                           /* mm per leaflet */
  double coaptation_height[3];                          /* mm per leaflet, 0 when not coapting */
  int closed;                                           /* every leaflet coapts */
  double contact_distance;                              /* mm, the threshold used */
  double hinge_plane_point[3], axis[3];                 /* P and n */
} AvmValveMeasures;

/* Default contact distance for coaptation: 1.0 mm (about twice the leaflet thickness). */
#define AVM_MEASURE_DEFAULT_CONTACT_MM 1.0
/* Radius, in contact distances, of the zone around each commissure left out of coaptation. */
#define AVM_MEASURE_COMMISSURE_ZONE 2.0

/* Measure a template-layout mesh (wall + 3 leaflet grids, landmarks H0..H2, C01 C12 C20,
 * node sets leaflet{k}_free_edge). contact_distance <= 0 selects the default. Fails with a
 * message naming the missing landmark/grid, or AVM_ERR_NUMERIC for degenerate geometry
 * (collinear hinges, a level plane the wall does not cross). */
AVM_API AvmStatus avm_measure_valve(AvmContext* ctx, const AvmQuadMesh* mesh, double contact_distance,
                                    AvmValveMeasures* out);

/* Write the measures as JSON (cJSON; keys as the struct fields, per-leaflet arrays,
 * units mm / mm^2) atomically to path. */
AVM_API AvmStatus avm_measure_write_json(AvmContext* ctx, const AvmValveMeasures* m, const char* path);

/* Format the measures as a readable table into buf (capacity bytes, NUL-terminated,
 * truncated if short; 4096 is enough). Returns the length it needed. */
AVM_API size_t avm_measure_format_table(const AvmValveMeasures* m, char* buf, size_t capacity);

#ifdef __cplusplus
}
#endif
#endif /* AVM_MEASURE_H */
