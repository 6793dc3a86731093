/* avm batch: the cohort manifest (CSV with a header row; see `avm batch --help`). */
#define _POSIX_C_SOURCE 200809L
#include <ctype.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "batch.h"

enum { COL_ID, COL_DIR, COL_CT, COL_REF, COL_MESH, COL_COUNT };
static const char* const kAliases[COL_COUNT][4] = {
    {"case_id", "case", "id", NULL},
    {"case_dir", "dir", NULL, NULL},
    {"ct", NULL, NULL, NULL},
    {"reference", "truth", "ground_truth", NULL},
    {"mesh", NULL, NULL, NULL},
};

/* Split one CSV line into fields (double quotes, "" inside quotes); returns the count or -1. */
static int split_csv(char* line, char** fields, int max) {
  int n = 0;
  char* p = line;
  for (;;) {
    if (n >= max) return -1;
    char* out = p;
    fields[n++] = out;
    if (*p == '"') {
      ++p;
      for (;;) {
        if (*p == '\0') return -1; /* unterminated quote */
        if (*p == '"' && p[1] == '"') {
          *out++ = '"';
          p += 2;
        } else if (*p == '"') {
          ++p;
          break;
        } else {
          *out++ = *p++;
        }
      }
      if (*p != ',' && *p != '\0') return -1;
    } else {
      while (*p && *p != ',') *out++ = *p++;
    }
    int more = *p == ',';
    if (*p) ++p;
    *out = '\0';
    /* trim */
    char* f = fields[n - 1];
    while (isspace((unsigned char)*f)) ++f;
    size_t len = strlen(f);
    while (len && isspace((unsigned char)f[len - 1])) f[--len] = '\0';
    fields[n - 1] = f;
    if (!more) return n;
  }
}

static void resolve(const char* base_dir, const char* path, char* out, size_t n) {
  if (!*path) out[0] = '\0';
  else if (path[0] == '/') snprintf(out, n, "%s", path);
  else snprintf(out, n, "%.2000s/%.2000s", base_dir, path);
}

static int valid_id(const char* id) {
  if (!*id || strcmp(id, ".") == 0 || strcmp(id, "..") == 0) return 0;
  for (const char* p = id; *p; ++p)
    if (!isalnum((unsigned char)*p) && *p != '_' && *p != '-' && *p != '.') return 0;
  return 1;
}

