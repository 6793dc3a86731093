/* avm fit on the command line: a case folder written from known targets fits (exit 0, mesh
 * and JSON-lines log written); a missing file fails with exit 1, a message naming the file,
 * and no output left behind. */
#define _POSIX_C_SOURCE 200809L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "avm/avm_io.h"
#include "avm/avm_markups.h"
#include "avm_test.h"
#include "fit_test_targets.h"

static int run(const char* cmd, char* output, size_t capacity) {
  FILE* p = popen(cmd, "r");
  if (!p) return -1;
  size_t n = fread(output, 1, capacity - 1, p);
  output[n] = 0;
  int status = pclose(p);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

int main(void) {
  AvmContext* ctx = avm_context_create();
  char dir[] = "/tmp/avm-test-fit-cli-XXXXXX";
  AVM_CHECK(mkdtemp(dir) != NULL);
  FitTargetSpec sp;
  ftt_spec_default(&sp);
  sp.triangles = 12000;
  AvmFitTargets* t = ftt_make(ctx, &sp);
  char path[512], cmd[2048], out[8192];
  for (int c = 0; c < AVM_COMPONENT_COUNT; ++c) {
    snprintf(path, sizeof path, "%s/%s.vtp", dir, avm_component_name(c));
    AVM_CHECK_STATUS(avm_surface_write(ctx, t->surfaces[c], path), AVM_OK);
  }
  for (int i = 0; i < AVM_FIT_CURVE_COUNT; ++i) {
    snprintf(path, sizeof path, "%s/%s.mrk.json", dir, avm_fit_curve_name(i));
    AVM_CHECK_STATUS(avm_markups_write_curve(ctx, t->curves[i], path), AVM_OK);
  }
  snprintf(path, sizeof path, "%s/landmarks.mrk.json", dir);
  AVM_CHECK_STATUS(avm_markups_write_landmarks(ctx, t->landmarks, "landmarks", path), AVM_OK);

  snprintf(cmd, sizeof cmd, "'%s' fit --case '%s' --out '%s/fitted.vtp' --log '%s/fit.jsonl' --quiet 2>&1", AVM_BINARY,
           dir, dir, dir);
  int code = run(cmd, out, sizeof out);
  AVM_CHECK_MSG(code == 0, "exit %d: %s", code, out);
  snprintf(path, sizeof path, "%s/fitted.vtp", dir);
  AvmQuadMesh* mesh = NULL;
  AVM_CHECK_STATUS(avm_quadmesh_read(ctx, path, &mesh), AVM_OK);
  AVM_CHECK(mesh && avm_quadmesh_landmark_count(mesh) == 6 && avm_quadmesh_node_set_count(mesh) > 10);
  avm_quadmesh_destroy(mesh);
  snprintf(path, sizeof path, "%s/fit.jsonl", dir);
  FILE* f = fopen(path, "r");
  AVM_CHECK(f != NULL);
  int lines = 0, stage5 = 0, quality = 0;
  static char line[32768];
  while (f && fgets(line, sizeof line, f)) {
    ++lines;
    AVM_CHECK_MSG(!quality, "a line after the quality line");
    if (strncmp(line, "{\"quality\":{\"meets\":", strlen("{\"quality\":{\"meets\":")) == 0) { /* the last line: the guarantees checked */
      quality = 1;
      AVM_CHECK(strstr(line, "\"inverted\":") && strstr(line, "\"folded\":") && strstr(line, "\"issues\":["));
      /* never silent: a mesh that misses the guarantees is said to on stderr, a valid one is not */
      const int meets = strstr(line, "\"meets\":true") != NULL;
      AVM_CHECK_MSG(meets == (strstr(out, "not a valid FE surface") == NULL), "meets=%d but the output says: %s", meets,
                    out);
      continue;
    }
    stage5 |= strstr(line, "\"stage\":5") != NULL;
    AVM_CHECK(line[0] == '{' && strstr(line, "\"cost_total\"") && strstr(line, "\"elapsed\""));
  }
  if (f) fclose(f);
  AVM_CHECK(lines > 20 && stage5 && quality);

  /* A missing surface: exit 1, the message names the file, no output. */
  snprintf(path, sizeof path, "%s/leaflet1.vtp", dir);
  remove(path);
  snprintf(cmd, sizeof cmd, "'%s' fit --case '%s' --out '%s/bad.vtp' --log '%s/bad.jsonl' --quiet 2>&1", AVM_BINARY, dir,
           dir, dir);
  code = run(cmd, out, sizeof out);
  AVM_CHECK(code == 1);
  AVM_CHECK_CONTAINS(out, "leaflet1.vtp");
  snprintf(path, sizeof path, "%s/bad.vtp", dir);
  AVM_CHECK(access(path, F_OK) != 0);
  snprintf(path, sizeof path, "%s/bad.jsonl", dir);
  AVM_CHECK(access(path, F_OK) != 0);

  snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
  AVM_CHECK(system(cmd) == 0);
  avm_fit_targets_destroy(t);
  avm_context_destroy(ctx);
  return AVM_TEST_EXIT_CODE();
}
