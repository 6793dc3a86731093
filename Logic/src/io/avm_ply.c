/* The library's own PLY reader: see avm_ply.h for why it exists. */
#include "avm_ply.h"

#include <ctype.h>
#include <errno.h>
#include <float.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct PlyType {
  const char* name;
  unsigned size;
  char kind; /* 'i' signed, 'u' unsigned, 'r' real */
} PlyType;

static const PlyType kPlyTypes[] = {
    {"char", 1, 'i'},   {"int8", 1, 'i'},    {"uchar", 1, 'u'}, {"uint8", 1, 'u'},   {"short", 2, 'i'},
    {"int16", 2, 'i'},  {"ushort", 2, 'u'},  {"uint16", 2, 'u'}, {"int", 4, 'i'},    {"int32", 4, 'i'},
    {"uint", 4, 'u'},   {"uint32", 4, 'u'},  {"float", 4, 'r'}, {"float32", 4, 'r'}, {"double", 8, 'r'},
    {"float64", 8, 'r'}};

static const PlyType* ply_type(const char* name) {
  for (size_t i = 0; i < sizeof kPlyTypes / sizeof kPlyTypes[0]; ++i)
    if (strcmp(kPlyTypes[i].name, name) == 0) return &kPlyTypes[i];
  return NULL;
}

enum { MAX_ELEMENTS = 16, MAX_PROPS = 32, WORD = 64 };

typedef struct PlyProp {
  char name[WORD];
  const PlyType* type;       /* scalar type, or a list's item type */
  const PlyType* count_type; /* lists only */
} PlyProp;

typedef struct PlyElem {
  char name[WORD];
  unsigned long long count;
  PlyProp props[MAX_PROPS];
  int n_props;
  int xyz[3];  /* vertex: property index of x, y, z (-1: none) */
  int indices; /* face: property index of vertex_indices (-1: none) */
} PlyElem;

typedef struct Ply {
  AvmContext* ctx;
  const char* path;
  const unsigned char* b;
  size_t n, pos;
  int binary, big_endian;
  AvmLimits lim;
  PlyElem elems[MAX_ELEMENTS];
  int n_elems;
} Ply;

static size_t line_of(const Ply* p, size_t at) {
  size_t line = 1;
  for (size_t i = 0; i < at && i < p->n; ++i) line += p->b[i] == '\n';
  return line;
}

static void printable(const char* s, char* out, size_t cap) {
  size_t k = 0;
  for (; *s && k + 1 < cap; ++s) out[k++] = ((unsigned char)*s < 0x20 || (unsigned char)*s >= 0x7f) ? '?' : *s;
  out[k] = '\0';
}

static int parse_count(const char* s, unsigned long long* v) {
  if (!isdigit((unsigned char)s[0])) return 0;
  char* end = NULL;
  errno = 0;
  *v = strtoull(s, &end, 10);
  return !errno && end && *end == '\0';
}

/* ------------------------------------------------------------------ header */

static AvmStatus header_fail(Ply* p, int line, const char* fmt, ...) {
  char msg[512];
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(msg, sizeof msg, fmt, ap);
  va_end(ap);
  return avm_fail(p->ctx, AVM_ERR_FORMAT, "%s: PLY header line %d: %s", p->path, line, msg);
}

