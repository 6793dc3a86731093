/* Inference (avm_infer.h) with the shipped models, without PyTorch: on a generated case the
 * models were not trained on, UNet-Disp and UNet-GCN (quad) predict a mesh with the template's
 * topology that lies on the case's surfaces (whole-valve Chamfer distance under 1.5 mm, where
 * the template itself is farther than 3 mm), twice the same, and a model that does not fit
 * the template, or is not there, is refused with a message naming it. The C-vs-PyTorch
 * agreement is checked by check_infer_vs_torch / check_unetgcn_vs_torch. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "avm/avm_evaluate.h"
#include "avm/avm_infer.h"
#include "avm/avm_io.h"
#include "avm/avm_synth.h"
#include "avm/avm_template.h"
#include "avm_test.h"

/* Whole-valve Chamfer distance of mesh to the case's surfaces. */
static double whole_chamfer(AvmContext* ctx, const AvmQuadMesh* mesh, AvmSurface* const surfaces[AVM_COMPONENT_COUNT]) {
  AvmEvaluation ev;
  AvmStatus st = avm_evaluate_surfaces(ctx, mesh, (const AvmSurface* const*)surfaces, NULL, NULL, &ev);
  AVM_CHECK_MSG(st == AVM_OK, "%s", avm_context_message(ctx));
  return st == AVM_OK ? ev.region[AVM_REGION_WHOLE].chamfer : INFINITY;
}

static void check_model(AvmContext* ctx, const char* file, const char* architecture, const AvmQuadMesh* templ,
                        const AvmVolume* ct, AvmSurface* const surfaces[AVM_COMPONENT_COUNT]) {
  char path[1024];
  snprintf(path, sizeof path, "%s/Models/%s", AVM_RESOURCES_DIR, file);
  AvmInferModel* model = NULL;
  AVM_CHECK_STATUS(avm_infer_model_load(ctx, path, templ, &model), AVM_OK);
  if (!model) {
    fprintf(stderr, "%s: %s\n", path, avm_context_message(ctx));
    return;
  }
  AVM_CHECK(strcmp(avm_infer_architecture(model), architecture) == 0);
  AVM_CHECK(avm_infer_crop_size(model) > 0 && avm_infer_crop_spacing(model) > 0);
  AvmQuadMesh *a = NULL, *b = NULL;
  AVM_CHECK_STATUS(avm_infer_run(ctx, model, ct, NULL, &a, NULL), AVM_OK);
  AVM_CHECK_STATUS(avm_infer_run(ctx, model, ct, NULL, &b, NULL), AVM_OK);
  if (a && b) {
    size_t n = avm_quadmesh_point_count(a);
    AVM_CHECK(n == avm_quadmesh_point_count(templ) && avm_quadmesh_quad_count(a) == avm_quadmesh_quad_count(templ));
    AVM_CHECK(memcmp(avm_quadmesh_quads(a), avm_quadmesh_quads(templ), 4 * avm_quadmesh_quad_count(a) * sizeof(int32_t)) == 0);
    AVM_CHECK(avm_quadmesh_find_landmark(a, "H0") == avm_quadmesh_find_landmark(templ, "H0"));
    const double* x = avm_quadmesh_points(a);
    int finite = 1;
    for (size_t i = 0; i < 3 * n; ++i) finite &= isfinite(x[i]) != 0;
    AVM_CHECK(finite);
    AVM_CHECK_MSG(memcmp(x, avm_quadmesh_points(b), 3 * n * sizeof(double)) == 0, "%s: two runs differ", file);
    double d = whole_chamfer(ctx, a, surfaces);
    printf("%s: whole Chamfer %.3f mm to the case's surfaces\n", file, d);
    AVM_CHECK_MSG(d < 1.5, "%s: whole Chamfer %.3f mm (bar 1.5 mm)", file, d);
  }
  /* a crop centred 40 mm off the valve gives a mesh far from it: the result follows the image */
  double centre[3] = {0, 0, 0};
  AVM_CHECK_STATUS(avm_infer_localise(ctx, model, ct, centre), AVM_OK);
  centre[0] += 40.0;
  AvmQuadMesh* off = NULL;
  AVM_CHECK_STATUS(avm_infer_run(ctx, model, ct, centre, &off, NULL), AVM_OK);
  if (off) AVM_CHECK(whole_chamfer(ctx, off, surfaces) > 5.0);
  avm_quadmesh_destroy(off);
  avm_quadmesh_destroy(a);
  avm_quadmesh_destroy(b);
  avm_infer_model_destroy(model);
}

