/* AorticValveMesher data model: triangle surfaces, structured quad meshes,
 * polylines and landmark sets. All coordinates are patient LPS millimetres,
 * stored as interleaved x,y,z doubles. Node and cell ids are 0-based int32.
 *
 * Every object is an opaque handle with a create/destroy pair. Creation copies the
 * caller's arrays and validates them (finite coordinates, ids in range, limits of
 * the context); accessors return pointers into the object that stay valid until
 * the object is modified or destroyed.
 */
#ifndef AVM_GEOMETRY_H
#define AVM_GEOMETRY_H

#include "avm_core.h"

#ifdef __cplusplus
extern "C" {
#endif

/* ---------------------------------------------------------------- surfaces */

/* A triangle surface (one component of a patient's valve, e.g. a leaflet). */
typedef struct AvmSurface AvmSurface;

/* Create a surface from n_points xyz triples and n_triangles index triples.
 * Fails (NULL, message in ctx) on NaN/Inf, out-of-range ids, empty input or limits. */
AVM_API AvmSurface* avm_surface_create(AvmContext* ctx, size_t n_points, const double* xyz,
                                       size_t n_triangles, const int32_t* triangles);
/* Destroy a surface; NULL is allowed. */
AVM_API void avm_surface_destroy(AvmSurface* surface);
/* Number of points. */
AVM_API size_t avm_surface_point_count(const AvmSurface* surface);
/* Points as 3*count doubles. */
AVM_API const double* avm_surface_points(const AvmSurface* surface);
/* Number of triangles. */
AVM_API size_t avm_surface_triangle_count(const AvmSurface* surface);
/* Triangles as 3*count point ids. */
AVM_API const int32_t* avm_surface_triangles(const AvmSurface* surface);
/* Total area in mm^2. */
AVM_API double avm_surface_area(const AvmSurface* surface);
/* Axis-aligned bounds as xmin,xmax,ymin,ymax,zmin,zmax. */
AVM_API void avm_surface_bounds(const AvmSurface* surface, double bounds[6]);

/* ---------------------------------------------------------- quad meshes */

/* Component ids used by the valve template (cell array "ComponentId"). */
enum { AVM_COMPONENT_WALL = 0, AVM_COMPONENT_LEAFLET0 = 1, AVM_COMPONENT_LEAFLET1 = 2,
       AVM_COMPONENT_LEAFLET2 = 3, AVM_COMPONENT_COUNT = 4 };

/* Name of a template component ("wall", "leaflet0", ...), or NULL when out of range. */
AVM_API const char* avm_component_name(int component);

/* The structured grid a component's nodes and cells form: node (i, j) has id
 * first_node + j*nu + i, cell (i, j) has id first_cell + j*(nu-1 or nu) + i.
 * periodic_u: the grid wraps around in i (the wall tube), so it has nu cells per row. */
typedef struct AvmComponentGrid {
  int32_t component;
  int32_t first_node;
  int32_t first_cell;
  int32_t nu;
  int32_t nv;
  int32_t periodic_u;
} AvmComponentGrid;

/* A structured quad mesh: points, quads (4 node ids each, counter-clockwise seen
 * from the outward side), a component id per cell, the component grids, named node
 * sets (ordered lists of node ids) and named landmarks (one node id each). */
typedef struct AvmQuadMesh AvmQuadMesh;

/* Create a quad mesh; component may be NULL (all cells component 0). Copies arrays. */
AVM_API AvmQuadMesh* avm_quadmesh_create(AvmContext* ctx, size_t n_points, const double* xyz,
                                         size_t n_quads, const int32_t* quads,
                                         const int32_t* component);
/* Deep copy (points, cells, sets, landmarks, grids). */
AVM_API AvmQuadMesh* avm_quadmesh_clone(AvmContext* ctx, const AvmQuadMesh* mesh);
/* Destroy a quad mesh; NULL is allowed. */
AVM_API void avm_quadmesh_destroy(AvmQuadMesh* mesh);
/* Number of nodes. */
AVM_API size_t avm_quadmesh_point_count(const AvmQuadMesh* mesh);
/* Node coordinates, 3*count doubles. */
AVM_API const double* avm_quadmesh_points(const AvmQuadMesh* mesh);
/* Replace all node coordinates (3*count doubles, must be finite). */
AVM_API AvmStatus avm_quadmesh_set_points(AvmContext* ctx, AvmQuadMesh* mesh, const double* xyz);
/* Number of quads. */
AVM_API size_t avm_quadmesh_quad_count(const AvmQuadMesh* mesh);
/* Quads, 4*count node ids. */
AVM_API const int32_t* avm_quadmesh_quads(const AvmQuadMesh* mesh);
/* Component id per quad. */
AVM_API const int32_t* avm_quadmesh_components(const AvmQuadMesh* mesh);

/* Add (or replace) the structured grid description of one component. */
AVM_API AvmStatus avm_quadmesh_set_grid(AvmContext* ctx, AvmQuadMesh* mesh, const AvmComponentGrid* grid);
/* Number of component grids stored. */
AVM_API size_t avm_quadmesh_grid_count(const AvmQuadMesh* mesh);
/* Grid by index (0..grid_count-1), NULL when out of range. */
AVM_API const AvmComponentGrid* avm_quadmesh_grid(const AvmQuadMesh* mesh, size_t index);
/* Grid of a component id, NULL when the mesh has none for it. */
AVM_API const AvmComponentGrid* avm_quadmesh_find_grid(const AvmQuadMesh* mesh, int32_t component);

/* Add (or replace) a named, ordered node set. Names are [A-Za-z0-9_], at most 63 chars. */
AVM_API AvmStatus avm_quadmesh_add_node_set(AvmContext* ctx, AvmQuadMesh* mesh, const char* name,
                                            size_t count, const int32_t* node_ids);
/* Number of node sets. */
AVM_API size_t avm_quadmesh_node_set_count(const AvmQuadMesh* mesh);
/* Node set by index: returns its name and sets *count and *ids; NULL when out of range. */
AVM_API const char* avm_quadmesh_node_set(const AvmQuadMesh* mesh, size_t index, size_t* count,
                                          const int32_t** ids);
/* Node set by name: returns its ids and sets *count; NULL when there is none. */
AVM_API const int32_t* avm_quadmesh_find_node_set(const AvmQuadMesh* mesh, const char* name, size_t* count);

/* Add (or replace) a named landmark node (H0, C01, ...). */
AVM_API AvmStatus avm_quadmesh_set_landmark(AvmContext* ctx, AvmQuadMesh* mesh, const char* name, int32_t node_id);
/* Number of landmarks. */
AVM_API size_t avm_quadmesh_landmark_count(const AvmQuadMesh* mesh);
/* Landmark by index: returns its name and sets *node_id; NULL when out of range. */
AVM_API const char* avm_quadmesh_landmark(const AvmQuadMesh* mesh, size_t index, int32_t* node_id);
/* Landmark node by name, -1 when absent. */
AVM_API int32_t avm_quadmesh_find_landmark(const AvmQuadMesh* mesh, const char* name);

/* ------------------------------------------------------------- polylines */

/* An ordered polyline (a boundary curve drawn on a target surface). */
typedef struct AvmPolyline AvmPolyline;

/* Create a polyline named name (may be NULL) from n_points xyz triples; closed makes it
 * a loop. At least 2 points; all finite. */
AVM_API AvmPolyline* avm_polyline_create(AvmContext* ctx, const char* name, size_t n_points,
                                         const double* xyz, int closed);
/* Destroy a polyline; NULL is allowed. */
AVM_API void avm_polyline_destroy(AvmPolyline* polyline);
/* Name ("" when none). */
AVM_API const char* avm_polyline_name(const AvmPolyline* polyline);
/* Number of points. */
AVM_API size_t avm_polyline_point_count(const AvmPolyline* polyline);
/* Points, 3*count doubles. */
AVM_API const double* avm_polyline_points(const AvmPolyline* polyline);
/* Non-zero when the polyline is a closed loop. */
AVM_API int avm_polyline_is_closed(const AvmPolyline* polyline);
/* Length in mm (including the closing segment of a loop). */
AVM_API double avm_polyline_length(const AvmPolyline* polyline);

/* ------------------------------------------------------------- landmarks */

/* A set of named points (H0, H1, H2, C01, C12, C20). */
typedef struct AvmLandmarks AvmLandmarks;

/* Create an empty landmark set. */
AVM_API AvmLandmarks* avm_landmarks_create(AvmContext* ctx);
/* Destroy a landmark set; NULL is allowed. */
AVM_API void avm_landmarks_destroy(AvmLandmarks* landmarks);
/* Add or replace the point labelled label (finite coordinates, label 1..63 chars). */
AVM_API AvmStatus avm_landmarks_set(AvmContext* ctx, AvmLandmarks* landmarks, const char* label,
                                    const double xyz[3]);
/* Number of points. */
AVM_API size_t avm_landmarks_count(const AvmLandmarks* landmarks);
/* Point by index: returns its label and copies its position; NULL when out of range. */
AVM_API const char* avm_landmarks_get(const AvmLandmarks* landmarks, size_t index, double xyz[3]);
/* Point by label: copies its position and returns 1, or returns 0 when absent. */
AVM_API int avm_landmarks_find(const AvmLandmarks* landmarks, const char* label, double xyz[3]);

/* The six valve landmark labels in their canonical order: H0 H1 H2 C01 C12 C20. */
AVM_API const char* avm_valve_landmark_label(int index);
enum { AVM_VALVE_LANDMARK_COUNT = 6 };

#ifdef __cplusplus
}
#endif
#endif /* AVM_GEOMETRY_H */
