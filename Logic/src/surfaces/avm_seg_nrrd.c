/* 3D Slicer segmentations (.seg.nrrd): a NRRD volume whose header names the segments in
 * key:=value fields (Segment{N}_ID, _Name, _LabelValue, _Layer). Slicer stores segments
 * that never overlap in one 3D layer of label values, and overlapping ones in several layers
 * (a 4D NRRD whose first axis, of kind "list", is the layer). The volume readers take a
 * scalar 3D volume only, and VTK 9.1 reads no 4D NRRD, so this file reads the header and
 * the raw or gzip data itself (zlib), every size checked before anything is allocated. */
#define _POSIX_C_SOURCE 200809L /* strcasecmp */
#include "avm_surfaces_internal.h"

#include <ctype.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include <zlib.h>

#define MAX_SEGMENTS 256
#define MAX_HEADER_BYTES (1u << 20)

typedef struct SegInfo {
  char id[64], name[64];
  long label, layer;
  int present;
} SegInfo;

typedef struct NrrdInfo {
  int dimension;
  long long sizes[4];
  int n_sizes;
  char type[32], encoding[16], endian[16], space[64];
  int has_directions, n_directions;
  double directions[4][3];
  int direction_none[4];
  int has_origin;
  double origin[3];
  SegInfo seg[MAX_SEGMENTS];
} NrrdInfo;

static void trim(char* s) {
  size_t n = strlen(s);
  while (n && isspace((unsigned char)s[n - 1])) s[--n] = '\0';
  size_t lead = 0;
  while (s[lead] && isspace((unsigned char)s[lead])) ++lead;
  if (lead) memmove(s, s + lead, strlen(s + lead) + 1);
}

static AvmStatus parse_directions(AvmContext* ctx, const char* path, const char* v, NrrdInfo* h) {
  const char* p = v;
  h->has_directions = 1;
  while (*p) {
    while (*p == ' ' || *p == '\t') ++p;
    if (!*p) break;
    if (h->n_directions >= 4) return avm_fail(ctx, AVM_ERR_FORMAT, "%s: more than 4 space directions", path);
    int a = h->n_directions++;
    if (strncmp(p, "none", 4) == 0) {
      h->direction_none[a] = 1;
      p += 4;
      continue;
    }
    double x, y, z;
    int used = 0;
    if (sscanf(p, " (%lf ,%lf ,%lf )%n", &x, &y, &z, &used) != 3 || used == 0 || !isfinite(x) || !isfinite(y) ||
        !isfinite(z))
      return avm_fail(ctx, AVM_ERR_FORMAT, "%s: space direction %d is not '(x,y,z)'", path, a);
    h->directions[a][0] = x;
    h->directions[a][1] = y;
    h->directions[a][2] = z;
    p += used;
  }
  return AVM_OK;
}

/* Segment{N}_Field:=value */
static AvmStatus apply_segment_field(AvmContext* ctx, const char* path, const char* key, const char* value, NrrdInfo* h) {
  char* end = NULL;
  long n = strtol(key + 7, &end, 10);
  if (end == key + 7 || *end != '_') return AVM_OK; /* not a per-segment field */
  if (n < 0 || n >= MAX_SEGMENTS)
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: segment number %ld in '%s' is out of range (0..%d)", path, n, key,
                    MAX_SEGMENTS - 1);
  SegInfo* s = &h->seg[n];
  const char* field = end + 1;
  if (!s->present) {
    s->present = 1;
    s->label = 1;
    s->layer = 0;
  }
  if (strcmp(field, "ID") == 0) snprintf(s->id, sizeof s->id, "%s", value);
  else if (strcmp(field, "Name") == 0) snprintf(s->name, sizeof s->name, "%s", value);
  else if (strcmp(field, "LabelValue") == 0 || strcmp(field, "Layer") == 0) {
    char* stop = NULL;
    long v = strtol(value, &stop, 10);
    if (stop == value || *stop || v < 0 || v > 1000000)
      return avm_fail(ctx, AVM_ERR_FORMAT, "%s: %s '%s' is not a whole number 0..1000000", path, key, value);
    if (field[0] == 'L' && field[1] == 'a' && field[2] == 'b') s->label = v;
    else s->layer = v;
  }
  return AVM_OK;
}

