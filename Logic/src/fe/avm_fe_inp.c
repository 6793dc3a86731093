/* Abaqus .inp writer (by hand: no library writes it), CalculiX-compatible keywords.
 * Layout and the tie choice are documented in avm_fe.h. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "avm_fe_write.h"

static const char* const kElsetNames[AVM_COMPONENT_COUNT] = {"WALL", "LEAFLET0", "LEAFLET1", "LEAFLET2"};

/* ids (0-based) as 1-based data lines of at most 16 ids. */
static void write_id_lines(AvmFeText* t, const int32_t* ids, size_t n) {
  for (size_t i = 0; i < n; ++i)
    avm_fe_text_printf(t, "%d%s", ids[i] + 1, (i + 1) % 16 == 0 || i + 1 == n ? "\n" : ", ");
}

static void write_elements(AvmFeText* t, const AvmFeMesh* fe, const AvmFeOptions* o) {
  /* Shells are S4, which CalculiX expands into a C3D8I (incompatible modes) through the
   * thickness: S4R's expansion, a one-point C3D8R with a single element through the
   * thickness, has only its hourglass control against bending (a simply supported 10 x 2 x
   * 0.4 mm strip of 1 mm cells deflects 1.21 mm as S4R, 0.120 mm as S4, 0.122 mm by beam
   * theory; avm_fe.h "FEBio specifics"). */
  const char* type = fe->solid ? (o->full_integration ? "C3D8" : "C3D8R") : "S4";
  const int npe = fe->nodes_per_element;
  for (int c = 0; c < AVM_COMPONENT_COUNT; ++c) {
    avm_fe_text_printf(t, "*ELEMENT, TYPE=%s, ELSET=%s\n", type, kElsetNames[c]);
    for (size_t e = 0; e < fe->n_elements; ++e) {
      if (fe->component[e] != c) continue;
      const int32_t* v = fe->conn + (size_t)npe * e;
      avm_fe_text_printf(t, "%zu", e + 1);
      for (int k = 0; k < npe; ++k) avm_fe_text_printf(t, ", %d", v[k] + 1);
      avm_fe_text_printf(t, "\n");
    }
  }
}

/* Element sets LEAFLET<k>_AORTIC: the elements whose face carries the demo step's pressure on
 * leaflet k's aortic side (shells: the leaflet's quads; solids: the layer on the aortic side). */
static void write_aortic_elsets(AvmFeText* t, const AvmFeMesh* fe) {
  const size_t nq = fe->surface_quads;
  for (int k = 0; k < 3; ++k) {
    int sign = avm_fe_leaflet_aortic_sign(fe, k);
    size_t layer = fe->solid && sign > 0 ? (size_t)fe->layers - 1 : 0;
    avm_fe_text_printf(t, "*ELSET, ELSET=LEAFLET%d_AORTIC\n", k);
    size_t count = 0;
    for (size_t c = 0; c < nq; ++c)
      if (fe->component[c] == 1 + k) avm_fe_text_printf(t, "%zu%s", layer * nq + c + 1, ++count % 16 == 0 ? "\n" : ", ");
    if (count % 16 != 0) {
      t->size -= 2; /* drop the trailing ", " */
      avm_fe_text_printf(t, "\n");
    }
  }
}

static void write_sets(AvmFeText* t, const AvmFeMesh* fe) {
  for (size_t i = 0; i < fe->n_sets; ++i) {
    avm_fe_text_printf(t, "*NSET, NSET=%s\n", fe->sets[i].name);
    write_id_lines(t, fe->sets[i].ids, fe->sets[i].count);
  }
  avm_fe_text_printf(t, "*ELSET, ELSET=WALL_TIE\n");
  write_id_lines(t, fe->tie_master, fe->n_tie_master);
  write_aortic_elsets(t, fe);
  if (fe->node_thickness && fe->report.elements_thinned) {
    /* Elements whose column thickness was reduced below nominal (see avm_fe.h, step 3). */
    avm_fe_text_printf(t, "** %zu elements have a node whose thickness was reduced below nominal\n*ELSET, ELSET=THINNED\n",
                       fe->report.elements_thinned);
    size_t count = 0;
    for (size_t e = 0; e < fe->n_elements; ++e) {
      const int32_t* h = fe->conn + (size_t)fe->nodes_per_element * e;
      int thin = 0;
      for (int k = 0; k < 4 && !thin; ++k) {
        size_t v = (size_t)h[k] % fe->surface_nodes;
        thin = fe->node_thickness[v] < fe->thickness[fe->node_component[v]] * (1.0 - 1e-9);
      }
      if (thin) avm_fe_text_printf(t, "%zu%s", e + 1, ++count % 16 == 0 || count == fe->report.elements_thinned ? "\n" : ", ");
    }
  }
}

