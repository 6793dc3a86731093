/* Private: the library's one definition of a valid quad, and the hex Jacobian (corners,
 * centre and the solvers' Gauss points).
 *
 * Each metric is given Verdict-style: name, definition, acceptable range. Verdict is the
 * quality library VTK's vtkMeshQuality wraps (C. J. Stimpson, C. D. Ernst, P. Knupp,
 * P. P. Pebay, D. Thompson, "The Verdict Geometric Quality Library", Sandia report
 * SAND2007-1751, 2007); where a function here equals a Verdict metric it says so, and
 * Testing/Cxx/test_quad_metrics.c checks it against vtkMeshQuality on random and degenerate
 * cells. The library's own checks (the fit's safeguards and repairs, the solid offset) use
 * these functions so that they all mean the same thing by "folded".
 *
 * Notation: a quad is four node ids q[0..3] into xyz (3 doubles per node), counter-clockwise
 * seen from its outward side; corner k has the edges e_next = x[q[k+1]] - x[q[k]] and
 * e_prev = x[q[k-1]] - x[q[k]] (indices mod 4). A hex is eight node ids in VTK order (bottom
 * face 0-3, top face 4-7, node 4 above node 0).
 *
 * Every function takes the node coordinates and ids as the callers hold them and does the
 * arithmetic in one fixed order (the avm_vec3.h kernels), so that replacing a local copy by
 * the function here changes no result. */
#ifndef AVM_QUAD_METRICS_H
#define AVM_QUAD_METRICS_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Diagonal cross product (x[q2] - x[q0]) x (x[q3] - x[q1]) into out: normal to the quad, of
 * length twice its area for a planar quad (the bilinear map's Jacobian at the centre; equal
 * to half of Verdict's X1 x X2 of the principal axes). Area-weighted node normals sum it. */
void avm_quad_diagonal_cross(const double* xyz, const int32_t q[4], double out[3]);

/* Quad normal: the unit diagonal cross product (the direction of Verdict's centre normal);
 * the zero vector when the diagonals are parallel or a diagonal vanishes. Returns the cross
 * product's length before scaling. */
double avm_quad_diagonal_normal(const double* xyz, const int32_t q[4], double n[3]);

/* Corner sine of corner k about the unit direction dir: (e_next x e_prev) . dir /
 * (|e_next| |e_prev|); -1 when an edge at the corner has zero length. Range [-1, 1]: 1 for a
 * right-angled corner facing dir, <= 0 for a corner folded over against dir. With dir the
 * offset direction of the corner's node, it is the thin-layer limit of the hex corner
 * Jacobian of the column grown along dir. */
double avm_quad_corner_sine(const double* xyz, const int32_t q[4], int k, const double dir[3]);

/* Minimum corner sine about one unit direction n: min over k of avm_quad_corner_sine(k, n).
 * With n the quad's own diagonal normal this is Verdict's quad scaled Jacobian (acceptable
 * 0.3 to 1; <= 0: the quad is inverted or not convex); with n a reference normal (the quad's
 * normal before a step) it also sees a quad that turned over as a whole. */
double avm_quad_min_corner_sine(const double* xyz, const int32_t q[4], const double n[3]);

/* Minimum corner sine about per-node directions: min over k of avm_quad_corner_sine(k,
 * dirs + 3 q[k]), dirs holding one unit direction per node. <= 0: a corner is folded against
 * its node's direction, so a hex column grown along those directions folds however thin it
 * is ("is this corner folded?"). */
double avm_quad_min_corner_sine_nodes(const double* xyz, const int32_t q[4], const double* dirs);

/* The fold definition of the library (the fit's quality stage and report, avm_fit_quality, and
 * what the solid offset must be able to grow a column along). A node's normal is the unit sum of
 * the diagonal cross products (avm_quad_diagonal_cross) of the quads around it: the
 * area-weighted normal, unsmoothed, so that it depends only on the node's own quads. A corner
 * (quad q, corner k at node v) is folded when its sine about v's normal is below
 * AVM_QUAD_FOLD_MARGIN (sin 2.9 degrees): then no hex column grown along that normal is valid
 * however thin, and a direction that clears every corner of v (what the solid offset may choose
 * instead) is not guaranteed either. With every corner of v at or above the margin about v's
 * normal, that normal itself clears them all with the margin. */
#define AVM_QUAD_FOLD_MARGIN 0.05

/* Node normal of the fold definition: unit sum of the diagonal cross products of the count
 * quads node_quads[0..count) (quad ids into quads, 4 node ids each); the zero vector when the
 * sum vanishes. Returns the sum's length before scaling. */
double avm_quad_node_normal(const double* xyz, const int32_t* quads, const int32_t* node_quads, int32_t count,
                            double n[3]);

/* Corner validity margin: the smaller of corner k's sine about node_normal (the normal of its
 * node, avm_quad_node_normal) and about the quad's own diagonal normal (the corner's share of
 * Verdict's scaled Jacobian). At least AVM_QUAD_FOLD_MARGIN: the corner is neither folded nor
 * inverted. */
double avm_quad_corner_margin(const double* xyz, const int32_t q[4], int k, const double node_normal[3]);

/* Corner angle range: the smallest and largest interior corner angle, in degrees, each the
 * unsigned angle between e_next and e_prev in 3D (a corner with a zero-length edge counts as
 * 0 degrees). *min_deg is Verdict's quad minimum angle (acceptable 45 to 90 degrees); *max_deg
 * is Verdict's maximum angle (acceptable 90 to 135) for a convex quad, while for a non-convex
 * one Verdict reports 360 minus the reflex corner's angle and this function the angle itself. */
void avm_quad_angle_range(const double* xyz, const int32_t q[4], double* min_deg, double* max_deg);

/* Hex map Jacobian: the columns dX/dxi, dX/deta, dX/dzeta of the trilinear map of the hex
 * from the reference cube [-1, 1]^3 (node k at kHexNode[k], VTK order), at (a, b, c). */
void avm_hex_map_jacobian(const double* xyz, const int32_t hex[8], double a, double b, double c, double J[3][3]);

/* The points where a hex is judged (the FE solvers' and Verdict's): 0..7 the 2 x 2 x 2 Gauss
 * points (+-1/sqrt(3), FEBio's hex8 and CalculiX's C3D8 rule), 8..15 the corner nodes, 16 the
 * centre (C3D8R's one point). */
#define AVM_HEX_CORNER_POINT 8
#define AVM_HEX_POINTS 17
/* Reference coordinates of point (0..AVM_HEX_POINTS - 1) into ref. */
void avm_hex_point(int point, double ref[3]);
/* Scaled Jacobian det J / (|J_1| |J_2| |J_3|) of the map at that point (1 for a cube, <= 0
 * inverted; -1 where a column vanishes); *det (if not NULL) gets det J. */
double avm_hex_point_jacobian(const double* xyz, const int32_t hex[8], int point, double* det);

/* Hex scaled Jacobian: the minimum, over the 8 corners, of det[e1 e2 e3] / (|e1| |e2| |e3|)
 * with e1..e3 the corner's three edges in Verdict's order (right-handed for a valid hex), and
 * the same at the centre from the three principal axes; -1 where an edge or axis has zero
 * length. Verdict's hex scaled Jacobian (acceptable 0.5 to 1; 1 for a cube, <= 0 when folded).
 * It is avm_hex_point_jacobian's minimum over the corners and the centre (the map's columns
 * there are those edges and axes, scaled). */
double avm_hex_scaled_jacobian(const double* xyz, const int32_t hex[8]);

#ifdef __cplusplus
}
#endif
#endif
