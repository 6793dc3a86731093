/* avm batch: the aggregated report of OUT/cases/<id>/ (evaluate and measure JSON) as
 * OUT/report.csv (one row per case), OUT/summary.csv and OUT/report.md (n, mean, std, min, max). */
#define _POSIX_C_SOURCE 200809L
#include <cjson/cJSON.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "avm_cli.h"
#include "batch.h"

#define MAX_METRICS 512

typedef struct Table {
  char* names[MAX_METRICS];
  int count;
  double* values; /* [case][MAX_METRICS], NAN = absent */
} Table;

static int metric_index(Table* t, const char* name) {
  for (int i = 0; i < t->count; ++i)
    if (strcmp(t->names[i], name) == 0) return i;
  if (t->count >= MAX_METRICS) return -1;
  t->names[t->count] = strdup(name);
  return t->names[t->count] ? t->count++ : -1;
}

static void put(Table* t, int row, const char* name, const cJSON* v) {
  if (!cJSON_IsNumber(v)) return;
  int k = metric_index(t, name);
  if (k >= 0) t->values[(size_t)row * MAX_METRICS + k] = v->valuedouble;
}

static cJSON* read_json(const char* path) {
  FILE* f = fopen(path, "rb");
  if (!f) return NULL;
  fseek(f, 0, SEEK_END);
  long n = ftell(f);
  fseek(f, 0, SEEK_SET);
  char* buf = n >= 0 ? (char*)malloc((size_t)n + 1) : NULL;
  cJSON* j = NULL;
  if (buf && fread(buf, 1, (size_t)n, f) == (size_t)n) {
    buf[n] = '\0';
    j = cJSON_Parse(buf);
  }
  free(buf);
  fclose(f);
  return j;
}

/* The metrics of one `avm evaluate --json` file (see avm_evaluate.h), prefixed by the mesh. */
static void add_evaluation(Table* t, int row, const char* src, const cJSON* ev) {
  static const char* const regions[] = {"whole", "wall", "leaflet0", "leaflet1", "leaflet2"};
  static const char* const metrics[] = {"chamfer", "hausdorff", "appd"};
  char name[256];
  const cJSON* rs = cJSON_GetObjectItemCaseSensitive(ev, "regions");
  for (int r = 0; r < 5; ++r) {
    const cJSON* reg = cJSON_GetObjectItemCaseSensitive(rs, regions[r]);
    for (int m = 0; m < 3; ++m) {
      snprintf(name, sizeof name, "%s.%s.%s", src, regions[r], metrics[m]);
      put(t, row, name, cJSON_GetObjectItemCaseSensitive(reg, metrics[m]));
    }
  }
  const cJSON* whole = cJSON_GetObjectItemCaseSensitive(rs, "whole");
  snprintf(name, sizeof name, "%s.whole.inverted_cells", src);
  put(t, row, name, cJSON_GetObjectItemCaseSensitive(whole, "inverted_cells"));
  const cJSON* q;
  cJSON_ArrayForEach(q, cJSON_GetObjectItemCaseSensitive(whole, "quality")) {
    snprintf(name, sizeof name, "%s.quality.%s.median", src, q->string);
    put(t, row, name, cJSON_GetObjectItemCaseSensitive(q, "median"));
  }
  snprintf(name, sizeof name, "%s.hinge_error_mean", src);
  put(t, row, name, cJSON_GetObjectItemCaseSensitive(ev, "hinge_error_mean"));
  snprintf(name, sizeof name, "%s.commissure_error_mean", src);
  put(t, row, name, cJSON_GetObjectItemCaseSensitive(ev, "commissure_error_mean"));
  double sum = 0;
  int n = 0;
  const cJSON* lm;
  cJSON_ArrayForEach(lm, cJSON_GetObjectItemCaseSensitive(ev, "landmarks")) {
    const cJSON* e = cJSON_GetObjectItemCaseSensitive(lm, "error_to_point");
    if (cJSON_IsNumber(e)) sum += e->valuedouble, ++n;
  }
  if (n) {
    cJSON* mean = cJSON_CreateNumber(sum / n);
    snprintf(name, sizeof name, "%s.landmark_error_to_point_mean", src);
    put(t, row, name, mean);
    cJSON_Delete(mean);
  }
}