static AvmStatus parse_header(AvmContext* ctx, const char* path, const char* text, size_t size, size_t* data_offset,
                              NrrdInfo* h) {
  if (size < 4 || strncmp(text, "NRRD", 4) != 0)
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: not a NRRD file (it does not start with \"NRRD\")", path);
  size_t p = 0, line_no = 0;
  int ended = 0;
  while (p < size && p < MAX_HEADER_BYTES) {
    size_t e = p;
    while (e < size && text[e] != '\n') ++e;
    if (e >= size) break;
    ++line_no;
    char line[4096];
    size_t len = e - p;
    if (len && text[e - 1] == '\r') --len;
    if (len >= sizeof line) return avm_fail(ctx, AVM_ERR_FORMAT, "%s: header line %zu is too long", path, line_no);
    memcpy(line, text + p, len);
    line[len] = '\0';
    p = e + 1;
    if (len == 0) {
      ended = 1;
      break;
    }
    for (size_t i = 0; i < len; ++i)
      if ((unsigned char)line[i] < 0x20 && line[i] != '\t')
        return avm_fail(ctx, AVM_ERR_FORMAT, "%s: header line %zu holds a binary byte", path, line_no);
    if (line_no == 1 || line[0] == '#') continue;
    char* kv = strstr(line, ":=");
    char* colon = strstr(line, ": ");
    if (kv && (!colon || kv < colon)) {
      *kv = '\0';
      char* value = kv + 2;
      trim(line);
      trim(value);
      if (strncmp(line, "Segment", 7) == 0) {
        AvmStatus st = apply_segment_field(ctx, path, line, value, h);
        if (st != AVM_OK) return st;
      }
      continue;
    }
    if (!colon) return avm_fail(ctx, AVM_ERR_FORMAT, "%s: header line %zu '%.40s' is not 'field: value'", path, line_no, line);
    *colon = '\0';
    char* value = colon + 2;
    trim(line);
    trim(value);
    if (strcmp(line, "dimension") == 0) h->dimension = atoi(value);
    else if (strcmp(line, "sizes") == 0) {
      char* q = value;
      h->n_sizes = 0;
      while (*q && h->n_sizes < 5) {
        char* stop = NULL;
        long long v = strtoll(q, &stop, 10);
        if (stop == q) break;
        if (h->n_sizes == 4) return avm_fail(ctx, AVM_ERR_FORMAT, "%s: more than 4 sizes", path);
        h->sizes[h->n_sizes++] = v;
        q = stop;
      }
    } else if (strcmp(line, "type") == 0) snprintf(h->type, sizeof h->type, "%s", value);
    else if (strcmp(line, "encoding") == 0) snprintf(h->encoding, sizeof h->encoding, "%s", value);
    else if (strcmp(line, "endian") == 0) snprintf(h->endian, sizeof h->endian, "%s", value);
    else if (strcmp(line, "space") == 0) snprintf(h->space, sizeof h->space, "%s", value);
    else if (strcmp(line, "space directions") == 0) {
      AvmStatus st = parse_directions(ctx, path, value, h);
      if (st != AVM_OK) return st;
    } else if (strcmp(line, "space origin") == 0) {
      if (sscanf(value, " (%lf ,%lf ,%lf )", &h->origin[0], &h->origin[1], &h->origin[2]) != 3 ||
          !avm_all_finite(h->origin, 3))
        return avm_fail(ctx, AVM_ERR_FORMAT, "%s: space origin is not '(x,y,z)'", path);
      h->has_origin = 1;
    } else if (strcmp(line, "data file") == 0 || strcmp(line, "datafile") == 0)
      return avm_fail(ctx, AVM_ERR_FORMAT, "%s: a detached .seg.nrrd (data file: %s) is not supported; save it from Slicer as one file", path, value);
  }
  if (!ended) return avm_fail(ctx, AVM_ERR_FORMAT, "%s: the NRRD header has no blank line before its data", path);
  *data_offset = p;
  return AVM_OK;
}

static int type_size(const char* t, int* is_signed) {
  static const struct {
    const char* name;
    int size, sign;
  } k[] = {{"uchar", 1, 0}, {"unsigned char", 1, 0}, {"uint8", 1, 0}, {"uint8_t", 1, 0},
           {"char", 1, 1}, {"signed char", 1, 1}, {"int8", 1, 1}, {"int8_t", 1, 1},
           {"short", 2, 1}, {"short int", 2, 1}, {"signed short", 2, 1}, {"int16", 2, 1}, {"int16_t", 2, 1},
           {"ushort", 2, 0}, {"unsigned short", 2, 0}, {"uint16", 2, 0}, {"uint16_t", 2, 0},
           {"int", 4, 1}, {"signed int", 4, 1}, {"int32", 4, 1}, {"int32_t", 4, 1},
           {"uint", 4, 0}, {"unsigned int", 4, 0}, {"uint32", 4, 0}, {"uint32_t", 4, 0}};
  for (size_t i = 0; i < sizeof k / sizeof k[0]; ++i)
    if (strcmp(t, k[i].name) == 0) {
      *is_signed = k[i].sign;
      return k[i].size;
    }
  return 0;
}

