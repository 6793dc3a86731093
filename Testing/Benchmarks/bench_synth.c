/* Synthetic cohort benchmark: per-case, per-stage wall time (each stage includes writing its
 * files) and the size of a case folder, for the default options (100k triangles, CT on).
 *
 *   bench_synth [COUNT [OUT_DIR]]     default 6 cases into a fresh /tmp folder (removed after)
 *
 * Stage times come from the progress callback: a stage runs from its call to the next one.
 */
#define _POSIX_C_SOURCE 200809L
#include <dirent.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>

#include "avm/avm_synth.h"

enum { STAGES = 5 };
static const char* const kStages[STAGES] = {"surfaces", "curves", "landmarks", "ct", "truth"};

typedef struct Timing {
  double last;
  int last_stage;
  double seconds[STAGES];
} Timing;

static double now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int on_progress(void* user, int case_index, int case_count, const char* stage) {
  Timing* t = (Timing*)user;
  (void)case_index;
  (void)case_count;
  double tnow = now();
  if (t->last_stage >= 0) t->seconds[t->last_stage] += tnow - t->last;
  t->last = tnow;
  t->last_stage = -1;
  for (int i = 0; i < STAGES; ++i)
    if (strcmp(stage, kStages[i]) == 0) t->last_stage = i;
  return 0;
}

static long folder_bytes(const char* dir) {
  DIR* d = opendir(dir);
  long total = 0;
  struct dirent* e;
  while (d && (e = readdir(d))) {
    char path[8192];
    struct stat sb;
    snprintf(path, sizeof path, "%.4000s/%.255s", dir, e->d_name);
    if (e->d_name[0] != '.' && stat(path, &sb) == 0 && S_ISREG(sb.st_mode)) total += (long)sb.st_size;
  }
  if (d) closedir(d);
  return total;
}

int main(int argc, char** argv) {
  int count = argc > 1 ? atoi(argv[1]) : 6;
  char tmp[] = "/tmp/avm_bench_synth_XXXXXX";
  const char* out = argc > 2 ? argv[2] : mkdtemp(tmp);
  if (count < 1 || !out) return 2;
  AvmContext* ctx = avm_context_create();
  AvmSynthOptions o;
  avm_synth_options_default(&o);
  o.count = count;
  printf("case   surfaces  curves  landmarks  ct+labels  truth   total  folder MB  CT voxels\n");
  double sum = 0;
  for (int i = 0; i < count; ++i) {
    char dir[4096];
    snprintf(dir, sizeof dir, "%s/case_%04d", out, i);
    Timing t = {now(), -1, {0}};
    double start = t.last;
    if (avm_synth_write_case(ctx, &o, i, "train", dir, on_progress, &t) != AVM_OK) {
      fprintf(stderr, "bench_synth: %s\n", avm_context_message(ctx));
      return 1;
    }
    on_progress(&t, i, count, "end");
    double total = now() - start;
    sum += total;
    AvmSynthCase c;
    avm_synth_sample_case(o.seed, i, &c);
    printf("%4d  %8.2f  %6.2f  %9.2f  %9.2f  %5.2f  %6.2f  %9.1f  %d x %d x %d\n", i, t.seconds[0], t.seconds[1], t.seconds[2],
           t.seconds[3], t.seconds[4], total, folder_bytes(dir) / 1e6, c.ct_dims[0], c.ct_dims[1], c.ct_dims[2]);
  }
  printf("mean %.2f s per case\n", sum / count);
  avm_context_destroy(ctx);
  if (argc <= 2) {
    char cmd[4200];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", out);
    if (system(cmd) != 0) fprintf(stderr, "bench_synth: could not remove %s\n", out);
  }
  return 0;
}