static AvmStatus read_header(Ply* p) {
  if (p->n < 4 || memcmp(p->b, "ply", 3) != 0 || (p->b[3] != '\n' && p->b[3] != '\r'))
    return avm_fail(p->ctx, AVM_ERR_FORMAT, "%s: not a PLY file (it does not start with a \"ply\" line)", p->path);
  size_t at = 0;
  int line_no = 0, format_seen = 0;
  PlyElem* cur = NULL;
  for (;;) {
    if (at >= p->n || at > (1u << 16))
      return avm_fail(p->ctx, AVM_ERR_FORMAT, "%s: the PLY header has no end_header line (within 64 KB)", p->path);
    size_t eol = at;
    while (eol < p->n && p->b[eol] != '\n') ++eol;
    ++line_no;
    size_t len = eol - at;
    if (len && p->b[at + len - 1] == '\r') --len;
    if (len > 1000) return header_fail(p, line_no, "a line of %zu characters (at most 1000)", len);
    char line[1001];
    memcpy(line, p->b + at, len);
    line[len] = '\0';
    for (size_t i = 0; i < len; ++i) {
      unsigned char c = (unsigned char)line[i];
      if ((c < 0x20 && c != '\t') || c >= 0x7f) return header_fail(p, line_no, "a binary byte (0x%02x)", c);
    }
    at = eol + 1;
    char w[6][WORD];
    int nw = 0;
    for (char* t = strtok(line, " \t"); t; t = strtok(NULL, " \t")) {
      if (nw == 6) {
        nw = 7;
        break;
      }
      if (strlen(t) >= WORD) return header_fail(p, line_no, "a word of %zu characters (at most 63)", strlen(t));
      strcpy(w[nw++], t);
    }
    if (line_no == 1) continue;  /* "ply" */
    if (nw == 0) continue;
    if (strcmp(w[0], "comment") == 0 || strcmp(w[0], "obj_info") == 0) continue;
    if (strcmp(w[0], "end_header") == 0) {
      if (nw != 1) return header_fail(p, line_no, "end_header followed by more words");
      if (!format_seen) return header_fail(p, line_no, "end_header before a format line");
      p->pos = at > p->n ? p->n : at;
      return AVM_OK;
    }
    if (strcmp(w[0], "format") == 0) {
      if (format_seen || nw != 3 || (strcmp(w[1], "ascii") && strcmp(w[1], "binary_little_endian") &&
                                     strcmp(w[1], "binary_big_endian")))
        return header_fail(p, line_no, "not 'format ascii|binary_little_endian|binary_big_endian <version>' (once)");
      format_seen = 1;
      p->binary = w[1][0] == 'b';
      p->big_endian = strcmp(w[1], "binary_big_endian") == 0;
      continue;
    }
    if (strcmp(w[0], "element") == 0) {
      unsigned long long count = 0;
      if (nw != 3 || !parse_count(w[2], &count)) return header_fail(p, line_no, "not 'element <name> <count>'");
      if (p->n_elems == MAX_ELEMENTS) return header_fail(p, line_no, "more than %d elements", MAX_ELEMENTS);
      for (int e = 0; e < p->n_elems; ++e)
        if (strcmp(p->elems[e].name, w[1]) == 0) return header_fail(p, line_no, "a second element '%s'", w[1]);
      const int vertex = strcmp(w[1], "vertex") == 0;
      const uint64_t limit = vertex ? p->lim.max_mesh_points : p->lim.max_mesh_cells;
      if (count > limit)
        return avm_fail(p->ctx, AVM_ERR_LIMIT,
                        "%s: PLY element %s has %llu items, more than the limit of %llu (raise AvmLimits.%s)", p->path,
                        w[1], count, (unsigned long long)limit, vertex ? "max_mesh_points" : "max_mesh_cells");
      cur = &p->elems[p->n_elems++];
      memset(cur, 0, sizeof *cur);
      strcpy(cur->name, w[1]);
      cur->count = count;
      cur->xyz[0] = cur->xyz[1] = cur->xyz[2] = cur->indices = -1;
      continue;
    }
    if (strcmp(w[0], "property") == 0) {
      if (!cur) return header_fail(p, line_no, "a property before any element");
      if (cur->n_props == MAX_PROPS) return header_fail(p, line_no, "more than %d properties in one element", MAX_PROPS);
      PlyProp* q = &cur->props[cur->n_props];
      memset(q, 0, sizeof *q);
      if (nw >= 2 && strcmp(w[1], "list") == 0) {
        if (nw != 5 || !(q->count_type = ply_type(w[2])) || q->count_type->kind == 'r' || !(q->type = ply_type(w[3])))
          return header_fail(p, line_no, "not 'property list <integer count type> <item type> <name>'");
        strcpy(q->name, w[4]);
      } else {
        if (nw != 3 || !(q->type = ply_type(w[1]))) return header_fail(p, line_no, "not 'property <type> <name>'");
        strcpy(q->name, w[2]);
      }
      for (int k = 0; k < cur->n_props; ++k)
        if (strcmp(cur->props[k].name, q->name) == 0) return header_fail(p, line_no, "a second property '%s'", q->name);
      if (strcmp(cur->name, "vertex") == 0 && !q->count_type)
        for (int k = 0; k < 3; ++k)
          if (q->name[0] == "xyz"[k] && q->name[1] == '\0') cur->xyz[k] = cur->n_props;
      if (strcmp(cur->name, "face") == 0 && q->count_type &&
          (strcmp(q->name, "vertex_indices") == 0 || strcmp(q->name, "vertex_index") == 0)) {
        if (q->type->kind == 'r') return header_fail(p, line_no, "face vertex indices of a real type (%s)", q->type->name);
        cur->indices = cur->n_props;
      }
      ++cur->n_props;
      continue;
    }
    char shown[48];
    printable(w[0], shown, sizeof shown);
    return header_fail(p, line_no, "'%s' is not a PLY keyword", shown);
  }
}

