/* avm batch: what both executors (batch_local.c, batch_slurm.c) share: the per-case command
 * line they run and the progress display on stderr. */
#include <stdio.h>
#include <string.h>

#include "batch.h"

int batch_case_argv(const BatchOptions* o, const char* index, char* argv[], int max, char* storage, size_t n) {
  const char* items[32];
  int k = 0;
  items[k++] = o->self, items[k++] = "batch-case";
  items[k++] = "--manifest", items[k++] = o->manifest, items[k++] = "--out", items[k++] = o->out;
  items[k++] = "--steps", items[k++] = o->steps_text;
  if (o->template_path) items[k++] = "--template", items[k++] = o->template_path;
  if (o->model) items[k++] = "--model", items[k++] = o->model;
  if (o->export_format) items[k++] = "--export-format", items[k++] = o->export_format;
  if (o->force) items[k++] = "--force";
  items[k++] = "--index", items[k++] = index;
  size_t used = 0;
  int argc = 0;
  for (int i = 0; i < k && argc < max - 1; ++i) {
    size_t len = strlen(items[i]) + 1;
    if (used + len > n) break;
    memcpy(storage + used, items[i], len);
    argv[argc++] = storage + used;
    used += len;
  }
  argv[argc] = NULL;
  return argc;
}

void batch_progress_begin(BatchProgress* p, int total) {
  snprintf(p->label, sizeof p->label, "batch %d cases", total);
  avm_progress_begin(&p->bar, p->label);
}

void batch_progress_case(BatchProgress* p, const BatchOptions* o, const BatchCase* c, int done, int failed, int total) {
  char error[1024] = "";
  int st = c ? batch_case_status(o, c, error, sizeof error, NULL) : 1;
  if (c) {
    if (p->bar.is_tty) fprintf(stderr, "\r\033[K");
    if (st == 1) fprintf(stderr, "  %-20s ok\n", c->id);
    else fprintf(stderr, "  %-20s FAILED: %s\n", c->id, st < 0 ? "no case.json (see DIR/logs)" : error);
  }
  char detail[128];
  snprintf(detail, sizeof detail, "%d/%d done, %d failed", done, total, failed);
  avm_progress_update(&p->bar, total ? (double)done / total : 1.0, detail);
}

void batch_progress_end(BatchProgress* p, int done, int failed, int total) {
  char detail[128];
  snprintf(detail, sizeof detail, "%d/%d cases ran, %d failed", done, total, failed);
  avm_progress_end(&p->bar, detail);
}
