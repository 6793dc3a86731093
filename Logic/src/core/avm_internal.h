/* Private definitions shared by the logic library's sources (not installed). */
#ifndef AVM_INTERNAL_H
#define AVM_INTERNAL_H

#include "avm/avm_core.h"
#include "avm/avm_geometry.h"
#include "avm/avm_volume.h"

#ifdef __cplusplus
extern "C" {
#endif

#define AVM_MESSAGE_CAPACITY 1024
#define AVM_NAME_CAPACITY 64

struct AvmContext {
  AvmStatus status;
  char message[AVM_MESSAGE_CAPACITY];
  AvmLimits limits;
};

struct AvmSurface {
  size_t n_points, n_triangles;
  double* points;
  int32_t* triangles;
};

typedef struct AvmNodeSet {
  char name[AVM_NAME_CAPACITY];
  size_t count;
  int32_t* ids;
} AvmNodeSet;

typedef struct AvmLandmarkNode {
  char name[AVM_NAME_CAPACITY];
  int32_t node;
} AvmLandmarkNode;

struct AvmQuadMesh {
  size_t n_points, n_quads;
  double* points;
  int32_t* quads;
  int32_t* component;
  size_t n_grids;
  AvmComponentGrid grids[AVM_COMPONENT_COUNT * 2];
  size_t n_sets, sets_capacity;
  AvmNodeSet* sets;
  size_t n_landmarks, landmarks_capacity;
  AvmLandmarkNode* landmarks;
};

struct AvmPolyline {
  char name[AVM_NAME_CAPACITY];
  size_t n_points;
  double* points;
  int closed;
};

typedef struct AvmLandmarkPoint {
  char label[AVM_NAME_CAPACITY];
  double xyz[3];
} AvmLandmarkPoint;

struct AvmLandmarks {
  size_t count, capacity;
  AvmLandmarkPoint* points;
};

struct AvmVolume {
  int32_t dims[3];
  double spacing[3], origin[3], direction[9];
  float* voxels;
};

/* Non-zero when every one of n doubles is finite. */
int avm_all_finite(const double* v, size_t n);

/* Checks a name is 1..63 characters of [A-Za-z0-9_.-]; fails with a message naming what. */
AvmStatus avm_check_name(AvmContext* ctx, const char* what, const char* name);

/* Lower-case extension test: non-zero when path ends with suffix (e.g. ".nii.gz"). */
int avm_path_has_suffix(const char* path, const char* suffix);

/* Build a temporary path in the destination's directory that keeps the destination's
 * file name at its end (so extension-driven writers pick the same format), e.g.
 * "dir/.avm-tmp-12345-0-mesh.vtp". The caller writes it and calls avm_commit_temp(). */
AvmStatus avm_make_temp_path(AvmContext* ctx, const char* destination, char* temp, size_t capacity);

/* Rename temp onto destination (atomic on POSIX); on failure removes temp. */
AvmStatus avm_commit_temp(AvmContext* ctx, const char* temp, const char* destination);

/* Read a whole file into a malloc'ed NUL-terminated buffer, refusing files over max_bytes. */
AvmStatus avm_read_file(AvmContext* ctx, const char* path, size_t max_bytes, char** data, size_t* size);

/* The largest mesh file (legacy .vtk, PLY) the context's mesh limits allow: a value takes at
 * most ~32 bytes of text, so a file beyond that for max points x 3 or max cells x 9 values
 * (plus 64 MB of header and attributes) is refused before it is read. */
size_t avm_mesh_file_byte_cap(AvmContext* ctx);

#ifdef __cplusplus
}
#endif
#endif
