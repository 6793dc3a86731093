/* Abaqus .inp writer (by hand: no library writes it), CalculiX-compatible keywords.
 * Layout and the tie choice are documented in avm_fe.h. */
#include <stdio.h>
#include <string.h>

#include "avm_fe_internal.h"

static const char* const kElsetNames[AVM_COMPONENT_COUNT] = {"WALL", "LEAFLET0", "LEAFLET1", "LEAFLET2"};

/* ids (0-based) as 1-based data lines of at most 16 ids. */
static void write_id_lines(AvmFeText* t, const int32_t* ids, size_t n) {
  for (size_t i = 0; i < n; ++i)
    avm_fe_text_printf(t, "%d%s", ids[i] + 1, (i + 1) % 16 == 0 || i + 1 == n ? "\n" : ", ");
}

static void write_elements(AvmFeText* t, const AvmFeMesh* fe) {
  const char* type = fe->solid ? "C3D8R" : "S4R";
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

/* Element set of the innermost-layer leaflet elements of component c (the pressure face). */
static void write_leaflet_load_elset(AvmFeText* t, const AvmFeMesh* fe) {
  avm_fe_text_printf(t, "*ELSET, ELSET=LEAFLETS_LOADED\n");
  size_t count = 0;
  for (size_t e = 0; e < fe->surface_quads; ++e)
    if (fe->component[e] != AVM_COMPONENT_WALL)
      avm_fe_text_printf(t, "%zu%s", e + 1, ++count % 16 == 0 ? "\n" : ", ");
  if (count % 16 != 0) {
    t->size -= 2; /* drop the trailing ", " */
    avm_fe_text_printf(t, "\n");
  }
}

static void write_sets(AvmFeText* t, const AvmFeMesh* fe) {
  for (size_t i = 0; i < fe->n_sets; ++i) {
    avm_fe_text_printf(t, "*NSET, NSET=%s\n", fe->sets[i].name);
    write_id_lines(t, fe->sets[i].ids, fe->sets[i].count);
  }
  avm_fe_text_printf(t, "*ELSET, ELSET=WALL_TIE\n");
  write_id_lines(t, fe->tie_master, fe->n_tie_master);
  write_leaflet_load_elset(t, fe);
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

static void write_materials_sections(AvmFeText* t, const AvmFeMesh* fe, const AvmFeOptions* o) {
  avm_fe_text_printf(t,
                     "** Placeholder materials (linear elastic, N/mm/MPa): replace with a calibrated law.\n"
                     "*MATERIAL, NAME=WALL_PLACEHOLDER\n*ELASTIC\n%.6g, %.6g\n"
                     "*MATERIAL, NAME=LEAFLET_PLACEHOLDER\n*ELASTIC\n%.6g, %.6g\n",
                     o->wall_modulus, o->poisson, o->leaflet_modulus, o->poisson);
  for (int c = 0; c < AVM_COMPONENT_COUNT; ++c) {
    const char* mat = c == AVM_COMPONENT_WALL ? "WALL_PLACEHOLDER" : "LEAFLET_PLACEHOLDER";
    if (fe->solid) {
      avm_fe_text_printf(t, "*SOLID SECTION, ELSET=%s, MATERIAL=%s\n", kElsetNames[c], mat);
    } else {
      /* The wall surface is the lumen face: the shell grows outwards from it. */
      avm_fe_text_printf(t, "*SHELL SECTION, ELSET=%s, MATERIAL=%s%s%s\n%.6g\n", kElsetNames[c], mat,
                         c == AVM_COMPONENT_WALL ? ", OFFSET=-0.5" : "", fe->shell_expansion ? ", NODAL THICKNESS" : "",
                         fe->thickness[c]);
    }
  }
  if (fe->solid || !fe->shell_expansion) return;
  /* CalculiX expands each S4R into a C3D8R along the node normals: these are the one-layer
   * solid offset's directions and thicknesses (avm_fe.h), so the expansion has no inverted
   * element even where the fitted surface folds. */
  avm_fe_text_printf(t, "** Shell expansion: node normals and thickness of the one-layer solid offset (avm_fe.h).\n"
                        "*NODAL THICKNESS\n");
  for (size_t i = 0; i < fe->surface_nodes; ++i) avm_fe_text_printf(t, "%zu, %.9g\n", i + 1, fe->node_thickness[i]);
  avm_fe_text_printf(t, "*NORMAL\n");
  for (size_t e = 0; e < fe->n_elements; ++e)
    for (int k = 0; k < 4; ++k) {
      int32_t v = fe->conn[4 * e + (size_t)k];
      const double* d = fe->node_dir + 3 * (size_t)v;
      avm_fe_text_printf(t, "%zu, %d, %.9g, %.9g, %.9g\n", e + 1, v + 1, d[0], d[1], d[2]);
    }
}

static void write_ties(AvmFeText* t, const AvmFeMesh* fe) {
  double tol = 1.0;
  for (int c = 0; c < AVM_COMPONENT_COUNT; ++c)
    if (2.0 * fe->thickness[c] > tol) tol = 2.0 * fe->thickness[c];
  avm_fe_text_printf(t,
                     "** Leaflet-wall attachment: the leaflets share no nodes with the wall, so each leaflet's\n"
                     "** attachment nodes (slave) are tied to the wall faces at the crown (master).\n"
                     "*SURFACE, NAME=WALL_TIE_SURF, TYPE=ELEMENT\nWALL_TIE, %s\n",
                     fe->solid ? "S1" : "SPOS");
  for (int k = 0; k < 3; ++k) {
    avm_fe_text_printf(t, "*SURFACE, NAME=LEAFLET%d_ATTACH_SURF, TYPE=NODE\nleaflet%d_attachment\n", k, k);
    avm_fe_text_printf(t, "*TIE, NAME=TIE_LEAFLET%d, POSITION TOLERANCE=%.3g, ADJUST=NO\nLEAFLET%d_ATTACH_SURF, WALL_TIE_SURF\n",
                       k, tol, k);
  }
}

static void write_demo_step(AvmFeText* t, const AvmFeMesh* fe, const AvmFeOptions* o) {
  avm_fe_text_printf(t,
                     "** Demonstration load case: both wall rims clamped, a uniform pressure on the leaflets.\n"
                     "*BOUNDARY\nwall_inflow, 1, 3\nwall_outflow, 1, 3\n"
                     "*STEP\n*STATIC\n*DLOAD\nLEAFLETS_LOADED, %s, %.6g\n",
                     fe->solid ? "P1" : "P", o->demo_pressure);
  for (int k = 0; k < 3; ++k) avm_fe_text_printf(t, "*NODE PRINT, NSET=leaflet%d_free_edge\nU\n", k);
  avm_fe_text_printf(t, "*NODE PRINT, NSET=H0\nU\n*END STEP\n");
}

AvmStatus avm_fe_write_inp(AvmContext* ctx, const AvmFeMesh* fe, const AvmFeOptions* options, const char* path) {
  if (!fe || !path) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "inp: NULL mesh or path");
  AvmFeOptions o;
  AvmStatus st = avm_fe_resolve_options(ctx, options, &o);
  if (st != AVM_OK) return st;
  AvmFeText t = {0};
  avm_fe_text_printf(&t,
                     "*HEADING\nAorticValveMesher %s %s mesh: %zu nodes, %zu %s elements; mm, N, MPa\n"
                     "** Components: ELSET WALL, LEAFLET0..2. Node sets: template boundary sets and landmarks\n"
                     "** (solid meshes: every layer copy through the thickness).\n",
                     avm_version_string(), fe->solid ? "solid" : "shell", fe->n_nodes, fe->n_elements,
                     fe->solid ? "C3D8R" : "S4R");
  avm_fe_text_printf(&t, "*NODE\n");
  for (size_t i = 0; i < fe->n_nodes; ++i)
    avm_fe_text_printf(&t, "%zu, %.12g, %.12g, %.12g\n", i + 1, fe->xyz[3 * i], fe->xyz[3 * i + 1], fe->xyz[3 * i + 2]);
  write_elements(&t, fe);
  write_sets(&t, fe);
  write_materials_sections(&t, fe, &o);
  write_ties(&t, fe);
  if (o.demo_step) write_demo_step(&t, fe, &o);
  return avm_fe_text_commit(ctx, &t, path);
}
