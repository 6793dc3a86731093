/* Finite element meshes from the structured quad template: shells and solids, and
 * their export to Abaqus .inp (read by CalculiX), FEBio .feb and VTK .vtu.
 *
 * Shell mesh: the template quads as 4-node shells (Abaqus S4, FEBio quad4 EAS) with one
 *   thickness per component. Defaults: leaflets 0.4 mm (uncalcified cusp, Hosny et al.
 *   JCCT 2018); wall 1.8 mm (aortic root / sinus wall of adults is about
 *   1.5-2.2 mm in CT and histology; 1.8 mm is also the value of avm_valve_shape_default).
 * Solid mesh: every node x of the surface, with unit offset direction n and thickness t,
 *   gives layers+1 nodes x + (o + l * t / layers) * n, l = 0..layers, and every quad q0..q3
 *   gives `layers` hexahedra (bottom q0..q3 of layer l, top q0..q3 of layer l+1): the
 *   VTK_HEXAHEDRON / Abaqus C3D8R node order, positive Jacobian because n follows the quad's
 *   right-hand rule. Components share no nodes, so every direction is taken within one
 *   component and is consistent over it (the structured grid orders every quad the same way).
 *   Contract (what the offset guarantees; avm_fe_solid_report says what it did):
 *   - The fitted surface is kept: the wall's lumen face and the leaflets' mid-surfaces are
 *     the input nodes. Only where the input folds however thin the solid (a tangled fit) may
 *     a node move, in its tangent plane and never more than AVM_FE_MAX_SURFACE_MOVE (0.1 mm).
 *   - Thickness is nominal except where the surface curves more tightly than the thickness
 *     allows (on the concave side of the offset), and never below 20 % of nominal.
 *   - Every hexahedron has a positive Jacobian where FEBio and CalculiX evaluate it (the
 *     2 x 2 x 2 Gauss points, the corners, the centre; avm_fe_hex_jacobian); otherwise the
 *     build fails naming the element and why, and nothing is written.
 *   Trade-offs: a tangled input is refused rather than repaired by large moves (an FE analyst
 *   cannot use a solid whose surface is not the fitted one); tight curvature is met by thinner
 *   columns there (reported per component, point array OffsetThickness, element set THINNED)
 *   rather than by moving the surface.
 *   The steps (Logic/src/fe/avm_fe_offset.c, settings with their reasons in avm_fe_offset.h):
 *   1. Safe directions (avm_fe_normals.c): every node takes the direction that maximises the
 *      smallest sine of its incident quad corners about it (each corner sine is c . d with c
 *      the corner's edge cross product over its edge lengths, so the optimum is the direction
 *      of the point of the c's convex hull nearest the origin: the centre of the narrowest cone
 *      around them). That sine is the thin-limit hex corner Jacobian, so on a surface without
 *      folds every column is valid when thin. Where a column's thin limit at the Gauss points
 *      stays below 0.2, its nodes turn towards their worst corner and the quad's normal, never
 *      making a corner worse.
 *   2. Bounded untangling (avm_fe_untangle.c), only where a column still folds however thin:
 *      its free nodes (not landmarks) move in their tangent plane to the Chebyshev centre of
 *      the region where their corners are valid (a 3-variable LP), at most 0.1 mm from the
 *      input; if a fold remains the build fails naming the cell (grid row and column).
 *   3. Final directions (avm_fe_blend.c): each node blends from its safe direction towards its
 *      smooth normal (the vector areas of its component within one nominal thickness, compact
 *      kernel: the scale the solid's far face sees, so a crease narrower than the thickness
 *      does not cross the columns on its concave side), as far as its corners keep a sine of
 *      min(0.01, half the safe one); the blend weights change by at most 1 per thickness along
 *      the surface, and a column whose thin limit drops below min(0.01, half the safe one)
 *      halves its nodes' weights. On a smooth surface every node takes its smooth normal; on a
 *      surface wrinkled below the thickness the directions stay smooth at the thickness scale
 *      (what keeps the columns' far faces apart) at the cost of the thin-limit quality. Corners
 *      whose sine about their node's smooth normal is not positive are counted
 *      (doubled_back_corners): there the surface doubles back at the scale of the thickness
 *      (neighbouring quads overlap at that scale though each corner passes the fit's fold test
 *      against its own node's normal), no direction field smooth at that scale exists, and the
 *      thickness gives way (step 4) or the export fails saying so.
 *   4. Thickness: a column whose hexes fall below a scaled Jacobian of 0.1 (or half its thin
 *      limit, if lower) gets the largest thickness factor that meets it (bisection), applied to
 *      its nodes as a minimum over their columns, graded (a node at most 2 mm per mm thicker
 *      than a neighbour), repeated until every column meets it or sits at the 20 % floor. Where
 *      a column stays below 1e-3 at the floor, the directions of its nodes and one ring around
 *      are searched directly (each tilted by decreasing steps while that raises the worst
 *      Jacobian of its columns; corners kept above a sine of 0.05), then thinning runs again (up
 *      to 4 rounds); a column still below 1e-3 fails, named.
 *   Finally avm_fe_mesh_build checks every hex at the solver points and with Verdict's scaled
 *   Jacobian (vtkMeshQuality); the smallest values are in the report.
 * Shell expansion: CalculiX turns every S4 into one C3D8I through the thickness along the
 *   node normals, which folds where the surface curves tightly. So a shell mesh takes its
 *   per-node thickness from the one-layer solid offset below, whose hexes are all valid at the
 *   solver points, and its normals are FEBio's directors (the unit sum of the shells' unit
 *   facet normals at a node) wherever the expansion along them is valid at the solver points,
 *   except where the shells at a node meet at more than 20 degrees (the template's leaflets
 *   are creased along their centre column, 60-75 degrees): there each side gets the unit sum
 *   of its own facet normals, grouped as CalculiX groups the normals it computes itself, so
 *   CalculiX joins the sides by a knot as it would without *NORMAL (one normal averaged
 *   across the crease made its leaflets 25 % stiffer than FEBio's); the offset's directions
 *   at the nodes of the elements where the expansion is not valid; its nodes are the
 *   input's, always (the shells' offset holds every node: no untangling move, so on a tangled
 *   surface it fails and the shell is the plain surface, below). The .inp gives them as *NORMAL and *NODAL THICKNESS (with NODAL THICKNESS
 *   on *SHELL SECTION); SurfaceShift/OffsetThickness and THINNED as for solids. The .feb keeps
 *   the nominal thickness per ShellDomain. If that offset fails (a tangled surface), the shell
 *   is the plain input surface without normals (avm_fe_shell_expansion 0): the files say so
 *   and avm export warns; CalculiX may then refuse the expansion and FEBio may not converge.
 *   Placement o: leaflets are mid-surfaces, offset centred (o = -t/2); the wall surface is
 *   the lumen (blood-facing) surface that CT segmentation gives, so the wall grows outwards
 *   from it (o = 0; the wall's quads face outward). Shells use the same geometry: the wall's
 *   shell section has its reference surface on the negative (lumen) face (OFFSET=-0.5 in
 *   the .inp), leaflets are mid-surface shells.
 *   Numbering: solid node (l, v) = l * surface_nodes + v; element (l, c) = l * quads + c,
 *   so a surface node or cell id stays meaningful in the solid mesh.
 * Leaflet-wall attachment: the template's leaflets do not share nodes with the wall (their
 *   attachment lines coincide as curves), so the export ties them: in Abaqus/CalculiX a
 *   *TIE per leaflet whose slave is a node-based surface of the leaflet's attachment nodes
 *   (every layer in a solid mesh) and whose master is an element-face surface of the wall
 *   cells in the two cell rows touching the attachment crown (the lumen face the leaflet sits
 *   on: shells face SNEG, solids face S1 of the innermost layer). ADJUST=NO keeps
 *   the geometry; the position tolerance is max(1 mm, 2 x the largest thickness).
 *   FEBio, shells and solids: linear constraints (Boundary bc type "linear constraint",
 *   which FEBio's constraint manager eliminates exactly), per attachment node (every layer)
 *   and x/y/z: u(node) = sum_i w_i u(wall node i), w the bilinear weights of the node's
 *   nearest point on the same crown faces, within the same tolerance (a node further away
 *   fails the export, naming it): the .inp *TIE's node-to-surface projection. FEBio 4.11's
 *   tied-elastic contact on the solid leaflets' attachment side faces found no contact pairs
 *   (those faces stand across the wall surface, not on it) and left the leaflets free; shells
 *   have an edge there, no face. Shell nodes are coupled in translation only (a hinge about
 *   the attachment line; FEBio's shells have no rotational degrees of freedom, and linear
 *   constraints on their back-face degrees of freedom sx/sy/sz kept Newton's iterations from
 *   converging in FEBio 4.11).
 * Sets: every node set of the quad mesh (wall_inflow, leaflet0_attachment, ...) and every
 *   landmark (H0, C01, ...) becomes a node set; in a solid mesh it holds the node and all
 *   its copies through the thickness. Element sets WALL, LEAFLET0..2 (per component).
 * Materials, in N/mm/MPa units: the wall a linear elastic placeholder, E = 2 MPa,
 *   nu = 0.45 (nearly incompressible soft tissue); the leaflets either the same placeholder
 *   (leaflet_modulus, default) or, in .feb only (CalculiX has no built-in law of this kind),
 *   the fibre-reinforced hyperelastic law of Gasser, Ogden & Holzapfel (J R Soc Interface
 *   3:15-35, 2006; FEBio "Holzapfel-Gasser-Ogden", uncoupled): c/2 (I1 - 3) + k1/(2 k2)
 *   sum_i (exp(k2 E_i^2) - 1), E_i = kappa (I1 - 3) + (1 - 3 kappa)(I4i - 1), with both
 *   fibre families along the first material axis (circumferential: collagen runs from
 *   commissure to commissure) and bulk modulus k. Its constants (c 0.01 MPa, k1 0.05 MPa,
 *   k2 20, kappa 0.1, k 10 MPa; avm_fe_axes.c) are ILLUSTRATIVE, of the order of a soft
 *   matrix stiffened strongly along the fibres; they are not a published leaflet fit. Papers
 *   that fit this family of laws to aortic leaflet tissue exist (for example Abbasi et al.,
 *   J Mech Behav Biomed Mater 62:33-44, 2016, inverse FE of porcine leaflets; Aggarwal et al.,
 *   J Mech Behav Biomed Mater 138:105657, 2023, biaxial tests of 46 porcine samples), but
 *   their parameter tables could not be read where this was written, so no values are taken
 *   from them: pass a calibrated set (options hgo, avm export --hgo c=..,k1=..,k2=..,kappa=..;
 *   k stays 1000 c).
 * Material axes: every element carries local axes (avm_fe_material_axes): the first along its
 *   grid row (circumferential in wall and leaflets), the second in its mid-surface along the
 *   column (the wall's axis; a leaflet's radial direction, attachment to free edge): .feb
 *   MeshData mat_axis per domain, .inp *DISTRIBUTION AXES_DIST behind *ORIENTATION AXES on
 *   every section.
 * Demo step (demo_step): both wall rims fixed, a uniform pressure on each leaflet's aortic
 *   side: the side its quads face when their vector areas point, summed, towards the outflow
 *   rim and radially towards the sinus wall (the template's quads do; a fitted mesh keeps
 *   their order), so diastolic pressure pushes the cusps towards the ventricle. .inp: element
 *   sets LEAFLET<k>_AORTIC (solids: the layer on the aortic side, face P2 or P1; shells: P of
 *   the opposite sign, CalculiX's S4 pressure pushing along the normal), NLGEOM (the same
 *   geometrically nonlinear static step as FEBio's, St Venant-Kirchhoff on both sides;
 *   automatic increments from the whole step down to 1e-5 of it), U
 *   printed (free edges, H0, ALL_NODES) and written to the .frd. .feb: Surface
 *   leaflets_aortic, a follower pressure ramped over 5 time steps (FEBio is a nonlinear
 *   solver; the automatic stepper may cut them), displacements of all nodes in the .log.
 * FEBio specifics: its shells (FESSIShellDomain) have their nodes on the front face and the
 *   material behind it, against the director (the facet normals averaged at the node), and
 *   FEBio 4 has no shell offset; so the wall's shells are written reversed (the wall grows
 *   outward from the lumen surface, as the .inp's OFFSET=-0.5) and each leaflet node is moved
 *   half the leaflet's thickness along its director, so that the leaflet spans its surface
 *   +- t/2 as the .inp's mid-surface S4 and the solid export do (the .feb's leaflet node
 *   coordinates differ from the .inp's by that; its shells' mid-surface displacement is the
 *   mean of the node's and its back face's, ux/sx..). Element choice, from a simply supported
 *   10 x 2 x 0.4 mm strip of 1 mm cells (Testing/Python/check_fe_shell_plate.py; beam theory
 *   0.122 mm): FEBio's default quad4 shell, fully integrated, locks in bending (0.029 mm) and
 *   CalculiX's S4R, expanded into a one-point C3D8R with one element through the thickness,
 *   has only hourglass control against bending (1.21 mm); FEBio's enhanced assumed strain shell
 *   (elastic-shell-eas, 0.119 mm) and CalculiX's S4 (C3D8I, incompatible modes, 0.120 mm) are
 *   right, so those are written. Solids: FEBio's hex8 is CalculiX's C3D8 (full_integration),
 *   not the default C3D8R; with one element through a leaflet the fully integrated hex locks
 *   in bending.
 */