/* ------------------------------------------------------------------ body */

static AvmStatus body_fail(Ply* p, const PlyElem* e, unsigned long long item, const char* fmt, ...) {
  char msg[512];
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(msg, sizeof msg, fmt, ap);
  va_end(ap);
  if (p->binary)
    return avm_fail(p->ctx, AVM_ERR_FORMAT, "%s: binary PLY %s %llu of %llu: %s", p->path, e->name, item + 1, e->count,
                    msg);
  return avm_fail(p->ctx, AVM_ERR_FORMAT, "%s: ASCII PLY line %zu (%s %llu of %llu): %s", p->path, line_of(p, p->pos),
                  e->name, item + 1, e->count, msg);
}

/* One value of type t at the cursor. */
static AvmStatus read_value(Ply* p, const PlyElem* e, unsigned long long item, const PlyType* t, double* v) {
  if (p->binary) {
    if (p->n - p->pos < t->size) return body_fail(p, e, item, "the file ends inside it: truncated");
    unsigned char c[8];
    for (unsigned i = 0; i < t->size; ++i) c[i] = p->b[p->pos + (p->big_endian ? t->size - 1 - i : i)];
    p->pos += t->size;
    uint64_t u = 0;
    for (unsigned i = t->size; i-- > 0;) u = (u << 8) | c[i];
    if (t->kind == 'r') {
      if (t->size == 4) {
        uint32_t u32 = (uint32_t)u;
        float f;
        memcpy(&f, &u32, 4);
        *v = f;
      } else {
        memcpy(v, &u, 8);
      }
    } else if (t->kind == 'u') {
      *v = (double)u;
    } else {
      const uint64_t m = 1ull << (8 * t->size - 1);
      *v = (double)((int64_t)(u ^ m) - (int64_t)m);
    }
    return AVM_OK;
  }
  while (p->pos < p->n && isspace(p->b[p->pos])) ++p->pos;
  if (p->pos >= p->n) return body_fail(p, e, item, "the file ends before all its values: truncated");
  size_t s = p->pos;
  while (p->pos < p->n && !isspace(p->b[p->pos])) ++p->pos;
  size_t len = p->pos - s;
  char tok[WORD];
  if (len >= WORD) return body_fail(p, e, item, "a word of %zu characters is not a number", len);
  memcpy(tok, p->b + s, len);
  tok[len] = '\0';
  char* end = NULL;
  *v = strtod(tok, &end);
  int ok = end && *end == '\0' && end != tok && isfinite(*v);
  if (ok && t->kind != 'r') {
    double lo = t->kind == 'u' ? 0 : -ldexp(1.0, 8 * (int)t->size - 1);
    double hi = t->kind == 'u' ? ldexp(1.0, 8 * (int)t->size) - 1 : ldexp(1.0, 8 * (int)t->size - 1) - 1;
    ok = *v == floor(*v) && *v >= lo && *v <= hi;
  }
  if (!ok) {
    char shown[WORD];
    printable(tok, shown, sizeof shown);
    return body_fail(p, e, item, "'%s' is not a%s %s", shown, t->kind == 'r' ? "" : "n", t->name);
  }
  return AVM_OK;
}

