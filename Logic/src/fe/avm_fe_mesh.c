/* Shell and solid FE meshes from a template-layout quad mesh (see avm_fe.h). */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "avm_fe_internal.h"

void avm_fe_options_default(AvmFeOptions* o) {
  memset(o, 0, sizeof *o);
  o->solid = 0;
  o->layers = 2;
  o->thickness[AVM_COMPONENT_WALL] = 1.8;
  for (int k = 1; k < AVM_COMPONENT_COUNT; ++k) o->thickness[k] = 0.4;
  o->leaflet_modulus = 2.0;
  o->wall_modulus = 2.0;
  o->poisson = 0.45;
  o->demo_step = 0;
  o->demo_pressure = 0.0107;
}

AvmStatus avm_fe_options_validate(AvmContext* ctx, const AvmFeOptions* o) {
  if (!o) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "fe: NULL options");
  if (o->solid && (o->layers < AVM_FE_MIN_LAYERS || o->layers > AVM_FE_MAX_LAYERS))
    return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "fe: layers %d must be %d..%d", o->layers, AVM_FE_MIN_LAYERS,
                    AVM_FE_MAX_LAYERS);
  for (int k = 0; k < AVM_COMPONENT_COUNT; ++k)
    if (!(o->thickness[k] >= AVM_FE_MIN_THICKNESS_MM && o->thickness[k] <= AVM_FE_MAX_THICKNESS_MM))
      return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "fe: %s thickness %g mm must be %g..%g", avm_component_name(k),
                      o->thickness[k], AVM_FE_MIN_THICKNESS_MM, AVM_FE_MAX_THICKNESS_MM);
  if (!(o->leaflet_modulus > 0 && o->wall_modulus > 0 && isfinite(o->leaflet_modulus) && isfinite(o->wall_modulus)))
    return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "fe: moduli must be positive");
  if (!(o->poisson >= 0.0 && o->poisson < 0.5))
    return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "fe: Poisson ratio %g must be in [0, 0.5)", o->poisson);
  if (!isfinite(o->demo_pressure)) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "fe: demo pressure not finite");
  return AVM_OK;
}

AvmStatus avm_fe_parse_thickness(AvmContext* ctx, const char* text, AvmFeOptions* o) {
  if (!text || !o) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "thickness: NULL argument");
  if (!*text) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "thickness: empty list (expected e.g. leaflet=0.4,wall=1.8)");
  double t[AVM_COMPONENT_COUNT];
  memcpy(t, o->thickness, sizeof t);
  const char* p = text;
  while (*p) {
    const char* end = strchr(p, ',');
    size_t len = end ? (size_t)(end - p) : strlen(p);
    char item[128];
    if (len == 0 || len >= sizeof item)
      return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "thickness: empty or too long item in '%s'", text);
    memcpy(item, p, len);
    item[len] = '\0';
    char* eq = strchr(item, '=');
    if (!eq) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "thickness: item '%s' has no '=' (expected key=mm)", item);
    *eq = '\0';
    char* num_end = NULL;
    double v = strtod(eq + 1, &num_end);
    if (eq[1] == '\0' || !num_end || *num_end || !isfinite(v) || v < AVM_FE_MIN_THICKNESS_MM ||
        v > AVM_FE_MAX_THICKNESS_MM)
      return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "thickness: '%s' value '%s' is not a thickness in %g..%g mm", item,
                      eq + 1, AVM_FE_MIN_THICKNESS_MM, AVM_FE_MAX_THICKNESS_MM);
    if (strcmp(item, "wall") == 0) {
      t[AVM_COMPONENT_WALL] = v;
    } else if (strcmp(item, "leaflet") == 0 || strcmp(item, "leaflets") == 0) {
      for (int k = 1; k < AVM_COMPONENT_COUNT; ++k) t[k] = v;
    } else if (strncmp(item, "leaflet", 7) == 0 && item[7] >= '0' && item[7] <= '2' && item[8] == '\0') {
      t[1 + (item[7] - '0')] = v;
    } else {
      return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT,
                      "thickness: unknown key '%s' (expected wall, leaflet, leaflets, leaflet0, leaflet1, leaflet2)", item);
    }
    p += len;
    if (*p == ',') ++p;
  }
  memcpy(o->thickness, t, sizeof t);
  return AVM_OK;
}