static long value_at(const unsigned char* data, size_t index, int size, int is_signed, int big) {
  const unsigned char* b = data + index * (size_t)size;
  unsigned long u = 0;
  for (int i = 0; i < size; ++i) u |= (unsigned long)b[big ? size - 1 - i : i] << (8 * i);
  if (is_signed && size < 8 && (u >> (8 * size - 1)) & 1u) return (long)u - (long)(1ul << (8 * size));
  return (long)u;
}

static AvmStatus inflate_all(AvmContext* ctx, const char* path, const unsigned char* in, size_t n_in, unsigned char* out,
                             size_t n_out) {
  z_stream z;
  memset(&z, 0, sizeof z);
  if (inflateInit2(&z, 16 + MAX_WBITS) != Z_OK)
    return avm_fail(ctx, AVM_ERR_NO_MEMORY, "%s: cannot start gzip decompression", path);
  z.next_in = (Bytef*)in;
  z.avail_in = (uInt)(n_in > 0xffffffffu ? 0xffffffffu : n_in);
  z.next_out = out;
  z.avail_out = (uInt)n_out;
  int rc = inflate(&z, Z_FINISH);
  size_t got = n_out - z.avail_out;
  inflateEnd(&z);
  if (rc != Z_STREAM_END || got != n_out)
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: the gzip voxel data is %s (%zu of %zu bytes)", path,
                    rc == Z_STREAM_END ? "short" : (rc == Z_BUF_ERROR ? "truncated or longer than the sizes say" : "corrupt"),
                    got, n_out);
  return AVM_OK;
}

static int name_has(const char* name, const char* word) {
  char low[64];
  size_t i = 0;
  for (; name[i] && i + 1 < sizeof low; ++i) low[i] = (char)tolower((unsigned char)name[i]);
  low[i] = '\0';
  return strstr(low, word) != NULL;
}

static int first_number(const char* name, long* v) {
  for (const char* p = name; *p; ++p)
    if (isdigit((unsigned char)*p)) {
      *v = strtol(p, NULL, 10);
      return 1;
    }
  return 0;
}

/* Which segment each structure is: the map's names/IDs/numbers, or matched by name. */
static AvmStatus match_segments(AvmContext* ctx, const char* path, const NrrdInfo* h, const AvmSegMap* map, int chosen[4]) {
  for (int s = 0; s < AVM_SEG_STRUCTURE_COUNT; ++s) {
    chosen[s] = -1;
    const char* want = map->segment[s];
    if (!want[0]) continue;
    char* stop = NULL;
    long n = strtol(want, &stop, 10);
    for (int k = 0; k < MAX_SEGMENTS; ++k) {
      if (!h->seg[k].present) continue;
      if ((*stop == '\0' && n == k) || strcasecmp(want, h->seg[k].name) == 0 || strcasecmp(want, h->seg[k].id) == 0) {
        chosen[s] = k;
        break;
      }
    }
    if (chosen[s] < 0)
      return avm_fail(ctx, AVM_ERR_FORMAT, "%s: no segment named '%s' (asked for %s)", path, want,
                      avm_seg_structure_name(s));
  }
  int walls[MAX_SEGMENTS], n_walls = 0, leaflets[MAX_SEGMENTS], n_leaflets = 0;
  for (int k = 0; k < MAX_SEGMENTS; ++k) {
    if (!h->seg[k].present) continue;
    const char* nm = h->seg[k].name[0] ? h->seg[k].name : h->seg[k].id;
    int is_leaflet = name_has(nm, "leaflet") || name_has(nm, "cusp");
    if (is_leaflet) leaflets[n_leaflets++] = k;
    else if (name_has(nm, "wall") || name_has(nm, "root") || name_has(nm, "aorta") || name_has(nm, "aortic"))
      walls[n_walls++] = k;
  }
  if (chosen[0] < 0) {
    if (n_walls != 1)
      return avm_fail(ctx, AVM_ERR_FORMAT,
                      "%s: %s segment named wall/root/aorta; name it so or choose it with --map wall=NAME", path,
                      n_walls ? "more than one" : "no");
    chosen[0] = walls[0];
  }
  int need = 0;
  for (int s = 1; s < 4; ++s) need += chosen[s] < 0;
  if (need) {
    if (n_leaflets != 3)
      return avm_fail(ctx, AVM_ERR_FORMAT,
                      "%s: %d segments named leaflet/cusp (3 expected); choose them with --map leaflet0=NAME,...", path,
                      n_leaflets);
    long num[3];
    int numbered = 1;
    for (int i = 0; i < 3; ++i) {
      const char* nm = h->seg[leaflets[i]].name[0] ? h->seg[leaflets[i]].name : h->seg[leaflets[i]].id;
      numbered &= first_number(nm, &num[i]);
    }
    if (numbered && num[0] != num[1] && num[1] != num[2] && num[0] != num[2]) /* order by the number in the name */
      for (int i = 0; i < 3; ++i)
        for (int j = i + 1; j < 3; ++j)
          if (num[j] < num[i]) {
            long t = num[i];
            num[i] = num[j];
            num[j] = t;
            int u = leaflets[i];
            leaflets[i] = leaflets[j];
            leaflets[j] = u;
          }
    for (int s = 1; s < 4; ++s)
      if (chosen[s] < 0) chosen[s] = leaflets[s - 1];
  }
  for (int s = 0; s < 4; ++s)
    for (int t = 0; t < s; ++t)
      if (chosen[s] == chosen[t])
        return avm_fail(ctx, AVM_ERR_FORMAT, "%s: segment %d is chosen for both %s and %s", path, chosen[s],
                        avm_seg_structure_name(t), avm_seg_structure_name(s));
  return AVM_OK;
}

