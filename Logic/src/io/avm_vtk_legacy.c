/* The library's own legacy VTK (.vtk) reader: see avm_vtk_legacy.h for why it exists.
 *
 * Grammar read (the subset of vtkDataReader 9.1's that holds a POLYDATA or an
 * UNSTRUCTURED_GRID; keywords are whole words, case-insensitive, where VTK matches prefixes):
 *   # vtk DataFile Version <major>.<minor>      first line
 *   <title>                                      second line, any bytes
 *   ASCII | BINARY
 *   DATASET POLYDATA | UNSTRUCTURED_GRID
 *   sections, each at most once, in any order:
 *     FIELD <name> <n>  then n x (<array> <components> <tuples> <type> <values> | NULL_ARRAY)
 *     POINTS <n> <numeric type> <3n values>
 *     VERTICES | LINES | POLYGONS | TRIANGLE_STRIPS (polydata), CELLS (grid):
 *       version < 5: <cells> <size> then <size> int32 values, per cell <count> <ids...>
 *       version 5:   <offsets> <ids> OFFSETS <int type> <values> CONNECTIVITY <int type> <values>
 *     CELL_TYPES <n> <n int32 values> (grid)
 *   then POINT_DATA <points> / CELL_DATA <cells> blocks (each once) of attributes:
 *     SCALARS <name> <type> [<components 1..4>] LOOKUP_TABLE <table> <values>
 *     COLOR_SCALARS <name> <1..4> (ASCII floats, BINARY unsigned char)
 *     LOOKUP_TABLE <name> <size> (4 x size: ASCII floats, BINARY unsigned char)
 *     VECTORS | NORMALS <name> <type>; TEXTURE_COORDINATES <name> <1..3> <type>;
 *     TENSORS | TENSORS6 <name> <type>; GLOBAL_IDS | PEDIGREE_IDS | EDGE_FLAGS <name> <type>;
 *     FIELD <name> <n> (arrays of as many tuples as the block has)
 *   Any array may be followed by a METADATA block (up to a blank line), which is skipped.
 * BINARY values are big-endian (vtkIdType 4 bytes, long 8, bit arrays packed, strings with
 * VTK's length prefix); the data start on the line after their header. Every count is checked
 * against the AvmLimits and against the bytes left in the file before anything is allocated
 * (an ASCII value takes at least two bytes), every cell id against the points, every cell
 * type against its point count, every attribute's tuple count against its block.
 *
 * One file on purpose (about 950 lines): it is one recursive-descent parser, read top to bottom
 * as the grammar above (tokens and values, cells, attributes, the file), whose every step
 * shares the private cursor and error state (Parser), which a split would have to publish in a
 * header for the sole use of the other half. */
#include "avm_vtk_legacy.h"

#include <ctype.h>
#include <errno.h>
#include <float.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct TypeInfo {
  const char* name;
  AvmLegacyType type;
  unsigned size; /* bytes per value in BINARY files (0: bit or string) */
  char kind;     /* 'i' signed, 'u' unsigned, 'r' real, 'b' bit, 's' string */
} TypeInfo;

static const TypeInfo kTypes[] = {
    {"bit", AVM_LEGACY_BIT, 0, 'b'},
    {"char", AVM_LEGACY_CHAR, 1, 'i'},
    {"signed_char", AVM_LEGACY_SIGNED_CHAR, 1, 'i'},
    {"unsigned_char", AVM_LEGACY_UNSIGNED_CHAR, 1, 'u'},
    {"short", AVM_LEGACY_SHORT, 2, 'i'},
    {"unsigned_short", AVM_LEGACY_UNSIGNED_SHORT, 2, 'u'},
    {"int", AVM_LEGACY_INT, 4, 'i'},
    {"unsigned_int", AVM_LEGACY_UNSIGNED_INT, 4, 'u'},
    {"long", AVM_LEGACY_LONG, 8, 'i'},
    {"unsigned_long", AVM_LEGACY_UNSIGNED_LONG, 8, 'u'},
    {"vtktypeint64", AVM_LEGACY_INT64, 8, 'i'},
    {"vtktypeuint64", AVM_LEGACY_UINT64, 8, 'u'},
    {"float", AVM_LEGACY_FLOAT, 4, 'r'},
    {"double", AVM_LEGACY_DOUBLE, 8, 'r'},
    {"vtkidtype", AVM_LEGACY_ID_TYPE, 4, 'i'}, /* written as 32-bit int by vtkDataWriter */
    {"string", AVM_LEGACY_STRING, 0, 's'},
    {"utf8_string", AVM_LEGACY_STRING, 0, 's'},
};

static const TypeInfo* find_type(const char* lower) {
  for (size_t i = 0; i < sizeof kTypes / sizeof kTypes[0]; ++i)
    if (strcmp(kTypes[i].name, lower) == 0) return &kTypes[i];
  return NULL;
}

typedef struct Parser {
  AvmContext* ctx;
  const char* path;
  const unsigned char* b;
  size_t n, pos;
  int binary, major;
  AvmLimits lim;
  uint64_t cap;      /* values one array may hold */
  char tok[256];     /* the last token, as read */
  char low[256];     /* the same, lower case */
  char shown[48];    /* the same, printable, for messages */
  size_t tok_at;     /* its offset */
} Parser;

static size_t line_of(const Parser* p, size_t at) {
  size_t line = 1;
  if (at > p->n) at = p->n;
  for (size_t i = 0; i < at; ++i) line += p->b[i] == '\n';
  return line;
}

static AvmStatus fail_at(Parser* p, size_t at, AvmStatus status, const char* fmt, ...) {
  char msg[768];
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(msg, sizeof msg, fmt, ap);
  va_end(ap);
  return avm_fail(p->ctx, status, "%s: line %zu: %s", p->path, line_of(p, at), msg);
}

static AvmStatus fail_limit(Parser* p, const char* what, unsigned long long values) {
  return fail_at(p, p->tok_at, AVM_ERR_LIMIT,
                 "%s declares %llu values, more than the %llu that the limits allow (3 per point of max_mesh_points "
                 "%llu, 9 per cell of max_mesh_cells %llu; raise AvmLimits.max_mesh_points / max_mesh_cells)",
                 what, values, (unsigned long long)p->cap, (unsigned long long)p->lim.max_mesh_points,
                 (unsigned long long)p->lim.max_mesh_cells);
}

static int starts_with_ci(const unsigned char* s, size_t len, const char* word) {
  size_t n = strlen(word);
  if (len < n) return 0;
  for (size_t i = 0; i < n; ++i)
    if (tolower(s[i]) != word[i]) return 0;
  return 1;
}

