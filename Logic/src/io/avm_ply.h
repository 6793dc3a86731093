/* Private: the library's own reader of PLY surfaces (not installed).
 *
 * Why not vtkPLYReader behind a pre-check: VTK 9.1's vtkPLYReader (and the vtkPLY code under
 * it) crashed on every kind of damage fuzz_surface tried (properties of no element, NUL bytes
 * in the header, short ASCII lines, a face element without vertex_indices, "vertex_index"
 * words in the body, a last line without its newline: a free() of a wild pointer), and each
 * was refused by one more pre-check rule. As with legacy .vtk (avm_vtk_legacy.h), walking
 * the file completely is the check, so the walk keeps what it reads and VTK's PLY code never
 * runs: avm_ply_read() reads the header (ply, format ascii / binary_little_endian /
 * binary_big_endian, comment / obj_info, element, property <type> <name>, property list
 * <count type> <item type> <name>, end_header), then every element's every item, checking
 * each count against the AvmLimits and the bytes left before allocating. The vertex element
 * gives x y z; the face element's vertex_indices (or vertex_index) list gives polygons;
 * every other property and element is read and dropped. */
#ifndef AVM_PLY_H
#define AVM_PLY_H

#include <stdint.h>

#include "avm_internal.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct AvmPlyMesh {
  uint64_t n_vertices;
  double* xyz;       /* 3 x n_vertices */
  uint64_t n_faces;
  int64_t* offsets;  /* n_faces + 1: face f is conn[offsets[f] .. offsets[f+1]) */
  int64_t* conn;     /* vertex ids, each < n_vertices */
} AvmPlyMesh;

/* Reads the PLY file at path into out (released with avm_ply_free whatever the result).
 * Fails with AVM_ERR_FORMAT / AVM_ERR_LIMIT / AVM_ERR_IO and a message naming the file. */
AvmStatus avm_ply_read(AvmContext* ctx, const char* path, AvmPlyMesh* out);

/* The same on a buffer (named path in messages). */
AvmStatus avm_ply_parse(AvmContext* ctx, const char* path, const char* data, size_t size, AvmPlyMesh* out);

void avm_ply_free(AvmPlyMesh* mesh);

#ifdef __cplusplus
}
#endif
#endif
