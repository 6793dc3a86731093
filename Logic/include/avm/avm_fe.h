/* Finite element meshes from the structured quad template: shells and solids, and
 * their export to Abaqus .inp (read by CalculiX), FEBio .feb and VTK .vtu.
 *
 * Shell mesh: the template quads as 4-node shells (Abaqus S4R, FEBio quad4) with one
 *   thickness per component. Defaults: leaflets 0.4 mm (uncalcified cusp, Hosny et al.
 *   JCCT 2018; FACTS.md); wall 1.8 mm (aortic root / sinus wall of adults is about
 *   1.5-2.2 mm in CT and histology; 1.8 mm is also the value of avm_valve_shape_default).
 * Solid mesh: every node x of the surface, with unit offset direction n and thickness t,
 *   gives layers+1 nodes x + (o + l * t / layers) * n, l = 0..layers, and every quad q0..q3
 *   gives `layers` hexahedra (bottom q0..q3 of layer l, top q0..q3 of layer l+1): the
 *   VTK_HEXAHEDRON / Abaqus C3D8R node order, positive Jacobian because n follows the quad's
 *   right-hand rule. Components share no nodes, so every direction is taken within one
 *   component and is consistent over it (the structured grid orders every quad the same way).
 *   The offset of a fitted surface (noisy, with regions where the fit crowded rows together
 *   or made neighbouring quads overlap) is built in three steps, each reported (AvmFeSolidReport):
 *   1. Directions: area-weighted node normals (unit(sum of the adjacent quads' vector areas
 *      0.5 (p2 - p0) x (p3 - p1))), smoothed by AVM_FE_SMOOTHING_PASSES (4) Jacobi passes of
 *      n_i <- unit(sum of the corner normals of the quads around i): the normals of a smoothed
 *      surface, so node-scale noise does not fold the offset.
 *   2. Corners that fold however thin the hex: a corner's margin is its normalised cross
 *      product (next - o) x (prev - o) against its node's direction, a quad's centre margin
 *      the same for its bilinear axes against the sum of its directions (the thin limits of
 *      Verdict's corner and centre Jacobians). Fitted meshes have tangles (neighbouring quads
 *      overlapping where the fit crowded rows, e.g. just below the attachment crown at the
 *      hinges) where no direction can clear every corner. So, for at most 300 rounds, free
 *      nodes of quads with a margin below 0.1 move in their tangent plane to the Chebyshev
 *      centre of the region where their corners and centres are valid (a 3-variable LP),
 *      within half their shortest edge (at least 0.02 mm) per round and max(mean input edge,
 *      1 mm) in all, never lowering a corner margin below min(before, 0.1); from round 60
 *      the directions of nodes still below 0.1 are also turned towards their worst corner;
 *      from round 150, as a last resort, node set
 *      members (not landmarks) may move too; from round 100, every 20 rounds, a node whose
 *      own corners all stay below 1e-4 restarts from its neighbours' mean direction (it was
 *      turned into the tangent plane of a tangle). Every corner must end with a margin > 1e-4.
 *      The distance each node moved is kept (vtu point array SurfaceShift; counts in the
 *      report); the shell mesh is not changed.
 *   3. Where a hex column still folds (the thickness exceeds what the local curvature
 *      allows, e.g. the wall's kink at the hinge plane: 1.8 mm over 0.25 mm rows), the target
 *      is a Jacobian of 0.05 (or half what the column reaches at 1/1000 of the thickness, if
 *      lower): the directions around it are relaxed locally (three rings, never lowering a
 *      corner margin below 0.1), from pass 30 its free nodes spread tangentially (umbrella
 *      step, kept only if no corner gets worse than min(before, 0.05)), a column that folds
 *      even when thin (centre Jacobian) turns its nodes' directions towards its own normal
 *      (same acceptance), from pass 60 the nodes of nearly inverted columns (Jacobian < 0.01)
 *      are thinned (x 0.85 a pass, x 0.95 on the next ring), never below 1% of nominal, from
 *      pass 250 0.1% (fitted leaflets have edges of a few micrometres where the fit crowded
 *      rows, and directions that differ a lot over them); at most 400 passes, then every
 *      hex must have a Jacobian > 0. Reduced nodes are reported per component (count,
 *      smallest fraction), carried as the vtu point
 *      array OffsetThickness and the element set THINNED in the .inp (elements with a
 *      thinned node).
 *   4. Surface conditioning, only where steps 1-3 fail (fitted leaflets next to a commissure
 *      can have rows crowded into tens of micrometres with node-scale zigzags, so neighbouring
 *      quads overlap and no direction field or thickness gives valid hexes there): the nodes
 *      of the quads that stay folded and 2 + r rings around them take 4 (r + 1) Laplacian
 *      passes on the structured grid (half way to the mean of the edge neighbours; boundary
 *      nodes, e.g. the commissural side columns, slide along their boundary: the mean of
 *      their two boundary neighbours), each node at most half its mean input edge from the
 *      input, never the attachment rows (the tie's geometry), landmarks or grid corners; then
 *      steps 1-3 run again from the conditioned surface, for rounds r = 0 ..
 *      AVM_FE_CONDITIONING_ROUNDS - 1 (6). The moves are part of SurfaceShift (report:
 *      conditioning_rounds, nodes_conditioned). Fails if folds remain after the last round;
 *      finally avm_fe_mesh_build checks the Verdict scaled Jacobian of every hex is > 0.
 * Shell expansion: CalculiX turns every S4R into one C3D8R through the thickness along the
 *   node normals, which folds where a fitted surface is tangled (591 "nonpositive jacobian"
 *   errors on a fitted default-template case). So a shell mesh takes its nodes, normals and
 *   per-node thickness from the one-layer solid offset below (on a clean surface: the input
 *   nodes, nominal thickness), and the .inp gives them as *NORMAL and *NODAL THICKNESS
 *   (with NODAL THICKNESS on *SHELL SECTION); SurfaceShift/OffsetThickness and THINNED as for
 *   solids. The .feb keeps the nominal thickness per ShellDomain. If that offset fails, the
 *   shell is the plain input surface without normals (avm_fe_shell_expansion 0). Trade-off:
 *   where the offset moved nodes of a folded surface, a shell quad can have a Verdict quad
 *   scaled Jacobian <= 0 about its own normal (22 of 9432 quads on the demo's fitted mesh, none
 *   on its input) while its expansion along the given normals is a valid hex; keeping the input
 *   nodes with the offset's normals still failed in CalculiX (16 errors on a fitted case).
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
 *   cells in the two cell rows touching the attachment crown (shells: face SPOS; solids:
 *   face S1 of the innermost layer, the lumen face the leaflet sits on). ADJUST=NO keeps
 *   the geometry; the position tolerance is max(1 mm, 2 x the largest thickness).
 *   FEBio, shells and solids: linear constraints (Boundary bc type "linear constraint",
 *   which FEBio's constraint manager eliminates exactly), per attachment node (every layer)
 *   and x/y/z: u(node) = sum_i w_i u(wall node i), w the bilinear weights of the node's
 *   nearest point on the same crown faces, within the same tolerance (a node further away
 *   fails the export, naming it): the .inp *TIE's node-to-surface projection. FEBio 4.11's
 *   tied-elastic contact on the solid leaflets' attachment side faces found no contact pairs
 *   (those faces stand across the wall surface, not on it) and left the leaflets free; shells
 *   have an edge there, no face. Shell nodes are coupled in translation only (a hinge about
 *   the attachment line; FEBio's shells have no rotational degrees of freedom to tie).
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
 *   matrix stiffened strongly along the fibres; they are not a published leaflet fit (none
 *   could be checked where this was written): pass a calibrated set (options hgo, avm export
 *   --hgo c=..,k1=..,k2=..,kappa=..; k stays 1000 c).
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
 *   the opposite sign, CalculiX's S4R pressure pushing along the normal), NLGEOM off, U
 *   printed (free edges, H0, ALL_NODES) and written to the .frd. .feb: Surface
 *   leaflets_aortic, a follower pressure ramped over 5 time steps (FEBio is a nonlinear
 *   solver; the automatic stepper may cut them), displacements of all nodes in the .log.
 * FEBio specifics: its shells (FESSIShellDomain) have their nodes on the front face and the
 *   material behind it, against the facet normal, and FEBio 4 has no shell offset; so the
 *   wall's shells are written reversed (the wall grows outward from the lumen surface, as the
 *   .inp's OFFSET=-0.5) and a leaflet's shell lies on the ventricular side of its surface,
 *   half a thickness off the .inp's mid-surface. FEBio's default quad4 shell is stiffer in
 *   bending on these meshes than CalculiX's S4R (peak displacement about a quarter of
 *   CalculiX's at a small load; results/fe.md); its EAS and ANS shells were closer but did not
 *   converge at 80 mmHg with the placeholder material. Solids: FEBio's hex8 is CalculiX's
 *   C3D8 (full_integration), not the default C3D8R; with one element through a leaflet the
 *   fully integrated hex locks in bending.
 */
