/* Synthetic cohort: the writing of case folders and cohort files (the highest layer: see
 * avm_synth_internal.h for the others). */
#define _POSIX_C_SOURCE 200809L
#include "avm_synth_internal.h"

#include <cjson/cJSON.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "avm/avm_io.h"
#include "avm/avm_markups.h"
#include "avm_internal.h"

/* ================================================================== case folders */

/* mkdir -p. */
static AvmStatus make_dirs(AvmContext* ctx, const char* path) {
  char buf[4096];
  size_t n = strlen(path);
  if (n == 0 || n >= sizeof buf) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "synth: bad output directory '%s'", path);
  memcpy(buf, path, n + 1);
  for (size_t i = 1; i <= n; ++i) {
    if (buf[i] != '/' && buf[i] != '\0') continue;
    char saved = buf[i];
    buf[i] = '\0';
    if (mkdir(buf, 0755) != 0 && errno != EEXIST)
      return avm_fail(ctx, AVM_ERR_IO, "%s: cannot create directory: %s", buf, strerror(errno));
    buf[i] = saved;
  }
  struct stat sb;
  if (stat(path, &sb) != 0 || !S_ISDIR(sb.st_mode))
    return avm_fail(ctx, AVM_ERR_IO, "%s: not a directory", path);
  if (access(path, W_OK) != 0) return avm_fail(ctx, AVM_ERR_IO, "%s: directory is not writable: %s", path, strerror(errno));
  return AVM_OK;
}

/* The files one case call wrote, removed again when the case fails. */
typedef struct WrittenFiles {
  int count;
  char paths[24][4096];
} WrittenFiles;

static AvmStatus join_path(AvmContext* ctx, const char* dir, const char* name, char* out, size_t capacity) {
  int n = snprintf(out, capacity, "%s/%s", dir, name);
  if (n < 0 || (size_t)n >= capacity) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "%s: path too long", dir);
  return AVM_OK;
}

static void remember(WrittenFiles* w, const char* path) {
  if (w->count < (int)(sizeof w->paths / sizeof w->paths[0])) snprintf(w->paths[w->count++], sizeof w->paths[0], "%s", path);
}

typedef struct CaseRun {
  AvmContext* ctx;
  const AvmSynthOptions* options;
  const char* dir;
  int case_index, case_count;
  AvmSynthProgressFn progress;
  void* user;
  WrittenFiles written;
} CaseRun;

static AvmStatus stage(CaseRun* run, const char* name) {
  if (run->progress && run->progress(run->user, run->case_index, run->case_count, name))
    return avm_fail(run->ctx, AVM_ERR_CANCELLED, "synth: cancelled at case %d (%s)", run->case_index, name);
  return AVM_OK;
}

static AvmStatus write_surfaces(CaseRun* run, AvmSurface* const surfaces[4]) {
  char path[4096], name[64];
  for (int k = 0; k < AVM_COMPONENT_COUNT; ++k) {
    snprintf(name, sizeof name, "%s.vtp", avm_component_name(k));
    AvmStatus st = join_path(run->ctx, run->dir, name, path, sizeof path);
    if (st == AVM_OK) st = avm_surface_write(run->ctx, surfaces[k], path);
    if (st != AVM_OK) return st;
    remember(&run->written, path);
  }
  return AVM_OK;
}

static AvmStatus write_curves(CaseRun* run, AvmPolyline* const curves[8]) {
  char path[4096], name[64];
  for (int i = 0; i < AVM_SYNTH_CURVE_COUNT; ++i) {
    snprintf(name, sizeof name, "%s.mrk.json", avm_synth_curve_name(i));
    AvmStatus st = join_path(run->ctx, run->dir, name, path, sizeof path);
    if (st == AVM_OK) st = avm_markups_write_curve(run->ctx, curves[i], path);
    if (st != AVM_OK) return st;
    remember(&run->written, path);
  }
  return AVM_OK;
}

static AvmStatus write_landmarks(CaseRun* run, const AvmSynthModel* model) {
  char path[4096];
  AvmLandmarks* lm = NULL;
  AvmStatus st = avm_synth_model_landmarks(run->ctx, model, run->options, &lm);
  if (st == AVM_OK) st = join_path(run->ctx, run->dir, "landmarks.mrk.json", path, sizeof path);
  if (st == AVM_OK) st = avm_markups_write_landmarks(run->ctx, lm, "landmarks", path);
  if (st == AVM_OK) remember(&run->written, path);
  avm_landmarks_destroy(lm);
  return st;
}

/* CT and labels; without CT, stale volumes of an earlier run are removed so the folder
 * holds nothing that disagrees with its truth.json. */