#ifndef AVM_FE_H
#define AVM_FE_H

#include "avm_geometry.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Ranges avm_fe_options_validate accepts (the CLI's --thickness / --layers and the viewer's
 * export panel use them): thickness in mm per component, layers of hexahedra. */
#define AVM_FE_MIN_THICKNESS_MM 0.01
#define AVM_FE_MAX_THICKNESS_MM 20.0
#define AVM_FE_MIN_LAYERS 1
#define AVM_FE_MAX_LAYERS 16
/* Above this demo-step pressure (MPa; 1 mmHg is 1.333e-4) the placeholder leaflets' shells deflect
 * many thicknesses, and FEBio 4.11 did not finish the demo step in our runs: the coarse template's
 * EAS shells stopped at 46 mmHg, a coarse fit's in the first increment (1.4 mmHg; 8.8 mmHg with
 * 20 steps and halving cut-backs), with negative Jacobians through the thickness (no leaflet
 * contact, the placeholder St Venant-Kirchhoff law; results/fe.md),
 * while 1/1000 of 80 mmHg solves in both. The .feb then says so and avm export warns. It is ten
 * times the largest load seen to solve in both, not a physical limit. */
#define AVM_FE_SHELL_DEMO_PRESSURE_SOLVED 1.07e-4
/* The largest distance (mm) the solid offset may move a node of the fitted surface (only to
 * untangle a surface that folds however thin the solid; see "Contract" above). */