int batch_manifest_read(const char* path, BatchManifest* out, char* err, size_t err_size) {
  memset(out, 0, sizeof *out);
  FILE* f = fopen(path, "r");
  if (!f) {
    snprintf(err, err_size, "%s: cannot open the manifest", path);
    return -1;
  }
  char base[BATCH_PATH];
  snprintf(base, sizeof base, "%s", path);
  char* slash = strrchr(base, '/');
  if (slash) *slash = '\0';
  else snprintf(base, sizeof base, ".");
  int col[COL_COUNT];
  for (int c = 0; c < COL_COUNT; ++c) col[c] = -1;
  int have_header = 0, lineno = 0, cap = 0, rc = 0;
  char line[16384];
  while (fgets(line, sizeof line, f)) {
    ++lineno;
    size_t len = strlen(line);
    if (len == sizeof line - 1 && line[len - 1] != '\n') {
      snprintf(err, err_size, "%s:%d: line too long", path, lineno);
      rc = -1;
      break;
    }
    while (len && (line[len - 1] == '\n' || line[len - 1] == '\r')) line[--len] = '\0';
    char* s = line;
    while (isspace((unsigned char)*s)) ++s;
    if (!*s || *s == '#') continue;
    char* fields[64];
    int nf = split_csv(s, fields, 64);
    if (nf < 0) {
      snprintf(err, err_size, "%s:%d: malformed CSV (unterminated quote or more than 64 columns)", path, lineno);
      rc = -1;
      break;
    }
    if (!have_header) {
      have_header = 1;
      for (int i = 0; i < nf; ++i)
        for (int c = 0; c < COL_COUNT; ++c)
          for (int a = 0; kAliases[c][a]; ++a)
            if (strcasecmp(fields[i], kAliases[c][a]) == 0 && col[c] < 0) col[c] = i;
      if (col[COL_ID] < 0 || (col[COL_DIR] < 0 && col[COL_MESH] < 0)) {
        snprintf(err, err_size, "%s:%d: the header needs a case_id column and a case_dir (or mesh) column", path,
                 lineno);
        rc = -1;
        break;
      }
      continue;
    }
    if (out->count == cap) {
      cap = cap ? 2 * cap : 64;
      BatchCase* grown = (BatchCase*)realloc(out->cases, (size_t)cap * sizeof *grown);
      if (!grown) {
        snprintf(err, err_size, "%s: out of memory", path);
        rc = -1;
        break;
      }
      out->cases = grown;
    }
    BatchCase* c = &out->cases[out->count];
    memset(c, 0, sizeof *c);
    const char* v[COL_COUNT];
    for (int k = 0; k < COL_COUNT; ++k) v[k] = col[k] >= 0 && col[k] < nf ? fields[col[k]] : "";
    if (!valid_id(v[COL_ID]) || strlen(v[COL_ID]) >= sizeof c->id) {
      snprintf(err, err_size, "%s:%d: case_id '%s' must be 1..127 letters, digits, '_', '-' or '.'", path, lineno,
               v[COL_ID]);
      rc = -1;
      break;
    }
    for (int i = 0; i < out->count; ++i)
      if (strcmp(out->cases[i].id, v[COL_ID]) == 0) {
        snprintf(err, err_size, "%s:%d: case_id '%s' appears twice", path, lineno, v[COL_ID]);
        rc = -1;
      }
    if (rc) break;
    if (!*v[COL_DIR] && !*v[COL_MESH]) {
      snprintf(err, err_size, "%s:%d: case '%s' has neither a case_dir nor a mesh", path, lineno, v[COL_ID]);
      rc = -1;
      break;
    }
    snprintf(c->id, sizeof c->id, "%s", v[COL_ID]);
    resolve(base, v[COL_DIR], c->dir, sizeof c->dir);
    resolve(base, v[COL_CT], c->ct, sizeof c->ct);
    if (!c->ct[0] && c->dir[0]) snprintf(c->ct, sizeof c->ct, "%.4000s/ct.nii.gz", c->dir);
    resolve(base, v[COL_REF], c->reference, sizeof c->reference);
    resolve(base, v[COL_MESH], c->mesh, sizeof c->mesh);
    ++out->count;
  }
  fclose(f);
  if (rc == 0 && !have_header) {
    snprintf(err, err_size, "%s: empty manifest (no header row)", path);
    rc = -1;
  }
  if (rc == 0 && out->count == 0) {
    snprintf(err, err_size, "%s: the manifest lists no case", path);
    rc = -1;
  }
  if (rc) batch_manifest_free(out);
  return rc;
}

void batch_manifest_free(BatchManifest* m) {
  free(m->cases);
  m->cases = NULL;
  m->count = 0;
}

unsigned batch_parse_steps(const char* text, char* err, size_t err_size) {
  static const char* const names[] = {"fit", "infer", "evaluate", "export", "measure"};
  unsigned steps = 0;
  char buf[256];
  snprintf(buf, sizeof buf, "%s", text);
  char* save = NULL;
  for (char* t = strtok_r(buf, ",", &save); t; t = strtok_r(NULL, ",", &save)) {
    unsigned bit = 0;
    for (int i = 0; i < 5; ++i)
      if (strcmp(t, names[i]) == 0) bit = 1u << i;
    if (!bit) {
      snprintf(err, err_size, "unknown step '%s' (steps: fit, infer, evaluate, export, measure)", t);
      return 0;
    }
    steps |= bit;
  }
  if (!steps) snprintf(err, err_size, "--steps lists no step");
  return steps;
}
