/* avm batch: one case's steps (the per-case command `avm batch-case`), resumable: each step
 * leaves OUT/cases/<id>/<step>.done.json (written atomically after its outputs) naming its
 * command, inputs and outputs; a step is skipped when that marker is for the same command and
 * every output exists and is at least as new as every input. */
#define _POSIX_C_SOURCE 200809L
#include <cjson/cJSON.h>
#include <errno.h>
#include <fcntl.h>
#include <spawn.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "avm_cli.h"
#include "batch.h"

extern char** environ;

/* The command as one string, without argv[0] (the executable may move between runs). */
static void command_text(const Step* s, char* buf, size_t n) {
  size_t used = 0;
  buf[0] = '\0';
  for (int i = 1; i < s->argc && used < n; ++i)
    used += (size_t)snprintf(buf + used, n - used, "%s%s", i > 1 ? " " : "", s->argv[i]);
}

static int64_t mtime_ns(const char* path) {
  struct stat sb;
  if (stat(path, &sb) != 0) return -1;
  return (int64_t)sb.st_mtim.tv_sec * 1000000000 + sb.st_mtim.tv_nsec;
}

static void marker_path(const BatchOptions* o, const BatchCase* c, const Step* s, char* buf, size_t n) {
  char name[128];
  snprintf(name, sizeof name, "%s.done.json", s->name);
  batch_case_file(o, c, name, buf, n);
}

static char* read_text(const char* path) {
  FILE* f = fopen(path, "rb");
  if (!f) return NULL;
  char* buf = NULL;
  size_t len = 0, cap = 0;
  for (;;) {
    if (len + 4096 + 1 > cap) {
      cap = cap ? 2 * cap : 8192;
      char* g = (char*)realloc(buf, cap);
      if (!g) {
        free(buf);
        fclose(f);
        return NULL;
      }
      buf = g;
    }
    size_t got = fread(buf + len, 1, 4096, f);
    len += got;
    if (got == 0) break;
  }
  fclose(f);
  buf[len] = '\0';
  return buf;
}

static int step_up_to_date(const BatchOptions* o, const BatchCase* c, const Step* s) {
  if (o->force) return 0;
  char path[BATCH_PATH], command[16384];
  marker_path(o, c, s, path, sizeof path);
  char* text = read_text(path);
  cJSON* j = text ? cJSON_Parse(text) : NULL;
  free(text);
  command_text(s, command, sizeof command);
  const cJSON* cmd = cJSON_GetObjectItemCaseSensitive(j, "command");
  int fresh = cJSON_IsString(cmd) && strcmp(cmd->valuestring, command) == 0;
  cJSON_Delete(j);
  int64_t newest_input = 0, oldest_output = INT64_MAX;
  for (int i = 0; fresh && i < s->ninputs; ++i) {
    int64_t t = mtime_ns(s->inputs[i]);
    if (t < 0) fresh = 0; /* an input vanished: run (and fail with its message) */
    if (t > newest_input) newest_input = t;
  }
  for (int i = 0; fresh && i < s->noutputs; ++i) {
    int64_t t = mtime_ns(s->outputs[i]);
    if (t < 0) fresh = 0;
    if (t < oldest_output) oldest_output = t;
  }
  return fresh && oldest_output >= newest_input;
}

int batch_case_up_to_date(const BatchOptions* o, const BatchCase* c) {
  Plan* p = (Plan*)malloc(sizeof *p);
  if (!p) return 0;
  int ok = batch_plan_case(o, c, p) == 0;
  for (int i = 0; ok && i < p->count; ++i) ok = step_up_to_date(o, c, &p->steps[i]);
  free(p);
  return ok;
}

/* Write text to path atomically (temporary file in the same folder, then rename). */
static int write_atomic(const char* path, const char* text) {
  char tmp[BATCH_PATH + 64];
  snprintf(tmp, sizeof tmp, "%s.tmp-%ld", path, (long)getpid());
  FILE* f = fopen(tmp, "w");
  if (!f) return -1;
  int bad = fputs(text, f) < 0;
  bad |= fclose(f) != 0;
  if (bad || rename(tmp, path) != 0) {
    remove(tmp);
    return -1;
  }
  return 0;
}