static int write_materials_sections(AvmFeText* t, const AvmFeMesh* fe, const AvmFeOptions* o) {
  avm_fe_text_printf(t,
                     "** Placeholder materials (linear elastic, N/mm/MPa): replace with a calibrated law.\n"
                     "*MATERIAL, NAME=WALL_PLACEHOLDER\n*ELASTIC\n%.6g, %.6g\n"
                     "*MATERIAL, NAME=LEAFLET_PLACEHOLDER\n*ELASTIC\n%.6g, %.6g\n",
                     o->wall_modulus, o->poisson, o->leaflet_modulus, o->poisson);
  /* Local material axes per element (avm_fe_material_axes): first axis circumferential, second
   * radial (leaflets) or axial (wall); the sections refer to them. */
  avm_fe_text_printf(t, "** Material axes per element: a (circumferential), then b (leaflets radial, wall axial).\n"
                        "*DISTRIBUTION, NAME=AXES_DIST\n, 1., 0., 0., 0., 1., 0.\n");
  for (size_t e = 0; e < fe->n_elements; ++e) {
    double a[3], d[3];
    avm_fe_element_axes(fe, e, a, d);
    avm_fe_text_printf(t, "%zu, %.9g, %.9g, %.9g, %.9g, %.9g, %.9g\n", e + 1, a[0], a[1], a[2], d[0], d[1], d[2]);
  }
  avm_fe_text_printf(t, "*ORIENTATION, NAME=AXES\nAXES_DIST\n");
  for (int c = 0; c < AVM_COMPONENT_COUNT; ++c) {
    const char* mat = c == AVM_COMPONENT_WALL ? "WALL_PLACEHOLDER" : "LEAFLET_PLACEHOLDER";
    if (fe->solid) {
      avm_fe_text_printf(t, "*SOLID SECTION, ELSET=%s, MATERIAL=%s, ORIENTATION=AXES\n", kElsetNames[c], mat);
    } else {
      /* The wall surface is the lumen face: the shell grows outwards from it. */
      avm_fe_text_printf(t, "*SHELL SECTION, ELSET=%s, MATERIAL=%s, ORIENTATION=AXES%s%s\n%.6g\n", kElsetNames[c], mat,
                         c == AVM_COMPONENT_WALL ? ", OFFSET=-0.5" : "", fe->shell_expansion ? ", NODAL THICKNESS" : "",
                         fe->thickness[c]);
    }
  }
  if (fe->solid || !fe->shell_expansion) return 1;
  /* CalculiX expands each S4 into a C3D8I along the normals given here, per element corner
   * (avm_fe_expansion_directors): FEBio's own directors (the facet normals averaged) wherever
   * that expansion is valid, one per side of a crease sharper than CalculiX's knot angle (so
   * it joins the sides by the knot it would make with its own normals), and the one-layer
   * solid offset's directions, valid by construction, at the nodes of the elements where the
   * expansion would fold. Thickness from the same offset. */
  double* cdir = (double*)malloc(12 * fe->n_elements * sizeof(double) + 1);
  unsigned char* own = (unsigned char*)malloc(fe->n_nodes + 1);
  size_t split = 0;
  if (!cdir || !own || !avm_fe_expansion_directors(fe, cdir, own, &split)) {
    free(cdir);
    free(own);
    return 0;
  }
  size_t from_offset = 0;
  for (size_t i = 0; i < fe->n_nodes; ++i) from_offset += own[i];
  avm_fe_text_printf(t, "** Shell expansion: node normals (the shells' facet normals averaged, FEBio's directors; one\n"
                        "** per side at the %zu nodes where shells meet at more than %g degrees, which CalculiX joins\n"
                        "** by a knot; the one-layer solid offset's direction at the %zu nodes where those would fold\n"
                        "** the expansion) and the offset's thickness (avm_fe.h).\n*NODAL THICKNESS\n",
                     split, AVM_FE_KNOT_DEG, from_offset);
  for (size_t i = 0; i < fe->surface_nodes; ++i) avm_fe_text_printf(t, "%zu, %.9g\n", i + 1, fe->node_thickness[i]);
  avm_fe_text_printf(t, "*NORMAL\n");
  for (size_t e = 0; e < fe->n_elements; ++e)
    for (int k = 0; k < 4; ++k) {
      int32_t v = fe->conn[4 * e + (size_t)k];
      const double* d = cdir + 3 * (4 * e + (size_t)k);
      avm_fe_text_printf(t, "%zu, %d, %.9g, %.9g, %.9g\n", e + 1, v + 1, d[0], d[1], d[2]);
    }
  free(cdir);
  free(own);
  return 1;
}

static void write_ties(AvmFeText* t, const AvmFeMesh* fe) {
  double tol = avm_fe_attach_tolerance(fe);
  avm_fe_text_printf(t,
                     "** Leaflet-wall attachment: the leaflets share no nodes with the wall, so each leaflet's\n"
                     "** attachment nodes (slave) are tied to the wall's lumen faces at the crown (master).\n"
                     "*SURFACE, NAME=WALL_TIE_SURF, TYPE=ELEMENT\nWALL_TIE, %s\n",
                     fe->solid ? "S1" : "SNEG");
  for (int k = 0; k < 3; ++k) {
    avm_fe_text_printf(t, "*SURFACE, NAME=LEAFLET%d_ATTACH_SURF, TYPE=NODE\nleaflet%d_attachment\n", k, k);
    avm_fe_text_printf(t, "*TIE, NAME=TIE_LEAFLET%d, POSITION TOLERANCE=%.3g, ADJUST=NO\nLEAFLET%d_ATTACH_SURF, WALL_TIE_SURF\n",
                       k, tol, k);
  }
}

