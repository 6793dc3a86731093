/* Private: the library's own reader of legacy VTK (.vtk) files (not installed).
 *
 * Why a parser of our own and not a pre-check before vtkGenericDataObjectReader: VTK 9.1's
 * legacy readers match keywords by prefix, read on after a failed read (closing the file and
 * then dereferencing the NULL stream), and allocate what a header says before looking at the
 * bytes. Refusing these one pattern per fuzz finding did not converge (21 findings, every fuzz
 * run of fuzz_surface / fuzz_quadmesh ended in a new one within minutes; Testing/Fuzz/README.md).
 * A check that walks the
 * whole file must know every section, count, type and byte size anyway; storing the values it
 * has walked costs little more, and then VTK's legacy reader never sees an untrusted byte:
 * whatever this parser accepts is exactly what the caller gets. So avm_vtk_legacy_parse()
 * reads the file completely (header, POINTS, VERTICES / LINES / POLYGONS / TRIANGLE_STRIPS or
 * CELLS / CELL_TYPES in both the pre-5 layout and the 5.x OFFSETS / CONNECTIVITY layout,
 * FIELD blocks, POINT_DATA / CELL_DATA attributes, LOOKUP_TABLE, METADATA), checks every
 * count against the bytes present and the context's AvmLimits before allocating, and every
 * cell id against the points. avm_io_legacy.cxx turns the result into vtkPolyData or a
 * vtkUnstructuredGrid. Only POLYDATA and UNSTRUCTURED_GRID are read (what the surface and
 * quad-mesh readers accept); other dataset types are refused with a message saying so. */
#ifndef AVM_VTK_LEGACY_H
#define AVM_VTK_LEGACY_H

#include <stddef.h>
#include <stdint.h>

#include "avm_internal.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef enum AvmLegacyType {
  AVM_LEGACY_BIT,
  AVM_LEGACY_CHAR,
  AVM_LEGACY_SIGNED_CHAR,
  AVM_LEGACY_UNSIGNED_CHAR,
  AVM_LEGACY_SHORT,
  AVM_LEGACY_UNSIGNED_SHORT,
  AVM_LEGACY_INT,
  AVM_LEGACY_UNSIGNED_INT,
  AVM_LEGACY_LONG,
  AVM_LEGACY_UNSIGNED_LONG,
  AVM_LEGACY_INT64,
  AVM_LEGACY_UINT64,
  AVM_LEGACY_FLOAT,
  AVM_LEGACY_DOUBLE,
  AVM_LEGACY_ID_TYPE,
  AVM_LEGACY_STRING
} AvmLegacyType;

/* What an array was declared as in a POINT_DATA / CELL_DATA block. */
typedef enum AvmLegacyAttribute {
  AVM_LEGACY_ATTR_NONE,  /* a FIELD array */
  AVM_LEGACY_ATTR_SCALARS,
  AVM_LEGACY_ATTR_VECTORS,
  AVM_LEGACY_ATTR_NORMALS,
  AVM_LEGACY_ATTR_TCOORDS,
  AVM_LEGACY_ATTR_TENSORS,
  AVM_LEGACY_ATTR_GLOBAL_IDS,
  AVM_LEGACY_ATTR_PEDIGREE_IDS,
  AVM_LEGACY_ATTR_EDGE_FLAGS
} AvmLegacyAttribute;

typedef struct AvmLegacyArray {
  char name[256];  /* decoded (%XX escapes) */
  AvmLegacyType type;
  AvmLegacyAttribute attribute;
  int components;
  uint64_t tuples;
  double* values;  /* numeric: tuples x components (64-bit integers above 2^53 are rounded) */
  char** strings;  /* AVM_LEGACY_STRING: tuples x components NUL-terminated strings */
} AvmLegacyArray;

typedef struct AvmLegacyArrays {
  size_t count, capacity;
  AvmLegacyArray* items;
} AvmLegacyArrays;

/* A cell list: cell c holds conn[offsets[c] .. offsets[c+1]). */
typedef struct AvmLegacyCells {
  int present;
  uint64_t n_cells;
  int64_t* offsets; /* n_cells + 1 values, or NULL when n_cells == 0 */
  int64_t* conn;
} AvmLegacyCells;

enum { AVM_LEGACY_POLYDATA = 1, AVM_LEGACY_UNSTRUCTURED_GRID = 2 };

typedef struct AvmLegacyData {
  int kind; /* AVM_LEGACY_POLYDATA or AVM_LEGACY_UNSTRUCTURED_GRID */
  int major, minor, binary;
  uint64_t n_points;
  double* points; /* 3 x n_points */
  AvmLegacyCells verts, lines, polys, strips; /* polydata */
  AvmLegacyCells cells;                       /* unstructured grid */
  int32_t* cell_types;                        /* n_cell_types (== cells.n_cells) VTK cell type ids */
  uint64_t n_cell_types;
  AvmLegacyArrays field, point_data, cell_data;
} AvmLegacyData;

/* Parses the size bytes of a legacy .vtk file (named path in messages) into out, which the
 * caller releases with avm_vtk_legacy_free() whatever the result. accept is a mask of
 * AVM_LEGACY_POLYDATA / AVM_LEGACY_UNSTRUCTURED_GRID. Fails with AVM_ERR_FORMAT (a message
 * naming the file, the line and the fault) or AVM_ERR_LIMIT (naming the AvmLimits field). */
AvmStatus avm_vtk_legacy_parse(AvmContext* ctx, const char* path, const char* data, size_t size, int accept,
                               AvmLegacyData* out);

/* Reads the file at path and parses it (avm_vtk_legacy_parse). */
AvmStatus avm_vtk_legacy_read(AvmContext* ctx, const char* path, int accept, AvmLegacyData* out);

void avm_vtk_legacy_free(AvmLegacyData* d);

#ifdef __cplusplus
}
#endif
#endif
