/* Benchmark (not a test): the FE export of quad meshes step by step, as `avm export` runs it.
 * For each mesh, REPEAT runs of: reading the mesh (avm_quadmesh_read), building the solid
 * (avm_fe_mesh_build, 2 layers; its steps from AvmFeSolidReport: directions, untangling, final
 * directions, thickness, checks), writing the solid as .inp, .feb and .vtu, and building the shell.
 * Every figure is the median over the runs, as wall seconds and as CPU seconds of this process
 * (CLOCK_PROCESS_CPUTIME_ID: on a loaded machine the wall time measures the load, the CPU time the
 * work); the steps inside the build are CPU seconds. Prints a Markdown table (one row per mesh) and
 * the load average before and after, for results/fe.md.
 * Usage: bench_fe_export OUT_DIR REPEAT MESH [MESH ...] */
#define _POSIX_C_SOURCE 200809L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "avm/avm_fe.h"
#include "avm/avm_io.h"

enum { kRead, kBuild, kInp, kFeb, kVtu, kShell, kTotal, kPhases };
enum { kDirections, kUntangle, kBlend, kThickness, kChecks, kSteps };
enum { kMaxRepeat = 51 };

static double clock_of(clockid_t id) {
  struct timespec t;
  clock_gettime(id, &t);
  return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static int by_value(const void* a, const void* b) {
  const double x = *(const double*)a, y = *(const double*)b;
  return x < y ? -1 : x > y;
}

static double median(double* v, int n) {
  qsort(v, (size_t)n, sizeof *v, by_value);
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

static void print_load(const char* when) {
  FILE* f = fopen("/proc/loadavg", "r");
  char text[128] = "?";
  if (f) {
    if (!fgets(text, sizeof text, f)) snprintf(text, sizeof text, "?");
    fclose(f);
  }
  text[strcspn(text, "\n")] = 0;
  printf("load average %s: %s\n", when, text);
}

int main(int argc, char** argv) {
  if (argc < 4) {
    fprintf(stderr, "usage: bench_fe_export OUT_DIR REPEAT MESH [MESH ...]\n");
    return 2;
  }
  const char* out = argv[1];
  int repeat = atoi(argv[2]);
  if (repeat < 1 || repeat > kMaxRepeat) {
    fprintf(stderr, "bench_fe_export: REPEAT must be 1..%d\n", kMaxRepeat);
    return 2;
  }
  print_load("at the start");
  printf("\n| mesh | solid | read | build | (directions / untangling / final directions / thickness / checks, CPU) | "
         ".inp | .feb | .vtu | export total (read + build + one file) | shell build |\n"
         "|---|---|---|---|---|---|---|---|---|---|\n");
  AvmContext* ctx = avm_context_create();
  int failures = 0;
  for (int m = 3; m < argc; ++m) {
    double wall[kPhases][kMaxRepeat], cpu[kPhases][kMaxRepeat], step[kSteps][kMaxRepeat];
    int ok = 1;
    char status[160] = "written";
    for (int r = 0; r < repeat && ok; ++r) {
      double w0 = clock_of(CLOCK_MONOTONIC), c0 = clock_of(CLOCK_PROCESS_CPUTIME_ID);
      double w = w0, c = c0;
#define LAP(phase)                                          \
  do {                                                      \
    const double w1 = clock_of(CLOCK_MONOTONIC);            \
    const double c1 = clock_of(CLOCK_PROCESS_CPUTIME_ID);   \
    wall[phase][r] = w1 - w, cpu[phase][r] = c1 - c;        \
    w = w1, c = c1;                                         \
  } while (0)
      AvmQuadMesh* mesh = NULL;
      AvmFeMesh* fe = NULL;
      AvmFeOptions o;
      avm_fe_options_default(&o);
      o.solid = 1;
      ok = avm_quadmesh_read(ctx, argv[m], &mesh) == AVM_OK;
      LAP(kRead);
      if (ok && avm_fe_mesh_build(ctx, mesh, &o, &fe) != AVM_OK) {
        snprintf(status, sizeof status, "refused: %.120s", avm_context_message(ctx));
        ok = 0;
      }
      LAP(kBuild);
      char path[4096];
      static const char* const ext[3] = {"inp", "feb", "vtu"};
      for (int k = 0; k < 3 && ok; ++k) {
        snprintf(path, sizeof path, "%s/bench_solid_%d.%s", out, m, ext[k]);
        ok = (k == 0   ? avm_fe_write_inp(ctx, fe, &o, path)
              : k == 1 ? avm_fe_write_feb(ctx, fe, &o, path)
                       : avm_fe_write_vtu(ctx, fe, path)) == AVM_OK;
        LAP(kInp + k);
      }
      if (ok) {
        const AvmFeSolidReport* rep = avm_fe_solid_report(fe);
        step[kDirections][r] = rep->seconds_directions, step[kUntangle][r] = rep->seconds_untangle;
        step[kBlend][r] = rep->seconds_blend, step[kThickness][r] = rep->seconds_thickness;
        step[kChecks][r] = rep->seconds_checks;
        AvmFeMesh* shell = NULL;
        ok = avm_fe_mesh_build(ctx, mesh, NULL, &shell) == AVM_OK;
        avm_fe_mesh_destroy(shell);
        LAP(kShell);
        wall[kTotal][r] = wall[kRead][r] + wall[kBuild][r] + wall[kVtu][r];
        cpu[kTotal][r] = cpu[kRead][r] + cpu[kBuild][r] + cpu[kVtu][r];
      } else if (status[0] == 'w') {
        snprintf(status, sizeof status, "failed: %.120s", avm_context_message(ctx));
      }
#undef LAP
      avm_fe_mesh_destroy(fe);
      avm_quadmesh_destroy(mesh);
      avm_context_clear(ctx);
    }
    if (!ok) {
      printf("| %s | %s | | | | | | | | |\n", argv[m], status);
      failures += status[0] == 'f';
      continue;
    }
    char cell[kPhases][48];
    for (int p = 0; p < kPhases; ++p) {
      const double mw = median(wall[p], repeat), mc = median(cpu[p], repeat);
      snprintf(cell[p], sizeof cell[p], "%.3f (%.3f)", mw, mc);
    }
    double ms[kSteps];
    for (int k = 0; k < kSteps; ++k) ms[k] = median(step[k], repeat);
    printf("| %s | %s | %s | %s | %.3f / %.3f / %.3f / %.3f / %.3f | %s | %s | %s | %s | %s |\n", argv[m], status,
           cell[kRead], cell[kBuild], ms[kDirections], ms[kUntangle], ms[kBlend], ms[kThickness], ms[kChecks],
           cell[kInp], cell[kFeb], cell[kVtu], cell[kTotal], cell[kShell]);
    fflush(stdout);
  }
  avm_context_destroy(ctx);
  printf("\nseconds: median over %d runs, wall (CPU of the process); the build's steps: CPU of the thread\n", repeat);
  print_load("at the end");
  return failures ? 1 : 0;
}