static AvmStatus check_geometry(AvmContext* ctx, const char* path, const NrrdInfo* h, int* layered, int32_t dims[3],
                                double spacing[3], double origin[3], double direction[9]) {
  if (h->dimension != 3 && h->dimension != 4)
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: dimension %d (a segmentation is 3D, or 4D with layers)", path, h->dimension);
  if (h->n_sizes != h->dimension)
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: %d sizes for dimension %d", path, h->n_sizes, h->dimension);
  *layered = h->dimension == 4;
  int first = *layered ? 1 : 0;
  if (!h->has_directions || h->n_directions != h->dimension || (*layered && !h->direction_none[0]))
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: space directions must give one vector per spatial axis%s", path,
                    *layered ? " and 'none' for the layer axis" : "");
  double sx = 1, sy = 1;
  if (!h->space[0] || strcmp(h->space, "left-posterior-superior") == 0 || strcmp(h->space, "LPS") == 0) {
  } else if (strcmp(h->space, "right-anterior-superior") == 0 || strcmp(h->space, "RAS") == 0) {
    sx = sy = -1;
  } else
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: unsupported space '%s' (expected LPS or RAS)", path, h->space);
  for (int a = 0; a < 3; ++a) {
    long long n = h->sizes[first + a];
    if (n < 1 || n > 4096) return avm_fail(ctx, AVM_ERR_FORMAT, "%s: size %lld of axis %d is out of 1..4096", path, n, first + a);
    dims[a] = (int32_t)n;
    const double* d = h->directions[first + a];
    if (h->direction_none[first + a]) return avm_fail(ctx, AVM_ERR_FORMAT, "%s: spatial axis %d has no direction", path, first + a);
    double len = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    if (!(len > 1e-6 && len < 1e4)) return avm_fail(ctx, AVM_ERR_FORMAT, "%s: space direction %d has length %g", path, first + a, len);
    spacing[a] = len;
    direction[0 + a] = sx * d[0] / len;
    direction[3 + a] = sy * d[1] / len;
    direction[6 + a] = d[2] / len;
  }
  double det = direction[0] * (direction[4] * direction[8] - direction[5] * direction[7]) -
               direction[1] * (direction[3] * direction[8] - direction[5] * direction[6]) +
               direction[2] * (direction[3] * direction[7] - direction[4] * direction[6]);
  if (!(fabs(det) > 1e-6)) return avm_fail(ctx, AVM_ERR_FORMAT, "%s: the space directions are degenerate", path);
  origin[0] = h->has_origin ? sx * h->origin[0] : 0;
  origin[1] = h->has_origin ? sy * h->origin[1] : 0;
  origin[2] = h->has_origin ? h->origin[2] : 0;
  if (*layered && (h->sizes[0] < 1 || h->sizes[0] > 64))
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: %lld layers (1..64 expected)", path, h->sizes[0]);
  return AVM_OK;
}