/* Fewest bytes one item of e takes: refuses counts the file cannot hold before allocating. */
static AvmStatus check_room(Ply* p, const PlyElem* e) {
  unsigned long long per = 0;
  for (int k = 0; k < e->n_props; ++k) per += p->binary ? (e->props[k].count_type ? e->props[k].count_type->size : e->props[k].type->size) : 2;
  const unsigned long long left = p->n - p->pos;
  if (e->count && per == 0)
    return avm_fail(p->ctx, AVM_ERR_FORMAT, "%s: PLY element %s has %llu items but no properties", p->path, e->name,
                    e->count);
  if (e->count && e->count > (p->binary ? left / per : (left + 1) / per))
    return avm_fail(p->ctx, AVM_ERR_FORMAT,
                    "%s: PLY element %s declares %llu items, which need at least %llu bytes, but %llu are left: "
                    "truncated",
                    p->path, e->name, e->count, e->count * per - (p->binary ? 0 : 1), left);
  return AVM_OK;
}

static AvmStatus read_body(Ply* p, AvmPlyMesh* m) {
  const uint64_t a = p->lim.max_mesh_points * 3, b = p->lim.max_mesh_cells * 9, cap = a > b ? a : b;
  size_t conn_cap = 0;
  for (int ei = 0; ei < p->n_elems; ++ei) {
    const PlyElem* e = &p->elems[ei];
    const int vertex = strcmp(e->name, "vertex") == 0, face = strcmp(e->name, "face") == 0;
    AvmStatus st = check_room(p, e);
    if (st != AVM_OK) return st;
    if (vertex) {
      for (int k = 0; k < 3; ++k)
        if (e->xyz[k] < 0)
          return avm_fail(p->ctx, AVM_ERR_FORMAT, "%s: the PLY vertex element has no property %c", p->path, "xyz"[k]);
      m->n_vertices = e->count;
      m->xyz = (double*)malloc((e->count ? (size_t)e->count : 1) * 3 * sizeof(double));
      if (!m->xyz) return avm_fail(p->ctx, AVM_ERR_NO_MEMORY, "%s: out of memory reading PLY vertices", p->path);
    }
    if (face) {
      if (e->indices < 0)
        return avm_fail(p->ctx, AVM_ERR_FORMAT, "%s: the PLY face element has no 'property list ... vertex_indices'",
                        p->path);
      m->n_faces = e->count;
      m->offsets = (int64_t*)malloc(((size_t)e->count + 1) * sizeof(int64_t));
      if (!m->offsets) return avm_fail(p->ctx, AVM_ERR_NO_MEMORY, "%s: out of memory reading PLY faces", p->path);
      m->offsets[0] = 0;
    }
    for (unsigned long long item = 0; item < e->count; ++item) {
      for (int k = 0; k < e->n_props; ++k) {
        const PlyProp* q = &e->props[k];
        double v = 0;
        if (!q->count_type) {
          if ((st = read_value(p, e, item, q->type, &v)) != AVM_OK) return st;
          if (vertex)
            for (int c = 0; c < 3; ++c)
              if (e->xyz[c] == k) m->xyz[3 * item + (unsigned)c] = v;
          continue;
        }
        if ((st = read_value(p, e, item, q->count_type, &v)) != AVM_OK) return st;
        const unsigned long long len = (unsigned long long)v;
        if (len > p->lim.max_mesh_points)
          return avm_fail(p->ctx, AVM_ERR_LIMIT,
                          "%s: PLY %s %llu has a list of %llu items, more than the limit of %llu (raise "
                          "AvmLimits.max_mesh_points)",
                          p->path, e->name, item + 1, len, (unsigned long long)p->lim.max_mesh_points);
        const unsigned long long left = p->n - p->pos, per = p->binary ? q->type->size : 2;
        if (len > (p->binary ? left / per : (left + 1) / per))
          return body_fail(p, e, item, "a list of %llu items but %llu bytes are left: truncated", len, left);
        const int indices = face && k == e->indices;
        if (indices) {
          if (len < 3) return body_fail(p, e, item, "a face of %llu vertices (at least 3)", len);
          const uint64_t have = (uint64_t)m->offsets[item];
          if (have + len > cap)
            return avm_fail(p->ctx, AVM_ERR_LIMIT,
                            "%s: the PLY faces hold more than %llu vertex ids, the most the limits allow (raise "
                            "AvmLimits.max_mesh_points / max_mesh_cells)",
                            p->path, (unsigned long long)cap);
          if (have + len > conn_cap) {
            size_t grown = conn_cap ? 2 * conn_cap : 1024;
            while (grown < have + len) grown *= 2;
            int64_t* c = (int64_t*)realloc(m->conn, grown * sizeof(int64_t));
            if (!c) return avm_fail(p->ctx, AVM_ERR_NO_MEMORY, "%s: out of memory reading PLY faces", p->path);
            m->conn = c;
            conn_cap = grown;
          }
        }
        for (unsigned long long j = 0; j < len; ++j) {
          if ((st = read_value(p, e, item, q->type, &v)) != AVM_OK) return st;
          if (indices) {
            if (v < 0) return body_fail(p, e, item, "the negative vertex id %.0f", v);
            m->conn[m->offsets[item] + (int64_t)j] = (int64_t)v;
          }
        }
        if (indices) m->offsets[item + 1] = m->offsets[item] + (int64_t)len;
      }
    }
  }
  for (uint64_t f = 0; m->conn && f < m->n_faces; ++f)
    for (int64_t k = m->offsets[f]; k < m->offsets[f + 1]; ++k)
      if ((uint64_t)m->conn[k] >= m->n_vertices)
        return avm_fail(p->ctx, AVM_ERR_FORMAT, "%s: PLY face %llu uses vertex %lld but the file has %llu vertices",
                        p->path, (unsigned long long)f + 1, (long long)m->conn[k], (unsigned long long)m->n_vertices);
  if (!m->xyz) return avm_fail(p->ctx, AVM_ERR_FORMAT, "%s: the PLY header declares no vertex element", p->path);
  return AVM_OK;
}