void avm_fe_mesh_destroy(AvmFeMesh* fe) {
  if (!fe) return;
  for (size_t i = 0; i < fe->n_sets; ++i) free(fe->sets[i].ids);
  free(fe->sets);
  free(fe->xyz);
  free(fe->conn);
  free(fe->component);
  free(fe->tie_master);
  free(fe->node_component);
  free(fe->surface_xyz);
  free(fe->node_thickness);
  free(fe->node_shift);
  free(fe->node_dir);
  free(fe);
}

/* Checks the quad mesh has the template layout the FE export relies on. */
static AvmStatus check_layout(AvmContext* ctx, const AvmQuadMesh* mesh) {
  for (int c = 0; c < AVM_COMPONENT_COUNT; ++c)
    if (!avm_quadmesh_find_grid(mesh, c))
      return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT,
                      "fe: the mesh has no %s grid; FE export needs the template layout (wall + 3 leaflet grids)",
                      avm_component_name(c));
  const AvmComponentGrid* wall = avm_quadmesh_find_grid(mesh, AVM_COMPONENT_WALL);
  if (!wall->periodic_u) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "fe: the wall grid is not a periodic tube");
  static const char* const needed[] = {"wall_inflow",         "wall_outflow",        "wall_attachment0",
                                       "leaflet0_attachment", "leaflet1_attachment", "leaflet2_attachment"};
  for (size_t i = 0; i < sizeof needed / sizeof needed[0]; ++i) {
    size_t n = 0;
    if (!avm_quadmesh_find_node_set(mesh, needed[i], &n) || n == 0)
      return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "fe: the mesh has no node set '%s' (not a template-layout mesh)",
                      needed[i]);
  }
  return AVM_OK;
}

/* Per-node component (components share no nodes in the template layout). */
static void node_components(const AvmQuadMesh* mesh, int32_t* node_comp) {
  const size_t n_points = avm_quadmesh_point_count(mesh), n_quads = avm_quadmesh_quad_count(mesh);
  const int32_t* q = avm_quadmesh_quads(mesh);
  const int32_t* comp = avm_quadmesh_components(mesh);
  for (size_t i = 0; i < n_points; ++i) node_comp[i] = 0;
  for (size_t c = 0; c < n_quads; ++c)
    for (int k = 0; k < 4; ++k) node_comp[q[4 * c + k]] = comp[c];
}

static AvmStatus add_set(AvmContext* ctx, AvmFeMesh* fe, const char* name, size_t count, const int32_t* ids) {
  size_t layers = fe->solid ? (size_t)fe->layers + 1 : 1;
  AvmFeNodeSet* s = &fe->sets[fe->n_sets];
  snprintf(s->name, sizeof s->name, "%s", name);
  s->count = count * layers;
  s->ids = (int32_t*)malloc(s->count * sizeof(int32_t));
  if (!s->ids) return avm_fail(ctx, AVM_ERR_NO_MEMORY, "fe: out of memory for node set %s", name);
  for (size_t l = 0; l < layers; ++l)
    for (size_t i = 0; i < count; ++i) s->ids[l * count + i] = (int32_t)(l * fe->surface_nodes + (size_t)ids[i]);
  ++fe->n_sets;
  return AVM_OK;
}

static AvmStatus build_sets(AvmContext* ctx, AvmFeMesh* fe, const AvmQuadMesh* mesh) {
  size_t n_sets = avm_quadmesh_node_set_count(mesh), n_lm = avm_quadmesh_landmark_count(mesh);
  fe->sets = (AvmFeNodeSet*)calloc(n_sets + n_lm + 1, sizeof(AvmFeNodeSet));
  if (!fe->sets) return avm_fail(ctx, AVM_ERR_NO_MEMORY, "fe: out of memory for node sets");
  AvmStatus st = AVM_OK;
  for (size_t i = 0; i < n_sets && st == AVM_OK; ++i) {
    size_t count = 0;
    const int32_t* ids = NULL;
    const char* name = avm_quadmesh_node_set(mesh, i, &count, &ids);
    st = add_set(ctx, fe, name, count, ids);
  }
  for (size_t i = 0; i < n_lm && st == AVM_OK; ++i) {
    int32_t node = -1;
    const char* name = avm_quadmesh_landmark(mesh, i, &node);
    st = add_set(ctx, fe, name, 1, &node);
  }
  return st;
}

