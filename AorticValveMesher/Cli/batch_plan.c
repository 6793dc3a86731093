/* avm batch: the plan of one case, i.e. which steps run, with which command line, reading and
 * writing which files (the resumability check in batch_case.c compares their times). */
#define _POSIX_C_SOURCE 200809L
#include <dirent.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>

#include "avm_cli.h"
#include "batch.h"

int batch_case_dir(const BatchOptions* o, const BatchCase* c, char* buf, size_t n) {
  snprintf(buf, n, "%.3800s/cases/%.127s", o->out, c->id);
  return avm_cli_mkdirs(buf);
}

void batch_case_file(const BatchOptions* o, const BatchCase* c, const char* name, char* buf, size_t n) {
  snprintf(buf, n, "%.2000s/cases/%.200s/%.200s", o->out, c->id, name);
}

void batch_copy(char* dst, size_t n, const char* src) {
  size_t len = strlen(src);
  if (len >= n) len = n - 1;
  memcpy(dst, src, len);
  dst[len] = '\0';
}

static void arg(Step* s, const char* text) {
  size_t len = strlen(text) + 1;
  if (s->argc >= BATCH_MAX_ARGS - 1 || s->used + len > sizeof s->storage) return;
  char* p = s->storage + s->used;
  memcpy(p, text, len);
  s->used += len;
  s->argv[s->argc++] = p;
  s->argv[s->argc] = NULL;
}

static void input(Step* s, const char* path) {
  if (path && *path && s->ninputs < BATCH_MAX_FILES) batch_copy(s->inputs[s->ninputs++], BATCH_PATH, path);
}

/* Every regular, non-hidden file of a folder (the case's surfaces, curves, landmarks, CT). */
static void input_dir(Step* s, const char* dir) {
  DIR* d = opendir(dir);
  if (!d) {
    input(s, dir); /* missing: the step itself reports it */
    return;
  }
  struct dirent* e;
  while ((e = readdir(d)) != NULL) {
    if (e->d_name[0] == '.') continue;
    char path[BATCH_PATH];
    struct stat sb;
    snprintf(path, sizeof path, "%.3000s/%.1000s", dir, e->d_name);
    if (stat(path, &sb) == 0 && S_ISREG(sb.st_mode)) input(s, path);
  }
  closedir(d);
}

static int file_exists(const char* path);

/* A shipped resource the step uses by default (a newer one reruns the step); skipped when absent. */
static void input_resource(Step* s, const char* relative) {
  char path[BATCH_PATH];
  snprintf(path, sizeof path, "%.3000s/%.1000s", avm_cli_resources_dir(), relative);
  if (file_exists(path)) input(s, path);
}

static Step* add_step(Plan* p, const BatchOptions* o, const char* name, const char* command) {
  Step* s = &p->steps[p->count++];
  memset(s, 0, sizeof *s);
  batch_copy(s->name, sizeof s->name, name);
  arg(s, o->self);
  arg(s, command);
  return s;
}

static int file_exists(const char* path) {
  struct stat sb;
  return stat(path, &sb) == 0 && S_ISREG(sb.st_mode);
}