static AvmStatus write_ct(CaseRun* run, const AvmSynthCase* c) {
  char ct_path[4096], label_path[4096];
  AvmStatus st = join_path(run->ctx, run->dir, "ct.nii.gz", ct_path, sizeof ct_path);
  if (st == AVM_OK) st = join_path(run->ctx, run->dir, "labels.nii.gz", label_path, sizeof label_path);
  if (st != AVM_OK) return st;
  if (!run->options->write_ct) {
    unlink(ct_path);
    unlink(label_path);
    return AVM_OK;
  }
  AvmVolume *ct = NULL, *labels = NULL;
  st = avm_synth_render_ct(run->ctx, c, &ct, &labels);
  if (st == AVM_OK) st = avm_volume_write(run->ctx, ct, ct_path, AVM_VOXEL_INT16);
  if (st == AVM_OK) {
    remember(&run->written, ct_path);
    st = avm_volume_write(run->ctx, labels, label_path, AVM_VOXEL_UINT8);
  }
  if (st == AVM_OK) remember(&run->written, label_path);
  avm_volume_destroy(ct);
  avm_volume_destroy(labels);
  return st;
}

static AvmStatus run_case(CaseRun* run, const char* split) {
  AvmContext* ctx = run->ctx;
  AvmSynthCase c;
  avm_synth_sample_options_case(run->options, run->case_index, &c);
  AvmSurface* surfaces[AVM_COMPONENT_COUNT] = {NULL};
  AvmPolyline* curves[AVM_SYNTH_CURVE_COUNT] = {NULL};
  int reversed[AVM_SYNTH_CURVE_COUNT] = {0};
  char truth_path[4096];
  AvmSynthModel* model = NULL;
  AvmSynthSegmeshReport mesher;
  memset(&mesher, 0, sizeof mesher);
  AvmStatus st = join_path(ctx, run->dir, "truth.json", truth_path, sizeof truth_path);
  if (st == AVM_OK) st = stage(run, "surfaces");
  if (st == AVM_OK) st = avm_synth_model_create(ctx, &c, &model);
  if (st == AVM_OK) st = avm_synth_model_surfaces_report(ctx, model, run->options, surfaces, &mesher);
  if (st == AVM_OK) st = write_surfaces(run, surfaces);
  if (st == AVM_OK) st = stage(run, "curves");
  if (st == AVM_OK) st = avm_synth_model_curves(ctx, model, run->options, curves, reversed);
  if (st == AVM_OK) st = write_curves(run, curves);
  if (st == AVM_OK) st = stage(run, "landmarks");
  if (st == AVM_OK) st = write_landmarks(run, model);
  avm_synth_model_destroy(model);
  if (st == AVM_OK) st = stage(run, "ct");
  if (st == AVM_OK) st = write_ct(run, &c);
  if (st == AVM_OK) st = stage(run, "truth");
  if (st == AVM_OK)
    st = avm_synth_write_truth(ctx, run->options, &c, split, surfaces, (const AvmPolyline* const*)curves, reversed, &mesher,
                               truth_path);
  for (int k = 0; k < AVM_COMPONENT_COUNT; ++k) avm_surface_destroy(surfaces[k]);
  for (int i = 0; i < AVM_SYNTH_CURVE_COUNT; ++i) avm_polyline_destroy(curves[i]);
  return st;
}

static AvmStatus write_case_counted(AvmContext* ctx, const AvmSynthOptions* options, int case_index, int case_count,
                                    const char* split, const char* case_dir, AvmSynthProgressFn progress, void* user) {
  AvmStatus st = avm_synth_options_validate(ctx, options);
  if (st != AVM_OK) return st;
  if (case_index < 0) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "synth: negative case index %d", case_index);
  if (!split || !case_dir || !*case_dir) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "synth: no split or case folder given");
  st = make_dirs(ctx, case_dir);
  if (st != AVM_OK) return st;
  CaseRun* run = (CaseRun*)calloc(1, sizeof *run);
  if (!run) return avm_fail(ctx, AVM_ERR_NO_MEMORY, "synth: out of memory");
  run->ctx = ctx;
  run->options = options;
  run->dir = case_dir;
  run->case_index = case_index;
  run->case_count = case_count;
  run->progress = progress;
  run->user = user;
  char truth_path[4096];
  st = join_path(ctx, case_dir, "truth.json", truth_path, sizeof truth_path);
  if (st == AVM_OK && unlink(truth_path) != 0 && errno != ENOENT)
    st = avm_fail(ctx, AVM_ERR_IO, "%s: cannot remove the old file: %s", truth_path, strerror(errno));
  if (st == AVM_OK) st = run_case(run, split);
  if (st != AVM_OK)
    for (int i = 0; i < run->written.count; ++i) unlink(run->written.paths[i]);
  free(run);
  return st;
}

AvmStatus avm_synth_write_case(AvmContext* ctx, const AvmSynthOptions* options, int case_index, const char* split,
                               const char* case_dir, AvmSynthProgressFn progress, void* user) {
  int count = options ? options->count : 1;
  return write_case_counted(ctx, options, case_index, count, split, case_dir, progress, user);
}

