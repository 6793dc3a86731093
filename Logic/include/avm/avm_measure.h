/* Clinical measurements of a valve mesh in the template layout (fitted, predicted or
 * generated: the fixed node ids make every measure a function of named nodes, rows and the
 * surfaces they span). Each measure is defined as the cited literature defines it; where a
 * mesh lacks the part a measure needs (a wall that stops short of a measuring plane, an open
 * valve for coaptation), that measure alone is reported as not measurable, with the reason,
 * and every other measure is still computed.
 *
 * Frame. Annular (hinge) plane: through the centroid P of the hinges H0 H1 H2 (the nadirs of
 *   the leaflets' attachment lines, template landmarks), unit normal n = unit((H1 - H0) x
 *   (H2 - H0)) signed so that the commissures lie on its positive side: n is the valve axis
 *   direction, inflow to outflow. "Height" of a point X is (X - P).n. The axis is the line
 *   along n through the centroid of the annulus contour (through the centre of the circle
 *   through H0 H1 H2 when the annulus is not measurable).
 * Level contour of the wall in a plane: for every wall column (a polyline over the wall rows,
 *   inflow to outflow) its crossing of the plane. A column that does not reach the plane
 *   (the wall's rim lies on the near side) is continued straight on from its node nearest the
 *   plane (the rim, or the bottom of a fold beside it), along the direction of the
 *   AVM_MEASURE_RIM_SPAN_MM of column leading to that node, by at most
 *   AVM_MEASURE_MAX_EXTRAPOLATION_MM; a plane farther from the rim makes the measure not
 *   measurable ("the wall's inflow rim stops up to X mm short of the annular plane"). The number of
 *   continued columns and the longest continuation are reported.
 *
 * Annulus (Blanke P et al., "Computed tomography imaging in the context of TAVI/TAVR: an
 *   expert consensus document of the Society of Cardiovascular Computed Tomography",
 *   J Cardiovasc Comput Tomogr 2019;13:1-20): the virtual basal ring, the wall's contour in
 *   the plane through the three hinge points; area A (shoelace, in the plane), perimeter L of
 *   the contour's convex hull (a band stretched around the annulus: a polygon through the nodes
 *   of a noisy surface zigzags at the node spacing, which a plain polygon perimeter counts, 5-9 %
 *   too long on fits of surfaces with 0.2 mm noise; on a smooth convex annulus both agree: the
 *   exact sections of 600 generated valves of both families differ by at most 0.006 %),
 *   area-derived diameter 2 sqrt(A / pi), perimeter-derived diameter L / pi, minimum and
 *   maximum diameter (over every contour vertex p, the chord through the contour centroid c
 *   along p - c).
 * Sinus of Valsalva diameters (same consensus; sinus k lies between its two commissures):
 *   2 x the largest distance from the axis of a wall node of sinus k between the annular plane
 *   and the mean commissure height (the radius form: sinus-to-axis doubled);
 *   sinus_diameter is the mean of the three. Not measurable when the wall has no node there.
 * Sinotubular junction diameter (same consensus): area-derived diameter of the wall's contour in
 *   the plane through C01 C12 C20 (the commissures sit at the junction).
 * Commissure heights (Yang T et al., Front Cardiovasc Med 2021;8:731440, "commissural height"):
 *   height of C01, C12, C20 above the annular plane.
 * Intercommissural distances (Tamas E, Nylander E, J Heart Valve Dis 2007;16:240-246):
 *   |C01 - C12|, |C12 - C20|, |C20 - C01|.
 * Geometric height of leaflet k (Schafers HJ et al., "Cusp height in aortic valves", J Thorac
 *   Cardiovasc Surg 2013;146:269-274): length along the cusp from the nadir of its attachment
 *   to the middle of its free margin: the polyline of the leaflet's middle column, row 0 to the
 *   last row.
 * Free-edge (free margin) length of leaflet k (Yang 2021): commissure to commissure along the
 *   free edge (leaflet 0: C20 -> C01, 1: C01 -> C12, 2: C12 -> C20); the mesh's free edge
 *   stops commissure_gap short of the commissures, straight end segments close it.
 * Effective height of leaflet k (Schafers HJ, Bierbach B, Aicher D, J Thorac Cardiovasc Surg
 *   2006;132:436-438; Bierbach BO et al., Eur J Cardiothorac Surg 2010;38:400-406): height
 *   difference between the central free margin and the annular plane: height of the
 *   free-edge centre node.
 * Orifice (seen along the axis, as planimetry sees it): the region inside the leaflets'
 *   attachment ring (rows 0 joined through the commissures, projected on the annular plane)
 *   that no leaflet covers, rasterised at AVM_MEASURE_ORIFICE_GRID_MM. orifice_area is its
 *   area; orifice_opening the diameter of the largest circle inside it (the widest axial
 *   passage between the leaflets).
 * Open or closed: closed when orifice_opening < AVM_MEASURE_CLOSED_MAX_OPENING_MM (6 mm). Why
 *   6 mm: a gap narrower than the vena contracta of severe regurgitation (> 6 mm, Zoghbi WA et
 *   al., J Am Soc Echocardiogr 2017;30:303-371) is a closed valve's coaptation defect, while an
 *   open valve's orifice, even a severely stenotic one (area < 1.0 cm^2, a circle of 11.3 mm;
 *   Baumgartner H et al., J Am Soc Echocardiogr 2017;30:372-392), is wider. Limitation: a
 *   critically stenotic valve whose widest passage is under 6 mm reads as closed.
 * Coaptation height (Iwashima S et al., Pediatr Cardiol 2017;38:608-616; "coaptation length",
 *   Tamas 2007), closed valves only: contact criterion: a leaflet node coapts when it lies
 *   within contact_distance of another leaflet's surface (closest point on its quads, each split
 *   into two triangles) and farther than AVM_MEASURE_COMMISSURE_ZONE x contact_distance from
 *   every commissure landmark (there the leaflets meet at the wall, open or closed). The
 *   coaptation height of leaflet k is the axial extent (max - min height) of its coapting
 *   nodes, 0 when it has none. For an open valve it is not measurable.
 *
 * A measure that is not measurable holds NaN and its group's reason (AvmMeasureItem) is set;
 * the JSON writes null and the reason, the table the reason.
 */
