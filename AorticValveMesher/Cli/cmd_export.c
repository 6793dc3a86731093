/* avm export: a template-layout quad mesh as a shell or solid FE mesh (.inp, .feb, .vtu). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "avm/avm_fe.h"
#include "avm/avm_fit.h"
#include "avm/avm_io.h"
#include "avm/avm_quality.h"
#include "avm_cli.h"
#include "slicer_export_xml.h"

static const char* const kExportOptions[] = {"mesh=", "format=", "out=",       "solid", "layers=",
                                             "thickness=", "demo-step", "pressure=", "leaflet-material=", "full-integration", "hgo=", "help", NULL};

static void print_help(void) {
  printf(
      "usage: avm export --mesh M --format inp|feb|vtu --out F [--solid --layers N]\n"
      "                  [--thickness leaflet=0.4,wall=1.8] [--demo-step [--pressure MPa]]\n"
      "                  [--leaflet-material linear|hgo [--hgo c=..,k1=..,k2=..,kappa=..]]\n"
      "                  [--full-integration]\n"
      "       avm export M F [options]      (the 3D Slicer module's order; --xml: its description)\n\n"
      "Writes the quad mesh M (template layout: a fitted, predicted or template .vtp/.vtk)\n"
      "as a finite element mesh: 4-node shells (S4 / quad4 EAS) or, with --solid, N layers of\n"
      "8-node hexahedra (C3D8R / hex8) offset along the node normals (leaflets centred on\n"
      "their surface, the wall outwards from the lumen surface). Node sets for every\n"
      "boundary set and landmark, element sets WALL LEAFLET0..2, placeholder linear elastic\n"
      "materials, per-element material axes (circumferential; radial or axial), and each\n"
      "leaflet's attachment tied to the wall (.inp *TIE; .feb linear constraints;\n"
      "see avm_fe.h).\n\n"
      "  --mesh M          input quad mesh\n"
      "  --format F        inp (Abaqus/CalculiX), feb (FEBio 4.0) or vtu (VTK); default from --out\n"
      "  --out F           output file\n"
      "  --solid           hexahedra instead of shells\n"
      "  --layers N        hexahedra through the thickness, 1..16 (default 2)\n"
      "  --thickness LIST  mm per component: wall=, leaflet= (all three), leaflet0= .. leaflet2=\n"
      "                    (default wall=1.8,leaflet=0.4)\n"
      "  --demo-step       .inp and .feb: append a static step, rims fixed, a pressure on the\n"
      "                    leaflets' aortic side\n"
      "  --pressure P      demo-step pressure in MPa (default 0.0107 = 80 mmHg)\n"
      "  --leaflet-material M  linear (placeholder, default) or hgo (fibre-reinforced\n"
      "                    Holzapfel-Gasser-Ogden, fibres circumferential; .feb only)\n"
      "  --hgo LIST        HGO constants c (MPa), k1 (MPa), k2, kappa (default: an illustrative\n"
      "                    set, not a fit; see avm_fe.h)\n"
      "  --full-integration  solids in .inp as C3D8 (2x2x2 Gauss points, FEBio's hex8)\n"
      "                    instead of C3D8R\n");
}

/* "c=..,k1=..,k2=..,kappa=.." (all four, any order) into c, k1, k2, kappa. */
static int parse_hgo(const char* text, double out[4]) {
  static const char* const keys[4] = {"c", "k1", "k2", "kappa"};
  int seen[4] = {0, 0, 0, 0};
  const char* p = text;
  while (*p) {
    const char* eq = strchr(p, '=');
    if (!eq) return 0;
    int k = -1;
    for (int i = 0; i < 4; ++i)
      if ((size_t)(eq - p) == strlen(keys[i]) && strncmp(p, keys[i], strlen(keys[i])) == 0) k = i;
    char* end = NULL;
    double v = strtod(eq + 1, &end);
    if (k < 0 || end == eq + 1 || (*end != ',' && *end != '\0') || seen[k]) return 0;
    out[k] = v;
    seen[k] = 1;
    p = *end == ',' ? end + 1 : end;
  }
  return seen[0] && seen[1] && seen[2] && seen[3];
}

