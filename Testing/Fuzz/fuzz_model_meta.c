/* libFuzzer harness: the model metadata JSON sidecar (<model>.json next to <model>.onnx)
 * as avm_infer_model_load validates it: format, crop size, spacing, intensity window,
 * node and quad counts against the template, the nodes file, the UNet-GCN spec and the
 * localiser block. The input is the sidecar. Its folder holds a copy of the shipped
 * nodes file (avm_unetdisp_nodes.bin) and empty .onnx files, so a sidecar that passes every
 * check stops at the network (OpenCV is not what this harness fuzzes). The template is the
 * shipped one (AVM_SOURCE_DIR/Resources/Templates). `-avm_make_seed=DIR` writes a UNet-GCN
 * sidecar seed (the shipped UNet-Disp sidecar is the other seed). */
#include "fuzz_common.h"

#include <sys/stat.h>

#include "avm/avm_infer.h"
#include "avm/avm_io.h"

#ifndef AVM_SOURCE_DIR
#error "AVM_SOURCE_DIR must name the source tree"
#endif

int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size);
int LLVMFuzzerInitialize(int* argc, char*** argv);

static char g_dir[512], g_onnx[600], g_side[600];
static AvmQuadMesh* g_templ = NULL;

static void copy_file(const char* from, const char* to) {
  FILE* in = fopen(from, "rb");
  FILE* out = fopen(to, "wb");
  if (!in || !out) {
    fprintf(stderr, "fuzz_model_meta: cannot copy %s to %s\n", from, to);
    abort();
  }
  char buf[65536];
  size_t n;
  while ((n = fread(buf, 1, sizeof buf, in)) > 0) fwrite(buf, 1, n, out);
  fclose(in);
  fclose(out);
}

static void touch(const char* dir, const char* name) {
  char p[1024];
  snprintf(p, sizeof p, "%s/%s", dir, name);
  FILE* f = fopen(p, "wb");
  if (f) fclose(f);
}

static const char kGcnSeed[] =
    "{\"format\": \"avm-unetgcn\", \"format_version\": 1, \"architecture\": \"unet-gcn\", \"network\": \"m.onnx\",\n"
    " \"feature_outputs\": [{\"name\": \"e3\", \"channels\": 64, \"size\": 4}, {\"name\": \"d2\", \"channels\": 32, "
    "\"size\": 8}],\n"
    " \"gcn_weights\": \"m_gcn.safetensors\",\n"
    " \"gcn\": {\"blocks\": [{\"features\": [\"e3\", \"d2\"], \"hidden\": 64, \"residual_units\": 1}],\n"
    "         \"activation\": \"leaky_relu\", \"negative_slope\": 0.01, \"disp_scale\": 0.1},\n"
    " \"adjacency\": \"template_quad_edges\", \"crop_size\": 32, \"spacing_mm\": 1.875,\n"
    " \"intensity\": {\"hu_min\": -500.0, \"hu_max\": 1200.0, \"hu_outside\": -1000.0},\n"
    " \"node_count\": 9837, \"quad_count\": 9432, \"nodes_file\": \"avm_unetdisp_nodes.bin\",\n"
    " \"localiser\": {\"network\": \"avm_localiser.onnx\", \"size\": 32, \"heat_size\": 8}}\n";

int LLVMFuzzerInitialize(int* argc, char*** argv) {
  for (int i = 1; i < *argc; ++i)
    if (strncmp((*argv)[i], "-avm_make_seed=", 15) == 0) {
      const char* dir = (*argv)[i] + 15;
      mkdir(dir, 0755);
      char p[1024];
      snprintf(p, sizeof p, "%s/unetgcn_seed.json", dir);
      FILE* f = fopen(p, "wb");
      if (f) {
        fputs(kGcnSeed, f);
        fclose(f);
      }
      exit(0);
    }
  const char* tmp = getenv("TMPDIR");
  snprintf(g_dir, sizeof g_dir, "%s/avm-fuzz-model-%ld", tmp && *tmp ? tmp : "/tmp", (long)getpid());
  mkdir(g_dir, 0755);
  snprintf(g_onnx, sizeof g_onnx, "%s/m.onnx", g_dir);
  snprintf(g_side, sizeof g_side, "%s/m.json", g_dir);
  char p[1024];
  snprintf(p, sizeof p, "%s/avm_unetdisp_nodes.bin", g_dir);
  copy_file(AVM_SOURCE_DIR "/Resources/Models/avm_unetdisp_nodes.bin", p);
  touch(g_dir, "m.onnx");
  touch(g_dir, "avm_localiser.onnx");
  touch(g_dir, "avm_unetdisp.onnx");
  AvmContext* ctx = avm_context_create();
  if (avm_quadmesh_read(ctx, AVM_SOURCE_DIR "/Resources/Templates/avm_template_default.vtp", &g_templ) != AVM_OK) {
    fprintf(stderr, "fuzz_model_meta: %s\n", avm_context_message(ctx));
    abort();
  }
  avm_context_destroy(ctx);
  return 0;
}

int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static AvmContext* ctx = NULL;
  if (!ctx) ctx = fuzz_context();
  FILE* f = fopen(g_side, "wb");
  if (!f) abort();
  if (size) fwrite(data, 1, size, f);
  fclose(f);
  AvmInferModel* m = NULL;
  AvmStatus st = avm_infer_model_load(ctx, g_onnx, g_templ, &m);
  fuzz_check_message(ctx, st);
  if (st == AVM_OK) abort(); /* the networks are empty files: loading must fail */
  if (m) abort();
  return 0;
}