static int write_marker(const BatchOptions* o, const BatchCase* c, const Step* s, double seconds) {
  char path[BATCH_PATH], command[16384];
  marker_path(o, c, s, path, sizeof path);
  command_text(s, command, sizeof command);
  cJSON* j = cJSON_CreateObject();
  cJSON_AddStringToObject(j, "step", s->name);
  cJSON_AddStringToObject(j, "command", command);
  cJSON* in = cJSON_AddArrayToObject(j, "inputs");
  for (int i = 0; i < s->ninputs; ++i) cJSON_AddItemToArray(in, cJSON_CreateString(s->inputs[i]));
  cJSON* out = cJSON_AddArrayToObject(j, "outputs");
  for (int i = 0; i < s->noutputs; ++i) cJSON_AddItemToArray(out, cJSON_CreateString(s->outputs[i]));
  cJSON_AddNumberToObject(j, "seconds", seconds);
  cJSON_AddNumberToObject(j, "finished_unix", (double)time(NULL));
  char* text = cJSON_Print(j);
  int rc = text ? write_atomic(path, text) : -1;
  free(text);
  cJSON_Delete(j);
  return rc;
}

/* The step's error: the last line of its log output that says "error:", else the last line. */
static void error_from_log(off_t from, char* err, size_t n) {
  off_t end = lseek(STDOUT_FILENO, 0, SEEK_END);
  err[0] = '\0';
  if (end <= from) return;
  size_t len = (size_t)(end - from);
  if (len > 65536) from = end - 65536, len = 65536;
  char* buf = (char*)malloc(len + 1);
  if (!buf) return;
  ssize_t got = pread(STDOUT_FILENO, buf, len, from);
  if (got <= 0) {
    free(buf);
    return;
  }
  buf[got] = '\0';
  char *last = NULL, *last_error = NULL, *save = NULL;
  for (char* line = strtok_r(buf, "\n", &save); line; line = strtok_r(NULL, "\n", &save)) {
    last = line;
    if (strstr(line, "error:")) last_error = line;
  }
  batch_copy(err, n, last_error ? last_error : last ? last : "");
  free(buf);
}

/* Run one step as a child process sharing our stdout/stderr (the case log). */
static int run_step(const Step* s, char* err, size_t n) {
  char command[16384];
  command_text(s, command, sizeof command);
  printf("--- step %s: avm %s\n", s->name, command);
  fflush(stdout);
  off_t from = lseek(STDOUT_FILENO, 0, SEEK_END);
  pid_t pid;
  int rc = posix_spawn(&pid, s->argv[0], NULL, NULL, s->argv, environ);
  if (rc != 0) {
    snprintf(err, n, "%s: cannot start: %s", s->argv[0], strerror(rc));
    return -1;
  }
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (WIFEXITED(status) && WEXITSTATUS(status) == 0) return 0;
  error_from_log(from, err, n);
  char detail[128];
  if (WIFSIGNALED(status)) snprintf(detail, sizeof detail, "killed by signal %d", WTERMSIG(status));
  else snprintf(detail, sizeof detail, "exit %d", WIFEXITED(status) ? WEXITSTATUS(status) : -1);
  if (!err[0]) snprintf(err, n, "avm %s: %s", s->argv[1], detail);
  else {
    size_t len = strlen(err); /* append " (detail)" */
    if (len + strlen(detail) + 4 < n) {
      err[len] = ' ', err[len + 1] = '(';
      batch_copy(err + len + 2, n - len - 2, detail);
      len = strlen(err);
      err[len] = ')', err[len + 1] = '\0';
    }
  }
  return -1;
}