static const char* format_of(const char* format, const char* out) {
  if (format) return format;
  const char* dot = strrchr(out, '.');
  return dot ? dot + 1 : "";
}

/* After a refused FE build: which of the fit's FE-surface guarantees the mesh misses (avm_fit_quality,
 * the check `avm fit` reports), or that it meets them, into text (one line), so that the refusal
 * points at the fit. */
static void fit_verdict(const AvmQuadMesh* mesh, char* text, size_t size) {
  AvmContext* qctx = avm_context_create();
  AvmFitQuality* q = (AvmFitQuality*)calloc(1, sizeof *q);
  text[0] = 0;
  if (qctx && q && avm_fit_quality(qctx, mesh, q) == AVM_OK) {
    if (q->meets) {
      snprintf(text, size, "; the mesh meets the fit's FE-surface guarantees (no inverted or folded quad, corner angles, "
                           "aspect)");
    } else {
      char what[700];
      avm_fit_quality_describe(q, what, sizeof what);
      for (char* c = what; *c; ++c)
        if (*c == '\n') *c = ' ';
      snprintf(text, size, "; the fit's FE-surface check of this mesh (what `avm fit` reports on stderr and in the last "
                           "line of its --log): %s", what);
    }
  }
  free(q);
  avm_context_destroy(qctx);
}

static void print_quality(AvmContext* ctx, const AvmFeMesh* fe) {
  size_t n = avm_fe_element_count(fe);
  double* sj = (double*)malloc(n * sizeof(double));
  if (sj && avm_fe_scaled_jacobian(ctx, fe, sj) == AVM_OK) {
    AvmStats s = avm_stats(sj, n);
    printf("scaled Jacobian (%s): min %.3f  p01 %.3f  median %.3f  mean %.3f  max %.3f  (%.1f%% >= 0.5)\n",
           avm_fe_is_solid(fe) ? "hex" : "quad", s.min, s.p01, s.median, s.mean, s.max,
           100.0 * avm_fraction_at_least(sj, n, 0.5));
  }
  free(sj);
}

/* What the solid offset did (avm_fe.h "Contract"): directions, surface moves, thinning. */
static void print_offset_report(const AvmFeMesh* fe) {
  const AvmFeSolidReport* r = avm_fe_solid_report(fe);
  printf("offset: %zu directions short of the smooth normal, %zu repaired (largest tilt from the node normal %.1f deg); "
         "surface nodes moved %zu (max %.4f mm, bound %g mm)\n",
         r->directions_limited, r->directions_turned, r->max_tilt_deg, r->nodes_moved, r->max_move, AVM_FE_MAX_SURFACE_MOVE);
  if (r->tangled_corners || r->tangled_columns)
    printf("warning: the input surface is tangled: %zu quad corners fold against the node normals, %zu cells folded "
           "however thin before untangling -- point array SurfaceShift\n",
           r->tangled_corners, r->tangled_columns);
  if (r->doubled_back_corners)
    printf("warning: the surface doubles back at the scale of the thickness at %zu quad corners (the worst in surface "
           "cell %d, corner sine %.2f about the surface's normal averaged over one thickness): neighbouring quads "
           "overlap at that scale, a fold the fit's corner test does not see; the thickness gives way there\n",
           r->doubled_back_corners, (int)r->doubled_back_cell, r->doubled_back_sine);
  size_t thinned = 0;
  for (int c = 0; c < AVM_COMPONENT_COUNT; ++c) thinned += r->nodes_thinned[c];
  if (thinned) {
    printf("warning: thickness reduced below nominal at %zu nodes (%zu below 50%%; %zu elements, element set THINNED, "
           "point array OffsetThickness):",
           thinned, r->nodes_below_half, r->elements_thinned);
    for (int c = 0; c < AVM_COMPONENT_COUNT; ++c)
      if (r->nodes_thinned[c])
        printf(" %s %zu nodes down to %.0f%%", avm_component_name(c), r->nodes_thinned[c],
               100.0 * r->min_thickness_fraction[c]);
    printf("\n");
  }
  printf("Jacobian at the solver points (2x2x2 Gauss, corners, centre): min scaled %.4f\n", r->min_solver_jacobian);
}