#ifndef AVM_FE_H
#define AVM_FE_H

#include "avm_geometry.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Leaflet material of the export (see "Materials" above). */
typedef enum AvmFeLeafletMaterial {
  AVM_FE_LEAFLET_LINEAR = 0, /* placeholder linear elastic (leaflet_modulus, poisson) */
  AVM_FE_LEAFLET_HGO = 1     /* fibre-reinforced Holzapfel-Gasser-Ogden, fibres circumferential (.feb only) */
} AvmFeLeafletMaterial;

typedef struct AvmFeOptions {
  int solid;                             /* 0: shells (quad4/S4R); 1: hexahedra (hex8/C3D8R) */
  int layers;                            /* hexahedra through the thickness, 1..16 (solid only) */
  double thickness[AVM_COMPONENT_COUNT]; /* mm per component: wall, leaflet0, leaflet1, leaflet2 */
  double leaflet_modulus, wall_modulus;  /* MPa, placeholder linear elastic materials */
  double poisson;                        /* placeholder Poisson ratio for both */
  int demo_step;       /* append a static load case ("Demo step" above): both wall rims fixed,
                          pressure demo_pressure on the leaflets' aortic side (.inp: NLGEOM off,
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

/* Check options (thickness 0.01..20 mm, layers 1..16, moduli > 0, 0 <= nu < 0.5). */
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

/* What the solid offset had to do (see the header comment); all zero for shells. */
typedef struct AvmFeSolidReport {
  int smoothing_passes;        /* global smoothing passes of the directions */
  size_t tangled_corners;      /* surface corners below the corner margin before step 2 */
  size_t tangled_corners_left; /* ... after step 2 (0 on success) */
  size_t directions_turned;    /* nodes whose direction step 2 turned (first round) */
  size_t nodes_moved;          /* surface nodes moved (step 2's tangent-plane moves and step 4) */
  size_t set_nodes_moved;      /* ... of which node set members (moved only as a last resort) */
  int boundary_phase;          /* 1 when step 2 had to let node set members move */
  double max_move;             /* mm, the largest such move (from the input surface) */
  int relax_passes;            /* passes of step 3 (0: no hex column folded) */
  size_t nodes_thinned[AVM_COMPONENT_COUNT];         /* nodes with thickness below nominal */
  double min_thickness_fraction[AVM_COMPONENT_COUNT]; /* smallest applied / nominal (1: none) */
  size_t elements_thinned;     /* hexes with a thinned node (element set THINNED) */
  double max_tilt_deg;         /* largest angle between a direction and the node's area normal */
  double min_scaled_jacobian;  /* Verdict hex scaled Jacobian, smallest over the mesh */
  int conditioning_rounds;     /* rounds of surface conditioning before steps 1-3 succeeded (0: none) */
  size_t nodes_conditioned;    /* surface nodes the conditioning moved */
} AvmFeSolidReport;

/* The solid offset's report (NULL for NULL; for shells the one-layer offset's, zeros when
 * avm_fe_shell_expansion is 0). */
AVM_API const AvmFeSolidReport* avm_fe_solid_report(const AvmFeMesh* fe);
/* Passes of local direction relaxation the solid offset needed (report->relax_passes). */
AVM_API int avm_fe_relaxation_passes(const AvmFeMesh* fe);
/* Applied thickness (mm) per surface node (surface_node_count values), and the distance each
 * surface node was moved to untangle the surface: solids, and shells with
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
