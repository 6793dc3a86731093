/* The data model: surfaces, quad meshes, polylines, landmark sets. */
#include "avm_internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "avm_vec3.h"

int avm_all_finite(const double* v, size_t n) {
  for (size_t i = 0; i < n; ++i)
    if (!isfinite(v[i])) return 0;
  return 1;
}

AvmStatus avm_check_name(AvmContext* ctx, const char* what, const char* name) {
  if (!name || !*name) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "%s: empty name", what);
  size_t n = strlen(name);
  if (n >= AVM_NAME_CAPACITY)
    return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "%s: name '%.40s...' longer than %d characters", what, name,
                    AVM_NAME_CAPACITY - 1);
  for (size_t i = 0; i < n; ++i) {
    char c = name[i];
    int ok = (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' || c == '-' ||
             c == '.';
    if (!ok) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "%s: name '%s' has a character other than A-Z a-z 0-9 _ - .", what, name);
  }
  return AVM_OK;
}

static void* dup_array(const void* src, size_t bytes) {
  void* dst = malloc(bytes ? bytes : 1);
  if (dst && bytes) memcpy(dst, src, bytes);
  return dst;
}

static AvmStatus check_points(AvmContext* ctx, const char* what, size_t n, const double* xyz) {
  if (n == 0) return avm_fail(ctx, AVM_ERR_FORMAT, "%s has no points", what);
  if (!xyz) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "%s: NULL point array", what);
  if (ctx && n > ctx->limits.max_mesh_points)
    return avm_fail(ctx, AVM_ERR_LIMIT,
                    "%s has %zu points, more than the limit of %llu (raise AvmLimits.max_mesh_points)", what, n,
                    (unsigned long long)ctx->limits.max_mesh_points);
  for (size_t i = 0; i < 3 * n; ++i)
    if (!isfinite(xyz[i])) return avm_fail(ctx, AVM_ERR_NUMERIC, "%s: point %zu has a NaN or infinite coordinate", what, i / 3);
  return AVM_OK;
}

static AvmStatus check_cells(AvmContext* ctx, const char* what, size_t n_cells, int corners, const int32_t* ids,
                             size_t n_points) {
  if (n_cells == 0) return avm_fail(ctx, AVM_ERR_FORMAT, "%s has no cells", what);
  if (!ids) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "%s: NULL cell array", what);
  if (ctx && n_cells > ctx->limits.max_mesh_cells)
    return avm_fail(ctx, AVM_ERR_LIMIT, "%s has %zu cells, more than the limit of %llu (raise AvmLimits.max_mesh_cells)",
                    what, n_cells, (unsigned long long)ctx->limits.max_mesh_cells);
  for (size_t i = 0; i < n_cells * (size_t)corners; ++i)
    if (ids[i] < 0 || (size_t)ids[i] >= n_points)
      return avm_fail(ctx, AVM_ERR_FORMAT, "%s: cell %zu refers to point %d, outside 0..%zu", what, i / (size_t)corners,
                      ids[i], n_points - 1);
  return AVM_OK;
}

/* ------------------------------------------------------------ surfaces */

AvmSurface* avm_surface_create(AvmContext* ctx, size_t n_points, const double* xyz, size_t n_triangles,
                               const int32_t* triangles) {
  if (check_points(ctx, "surface", n_points, xyz) != AVM_OK) return NULL;
  if (check_cells(ctx, "surface", n_triangles, 3, triangles, n_points) != AVM_OK) return NULL;
  AvmSurface* s = (AvmSurface*)calloc(1, sizeof *s);
  if (!s) goto oom;
  s->n_points = n_points;
  s->n_triangles = n_triangles;
  s->points = (double*)dup_array(xyz, 3 * n_points * sizeof(double));
  s->triangles = (int32_t*)dup_array(triangles, 3 * n_triangles * sizeof(int32_t));
  if (!s->points || !s->triangles) {
    avm_surface_destroy(s);
    goto oom;
  }
  return s;
oom:
  avm_fail(ctx, AVM_ERR_NO_MEMORY, "out of memory creating a surface of %zu points", n_points);
  return NULL;
}

void avm_surface_destroy(AvmSurface* s) {
  if (!s) return;
  free(s->points);
  free(s->triangles);
  free(s);
}

size_t avm_surface_point_count(const AvmSurface* s) { return s ? s->n_points : 0; }
const double* avm_surface_points(const AvmSurface* s) { return s ? s->points : NULL; }
size_t avm_surface_triangle_count(const AvmSurface* s) { return s ? s->n_triangles : 0; }
const int32_t* avm_surface_triangles(const AvmSurface* s) { return s ? s->triangles : NULL; }

