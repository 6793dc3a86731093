/* libFuzzer harness: the case-folder loader behind `avm fit --case DIR` (avm_fit_load_case,
 * then avm_fit_check_targets as avm_fit_run does before fitting).
 *
 * A case folder is wall.vtp leaflet0..2.vtp, eight <curve>.mrk.json and an optional
 * landmarks.mrk.json. The input is split into files: byte 0 is a mask (bits 0-3: leave out
 * that surface; bit 4: the last part replaces surface (byte0 >> 5) & 3), then parts
 * separated by "\n#avm#\n": landmarks.mrk.json, then the eight curves in avm_fit_curve_name
 * order, then the replacement surface. A part that is not there leaves its file out (a
 * case missing a component). The four surfaces otherwise come from a small synthetic case
 * written once per process (avm_synth_write_case, 2000 triangles, no CT).
 * `fuzz_case -avm_make_seed=DIR` writes seed inputs made from that synthetic case. */
#include "fuzz_common.h"

#include <sys/stat.h>

#include "avm/avm_fit.h"
#include "avm/avm_geometry.h"
#include "avm/avm_synth.h"

int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size);
int LLVMFuzzerInitialize(int* argc, char*** argv);

static const char kSep[] = "\n#avm#\n";
static char g_root[512], g_good[600], g_case[600];

static void path_in(char* out, size_t cap, const char* dir, const char* name, const char* suffix) {
  snprintf(out, cap, "%s/%s%s", dir, name, suffix);
}

static void make_good_case(void) {
  const char* tmp = getenv("TMPDIR");
  snprintf(g_root, sizeof g_root, "%s/avm-fuzz-case-%ld", tmp && *tmp ? tmp : "/tmp", (long)getpid());
  snprintf(g_good, sizeof g_good, "%s/good", g_root);
  snprintf(g_case, sizeof g_case, "%s/case", g_root);
  mkdir(g_root, 0755);
  mkdir(g_case, 0755);
  AvmContext* ctx = avm_context_create();
  AvmSynthOptions opt;
  avm_synth_options_default(&opt);
  opt.count = 1;
  opt.target_triangles = 2000;
  opt.write_ct = 0;
  if (avm_synth_write_case(ctx, &opt, 0, "train", g_good, NULL, NULL) != AVM_OK) {
    fprintf(stderr, "fuzz_case: cannot write the synthetic case: %s\n", avm_context_message(ctx));
    abort();
  }
  avm_context_destroy(ctx);
}

/* Appends file dir/name to buf (NULL: leaves buf as is); returns the new size. */
static size_t append_file(uint8_t** buf, size_t size, const char* file) {
  FILE* f = fopen(file, "rb");
  if (!f) return size;
  fseek(f, 0, SEEK_END);
  long n = ftell(f);
  fseek(f, 0, SEEK_SET);
  *buf = realloc(*buf, size + (size_t)n);
  if (!*buf) abort();
  size_t got = fread(*buf + size, 1, (size_t)n, f);
  fclose(f);
  return size + got;
}

static size_t append_bytes(uint8_t** buf, size_t size, const void* bytes, size_t n) {
  *buf = realloc(*buf, size + n);
  if (!*buf) abort();
  memcpy(*buf + size, bytes, n);
  return size + n;
}

/* Seeds: the complete case; one without landmarks; one with a curve cut to the first half. */
static void write_seeds(const char* dir) {
  mkdir(dir, 0755);
  for (int variant = 0; variant < 3; ++variant) {
    uint8_t* buf = NULL;
    uint8_t mask = 0;
    size_t size = append_bytes(&buf, 0, &mask, 1);
    char file[1024];
    path_in(file, sizeof file, g_good, "landmarks", ".mrk.json");
    if (variant != 1) size = append_file(&buf, size, file);
    for (int i = 0; i < AVM_FIT_CURVE_COUNT; ++i) {
      size = append_bytes(&buf, size, kSep, sizeof kSep - 1);
      path_in(file, sizeof file, g_good, avm_fit_curve_name(i), ".mrk.json");
      size_t before = size;
      size = append_file(&buf, size, file);
      if (variant == 2 && i == 3) size = before + (size - before) / 2;
    }
    char out[1024];
    snprintf(out, sizeof out, "%s/case_seed_%d", dir, variant);
    FILE* f = fopen(out, "wb");
    if (f) {
      fwrite(buf, 1, size, f);
      fclose(f);
    }
    free(buf);
  }
}

