/* FEBio .feb writer (febio_spec 4.0), by hand: no library writes it. Layout in avm_fe.h
 * ("FEBio"); every section was checked against FEBio 4.11's reader by solving the files. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "avm_fe_write.h"
#include "avm_vec3.h"

static const char* const kDomainNames[AVM_COMPONENT_COUNT] = {"Wall", "Leaflet0", "Leaflet1", "Leaflet2"};

/* Time steps of the demo step: the load ramps linearly over them (FEBio is a nonlinear solver;
 * the automatic stepper may cut a step, down to 1/100 of it, when Newton's iterations do not
 * converge). */
#define FEB_DEMO_STEPS 5

static void write_list(AvmFeText* t, const int32_t* ids, size_t n) {
  for (size_t i = 0; i < n; ++i) avm_fe_text_printf(t, "%s%d", i ? "," : "", ids[i] + 1);
}

/* FEBio's shells (FESSIShellDomain) have their nodes on the front face and the material behind
 * it, against the facet normal, so the wall's shells are written reversed (the wall's quads face
 * outward; its shell grows outward from the lumen surface, as the .inp's OFFSET=-0.5). */
static int reversed_shell(const AvmFeMesh* fe, size_t e) { return !fe->solid && fe->component[e] == AVM_COMPONENT_WALL; }

/* Where FEBio gets a leaflet shell node: the node moved half the leaflet's thickness along its
 * director (FEBio's own: the unit sum of the adjacent shells' facet normals), so that the shell,
 * which lies behind its nodes, spans the leaflet's mid-surface +- t/2 as the .inp's S4 and the
 * solid export do. Shells only; wall nodes stay (the wall grows outward from the lumen surface,
 * reversed_shell). out gets 3 * n_nodes coordinates; returns 0 when out of memory. */
static int shell_front_faces(const AvmFeMesh* fe, double* out) {
  memcpy(out, fe->xyz, 3 * fe->n_nodes * sizeof(double));
  if (fe->solid) return 1;
  double* dir = (double*)malloc(3 * fe->n_nodes * sizeof(double) + 1);
  if (!dir) return 0;
  avm_fe_facet_directors(fe, dir);
  for (size_t i = 0; i < fe->n_nodes; ++i) {
    int c = fe->node_component[i];
    if (c == AVM_COMPONENT_WALL) continue;
    for (int k = 0; k < 3; ++k) out[3 * i + (size_t)k] += 0.5 * fe->thickness[c] * dir[3 * i + (size_t)k];
  }
  free(dir);
  return 1;
}

