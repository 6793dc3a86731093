/* Private layout of AvmFeMesh shared by the FE sources (avm_fe_*.c, vtk_fe_io.cxx). */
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
  int relax_passes;        /* normal relaxation passes the solid offset needed */
};

/* Verdict-style minimum over the 8 corners of det[e1 e2 e3] / (|e1||e2||e3|) of one hex
 * (VTK order) with nodes in x: 1 for a cube, <= 0 when folded at a corner. */
double avm_fe_hex_min_corner_jacobian(const double* x, const int32_t* hex);

/* Offset directions of the solid mesh (unit, 3 per surface node): area-weighted normals,
 * then, while some hex's min corner Jacobian is below 0.05, local Laplacian relaxation of the
 * normals around the folding cells (three rings, Jacobi passes, at most 400); build(fe, mesh,
 * normals) regenerates the solid's nodes and hexes from the current directions. Fails with
 * AVM_ERR_NUMERIC when a normal vanishes or folds remain. */
AvmStatus avm_fe_offset_normals(AvmContext* ctx, AvmFeMesh* fe, const AvmQuadMesh* mesh, double* normals,
                                void (*build)(AvmFeMesh*, const AvmQuadMesh*, const double*), int* relax_passes);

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

/* Find a node set by name; NULL when absent. */
/* The caller's options, or the defaults when options is NULL, validated into *out. */
AvmStatus avm_fe_resolve_options(AvmContext* ctx, const AvmFeOptions* options, AvmFeOptions* out);

const AvmFeNodeSet* avm_fe_find_set(const AvmFeMesh* fe, const char* name);

#ifdef __cplusplus
}
#endif
#endif
