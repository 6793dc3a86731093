/* avm evaluate through the built binary: exit codes (0 done, 1 bad input, 2 usage), messages
 * naming the file, the JSON it writes, and --case folders. */
#define _POSIX_C_SOURCE 200809L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cjson/cJSON.h>

#include "avm_test.h"
#include "test_files.h"

static char g_dir[] = "/tmp/avm_test_evaluate_cli_XXXXXX";

static int avm(const char* args) { return avm_test_run_cli(g_dir, args); }

static const char* slurp(const char* name) { return avm_test_text_in(g_dir, name); }

int main(void) {
  if (!mkdtemp(g_dir)) return 1;
  AVM_CHECK(avm("template --out t.vtp") == 0);
  AVM_CHECK(avm("template --out small.vtp --wall-columns 24 --leaflet-u 11") == 0);

  AVM_CHECK(avm("evaluate --mesh t.vtp --reference t.vtp --json e.json") == 0);
  AVM_CHECK_CONTAINS(slurp("out.txt"), "whole");
  AVM_CHECK_CONTAINS(slurp("out.txt"), "scaled_jacobian");
  cJSON* root = cJSON_Parse(slurp("e.json"));
  AVM_CHECK(root != NULL);
  const cJSON* whole = cJSON_GetObjectItemCaseSensitive(cJSON_GetObjectItemCaseSensitive(root, "regions"), "whole");
  AVM_CHECK(cJSON_IsNumber(cJSON_GetObjectItemCaseSensitive(whole, "appd")) &&
            cJSON_GetObjectItemCaseSensitive(whole, "appd")->valuedouble == 0.0);
  AVM_CHECK(cJSON_IsObject(cJSON_GetObjectItemCaseSensitive(cJSON_GetObjectItemCaseSensitive(root, "landmarks"), "C20")));
  cJSON_Delete(root);
  AVM_CHECK(avm("evaluate --mesh t.vtp --reference t.vtp --quiet --distance points") == 0);
  AVM_CHECK(strlen(slurp("out.txt")) == 0);

  /* Bad input: exit 1, the message names the file. */
  AVM_CHECK(avm("evaluate --mesh t.vtp --reference small.vtp") == 1);
  AVM_CHECK_CONTAINS(slurp("err.txt"), "small.vtp");
  AVM_CHECK_CONTAINS(slurp("err.txt"), "not of the same template");
  AVM_CHECK(avm("evaluate --mesh missing.vtp --reference t.vtp") == 1);
  AVM_CHECK_CONTAINS(slurp("err.txt"), "missing.vtp");
  AVM_CHECK(avm("evaluate --mesh t.vtp --reference t.vtp --json no-such-dir/e.json") == 1);
  AVM_CHECK_CONTAINS(slurp("err.txt"), "no-such-dir/e.json");
  AVM_CHECK(avm("evaluate --mesh t.vtp --case no-such-case") == 1);
  AVM_CHECK_CONTAINS(slurp("err.txt"), "no-such-case");

  /* Usage errors: exit 2. */
  AVM_CHECK(avm("evaluate") == 2);
  AVM_CHECK(avm("evaluate --mesh t.vtp") == 2);
  AVM_CHECK(avm("evaluate --reference t.vtp") == 2);
  AVM_CHECK(avm("evaluate --mesh t.vtp --reference t.vtp --case .") == 2);
  AVM_CHECK(avm("evaluate --mesh t.vtp --reference t.vtp --frobnicate") == 2);
  AVM_CHECK(avm("evaluate --mesh t.vtp --reference t.vtp --distance far") == 2);
  AVM_CHECK(avm("evaluate --help") == 0);

  /* A case folder with target surfaces (here the mesh itself, read as triangles). */
  AVM_CHECK(avm("evaluate --mesh t.vtp --case . --json c.json") == 1); /* no wall.vtp etc. */
  AVM_CHECK_CONTAINS(slurp("err.txt"), "no target surface");
  char cmd[4096];
  snprintf(cmd, sizeof cmd, "mkdir '%s/case' && cp '%s/t.vtp' '%s/case/wall.vtp'", g_dir, g_dir, g_dir);
  AVM_CHECK(system(cmd) == 0);
  AVM_CHECK(avm("evaluate --mesh t.vtp --case case --json c.json") == 0);
  AVM_CHECK_CONTAINS(slurp("err.txt"), "no leaflet0 surface");
  root = cJSON_Parse(slurp("c.json"));
  AVM_CHECK(root && strcmp(cJSON_GetObjectItemCaseSensitive(root, "kind")->valuestring, "surfaces") == 0);
  const cJSON* regions = cJSON_GetObjectItemCaseSensitive(root, "regions");
  AVM_CHECK(cJSON_IsNull(cJSON_GetObjectItemCaseSensitive(cJSON_GetObjectItemCaseSensitive(regions, "wall"), "appd")));
  AVM_CHECK(cJSON_GetObjectItemCaseSensitive(cJSON_GetObjectItemCaseSensitive(regions, "wall"), "pred_to_ref_max")
                ->valuedouble < 1e-9);
  cJSON_Delete(root);

  snprintf(cmd, sizeof cmd, "rm -rf '%s'", g_dir);
  if (system(cmd) != 0) fprintf(stderr, "could not remove %s\n", g_dir);
  return AVM_TEST_EXIT_CODE();
}