static void write_demo_step(AvmFeText* t, const AvmFeMesh* fe, const AvmFeOptions* o) {
  avm_fe_text_printf(t,
                     "** Demonstration load case: both wall rims fixed, a uniform pressure on the leaflets'\n"
                     "** aortic side (avm_fe.h \"Demo step\").\n"
                     "*NSET, NSET=ALL_NODES, GENERATE\n1, %zu, 1\n"
                     "*BOUNDARY\nwall_inflow, 1, 3\nwall_outflow, 1, 3\n"
                     "** Geometrically nonlinear (NLGEOM), as FEBio always is; *ELASTIC then is St Venant-Kirchhoff,\n"
                     "** FEBio's \"isotropic elastic\". The whole step is tried first; CalculiX cuts it back by itself.\n"
                     "*STEP, NLGEOM, INC=1000\n*STATIC\n1., 1., 1e-05, 1.\n*DLOAD\n",
                     fe->n_nodes);
  /* Solids: P2 is the top face (layer copies grow along the normal), P1 the bottom face; a
   * positive pressure pushes into the face. Shells: CalculiX 2.20's P on an S4(R) pushes along
   * the shell normal (seen: leaflets moved towards the outflow under a positive P), so the
   * aortic side's pressure is negative there (S4 as S4R). */
  for (int k = 0; k < 3; ++k) {
    int sign = avm_fe_leaflet_aortic_sign(fe, k);
    const char* label = fe->solid ? (sign > 0 ? "P2" : "P1") : "P";
    double p = !fe->solid && sign > 0 ? -o->demo_pressure : o->demo_pressure;
    avm_fe_text_printf(t, "LEAFLET%d_AORTIC, %s, %.6g\n", k, label, p);
  }
  for (int k = 0; k < 3; ++k) avm_fe_text_printf(t, "*NODE PRINT, NSET=leaflet%d_free_edge\nU\n", k);
  /* Every node's displacement: .dat (shells: the reference nodes) and .frd (shells: the nodes
   * CalculiX expands them into). */
  avm_fe_text_printf(t, "*NODE PRINT, NSET=H0\nU\n*NODE PRINT, NSET=ALL_NODES\nU\n*NODE FILE\nU\n*END STEP\n");
}

AvmStatus avm_fe_write_inp(AvmContext* ctx, const AvmFeMesh* fe, const AvmFeOptions* options, const char* path) {
  if (!fe || !path) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "inp: NULL mesh or path");
  AvmFeOptions o;
  AvmStatus st = avm_fe_resolve_options(ctx, options, &o);
  if (st != AVM_OK) return st;
  if (o.leaflet_material != AVM_FE_LEAFLET_LINEAR)
    return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT,
                    "inp: only the linear leaflet material is written to .inp (CalculiX has no built-in "
                    "Holzapfel-Gasser-Ogden law; the .feb has it)");
  AvmFeText t = {0};
  avm_fe_text_printf(&t,
                     "*HEADING\nAorticValveMesher %s %s mesh: %zu nodes, %zu %s elements; mm, N, MPa\n"
                     "** Components: ELSET WALL, LEAFLET0..2. Node sets: template boundary sets and landmarks\n"
                     "** (solid meshes: every layer copy through the thickness).\n",
                     avm_version_string(), fe->solid ? "solid" : "shell", fe->n_nodes, fe->n_elements,
                     fe->solid ? (o.full_integration ? "C3D8" : "C3D8R") : "S4");
  if (!fe->solid && !fe->shell_expansion)
    avm_fe_text_printf(&t, "** WARNING: the surface is tangled (no valid one-layer offset of it exists), so these shells\n"
                           "** have no *NORMAL / *NODAL THICKNESS and overlap where it folds; CalculiX may refuse their\n"
                           "** expansion (nonpositive Jacobian). Refit or repair the surface.\n");
  avm_fe_text_printf(&t, "*NODE\n");
  for (size_t i = 0; i < fe->n_nodes; ++i)
    avm_fe_text_printf(&t, "%zu, %.12g, %.12g, %.12g\n", i + 1, fe->xyz[3 * i], fe->xyz[3 * i + 1], fe->xyz[3 * i + 2]);
  write_elements(&t, fe, &o);
  write_sets(&t, fe);
  if (!write_materials_sections(&t, fe, &o)) {
    free(t.data);
    return avm_fail(ctx, AVM_ERR_NO_MEMORY, "inp: out of memory for the shell normals");
  }
  write_ties(&t, fe);
  if (o.demo_step) write_demo_step(&t, fe, &o);
  return avm_fe_text_commit(ctx, &t, path);
}