int avm_cmd_export(int argc, char** argv) {
  static const char* const positional[] = {"mesh", "out", NULL}; /* <index> 0 and 1 of slicer/export.xml */
  int slicer_exit;
  if (!avm_cli_slicer_args("export", avm_slicer_xml_export, kExportOptions, positional, &argc, &argv, &slicer_exit))
    return slicer_exit;
  if (avm_cli_flag(argc, argv, "help")) {
    print_help();
    return AVM_EXIT_OK;
  }
  if (!avm_cli_check_options("export", argc, argv, kExportOptions)) return AVM_EXIT_USAGE;
  const char* mesh_path = avm_cli_option(argc, argv, "mesh", NULL);
  const char* out = avm_cli_option(argc, argv, "out", NULL);
  if (!mesh_path) return avm_cli_usage_error("export", "--mesh is required");
  if (!out) return avm_cli_usage_error("export", "--out is required");
  const char* format = format_of(avm_cli_option(argc, argv, "format", NULL), out);
  if (strcmp(format, "inp") != 0 && strcmp(format, "feb") != 0 && strcmp(format, "vtu") != 0)
    return avm_cli_usage_error("export", "unknown format '%s' (expected inp, feb or vtu)", format);
  AvmFeOptions o;
  avm_fe_options_default(&o);
  o.solid = avm_cli_flag(argc, argv, "solid");
  o.demo_step = avm_cli_flag(argc, argv, "demo-step");
  o.full_integration = avm_cli_flag(argc, argv, "full-integration");
  const char* layers = avm_cli_option(argc, argv, "layers", NULL);
  long nl = o.layers;
  if (layers && !avm_cli_parse_int("export", "layers", layers, AVM_FE_MIN_LAYERS, AVM_FE_MAX_LAYERS, &nl))
    return AVM_EXIT_USAGE;
  o.layers = (int)nl;
  const char* pressure = avm_cli_option(argc, argv, "pressure", NULL);
  if (pressure && !avm_cli_parse_double("export", "pressure", pressure, -10.0, 10.0, &o.demo_pressure))
    return AVM_EXIT_USAGE;
  if (o.demo_step && strcmp(format, "vtu") == 0)
    return avm_cli_usage_error("export", "--demo-step applies to --format inp and feb only");
  const char* material = avm_cli_option(argc, argv, "leaflet-material", NULL);
  if (material && strcmp(material, "hgo") == 0)
    o.leaflet_material = AVM_FE_LEAFLET_HGO;
  else if (material && strcmp(material, "linear") != 0)
    return avm_cli_usage_error("export", "unknown --leaflet-material '%s' (expected linear or hgo)", material);
  const char* hgo = avm_cli_option(argc, argv, "hgo", NULL);
  if (hgo && o.leaflet_material != AVM_FE_LEAFLET_HGO)
    return avm_cli_usage_error("export", "--hgo needs --leaflet-material hgo");
  if (hgo && !parse_hgo(hgo, o.hgo))
    return avm_cli_usage_error("export", "--hgo '%s': expected c=MPa,k1=MPa,k2=number,kappa=0..1/3 (all four)", hgo);
  if (o.leaflet_material == AVM_FE_LEAFLET_HGO && strcmp(format, "feb") != 0)
    return avm_cli_usage_error("export", "--leaflet-material hgo applies to --format feb only (CalculiX has no "
                                         "built-in Holzapfel-Gasser-Ogden law)");
  AvmContext* ctx = avm_cli_context_create();
  const char* thickness = avm_cli_option(argc, argv, "thickness", NULL);
  if (thickness && avm_fe_parse_thickness(ctx, thickness, &o) != AVM_OK) {
    int rc = avm_cli_usage_error("export", "--thickness: %s", avm_context_message(ctx));
    avm_context_destroy(ctx);
    return rc;
  }
  AvmQuadMesh* mesh = NULL;
  AvmFeMesh* fe = NULL;
  int rc = AVM_EXIT_OK;
  AvmStatus st = avm_quadmesh_read(ctx, mesh_path, &mesh);
  if (st == AVM_OK && avm_fe_mesh_build(ctx, mesh, &o, &fe) != AVM_OK) {
    /* Name the input file: the builder's message names the missing set or the fold; a surface the
     * offset cannot grow valid hexahedra from also gets the fit's verdict on it. */
    char message[2048], verdict[1024] = "";
    if (avm_context_status(ctx) == AVM_ERR_NUMERIC) fit_verdict(mesh, verdict, sizeof verdict);
    snprintf(message, sizeof message, "%s: %s%s", mesh_path, avm_context_message(ctx), verdict);
    avm_fail(ctx, avm_context_status(ctx), "%s", message);
    st = avm_context_status(ctx);
  }
  if (st == AVM_OK) {
    if (strcmp(format, "inp") == 0)
      st = avm_fe_write_inp(ctx, fe, &o, out);
    else if (strcmp(format, "feb") == 0)
      st = avm_fe_write_feb(ctx, fe, &o, out);
    else
      st = avm_fe_write_vtu(ctx, fe, out);
  }
  if (st != AVM_OK) {
    rc = avm_cli_report("export", ctx);
  } else {
    printf("wrote %s: %s mesh, %zu nodes, %zu %s elements, %zu node sets", out, o.solid ? "solid" : "shell",
           avm_fe_node_count(fe), avm_fe_element_count(fe), o.solid ? "hex8" : "quad4", avm_fe_node_set_count(fe));
    if (o.solid) printf(", %d layers", o.layers);
    printf("\nthickness: wall %.3g mm, leaflets %.3g/%.3g/%.3g mm\n", o.thickness[0], o.thickness[1], o.thickness[2],
           o.thickness[3]);
    if (o.solid) print_offset_report(fe);
    if (o.demo_step && !o.solid && strcmp(format, "feb") == 0 && o.leaflet_material == AVM_FE_LEAFLET_LINEAR &&
        fabs(o.demo_pressure) > AVM_FE_SHELL_DEMO_PRESSURE_SOLVED)
      printf("warning: at %g MPa the placeholder leaflet shells deflect many thicknesses (no leaflet contact); FEBio "
             "4.11 did not finish this demo step beyond 1.4 mmHg on a coarse fit (46 mmHg on the coarse template; "
             "negative Jacobians through the thickness): use --pressure %g or less for a small-strain check, or add "
             "contact and a calibrated leaflet law\n",
             o.demo_pressure, AVM_FE_SHELL_DEMO_PRESSURE_SOLVED);
    if (!o.solid && !avm_fe_shell_expansion(fe))
      printf("warning: the surface is tangled (no valid one-layer offset of it exists: neighbouring quads overlap), so "
             "the shells have no normals or nodal thickness and overlap where it folds; CalculiX may refuse the S4 "
             "expansion (nonpositive Jacobian) and FEBio's shells may not converge: refit or repair the surface "
             "(avm export --solid names the first folded cell)\n");
    print_quality(ctx, fe);
  }
  avm_fe_mesh_destroy(fe);
  avm_quadmesh_destroy(mesh);
  avm_context_destroy(ctx);
  return rc;
}
