/* avm infer: CT -> localisation -> crop -> UNet-Disp or UNet-GCN -> quad mesh in LPS (avm_infer.h). */
#include <ctype.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "avm/avm_geometry.h"
#include "avm/avm_infer.h"
#include "avm/avm_infer_domain.h"
#include "avm/avm_io.h"
#include "avm/avm_refine.h"
#include "avm/avm_template.h"
#include "avm/avm_volume.h"
#include "avm_cli.h"
#include "slicer_infer_xml.h"

static const char* const kInferOptions[] = {"ct=", "model=", "template=", "out=", "centre=", "save-crop=", "timings",
                                            "refine", "refine-iterations=", "help", NULL};

static void print_help(void) {
  printf("usage: avm infer --ct CT --out mesh.vtp [--model M.onnx] [options]\n"
         "       avm infer CT mesh.vtp [options]      (the 3D Slicer module's order; --xml: its description)\n\n"
         "Predicts the valve's quad mesh from a CT with the shipped networks (OpenCV dnn):\n"
         "the localiser finds the valve centre, a crop around it goes through the model's network,\n"
         "which moves the template nodes: UNet-Disp (a displacement field) or UNet-GCN (a CNN whose\n"
         "features drive graph-convolution blocks over the template's edges); the model's sidecar\n"
         "names the architecture. The mesh is in patient LPS mm with the template's arrays\n"
         "(components, node sets, landmarks), like a fitted mesh.\n\n"
         "  --ct FILE         CT volume (.nii/.nii.gz/.nrrd/.mha)                      required\n"
         "  --out FILE        predicted mesh (.vtp/.vtk/.vtu)                          required\n"
         "  --model FILE      network .onnx with its .json sidecar (UNet-GCN: and its\n"
         "                    .safetensors graph weights) (default\n"
         "                    Resources/Models/avm_unetdisp.onnx; for a CT larger than\n"
         "                    that model's training CTs, avm_unetdisp_anyfov.onnx, whose\n"
         "                    localiser finds the valve in any field of view)\n"
         "  --template FILE   quad template (default Resources/Templates/avm_template_default.vtp)\n"
         "  --centre X,Y,Z    crop centre in LPS mm instead of the localiser's\n"
         "  --save-crop FILE  also write the network input of the last pass (float32 raw, [k][j][i],\n"
         "                    with a one-line FILE.json giving its centre, the localised centre\n"
         "                    before any re-centring, its size and frame R (row-major; the identity\n"
         "                    but for a frame model))\n"
         "  --refine          then pull the mesh onto the CT (avm_refine.h): wall nodes along their\n"
         "                    normals to the blood-to-wall edge, leaflet nodes to the darker sheet in\n"
         "                    the blood, the displacement kept smooth over the template's grid and the\n"
         "                    leaflets' attachment on the wall's; one progress line per iteration\n"
         "  --refine-iterations N  outer iterations of --refine (default 3, 1..20)\n"
         "  --timings         print the step times (and the peak memory) as one JSON line on stdout;\n"
         "                    the model is loaded while the CT is read (model_load_s, ct_read_s overlap);\n"
         "                    \"training_domain\" compares the CT with the model's training data\n\n"
         "A CT unlike the model's training data (voxel spacing, field of view, the crop's intensity\n"
         "percentiles, as its sidecar's training_data records them) is predicted all the same, with a\n"
         "warning on stderr for each difference.\n"
         "Exit codes: 0 done, 1 inference or writing failed, 2 bad command line.\n");
}

/* Peak resident memory of this process image in MB (Linux /proc/self/status VmHWM; -1 elsewhere).
 * Unlike getrusage, it starts afresh at exec, so a parent's size never shows up here. */
static double peak_rss_mb(void) {
  FILE* f = fopen("/proc/self/status", "r");
  char line[256];
  double kb = -1;
  while (f && fgets(line, sizeof line, f))
    if (strncmp(line, "VmHWM:", 6) == 0) kb = strtod(line + 6, NULL);
  if (f) fclose(f);
  return kb < 0 ? -1 : kb / 1024.0;
}

