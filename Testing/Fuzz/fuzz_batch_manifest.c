/* libFuzzer harness: the cohort manifest CSV of `avm batch` (batch_manifest_read in
 * AorticValveMesher/Cli/batch_manifest.c, compiled into this harness): the input is the
 * manifest file. A failure must say why (err non-empty); an accepted manifest lists cases
 * with ids, each with a folder or a mesh. */
#include "fuzz_common.h"

#include "batch.h"

int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const char* path = fuzz_write_temp("manifest", ".csv", data, size);
  if (!path) return 0;
  BatchManifest m;
  memset(&m, 0, sizeof m);
  char err[1024] = "";
  int rc = batch_manifest_read(path, &m, err, sizeof err);
  if (rc != 0 && !err[0]) abort();
  if (rc == 0) {
    if (m.count < 1 || !m.cases) abort();
    for (int i = 0; i < m.count; ++i)
      if (!m.cases[i].id[0] || (!m.cases[i].dir[0] && !m.cases[i].mesh[0])) abort(); /* a dir or a mesh */
    batch_manifest_free(&m);
  }
  unlink(path);
  return 0;
}
