/* Segmentations: four binary masks on one voxel grid, read from a label map (through the
 * library's volume readers) or a 3D Slicer .seg.nrrd (avm_seg_nrrd.c). */
#include "avm_surfaces_internal.h"

#include <ctype.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "avm/avm_io.h"
#include "avm/avm_volume.h"
#include "avm_vec3.h"

static const char* const kStructureNames[AVM_SEG_STRUCTURE_COUNT] = {"wall", "leaflet0", "leaflet1", "leaflet2"};

const char* avm_seg_structure_name(int structure) {
  return structure >= 0 && structure < AVM_SEG_STRUCTURE_COUNT ? kStructureNames[structure] : NULL;
}

void avm_seg_map_default(AvmSegMap* map) {
  if (!map) return;
  memset(map, 0, sizeof *map);
  for (int s = 0; s < AVM_SEG_STRUCTURE_COUNT; ++s) map->label[s] = 1 + s;
}

AvmStatus avm_seg_map_parse(AvmContext* ctx, const char* text, AvmSegMap* map) {
  if (!text || !map) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "segmentation map: NULL argument");
  const char* p = text;
  while (*p) {
    const char* end = strchr(p, ',');
    size_t len = end ? (size_t)(end - p) : strlen(p);
    char entry[160];
    if (len == 0 || len >= sizeof entry)
      return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "map '%s': an entry is empty or too long", text);
    memcpy(entry, p, len);
    entry[len] = '\0';
    char* eq = strchr(entry, '=');
    if (!eq || eq == entry || !eq[1])
      return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "map entry '%s' is not structure=value", entry);
    *eq = '\0';
    const char* value = eq + 1;
    int s = -1;
    for (int k = 0; k < AVM_SEG_STRUCTURE_COUNT; ++k)
      if (strcmp(entry, kStructureNames[k]) == 0) s = k;
    if (s < 0)
      return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT,
                      "map entry '%s=%s': unknown structure (expected wall, leaflet0, leaflet1 or leaflet2)", entry,
                      value);
    char* stop = NULL;
    long v = strtol(value, &stop, 10);
    if (stop && *stop == '\0' && stop != value) {
      if (v < 1 || v > 1000000)
        return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "map entry '%s=%s': a label must be 1..1000000", entry, value);
      map->label[s] = (int32_t)v;
      snprintf(map->segment[s], sizeof map->segment[s], "%ld", v);
    } else {
      if (strlen(value) >= sizeof map->segment[s])
        return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "map entry '%s': the segment name is too long", entry);
      snprintf(map->segment[s], sizeof map->segment[s], "%s", value);
      map->label[s] = 0; /* a name: only a .seg.nrrd has names */
    }
    p = end ? end + 1 : p + len;
  }
  return AVM_OK;
}

AvmSegmentation* avm_seg_alloc(AvmContext* ctx, const char* path, const int32_t dims[3], const double spacing[3],
                               const double origin[3], const double direction[9]) {
  size_t n = (size_t)dims[0] * (size_t)dims[1] * (size_t)dims[2];
  AvmSegmentation* seg = (AvmSegmentation*)calloc(1, sizeof *seg);
  if (!seg) {
    avm_fail(ctx, AVM_ERR_NO_MEMORY, "%s: out of memory", path);
    return NULL;
  }
  memcpy(seg->dims, dims, sizeof seg->dims);
  memcpy(seg->spacing, spacing, sizeof seg->spacing);
  memcpy(seg->origin, origin, sizeof seg->origin);
  memcpy(seg->direction, direction, sizeof seg->direction);
  for (int s = 0; s < AVM_SEG_STRUCTURE_COUNT; ++s) {
    seg->mask[s] = (uint8_t*)calloc(n, 1);
    if (!seg->mask[s]) {
      avm_segmentation_destroy(seg);
      avm_fail(ctx, AVM_ERR_NO_MEMORY, "%s: out of memory for %zu voxels", path, n);
      return NULL;
    }
  }
  return seg;
}