/* The model is loaded in a second thread while the main thread reads the CT (no VTK in the
 * model loading: OpenCV, cJSON and the library's own code, with its own context). */
typedef struct ModelJob {
  const char* path;
  const AvmQuadMesh* templ;
  AvmContext* ctx;
  AvmInferModel* model;
  AvmStatus status;
  double seconds;
} ModelJob;

static void* model_job(void* arg) {
  ModelJob* job = (ModelJob*)arg;
  double t = avm_cli_now();
  job->status = avm_infer_model_load(job->ctx, job->path, job->templ, &job->model);
  job->seconds = avm_cli_now() - t;
  return NULL;
}

/* One line per refinement iteration: stderr, or Slicer's progress on stdout. */
static void refine_progress(void* user, int32_t iteration, int32_t iterations, double mean_move_mm, size_t evidence) {
  (void)user;
  if (avm_cli_slicer_mode()) avm_cli_slicer_progress(0.9 + 0.1 * iteration / iterations);
  else fprintf(stderr, "avm infer: refine iteration %d/%d: nodes moved %.3f mm on average, %zu with evidence\n",
               (int)iteration, (int)iterations, mean_move_mm, evidence);
}

static int parse_centre(const char* text, double c[3]) {
  char* end = NULL;
  for (int i = 0; i < 3; ++i) {
    c[i] = strtod(text, &end);
    if (end == text) return 0;
    text = end;
    if (i < 2) {
      if (*text != ',') return 0;
      ++text;
    }
  }
  return *end == '\0';
}

/* Without --model: a CT larger than the default model's training CTs goes to the any-field-of-view
 * model (avm_infer_model_for_ct, the rule the viewer uses too); *model may be replaced. */
static AvmStatus choose_localiser(AvmContext* ctx, AvmInferModel** model, const AvmQuadMesh* templ, const AvmVolume* ct,
                                  char* why, size_t cap) {
  char path[4096];
  snprintf(path, sizeof path, "%s/" AVM_CLI_ANYFOV_MODEL ".onnx", avm_cli_resources_dir());
  return avm_infer_model_for_ct(ctx, model, templ, ct, path, NULL, why, cap);
}

