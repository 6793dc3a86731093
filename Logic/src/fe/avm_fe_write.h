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

/* Where a shell mesh with shell_expansion needs the one-layer offset's direction
 * (fe->node_dir, valid by construction) instead of FEBio's director: own[i] (n_nodes flags) is
 * set at the nodes of every element whose C3D8I expansion along the facet directors (wall
 * outward from its lumen surface, leaflets centred, nodal thickness) is not positive at every
 * solver point, repeated until every expansion is valid; dir (3 per node) gets the directors
 * so chosen. All zero for solids and shells without expansion. */
void avm_fe_expansion_directors(const AvmFeMesh* fe, double* dir, unsigned char* own);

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