static int write_nodes_elements(AvmFeText* t, const AvmFeMesh* fe) {
  double* xyz = (double*)malloc(3 * fe->n_nodes * sizeof(double) + 1);
  if (!xyz || !shell_front_faces(fe, xyz)) {
    free(xyz);
    return 0;
  }
  avm_fe_text_printf(t, "  <Mesh>\n    <Nodes name=\"AllNodes\">\n");
  for (size_t i = 0; i < fe->n_nodes; ++i)
    avm_fe_text_printf(t, "      <node id=\"%zu\">%.12g,%.12g,%.12g</node>\n", i + 1, xyz[3 * i], xyz[3 * i + 1],
                       xyz[3 * i + 2]);
  free(xyz);
  avm_fe_text_printf(t, "    </Nodes>\n");
  const int npe = fe->nodes_per_element;
  for (int c = 0; c < AVM_COMPONENT_COUNT; ++c) {
    avm_fe_text_printf(t, "    <Elements type=\"%s\" name=\"%s\">\n", fe->solid ? "hex8" : "quad4", kDomainNames[c]);
    for (size_t e = 0; e < fe->n_elements; ++e) {
      if (fe->component[e] != c) continue;
      const int32_t* v = fe->conn + (size_t)npe * e;
      avm_fe_text_printf(t, "      <elem id=\"%zu\">", e + 1);
      if (reversed_shell(fe, e))
        avm_fe_text_printf(t, "%d,%d,%d,%d", v[0] + 1, v[3] + 1, v[2] + 1, v[1] + 1);
      else
        write_list(t, v, (size_t)npe);
      avm_fe_text_printf(t, "</elem>\n");
    }
    avm_fe_text_printf(t, "    </Elements>\n");
  }
  for (size_t s = 0; s < fe->n_sets; ++s) {
    avm_fe_text_printf(t, "    <NodeSet name=\"%s\">", fe->sets[s].name);
    write_list(t, fe->sets[s].ids, fe->sets[s].count);
    avm_fe_text_printf(t, "</NodeSet>\n");
  }
  return 1;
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

/* The leaflets' aortic faces, outward normal to the aortic side (the demo step's pressure
 * surface): shells their quads (reversed where a leaflet faces the ventricle); solids the
 * outer face of the layer on the aortic side. */
static void write_aortic_surface(AvmFeText* t, const AvmFeMesh* fe) {
  avm_fe_text_printf(t, "    <Surface name=\"leaflets_aortic\">\n");
  size_t id = 0;
  const size_t nq = fe->surface_quads;
  for (int k = 0; k < 3; ++k) {
    int sign = avm_fe_leaflet_aortic_sign(fe, k);
    for (size_t c = 0; c < nq; ++c) {
      if (fe->component[c] != 1 + k) continue;
      int32_t f[4];
      if (!fe->solid) {
        const int32_t* v = fe->conn + 4 * c;
        int32_t fw[4] = {v[0], v[1], v[2], v[3]}, bw[4] = {v[0], v[3], v[2], v[1]};
        memcpy(f, sign > 0 ? fw : bw, sizeof f);
      } else if (sign > 0) {
        const int32_t* v = fe->conn + 8 * ((size_t)(fe->layers - 1) * nq + c);
        int32_t top[4] = {v[4], v[5], v[6], v[7]};
        memcpy(f, top, sizeof f);
      } else {
        const int32_t* v = fe->conn + 8 * c;
        int32_t bottom[4] = {v[0], v[3], v[2], v[1]};
        memcpy(f, bottom, sizeof f);
      }
      avm_fe_text_printf(t, "      <quad4 id=\"%zu\">%d,%d,%d,%d</quad4>\n", ++id, f[0] + 1, f[1] + 1, f[2] + 1, f[3] + 1);
    }
  }
  avm_fe_text_printf(t, "    </Surface>\n");
}

static void write_materials(AvmFeText* t, const AvmFeOptions* o, const AvmFeHgo* hgo) {
  avm_fe_text_printf(t,
                     "  <Material>\n"
                     "    <material id=\"1\" name=\"wall_placeholder\" type=\"isotropic elastic\">\n"
                     "      <density>1</density>\n      <E>%.6g</E>\n      <v>%.6g</v>\n    </material>\n",
                     o->wall_modulus, o->poisson);
  if (o->leaflet_material == AVM_FE_LEAFLET_HGO) {
    AvmFeHgo h = *hgo;
    avm_fe_text_printf(t,
                       "    <!-- Fibre-reinforced leaflet (avm_fe.h \"Materials\"): fibres at +-gamma from the first\n"
                       "         material axis (circumferential, MeshData mat_axis) in the leaflet plane. -->\n"
                       "    <material id=\"2\" name=\"leaflet_hgo\" type=\"Holzapfel-Gasser-Ogden\">\n"
                       "      <density>1</density>\n      <c>%.6g</c>\n      <k1>%.6g</k1>\n      <k2>%.6g</k2>\n"
                       "      <kappa>%.6g</kappa>\n      <gamma>%.6g</gamma>\n      <k>%.6g</k>\n    </material>\n",
                       h.c, h.k1, h.k2, h.kappa, h.gamma_deg, h.bulk);
  } else {
    avm_fe_text_printf(t,
                       "    <material id=\"2\" name=\"leaflet_placeholder\" type=\"isotropic elastic\">\n"
                       "      <density>1</density>\n      <E>%.6g</E>\n      <v>%.6g</v>\n    </material>\n",
                       o->leaflet_modulus, o->poisson);
  }
  avm_fe_text_printf(t, "  </Material>\n");
}

/* Domains; shells carry their component's thickness as the ShellDomain parameter
 * shell_thickness (FEBio 4's FEShellDomainNew parameter) and are FEBio's enhanced assumed
 * strain shell (elastic-shell-eas): its default quad4 shell, fully integrated, locks in
 * bending at these thickness-to-cell ratios (a simply supported 10 x 2 x 0.4 mm strip of
 * 1 mm cells deflects 0.029 mm in it, 0.119 mm in the EAS shell, 0.122 mm by beam theory;
 * avm_fe.h "FEBio specifics"). */
static void write_domains(AvmFeText* t, const AvmFeMesh* fe, const AvmFeOptions* o) {
  avm_fe_text_printf(t, "  <MeshDomains>\n");
  const char* leaflet_mat = o->leaflet_material == AVM_FE_LEAFLET_HGO ? "leaflet_hgo" : "leaflet_placeholder";
  for (int c = 0; c < AVM_COMPONENT_COUNT; ++c) {
    const char* mat = c == AVM_COMPONENT_WALL ? "wall_placeholder" : leaflet_mat;
    if (fe->solid)
      avm_fe_text_printf(t, "    <SolidDomain name=\"%s\" mat=\"%s\"/>\n", kDomainNames[c], mat);
    else
      avm_fe_text_printf(t, "    <ShellDomain name=\"%s\" type=\"elastic-shell-eas\" mat=\"%s\">\n"
                            "      <shell_thickness>%.6g</shell_thickness>\n"
                            "    </ShellDomain>\n", kDomainNames[c], mat, fe->thickness[c]);
  }
  avm_fe_text_printf(t, "  </MeshDomains>\n");
  if (!fe->solid && fe->report.elements_thinned)
    avm_fe_text_printf(t, "  <!-- %zu shells have a node whose offset thickness is below nominal (the .inp's *NODAL\n"
                          "       THICKNESS and .vtu's OffsetThickness carry it); FEBio gets the nominal thickness. -->\n",
                       fe->report.elements_thinned);
}

/* Local material axes per element (a: circumferential; d: leaflets radial, wall axial), by
 * each domain's local element number. */
static void write_mesh_data(AvmFeText* t, const AvmFeMesh* fe) {
  avm_fe_text_printf(t, "  <MeshData>\n");
  for (int c = 0; c < AVM_COMPONENT_COUNT; ++c) {
    avm_fe_text_printf(t, "    <ElementData name=\"%s_axes\" type=\"mat_axis\" elem_set=\"%s\">\n", kDomainNames[c],
                       kDomainNames[c]);
    size_t lid = 0;
    for (size_t e = 0; e < fe->n_elements; ++e) {
      if (fe->component[e] != c) continue;
      double a[3], d[3];
      avm_fe_element_axes(fe, e, a, d);
      avm_fe_text_printf(t, "      <elem lid=\"%zu\"><a>%.9g,%.9g,%.9g</a><d>%.9g,%.9g,%.9g</d></elem>\n", ++lid, a[0], a[1],
                         a[2], d[0], d[1], d[2]);
    }
    avm_fe_text_printf(t, "    </ElementData>\n");
  }
  avm_fe_text_printf(t, "  </MeshData>\n");
}

/* Every leaflet attachment node (solids: every layer copy) moves with the wall at its nearest
 * point on the crown's lumen faces: FEBio linear constraints, which its constraint manager
 * eliminates exactly, the counterpart of the .inp's *TIE (node-based slave surface projected
 * onto the master faces). FEBio's tied-elastic contact on the leaflets' attachment side faces
 * found no contact pairs (those faces stand across the wall, not on it), so the leaflets were
 * free; shells have no faces there at all. */
static AvmStatus write_coupling(AvmContext* ctx, AvmFeText* t, const AvmFeMesh* fe) {
  AvmFeAttachPoint* pts = NULL;
  size_t n = 0;
  AvmStatus st = avm_fe_attach_points(ctx, fe, avm_fe_attach_tolerance(fe), &pts, &n);
  if (st != AVM_OK) return st;
  static const char* const dofs[3] = {"x", "y", "z"};
  avm_fe_text_printf(t, "    <!-- Leaflet-wall coupling: u(leaflet attachment node) = sum w_i u(wall node i) at the\n"
                        "         node's nearest point on the wall's crown faces, per x/y/z (%zu nodes). -->\n", n);
  for (size_t i = 0; i < n; ++i)
    for (int d = 0; d < 3; ++d) {
      avm_fe_text_printf(t, "    <bc type=\"linear constraint\">\n      <node>%d</node>\n      <dof>%s</dof>\n",
                         pts[i].node + 1, dofs[d]);
      for (int k = 0; k < 4; ++k) {
        if (!(pts[i].weights[k] > 1e-9)) continue;
        avm_fe_text_printf(t,
                           "      <child_dof>\n        <node>%d</node>\n        <dof>%s</dof>\n"
                           "        <value>%.12g</value>\n      </child_dof>\n",
                           pts[i].nodes[k] + 1, dofs[d], pts[i].weights[k]);
      }
      avm_fe_text_printf(t, "    </bc>\n");
    }
  free(pts);
  return AVM_OK;
}

static void write_control(AvmFeText* t, const AvmFeOptions* o) {
  int steps = o->demo_step ? FEB_DEMO_STEPS : 1;
  avm_fe_text_printf(t,
                     "  <Control>\n    <analysis>STATIC</analysis>\n    <time_steps>%d</time_steps>\n"
                     "    <step_size>%.6g</step_size>\n    <output_level>OUTPUT_FINAL</output_level>\n"
                     "    <time_stepper type=\"default\">\n      <max_retries>10</max_retries>\n"
                     "      <opt_iter>10</opt_iter>\n      <dtmin>%.6g</dtmin>\n      <dtmax>%.6g</dtmax>\n"
                     "    </time_stepper>\n"
                     "    <solver type=\"solid\">\n      <optimize_bw>1</optimize_bw>\n      <max_refs>25</max_refs>\n      <dtol>0.001</dtol>\n"
                     "      <etol>0.01</etol>\n      <rtol>0</rtol>\n      <lstol>0.9</lstol>\n"
                     "      <qn_method type=\"BFGS\">\n        <max_ups>10</max_ups>\n      </qn_method>\n"
                     "    </solver>\n  </Control>\n",
                     steps, 1.0 / steps, 0.01 / steps, 1.0 / steps);
}

AvmStatus avm_fe_write_feb(AvmContext* ctx, const AvmFeMesh* fe, const AvmFeOptions* options, const char* path) {
  if (!fe || !path) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "feb: NULL mesh or path");
  AvmFeOptions o;
  AvmStatus st = avm_fe_resolve_options(ctx, options, &o);
  if (st != AVM_OK) return st;
  if (o.leaflet_material != AVM_FE_LEAFLET_LINEAR && o.leaflet_material != AVM_FE_LEAFLET_HGO)
    return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "feb: unknown leaflet material %d", o.leaflet_material);
  AvmFeHgo hgo;
  if (o.leaflet_material == AVM_FE_LEAFLET_HGO && (st = avm_fe_leaflet_hgo(ctx, &o, &hgo)) != AVM_OK) return st;
  AvmFeText t = {0};
  avm_fe_text_printf(&t,
                     "<?xml version=\"1.0\" encoding=\"ISO-8859-1\"?>\n"
                     "<!-- AorticValveMesher %s %s mesh; mm, N, MPa. Wall: placeholder linear elastic; leaflets: %s. -->\n"
                     "<febio_spec version=\"4.0\">\n  <Module type=\"solid\"/>\n",
                     avm_version_string(), fe->solid ? "solid" : "shell",
                     o.leaflet_material == AVM_FE_LEAFLET_HGO ? "fibre-reinforced (Holzapfel-Gasser-Ogden)"
                                                              : "placeholder linear elastic");
  if (!fe->solid && !fe->shell_expansion)
    avm_fe_text_printf(&t, "  <!-- WARNING: the surface is tangled (no valid one-layer offset of it exists): the shells\n"
                           "       overlap where it folds and FEBio may not converge. Refit or repair the surface. -->\n");
  write_control(&t, &o);
  write_materials(&t, &o, &hgo);
  if (!write_nodes_elements(&t, fe)) {
    free(t.data);
    return avm_fail(ctx, AVM_ERR_NO_MEMORY, "feb: out of memory for the shell nodes");
  }
  write_wall_surface(&t, fe);
  write_aortic_surface(&t, fe);
  avm_fe_text_printf(&t, "  </Mesh>\n");
  write_domains(&t, fe, &o);
  write_mesh_data(&t, fe);
  avm_fe_text_printf(&t, "  <Boundary>\n");
  static const char* const rims[2] = {"wall_inflow", "wall_outflow"};
  for (int r = 0; r < 2; ++r)
    avm_fe_text_printf(&t,
                       "    <bc name=\"fix_%s\" node_set=\"%s\" type=\"zero displacement\">\n"
                       "      <x_dof>1</x_dof>\n      <y_dof>1</y_dof>\n      <z_dof>1</z_dof>\n    </bc>\n",
                       rims[r], rims[r]);
  st = write_coupling(ctx, &t, fe);
  if (st != AVM_OK) {
    free(t.data);
    return st;
  }
  avm_fe_text_printf(&t, "  </Boundary>\n");
  if (o.demo_step && !fe->solid && o.leaflet_material == AVM_FE_LEAFLET_LINEAR &&
      fabs(o.demo_pressure) > AVM_FE_SHELL_DEMO_PRESSURE_SOLVED)
    avm_fe_text_printf(&t,
                       "  <!-- WARNING: at %.3g MPa the placeholder leaflet shells deflect many thicknesses (no\n"
                       "       leaflet contact, St Venant-Kirchhoff); FEBio 4.11 did not finish this step beyond 1.4 mmHg\n"
                       "       on a coarse fit nor 46 mmHg on the coarse template (negative Jacobians through the\n"
                       "       thickness). Use a smaller pressure for a small-strain check, or add contact and a\n"
                       "       calibrated leaflet law (avm_fe.h AVM_FE_SHELL_DEMO_PRESSURE_SOLVED). -->\n",
                       o.demo_pressure);
  if (o.demo_step)
    avm_fe_text_printf(&t,
                       "  <!-- Demonstration load case: both rims fixed, a uniform pressure on the leaflets' aortic\n"
                       "       side, ramped over the step (load controller 1). -->\n"
                       "  <Loads>\n    <surface_load name=\"aortic_pressure\" type=\"pressure\" surface=\"leaflets_aortic\">\n"
                       "      <pressure lc=\"1\">%.6g</pressure>\n      <symmetric_stiffness>1</symmetric_stiffness>\n"
                       "      <linear>0</linear>\n      <shell_bottom>0</shell_bottom>\n    </surface_load>\n  </Loads>\n",
                       o.demo_pressure);
  if (o.demo_step)
    avm_fe_text_printf(&t,
                       "  <LoadData>\n    <load_controller id=\"1\" name=\"ramp\" type=\"loadcurve\">\n"
                       "      <interpolate>LINEAR</interpolate>\n      <points>\n        <pt>0,0</pt>\n"
                       "        <pt>1,1</pt>\n      </points>\n    </load_controller>\n  </LoadData>\n"
                       "  <Output>\n    <plotfile type=\"febio\">\n      <var type=\"displacement\"/>\n"
                       "      <var type=\"stress\"/>\n    </plotfile>\n    <logfile>\n"
                       "      <node_data data=\"%s\" delim=\",\"/>\n    </logfile>\n  </Output>\n",
                       fe->solid ? "ux;uy;uz" : "ux;uy;uz;sx;sy;sz");
  avm_fe_text_printf(&t, "</febio_spec>\n");
  return avm_fe_text_commit(ctx, &t, path);
}