static void test_refusals(AvmContext* ctx, const AvmQuadMesh* templ) {
  AvmInferModel* model = (AvmInferModel*)1;
  AVM_CHECK(avm_infer_model_load(ctx, "/nonexistent/model.onnx", templ, &model) != AVM_OK);
  AVM_CHECK(model == NULL);
  AVM_CHECK_CONTAINS(avm_context_message(ctx), "/nonexistent/model");
  /* a template with another node count than the model's */
  AvmTemplateParams p;
  avm_template_params_default(&p);
  p.leaflet_u = 11;
  p.leaflet_v = 6;
  AvmQuadMesh* small = NULL;
  AVM_CHECK_STATUS(avm_template_generate(ctx, &p, NULL, &small), AVM_OK);
  char path[1024];
  snprintf(path, sizeof path, "%s/Models/avm_unetdisp.onnx", AVM_RESOURCES_DIR);
  model = (AvmInferModel*)1;
  AVM_CHECK(avm_infer_model_load(ctx, path, small, &model) != AVM_OK);
  AVM_CHECK(model == NULL);
  AVM_CHECK_CONTAINS(avm_context_message(ctx), "avm_unetdisp");
  avm_quadmesh_destroy(small);
}

int main(void) {
  char path[1024];
  snprintf(path, sizeof path, "%s/Models/avm_unetdisp.onnx", AVM_RESOURCES_DIR);
  if (access(path, R_OK) != 0) {
    printf("no shipped model %s: skipped\n", path);
    return 77;
  }
  AvmContext* ctx = avm_context_create();
  AvmQuadMesh* templ = NULL;
  snprintf(path, sizeof path, "%s/Templates/avm_template_default.vtp", AVM_RESOURCES_DIR);
  AVM_CHECK_STATUS(avm_quadmesh_read(ctx, path, &templ), AVM_OK);
  /* a case of a seed the cohort the models learnt from does not use */
  AvmSynthOptions opt;
  avm_synth_options_default(&opt);
  opt.target_triangles = 20000; /* enough to measure a Chamfer distance, fast under the sanitizers */
  AvmSynthCase c;
  avm_synth_sample_case(424242u, 3, &c);
  AvmSurface* surfaces[AVM_COMPONENT_COUNT] = {NULL};
  AvmVolume *ct = NULL, *labels = NULL;
  AVM_CHECK_STATUS(avm_synth_case_surfaces(ctx, &opt, &c, surfaces), AVM_OK);
  AVM_CHECK_STATUS(avm_synth_render_ct(ctx, &c, &ct, &labels), AVM_OK);
  if (templ && ct && surfaces[0]) {
    /* the control: the template as it is lies far from the case */
    double d0 = whole_chamfer(ctx, templ, surfaces);
    printf("template as it is: whole Chamfer %.3f mm\n", d0);
    AVM_CHECK(d0 > 3.0);
    check_model(ctx, "avm_unetdisp.onnx", "unet-disp", templ, ct, surfaces);
    check_model(ctx, "avm_unetgcn_quad.onnx", "unet-gcn", templ, ct, surfaces);
    test_refusals(ctx, templ);
  }
  for (int k = 0; k < AVM_COMPONENT_COUNT; ++k) avm_surface_destroy(surfaces[k]);
  avm_volume_destroy(ct);
  avm_volume_destroy(labels);
  avm_quadmesh_destroy(templ);
  avm_context_destroy(ctx);
  return AVM_TEST_EXIT_CODE();
}