/* The steps of one case with their commands, inputs and outputs; 0, or -1 (plan->error). */
int batch_plan_case(const BatchOptions* o, const BatchCase* c, Plan* p) {
  memset(p, 0, sizeof *p);
  char f[BATCH_PATH];
  const char* sources[3];
  char source_paths[3][BATCH_PATH];
  int nsrc = 0;
  if (o->steps & BATCH_FIT) {
    if (!c->dir[0]) return snprintf(p->error, sizeof p->error, "fit needs the case's case_dir"), -1;
    Step* s = add_step(p, o, "fit", "fit");
    arg(s, "--case"), arg(s, c->dir);
    batch_case_file(o, c, "fit.vtp", s->outputs[0], BATCH_PATH);
    batch_case_file(o, c, "fit.log.jsonl", s->outputs[1], BATCH_PATH);
    s->noutputs = 2;
    arg(s, "--out"), arg(s, s->outputs[0]), arg(s, "--log"), arg(s, s->outputs[1]), arg(s, "--quiet");
    if (o->template_path) arg(s, "--template"), arg(s, o->template_path), input(s, o->template_path);
    else input_resource(s, "Templates/avm_template_default.vtp");
    input_dir(s, c->dir);
    sources[nsrc] = "fit";
    batch_copy(source_paths[nsrc++], BATCH_PATH, s->outputs[0]);
  }
  if (o->steps & BATCH_INFER) {
    if (!c->ct[0]) return snprintf(p->error, sizeof p->error, "infer needs the case's ct (or case_dir)"), -1;
    Step* s = add_step(p, o, "infer", "infer");
    batch_case_file(o, c, "infer.vtp", s->outputs[0], BATCH_PATH);
    s->noutputs = 1;
    arg(s, "--ct"), arg(s, c->ct), arg(s, "--out"), arg(s, s->outputs[0]);
    input(s, c->ct);
    if (o->model) arg(s, "--model"), arg(s, o->model), input(s, o->model);
    else input_resource(s, AVM_CLI_DEFAULT_MODEL ".onnx"), input_resource(s, AVM_CLI_DEFAULT_MODEL ".json");
    input_resource(s, "Models/avm_localiser.onnx");
    if (o->template_path) arg(s, "--template"), arg(s, o->template_path), input(s, o->template_path);
    else input_resource(s, "Templates/avm_template_default.vtp");
    sources[nsrc] = "infer";
    batch_copy(source_paths[nsrc++], BATCH_PATH, s->outputs[0]);
  }
  if (!(o->steps & (BATCH_EVALUATE | BATCH_EXPORT | BATCH_MEASURE))) return 0;
  if (nsrc == 0) { /* no fit/infer this run: an earlier run's meshes, or the manifest's mesh */
    static const char* const earlier[] = {"fit", "infer"};
    for (int i = 0; i < 2; ++i) {
      snprintf(f, sizeof f, "%s.vtp", earlier[i]);
      batch_case_file(o, c, f, source_paths[nsrc], BATCH_PATH);
      if (file_exists(source_paths[nsrc])) sources[nsrc++] = earlier[i];
    }
    if (nsrc == 0 && c->mesh[0]) {
      sources[nsrc] = "mesh";
      batch_copy(source_paths[nsrc++], BATCH_PATH, c->mesh);
    }
    if (nsrc == 0)
      return snprintf(p->error, sizeof p->error,
                      "no mesh to evaluate/export: add fit or infer to --steps, or a mesh column to the manifest"), -1;
  }
  for (int k = 0; k < nsrc && (o->steps & BATCH_EVALUATE); ++k) {
    if (!c->reference[0] && !c->dir[0])
      return snprintf(p->error, sizeof p->error, "evaluate needs a reference or case_dir column"), -1;
    char name[64];
    snprintf(name, sizeof name, "evaluate-%s", sources[k]);
    Step* s = add_step(p, o, name, "evaluate");
    snprintf(f, sizeof f, "%s.eval.json", sources[k]);
    batch_case_file(o, c, f, s->outputs[0], BATCH_PATH);
    s->noutputs = 1;
    arg(s, "--mesh"), arg(s, source_paths[k]), input(s, source_paths[k]);
    if (c->reference[0]) arg(s, "--reference"), arg(s, c->reference), input(s, c->reference);
    else arg(s, "--case"), arg(s, c->dir), input_dir(s, c->dir);
    arg(s, "--json"), arg(s, s->outputs[0]), arg(s, "--quiet");
  }
  if (o->steps & BATCH_EXPORT) {
    const char* fmt = o->export_format ? o->export_format : "inp";
    Step* s = add_step(p, o, "export", "export");
    snprintf(f, sizeof f, "%s.%s", sources[0], fmt);
    batch_case_file(o, c, f, s->outputs[0], BATCH_PATH);
    s->noutputs = 1;
    arg(s, "--mesh"), arg(s, source_paths[0]), input(s, source_paths[0]);
    arg(s, "--format"), arg(s, fmt), arg(s, "--out"), arg(s, s->outputs[0]);
  }
  if (o->steps & BATCH_MEASURE) {
    Step* s = add_step(p, o, "measure", "measure");
    snprintf(f, sizeof f, "%s.measure.json", sources[0]);
    batch_case_file(o, c, f, s->outputs[0], BATCH_PATH);
    s->noutputs = 1;
    arg(s, "--mesh"), arg(s, source_paths[0]), input(s, source_paths[0]);
    arg(s, "--json"), arg(s, s->outputs[0]);
  }
  return 0;
}