double avm_surface_area(const AvmSurface* s) {
  if (!s) return 0.0;
  double area = 0.0;
  for (size_t t = 0; t < s->n_triangles; ++t) {
    const double* a = s->points + 3 * s->triangles[3 * t];
    const double* b = s->points + 3 * s->triangles[3 * t + 1];
    const double* c = s->points + 3 * s->triangles[3 * t + 2];
    double u[3], v[3], n[3];
    avm_sub3(b, a, u);
    avm_sub3(c, a, v);
    avm_cross3(u, v, n);
    area += 0.5 * avm_norm3(n);
  }
  return area;
}

void avm_surface_bounds(const AvmSurface* s, double b[6]) {
  b[0] = b[2] = b[4] = HUGE_VAL;
  b[1] = b[3] = b[5] = -HUGE_VAL;
  if (!s) return;
  for (size_t i = 0; i < s->n_points; ++i)
    for (int k = 0; k < 3; ++k) {
      double v = s->points[3 * i + k];
      if (v < b[2 * k]) b[2 * k] = v;
      if (v > b[2 * k + 1]) b[2 * k + 1] = v;
    }
}

/* ---------------------------------------------------------- quad meshes */

static const char* const component_names[AVM_COMPONENT_COUNT] = {"wall", "leaflet0", "leaflet1", "leaflet2"};

const char* avm_component_name(int component) {
  return (component >= 0 && component < AVM_COMPONENT_COUNT) ? component_names[component] : NULL;
}

AvmQuadMesh* avm_quadmesh_create(AvmContext* ctx, size_t n_points, const double* xyz, size_t n_quads,
                                 const int32_t* quads, const int32_t* component) {
  if (check_points(ctx, "quad mesh", n_points, xyz) != AVM_OK) return NULL;
  if (check_cells(ctx, "quad mesh", n_quads, 4, quads, n_points) != AVM_OK) return NULL;
  if (component)
    for (size_t c = 0; c < n_quads; ++c)
      if (component[c] < 0 || component[c] >= 256) {
        avm_fail(ctx, AVM_ERR_FORMAT, "quad mesh: cell %zu has component id %d outside 0..255", c, component[c]);
        return NULL;
      }
  AvmQuadMesh* m = (AvmQuadMesh*)calloc(1, sizeof *m);
  if (!m) goto oom;
  m->n_points = n_points;
  m->n_quads = n_quads;
  m->points = (double*)dup_array(xyz, 3 * n_points * sizeof(double));
  m->quads = (int32_t*)dup_array(quads, 4 * n_quads * sizeof(int32_t));
  m->component = (int32_t*)calloc(n_quads, sizeof(int32_t));
  if (!m->points || !m->quads || !m->component) {
    avm_quadmesh_destroy(m);
    goto oom;
  }
  if (component) memcpy(m->component, component, n_quads * sizeof(int32_t));
  return m;
oom:
  avm_fail(ctx, AVM_ERR_NO_MEMORY, "out of memory creating a quad mesh of %zu nodes", n_points);
  return NULL;
}

AvmQuadMesh* avm_quadmesh_clone(AvmContext* ctx, const AvmQuadMesh* src) {
  if (!src) {
    avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "clone of a NULL quad mesh");
    return NULL;
  }
  AvmQuadMesh* m = avm_quadmesh_create(ctx, src->n_points, src->points, src->n_quads, src->quads, src->component);
  if (!m) return NULL;
  m->n_grids = src->n_grids;
  memcpy(m->grids, src->grids, sizeof m->grids);
  for (size_t i = 0; i < src->n_sets; ++i)
    if (avm_quadmesh_add_node_set(ctx, m, src->sets[i].name, src->sets[i].count, src->sets[i].ids) != AVM_OK) {
      avm_quadmesh_destroy(m);
      return NULL;
    }
  for (size_t i = 0; i < src->n_landmarks; ++i)
    if (avm_quadmesh_set_landmark(ctx, m, src->landmarks[i].name, src->landmarks[i].node) != AVM_OK) {
      avm_quadmesh_destroy(m);
      return NULL;
    }
  return m;
}

void avm_quadmesh_destroy(AvmQuadMesh* m) {
  if (!m) return;
  for (size_t i = 0; i < m->n_sets; ++i) free(m->sets[i].ids);
  free(m->sets);
  free(m->landmarks);
  free(m->points);
  free(m->quads);
  free(m->component);
  free(m);
}