/* Wall cells touching the crown node row (cell rows crown-1 and crown), innermost layer. */
static AvmStatus build_tie_master(AvmContext* ctx, AvmFeMesh* fe, const AvmQuadMesh* mesh) {
  const AvmComponentGrid* wall = avm_quadmesh_find_grid(mesh, AVM_COMPONENT_WALL);
  size_t n = 0;
  const int32_t* att = avm_quadmesh_find_node_set(mesh, "wall_attachment0", &n);
  int32_t crown = (att[0] - wall->first_node) / wall->nu;
  int32_t rows[2] = {crown - 1, crown};
  fe->tie_master = (int32_t*)malloc(2 * (size_t)wall->nu * sizeof(int32_t));
  if (!fe->tie_master) return avm_fail(ctx, AVM_ERR_NO_MEMORY, "fe: out of memory");
  for (int r = 0; r < 2; ++r) {
    if (rows[r] < 0 || rows[r] >= wall->nv - 1) continue;
    for (int32_t i = 0; i < wall->nu; ++i) fe->tie_master[fe->n_tie_master++] = wall->first_cell + rows[r] * wall->nu + i;
  }
  if (fe->n_tie_master == 0) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "fe: the wall's crown row has no cells");
  return AVM_OK;
}

/* Shells: the surface itself. Solids: the hexes' connectivity (node positions come from
 * avm_fe_solid_offset). */
static void build_topology(AvmFeMesh* fe, const AvmQuadMesh* mesh) {
  const double* x = avm_quadmesh_points(mesh);
  const int32_t* q = avm_quadmesh_quads(mesh);
  const int32_t* comp = avm_quadmesh_components(mesh);
  const size_t nv = fe->surface_nodes, nq = fe->surface_quads;
  if (!fe->solid) {
    memcpy(fe->xyz, x, 3 * nv * sizeof(double));
    memcpy(fe->conn, q, 4 * nq * sizeof(int32_t));
    memcpy(fe->component, comp, nq * sizeof(int32_t));
    return;
  }
  for (int l = 0; l < fe->layers; ++l)
    for (size_t c = 0; c < nq; ++c) {
      int32_t* h = fe->conn + 8 * ((size_t)l * nq + c);
      for (int k = 0; k < 4; ++k) {
        h[k] = (int32_t)((size_t)l * nv + (size_t)q[4 * c + k]);
        h[4 + k] = (int32_t)((size_t)(l + 1) * nv + (size_t)q[4 * c + k]);
      }
      fe->component[(size_t)l * nq + c] = comp[c];
    }
}

/* Node roles for the solid offset: 1 node set members, 2 landmarks (never moved); keep_surface:
 * every node 2 (the shells' offset, which must not move a fitted node). */
static unsigned char* fixed_nodes(const AvmQuadMesh* mesh, size_t nv, int keep_surface) {
  unsigned char* fixed = (unsigned char*)calloc(nv ? nv : 1, 1);
  if (!fixed) return NULL;
  if (keep_surface) {
    memset(fixed, 2, nv);
    return fixed;
  }
  for (size_t s = 0; s < avm_quadmesh_node_set_count(mesh); ++s) {
    size_t count = 0;
    const int32_t* ids = NULL;
    avm_quadmesh_node_set(mesh, s, &count, &ids);
    for (size_t i = 0; i < count; ++i)
      if (ids[i] >= 0 && (size_t)ids[i] < nv) fixed[ids[i]] = 1;
  }
  for (size_t l = 0; l < avm_quadmesh_landmark_count(mesh); ++l) {
    int32_t node = -1;
    avm_quadmesh_landmark(mesh, l, &node);
    if (node >= 0 && (size_t)node < nv) fixed[node] = 2;
  }
  return fixed;
}