#ifndef AVM_MEASURE_H
#define AVM_MEASURE_H

#include "avm_geometry.h"

#ifdef __cplusplus
extern "C" {
#endif

/* The groups of measures that can be not measurable on their own. */
typedef enum AvmMeasureItem {
  AVM_MEASURE_ANNULUS = 0, /* every annulus_* value */
  AVM_MEASURE_SINUS = 1,   /* sinus_diameter, sinus_diameters */
  AVM_MEASURE_STJ = 2,     /* stj_diameter */
  AVM_MEASURE_COAPTATION = 3, /* coaptation_height */
  AVM_MEASURE_ITEM_COUNT = 4
} AvmMeasureItem;

enum { AVM_MEASURE_REASON_CAPACITY = 200 };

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
  double orifice_area;                                  /* mm^2, uncovered, seen along the axis */
  double orifice_opening;                               /* mm, largest circle in the orifice */
  int closed;                                           /* orifice_opening < the closed limit */
  double contact_distance;                              /* mm, the coaptation threshold used */
  double hinge_plane_point[3], axis[3];                 /* P and n */
  int annulus_extrapolated_columns, stj_extrapolated_columns; /* wall columns continued past a rim */
  double annulus_extrapolation, stj_extrapolation;      /* mm, the longest continuation */
  /* Empty when the group was measured; otherwise why not (its values are NaN). */
  char not_measurable[AVM_MEASURE_ITEM_COUNT][AVM_MEASURE_REASON_CAPACITY];
} AvmValveMeasures;

/* Default contact distance for coaptation: 1.0 mm (about twice the leaflet thickness). */
#define AVM_MEASURE_DEFAULT_CONTACT_MM 1.0
/* Radius, in contact distances, of the zone around each commissure left out of coaptation. */
#define AVM_MEASURE_COMMISSURE_ZONE 2.0
/* A wall column is continued past its rim along the direction of its last this many mm... */
#define AVM_MEASURE_RIM_SPAN_MM 2.0
/* ...by at most this far (the same span: no farther than the data the direction came from). */
#define AVM_MEASURE_MAX_EXTRAPOLATION_MM 2.0
/* Closed when the widest axial passage between the leaflets is narrower than this (see above). */
#define AVM_MEASURE_CLOSED_MAX_OPENING_MM 6.0
/* Raster spacing of the orifice (the opening's resolution). */
#define AVM_MEASURE_ORIFICE_GRID_MM 0.1

/* Name of a measure group ("annulus", "sinus", "stj", "coaptation"), NULL when out of range. */
AVM_API const char* avm_measure_item_name(AvmMeasureItem item);

/* Measure a template-layout mesh (wall + 3 leaflet grids, landmarks H0..H2, C01 C12 C20).
 * contact_distance <= 0 selects the default. Fails with a message naming the missing
 * landmark/grid, or AVM_ERR_NUMERIC for geometry with no frame (collinear hinges). A group a
 * mesh cannot give is not a failure: see not_measurable. */
AVM_API AvmStatus avm_measure_valve(AvmContext* ctx, const AvmQuadMesh* mesh, double contact_distance,
                                    AvmValveMeasures* out);

/* Write the measures as JSON (cJSON; keys as the struct fields, per-leaflet arrays, units mm /
 * mm^2; a not-measurable value is null and "not_measurable" maps its group to the reason)
 * atomically to path. */
AVM_API AvmStatus avm_measure_write_json(AvmContext* ctx, const AvmValveMeasures* m, const char* path);

/* Format the measures as a readable table into buf (capacity bytes, NUL-terminated,
 * truncated if short; 4096 is enough). Returns the length it needed. */
AVM_API size_t avm_measure_format_table(const AvmValveMeasures* m, char* buf, size_t capacity);

#ifdef __cplusplus
}
#endif
#endif /* AVM_MEASURE_H */