/* The scalar measures of one `avm measure --json` file. */
static void add_measures(Table* t, int row, const char* src, const cJSON* m) {
  char name[256];
  const cJSON* v;
  cJSON_ArrayForEach(v, m) {
    snprintf(name, sizeof name, "%s.measure.%s", src, v->string);
    put(t, row, name, v);
  }
}

static void csv_field(FILE* f, const char* s) {
  if (!strpbrk(s, ",\"\n")) {
    fputs(s, f);
    return;
  }
  fputc('"', f);
  for (; *s; ++s) {
    if (*s == '"') fputc('"', f);
    fputc(*s == '\n' ? ' ' : *s, f);
  }
  fputc('"', f);
}

static FILE* open_temp(const char* path, char* tmp, size_t n) {
  snprintf(tmp, n, "%s.tmp", path);
  return fopen(tmp, "w");
}

static int close_rename(FILE* f, const char* tmp, const char* path) {
  int bad = ferror(f) | (fclose(f) != 0);
  if (bad || rename(tmp, path) != 0) {
    remove(tmp);
    fprintf(stderr, "avm batch: error: %s: cannot write\n", path);
    return -1;
  }
  return 0;
}

typedef struct Stat {
  int n;
  double mean, std, min, max;
} Stat;

static Stat column_stat(const Table* t, int rows, int k) {
  Stat s = {0, 0, 0, INFINITY, -INFINITY};
  double sum = 0, sq = 0;
  for (int r = 0; r < rows; ++r) {
    double v = t->values[(size_t)r * MAX_METRICS + k];
    if (isnan(v)) continue;
    ++s.n, sum += v;
    if (v < s.min) s.min = v;
    if (v > s.max) s.max = v;
  }
  if (!s.n) return s;
  s.mean = sum / s.n;
  for (int r = 0; r < rows; ++r) {
    double v = t->values[(size_t)r * MAX_METRICS + k];
    if (!isnan(v)) sq += (v - s.mean) * (v - s.mean);
  }
  s.std = s.n > 1 ? sqrt(sq / (s.n - 1)) : 0.0; /* sample standard deviation */
  return s;
}

