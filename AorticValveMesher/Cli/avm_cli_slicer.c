/* 3D Slicer CLI module support shared by the commands that are also Slicer modules (fit, infer,
 * export, measure): --xml, positional arguments as declared with <index>, Slicer's progress. */
#define _POSIX_C_SOURCE 200809L
#include <stdlib.h>
#include <string.h>

#include "avm_cli.h"

/* The rewritten argument vector and the respelled options in it: globals, so they stay reachable
 * (and leak checkers quiet) until the process ends, like argv itself. */
static char** g_rewritten;
static char* g_respelled; /* one buffer holding every respelled "--a-b[=v]", NUL-separated */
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

/* Is name (n characters) a known option, with or without a value? */
static int is_known(const char* name, size_t n, const char* const* known) {
  for (const char* const* k = known; *k; ++k) {
    size_t m = strlen(*k);
    size_t base = m > 0 && (*k)[m - 1] == '=' ? m - 1 : m;
    if (base == n && strncmp(name, *k, n) == 0) return 1;
  }
  return 0;
}

/* Slicer's parser allows only letters, digits and underscores in a <longflag>, so the XML declares
 * "curves_dir" where the command line says "curves-dir". Returns the length of the option name
 * of arg ("--name" or "--name=value") when it is an underscore spelling of a known hyphenated
 * option (and not itself known), else 0. */
static size_t underscore_spelling(const char* arg, const char* const* known) {
  if (strncmp(arg, "--", 2) != 0 || !strchr(arg + 2, '_')) return 0;
  const char* eq = strchr(arg + 2, '=');
  size_t n = eq ? (size_t)(eq - (arg + 2)) : strlen(arg + 2);
  if (n == 0 || n >= 64 || is_known(arg + 2, n, known)) return 0;
  char hyphen[64];
  for (size_t i = 0; i < n; ++i) hyphen[i] = arg[2 + i] == '_' ? '-' : arg[2 + i];
  return is_known(hyphen, n, known) ? n : 0;
}

/* Rewrites, in place in argv, every underscore spelling of a known option into its hyphenated
 * form (values are left alone). Returns 0 when out of memory. */
static int respell_underscores(int argc, char** argv, const char* const* known) {
  size_t total = 0;
  for (int i = 1; i < argc && strcmp(argv[i], "--") != 0; ++i)
    if (underscore_spelling(argv[i], known)) total += strlen(argv[i]) + 1;
  if (total == 0) return 1;
  char* buffer = (char*)malloc(total);
  if (!buffer) return 0;
  char* at = buffer;
  for (int i = 1; i < argc && strcmp(argv[i], "--") != 0; ++i) {
    size_t n = underscore_spelling(argv[i], known);
    if (n) {
      size_t len = strlen(argv[i]);
      memcpy(at, argv[i], len + 1);
      for (size_t k = 2; k < 2 + n; ++k)
        if (at[k] == '_') at[k] = '-';
      argv[i] = at;
      at += len + 1;
    }
    if (takes_value(argv[i], known) && i + 1 < argc) ++i; /* its value, whatever it looks like */
  }
  free(g_respelled);
  g_respelled = buffer;
  return 1;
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
  /* argv's strings are the process's; the vector itself may be rewritten in place. */
  if (!respell_underscores(*argc, *argv, known)) {
    fprintf(stderr, "avm %s: error: out of memory\n", command);
    *exit_code = AVM_EXIT_FAILURE;
    return 0;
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