/* ================================================================== cohort files */

static AvmStatus write_cohort_json(AvmContext* ctx, const AvmSynthOptions* o, const int* split, const char* path) {
  cJSON* root = cJSON_CreateObject();
  cJSON_AddStringToObject(root, "generator", "AorticValveMesher avm_synth");
  cJSON_AddStringToObject(root, "generator_version", avm_version_string());
  cJSON_AddNumberToObject(root, "format_version", 1);
  avm_synth_json_add_seed(root, o->seed);
  cJSON_AddNumberToObject(root, "count", o->count);
  cJSON* opts = cJSON_AddObjectToObject(root, "options");
  cJSON_AddNumberToObject(opts, "surface_noise_mm", o->surface_noise_mm);
  cJSON_AddNumberToObject(opts, "target_triangles", o->target_triangles);
  cJSON_AddBoolToObject(opts, "write_ct", o->write_ct != 0);
  /* Family 1 with the default mesher writes no such keys: its cohort.json stays byte-identical. */
  if (o->family == 2) cJSON_AddNumberToObject(root, "family", 2);
  if (o->family == 2 || o->mesher != AVM_SYNTH_MESHER_AUTO) cJSON_AddStringToObject(opts, "mesher", avm_synth_mesher_name(o->mesher));
  int counts[3];
  avm_synth_split_counts(o->count, &counts[0], &counts[1], &counts[2]);
  cJSON* sc = cJSON_AddObjectToObject(root, "split_counts");
  cJSON* lists = cJSON_AddObjectToObject(root, "splits");
  for (int s = 0; s < 3; ++s) {
    cJSON_AddNumberToObject(sc, avm_synth_split_name(s), counts[s]);
    cJSON* list = cJSON_AddArrayToObject(lists, avm_synth_split_name(s));
    for (int i = 0; i < o->count; ++i) {
      if (split[i] != s) continue;
      char name[32];
      avm_synth_case_name(i, name, sizeof name);
      cJSON_AddItemToArray(list, cJSON_CreateString(name));
    }
  }
  cJSON* labels = cJSON_AddObjectToObject(root, "labels");
  for (int l = 0; l < AVM_SYNTH_LABEL_COUNT; ++l) {
    char key[8];
    snprintf(key, sizeof key, "%d", l);
    cJSON_AddStringToObject(labels, key, avm_synth_label_name(l));
  }
  return avm_synth_write_json(ctx, root, path);
}

static AvmStatus write_manifest(AvmContext* ctx, int count, const int* split, const char* path) {
  size_t capacity = 32 + (size_t)count * 48, used = 0;
  char* text = (char*)malloc(capacity);
  if (!text) return avm_fail(ctx, AVM_ERR_NO_MEMORY, "%s: out of memory", path);
  used += (size_t)snprintf(text, capacity, "case,split,dir\n");
  for (int i = 0; i < count; ++i) {
    char name[32];
    avm_synth_case_name(i, name, sizeof name);
    used += (size_t)snprintf(text + used, capacity - used, "%s,%s,%s\n", name, avm_synth_split_name(split[i]), name);
  }
  AvmStatus st = avm_write_file_atomic(ctx, path, text, used);
  free(text);
  return st;
}

AvmStatus avm_synth_cohort(AvmContext* ctx, const AvmSynthOptions* options, const char* out_dir,
                           AvmSynthProgressFn progress, void* user) {
  AvmStatus st = avm_synth_options_validate(ctx, options);
  if (st != AVM_OK) return st;
  if (!out_dir || !*out_dir) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "synth: no output directory given");
  st = make_dirs(ctx, out_dir);
  if (st != AVM_OK) return st;
  int* split = (int*)malloc(sizeof(int) * (size_t)options->count);
  if (!split) return avm_fail(ctx, AVM_ERR_NO_MEMORY, "synth: out of memory");
  st = avm_synth_assign_splits(ctx, options->seed, options->count, split);
  char path[4096], name[32];
  for (int i = 0; st == AVM_OK && i < options->count; ++i) {
    avm_synth_case_name(i, name, sizeof name);
    st = join_path(ctx, out_dir, name, path, sizeof path);
    if (st == AVM_OK)
      st = write_case_counted(ctx, options, i, options->count, avm_synth_split_name(split[i]), path, progress, user);
  }
  if (st == AVM_OK && progress && progress(user, options->count, options->count, "cohort"))
    st = avm_fail(ctx, AVM_ERR_CANCELLED, "synth: cancelled before writing the cohort files");
  if (st == AVM_OK) st = join_path(ctx, out_dir, "cohort.json", path, sizeof path);
  if (st == AVM_OK) st = write_cohort_json(ctx, options, split, path);
  if (st == AVM_OK) st = join_path(ctx, out_dir, "manifest.csv", path, sizeof path);
  if (st == AVM_OK) st = write_manifest(ctx, options->count, split, path);
  free(split);
  return st;
}

