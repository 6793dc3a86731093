/* Synthetic cohort benchmark: per-case, per-stage wall time (each stage includes writing its
 * files) and the size of a case folder, for the default options (100k triangles, CT on); for the
 * segmentation mesher also its errors against the exact geometry, as truth.json records them.
 *
 *   bench_synth [COUNT [OUT_DIR]] [--family F] [--mesher auto|delaunay|segmentation] [--no-ct] [--seed S]
 *       default 6 cases of family 1 into a fresh /tmp folder (removed after)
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

#include <cjson/cJSON.h>
#include <math.h>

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

static double cpu_now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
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

static cJSON* read_truth(const char* dir) {
  char path[4200];
  snprintf(path, sizeof path, "%s/truth.json", dir);
  FILE* f = fopen(path, "rb");
  if (!f) return NULL;
  fseek(f, 0, SEEK_END);
  long n = ftell(f);
  fseek(f, 0, SEEK_SET);
  char* text = (char*)malloc((size_t)n + 1);
  cJSON* j = NULL;
  if (text && fread(text, 1, (size_t)n, f) == (size_t)n) {
    text[n] = '\0';
    j = cJSON_Parse(text);
  }
  free(text);
  fclose(f);
  return j;
}

static double jmax3(const cJSON* o, const char* key) {
  double m = 0;
  const cJSON* a = cJSON_GetObjectItemCaseSensitive(o, key);
  for (int k = 0; k < 3; ++k) m = fmax(m, cJSON_GetArrayItem(a, k) ? cJSON_GetArrayItem(a, k)->valuedouble : NAN);
  return m;
}

static int cmp_double(const void* a, const void* b) {
  double x = *(const double*)a, y = *(const double*)b;
  return x < y ? -1 : (x > y);
}

static double median(double* v, int n) {
  if (n == 0) return NAN;
  qsort(v, (size_t)n, sizeof *v, cmp_double);
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

int main(int argc, char** argv) {
  AvmSynthOptions o;
  avm_synth_options_default(&o);
  int positional = 0, count = 6;
  const char* out = NULL;
  for (int i = 1; i < argc; ++i) {
    if (strcmp(argv[i], "--family") == 0 && i + 1 < argc) o.family = atoi(argv[++i]);
    else if (strcmp(argv[i], "--seed") == 0 && i + 1 < argc) o.seed = (uint64_t)atoll(argv[++i]);
    else if (strcmp(argv[i], "--no-ct") == 0) o.write_ct = 0;
    else if (strcmp(argv[i], "--mesher") == 0 && i + 1 < argc) {
      ++i;
      o.mesher = strcmp(argv[i], "delaunay") == 0 ? AVM_SYNTH_MESHER_DELAUNAY
                 : strcmp(argv[i], "segmentation") == 0 ? AVM_SYNTH_MESHER_SEGMENTATION : AVM_SYNTH_MESHER_AUTO;
    } else if (positional == 0) {
      count = atoi(argv[i]);
      ++positional;
    } else {
      out = argv[i];
      ++positional;
    }
  }
  char tmp[] = "/tmp/avm_bench_synth_XXXXXX";
  int keep = out != NULL;
  if (!out) out = mkdtemp(tmp);
  if (count < 1 || !out) return 2;
  AvmContext* ctx = avm_context_create();
  o.count = count;
  printf("family %d, mesher %s, CT %s, seed %llu\n", o.family, avm_synth_mesher_name(o.mesher), o.write_ct ? "on" : "off",
         (unsigned long long)o.seed);
  printf("case  mesher        surfaces  curves  landmarks  ct+labels  truth   total  triangles  folder MB  CT voxels"
         "  cpu s      sheet mean/p95/max/short (mm)  wall mean/max\n");
  double sum = 0, cpu_sum = 0, time_by[3] = {0}, cpu_by[3] = {0}, sheet_mean[4096], sheet_max[4096], sheet_p95[4096], shortfall[4096], wall_max[4096];
  int n_by[3] = {0}, n_seg = 0;
  for (int i = 0; i < count; ++i) {
    char dir[4096];
    snprintf(dir, sizeof dir, "%s/case_%04d", out, i);
    Timing t = {now(), -1, {0}};
    double start = t.last, cpu_start = cpu_now();
    if (avm_synth_write_case(ctx, &o, i, "train", dir, on_progress, &t) != AVM_OK) {
      fprintf(stderr, "bench_synth: %s\n", avm_context_message(ctx));
      return 1;
    }
    on_progress(&t, i, count, "end");
    double total = now() - start, cpu = cpu_now() - cpu_start;
    sum += total;
    cpu_sum += cpu;
    AvmSynthCase c;
    avm_synth_sample_options_case(&o, i, &c);
    time_by[c.mesher] += total;
    cpu_by[c.mesher] += cpu;
    n_by[c.mesher]++;
    cJSON* truth = read_truth(dir);
    const cJSON* surf = cJSON_GetObjectItemCaseSensitive(truth, "surfaces");
    double tri = 0;
    for (const cJSON* e = cJSON_GetObjectItemCaseSensitive(surf, "triangles") ? cJSON_GetObjectItemCaseSensitive(surf, "triangles")->child : NULL; e;
         e = e->next)
      tri += e->valuedouble;
    printf("%4d  %-12s  %8.2f  %6.2f  %9.2f  %9.2f  %5.2f  %6.2f  %9.0f  %9.1f  %d x %d x %d", i, avm_synth_mesher_name(c.mesher),
           t.seconds[0], t.seconds[1], t.seconds[2], t.seconds[3], t.seconds[4], total, tri, folder_bytes(dir) / 1e6, c.ct_dims[0],
           c.ct_dims[1], c.ct_dims[2]);
    printf("  %6.2f", cpu);
    const cJSON* err = cJSON_GetObjectItemCaseSensitive(cJSON_GetObjectItemCaseSensitive(surf, "segmentation_mesher"), "error_vs_exact_mm");
    if (err && n_seg < 4096) {
      sheet_mean[n_seg] = jmax3(err, "sheet_mean");
      sheet_p95[n_seg] = jmax3(err, "sheet_p95");
      sheet_max[n_seg] = jmax3(err, "sheet_max");
      shortfall[n_seg] = jmax3(err, "sheet_uncovered_max");
      wall_max[n_seg] = cJSON_GetObjectItemCaseSensitive(err, "wall_radial_max")->valuedouble;
      printf("   %5.3f/%5.3f/%5.3f/%5.2f          %5.3f/%5.3f", sheet_mean[n_seg], sheet_p95[n_seg], sheet_max[n_seg], shortfall[n_seg],
             cJSON_GetObjectItemCaseSensitive(err, "wall_radial_mean")->valuedouble, wall_max[n_seg]);
      ++n_seg;
    }
    printf("\n");
    cJSON_Delete(truth);
  }
  printf("mean %.2f s per case (%.2f s CPU)", sum / count, cpu_sum / count);
  for (int m = 1; m <= 2; ++m)
    if (n_by[m])
      printf("; %s %.2f s, %.2f s CPU (%d cases)", avm_synth_mesher_name(m), time_by[m] / n_by[m], cpu_by[m] / n_by[m], n_by[m]);
  printf("\n");
  if (n_seg > 0) {
    double worst_max = 0, worst_short = 0, worst_wall = 0;
    for (int i = 0; i < n_seg; ++i) {
      worst_max = fmax(worst_max, sheet_max[i]);
      worst_short = fmax(worst_short, shortfall[i]);
      worst_wall = fmax(worst_wall, wall_max[i]);
    }
    printf("segmentation mesher, %d cases (per case the worst of its 3 leaflets): sheet mean median %.3f mm, p95 median %.3f mm, "
           "max median %.3f / worst %.3f mm; boundary shortfall median %.2f / worst %.2f mm; wall radial max worst %.3f mm\n",
           n_seg, median(sheet_mean, n_seg), median(sheet_p95, n_seg), median(sheet_max, n_seg), worst_max, median(shortfall, n_seg),
           worst_short, worst_wall);
  }
  avm_context_destroy(ctx);
  if (!keep) {
    char cmd[4200];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", out);
    if (system(cmd) != 0) fprintf(stderr, "bench_synth: could not remove %s\n", out);
  }
  return 0;
}