#define AVM_FE_MAX_SURFACE_MOVE 0.1

/* Leaflet material of the export (see "Materials" above). */
typedef enum AvmFeLeafletMaterial {
  AVM_FE_LEAFLET_LINEAR = 0, /* placeholder linear elastic (leaflet_modulus, poisson) */
  AVM_FE_LEAFLET_HGO = 1     /* fibre-reinforced Holzapfel-Gasser-Ogden, fibres circumferential (.feb only) */
} AvmFeLeafletMaterial;

typedef struct AvmFeOptions {
  int solid;                             /* 0: shells (quad4 EAS/S4); 1: hexahedra (hex8/C3D8R) */
  int layers;                            /* hexahedra through the thickness, 1..16 (solid only) */
  double thickness[AVM_COMPONENT_COUNT]; /* mm per component: wall, leaflet0, leaflet1, leaflet2 */
  double leaflet_modulus, wall_modulus;  /* MPa, placeholder linear elastic materials */
  double poisson;                        /* placeholder Poisson ratio for both */
  int demo_step;       /* append a static load case ("Demo step" above): both wall rims fixed,
                          pressure demo_pressure on the leaflets' aortic side (.inp: NLGEOM,
                          U printed for the free edges and hinge H0 and written to the .frd;
                          .feb: ramped over 5 steps, nodal displacements in the .log) */
  double demo_pressure; /* MPa, default 0.0107 (80 mmHg diastolic transvalvular pressure) */
  int leaflet_material; /* AvmFeLeafletMaterial; default AVM_FE_LEAFLET_LINEAR (.inp refuses HGO) */
  int full_integration; /* solids in .inp: C3D8 (2 x 2 x 2 Gauss points, the element FEBio's hex8
                           is) instead of C3D8R (one point, hourglass control); default 0 */
  double hgo[4];        /* HGO leaflet constants c (MPa), k1 (MPa), k2, kappa; all 0 (the default):
                           the illustrative set of "Materials" above */
} AvmFeOptions;

