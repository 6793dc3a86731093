/* avm batch: a cohort through fit / infer / evaluate / export / measure, one job per case
 * (local worker processes or a Slurm job array), resumable, with an aggregated report.
 * avm batch-case: the per-case command both executors run. */
#define _XOPEN_SOURCE 700
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "avm_cli.h"
#include "batch.h"

static const char* const kBatchOptions[] = {"manifest=", "steps=", "out=", "jobs=", "executor=", "partition=",
                                            "time=", "mem=", "template=", "model=", "export-format=", "force",
                                            "poll=", "no-wait", "report-only", "help", NULL};
static const char* const kCaseOptions[] = {"manifest=", "steps=", "out=", "index=", "template=", "model=",
                                           "export-format=", "force", "help", NULL};

static void print_help(void) {
  printf(
      "usage: avm batch --manifest cohort.csv --steps fit,infer,evaluate,export --out DIR\n"
      "                 [--jobs N] [--executor local|slurm [--partition P] [--time T] [--mem M]]\n"
      "                 [--template T.vtp] [--model M.onnx] [--export-format inp|feb|vtu] [--force]\n"
      "                 [--no-wait | --report-only] [--poll SECONDS]\n\n"
      "Runs every case of a cohort, one job per case: locally with N worker processes, or as a\n"
      "Slurm job array (sbatch; waits with squeue), both running `avm batch-case ... --index I`.\n"
      "Then aggregates the evaluate/measure JSON of all cases into DIR/report.csv (one row per\n"
      "case), DIR/summary.csv and DIR/report.md (n, mean, std, min, max per metric; failed cases\n"
      "with their error). Exit 0 when every case succeeded, 1 when some failed (the others run).\n\n"
      "Manifest: CSV with a header row; '#' lines and blank lines are skipped; double quotes allowed.\n"
      "  case_id (or case, id)   unique name, letters digits _ - .; the output folder's name\n"
      "  case_dir (or dir)       case folder: fit's inputs (surfaces, curves, landmarks), evaluate's\n"
      "                          target surfaces when there is no reference, default CT\n"
      "  ct                      CT for infer (default case_dir/ct.nii.gz)\n"
      "  reference (or truth)    ground-truth quad mesh: evaluate --reference (APPD, landmarks)\n"
      "  mesh                    existing mesh for evaluate/export/measure when --steps has no fit/infer\n"
      "  Relative paths are relative to the manifest's folder; other columns are ignored, so\n"
      "  `avm synth`'s DIR/manifest.csv (case,split,dir) is a manifest.\n\n"
      "Steps (run in this order per case): fit -> fit.vtp; infer -> infer.vtp; evaluate -> <mesh>.eval.json\n"
      "for each of them (against reference, else the case's surfaces); export -> <mesh>.<format> and\n"
      "measure -> <mesh>.measure.json of the first mesh. Without fit/infer the meshes of an earlier\n"
      "run in DIR are used, else the manifest's mesh.\n\n"
      "Outputs: DIR/cases/<id>/ holds the outputs, log.txt (every run appends), case.json (status,\n"
      "error, step times) and <step>.done.json per step (written atomically after the step). A step\n"
      "is skipped when its marker is for the same command and its outputs exist and are newer than\n"
      "its inputs; --force reruns everything. DIR/logs/<index>.out: the worker's own output.\n\n"
      "  --jobs N          local worker processes (default 1)\n"
      "  --executor E      local (default) or slurm\n"
      "  --partition P --time T --mem M   sbatch --partition/--time/--mem (slurm; per case)\n"
      "  --no-wait         slurm: submit and exit; `avm batch ... --report-only` later\n"
      "  --report-only     only aggregate the report of DIR\n"
      "  --poll S          slurm: seconds between squeue polls (default 2)\n");
}

static int parse_common(const char* cmd, int argc, char** argv, BatchOptions* o) {
  memset(o, 0, sizeof *o);
  const char* manifest = avm_cli_option(argc, argv, "manifest", NULL);
  const char* out = avm_cli_option(argc, argv, "out", NULL);
  const char* steps = avm_cli_option(argc, argv, "steps", NULL);
  if (!manifest || !out || !steps) return avm_cli_usage_error(cmd, "--manifest, --steps and --out are required"), 0;
  char err[256];
  o->steps = batch_parse_steps(steps, err, sizeof err);
  if (!o->steps) return avm_cli_usage_error(cmd, "%s", err), 0;
  snprintf(o->steps_text, sizeof o->steps_text, "%s", steps);
  if (!realpath(manifest, o->manifest))
    return fprintf(stderr, "avm %s: error: %s: cannot open the manifest\n", cmd, manifest), 0;
  if (avm_cli_mkdirs(out) != 0 || !realpath(out, o->out))
    return fprintf(stderr, "avm %s: error: %s: cannot create the output folder\n", cmd, out), 0;
  ssize_t n = readlink("/proc/self/exe", o->self, sizeof o->self - 1);
  if (n <= 0) snprintf(o->self, sizeof o->self, "%s", argv[0]); /* no /proc: argv[0] */
  else o->self[n] = '\0';
  o->template_path = avm_cli_option(argc, argv, "template", NULL);
  o->model = avm_cli_option(argc, argv, "model", NULL);
  o->export_format = avm_cli_option(argc, argv, "export-format", NULL);
  if (o->export_format && strcmp(o->export_format, "inp") != 0 && strcmp(o->export_format, "feb") != 0 &&
      strcmp(o->export_format, "vtu") != 0)
    return avm_cli_usage_error(cmd, "--export-format must be inp, feb or vtu, got '%s'", o->export_format), 0;
  o->force = avm_cli_flag(argc, argv, "force");
  o->jobs = 1;
  o->executor = "local";
  o->poll_seconds = 2.0;
  return 1;
}