int avm_cmd_infer(int argc, char** argv) {
  static const char* const positional[] = {"ct", "out", NULL}; /* <index> 0 and 1 of slicer/infer.xml */
  int slicer_exit;
  if (!avm_cli_slicer_args("infer", avm_slicer_xml_infer, kInferOptions, positional, &argc, &argv, &slicer_exit))
    return slicer_exit;
  if (avm_cli_flag(argc, argv, "help")) {
    print_help();
    return AVM_EXIT_OK;
  }
  if (!avm_cli_check_options("infer", argc, argv, kInferOptions)) return AVM_EXIT_USAGE;
  const char* ct_path = avm_cli_option(argc, argv, "ct", NULL);
  const char* out = avm_cli_option(argc, argv, "out", NULL);
  if (!ct_path || !out) return avm_cli_usage_error("infer", "--ct FILE and --out FILE are required (see avm infer --help)");
  double centre[3];
  const char* centre_opt = avm_cli_option(argc, argv, "centre", NULL);
  if (centre_opt && !parse_centre(centre_opt, centre))
    return avm_cli_usage_error("infer", "--centre wants X,Y,Z in mm, got \"%s\"", centre_opt);
  char model_path[4096], template_path[4096];
  const char* model_opt = avm_cli_option(argc, argv, "model", NULL);
  const char* templ_opt = avm_cli_option(argc, argv, "template", NULL);
  snprintf(model_path, sizeof model_path, "%s", model_opt ? model_opt : "");
  if (!model_opt) snprintf(model_path, sizeof model_path, "%s/" AVM_CLI_DEFAULT_MODEL ".onnx", avm_cli_resources_dir());
  if (templ_opt) snprintf(template_path, sizeof template_path, "%s", templ_opt);
  else snprintf(template_path, sizeof template_path, "%s/Templates/avm_template_default.vtp", avm_cli_resources_dir());
  const char* save_crop = avm_cli_option(argc, argv, "save-crop", NULL);
  AvmRefineParams refine;
  avm_refine_params_default(&refine);
  const int do_refine = avm_cli_flag(argc, argv, "refine");
  const char* refine_iter = avm_cli_option(argc, argv, "refine-iterations", NULL);
  if (refine_iter) {
    char* end = NULL;
    long v = strtol(refine_iter, &end, 10);
    if (!isdigit((unsigned char)refine_iter[0]) || end == refine_iter || *end != '\0' || v < 1 || v > 20)
      return avm_cli_usage_error("infer", "--refine-iterations wants 1..20, got \"%s\"", refine_iter);
    refine.iterations = (int32_t)v;
  }

  double t0 = avm_cli_now();
  AvmContext* ctx = avm_cli_context_create();
  AvmQuadMesh* templ = NULL;
  AvmQuadMesh* mesh = NULL;
  AvmInferModel* model = NULL;
  AvmVolume* ct = NULL;
  AvmInferTimes times;
  AvmStatus st;
  if (!templ_opt && access(template_path, R_OK) != 0) st = avm_template_generate(ctx, NULL, NULL, &templ);
  else st = avm_quadmesh_read(ctx, template_path, &templ);
  double t_templ = avm_cli_now();
  ModelJob job = {model_path, templ, avm_cli_context_create(), NULL, AVM_OK, 0.0};
  pthread_t loader;
  int threaded = st == AVM_OK && pthread_create(&loader, NULL, model_job, &job) == 0;
  if (st == AVM_OK && !threaded) model_job(&job);
  AvmStatus st_ct = st == AVM_OK ? avm_volume_read(ctx, ct_path, &ct) : st;
  double t_ct = avm_cli_now();
  if (threaded) pthread_join(loader, NULL);
  model = job.model;
  if (st == AVM_OK && job.status != AVM_OK) /* the model's fault first, as when loading came first */
    st = avm_fail(ctx, job.status, "%s", avm_context_message(job.ctx));
  else if (st == AVM_OK) st = st_ct;
  avm_context_destroy(job.ctx);
  char localiser[1024];
  snprintf(localiser, sizeof localiser, "%s", centre_opt ? "none (--centre given)" : "the model's (--model given)");
  double t_joined = avm_cli_now();
  if (st == AVM_OK && !model_opt && !centre_opt) st = choose_localiser(ctx, &model, templ, ct, localiser, sizeof localiser);
  double t_ready = avm_cli_now();
  job.seconds += t_ready - t_joined; /* a second model loaded for the CT's size counts as model loading */
  if (st == AVM_OK) st = avm_infer_run(ctx, model, ct, centre_opt ? centre : NULL, &mesh, &times);
  double t_net = avm_cli_now();
  if (st == AVM_OK && do_refine) st = avm_infer_refine(ctx, ct, &refine, mesh, NULL, refine_progress, NULL);
  double t_run = avm_cli_now();
  if (st == AVM_OK) st = avm_quadmesh_write(ctx, mesh, out);
  double t_write = avm_cli_now();
  if (st == AVM_OK && save_crop) { /* the network input, for cross-checks against PyTorch */
    double c[3], R[9], localised[3];
    st = avm_infer_last_crop(ctx, model, c, R, localised);
    int32_t s = avm_infer_crop_size(model);
    size_t n = (size_t)s * s * s;
    float* buf = st == AVM_OK ? malloc(n * sizeof(float)) : NULL;
    if (st == AVM_OK && !buf) st = avm_fail(ctx, AVM_ERR_NO_MEMORY, "infer: out of memory");
    if (st == AVM_OK) st = avm_infer_crop_frame(ctx, model, ct, c, R, buf);
    if (st == AVM_OK) {
      char meta[4200];
      snprintf(meta, sizeof meta, "%s.json", save_crop);
      FILE* f = fopen(save_crop, "wb");
      FILE* g = fopen(meta, "w");
      if (!f || !g || fwrite(buf, sizeof(float), n, f) != n ||
          fprintf(g, "{\"centre_lps_mm\": [%.17g, %.17g, %.17g], \"localised_centre_lps_mm\": [%.17g, %.17g, %.17g], "
                  "\"recentre_passes\": %d, \"crop_size\": %d, \"frame_rows\": [%.17g, %.17g, %.17g, %.17g, %.17g, "
                  "%.17g, %.17g, %.17g, %.17g]}\n", c[0], c[1], c[2], localised[0], localised[1], localised[2],
                  (int)avm_infer_recentre_passes(model), (int)s, R[0], R[1], R[2], R[3], R[4], R[5], R[6], R[7], R[8]) < 0)
        st = avm_fail(ctx, AVM_ERR_IO, "%s: cannot write the crop", save_crop);
      if (f && fclose(f) != 0) st = avm_fail(ctx, AVM_ERR_IO, "%s: cannot write the crop", save_crop);
      if (g && fclose(g) != 0) st = avm_fail(ctx, AVM_ERR_IO, "%s: cannot write the crop", meta);
    }
    free(buf);
  }
  if (st == AVM_OK) /* progress: which localiser ran and why */
    fprintf(avm_cli_slicer_mode() ? stdout : stderr, "avm infer: localiser: %s\n", localiser);
  int code = AVM_EXIT_OK;
  char domain[4096] = "null";
  if (st == AVM_OK) { /* warn, never refuse, when the CT is unlike the model's training data */
    const AvmInferDomain* d = avm_infer_last_domain(model);
    avm_infer_domain_json(d, domain, sizeof domain);
    for (int w = 0; w < d->n_warnings; ++w) fprintf(stderr, "avm infer: warning: %s: %s\n", ct_path, d->warnings[w]);
  }
  if (st != AVM_OK) {
    code = avm_cli_report("infer", ctx);
  } else if (avm_cli_flag(argc, argv, "timings")) {
    /* the localiser's name (the summary up to its reason), kept JSON-safe */
    char localiser_name[256];
    size_t n = 0;
    for (const char* c = localiser; *c && *c != ':' && n + 1 < sizeof localiser_name; ++c)
      if (*c != '"' && *c != '\\' && (unsigned char)*c >= 0x20) localiser_name[n++] = *c;
    localiser_name[n] = '\0';
    printf("{\"architecture\": \"%s\", \"template_read_s\": %.4f, \"model_load_s\": %.4f, \"ct_read_s\": %.4f, "
           "\"localise_s\": %.4f, \"crop_s\": %.4f, \"unet_s\": %.4f, \"infer_s\": %.4f, \"write_s\": %.4f, "
           "\"refine_s\": %.4f, \"total_s\": %.4f, \"peak_rss_mb\": %.1f, \"localiser\": \"%s\", "
           "\"training_domain\": %s}\n",
           avm_infer_architecture(model), t_templ - t0, job.seconds, t_ct - t_templ, times.localise, times.crop,
           times.unet, t_run - t_ready, t_write - t_run, t_run - t_net, t_write - t0, peak_rss_mb(), localiser_name, domain);
  } else {
    fprintf(avm_cli_slicer_mode() ? stdout : stderr, "predicted %zu nodes in %.2f s -> %s\n", avm_quadmesh_point_count(mesh), t_write - t0, out);
  }
  avm_quadmesh_destroy(mesh);
  avm_quadmesh_destroy(templ);
  avm_infer_model_destroy(model);
  avm_volume_destroy(ct);
  avm_context_destroy(ctx);
  return code;
}