size_t avm_quadmesh_point_count(const AvmQuadMesh* m) { return m ? m->n_points : 0; }
const double* avm_quadmesh_points(const AvmQuadMesh* m) { return m ? m->points : NULL; }
size_t avm_quadmesh_quad_count(const AvmQuadMesh* m) { return m ? m->n_quads : 0; }
const int32_t* avm_quadmesh_quads(const AvmQuadMesh* m) { return m ? m->quads : NULL; }
const int32_t* avm_quadmesh_components(const AvmQuadMesh* m) { return m ? m->component : NULL; }

AvmStatus avm_quadmesh_set_points(AvmContext* ctx, AvmQuadMesh* m, const double* xyz) {
  if (!m || !xyz) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "set_points: NULL mesh or points");
  if (!avm_all_finite(xyz, 3 * m->n_points)) return avm_fail(ctx, AVM_ERR_NUMERIC, "set_points: NaN or infinite coordinate");
  if (xyz != m->points) memcpy(m->points, xyz, 3 * m->n_points * sizeof(double));
  return AVM_OK;
}

AvmStatus avm_quadmesh_set_grid(AvmContext* ctx, AvmQuadMesh* m, const AvmComponentGrid* g) {
  if (!m || !g) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "set_grid: NULL argument");
  if (g->nu < 2 || g->nv < 2 || g->first_node < 0 || g->first_cell < 0)
    return avm_fail(ctx, AVM_ERR_FORMAT, "component %d grid: bad size %d x %d", g->component, g->nu, g->nv);
  size_t nodes = (size_t)g->nu * (size_t)g->nv;
  size_t cells = (size_t)(g->periodic_u ? g->nu : g->nu - 1) * (size_t)(g->nv - 1);
  if ((size_t)g->first_node + nodes > m->n_points || (size_t)g->first_cell + cells > m->n_quads)
    return avm_fail(ctx, AVM_ERR_FORMAT, "component %d grid (%d x %d from node %d, cell %d) exceeds the mesh (%zu nodes, %zu cells)",
                    g->component, g->nu, g->nv, g->first_node, g->first_cell, m->n_points, m->n_quads);
  for (size_t i = 0; i < m->n_grids; ++i)
    if (m->grids[i].component == g->component) {
      m->grids[i] = *g;
      return AVM_OK;
    }
  if (m->n_grids >= sizeof m->grids / sizeof m->grids[0])
    return avm_fail(ctx, AVM_ERR_LIMIT, "too many component grids");
  m->grids[m->n_grids++] = *g;
  return AVM_OK;
}

size_t avm_quadmesh_grid_count(const AvmQuadMesh* m) { return m ? m->n_grids : 0; }
const AvmComponentGrid* avm_quadmesh_grid(const AvmQuadMesh* m, size_t index) {
  return (m && index < m->n_grids) ? &m->grids[index] : NULL;
}
const AvmComponentGrid* avm_quadmesh_find_grid(const AvmQuadMesh* m, int32_t component) {
  if (!m) return NULL;
  for (size_t i = 0; i < m->n_grids; ++i)
    if (m->grids[i].component == component) return &m->grids[i];
  return NULL;
}

AvmStatus avm_quadmesh_add_node_set(AvmContext* ctx, AvmQuadMesh* m, const char* name, size_t count,
                                    const int32_t* ids) {
  if (!m) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "add_node_set: NULL mesh");
  AvmStatus st = avm_check_name(ctx, "node set", name);
  if (st != AVM_OK) return st;
  if (count == 0 || !ids) return avm_fail(ctx, AVM_ERR_FORMAT, "node set %s is empty", name);
  for (size_t i = 0; i < count; ++i)
    if (ids[i] < 0 || (size_t)ids[i] >= m->n_points)
      return avm_fail(ctx, AVM_ERR_FORMAT, "node set %s: node id %d outside 0..%zu", name, ids[i], m->n_points - 1);
  int32_t* copy = (int32_t*)dup_array(ids, count * sizeof(int32_t));
  if (!copy) return avm_fail(ctx, AVM_ERR_NO_MEMORY, "out of memory for node set %s", name);
  for (size_t i = 0; i < m->n_sets; ++i)
    if (strcmp(m->sets[i].name, name) == 0) {
      free(m->sets[i].ids);
      m->sets[i].ids = copy;
      m->sets[i].count = count;
      return AVM_OK;
    }
  if (m->n_sets == m->sets_capacity) {
    size_t cap = m->sets_capacity ? 2 * m->sets_capacity : 16;
    AvmNodeSet* grown = (AvmNodeSet*)realloc(m->sets, cap * sizeof *grown);
    if (!grown) {
      free(copy);
      return avm_fail(ctx, AVM_ERR_NO_MEMORY, "out of memory for node set %s", name);
    }
    m->sets = grown;
    m->sets_capacity = cap;
  }
  AvmNodeSet* s = &m->sets[m->n_sets++];
  memset(s->name, 0, sizeof s->name);
  strcpy(s->name, name);
  s->count = count;
  s->ids = copy;
  return AVM_OK;
}

