/* Private layout of AvmFeMesh shared by the FE sources (avm_fe_*.c, avm_fe_vtk.cxx). */
#ifndef AVM_FE_INTERNAL_H
#define AVM_FE_INTERNAL_H

#include "avm/avm_fe.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct AvmFeNodeSet {
  char name[64];
  size_t count;
  int32_t* ids;
} AvmFeNodeSet;

struct AvmFeMesh {
  int solid, layers, nodes_per_element;
  size_t surface_nodes, surface_quads;
  size_t n_nodes, n_elements;
  double* xyz;
  int32_t* conn;
  int32_t* component;
  double thickness[AVM_COMPONENT_COUNT];
  size_t n_sets;
  AvmFeNodeSet* sets;
  size_t n_tie_master;
  int32_t* tie_master;
  int32_t* node_component; /* per surface node */
  /* Solid meshes (and shells with shell_expansion), per surface node: */
  double* surface_xyz;     /* the surface the solid grows from (the input, untangled where needed) */
  double* node_thickness;  /* applied thickness (mm) of the column through the node */
  double* node_shift;      /* distance (mm) the untangling moved the node */
  double* node_dir;        /* unit offset direction per surface node (3 each) */
  /* Shells: 1 when the nodes, normals and nodal thickness come from a one-layer solid offset
   * (the .inp then gives CalculiX *NORMAL and *NODAL THICKNESS, so its shell expansion is the
   * valid hex column); 0 when that offset failed and the shell is the plain input surface.
   * For shells node_thickness, node_shift, node_dir are NULL unless this is 1. */
  int shell_expansion;
  AvmFeSolidReport report;
};

/* The solid's node positions fe->xyz (fe->conn already holds the hexes): the offset
 * directions, the surface (fe->surface_xyz: the input, moved at most AVM_FE_MAX_SURFACE_MOVE
 * where it is tangled; landmarks, fixed[i] == 2, never) and the per-node thickness
 * (fe->node_thickness, fe->node_shift, fe->node_dir), filling fe->report; the algorithm is
 * described in avm_fe.h. Fails with AVM_ERR_NUMERIC naming the node or cell when a normal
 * vanishes or a column cannot be made valid. */
AvmStatus avm_fe_solid_offset(AvmContext* ctx, AvmFeMesh* fe, const AvmQuadMesh* mesh, const unsigned char* fixed);
/* CPU seconds of the calling thread (the offset's step timings in AvmFeSolidReport). */
double avm_fe_clock(void);

/* The solvers' check of a solid mesh: every hex positive at the Gauss points, corners and
 * centre (avm_fe_hex_jacobian); sets fe->report.min_solver_jacobian; fails naming the first
 * failing element (component, layer, surface cell, point, det J). */
AvmStatus avm_fe_check_solver_jacobian(AvmContext* ctx, AvmFeMesh* fe);

/* A growable text buffer for the hand-written formats; on allocation failure it sets
 * failed and drops further text. */
typedef struct AvmFeText {
  char* data;
  size_t size, capacity;
  int failed;
} AvmFeText;

void avm_fe_text_printf(AvmFeText* text, const char* fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;
/* Write the text atomically to path and free it. */
AvmStatus avm_fe_text_commit(AvmContext* ctx, AvmFeText* text, const char* path);

/* The caller's options, or the defaults when options is NULL, validated into *out. */
AvmStatus avm_fe_resolve_options(AvmContext* ctx, const AvmFeOptions* options, AvmFeOptions* out);

/* Find a node set by name; NULL when absent. */
const AvmFeNodeSet* avm_fe_find_set(const AvmFeMesh* fe, const char* name);

#ifdef __cplusplus
}
#endif
#endif