int LLVMFuzzerInitialize(int* argc, char*** argv) {
  make_good_case();
  for (int i = 1; i < *argc; ++i)
    if (strncmp((*argv)[i], "-avm_make_seed=", 15) == 0) {
      write_seeds((*argv)[i] + 15);
      exit(0);
    }
  return 0;
}

/* Writes data to dir/name+suffix, or removes that file when data is NULL. */
static void put(const char* name, const char* suffix, const uint8_t* part, size_t n) {
  char file[1024];
  path_in(file, sizeof file, g_case, name, suffix);
  unlink(file);
  if (!part) return;
  FILE* f = fopen(file, "wb");
  if (!f) abort();
  if (n) fwrite(part, 1, n, f);
  fclose(f);
}

static const uint8_t* find_sep(const uint8_t* p, const uint8_t* end) {
  const size_t k = sizeof kSep - 1;
  for (; p + k <= end; ++p)
    if (memcmp(p, kSep, k) == 0) return p;
  return NULL;
}

int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static AvmContext* ctx = NULL;
  if (!ctx) ctx = fuzz_context();
  if (size < 1) return 0;
  const uint8_t mask = data[0];
  const uint8_t *p = data + 1, *end = data + size;
  /* The nine JSON parts, then the replacement surface. */
  const char* names[1 + AVM_FIT_CURVE_COUNT];
  names[0] = "landmarks";
  for (int i = 0; i < AVM_FIT_CURVE_COUNT; ++i) names[1 + i] = avm_fit_curve_name(i);
  const uint8_t* surface = NULL;
  size_t surface_size = 0;
  for (int i = 0; i <= 1 + AVM_FIT_CURVE_COUNT; ++i) {
    const uint8_t* part = p;
    const uint8_t* sep = p ? find_sep(p, end) : NULL;
    size_t n = p ? (size_t)((sep ? sep : end) - p) : 0;
    if (i < 1 + AVM_FIT_CURVE_COUNT) {
      put(names[i], ".mrk.json", part, n);
    } else {
      surface = part;
      surface_size = n;
    }
    p = sep ? sep + sizeof kSep - 1 : NULL;
  }
  for (int c = 0; c < AVM_COMPONENT_COUNT; ++c) {
    char file[1024], good[1024];
    path_in(file, sizeof file, g_case, avm_component_name(c), ".vtp");
    path_in(good, sizeof good, g_good, avm_component_name(c), ".vtp");
    unlink(file);
    if (mask & (1u << c)) continue;
    if ((mask & 0x10) && surface && ((mask >> 5) & 3) == c) put(avm_component_name(c), ".vtp", surface, surface_size);
    else if (symlink(good, file) != 0) abort();
  }
  AvmFitTargets* t = NULL;
  AvmStatus st = avm_fit_load_case(ctx, g_case, &t);
  fuzz_check_message(ctx, st);
  if (st == AVM_OK) {
    if (!t) abort();
    for (int c = 0; c < AVM_COMPONENT_COUNT; ++c)
      if (!t->surfaces[c]) abort(); /* a loaded case is complete */
    for (int i = 0; i < AVM_FIT_CURVE_COUNT; ++i)
      if (!t->curves[i]) abort();
    AvmFitParams params;
    avm_fit_params_default(&params);
    st = avm_fit_check_targets(ctx, t, &params);
    fuzz_check_message(ctx, st);
  } else if (t) {
    abort(); /* NULL on failure */
  }
  avm_fit_targets_destroy(t);
  return 0;
}