/* Defaults: shells, 2 layers (when solid), thickness wall 1.8 mm / leaflets 0.4 mm,
 * E 2 MPa both, nu 0.45, no demo step, 0.0107 MPa. */
AVM_API void avm_fe_options_default(AvmFeOptions* options);

/* Check options (thickness AVM_FE_MIN_THICKNESS_MM..AVM_FE_MAX_THICKNESS_MM, layers
 * AVM_FE_MIN_LAYERS..AVM_FE_MAX_LAYERS, moduli > 0, 0 <= nu < 0.5). */
AVM_API AvmStatus avm_fe_options_validate(AvmContext* ctx, const AvmFeOptions* options);

/* Parse a thickness list "leaflet=0.4,wall=1.8" (also "leaflet0=..", "leaflet1=..",
 * "leaflet2=..", "leaflets=.."; unknown keys, missing '=' or bad numbers fail with a message
 * naming the item) into options->thickness. */
AVM_API AvmStatus avm_fe_parse_thickness(AvmContext* ctx, const char* text, AvmFeOptions* options);

/* A shell or solid FE mesh with its sets and the data the ties need. */
typedef struct AvmFeMesh AvmFeMesh;

/* Build the shell or solid mesh of a template-layout quad mesh (wall grid + three leaflet
 * grids, node sets wall_attachment0..2 and leaflet0..2_attachment, as avm_template_generate
 * makes them; fitted meshes keep them). Fails with a message naming what is missing, or
 * AVM_ERR_NUMERIC when a node normal vanishes (a degenerate surface). */