int batch_pending(const BatchOptions* o, const BatchManifest* m, int* pending) {
  int count = 0;
  for (int i = 0; i < m->count; ++i)
    if (o->force || !batch_case_up_to_date(o, &m->cases[i])) pending[count++] = i;
  return count;
}

int avm_cmd_batch_case(int argc, char** argv) {
  if (avm_cli_flag(argc, argv, "help")) {
    printf("usage: avm batch-case --manifest M --steps S --out DIR --index I [batch options]\n"
           "One case (row I, from 0) of `avm batch` (see avm batch --help); the executors run it.\n");
    return AVM_EXIT_OK;
  }
  if (!avm_cli_check_options("batch-case", argc, argv, kCaseOptions)) return AVM_EXIT_USAGE;
  BatchOptions o;
  if (!parse_common("batch-case", argc, argv, &o)) return AVM_EXIT_USAGE;
  const char* index_text = avm_cli_option(argc, argv, "index", NULL);
  long index;
  if (!index_text) return avm_cli_usage_error("batch-case", "--index is required");
  if (!avm_cli_parse_int("batch-case", "index", index_text, 0, INT_MAX, &index)) return AVM_EXIT_USAGE;
  BatchManifest m;
  char err[1024];
  if (batch_manifest_read(o.manifest, &m, err, sizeof err) != 0) {
    fprintf(stderr, "avm batch-case: error: %s\n", err);
    return AVM_EXIT_FAILURE;
  }
  if (index >= m.count) {
    fprintf(stderr, "avm batch-case: error: %s: --index %ld but the manifest has %d cases\n", o.manifest, index,
            m.count);
    batch_manifest_free(&m);
    return AVM_EXIT_USAGE;
  }
  int rc = batch_case_run(&o, &m.cases[index]) == 0 ? AVM_EXIT_OK : AVM_EXIT_FAILURE;
  batch_manifest_free(&m);
  return rc;
}

int avm_cmd_batch(int argc, char** argv) {
  if (avm_cli_flag(argc, argv, "help")) {
    print_help();
    return AVM_EXIT_OK;
  }
  if (!avm_cli_check_options("batch", argc, argv, kBatchOptions)) return AVM_EXIT_USAGE;
  BatchOptions o;
  if (!parse_common("batch", argc, argv, &o)) return AVM_EXIT_USAGE;
  const char* jobs = avm_cli_option(argc, argv, "jobs", NULL);
  long nj = 1;
  if (jobs && !avm_cli_parse_int("batch", "jobs", jobs, 1, 1024, &nj)) return AVM_EXIT_USAGE;
  o.jobs = (int)nj;
  const char* executor = avm_cli_option(argc, argv, "executor", NULL);
  if (executor) o.executor = executor;
  if (strcmp(o.executor, "local") != 0 && strcmp(o.executor, "slurm") != 0)
    return avm_cli_usage_error("batch", "--executor must be local or slurm, got '%s'", o.executor);
  o.partition = avm_cli_option(argc, argv, "partition", NULL);
  o.time = avm_cli_option(argc, argv, "time", NULL);
  o.mem = avm_cli_option(argc, argv, "mem", NULL);
  if ((o.partition || o.time || o.mem) && strcmp(o.executor, "slurm") != 0)
    return avm_cli_usage_error("batch", "--partition, --time and --mem apply to --executor slurm");
  const char* poll = avm_cli_option(argc, argv, "poll", NULL);
  if (poll && !avm_cli_parse_double("batch", "poll", poll, 0.05, 3600, &o.poll_seconds)) return AVM_EXIT_USAGE;
  o.no_wait = avm_cli_flag(argc, argv, "no-wait");
  int report_only = avm_cli_flag(argc, argv, "report-only");
  if (o.no_wait && strcmp(o.executor, "slurm") != 0) return avm_cli_usage_error("batch", "--no-wait applies to slurm");

  BatchManifest m;
  char err[1024];
  if (batch_manifest_read(o.manifest, &m, err, sizeof err) != 0) {
    fprintf(stderr, "avm batch: error: %s\n", err);
    return AVM_EXIT_FAILURE;
  }
  double started = (double)time(NULL);
  int rc = AVM_EXIT_OK;
  if (!report_only) {
    int* pending = (int*)malloc((size_t)m.count * sizeof(int));
    if (!pending) {
      batch_manifest_free(&m);
      return AVM_EXIT_FAILURE;
    }
    int count = batch_pending(&o, &m, pending);
    fprintf(stderr, "avm batch: %d cases, %d up to date, %d to run (%s executor%s)\n", m.count, m.count - count,
            count, o.executor, strcmp(o.executor, "local") == 0 ? (o.jobs > 1 ? ", parallel" : ", 1 worker") : "");
    int ex = 0;
    if (count > 0) ex = strcmp(o.executor, "slurm") == 0 ? batch_run_slurm(&o, &m, pending, count)
                                                        : batch_run_local(&o, &m, pending, count);
    free(pending);
    if (ex != 0) rc = AVM_EXIT_FAILURE;
    if (ex == 0 && o.no_wait) {
      batch_manifest_free(&m);
      return AVM_EXIT_OK;
    }
    if (ex != 0) {
      batch_manifest_free(&m);
      return rc;
    }
  } else {
    started = 0;
  }
  int failed = batch_report(&o, &m, started);
  if (failed != 0) rc = AVM_EXIT_FAILURE;
  batch_manifest_free(&m);
  return rc;
}
