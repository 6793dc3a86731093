/* FEBio .feb writer (febio_spec 4.0), by hand: no library writes it. Layout in avm_fe.h. */
#include <stdio.h>
#include <string.h>

#include "avm_fe_internal.h"

static const char* const kDomainNames[AVM_COMPONENT_COUNT] = {"Wall", "Leaflet0", "Leaflet1", "Leaflet2"};

static void write_list(AvmFeText* t, const int32_t* ids, size_t n) {
  for (size_t i = 0; i < n; ++i) avm_fe_text_printf(t, "%s%d", i ? "," : "", ids[i] + 1);
}

static void write_nodes_elements(AvmFeText* t, const AvmFeMesh* fe) {
  avm_fe_text_printf(t, "  <Mesh>\n    <Nodes name=\"AllNodes\">\n");
  for (size_t i = 0; i < fe->n_nodes; ++i)
    avm_fe_text_printf(t, "      <node id=\"%zu\">%.12g,%.12g,%.12g</node>\n", i + 1, fe->xyz[3 * i], fe->xyz[3 * i + 1],
                       fe->xyz[3 * i + 2]);
  avm_fe_text_printf(t, "    </Nodes>\n");
  const int npe = fe->nodes_per_element;
  for (int c = 0; c < AVM_COMPONENT_COUNT; ++c) {
    avm_fe_text_printf(t, "    <Elements type=\"%s\" name=\"%s\">\n", fe->solid ? "hex8" : "quad4", kDomainNames[c]);
    for (size_t e = 0; e < fe->n_elements; ++e) {
      if (fe->component[e] != c) continue;
      avm_fe_text_printf(t, "      <elem id=\"%zu\">", e + 1);
      write_list(t, fe->conn + (size_t)npe * e, (size_t)npe);
      avm_fe_text_printf(t, "</elem>\n");
    }
    avm_fe_text_printf(t, "    </Elements>\n");
  }
  for (size_t s = 0; s < fe->n_sets; ++s) {
    avm_fe_text_printf(t, "    <NodeSet name=\"%s\">", fe->sets[s].name);
    write_list(t, fe->sets[s].ids, fe->sets[s].count);
    avm_fe_text_printf(t, "</NodeSet>\n");
  }
}

/* Wall lumen faces of the tie master cells (solid: innermost layer face, outward order). */
static void write_wall_surface(AvmFeText* t, const AvmFeMesh* fe) {
  avm_fe_text_printf(t, "    <Surface name=\"wall_tie\">\n");
  for (size_t i = 0; i < fe->n_tie_master; ++i) {
    const int32_t* v = fe->conn + (size_t)fe->nodes_per_element * (size_t)fe->tie_master[i];
    if (fe->solid)
      avm_fe_text_printf(t, "      <quad4 id=\"%zu\">%d,%d,%d,%d</quad4>\n", i + 1, v[0] + 1, v[3] + 1, v[2] + 1, v[1] + 1);
    else
      avm_fe_text_printf(t, "      <quad4 id=\"%zu\">%d,%d,%d,%d</quad4>\n", i + 1, v[0] + 1, v[1] + 1, v[2] + 1, v[3] + 1);
  }
  avm_fe_text_printf(t, "    </Surface>\n");
}

/* Solid leaflets: the attachment faces (side q0-q1 of the row-0 cells, every layer). */
static void write_leaflet_surfaces(AvmFeText* t, const AvmFeMesh* fe) {
  for (int k = 0; k < 3; ++k) {
    const AvmFeNodeSet* att = avm_fe_find_set(fe, k == 0 ? "leaflet0_attachment" : k == 1 ? "leaflet1_attachment"
                                                                                             : "leaflet2_attachment");
    avm_fe_text_printf(t, "    <Surface name=\"leaflet%d_attachment_faces\">\n", k);
    size_t id = 0;
    for (size_t e = 0; e < fe->n_elements && att; ++e) {
      if (fe->component[e] != 1 + k) continue;
      const int32_t* v = fe->conn + 8 * e;
      int on0 = 0, on1 = 0;
      for (size_t i = 0; i < att->count; ++i) {
        on0 |= att->ids[i] == v[0];
        on1 |= att->ids[i] == v[1];
      }
      if (on0 && on1)
        avm_fe_text_printf(t, "      <quad4 id=\"%zu\">%d,%d,%d,%d</quad4>\n", ++id, v[0] + 1, v[4] + 1, v[5] + 1, v[1] + 1);
    }
    avm_fe_text_printf(t, "    </Surface>\n    <SurfacePair name=\"tie_leaflet%d\">\n      <primary>wall_tie</primary>\n"
                          "      <secondary>leaflet%d_attachment_faces</secondary>\n    </SurfacePair>\n", k, k);
  }
}