AVM_API AvmStatus avm_fe_mesh_build(AvmContext* ctx, const AvmQuadMesh* mesh, const AvmFeOptions* options,
                                    AvmFeMesh** out);
/* Destroy an FE mesh; NULL is allowed. */
AVM_API void avm_fe_mesh_destroy(AvmFeMesh* fe);

/* What the solid offset did (see "Contract" in the header comment); all zero for shells
 * without expansion. */
typedef struct AvmFeSolidReport {
  size_t tangled_corners;      /* surface corners folded (sine <= 0) against the plain area normals:
                                  the input's own defects */
  size_t directions_turned;    /* nodes whose direction step 1's repair turned from the cone centre */
  double max_tilt_deg;         /* largest angle between a direction and the node's area normal */
  size_t tangled_columns;      /* surface cells folding however thin after step 1 (step 2's work) */
  size_t tangled_columns_left; /* ... after step 2 (0 on success) */
  size_t nodes_moved;          /* surface nodes step 2 moved (0 on a valid fit) */
  double max_move;             /* mm, the largest move of a surface node (<= AVM_FE_MAX_SURFACE_MOVE) */
  size_t directions_limited;   /* nodes whose direction stops short of the smooth normal (step 3) */
  size_t doubled_back_corners; /* corners whose sine about their node's smooth normal (step 3: the
                                  surface seen at the scale of the thickness) is <= 0: the surface
                                  doubles back there at a scale below the thickness, a fold the
                                  fit's corner test (against each node's own quads) does not see */
  int32_t doubled_back_cell;   /* the surface cell of the worst such corner (when any) */
  double doubled_back_sine;    /* its sine (<= 0) */
  int thinning_passes;         /* passes of step 4's thinning (0: nominal thickness everywhere) */
  int search_rounds;           /* rounds of step 4's direction search (0: thinning was enough) */
  size_t nodes_thinned[AVM_COMPONENT_COUNT];         /* nodes with thickness below nominal */
  double min_thickness_fraction[AVM_COMPONENT_COUNT]; /* smallest applied / nominal (1: none) */
  size_t nodes_below_half;     /* nodes thinned below 50 % of nominal */
  size_t elements_thinned;     /* hexes with a thinned node (element set THINNED) */
  double min_scaled_jacobian;  /* Verdict hex scaled Jacobian (corners and centre), smallest */
  double min_solver_jacobian;  /* scaled Jacobian at the Gauss points, corners and centre
                                  (avm_fe_hex_jacobian), smallest over the mesh */
  /* CPU seconds of the calling thread in the steps (independent of the machine's load): 1 directions, 2 untangling, 3 final
   * directions, 4 thickness (thinning and the direction search), and the final checks (solver
   * points and Verdict's scaled Jacobian through vtkMeshQuality). */
  double seconds_directions, seconds_untangle, seconds_blend, seconds_thickness, seconds_checks;
} AvmFeSolidReport;

