/* avm batch: the local executor, N worker processes (posix_spawn of `avm batch-case`). */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <fcntl.h>
#include <spawn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

#include "avm_cli.h"
#include "batch.h"

extern char** environ;

/* Start case `index` with stdout/stderr to OUT/logs/<index>.out; the pid, or -1. */
static pid_t start_case(const BatchOptions* o, int index) {
  char index_text[32], storage[4 * BATCH_PATH + 1024], log[BATCH_PATH + 64];
  char* argv[40];
  snprintf(index_text, sizeof index_text, "%d", index);
  batch_case_argv(o, index_text, argv, 40, storage, sizeof storage);
  snprintf(log, sizeof log, "%s/logs/%d.out", o->out, index);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, STDOUT_FILENO, log, O_WRONLY | O_CREAT | O_APPEND, 0644);
  posix_spawn_file_actions_adddup2(&fa, STDOUT_FILENO, STDERR_FILENO);
  posix_spawn_file_actions_addopen(&fa, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  pid_t pid;
  int rc = posix_spawn(&pid, o->self, &fa, NULL, argv, environ);
  posix_spawn_file_actions_destroy(&fa);
  if (rc != 0) {
    fprintf(stderr, "avm batch: error: %s: cannot start a worker: %s\n", o->self, strerror(rc));
    return -1;
  }
  return pid;
}

int batch_run_local(const BatchOptions* o, const BatchManifest* m, const int* pending, int count) {
  char logs[BATCH_PATH + 8];
  snprintf(logs, sizeof logs, "%s/logs", o->out);
  if (avm_cli_mkdirs(logs) != 0) {
    fprintf(stderr, "avm batch: error: %s: cannot create\n", logs);
    return -1;
  }
  int jobs = o->jobs < count ? o->jobs : count;
  pid_t* pids = (pid_t*)calloc((size_t)jobs, sizeof(pid_t));
  int* slot_case = (int*)calloc((size_t)jobs, sizeof(int));
  if (!pids || !slot_case) {
    free(pids);
    free(slot_case);
    return -1;
  }
  int next = 0, running = 0, done = 0, failed = 0, rc = 0;
  BatchProgress progress;
  batch_progress_begin(&progress, count);
  while (done < count) {
    for (int s = 0; s < jobs && next < count && rc == 0; ++s) {
      if (pids[s] > 0) continue;
      pid_t pid = start_case(o, pending[next]);
      if (pid < 0) {
        rc = -1;
        break;
      }
      pids[s] = pid;
      slot_case[s] = pending[next++];
      ++running;
    }
    if (running == 0) break; /* could not start anything */
    int status = 0;
    pid_t pid = waitpid(-1, &status, 0);
    if (pid < 0) {
      if (errno == EINTR) continue;
      break;
    }
    for (int s = 0; s < jobs; ++s) {
      if (pids[s] != pid) continue;
      pids[s] = 0;
      --running;
      ++done;
      if (!(WIFEXITED(status) && WEXITSTATUS(status) == 0)) ++failed;
      batch_progress_case(&progress, o, &m->cases[slot_case[s]], done, failed, count);
    }
  }
  batch_progress_end(&progress, done, failed, count);
  free(pids);
  free(slot_case);
  return rc;
}