size_t avm_quadmesh_node_set_count(const AvmQuadMesh* m) { return m ? m->n_sets : 0; }

const char* avm_quadmesh_node_set(const AvmQuadMesh* m, size_t index, size_t* count, const int32_t** ids) {
  if (!m || index >= m->n_sets) return NULL;
  if (count) *count = m->sets[index].count;
  if (ids) *ids = m->sets[index].ids;
  return m->sets[index].name;
}

const int32_t* avm_quadmesh_find_node_set(const AvmQuadMesh* m, const char* name, size_t* count) {
  if (count) *count = 0;
  if (!m || !name) return NULL;
  for (size_t i = 0; i < m->n_sets; ++i)
    if (strcmp(m->sets[i].name, name) == 0) {
      if (count) *count = m->sets[i].count;
      return m->sets[i].ids;
    }
  return NULL;
}

AvmStatus avm_quadmesh_set_landmark(AvmContext* ctx, AvmQuadMesh* m, const char* name, int32_t node) {
  if (!m) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "set_landmark: NULL mesh");
  AvmStatus st = avm_check_name(ctx, "landmark", name);
  if (st != AVM_OK) return st;
  if (node < 0 || (size_t)node >= m->n_points)
    return avm_fail(ctx, AVM_ERR_FORMAT, "landmark %s: node id %d outside 0..%zu", name, node, m->n_points - 1);
  for (size_t i = 0; i < m->n_landmarks; ++i)
    if (strcmp(m->landmarks[i].name, name) == 0) {
      m->landmarks[i].node = node;
      return AVM_OK;
    }
  if (m->n_landmarks == m->landmarks_capacity) {
    size_t cap = m->landmarks_capacity ? 2 * m->landmarks_capacity : 8;
    AvmLandmarkNode* grown = (AvmLandmarkNode*)realloc(m->landmarks, cap * sizeof *grown);
    if (!grown) return avm_fail(ctx, AVM_ERR_NO_MEMORY, "out of memory for landmark %s", name);
    m->landmarks = grown;
    m->landmarks_capacity = cap;
  }
  AvmLandmarkNode* l = &m->landmarks[m->n_landmarks++];
  memset(l->name, 0, sizeof l->name);
  strcpy(l->name, name);
  l->node = node;
  return AVM_OK;
}

size_t avm_quadmesh_landmark_count(const AvmQuadMesh* m) { return m ? m->n_landmarks : 0; }

const char* avm_quadmesh_landmark(const AvmQuadMesh* m, size_t index, int32_t* node) {
  if (!m || index >= m->n_landmarks) return NULL;
  if (node) *node = m->landmarks[index].node;
  return m->landmarks[index].name;
}

int32_t avm_quadmesh_find_landmark(const AvmQuadMesh* m, const char* name) {
  if (!m || !name) return -1;
  for (size_t i = 0; i < m->n_landmarks; ++i)
    if (strcmp(m->landmarks[i].name, name) == 0) return m->landmarks[i].node;
  return -1;
}

/* ------------------------------------------------------------- polylines */

AvmPolyline* avm_polyline_create(AvmContext* ctx, const char* name, size_t n, const double* xyz, int closed) {
  if (name && *name && avm_check_name(ctx, "polyline", name) != AVM_OK) return NULL;
  if (n < 2) {
    avm_fail(ctx, AVM_ERR_FORMAT, "polyline %s has %zu point(s); at least 2 are needed", name ? name : "", n);
    return NULL;
  }
  if (ctx && n > ctx->limits.max_polyline_points) {
    avm_fail(ctx, AVM_ERR_LIMIT, "polyline %s has %zu points, more than the limit of %llu (raise AvmLimits.max_polyline_points)",
             name ? name : "", n, (unsigned long long)ctx->limits.max_polyline_points);
    return NULL;
  }
  if (!xyz || !avm_all_finite(xyz, 3 * n)) {
    avm_fail(ctx, AVM_ERR_NUMERIC, "polyline %s: missing, NaN or infinite coordinates", name ? name : "");
    return NULL;
  }
  AvmPolyline* p = (AvmPolyline*)calloc(1, sizeof *p);
  if (!p || !(p->points = (double*)dup_array(xyz, 3 * n * sizeof(double)))) {
    free(p);
    avm_fail(ctx, AVM_ERR_NO_MEMORY, "out of memory for a polyline of %zu points", n);
    return NULL;
  }
  if (name) strcpy(p->name, name);
  p->n_points = n;
  p->closed = closed ? 1 : 0;
  return p;
}