void avm_segmentation_destroy(AvmSegmentation* seg) {
  if (!seg) return;
  for (int s = 0; s < AVM_SEG_STRUCTURE_COUNT; ++s) free(seg->mask[s]);
  free(seg);
}

void avm_segmentation_geometry(const AvmSegmentation* seg, int32_t dims[3], double spacing[3], double origin[3],
                               double direction[9]) {
  if (dims) memcpy(dims, seg->dims, sizeof seg->dims);
  if (spacing) memcpy(spacing, seg->spacing, sizeof seg->spacing);
  if (origin) memcpy(origin, seg->origin, sizeof seg->origin);
  if (direction) memcpy(direction, seg->direction, sizeof seg->direction);
}

size_t avm_segmentation_voxel_count(const AvmSegmentation* seg, int structure) {
  return seg && structure >= 0 && structure < AVM_SEG_STRUCTURE_COUNT ? seg->count[structure] : 0;
}

const char* avm_segmentation_source(const AvmSegmentation* seg, int structure) {
  return seg && structure >= 0 && structure < AVM_SEG_STRUCTURE_COUNT ? seg->source[structure] : "";
}

void avm_seg_index_to_lps(const AvmSegmentation* seg, const double ijk[3], double lps[3]) {
  for (int r = 0; r < 3; ++r) {
    lps[r] = seg->origin[r];
    for (int c = 0; c < 3; ++c) lps[r] += seg->direction[3 * r + c] * seg->spacing[c] * ijk[c];
  }
}

void avm_seg_lps_to_index(const AvmSegmentation* seg, const double lps[3], double ijk[3]) {
  /* M = D diag(s); its inverse by the adjugate (D need not be orthonormal). */
  double m[9], inv[9], d[3] = {lps[0] - seg->origin[0], lps[1] - seg->origin[1], lps[2] - seg->origin[2]};
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) m[3 * r + c] = seg->direction[3 * r + c] * seg->spacing[c];
  avm_inverse3x3(m, inv);
  for (int r = 0; r < 3; ++r) ijk[r] = inv[3 * r] * d[0] + inv[3 * r + 1] * d[1] + inv[3 * r + 2] * d[2];
}

AvmStatus avm_mask_keep_largest(AvmContext* ctx, uint8_t* mask, const int32_t dims[3], size_t* islands,
                                size_t* island_voxels) {
  const size_t nx = (size_t)dims[0], ny = (size_t)dims[1], nz = (size_t)dims[2], n = nx * ny * nz;
  int32_t* comp = (int32_t*)calloc(n, sizeof *comp); /* 0: unvisited or outside */
  size_t* stack = (size_t*)malloc(n * sizeof *stack);
  size_t cap = 16, n_comp = 0, *sizes = (size_t*)malloc(cap * sizeof *sizes);
  if (!comp || !stack || !sizes) {
    free(comp);
    free(stack);
    free(sizes);
    return avm_fail(ctx, AVM_ERR_NO_MEMORY, "segmentation: out of memory for the connected components");
  }
  for (size_t seed = 0; seed < n; ++seed) {
    if (!mask[seed] || comp[seed]) continue;
    if (n_comp == cap) {
      size_t* grown = (size_t*)realloc(sizes, 2 * cap * sizeof *sizes);
      if (!grown) {
        free(comp);
        free(stack);
        free(sizes);
        return avm_fail(ctx, AVM_ERR_NO_MEMORY, "segmentation: out of memory for the connected components");
      }
      sizes = grown;
      cap *= 2;
    }
    int32_t id = (int32_t)(++n_comp);
    size_t top = 0, size = 0;
    stack[top++] = seed;
    comp[seed] = id;
    while (top) {
      size_t v = stack[--top];
      ++size;
      long i = (long)(v % nx), j = (long)((v / nx) % ny), k = (long)(v / (nx * ny));
      for (long dk = -1; dk <= 1; ++dk)
        for (long dj = -1; dj <= 1; ++dj)
          for (long di = -1; di <= 1; ++di) {
            long a = i + di, b = j + dj, c = k + dk;
            if (a < 0 || b < 0 || c < 0 || a >= (long)nx || b >= (long)ny || c >= (long)nz) continue;
            size_t w = (size_t)a + nx * ((size_t)b + ny * (size_t)c);
            if (mask[w] && !comp[w]) {
              comp[w] = id;
              stack[top++] = w;
            }
          }
    }
    sizes[n_comp - 1] = size;
  }
  size_t best = 0;
  for (size_t c = 1; c < n_comp; ++c)
    if (sizes[c] > sizes[best]) best = c;
  size_t removed = 0;
  for (size_t v = 0; v < n; ++v)
    if (mask[v] && comp[v] != (int32_t)(best + 1)) {
      mask[v] = 0;
      ++removed;
    }
  *islands = n_comp > 1 ? n_comp - 1 : 0;
  *island_voxels = removed;
  free(comp);
  free(stack);
  free(sizes);
  return AVM_OK;
}