AvmStatus avm_ply_parse(AvmContext* ctx, const char* path, const char* data, size_t size, AvmPlyMesh* out) {
  memset(out, 0, sizeof *out);
  Ply* p = (Ply*)calloc(1, sizeof(Ply));
  if (!p) return avm_fail(ctx, AVM_ERR_NO_MEMORY, "%s: out of memory", path);
  p->ctx = ctx;
  p->path = path;
  p->b = (const unsigned char*)data;
  p->n = size;
  p->lim = avm_context_limits(ctx);
  AvmStatus st = read_header(p);
  if (st == AVM_OK) st = read_body(p, out);
  free(p);
  return st;
}

AvmStatus avm_ply_read(AvmContext* ctx, const char* path, AvmPlyMesh* out) {
  memset(out, 0, sizeof *out);
  char* data = NULL;
  size_t size = 0;
  AvmStatus st = avm_read_file(ctx, path, avm_mesh_file_byte_cap(ctx), &data, &size);
  if (st != AVM_OK) return st;
  st = avm_ply_parse(ctx, path, data, size, out);
  free(data);
  return st;
}

void avm_ply_free(AvmPlyMesh* mesh) {
  if (!mesh) return;
  free(mesh->xyz);
  free(mesh->offsets);
  free(mesh->conn);
  memset(mesh, 0, sizeof *mesh);
}
