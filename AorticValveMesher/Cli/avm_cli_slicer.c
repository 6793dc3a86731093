/* 3D Slicer CLI module support shared by the commands that are also Slicer modules (fit, infer,
 * export, measure): --xml, positional arguments as declared with <index>, Slicer's progress. */
#define _POSIX_C_SOURCE 200809L
#include <stdlib.h>
#include <string.h>

#include "avm_cli.h"

/* The rewritten argument vector: a global, so it stays reachable (and leak checkers quiet) until
 * the process ends, like argv itself. */
static char** g_rewritten;
static char g_flags[8][64]; /* "--<name>" of each positional parameter */

/* Does "--name" (without "=value") name a known option that takes a value? */
static int takes_value(const char* arg, const char* const* known) {
  if (strncmp(arg, "--", 2) != 0 || strchr(arg, '=')) return 0;
  for (const char* const* k = known; *k; ++k) {
    size_t n = strlen(*k);
    if (n > 1 && (*k)[n - 1] == '=' && strlen(arg + 2) == n - 1 && strncmp(arg + 2, *k, n - 1) == 0) return 1;
  }
  return 0;
}

int avm_cli_slicer_args(const char* command, const char* xml, const char* const* known,
                        const char* const* positional, int* argc, char*** argv, int* exit_code) {
  *exit_code = AVM_EXIT_OK;
  for (int i = 1; i < *argc; ++i) {
    if (strcmp((*argv)[i], "--xml") == 0) {
      fputs(xml, stdout);
      return 0;
    }
  }
  if (!avm_cli_check_options(command, *argc, *argv, known)) { /* unknown options first: clearer */
    *exit_code = AVM_EXIT_USAGE;
    return 0;
  }
  size_t npos = 0;
  while (positional && positional[npos]) ++npos;
  if (npos > sizeof g_flags / sizeof g_flags[0]) npos = sizeof g_flags / sizeof g_flags[0];
  /* Every positional argument becomes two: "--name" "value". */
  char** out = (char**)calloc((size_t)(2 * *argc + 1), sizeof(char*));
  if (!out) {
    fprintf(stderr, "avm %s: error: out of memory\n", command);
    *exit_code = AVM_EXIT_FAILURE;
    return 0;
  }
  int n = 0, next_pos = 0, only_positional = 0;
  out[n++] = (*argv)[0];
  for (int i = 1; i < *argc; ++i) {
    char* arg = (*argv)[i];
    if (!only_positional && strcmp(arg, "--") == 0) {
      only_positional = 1;
      continue;
    }
    if (!only_positional && strncmp(arg, "--", 2) == 0) {
      out[n++] = arg;
      if (takes_value(arg, known) && i + 1 < *argc) out[n++] = (*argv)[++i];
      continue;
    }
    if ((size_t)next_pos >= npos) {
      free(out);
      *exit_code = avm_cli_usage_error(command, "unexpected argument '%s'", arg);
      return 0;
    }
    /* "--" + name, in static storage (lives until the process ends, like argv). */
    char* flag = g_flags[next_pos];
    snprintf(flag, sizeof g_flags[0], "--%s", positional[next_pos++]);
    out[n++] = flag;
    out[n++] = arg;
  }
  out[n] = NULL;
  if (next_pos == 0 && n == *argc) { /* nothing positional: keep the original */
    free(out);
    return 1;
  }
  free(g_rewritten);
  g_rewritten = out;
  *argc = n;
  *argv = out;
  return 1;
}

int avm_cli_slicer_mode(void) {
  const char* v = getenv("AVM_SLICER_CLI");
  return v && strcmp(v, "1") == 0;
}

void avm_cli_slicer_progress(double fraction) {
  if (fraction < 0) fraction = 0;
  if (fraction > 1) fraction = 1;
  printf("<filter-progress>%.4f</filter-progress>\n", fraction);
  fflush(stdout);
}