/* A label map: each structure is the voxels whose (rounded) value is its label. */
static AvmStatus read_label_map(AvmContext* ctx, const char* path, const AvmSegMap* map, AvmSegmentation** out) {
  for (int s = 0; s < AVM_SEG_STRUCTURE_COUNT; ++s) {
    if (map->label[s] <= 0)
      return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT,
                      "%s: a label map has label values, not segment names: give %s as a number (--map %s=N)", path,
                      kStructureNames[s], kStructureNames[s]);
    for (int t = 0; t < s; ++t)
      if (map->label[t] == map->label[s])
        return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "%s: %s and %s are both label %d", path, kStructureNames[t],
                        kStructureNames[s], map->label[s]);
  }
  AvmVolume* vol = NULL;
  AvmStatus st = avm_volume_read(ctx, path, &vol);
  if (st != AVM_OK) return st;
  int32_t dims[3];
  double spacing[3], origin[3], direction[9];
  avm_volume_dims(vol, dims);
  avm_volume_spacing(vol, spacing);
  avm_volume_origin(vol, origin);
  avm_volume_direction(vol, direction);
  AvmSegmentation* seg = avm_seg_alloc(ctx, path, dims, spacing, origin, direction);
  if (!seg) {
    avm_volume_destroy(vol);
    return avm_context_status(ctx);
  }
  const float* v = avm_volume_voxels_const(vol);
  size_t n = (size_t)dims[0] * (size_t)dims[1] * (size_t)dims[2];
  for (size_t i = 0; i < n; ++i) {
    float x = v[i];
    if (!(x >= 0.5f && x < 2e6f)) continue;
    int32_t label = (int32_t)lrintf(x);
    for (int s = 0; s < AVM_SEG_STRUCTURE_COUNT; ++s)
      if (label == map->label[s]) {
        seg->mask[s][i] = 1;
        seg->count[s]++;
      }
  }
  avm_volume_destroy(vol);
  for (int s = 0; s < AVM_SEG_STRUCTURE_COUNT; ++s) {
    snprintf(seg->source[s], sizeof seg->source[s], "label %d", map->label[s]);
    if (seg->count[s] == 0) {
      avm_segmentation_destroy(seg);
      return avm_fail(ctx, AVM_ERR_FORMAT, "%s: no voxel has label %d (%s); give the labels with --map %s=N,...",
                      path, map->label[s], kStructureNames[s], kStructureNames[s]);
    }
  }
  *out = seg;
  return AVM_OK;
}

AvmStatus avm_segmentation_read(AvmContext* ctx, const char* path, const AvmSegMap* map, AvmSegmentation** out) {
  if (!path || !out) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "segmentation: NULL argument");
  *out = NULL;
  AvmSegMap defaults;
  avm_seg_map_default(&defaults);
  if (!map) map = &defaults;
  if (avm_path_has_suffix(path, ".seg.nrrd")) return avm_seg_nrrd_read(ctx, path, map, out);
  return read_label_map(ctx, path, map, out);
}