/* The solid's final checks: the solvers' Jacobian check and Verdict's scaled Jacobian > 0 for
 * every hex (the report keeps the smallest of each), and the thinned-element count. */
static AvmStatus check_solid(AvmContext* ctx, AvmFeMesh* fe) {
  AvmStatus solver = avm_fe_check_solver_jacobian(ctx, fe);
  if (solver != AVM_OK) return solver;
  double* sj = (double*)malloc(fe->n_elements * sizeof(double));
  if (!sj) return avm_fail(ctx, AVM_ERR_NO_MEMORY, "fe: out of memory for the quality check");
  AvmStatus st = avm_fe_scaled_jacobian(ctx, fe, sj);
  size_t inverted = 0;
  double worst = 1.0;
  for (size_t e = 0; st == AVM_OK && e < fe->n_elements; ++e) {
    if (!(sj[e] > 0.0)) ++inverted;
    if (sj[e] < worst || !(sj[e] == sj[e])) worst = sj[e];
  }
  free(sj);
  if (st != AVM_OK) return st;
  fe->report.min_scaled_jacobian = worst;
  if (inverted)
    return avm_fail(ctx, AVM_ERR_NUMERIC, "fe: %zu hexahedra have a Verdict scaled Jacobian <= 0 (min %g) after the offset",
                    inverted, worst);
  const double* t = fe->node_thickness;
  for (size_t e = 0; e < fe->n_elements; ++e) {
    const int32_t* h = fe->conn + 8 * e;
    for (int k = 0; k < 4; ++k) {
      size_t v = (size_t)h[k] % fe->surface_nodes;
      if (t[v] < fe->thickness[fe->node_component[v]] * (1.0 - 1e-9)) {
        ++fe->report.elements_thinned;
        break;
      }
    }
  }
  return AVM_OK;
}

static AvmStatus build(AvmContext* ctx, const AvmQuadMesh* mesh, const AvmFeOptions* options, int keep_surface,
                       AvmFeMesh** out);

/* Shells: the geometry CalculiX expands them into (S4 -> one C3D8I through the thickness,
 * along the node normals) is a one-layer solid; so the shell takes its normals and nodal
 * thickness from the one-layer solid offset of the same surface (avm_fe.h), whose hexes all
 * have a positive scaled Jacobian, built with every node held (no untangling move): the shell's
 * nodes are the input's, always. When that offset fails (a tangled surface) the shell stays the
 * plain input surface (shell_expansion 0, report zero). Only running out of memory is an error. */
static AvmStatus shell_expansion(AvmFeMesh* fe, const AvmQuadMesh* mesh, const AvmFeOptions* o) {
  AvmFeOptions so = *o;
  so.solid = 1;
  so.layers = 1;
  AvmContext* quiet = avm_context_create();
  if (!quiet) return AVM_ERR_NO_MEMORY;
  AvmFeMesh* solid = NULL;
  AvmStatus st = build(quiet, mesh, &so, 1, &solid);
  avm_context_destroy(quiet);
  if (st == AVM_ERR_NO_MEMORY) return st;
  if (st != AVM_OK || !solid) {
    avm_fe_mesh_destroy(solid);
    return AVM_OK;
  }
  const size_t nv = fe->surface_nodes;
  fe->node_thickness = (double*)malloc(nv * sizeof(double) + 1);
  fe->node_shift = (double*)malloc(nv * sizeof(double) + 1);
  fe->node_dir = (double*)malloc(3 * nv * sizeof(double) + 1);
  if (!fe->node_thickness || !fe->node_shift || !fe->node_dir) {
    avm_fe_mesh_destroy(solid);
    return AVM_ERR_NO_MEMORY;
  }
  memcpy(fe->node_thickness, solid->node_thickness, nv * sizeof(double));
  memcpy(fe->node_shift, solid->node_shift, nv * sizeof(double));
  memcpy(fe->node_dir, solid->node_dir, 3 * nv * sizeof(double));
  fe->report = solid->report;
  fe->shell_expansion = 1;
  avm_fe_mesh_destroy(solid);
  return AVM_OK;
}

