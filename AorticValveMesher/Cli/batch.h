/* avm batch: cohort orchestration shared by cmd_batch.c (options, the command), batch_manifest.c
 * (the CSV), batch_plan.c (a case's steps and their files), batch_case.c (running them,
 * resumable), batch_exec.c (what the executors share: the per-case command line, progress),
 * batch_local.c and batch_slurm.c (the executors) and batch_report.c (the aggregated report).
 * Dependencies run one way: cmd_batch.c -> executors -> batch_exec.c, batch_case.c. */
#ifndef AVM_BATCH_H
#define AVM_BATCH_H

#include <stddef.h>

#include "avm_cli.h"

#define BATCH_PATH 4096

/* The steps, run in this order; a bit each in BatchOptions.steps. */
enum { BATCH_FIT = 1, BATCH_INFER = 2, BATCH_EVALUATE = 4, BATCH_EXPORT = 8, BATCH_MEASURE = 16 };

/* One manifest row. Paths are as resolved against the manifest's folder. */
typedef struct BatchCase {
  char id[128];
  char dir[BATCH_PATH];       /* case folder: fit's inputs, evaluate's surfaces, default CT */
  char ct[BATCH_PATH];        /* CT for infer (default dir/ct.nii.gz) */
  char reference[BATCH_PATH]; /* ground-truth quad mesh for evaluate ("" = dir's surfaces) */
  char mesh[BATCH_PATH];      /* an existing mesh for evaluate/export/measure without fit/infer */
} BatchCase;

typedef struct BatchManifest {
  BatchCase* cases;
  int count;
} BatchManifest;

typedef struct BatchOptions {
  char manifest[BATCH_PATH]; /* absolute */
  char out[BATCH_PATH];      /* absolute */
  char self[BATCH_PATH];     /* the avm executable (/proc/self/exe) */
  char steps_text[128];
  unsigned steps;
  int jobs;
  int force;
  const char *executor, *partition, *time, *mem, *template_path, *model, *export_format;
  double poll_seconds;
  int no_wait;
} BatchOptions;

/* One step of a case: its avm command line, the files it reads and the files it writes. */
#define BATCH_MAX_ARGS 32
#define BATCH_MAX_FILES 64

typedef struct Step {
  char name[64];
  char* argv[BATCH_MAX_ARGS];
  int argc;
  char storage[8 * BATCH_PATH];
  size_t used;
  char inputs[BATCH_MAX_FILES][BATCH_PATH];
  int ninputs;
  char outputs[4][BATCH_PATH];
  int noutputs;
} Step;

typedef struct Plan {
  Step steps[12];
  int count;
  char error[1024];
} Plan;

/* A case's steps in order (batch_plan.c); 0, or -1 with the reason in plan->error. */
int batch_plan_case(const BatchOptions* o, const BatchCase* c, Plan* plan);

/* Copy src into dst (capacity n), cut to n - 1 bytes. */
void batch_copy(char* dst, size_t n, const char* src);

/* Parse the manifest CSV (see cmd_batch.c's help); 0, or -1 with a message naming the file,
 * line and fault in err. */
int batch_manifest_read(const char* path, BatchManifest* out, char* err, size_t err_size);
void batch_manifest_free(BatchManifest* m);

/* "fit,infer,..." to BATCH_* bits; 0 on an unknown or empty step (name in err). */
unsigned batch_parse_steps(const char* text, char* err, size_t err_size);

/* The per-case folder OUT/cases/<id> (created) and a file in it. */
int batch_case_dir(const BatchOptions* o, const BatchCase* c, char* buf, size_t n);
void batch_case_file(const BatchOptions* o, const BatchCase* c, const char* name, char* buf, size_t n);

/* Non-zero when every step of the case has a done-marker for the same command whose outputs
 * exist and are newer than its inputs (nothing to run). */
int batch_case_up_to_date(const BatchOptions* o, const BatchCase* c);

/* Run the case's steps (skipping the up-to-date ones), appending to OUT/cases/<id>/log.txt and
 * writing OUT/cases/<id>/case.json; returns 0 when every step succeeded. */
int batch_case_run(const BatchOptions* o, const BatchCase* c);

/* The per-case command: argv (NULL-terminated, pointers into storage of its own) for
 * `avm batch-case ... --index INDEX`. Returns argc. */
int batch_case_argv(const BatchOptions* o, const char* index, char* argv[], int max, char* storage, size_t n);

/* Cases to run: indices of the manifest rows not up to date (all with --force). */
int batch_pending(const BatchOptions* o, const BatchManifest* m, int* pending);

/* Executors: run the pending cases, show progress; 0 when they all ran (failures included),
 * -1 when the executor itself failed (message printed). */
int batch_run_local(const BatchOptions* o, const BatchManifest* m, const int* pending, int count);
int batch_run_slurm(const BatchOptions* o, const BatchManifest* m, const int* pending, int count);

/* Progress on stderr for the executors: a bar on a terminal, plain lines otherwise; one per run. */
typedef struct BatchProgress {
  AvmProgressBar bar;
  char label[64];
} BatchProgress;
void batch_progress_begin(BatchProgress* p, int total);
/* A case finished (c may be NULL): its line (ok, or FAILED with its error), then the bar. */
void batch_progress_case(BatchProgress* p, const BatchOptions* o, const BatchCase* c, int done, int failed, int total);
void batch_progress_end(BatchProgress* p, int done, int failed, int total);

/* Aggregate the per-case folders OUT/cases/<id> into OUT/report.csv, OUT/summary.csv and OUT/report.md; prints the
 * summary path and failures. started: the batch's start time (a case.json older than it, for
 * a case that ran, counts as "no result"). Returns the number of failed cases, or -1. */
int batch_report(const BatchOptions* o, const BatchManifest* m, double started_wall);

/* Read a case's case.json status: 1 ok, 0 failed (error copied), -1 none. */
int batch_case_status(const BatchOptions* o, const BatchCase* c, char* error, size_t n, double* finished);

#endif