AvmStatus avm_seg_nrrd_read(AvmContext* ctx, const char* path, const AvmSegMap* map, AvmSegmentation** out) {
  char* text = NULL;
  size_t size = 0;
  AvmLimits lim = avm_context_limits(ctx);
  size_t cap = (size_t)lim.max_image_voxels * 64u + MAX_HEADER_BYTES;
  AvmStatus st = avm_read_file(ctx, path, cap, &text, &size);
  if (st != AVM_OK) return st;
  NrrdInfo* h = (NrrdInfo*)calloc(1, sizeof *h);
  unsigned char* raw = NULL;
  AvmSegmentation* seg = NULL;
  if (!h) {
    free(text);
    return avm_fail(ctx, AVM_ERR_NO_MEMORY, "%s: out of memory", path);
  }
  size_t offset = 0;
  int layered = 0, chosen[4], is_signed = 0, tsize = 0;
  int32_t dims[3];
  double spacing[3], origin[3], direction[9];
  if ((st = parse_header(ctx, path, text, size, &offset, h)) != AVM_OK) goto done;
  if ((st = check_geometry(ctx, path, h, &layered, dims, spacing, origin, direction)) != AVM_OK) goto done;
  if (!(tsize = type_size(h->type, &is_signed))) {
    st = avm_fail(ctx, AVM_ERR_FORMAT, "%s: voxel type '%s' is not an integer type", path, h->type);
    goto done;
  }
  {
    int big = strcmp(h->endian, "big") == 0;
    size_t layers = layered ? (size_t)h->sizes[0] : 1u;
    size_t n = (size_t)dims[0] * (size_t)dims[1] * (size_t)dims[2];
    if ((unsigned long long)n > (unsigned long long)lim.max_image_voxels) {
      st = avm_fail(ctx, AVM_ERR_LIMIT, "%s: %zu voxels exceed the limit of %llu", path, n,
                    (unsigned long long)lim.max_image_voxels);
      goto done;
    }
    size_t bytes = n * layers * (size_t)tsize;
    const unsigned char* data = (const unsigned char*)text + offset;
    size_t have = size - offset;
    if (strcmp(h->encoding, "gzip") == 0 || strcmp(h->encoding, "gz") == 0) {
      if (!(raw = (unsigned char*)malloc(bytes ? bytes : 1))) {
        st = avm_fail(ctx, AVM_ERR_NO_MEMORY, "%s: out of memory for %zu bytes", path, bytes);
        goto done;
      }
      if ((st = inflate_all(ctx, path, data, have, raw, bytes)) != AVM_OK) goto done;
      data = raw;
    } else if (strcmp(h->encoding, "raw") == 0) {
      if (have < bytes) {
        st = avm_fail(ctx, AVM_ERR_FORMAT, "%s: the header promises %zu bytes of voxel data but the file holds %zu: it is truncated",
                      path, bytes, have);
        goto done;
      }
    } else {
      st = avm_fail(ctx, AVM_ERR_FORMAT, "%s: encoding '%s' is not supported (raw or gzip)", path, h->encoding);
      goto done;
    }
    if ((st = match_segments(ctx, path, h, map, chosen)) != AVM_OK) goto done;
    for (int s = 0; s < 4; ++s)
      if ((size_t)h->seg[chosen[s]].layer >= layers) {
        st = avm_fail(ctx, AVM_ERR_FORMAT, "%s: segment %d ('%s') is on layer %ld but the file has %zu", path, chosen[s],
                      h->seg[chosen[s]].name, h->seg[chosen[s]].layer, layers);
        goto done;
      }
    if (!(seg = avm_seg_alloc(ctx, path, dims, spacing, origin, direction))) {
      st = avm_context_status(ctx);
      goto done;
    }
    for (int s = 0; s < 4; ++s) {
      const SegInfo* si = &h->seg[chosen[s]];
      size_t layer = (size_t)si->layer;
      for (size_t v = 0; v < n; ++v)
        if (value_at(data, v * layers + layer, tsize, is_signed, big) == si->label) {
          seg->mask[s][v] = 1;
          seg->count[s]++;
        }
      snprintf(seg->source[s], sizeof seg->source[s], "segment '%s' (Segment%d, layer %ld, label %ld)", si->name,
               chosen[s], si->layer, si->label);
      if (!seg->count[s]) {
        st = avm_fail(ctx, AVM_ERR_FORMAT, "%s: segment '%s' (Segment%d, for %s) is empty", path, si->name, chosen[s],
                      avm_seg_structure_name(s));
        goto done;
      }
    }
  }
done:
  if (st != AVM_OK) {
    avm_segmentation_destroy(seg);
    seg = NULL;
  }
  *out = seg;
  free(raw);
  free(h);
  free(text);
  return st;
}