AvmStatus avm_fe_resolve_options(AvmContext* ctx, const AvmFeOptions* options, AvmFeOptions* out) {
  if (options)
    *out = *options;
  else
    avm_fe_options_default(out);
  return avm_fe_options_validate(ctx, out);
}

AvmStatus avm_fe_mesh_build(AvmContext* ctx, const AvmQuadMesh* mesh, const AvmFeOptions* options, AvmFeMesh** out) {
  return build(ctx, mesh, options, 0, out);
}

static AvmStatus build(AvmContext* ctx, const AvmQuadMesh* mesh, const AvmFeOptions* options, int keep_surface,
                       AvmFeMesh** out) {
  if (!out) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "fe: NULL output");
  *out = NULL;
  if (!mesh) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "fe: NULL mesh");
  AvmFeOptions o;
  AvmStatus st = avm_fe_resolve_options(ctx, options, &o);
  if (st == AVM_OK) st = check_layout(ctx, mesh);
  if (st != AVM_OK) return st;
  AvmFeMesh* fe = (AvmFeMesh*)calloc(1, sizeof *fe);
  if (!fe) return avm_fail(ctx, AVM_ERR_NO_MEMORY, "fe: out of memory");
  fe->solid = o.solid ? 1 : 0;
  fe->layers = fe->solid ? o.layers : 1;
  fe->nodes_per_element = fe->solid ? 8 : 4;
  memcpy(fe->thickness, o.thickness, sizeof fe->thickness);
  fe->surface_nodes = avm_quadmesh_point_count(mesh);
  fe->surface_quads = avm_quadmesh_quad_count(mesh);
  fe->n_nodes = fe->surface_nodes * (fe->solid ? (size_t)fe->layers + 1 : 1);
  fe->n_elements = fe->surface_quads * (size_t)fe->layers;
  fe->xyz = (double*)malloc(3 * fe->n_nodes * sizeof(double));
  fe->conn = (int32_t*)malloc((size_t)fe->nodes_per_element * fe->n_elements * sizeof(int32_t));
  fe->component = (int32_t*)malloc(fe->n_elements * sizeof(int32_t));
  fe->node_component = (int32_t*)malloc(fe->surface_nodes * sizeof(int32_t));
  unsigned char* fixed = NULL;
  if (fe->solid) {
    fe->surface_xyz = (double*)malloc(3 * fe->surface_nodes * sizeof(double));
    fe->node_thickness = (double*)malloc(fe->surface_nodes * sizeof(double));
    fe->node_shift = (double*)calloc(fe->surface_nodes ? fe->surface_nodes : 1, sizeof(double));
    fe->node_dir = (double*)malloc(3 * fe->surface_nodes * sizeof(double) + 1);
    fixed = fixed_nodes(mesh, fe->surface_nodes, keep_surface);
  }
  if (!fe->xyz || !fe->conn || !fe->component || !fe->node_component ||
      (fe->solid && (!fe->surface_xyz || !fe->node_thickness || !fe->node_shift || !fe->node_dir || !fixed)))
    st = avm_fail(ctx, AVM_ERR_NO_MEMORY, "fe: out of memory for %zu nodes", fe->n_nodes);
  if (st == AVM_OK) {
    node_components(mesh, fe->node_component);
    build_topology(fe, mesh);
    if (fe->solid) st = avm_fe_solid_offset(ctx, fe, mesh, fixed);
    const double clock = avm_fe_clock();
    if (fe->solid && st == AVM_OK) st = check_solid(ctx, fe);
    fe->report.seconds_checks = avm_fe_clock() - clock;
  }
  free(fixed);
  if (st == AVM_OK && !fe->solid && shell_expansion(fe, mesh, &o) != AVM_OK)
    st = avm_fail(ctx, AVM_ERR_NO_MEMORY, "fe: out of memory for the shell expansion");
  if (st == AVM_OK) st = build_sets(ctx, fe, mesh);
  if (st == AVM_OK) st = build_tie_master(ctx, fe, mesh);
  if (st != AVM_OK) {
    avm_fe_mesh_destroy(fe);
    return st;
  }
  *out = fe;
  return AVM_OK;
}