void avm_polyline_destroy(AvmPolyline* p) {
  if (!p) return;
  free(p->points);
  free(p);
}

const char* avm_polyline_name(const AvmPolyline* p) { return p ? p->name : ""; }
size_t avm_polyline_point_count(const AvmPolyline* p) { return p ? p->n_points : 0; }
const double* avm_polyline_points(const AvmPolyline* p) { return p ? p->points : NULL; }
int avm_polyline_is_closed(const AvmPolyline* p) { return p ? p->closed : 0; }

double avm_polyline_length(const AvmPolyline* p) {
  if (!p) return 0.0;
  double len = 0.0;
  size_t segments = p->closed ? p->n_points : p->n_points - 1;
  for (size_t i = 0; i < segments; ++i) {
    const double* a = p->points + 3 * i;
    const double* b = p->points + 3 * ((i + 1) % p->n_points);
    len += sqrt((b[0] - a[0]) * (b[0] - a[0]) + (b[1] - a[1]) * (b[1] - a[1]) + (b[2] - a[2]) * (b[2] - a[2]));
  }
  return len;
}

/* ------------------------------------------------------------- landmarks */

static const char* const valve_landmarks[AVM_VALVE_LANDMARK_COUNT] = {"H0", "H1", "H2", "C01", "C12", "C20"};

const char* avm_valve_landmark_label(int index) {
  return (index >= 0 && index < AVM_VALVE_LANDMARK_COUNT) ? valve_landmarks[index] : NULL;
}

AvmLandmarks* avm_landmarks_create(AvmContext* ctx) {
  AvmLandmarks* l = (AvmLandmarks*)calloc(1, sizeof *l);
  if (!l) avm_fail(ctx, AVM_ERR_NO_MEMORY, "out of memory for a landmark set");
  return l;
}

void avm_landmarks_destroy(AvmLandmarks* l) {
  if (!l) return;
  free(l->points);
  free(l);
}

AvmStatus avm_landmarks_set(AvmContext* ctx, AvmLandmarks* l, const char* label, const double xyz[3]) {
  if (!l || !xyz) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "landmarks_set: NULL argument");
  AvmStatus st = avm_check_name(ctx, "landmark", label);
  if (st != AVM_OK) return st;
  if (!avm_all_finite(xyz, 3)) return avm_fail(ctx, AVM_ERR_NUMERIC, "landmark %s: NaN or infinite coordinate", label);
  for (size_t i = 0; i < l->count; ++i)
    if (strcmp(l->points[i].label, label) == 0) {
      memcpy(l->points[i].xyz, xyz, 3 * sizeof(double));
      return AVM_OK;
    }
  if (l->count == l->capacity) {
    size_t cap = l->capacity ? 2 * l->capacity : 8;
    AvmLandmarkPoint* grown = (AvmLandmarkPoint*)realloc(l->points, cap * sizeof *grown);
    if (!grown) return avm_fail(ctx, AVM_ERR_NO_MEMORY, "out of memory for landmark %s", label);
    l->points = grown;
    l->capacity = cap;
  }
  AvmLandmarkPoint* p = &l->points[l->count++];
  memset(p->label, 0, sizeof p->label);
  strcpy(p->label, label);
  memcpy(p->xyz, xyz, 3 * sizeof(double));
  return AVM_OK;
}

size_t avm_landmarks_count(const AvmLandmarks* l) { return l ? l->count : 0; }

const char* avm_landmarks_get(const AvmLandmarks* l, size_t index, double xyz[3]) {
  if (!l || index >= l->count) return NULL;
  if (xyz) memcpy(xyz, l->points[index].xyz, 3 * sizeof(double));
  return l->points[index].label;
}

int avm_landmarks_find(const AvmLandmarks* l, const char* label, double xyz[3]) {
  if (!l || !label) return 0;
  for (size_t i = 0; i < l->count; ++i)
    if (strcmp(l->points[i].label, label) == 0) {
      if (xyz) memcpy(xyz, l->points[i].xyz, 3 * sizeof(double));
      return 1;
    }
  return 0;
}