/* The solid offset's report (NULL for NULL; for shells the one-layer offset's, zeros when
 * avm_fe_shell_expansion is 0). */
AVM_API const AvmFeSolidReport* avm_fe_solid_report(const AvmFeMesh* fe);
/* Applied thickness (mm) per surface node (surface_node_count values), and the distance each
 * surface node was moved to untangle the surface (<= AVM_FE_MAX_SURFACE_MOVE): solids, and shells with
 * avm_fe_shell_expansion; NULL otherwise. */
AVM_API const double* avm_fe_node_thickness(const AvmFeMesh* fe);
/* See avm_fe_node_thickness. */
AVM_API const double* avm_fe_node_shift(const AvmFeMesh* fe);
/* Nodes of the surface the mesh was made from (solid node (l, v) = l * this + v). */
AVM_API size_t avm_fe_surface_node_count(const AvmFeMesh* fe);
/* Non-zero for a solid (hex8) mesh. */
AVM_API int avm_fe_is_solid(const AvmFeMesh* fe);
/* Shells: 1 when nodes, normals and nodal thickness come from the one-layer solid offset (see
 * "Shell expansion" above), 0 when that offset failed (plain input surface, no *NORMAL). */
AVM_API int avm_fe_shell_expansion(const AvmFeMesh* fe);
/* Unit offset direction per surface node (3 doubles each): solids, and shells with
 * avm_fe_shell_expansion; NULL otherwise. */
AVM_API const double* avm_fe_node_directions(const AvmFeMesh* fe);
/* Number of nodes. */
AVM_API size_t avm_fe_node_count(const AvmFeMesh* fe);
/* Node coordinates, 3*count doubles. */
AVM_API const double* avm_fe_nodes(const AvmFeMesh* fe);
/* Number of elements. */
AVM_API size_t avm_fe_element_count(const AvmFeMesh* fe);
/* Nodes per element: 4 (shell) or 8 (hex). */
AVM_API int avm_fe_nodes_per_element(const AvmFeMesh* fe);
/* Connectivity, nodes_per_element 0-based ids per element (VTK / Abaqus order). */
AVM_API const int32_t* avm_fe_elements(const AvmFeMesh* fe);
/* Component id per element. */
AVM_API const int32_t* avm_fe_element_components(const AvmFeMesh* fe);
/* Thickness (mm) of a component. */
AVM_API double avm_fe_thickness(const AvmFeMesh* fe, int component);
/* Number of node sets (quad-mesh node sets then landmarks). */
AVM_API size_t avm_fe_node_set_count(const AvmFeMesh* fe);
/* Node set by index: returns its name, sets *count and *ids (0-based); NULL when out of range. */
AVM_API const char* avm_fe_node_set(const AvmFeMesh* fe, size_t index, size_t* count, const int32_t** ids);
/* Wall elements of the tie master surface (the cells touching the attachment crown; solids:
 * innermost layer only): sets *count, returns ids. */
AVM_API const int32_t* avm_fe_tie_master_elements(const AvmFeMesh* fe, size_t* count);

/* Points of one hexahedron where avm_fe_hex_jacobian evaluates the Jacobian: 0..7 the 2 x 2 x 2
 * Gauss points (reference coordinates +-1/sqrt(3), FEBio's hex8 and CalculiX's C3D8 rule),
 * 8..15 the corner nodes (Verdict's corner Jacobians), 16 the centre (C3D8R's one point). */