int avm_fe_is_solid(const AvmFeMesh* fe) { return fe ? fe->solid : 0; }
int avm_fe_shell_expansion(const AvmFeMesh* fe) { return fe ? fe->shell_expansion : 0; }
const double* avm_fe_node_directions(const AvmFeMesh* fe) { return fe ? fe->node_dir : NULL; }
const AvmFeSolidReport* avm_fe_solid_report(const AvmFeMesh* fe) { return fe ? &fe->report : NULL; }
const double* avm_fe_node_thickness(const AvmFeMesh* fe) { return fe ? fe->node_thickness : NULL; }
const double* avm_fe_node_shift(const AvmFeMesh* fe) { return fe ? fe->node_shift : NULL; }
size_t avm_fe_surface_node_count(const AvmFeMesh* fe) { return fe ? fe->surface_nodes : 0; }
size_t avm_fe_node_count(const AvmFeMesh* fe) { return fe ? fe->n_nodes : 0; }
const double* avm_fe_nodes(const AvmFeMesh* fe) { return fe ? fe->xyz : NULL; }
size_t avm_fe_element_count(const AvmFeMesh* fe) { return fe ? fe->n_elements : 0; }
int avm_fe_nodes_per_element(const AvmFeMesh* fe) { return fe ? fe->nodes_per_element : 0; }
const int32_t* avm_fe_elements(const AvmFeMesh* fe) { return fe ? fe->conn : NULL; }
const int32_t* avm_fe_element_components(const AvmFeMesh* fe) { return fe ? fe->component : NULL; }
double avm_fe_thickness(const AvmFeMesh* fe, int c) {
  return fe && c >= 0 && c < AVM_COMPONENT_COUNT ? fe->thickness[c] : 0.0;
}
size_t avm_fe_node_set_count(const AvmFeMesh* fe) { return fe ? fe->n_sets : 0; }
const char* avm_fe_node_set(const AvmFeMesh* fe, size_t index, size_t* count, const int32_t** ids) {
  if (!fe || index >= fe->n_sets) return NULL;
  if (count) *count = fe->sets[index].count;
  if (ids) *ids = fe->sets[index].ids;
  return fe->sets[index].name;
}
const int32_t* avm_fe_tie_master_elements(const AvmFeMesh* fe, size_t* count) {
  if (count) *count = fe ? fe->n_tie_master : 0;
  return fe ? fe->tie_master : NULL;
}

const AvmFeNodeSet* avm_fe_find_set(const AvmFeMesh* fe, const char* name) {
  for (size_t i = 0; i < fe->n_sets; ++i)
    if (strcmp(fe->sets[i].name, name) == 0) return &fe->sets[i];
  return NULL;
}

/* ------------------------------------------------------------ text buffer */

void avm_fe_text_printf(AvmFeText* t, const char* fmt, ...) {
  if (t->failed) return;
  for (;;) {
    size_t room = t->capacity - t->size;
    va_list args;
    va_start(args, fmt);
    int n = vsnprintf(t->data ? t->data + t->size : NULL, t->data ? room : 0, fmt, args);
    va_end(args);
    if (n < 0) {
      t->failed = 1;
      return;
    }
    if (t->data && (size_t)n < room) {
      t->size += (size_t)n;
      return;
    }
    size_t cap = t->capacity ? t->capacity : 1 << 16;
    while (cap < t->size + (size_t)n + 1) cap *= 2;
    char* grown = (char*)realloc(t->data, cap);
    if (!grown) {
      t->failed = 1;
      return;
    }
    t->data = grown;
    t->capacity = cap;
  }
}

AvmStatus avm_fe_text_commit(AvmContext* ctx, AvmFeText* t, const char* path) {
  AvmStatus st = t->failed ? avm_fail(ctx, AVM_ERR_NO_MEMORY, "%s: out of memory while formatting", path)
                           : avm_write_file_atomic(ctx, path, t->data ? t->data : "", t->size);
  free(t->data);
  t->data = NULL;
  t->size = t->capacity = 0;
  return st;
}
