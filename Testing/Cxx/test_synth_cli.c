/* avm synth through the built binary: exit codes (0 done, 1 failure with a message, 2 usage),
 * --help, and the folders it writes. */
#define _POSIX_C_SOURCE 200809L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>

#include "avm_test.h"
#include "test_files.h"

static char g_dir[] = "/tmp/avm_test_synth_cli_XXXXXX";

static int avm(const char* args) { return avm_test_run_cli(g_dir, args); }

static const char* slurp(const char* name) { return avm_test_text_in(g_dir, name); }

static int exists(const char* name) {
  char path[4096];
  struct stat sb;
  snprintf(path, sizeof path, "%s/%s", g_dir, name);
  return stat(path, &sb) == 0;
}

int main(void) {
  if (!mkdtemp(g_dir)) return 1;
  /* Usage errors: exit 2 with a message. */
  AVM_CHECK(avm("synth") == 2);
  AVM_CHECK_CONTAINS(slurp("err.txt"), "--out");
  AVM_CHECK(avm("synth --out x --count 0") == 2);
  AVM_CHECK_CONTAINS(slurp("err.txt"), "--count");
  AVM_CHECK(avm("synth --out x --count many") == 2);
  AVM_CHECK(avm("synth --out x --noise -1") == 2);
  AVM_CHECK(avm("synth --out x --triangles 10") == 2);
  AVM_CHECK(avm("synth --out x --seed") == 2);
  AVM_CHECK(avm("synth --out x --frobnicate") == 2);
  AVM_CHECK_CONTAINS(slurp("err.txt"), "frobnicate");
  AVM_CHECK(avm("synth --out x stray") == 2);
  AVM_CHECK(avm("synth --out x --count 3 --case 3") == 2);
  AVM_CHECK(avm("synth --out x --family 3") == 2);
  AVM_CHECK_CONTAINS(slurp("err.txt"), "--family");
  AVM_CHECK(avm("synth --out x --mesher marching") == 2);
  AVM_CHECK_CONTAINS(slurp("err.txt"), "marching");
  AVM_CHECK(!exists("x"));
  AVM_CHECK(avm("synth --help") == 0);
  AVM_CHECK_CONTAINS(slurp("out.txt"), "--no-ct");

  /* An output directory that cannot be created: exit 1, the message names it. */
  char cmd[4200];
  snprintf(cmd, sizeof cmd, "touch '%s/plain'", g_dir);
  AVM_CHECK(system(cmd) == 0);
  AVM_CHECK(avm("synth --out plain/cohort --count 1 --no-ct --triangles 4000") == 1);
  AVM_CHECK_CONTAINS(slurp("err.txt"), "plain");
  AVM_CHECK_CONTAINS(slurp("err.txt"), "avm synth: error:");

  /* A small cohort and one case regenerated alone. */
  AVM_CHECK(avm("synth --out c --count 2 --seed 3 --no-ct --triangles 4000") == 0);
  AVM_CHECK(exists("c/case_0000/truth.json") && exists("c/case_0001/wall.vtp") && exists("c/cohort.json") &&
            exists("c/manifest.csv") && !exists("c/case_0000/ct.nii.gz"));
  AVM_CHECK(avm("synth --out d --count 2 --seed 3 --no-ct --triangles 4000 --case 1") == 0);
  AVM_CHECK(exists("d/case_0001/truth.json") && !exists("d/case_0000") && !exists("d/cohort.json"));
  snprintf(cmd, sizeof cmd, "cmp -s '%s/c/case_0001/truth.json' '%s/d/case_0001/truth.json'", g_dir, g_dir);
  AVM_CHECK(system(cmd) == 0);

  /* Family 2 with both meshers forced: the case folder as family 1's, truth.json says which. */
  AVM_CHECK(avm("synth --out f --family 2 --mesher segmentation --count 2 --seed 3 --no-ct --triangles 8000 --case 0") == 0);
  AVM_CHECK(exists("f/case_0000/truth.json") && exists("f/case_0000/leaflet2.vtp") && exists("f/case_0000/wall_outflow.mrk.json"));
  AVM_CHECK_CONTAINS(slurp("f/case_0000/truth.json"), "\"family\":\t2");
  AVM_CHECK_CONTAINS(slurp("f/case_0000/truth.json"), "\"mesher\":\t\"segmentation\"");
  AVM_CHECK(avm("synth --out g --family 2 --mesher delaunay --count 2 --seed 3 --no-ct --triangles 8000 --case 0") == 0);
  AVM_CHECK_CONTAINS(slurp("g/case_0000/truth.json"), "\"mesher\":\t\"delaunay\"");

  snprintf(cmd, sizeof cmd, "rm -rf '%s'", g_dir);
  if (avm_test_failures == 0 && system(cmd) != 0) fprintf(stderr, "could not remove %s\n", g_dir);
  return AVM_TEST_EXIT_CODE();
}
