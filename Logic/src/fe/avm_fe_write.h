/* Private helpers of the FE writers (avm_fe_feb.c, avm_fe_inp.c): the leaflet-wall coupling
 * weights, the per-element material axes and the leaflet materials. */
#ifndef AVM_FE_WRITE_H
#define AVM_FE_WRITE_H

#include "avm_fe_internal.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Where a leaflet attachment node sits on the wall: the wall face (4 nodes, 0-based, of the
 * lumen face of a tie master element) and the bilinear weights of the nearest point of that
 * face, so that u_node = sum weights[i] * u_wall[nodes[i]] ties the node to the wall. */
typedef struct AvmFeAttachPoint {
  int32_t node;       /* the leaflet node (0-based) */
  int32_t nodes[4];   /* wall nodes (0-based) */
  double weights[4];  /* bilinear weights at the nearest point, summing to 1 */
  double distance;    /* mm from the node to that point */
} AvmFeAttachPoint;

/* The attachment points of every leaflet attachment node (solids: every layer copy), nearest
 * point over the lumen faces of the tie master elements. *out (caller frees) gets *count
 * points, leaflet 0's first. Fails, naming the node, when one is further than tolerance (mm)
 * from every wall face. */
AvmStatus avm_fe_attach_points(AvmContext* ctx, const AvmFeMesh* fe, double tolerance, AvmFeAttachPoint** out,
                               size_t* count);

/* The position tolerance of the leaflet-wall coupling: max(1 mm, 2 x the largest thickness),
 * the .inp *TIE's POSITION TOLERANCE. */
double avm_fe_attach_tolerance(const AvmFeMesh* fe);

/* +1 when leaflet k's quads face its aortic side (the side facing the outflow rim and the
 * sinus wall), -1 when they face the ventricle; see avm_fe.h "Demo step". */
int avm_fe_leaflet_aortic_sign(const AvmFeMesh* fe, int leaflet);

/* Element e's local material axes (avm_fe_material_axes): unit first axis a and second axis d
 * (orthogonal to a, in the element's mid-surface), from the structured grid's directions. */
void avm_fe_element_axes(const AvmFeMesh* fe, size_t e, double a[3], double d[3]);

/* FEBio's shell directors (FESSIShellDomain with nodal normals): per node the unit sum of the
 * unit facet normals of its shells (components share no nodes), into dir (3 per node); zeros
 * for solids. */
void avm_fe_facet_directors(const AvmFeMesh* fe, double* dir);

/* CalculiX's angle (degrees) beyond which the normals of shells meeting at a node are kept
 * apart: it then expands the node once per normal and joins the copies by a knot (a rigid
 * body that may expand uniformly); below it the normals are averaged (CalculiX 2.x manual,
 * shell elements, for the normals it computes itself). */
#define AVM_FE_KNOT_DEG 20.0

/* The normals the .inp gives CalculiX for the expansion of each shell corner, cdir (3 per
 * corner, 12 per element). Per node the elements are grouped as CalculiX groups its own
 * normals (the lowest-numbered element left is the reference; others within AVM_FE_KNOT_DEG
 * of it join) and each group's corners take the unit sum of its facet normals: one group,
 * the common case, is FEBio's director (avm_fe_facet_directors); at a crease sharper than
 * AVM_FE_KNOT_DEG each side gets its own, so CalculiX generates the knot it would generate
 * with its own normals (one averaged normal across a 60-75 degree crease skews the C3D8I
 * expansions there and stiffened the template's leaflets by 25 %, results/fe.md). Then, where
 * an element's C3D8I expansion (wall outward from its lumen surface, leaflets centred, nodal
 * thickness) is not positive at every solver point, its nodes take the one-layer offset's
 * direction (fe->node_dir, valid by construction) at every corner and own[n] is set,
 * repeated until every expansion is valid. *split gets the nodes left with more than one
 * normal. Nothing is set for solids and shells without expansion. Returns 0 when out of
 * memory. */
int avm_fe_expansion_directors(const AvmFeMesh* fe, double* cdir, unsigned char* own, size_t* split);

/* Holzapfel-Gasser-Ogden leaflet constants (avm_fe.h "Materials"): c (MPa, ground matrix
 * c/2 (I1 - 3)), k1 (MPa), k2 (-), kappa (fibre dispersion, 0..1/3), fibre angle gamma (deg)
 * from the first material axis, bulk modulus (MPa). */
typedef struct AvmFeHgo {
  double c, k1, k2, kappa, gamma_deg, bulk;
} AvmFeHgo;
/* The options' constants (options->hgo), or the illustrative default set when they are all 0;
 * fails when one is out of range (c, k1, k2 >= 0; 0 <= kappa <= 1/3; c > 0). */
AvmStatus avm_fe_leaflet_hgo(AvmContext* ctx, const AvmFeOptions* options, AvmFeHgo* out);

#ifdef __cplusplus
}
#endif
#endif