/* Domains; shells carry their component's thickness as the ShellDomain parameter
 * shell_thickness (FEBio 4's FEShellDomainNew parameter; every FEBio 4 reader takes it, while
 * MeshData ElementData type="shell thickness" is not read by every 4.x version). */
static void write_domains(AvmFeText* t, const AvmFeMesh* fe) {
  avm_fe_text_printf(t, "  <MeshDomains>\n");
  for (int c = 0; c < AVM_COMPONENT_COUNT; ++c) {
    const char* mat = c == AVM_COMPONENT_WALL ? "wall_placeholder" : "leaflet_placeholder";
    if (fe->solid)
      avm_fe_text_printf(t, "    <SolidDomain name=\"%s\" mat=\"%s\"/>\n", kDomainNames[c], mat);
    else
      avm_fe_text_printf(t, "    <ShellDomain name=\"%s\" mat=\"%s\">\n      <shell_thickness>%.6g</shell_thickness>\n"
                            "    </ShellDomain>\n", kDomainNames[c], mat, fe->thickness[c]);
  }
  avm_fe_text_printf(t, "  </MeshDomains>\n");
  if (!fe->solid && fe->report.elements_thinned)
    avm_fe_text_printf(t, "  <!-- %zu shells have a node whose offset thickness is below nominal (the .inp's *NODAL\n"
                          "       THICKNESS and .vtu's OffsetThickness carry it); FEBio gets the nominal thickness. -->\n",
                       fe->report.elements_thinned);
}

AvmStatus avm_fe_write_feb(AvmContext* ctx, const AvmFeMesh* fe, const AvmFeOptions* options, const char* path) {
  if (!fe || !path) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "feb: NULL mesh or path");
  AvmFeOptions o;
  AvmStatus st = avm_fe_resolve_options(ctx, options, &o);
  if (st != AVM_OK) return st;
  AvmFeText t = {0};
  avm_fe_text_printf(&t,
                     "<?xml version=\"1.0\" encoding=\"ISO-8859-1\"?>\n"
                     "<!-- AorticValveMesher %s %s mesh; mm, N, MPa. Placeholder linear elastic materials. -->\n"
                     "<febio_spec version=\"4.0\">\n  <Module type=\"solid\"/>\n"
                     "  <Control>\n    <analysis>STATIC</analysis>\n    <time_steps>1</time_steps>\n"
                     "    <step_size>1</step_size>\n  </Control>\n  <Material>\n"
                     "    <material id=\"1\" name=\"wall_placeholder\" type=\"isotropic elastic\">\n"
                     "      <density>1</density>\n      <E>%.6g</E>\n      <v>%.6g</v>\n    </material>\n"
                     "    <material id=\"2\" name=\"leaflet_placeholder\" type=\"isotropic elastic\">\n"
                     "      <density>1</density>\n      <E>%.6g</E>\n      <v>%.6g</v>\n    </material>\n  </Material>\n",
                     avm_version_string(), fe->solid ? "solid" : "shell", o.wall_modulus, o.poisson, o.leaflet_modulus,
                     o.poisson);
  write_nodes_elements(&t, fe);
  write_wall_surface(&t, fe);
  if (fe->solid) write_leaflet_surfaces(&t, fe);
  avm_fe_text_printf(&t, "  </Mesh>\n");
  write_domains(&t, fe);
  avm_fe_text_printf(&t, "  <Boundary>\n");
  static const char* const rims[2] = {"wall_inflow", "wall_outflow"};
  for (int r = 0; r < 2; ++r)
    avm_fe_text_printf(&t,
                       "    <bc name=\"fix_%s\" node_set=\"%s\" type=\"zero displacement\">\n"
                       "      <x_dof>1</x_dof>\n      <y_dof>1</y_dof>\n      <z_dof>1</z_dof>\n    </bc>\n",
                       rims[r], rims[r]);
  avm_fe_text_printf(&t, "  </Boundary>\n");
  if (fe->solid) {
    avm_fe_text_printf(&t, "  <Contact>\n");
    for (int k = 0; k < 3; ++k)
      avm_fe_text_printf(&t,
                         "    <contact name=\"tie_leaflet%d\" type=\"tied-elastic\" surface_pair=\"tie_leaflet%d\">\n"
                         "      <penalty>1</penalty>\n      <auto_penalty>1</auto_penalty>\n"
                         "      <tolerance>0.1</tolerance>\n    </contact>\n", k, k);
    avm_fe_text_printf(&t, "  </Contact>\n");
  } else {
    avm_fe_text_printf(&t, "  <!-- Shells: the leaflet attachment is an edge (NodeSet leaflet<k>_attachment) on the wall\n"
                           "       Surface wall_tie; FEBio has no edge-to-surface tie, couple them as your model needs. -->\n");
  }
  avm_fe_text_printf(&t, "</febio_spec>\n");
  return avm_fe_text_commit(ctx, &t, path);
}