static int is_space(unsigned char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\v' || c == '\f'; }

static void skip_space(Parser* p) {
  while (p->pos < p->n && is_space(p->b[p->pos])) ++p->pos;
}

/* 1: a token was read into tok / low / shown; 0: end of file. Fails (-1) on a word longer
 * than 255 characters (VTK reads at most 255). */
static int next_token(Parser* p, AvmStatus* st) {
  skip_space(p);
  if (p->pos >= p->n) return 0;
  size_t s = p->pos;
  while (p->pos < p->n && !is_space(p->b[p->pos])) ++p->pos;
  size_t len = p->pos - s;
  p->tok_at = s;
  if (len > 255) {
    *st = fail_at(p, s, AVM_ERR_FORMAT, "a word of %zu characters (at most 255)", len);
    return -1;
  }
  memcpy(p->tok, p->b + s, len);
  p->tok[len] = '\0';
  size_t k = 0;
  for (size_t i = 0; i <= len; ++i) {
    unsigned char c = (unsigned char)p->tok[i];
    p->low[i] = (char)tolower(c);
    if (i < len && k + 1 < sizeof p->shown) p->shown[k++] = (c < 0x20 || c >= 0x7f) ? '?' : (char)c;
  }
  p->shown[k] = '\0';
  return 1;
}

/* A token that must be there: `what` names it in the message when the file ends first. */
static AvmStatus need_token(Parser* p, const char* what) {
  AvmStatus st = AVM_OK;
  int r = next_token(p, &st);
  if (r < 0) return st;
  if (r == 0) return fail_at(p, p->n, AVM_ERR_FORMAT, "the file ends where %s was expected", what);
  return AVM_OK;
}

static int parse_count(const char* s, unsigned long long* v) {
  if (!isdigit((unsigned char)s[0])) return 0;
  char* end = NULL;
  errno = 0;
  *v = strtoull(s, &end, 10);
  return !errno && end && *end == '\0';
}

static AvmStatus need_count(Parser* p, const char* what, unsigned long long* v) {
  AvmStatus st = need_token(p, what);
  if (st != AVM_OK) return st;
  if (!parse_count(p->tok, v))
    return fail_at(p, p->tok_at, AVM_ERR_FORMAT, "%s must be a whole number, found '%s'", what, p->shown);
  return AVM_OK;
}

static int parse_int(const char* s, long long* v) {
  const char* d = s + (s[0] == '-' || s[0] == '+');
  if (!isdigit((unsigned char)d[0])) return 0;
  char* end = NULL;
  errno = 0;
  *v = strtoll(s, &end, 10);
  return !errno && end && *end == '\0';
}

static int parse_real(const char* s, double* v) {
  for (const char* c = s; *c; ++c)
    if (!isdigit((unsigned char)*c) && *c != '+' && *c != '-' && *c != '.' && *c != 'e' && *c != 'E') return 0;
  if (!*s) return 0;
  char* end = NULL;
  errno = 0;
  *v = strtod(s, &end);
  return end && *end == '\0' && end != s && isfinite(*v) && errno != ERANGE;
}

/* The rest of the header line must be blank: BINARY data start on the next line. */
static AvmStatus binary_start(Parser* p, const char* what) {
  while (p->pos < p->n && (p->b[p->pos] == ' ' || p->b[p->pos] == '\t' || p->b[p->pos] == '\r')) ++p->pos;
  if (p->pos < p->n && p->b[p->pos] == '\n') {
    ++p->pos;
    return AVM_OK;
  }
  return fail_at(p, p->pos, AVM_ERR_FORMAT, "the binary data of %s must start on the line after its header", what);
}

static uint64_t get_be(const unsigned char* q, unsigned size) {
  uint64_t v = 0;
  for (unsigned i = 0; i < size; ++i) v = (v << 8) | q[i];
  return v;
}

/* Refuses `count` values the file cannot hold, before anything is allocated. */
static AvmStatus check_room(Parser* p, const char* what, const TypeInfo* t, unsigned long long count) {
  if (count > p->cap) return fail_limit(p, what, count);
  unsigned long long left = p->pos < p->n ? p->n - p->pos : 0, need;
  if (t->kind == 's') need = count ? count - 1 : 0;  /* a newline or a length byte each */
  else if (p->binary) need = t->kind == 'b' ? (count + 7) / 8 : count * t->size;
  else need = count ? 2 * count - 1 : 0;             /* a digit and a separator each */
  if (need > left)
    return fail_at(p, p->tok_at, AVM_ERR_FORMAT,
                   "%s declares %llu values, which need at least %llu bytes, but the file holds %llu after its "
                   "header: truncated",
                   what, count, need, left);
  return AVM_OK;
}

/* count numbers of type t into out (already sized). */
static AvmStatus read_numbers(Parser* p, const char* what, const TypeInfo* t, unsigned long long count, double* out) {
  if (count == 0) return AVM_OK;
  if (p->binary) {
    AvmStatus st = binary_start(p, what);
    if (st != AVM_OK) return st;
    unsigned long long bytes = t->kind == 'b' ? (count + 7) / 8 : count * t->size;
    if (bytes > p->n - p->pos)
      return fail_at(p, p->pos, AVM_ERR_FORMAT, "%s needs %llu bytes of binary data but the file holds %llu: truncated",
                     what, bytes, (unsigned long long)(p->n - p->pos));
    const unsigned char* q = p->b + p->pos;
    for (unsigned long long i = 0; i < count; ++i) {
      if (t->kind == 'b') {
        out[i] = (q[i / 8] & (0x80u >> (i % 8))) ? 1.0 : 0.0;
        continue;
      }
      uint64_t w = get_be(q + i * t->size, t->size);
      switch (t->kind) {
        case 'i': {
          int64_t s = t->size == 8 ? (int64_t)w : (int64_t)(w ^ (1ull << (8 * t->size - 1))) - (int64_t)(1ull << (8 * t->size - 1));
          out[i] = (double)s;
          break;
        }
        case 'u': out[i] = (double)w; break;
        default:
          if (t->size == 4) {
            uint32_t u = (uint32_t)w;
            float f;
            memcpy(&f, &u, 4);
            out[i] = (double)f;
          } else {
            double d;
            memcpy(&d, &w, 8);
            out[i] = d;
          }
      }
    }
    p->pos += (size_t)bytes;
    return AVM_OK;
  }
  for (unsigned long long i = 0; i < count; ++i) {
    AvmStatus st = AVM_OK;
    int r = next_token(p, &st);
    if (r < 0) return st;
    if (r == 0)
      return fail_at(p, p->n, AVM_ERR_FORMAT, "the file ends after %llu of the %llu values of %s: truncated", i, count,
                     what);
    int ok = 0;
    if (t->kind == 'r') {
      ok = parse_real(p->tok, &out[i]) && (t->size == 8 || fabs(out[i]) <= FLT_MAX);
    } else if (t->kind == 'u') {
      unsigned long long v = 0;
      uint64_t max = t->size == 8 ? UINT64_MAX : (1ull << (8 * t->size)) - 1;
      ok = parse_count(p->tok, &v) && v <= max;
      out[i] = (double)v;
    } else {
      long long v = 0;
      unsigned size = t->kind == 'b' ? 8 : t->size;
      long long lo = size == 8 ? INT64_MIN : -(1ll << (8 * size - 1)), hi = size == 8 ? INT64_MAX : (1ll << (8 * size - 1)) - 1;
      ok = parse_int(p->tok, &v) && v >= lo && v <= hi;
      out[i] = t->kind == 'b' ? (v != 0) : (double)v;
    }
    if (!ok)
      return fail_at(p, p->tok_at, AVM_ERR_FORMAT, "value %llu of the %llu of %s ('%s') is not a%s %s", i + 1, count,
                     what, p->shown, t->kind == 'i' || t->kind == 'u' ? "n" : "", t->name);
  }
  return AVM_OK;
}

/* %XX escapes as vtkDataReader::DecodeString (a '%' without two hex digits stays). */
static void decode_name(const unsigned char* s, size_t len, char* out, size_t cap) {
  size_t k = 0;
  for (size_t i = 0; i < len && k + 1 < cap; ++i) {
    if (s[i] == '%' && i + 2 < len && isxdigit(s[i + 1]) && isxdigit(s[i + 2])) {
      char hex[3] = {(char)s[i + 1], (char)s[i + 2], 0};
      out[k++] = (char)strtol(hex, NULL, 16);
      i += 2;
    } else {
      out[k++] = (char)s[i];
    }
  }
  out[k] = '\0';
}

static AvmStatus read_strings(Parser* p, const char* what, unsigned long long count, char** out) {
  if (p->binary) {
    if (count == 0) return AVM_OK;
    AvmStatus st = binary_start(p, what);
    if (st != AVM_OK) return st;
    for (unsigned long long i = 0; i < count; ++i) {
      size_t left = p->n - p->pos;
      if (left < 1)
        return fail_at(p, p->pos, AVM_ERR_FORMAT, "the file ends after %llu of the %llu strings of %s: truncated", i,
                       count, what);
      unsigned head = p->b[p->pos] >> 6, hb = head == 3 ? 1 : head == 2 ? 2 : head == 1 ? 4 : 8;
      if (left < hb)
        return fail_at(p, p->pos, AVM_ERR_FORMAT, "string %llu of %s: the file ends inside its length", i + 1, what);
      uint64_t len = get_be(p->b + p->pos, hb);
      if (hb < 8) len &= (1ull << (8 * hb - 2)) - 1;
      p->pos += hb;
      if (len > p->n - p->pos)
        return fail_at(p, p->pos, AVM_ERR_FORMAT, "string %llu of %s says %llu bytes but the file holds %llu: truncated",
                       i + 1, what, (unsigned long long)len, (unsigned long long)(p->n - p->pos));
      out[i] = (char*)malloc((size_t)len + 1);
      if (!out[i]) return avm_fail(p->ctx, AVM_ERR_NO_MEMORY, "%s: out of memory reading %s", p->path, what);
      memcpy(out[i], p->b + p->pos, (size_t)len);
      out[i][len] = '\0';
      p->pos += (size_t)len;
    }
    return AVM_OK;
  }
  /* ASCII: the rest of the header line, then one string per line. */
  while (p->pos < p->n && p->b[p->pos] != '\n') ++p->pos;
  if (p->pos < p->n) ++p->pos;
  for (unsigned long long i = 0; i < count; ++i) {
    if (p->pos >= p->n)
      return fail_at(p, p->n, AVM_ERR_FORMAT, "the file ends after %llu of the %llu strings of %s: truncated", i, count,
                     what);
    size_t s = p->pos;
    while (p->pos < p->n && p->b[p->pos] != '\n') ++p->pos;
    size_t len = p->pos - s;
    if (p->pos < p->n) ++p->pos;
    if (len && p->b[s + len - 1] == '\r') --len;
    out[i] = (char*)malloc(len + 1);
    if (!out[i]) return avm_fail(p->ctx, AVM_ERR_NO_MEMORY, "%s: out of memory reading %s", p->path, what);
    decode_name(p->b + s, len, out[i], len + 1);
  }
  return AVM_OK;
}

/* Skips a METADATA block (COMPONENT_NAMES / INFORMATION, up to a blank line) after an array. */
static void skip_metadata(Parser* p, int components) {
  size_t q = p->pos;
  while (q < p->n && is_space(p->b[q])) ++q;
  if (!starts_with_ci(p->b + q, p->n - q, "metadata") || (q + 8 < p->n && !is_space(p->b[q + 8])))
    return;
  p->pos = q;
  int first = 1, names_left = 0;
  while (p->pos < p->n) {
    size_t s = p->pos;
    while (p->pos < p->n && p->b[p->pos] != '\n') ++p->pos;
    size_t len = p->pos - s;
    if (p->pos < p->n) ++p->pos;
    if (len && p->b[s + len - 1] == '\r') --len;
    if (first) {
      first = 0;
      continue;
    }
    if (names_left > 0) {
      --names_left;
      continue;
    }
    if (len == 0) break;
    if (starts_with_ci(p->b + s, len, "component_names")) names_left = components;
  }
}

static AvmLegacyArray* push_array(Parser* p, AvmLegacyArrays* list) {
  if (list->count == list->capacity) {
    size_t cap = list->capacity ? 2 * list->capacity : 8;
    AvmLegacyArray* grown = (AvmLegacyArray*)realloc(list->items, cap * sizeof *grown);
    if (!grown) {
      avm_fail(p->ctx, AVM_ERR_NO_MEMORY, "%s: out of memory", p->path);
      return NULL;
    }
    list->items = grown;
    list->capacity = cap;
  }
  AvmLegacyArray* a = &list->items[list->count++];
  memset(a, 0, sizeof *a);
  return a;
}

static void free_array(AvmLegacyArray* a) {
  if (a->strings) {
    for (uint64_t i = 0; i < a->tuples * (uint64_t)a->components; ++i) free(a->strings[i]);
    free(a->strings);
  }
  free(a->values);
  a->strings = NULL;
  a->values = NULL;
}

/* Reads tuples x comps values of type t into a (then skips a METADATA block, as VTK does). */
static AvmStatus read_array(Parser* p, const char* what, const TypeInfo* t, unsigned long long tuples, int comps,
                            AvmLegacyArray* a) {
  if (comps < 1) return fail_at(p, p->tok_at, AVM_ERR_FORMAT, "%s has no components", what);
  if (tuples > p->cap / (unsigned)comps) return fail_limit(p, what, tuples > UINT64_MAX / (unsigned)comps ? UINT64_MAX : tuples * (unsigned)comps);
  unsigned long long count = tuples * (unsigned)comps;
  AvmStatus st = check_room(p, what, t, count);
  if (st != AVM_OK) return st;
  a->type = t->type;
  a->components = comps;
  a->tuples = tuples;
  if (t->kind == 's') {
    a->strings = (char**)calloc(count ? (size_t)count : 1, sizeof(char*));
    if (!a->strings) return avm_fail(p->ctx, AVM_ERR_NO_MEMORY, "%s: out of memory reading %s", p->path, what);
    st = read_strings(p, what, count, a->strings);
  } else {
    a->values = (double*)malloc((count ? (size_t)count : 1) * sizeof(double));
    if (!a->values) return avm_fail(p->ctx, AVM_ERR_NO_MEMORY, "%s: out of memory reading %s", p->path, what);
    st = read_numbers(p, what, t, count, a->values);
  }
  if (st == AVM_OK) skip_metadata(p, comps);
  return st;
}

static AvmStatus need_type(Parser* p, const char* what, int numeric_only, const TypeInfo** t) {
  AvmStatus st = need_token(p, what);
  if (st != AVM_OK) return st;
  *t = find_type(p->low);
  if (!*t || (numeric_only && (*t)->kind == 's'))
    return fail_at(p, p->tok_at, AVM_ERR_FORMAT, "%s '%s' is not a %sVTK data type%s", what, p->shown,
                   numeric_only ? "numeric " : "",
                   strcmp(p->low, "variant") == 0 ? " (variant arrays are not read)" : "");
  return AVM_OK;
}

/* ------------------------------------------------------------------ cells */

static AvmStatus take_ids(Parser* p, const char* what, const AvmLegacyArray* a, int64_t** out) {
  uint64_t n = a->tuples;
  *out = (int64_t*)malloc((n ? (size_t)n : 1) * sizeof(int64_t));
  if (!*out) return avm_fail(p->ctx, AVM_ERR_NO_MEMORY, "%s: out of memory reading %s", p->path, what);
  for (uint64_t i = 0; i < n; ++i) {
    double v = a->values[i];
    if (!(v >= 0 && v < 9.0e18))
      return fail_at(p, p->tok_at, AVM_ERR_FORMAT, "%s value %llu (%.0f) is negative or too large", what,
                     (unsigned long long)i + 1, v);
    (*out)[i] = (int64_t)v;
  }
  return AVM_OK;
}

static AvmStatus read_cells(Parser* p, const char* key, AvmLegacyCells* c) {
  char what[96];
  if (c->present) return fail_at(p, p->tok_at, AVM_ERR_FORMAT, "%s appears twice", key);
  c->present = 1;
  unsigned long long a = 0, b = 0;
  snprintf(what, sizeof what, "the first count of %s", key);
  AvmStatus st = need_count(p, what, &a);
  if (st == AVM_OK) {
    snprintf(what, sizeof what, "the second count of %s", key);
    st = need_count(p, what, &b);
  }
  if (st != AVM_OK) return st;
  const size_t key_at = p->tok_at;
  const TypeInfo* int32 = find_type("int");
  AvmLegacyArray tmp;
  memset(&tmp, 0, sizeof tmp);
  if (p->major < 5) {  /* <cells> <size>, then size int32 values */
    if (a > p->lim.max_mesh_cells)
      return fail_at(p, key_at, AVM_ERR_LIMIT, "%s of %llu cells exceeds the limit of %llu (raise AvmLimits.max_mesh_cells)",
                     key, a, (unsigned long long)p->lim.max_mesh_cells);
    snprintf(what, sizeof what, "the %s list", key);
    if (b > p->cap) return fail_limit(p, what, b);
    if (b < a) return fail_at(p, key_at, AVM_ERR_FORMAT, "%s: a size of %llu cannot hold %llu cells", key, b, a);
    st = check_room(p, what, int32, b);
    if (st == AVM_OK) {
      tmp.values = (double*)malloc((b ? (size_t)b : 1) * sizeof(double));
      if (!tmp.values) return avm_fail(p->ctx, AVM_ERR_NO_MEMORY, "%s: out of memory reading %s", p->path, what);
      st = read_numbers(p, what, int32, b, tmp.values);
    }
    if (st == AVM_OK) {
      c->n_cells = a;
      c->offsets = (int64_t*)malloc(((size_t)a + 1) * sizeof(int64_t));
      c->conn = (int64_t*)malloc((b - a ? (size_t)(b - a) : 1) * sizeof(int64_t));
      if (!c->offsets || !c->conn) st = avm_fail(p->ctx, AVM_ERR_NO_MEMORY, "%s: out of memory reading %s", p->path, what);
    }
    unsigned long long i = 0, k = 0;
    for (unsigned long long cell = 0; st == AVM_OK && cell < a; ++cell) {
      if (i >= b) {
        st = fail_at(p, key_at, AVM_ERR_FORMAT, "%s: the %llu values end after %llu of the %llu cells", key, b, cell, a);
        break;
      }
      /* the cells after this one need at least their point counts (found by fuzz_surface:
       * 'LINES 2 4' with one cell of 3 points overran the connectivity) */
      double npts = tmp.values[i];
      const unsigned long long room = (b - i - 1) - (a - cell - 1);
      if (npts < 0 || npts > (double)room) {
        st = fail_at(p, key_at, AVM_ERR_FORMAT,
                     "%s: cell %llu of %llu says %.0f points but its size leaves room for at most %llu", key, cell + 1,
                     a, npts, room);
        break;
      }
      c->offsets[cell] = (int64_t)k;
      ++i;
      for (unsigned long long j = 0; j < (unsigned long long)npts; ++j) {
        double v = tmp.values[i++];
        if (v < 0) {
          st = fail_at(p, key_at, AVM_ERR_FORMAT, "%s: cell %llu holds the negative point id %.0f", key, cell + 1, v);
          break;
        }
        c->conn[k++] = (int64_t)v;
      }
    }
    if (st == AVM_OK) {
      c->offsets[a] = (int64_t)k;
      if (i != b)
        st = fail_at(p, key_at, AVM_ERR_FORMAT, "%s: its %llu cells take %llu values but its size says %llu", key, a, i, b);
    }
    free(tmp.values);
    return st;
  }
  /* Version 5: <offsets> <connectivity ids>, OFFSETS <type> ..., CONNECTIVITY <type> ... */
  if (a == 0) {
    if (b != 0)
      return fail_at(p, key_at, AVM_ERR_FORMAT, "%s: no offsets but %llu connectivity ids", key, b);
    return AVM_OK;
  }
  if (a - 1 > p->lim.max_mesh_cells)
    return fail_at(p, key_at, AVM_ERR_LIMIT, "%s of %llu cells exceeds the limit of %llu (raise AvmLimits.max_mesh_cells)",
                   key, a - 1, (unsigned long long)p->lim.max_mesh_cells);
  snprintf(what, sizeof what, "the %s connectivity", key);
  if (b > p->cap) return fail_limit(p, what, b);
  const char* words[2] = {"offsets", "connectivity"};
  unsigned long long counts[2] = {a, b};
  int64_t* ids[2] = {NULL, NULL};
  for (int w = 0; w < 2 && st == AVM_OK; ++w) {
    snprintf(what, sizeof what, "the %s %s", key, w ? "CONNECTIVITY" : "OFFSETS");
    st = need_token(p, w ? "CONNECTIVITY" : "OFFSETS");
    if (st == AVM_OK && strcmp(p->low, words[w]) != 0)
      st = fail_at(p, p->tok_at, AVM_ERR_FORMAT, "%s (a version 5 file) must be followed by %s, found '%s'", key,
                   w ? "CONNECTIVITY" : "OFFSETS", p->shown);
    const TypeInfo* t = NULL;
    if (st == AVM_OK) st = need_type(p, what, 1, &t);
    if (st == AVM_OK && t->kind != 'i' && t->kind != 'u')
      st = fail_at(p, p->tok_at, AVM_ERR_FORMAT, "%s must be of an integer type, not %s", what, t->name);
    if (st == AVM_OK) st = read_array(p, what, t, counts[w], 1, &tmp);
    if (st == AVM_OK) st = take_ids(p, what, &tmp, &ids[w]);
    free_array(&tmp);
  }
  c->n_cells = a - 1;
  c->offsets = ids[0];
  c->conn = ids[1];
  if (st != AVM_OK) return st;
  if (c->offsets[0] != 0)
    return fail_at(p, key_at, AVM_ERR_FORMAT, "%s: the first offset is %lld, not 0", key, (long long)c->offsets[0]);
  for (uint64_t i = 1; i < a; ++i)
    if (c->offsets[i] < c->offsets[i - 1])
      return fail_at(p, key_at, AVM_ERR_FORMAT, "%s: offset %llu (%lld) is below the one before it", key,
                     (unsigned long long)i + 1, (long long)c->offsets[i]);
  if ((unsigned long long)c->offsets[a - 1] != b)
    return fail_at(p, key_at, AVM_ERR_FORMAT, "%s: the last offset is %lld but there are %llu connectivity ids", key,
                   (long long)c->offsets[a - 1], b);
  return AVM_OK;
}

/* Points a VTK cell type takes: n > 0 exactly n, n < 0 at least -n, 0 a type not read. */
static int cell_type_points(int32_t type) {
  static const int table[36] = {0, 1, -1, 2, -2, 3, -3, -3, 4, 4, 4, 8, 8, 6, 5, 10, 12, 0,
                                0, 0, 0, 3, 6, 8, 10, 20, 15, 13, 9, 27, 6, 12, 18, 24, 7, 4};
  return type >= 0 && type < 36 ? table[type] : 0;
}

static AvmStatus read_cell_types(Parser* p, AvmLegacyData* d) {
  if (d->cell_types) return fail_at(p, p->tok_at, AVM_ERR_FORMAT, "CELL_TYPES appears twice");
  unsigned long long n = 0;
  AvmStatus st = need_count(p, "the count of CELL_TYPES", &n);
  if (st != AVM_OK) return st;
  if (n > p->lim.max_mesh_cells)
    return fail_at(p, p->tok_at, AVM_ERR_LIMIT,
                   "CELL_TYPES of %llu cells exceeds the limit of %llu (raise AvmLimits.max_mesh_cells)", n,
                   (unsigned long long)p->lim.max_mesh_cells);
  const size_t key_at = p->tok_at;
  AvmLegacyArray tmp;
  memset(&tmp, 0, sizeof tmp);
  st = read_array(p, "CELL_TYPES", find_type("int"), n, 1, &tmp);
  if (st == AVM_OK) {
    d->cell_types = (int32_t*)malloc((n ? (size_t)n : 1) * sizeof(int32_t));
    d->n_cell_types = n;
    if (!d->cell_types) st = avm_fail(p->ctx, AVM_ERR_NO_MEMORY, "%s: out of memory", p->path);
    for (unsigned long long i = 0; st == AVM_OK && i < n; ++i) {
      d->cell_types[i] = (int32_t)tmp.values[i];
      if (!cell_type_points(d->cell_types[i]))
        st = fail_at(p, key_at, AVM_ERR_FORMAT, "CELL_TYPES value %llu (%d) is not a cell type read here", i + 1,
                     (int)d->cell_types[i]);
    }
  }
  free_array(&tmp);
  return st;
}

/* ------------------------------------------------------------------ arrays */

/* FIELD <name> <n>: n arrays; `tuples` is the count each must have (UINT64_MAX: any). */
static AvmStatus read_field(Parser* p, AvmLegacyArrays* into, unsigned long long tuples) {
  AvmStatus st = need_token(p, "the name of a FIELD block");
  unsigned long long n = 0;
  if (st == AVM_OK) st = need_count(p, "the array count of a FIELD block", &n);
  if (st != AVM_OK) return st;
  if (n > 1024) return fail_at(p, p->tok_at, AVM_ERR_FORMAT, "a FIELD block of %llu arrays (at most 1024)", n);
  for (unsigned long long k = 0; k < n; ++k) {
    if ((st = need_token(p, "a FIELD array name")) != AVM_OK) return st;
    if (strcmp(p->tok, "NULL_ARRAY") == 0) continue;
    char name[256], what[320];
    decode_name((const unsigned char*)p->tok, strlen(p->tok), name, sizeof name);
    snprintf(what, sizeof what, "FIELD array %.60s", p->shown);
    unsigned long long comps = 0, count = 0;
    const TypeInfo* t = NULL;
    if ((st = need_count(p, "the component count of a FIELD array", &comps)) != AVM_OK) return st;
    if (comps < 1 || comps > 1024)
      return fail_at(p, p->tok_at, AVM_ERR_FORMAT, "%s has %llu components (1..1024)", what, comps);
    if ((st = need_count(p, "the tuple count of a FIELD array", &count)) != AVM_OK) return st;
    if ((st = need_type(p, "the type of a FIELD array", 0, &t)) != AVM_OK) return st;
    if (tuples != UINT64_MAX && count != tuples)
      return fail_at(p, p->tok_at, AVM_ERR_FORMAT, "%s has %llu tuples in a block of %llu", what, count, tuples);
    AvmLegacyArray* a = push_array(p, into);
    if (!a) return avm_context_status(p->ctx);
    memcpy(a->name, name, sizeof name);
    if ((st = read_array(p, what, t, count, (int)comps, a)) != AVM_OK) return st;
  }
  return AVM_OK;
}

/* One attribute of a POINT_DATA / CELL_DATA block of n tuples; the keyword is in p->low. */
static AvmStatus read_attribute(Parser* p, AvmLegacyArrays* into, unsigned long long n) {
  char key[32], what[320], name[256];
  snprintf(key, sizeof key, "%.31s", p->low);
  for (char* c = key; *c; ++c) *c = (char)toupper((unsigned char)*c);
  if (strcmp(key, "FIELD") == 0) return read_field(p, into, n);
  AvmStatus st = need_token(p, "an attribute name");
  if (st != AVM_OK) return st;
  decode_name((const unsigned char*)p->tok, strlen(p->tok), name, sizeof name);
  snprintf(what, sizeof what, "%s %.60s", key, p->shown);
  const TypeInfo* t = NULL;
  int comps = 1;
  AvmLegacyAttribute attr = AVM_LEGACY_ATTR_NONE;
  unsigned long long v = 0;
  if (strcmp(key, "SCALARS") == 0) {
    attr = AVM_LEGACY_ATTR_SCALARS;
    if ((st = need_type(p, "the type of SCALARS", 1, &t)) != AVM_OK) return st;
    if ((st = need_token(p, "LOOKUP_TABLE")) != AVM_OK) return st;
    if (strcmp(p->low, "lookup_table") != 0) {
      if (!parse_count(p->tok, &v) || v < 1 || v > 4)
        return fail_at(p, p->tok_at, AVM_ERR_FORMAT, "%s: '%s' is neither a component count (1..4) nor LOOKUP_TABLE",
                       what, p->shown);
      comps = (int)v;
      if ((st = need_token(p, "LOOKUP_TABLE")) != AVM_OK) return st;
    }
    if (strcmp(p->low, "lookup_table") != 0)
      return fail_at(p, p->tok_at, AVM_ERR_FORMAT, "%s must name a LOOKUP_TABLE, found '%s'", what, p->shown);
    if ((st = need_token(p, "a lookup table name")) != AVM_OK) return st;
  } else if (strcmp(key, "COLOR_SCALARS") == 0) {
    if ((st = need_count(p, "the component count of COLOR_SCALARS", &v)) != AVM_OK) return st;
    if (v < 1 || v > 4) return fail_at(p, p->tok_at, AVM_ERR_FORMAT, "%s has %llu components (1..4)", what, v);
    AvmLegacyArray* a = push_array(p, into);
    if (!a) return avm_context_status(p->ctx);
    memcpy(a->name, name, sizeof name);
    a->attribute = AVM_LEGACY_ATTR_SCALARS;
    st = read_array(p, what, find_type(p->binary ? "unsigned_char" : "float"), n, (int)v, a);
    if (st == AVM_OK && !p->binary)  /* as vtkDataReader: 255 x value + 0.5 */
      for (uint64_t i = 0; i < a->tuples * (uint64_t)a->components; ++i) {
        double c = floor(255.0 * a->values[i] + 0.5);
        a->values[i] = c < 0 ? 0 : c > 255 ? 255 : c;
      }
    a->type = AVM_LEGACY_UNSIGNED_CHAR;
    return st;
  } else if (strcmp(key, "LOOKUP_TABLE") == 0) {  /* read and dropped (no reader here uses it) */
    if ((st = need_count(p, "the size of LOOKUP_TABLE", &v)) != AVM_OK) return st;
    if (v > p->cap / 4) return fail_limit(p, what, v > UINT64_MAX / 4 ? UINT64_MAX : 4 * v);
    t = find_type(p->binary ? "unsigned_char" : "float");
    if ((st = check_room(p, what, t, 4 * v)) != AVM_OK) return st;
    double* values = (double*)malloc((v ? (size_t)(4 * v) : 1) * sizeof(double));
    if (!values) return avm_fail(p->ctx, AVM_ERR_NO_MEMORY, "%s: out of memory reading %s", p->path, what);
    st = read_numbers(p, what, t, 4 * v, values);
    free(values);
    return st;
  } else if (strcmp(key, "VECTORS") == 0 || strcmp(key, "NORMALS") == 0) {
    attr = key[0] == 'V' ? AVM_LEGACY_ATTR_VECTORS : AVM_LEGACY_ATTR_NORMALS;
    comps = 3;
    if ((st = need_type(p, "the type of VECTORS / NORMALS", 1, &t)) != AVM_OK) return st;
  } else if (strcmp(key, "TEXTURE_COORDINATES") == 0) {
    attr = AVM_LEGACY_ATTR_TCOORDS;
    if ((st = need_count(p, "the dimension of TEXTURE_COORDINATES", &v)) != AVM_OK) return st;
    if (v < 1 || v > 3) return fail_at(p, p->tok_at, AVM_ERR_FORMAT, "%s of dimension %llu (1..3)", what, v);
    comps = (int)v;
    if ((st = need_type(p, "the type of TEXTURE_COORDINATES", 1, &t)) != AVM_OK) return st;
  } else if (strcmp(key, "TENSORS") == 0 || strcmp(key, "TENSORS6") == 0) {
    attr = AVM_LEGACY_ATTR_TENSORS;
    comps = key[7] == '6' ? 6 : 9;
    if ((st = need_type(p, "the type of TENSORS", 1, &t)) != AVM_OK) return st;
  } else if (strcmp(key, "GLOBAL_IDS") == 0 || strcmp(key, "EDGE_FLAGS") == 0) {
    attr = key[0] == 'G' ? AVM_LEGACY_ATTR_GLOBAL_IDS : AVM_LEGACY_ATTR_EDGE_FLAGS;
    if ((st = need_type(p, "the type of GLOBAL_IDS / EDGE_FLAGS", 1, &t)) != AVM_OK) return st;
  } else if (strcmp(key, "PEDIGREE_IDS") == 0) {
    attr = AVM_LEGACY_ATTR_PEDIGREE_IDS;
    if ((st = need_type(p, "the type of PEDIGREE_IDS", 0, &t)) != AVM_OK) return st;
  } else {
    return fail_at(p, p->tok_at, AVM_ERR_INTERNAL, "'%s' is not an attribute keyword", key);
  }
  AvmLegacyArray* a = push_array(p, into);
  if (!a) return avm_context_status(p->ctx);
  memcpy(a->name, name, sizeof name);
  a->attribute = attr;
  return read_array(p, what, t, n, comps, a);
}

static int is_attribute_keyword(const char* low) {
  static const char* const words[] = {"scalars", "color_scalars", "lookup_table", "vectors", "normals",
                                      "texture_coordinates", "tensors", "tensors6", "global_ids", "pedigree_ids",
                                      "edge_flags", "field"};
  for (size_t i = 0; i < sizeof words / sizeof words[0]; ++i)
    if (strcmp(low, words[i]) == 0) return 1;
  return 0;
}

/* ------------------------------------------------------------------ the file */

static uint64_t total_cells(const AvmLegacyData* d) {
  if (d->kind == AVM_LEGACY_UNSTRUCTURED_GRID) return d->cells.n_cells;
  return d->verts.n_cells + d->lines.n_cells + d->polys.n_cells + d->strips.n_cells;
}

static AvmStatus check_cells(Parser* p, const AvmLegacyData* d, const AvmLegacyCells* c, const char* key,
                             int min_points) {
  const int grid = d->kind == AVM_LEGACY_UNSTRUCTURED_GRID;
  for (uint64_t i = 0; i < c->n_cells; ++i) {
    const int64_t count = c->offsets[i + 1] - c->offsets[i];
    int exact = 0, least = min_points;
    if (grid) {
      int t = cell_type_points(d->cell_types[i]);
      if (t > 0) exact = t;
      else least = -t;
    }
    if (exact && count != exact)
      return avm_fail(p->ctx, AVM_ERR_FORMAT, "%s: %s cell %llu has %lld points but its cell type %d takes %d", p->path,
                      key, (unsigned long long)i + 1, (long long)count, (int)d->cell_types[i], exact);
    if (!exact && count < least)
      return avm_fail(p->ctx, AVM_ERR_FORMAT, "%s: %s cell %llu has %lld points, fewer than %d", p->path, key,
                      (unsigned long long)i + 1, (long long)count, least);
    for (int64_t k = c->offsets[i]; k < c->offsets[i + 1]; ++k)
      if ((uint64_t)c->conn[k] >= d->n_points)
        return avm_fail(p->ctx, AVM_ERR_FORMAT, "%s: %s cell %llu uses point %lld but the file has %llu points", p->path,
                        key, (unsigned long long)i + 1, (long long)c->conn[k], (unsigned long long)d->n_points);
  }
  return AVM_OK;
}

static AvmStatus parse(Parser* p, int accept, AvmLegacyData* d) {
  AvmStatus st = AVM_OK;
  /* line 1: "# vtk DataFile Version x.y" */
  if (p->n == 0) return avm_fail(p->ctx, AVM_ERR_FORMAT, "%s: the file is empty", p->path);
  size_t eol = 0;
  while (eol < p->n && p->b[eol] != '\n') ++eol;
  char first[256];
  size_t len = eol < 255 ? eol : 255;
  memcpy(first, p->b, len);
  first[len] = '\0';
  if (len < 22 || memcmp(first, "# vtk DataFile Version", 22) != 0)
    return avm_fail(p->ctx, AVM_ERR_FORMAT,
                    "%s: not a legacy VTK file (the first line is not '# vtk DataFile Version <x.y>')", p->path);
  int minor = 0;
  if (sscanf(first + 22, "%d.%d", &p->major, &minor) != 2 || p->major < 1 || p->major > 5 || minor < 0) {
    char shown[24];
    size_t k = 0;
    for (const char* c = first + 22; *c && k < 20; ++c) shown[k++] = (*c < 0x20 || *c >= 0x7f) ? '?' : *c;
    shown[k] = '\0';
    return avm_fail(p->ctx, AVM_ERR_FORMAT, "%s: line 1: the version '%s' is not 1.0 .. 5.x", p->path, shown);
  }
  d->major = p->major;
  d->minor = minor;
  /* line 2: the title */
  p->pos = eol + 1;
  if (p->pos >= p->n) return avm_fail(p->ctx, AVM_ERR_FORMAT, "%s: the file ends before its title line", p->path);
  while (p->pos < p->n && p->b[p->pos] != '\n') ++p->pos;
  if ((st = need_token(p, "ASCII or BINARY")) != AVM_OK) return st;
  if (strcmp(p->low, "ascii") != 0 && strcmp(p->low, "binary") != 0)
    return fail_at(p, p->tok_at, AVM_ERR_FORMAT, "the file type must be ASCII or BINARY, found '%s'", p->shown);
  p->binary = d->binary = p->low[0] == 'b';
  if ((st = need_token(p, "DATASET")) != AVM_OK) return st;
  if (strcmp(p->low, "field") == 0)
    return fail_at(p, p->tok_at, AVM_ERR_FORMAT, "the file holds only field data (no DATASET): not a mesh");
  if (strcmp(p->low, "dataset") != 0)
    return fail_at(p, p->tok_at, AVM_ERR_FORMAT, "expected 'DATASET <type>' after the file type, found '%s'", p->shown);
  if ((st = need_token(p, "a dataset type")) != AVM_OK) return st;
  const char* wanted = accept == AVM_LEGACY_POLYDATA ? "POLYDATA" : "POLYDATA or UNSTRUCTURED_GRID";
  if (strcmp(p->low, "polydata") == 0) d->kind = AVM_LEGACY_POLYDATA;
  else if (strcmp(p->low, "unstructured_grid") == 0) d->kind = AVM_LEGACY_UNSTRUCTURED_GRID;
  else if (strcmp(p->low, "structured_points") == 0 || strcmp(p->low, "structured_grid") == 0 ||
           strcmp(p->low, "rectilinear_grid") == 0)
    return fail_at(p, p->tok_at, AVM_ERR_FORMAT, "the file holds a %s dataset; only %s is read here", p->shown, wanted);
  else
    return fail_at(p, p->tok_at, AVM_ERR_FORMAT, "'%s' is not a legacy VTK dataset type (%s is read here)", p->shown,
                   wanted);
  if (!(accept & d->kind))
    return fail_at(p, p->tok_at, AVM_ERR_FORMAT, "the file holds a %s dataset; only %s is read here", p->shown, wanted);
  const int poly = d->kind == AVM_LEGACY_POLYDATA;
  /* the dataset's sections */
  int r, field_seen = 0, points_seen = 0;
  while ((r = next_token(p, &st)) > 0) {
    const char* k = p->low;
    if (strcmp(k, "field") == 0) {
      if (field_seen) return fail_at(p, p->tok_at, AVM_ERR_FORMAT, "a second dataset FIELD block");
      field_seen = 1;
      if ((st = read_field(p, &d->field, UINT64_MAX)) != AVM_OK) return st;
    } else if (strcmp(k, "points") == 0) {
      if (points_seen) return fail_at(p, p->tok_at, AVM_ERR_FORMAT, "POINTS appears twice");
      points_seen = 1;
      unsigned long long n = 0;
      const TypeInfo* t = NULL;
      if ((st = need_count(p, "the count of POINTS", &n)) != AVM_OK) return st;
      if (n > p->lim.max_mesh_points)
        return fail_at(p, p->tok_at, AVM_ERR_LIMIT, "POINTS %llu exceeds the limit of %llu (raise AvmLimits.max_mesh_points)",
                       n, (unsigned long long)p->lim.max_mesh_points);
      if ((st = need_type(p, "the type of POINTS", 1, &t)) != AVM_OK) return st;
      if (t->kind == 'b') return fail_at(p, p->tok_at, AVM_ERR_FORMAT, "POINTS of type bit");
      AvmLegacyArray a;
      memset(&a, 0, sizeof a);
      st = read_array(p, "POINTS", t, n, 3, &a);
      d->points = a.values;
      d->n_points = n;
      if (st != AVM_OK) return st;
    } else if (poly && strcmp(k, "vertices") == 0) {
      if ((st = read_cells(p, "VERTICES", &d->verts)) != AVM_OK) return st;
    } else if (poly && strcmp(k, "lines") == 0) {
      if ((st = read_cells(p, "LINES", &d->lines)) != AVM_OK) return st;
    } else if (poly && strcmp(k, "polygons") == 0) {
      if ((st = read_cells(p, "POLYGONS", &d->polys)) != AVM_OK) return st;
    } else if (poly && strcmp(k, "triangle_strips") == 0) {
      if ((st = read_cells(p, "TRIANGLE_STRIPS", &d->strips)) != AVM_OK) return st;
    } else if (!poly && strcmp(k, "cells") == 0) {
      if ((st = read_cells(p, "CELLS", &d->cells)) != AVM_OK) return st;
    } else if (!poly && strcmp(k, "cell_types") == 0) {
      if ((st = read_cell_types(p, d)) != AVM_OK) return st;
    } else if (strcmp(k, "point_data") == 0 || strcmp(k, "cell_data") == 0) {
      break;
    } else {
      return fail_at(p, p->tok_at, AVM_ERR_FORMAT, "'%s' is not a section of a legacy %s file (%s)", p->shown,
                     poly ? "POLYDATA" : "UNSTRUCTURED_GRID",
                     poly ? "FIELD POINTS VERTICES LINES POLYGONS TRIANGLE_STRIPS POINT_DATA CELL_DATA"
                          : "FIELD POINTS CELLS CELL_TYPES POINT_DATA CELL_DATA");
    }
  }
  if (r < 0) return st;
  /* the cells are complete: check them before the data blocks count on them */
  if (!poly) {
    if (d->cells.present != (d->cell_types != NULL))
      return avm_fail(p->ctx, AVM_ERR_FORMAT, "%s: %s without %s", p->path, d->cells.present ? "CELLS" : "CELL_TYPES",
                      d->cells.present ? "CELL_TYPES" : "CELLS");
    if (d->cell_types && d->n_cell_types != d->cells.n_cells)
      return avm_fail(p->ctx, AVM_ERR_FORMAT, "%s: CELL_TYPES gives %llu types for %llu cells", p->path,
                      (unsigned long long)d->n_cell_types, (unsigned long long)d->cells.n_cells);
    if (d->cell_types && (st = check_cells(p, d, &d->cells, "CELLS", 0)) != AVM_OK) return st;
  } else {
    if ((st = check_cells(p, d, &d->verts, "VERTICES", 1)) != AVM_OK) return st;
    if ((st = check_cells(p, d, &d->lines, "LINES", 2)) != AVM_OK) return st;
    if ((st = check_cells(p, d, &d->polys, "POLYGONS", 3)) != AVM_OK) return st;
    if ((st = check_cells(p, d, &d->strips, "TRIANGLE_STRIPS", 3)) != AVM_OK) return st;
  }
  if (total_cells(d) > p->lim.max_mesh_cells)
    return avm_fail(p->ctx, AVM_ERR_LIMIT, "%s: %llu cells exceed the limit of %llu (raise AvmLimits.max_mesh_cells)",
                    p->path, (unsigned long long)total_cells(d), (unsigned long long)p->lim.max_mesh_cells);
  /* POINT_DATA / CELL_DATA blocks */
  int point_seen = 0, cell_seen = 0;
  AvmLegacyArrays* into = NULL;
  unsigned long long n = 0;
  while (r > 0) {
    if (strcmp(p->low, "point_data") == 0 || strcmp(p->low, "cell_data") == 0) {
      const int is_point = p->low[0] == 'p';
      const char* key = is_point ? "POINT_DATA" : "CELL_DATA";
      if (is_point ? point_seen : cell_seen) return fail_at(p, p->tok_at, AVM_ERR_FORMAT, "%s appears twice", key);
      if (is_point) point_seen = 1;
      else cell_seen = 1;
      if ((st = need_count(p, is_point ? "the count of POINT_DATA" : "the count of CELL_DATA", &n)) != AVM_OK) return st;
      unsigned long long have = is_point ? d->n_points : total_cells(d);
      if (n != have)
        return fail_at(p, p->tok_at, AVM_ERR_FORMAT, "%s %llu but the file has %llu %s", key, n, have,
                       is_point ? "points" : "cells");
      into = is_point ? &d->point_data : &d->cell_data;
    } else if (into && is_attribute_keyword(p->low)) {
      if ((st = read_attribute(p, into, n)) != AVM_OK) return st;
    } else {
      return fail_at(p, p->tok_at, AVM_ERR_FORMAT,
                     "'%s' is not an attribute of a POINT_DATA / CELL_DATA block (SCALARS COLOR_SCALARS LOOKUP_TABLE "
                     "VECTORS NORMALS TEXTURE_COORDINATES TENSORS TENSORS6 GLOBAL_IDS PEDIGREE_IDS EDGE_FLAGS FIELD)",
                     p->shown);
    }
    r = next_token(p, &st);
  }
  return r < 0 ? st : AVM_OK;
}

AvmStatus avm_vtk_legacy_parse(AvmContext* ctx, const char* path, const char* data, size_t size, int accept,
                               AvmLegacyData* out) {
  memset(out, 0, sizeof *out);
  Parser p;
  memset(&p, 0, sizeof p);
  p.ctx = ctx;
  p.path = path;
  p.b = (const unsigned char*)data;
  p.n = size;
  p.lim = avm_context_limits(ctx);
  uint64_t a = p.lim.max_mesh_points * 3, b = p.lim.max_mesh_cells * 9;
  p.cap = a > b ? a : b;
  return parse(&p, accept, out);
}

AvmStatus avm_vtk_legacy_read(AvmContext* ctx, const char* path, int accept, AvmLegacyData* out) {
  memset(out, 0, sizeof *out);
  char* data = NULL;
  size_t size = 0;
  AvmStatus st = avm_read_file(ctx, path, avm_mesh_file_byte_cap(ctx), &data, &size);
  if (st != AVM_OK) return st;
  st = avm_vtk_legacy_parse(ctx, path, data, size, accept, out);
  free(data);
  return st;
}

static void free_arrays(AvmLegacyArrays* list) {
  for (size_t i = 0; i < list->count; ++i) free_array(&list->items[i]);
  free(list->items);
  memset(list, 0, sizeof *list);
}

static void free_cells(AvmLegacyCells* c) {
  free(c->offsets);
  free(c->conn);
  memset(c, 0, sizeof *c);
}

void avm_vtk_legacy_free(AvmLegacyData* d) {
  if (!d) return;
  free(d->points);
  free_cells(&d->verts);
  free_cells(&d->lines);
  free_cells(&d->polys);
  free_cells(&d->strips);
  free_cells(&d->cells);
  free(d->cell_types);
  free_arrays(&d->field);
  free_arrays(&d->point_data);
  free_arrays(&d->cell_data);
  memset(d, 0, sizeof *d);
}
