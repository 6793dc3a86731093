/* The structured quad template: one mesh topology shared by every patient.
 *
 * Components (cell data ComponentId): 0 wall, 1..3 leaflets 0..2.
 * Wall: a periodic (phi, z) tube grid of wall_columns x (rows_below + rows_above + 1)
 *   nodes from the inflow rim (row 0, below the hinges) to the outflow rim (last row, above
 *   the commissures). Row rows_below follows the attachment crown exactly, so the wall's
 *   three attachment curves are grid rows; commissures fall on columns 0, m, 2m
 *   (m = wall_columns / 3): C20 at column 0, C01 at m, C12 at 2m.
 * Leaflet k: a leaflet_u x leaflet_v grid, row 0 its attachment line (on the wall's
 *   attachment curve k), row leaflet_v-1 its free edge, columns 0 and leaflet_u-1 the
 *   short commissural sides. The leaflet stops commissure_gap of its parameter short of
 *   each commissure (a leaflet meeting the commissure in a point would need degenerate
 *   quads). Grading: columns shrink geometrically into the narrowing leaflet tip and rows
 *   shrink towards the free edge (shorter than the attachment line), both chosen so that
 *   every cell has about the same width/height ratio (avm_template.c, leaflet_grading).
 *   Leaflets and wall do not share nodes: their attachment lines coincide as curves and
 *   FE export ties them.
 * Node sets: wall_inflow, wall_outflow, wall_attachment{k}, leaflet{k}_attachment,
 *   leaflet{k}_free_edge, leaflet{k}_side_start, leaflet{k}_side_end.
 * Landmarks: H{k} = middle node of leaflet k's attachment row (its lowest point);
 *   C01, C12, C20 = wall nodes at the commissures.
 */
#ifndef AVM_TEMPLATE_H
#define AVM_TEMPLATE_H

#include "avm_geometry.h"
#include "avm_valve_shape.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct AvmTemplateParams {
  int32_t wall_columns;    /* nodes around the tube; a multiple of 6 (even columns per sinus) */
  int32_t wall_rows_below; /* cell rows between the inflow rim and the crown */
  int32_t wall_rows_above; /* cell rows between the crown and the outflow rim */
  int32_t leaflet_u;       /* nodes along each leaflet (commissure to commissure); odd */
  int32_t leaflet_v;       /* nodes across each leaflet (attachment to free edge) */
  double commissure_gap;   /* leaflet parameter left free at each commissure, 0.005..0.1 */
} AvmTemplateParams;

/* The shipped default: 9837 nodes (wall 144 x 41, leaflets 3 x 69 x 19, gap 0.018). */
AVM_API void avm_template_params_default(AvmTemplateParams* params);

/* Check template parameters; fails with a message naming the bad one. */
AVM_API AvmStatus avm_template_params_validate(AvmContext* ctx, const AvmTemplateParams* params);

/* Generate the template for shape (NULL: avm_valve_shape_default) in the valve frame.
 * The result is deterministic: the same parameters give the same mesh, bit for bit. */
AVM_API AvmStatus avm_template_generate(AvmContext* ctx, const AvmTemplateParams* params,
                                        const AvmValveShape* shape, AvmQuadMesh** out);

/* Name of the target curve (case-folder file stem) that a template node set is fitted to,
 * e.g. "wall_attachment1" -> "leaflet1_attachment"; NULL for sets fitted by interpolation
 * (leaflet sides) or unknown names. */
AVM_API const char* avm_template_target_curve(const char* node_set_name);

#ifdef __cplusplus
}
#endif
#endif