#define AVM_FE_HEX_JACOBIAN_POINTS 17

/* The Jacobian of one hexahedron's trilinear map at those points. */
typedef struct AvmHexJacobian {
  double min_det;    /* smallest det J (mm^3 per unit reference volume, reference cube [-1, 1]^3) */
  double min_scaled; /* smallest det J / (|dX/dxi| |dX/deta| |dX/dzeta|): 1 for a cube, <= 0 inverted */
  int worst_point;   /* where min_scaled is (0..AVM_FE_HEX_JACOBIAN_POINTS - 1) */
} AvmHexJacobian;

/* Jacobian of the 8-node hexahedron with nodes x (8 x 3 doubles, VTK / Abaqus C3D8 order) at
 * the Gauss points, corners and centre. A hex can be positive at its corners (and so for
 * Verdict) yet negative at a Gauss point, which a solver refuses; this is the solvers' check. */
AVM_API void avm_fe_hex_jacobian(const double x[24], AvmHexJacobian* out);
/* "Gauss point 3", "corner node 5" or "centre" for a point index, into buffer; returns buffer. */
AVM_API const char* avm_fe_hex_point_name(int point, char* buffer, size_t size);

/* Local material axes of every element into axes (6 doubles per element: unit first axis a,
 * then unit second axis d orthogonal to it in the element's mid-surface), from the template's
 * grid: a is circumferential (along the grid rows) in the wall and the leaflets, d is axial
 * (inflow to outflow) in the wall and radial (attachment to free edge) in the leaflets. The
 * .feb writes them as mat_axis element data, the .inp as a *DISTRIBUTION behind *ORIENTATION. */
AVM_API AvmStatus avm_fe_material_axes(AvmContext* ctx, const AvmFeMesh* fe, double* axes);

/* Verdict scaled Jacobian of every element into values (element_count doubles), through
 * vtkMeshQuality: hexes min over the 8 corners of det[e1 e2 e3] / (|e1||e2||e3|) with the
 * corner's three edges (1 = cube corner, <= 0 inverted; acceptable 0.5..1); shells the quad
 * scaled Jacobian (acceptable 0.3..1). */
AVM_API AvmStatus avm_fe_scaled_jacobian(AvmContext* ctx, const AvmFeMesh* fe, double* values);

/* Write Abaqus .inp (CalculiX-compatible keywords, 1-based ids, 16 ids per set line; see the
 * header comment for sets, sections, ties, materials, material axes; options->demo_step
 * appends a step). Refuses the HGO leaflet material (.feb only). */
AVM_API AvmStatus avm_fe_write_inp(AvmContext* ctx, const AvmFeMesh* fe, const AvmFeOptions* options, const char* path);

/* Write FEBio .feb, febio_spec 4.0: Module, Control (static, a solid solver, automatic time
 * stepping), Material, Mesh (Nodes, Elements per component, NodeSets, Surfaces wall_tie and
 * leaflets_aortic), MeshDomains (ShellDomain with the component's shell_thickness, or
 * SolidDomain), MeshData (mat_axis per domain), Boundary (rims fixed; the leaflet-wall linear
 * constraints), and with demo_step Loads, LoadData and Output (see the header comment). FEBio
 * 4.11 reads and solves these files (Testing/Python/check_feb_spec.py, check_fe_cross_solver.py).
 * Fails, naming the node, when a leaflet attachment node is too far from the wall to couple. */
AVM_API AvmStatus avm_fe_write_feb(AvmContext* ctx, const AvmFeMesh* fe, const AvmFeOptions* options, const char* path);

/* Write VTK .vtu (VTK_QUAD or VTK_HEXAHEDRON cells) through VTK's XML writer, with cell data
 * ComponentId, Thickness, ScaledJacobian, point data NodeId (1-based, as in the .inp) and one
 * unsigned char point array "set_<name>" (1 = member) per node set; solids also point data
 * OffsetThickness (mm, of the node's column) and SurfaceShift (mm, untangling move). */
AVM_API AvmStatus avm_fe_write_vtu(AvmContext* ctx, const AvmFeMesh* fe, const char* path);

#ifdef __cplusplus
}
#endif
#endif /* AVM_FE_H */