int batch_case_run(const BatchOptions* o, const BatchCase* c) {
  char dir[BATCH_PATH], log[BATCH_PATH], json[BATCH_PATH];
  if (batch_case_dir(o, c, dir, sizeof dir) != 0) {
    fprintf(stderr, "avm batch-case: error: %s: cannot create the case folder\n", dir);
    return -1;
  }
  batch_case_file(o, c, "log.txt", log, sizeof log);
  int fd = open(log, O_RDWR | O_CREAT | O_APPEND, 0644); /* read back for the error line */
  if (fd < 0 || dup2(fd, STDOUT_FILENO) < 0 || dup2(fd, STDERR_FILENO) < 0) {
    fprintf(stderr, "avm batch-case: error: %s: cannot write the case log\n", log);
    return -1;
  }
  close(fd);
  setvbuf(stdout, NULL, _IOLBF, 0);
  time_t now = time(NULL);
  char stamp[64];
  strftime(stamp, sizeof stamp, "%Y-%m-%dT%H:%M:%SZ", gmtime(&now));
  printf("=== avm batch-case %s (%s) at %s, pid %ld\n", c->id, o->steps_text, stamp, (long)getpid());
  Plan* p = (Plan*)malloc(sizeof *p);
  cJSON* j = cJSON_CreateObject();
  cJSON_AddStringToObject(j, "case_id", c->id);
  cJSON* steps = cJSON_AddArrayToObject(j, "steps");
  char err[2048] = "";
  double t0 = avm_cli_now();
  int failed = !p || batch_plan_case(o, c, p) != 0;
  if (failed) batch_copy(err, sizeof err, p ? p->error : "out of memory");
  for (int i = 0; !failed && i < p->count; ++i) {
    const Step* s = &p->steps[i];
    cJSON* js = cJSON_CreateObject();
    cJSON_AddStringToObject(js, "step", s->name);
    cJSON_AddItemToArray(steps, js);
    if (step_up_to_date(o, c, s)) {
      printf("--- step %s: up to date, skipped\n", s->name);
      cJSON_AddStringToObject(js, "status", "skipped");
      continue;
    }
    char marker[BATCH_PATH];
    marker_path(o, c, s, marker, sizeof marker);
    remove(marker); /* a failed rerun must not leave the old marker claiming success */
    double ts = avm_cli_now();
    failed = run_step(s, err, sizeof err) != 0;
    double secs = avm_cli_now() - ts;
    if (!failed && write_marker(o, c, s, secs) != 0) {
      snprintf(err, sizeof err, "%.1900s: cannot write the done-marker", marker);
      failed = 1;
    }
    cJSON_AddStringToObject(js, "status", failed ? "failed" : "ran");
    cJSON_AddNumberToObject(js, "seconds", secs);
    printf("--- step %s: %s in %.2f s\n", s->name, failed ? "FAILED" : "ok", secs);
  }
  cJSON_AddStringToObject(j, "status", failed ? "failed" : "ok");
  cJSON_AddStringToObject(j, "error", err);
  cJSON_AddNumberToObject(j, "seconds", avm_cli_now() - t0);
  cJSON_AddNumberToObject(j, "finished_unix", (double)time(NULL));
  cJSON_AddStringToObject(j, "log", log);
  const char* array_job = getenv("SLURM_ARRAY_JOB_ID"); /* where it ran, under Slurm */
  const char* array_task = getenv("SLURM_ARRAY_TASK_ID");
  if (array_job) cJSON_AddStringToObject(j, "slurm_array_job_id", array_job);
  if (array_task) cJSON_AddStringToObject(j, "slurm_array_task_id", array_task);
  char* text = cJSON_Print(j);
  batch_case_file(o, c, "case.json", json, sizeof json);
  if (!text || write_atomic(json, text) != 0) {
    fprintf(stderr, "avm batch-case: error: %s: cannot write\n", json);
    failed = 1;
  }
  printf("=== case %s: %s%s%s\n", c->id, failed ? "FAILED: " : "ok", failed ? err : "", "");
  free(text);
  cJSON_Delete(j);
  free(p);
  return failed ? -1 : 0;
}

int batch_case_status(const BatchOptions* o, const BatchCase* c, char* error, size_t n, double* finished) {
  char path[BATCH_PATH];
  batch_case_file(o, c, "case.json", path, sizeof path);
  char* text = read_text(path);
  cJSON* j = text ? cJSON_Parse(text) : NULL;
  free(text);
  const cJSON* st = cJSON_GetObjectItemCaseSensitive(j, "status");
  const cJSON* er = cJSON_GetObjectItemCaseSensitive(j, "error");
  const cJSON* fi = cJSON_GetObjectItemCaseSensitive(j, "finished_unix");
  int rc = -1;
  if (cJSON_IsString(st)) rc = strcmp(st->valuestring, "ok") == 0;
  if (error) batch_copy(error, n, cJSON_IsString(er) ? er->valuestring : "");
  if (finished) *finished = cJSON_IsNumber(fi) ? fi->valuedouble : 0;
  cJSON_Delete(j);
  return rc;
}