int batch_report(const BatchOptions* o, const BatchManifest* m, double started) {
  Table t;
  memset(&t, 0, sizeof t);
  t.values = (double*)malloc((size_t)m->count * MAX_METRICS * sizeof(double));
  int* status = (int*)calloc((size_t)m->count, sizeof(int));
  char(*errors)[512] = (char(*)[512])calloc((size_t)m->count, 512);
  if (!t.values || !status || !errors) {
    free(t.values), free(status), free(errors);
    return -1;
  }
  for (size_t i = 0; i < (size_t)m->count * MAX_METRICS; ++i) t.values[i] = NAN;
  static const char* const sources[] = {"fit", "infer", "mesh"};
  int failed = 0, ok = 0;
  for (int r = 0; r < m->count; ++r) {
    const BatchCase* c = &m->cases[r];
    double finished = 0;
    status[r] = batch_case_status(o, c, errors[r], sizeof errors[r], &finished);
    if (status[r] < 0) snprintf(errors[r], sizeof errors[r], "no result (no case.json; see logs/%d.out)", r);
    else if (status[r] == 1 && started > 0 && finished < started - 1 && !batch_case_up_to_date(o, c)) {
      status[r] = -1;
      snprintf(errors[r], sizeof errors[r], "no result from this run (see logs/%d.out)", r);
    }
    if (status[r] == 1) ++ok;
    else ++failed;
    for (int s = 0; s < 3; ++s) {
      char file[64], path[BATCH_PATH];
      snprintf(file, sizeof file, "%s.eval.json", sources[s]);
      batch_case_file(o, c, file, path, sizeof path);
      cJSON* j = read_json(path);
      if (j) add_evaluation(&t, r, sources[s], j);
      cJSON_Delete(j);
      snprintf(file, sizeof file, "%s.measure.json", sources[s]);
      batch_case_file(o, c, file, path, sizeof path);
      j = read_json(path);
      if (j) add_measures(&t, r, sources[s], j);
      cJSON_Delete(j);
    }
  }
  char path[BATCH_PATH + 32], tmp[BATCH_PATH + 64];
  int rc = 0;
  /* report.csv: one row per case */
  snprintf(path, sizeof path, "%s/report.csv", o->out);
  FILE* f = open_temp(path, tmp, sizeof tmp);
  if (!f) return fprintf(stderr, "avm batch: error: %s: cannot write\n", path), free(t.values), free(status), free(errors), -1;
  fprintf(f, "case_id,status,error");
  for (int k = 0; k < t.count; ++k) fprintf(f, ",%s", t.names[k]);
  fputc('\n', f);
  for (int r = 0; r < m->count; ++r) {
    csv_field(f, m->cases[r].id);
    fprintf(f, ",%s,", status[r] == 1 ? "ok" : "failed");
    csv_field(f, status[r] == 1 ? "" : errors[r]);
    for (int k = 0; k < t.count; ++k) {
      double v = t.values[(size_t)r * MAX_METRICS + k];
      if (isnan(v)) fputc(',', f);
      else fprintf(f, ",%.6g", v);
    }
    fputc('\n', f);
  }
  rc |= close_rename(f, tmp, path);
  /* summary.csv */
  snprintf(path, sizeof path, "%s/summary.csv", o->out);
  f = open_temp(path, tmp, sizeof tmp);
  if (f) {
    fprintf(f, "metric,n,mean,std,min,max\n");
    for (int k = 0; k < t.count; ++k) {
      Stat s = column_stat(&t, m->count, k);
      fprintf(f, "%s,%d,%.6g,%.6g,%.6g,%.6g\n", t.names[k], s.n, s.mean, s.std, s.min, s.max);
    }
    rc |= close_rename(f, tmp, path);
  } else rc = -1;
  /* report.md */
  snprintf(path, sizeof path, "%s/report.md", o->out);
  f = open_temp(path, tmp, sizeof tmp);
  if (f) {
    fprintf(f, "# avm batch report\n\nManifest `%s`, steps `%s`: %d cases, %d ok, %d failed.\n\n", o->manifest,
            o->steps_text, m->count, ok, failed);
    if (t.count) {
      fprintf(f, "## Metrics across cases (mm unless noted; std: sample)\n\n| metric | n | mean | std | min | max |\n"
                 "|---|---:|---:|---:|---:|---:|\n");
      for (int k = 0; k < t.count; ++k) {
        Stat s = column_stat(&t, m->count, k);
        fprintf(f, "| %s | %d | %.4g | %.4g | %.4g | %.4g |\n", t.names[k], s.n, s.mean, s.std, s.min, s.max);
      }
    }
    if (failed) {
      fprintf(f, "\n## Failed cases\n\n| case | error |\n|---|---|\n");
      for (int r = 0; r < m->count; ++r)
        if (status[r] != 1) {
          fprintf(f, "| %s | ", m->cases[r].id);
          for (const char* p = errors[r]; *p; ++p) fputs(*p == '|' ? "\\|" : (char[]){*p, 0}, f);
          fprintf(f, " |\n");
        }
    }
    fprintf(f, "\nPer case: `report.csv`; logs: `cases/<id>/log.txt`.\n");
    rc |= close_rename(f, tmp, path);
  } else rc = -1;
  fprintf(stderr, "avm batch: %d ok, %d failed; report %s/report.md, %s/report.csv, %s/summary.csv\n", ok, failed,
          o->out, o->out, o->out);
  for (int r = 0; r < m->count; ++r)
    if (status[r] != 1) fprintf(stderr, "  failed: %s: %s\n", m->cases[r].id, errors[r]);
  for (int k = 0; k < t.count; ++k) free(t.names[k]);
  free(t.values);
  free(status);
  free(errors);
  return rc ? -1 : failed;
}
