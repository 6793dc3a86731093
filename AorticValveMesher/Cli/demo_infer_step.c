/* The demo's network step: CT -> localiser -> crop -> UNet-Disp -> mesh, evaluated against the
 * fitted ground truth (avm_infer.h). Skipped, with a line in the summary, when no model ships. */
#include <stdio.h>
#include <string.h>
#include <unistd.h>

#include "avm/avm_evaluate.h"
#include "avm/avm_infer.h"
#include "avm/avm_io.h"
#include "avm/avm_volume.h"
#include "avm_cli.h"

int avm_demo_infer_step(AvmContext* ctx, const char* case_dir, const char* template_path, const AvmQuadMesh* fitted,
                        const char* out_dir, FILE* summary) {
  char model[4096], ct_path[4096], pred_path[4096], eval_path[4096];
  snprintf(model, sizeof model, "%s/" AVM_CLI_DEFAULT_MODEL ".onnx", avm_cli_resources_dir());
  if (access(model, R_OK) != 0) {
    fprintf(summary, "network: skipped (no model at %s)\n", model);
    return 0;
  }
  snprintf(ct_path, sizeof ct_path, "%s/ct.nii.gz", case_dir);
  snprintf(pred_path, sizeof pred_path, "%s/predicted.vtp", out_dir);
  snprintf(eval_path, sizeof eval_path, "%s/network_evaluation.json", out_dir);
  double t0 = avm_cli_now();
  AvmQuadMesh* templ = NULL;
  AvmQuadMesh* pred = NULL;
  AvmInferModel* m = NULL;
  AvmVolume* ct = NULL;
  AvmInferTimes times;
  AvmEvaluation ev;
  AvmStatus st = avm_quadmesh_read(ctx, template_path, &templ);
  if (st == AVM_OK) st = avm_infer_model_load(ctx, model, templ, &m);
  if (st == AVM_OK) st = avm_volume_read(ctx, ct_path, &ct);
  if (st == AVM_OK) st = avm_infer_run(ctx, m, ct, NULL, &pred, &times);
  double elapsed = avm_cli_now() - t0;
  if (st == AVM_OK) st = avm_quadmesh_write(ctx, pred, pred_path);
  if (st == AVM_OK) st = avm_evaluate_reference(ctx, pred, fitted, NULL, NULL, &ev);
  if (st == AVM_OK) st = avm_evaluation_write_json(ctx, &ev, eval_path);
  if (st == AVM_OK) {
    fprintf(summary, "network: %s from ct.nii.gz (localiser %.3f s, crop %.3f s, UNet-Disp %.3f s; %.2f s with "
            "loading)\n  against the fitted mesh (%s):\n  %-9s %9s %9s %9s\n", pred_path, times.localise, times.crop,
            times.unet, elapsed, eval_path, "region", "APPD", "Chamfer", "HD");
    for (int r = 0; r < AVM_REGION_COUNT; ++r)
      fprintf(summary, "  %-9s %9.3f %9.3f %9.3f\n", avm_eval_region_name(r), ev.region[r].appd, ev.region[r].chamfer,
              ev.region[r].hausdorff);
  }
  avm_quadmesh_destroy(templ);
  avm_quadmesh_destroy(pred);
  avm_infer_model_destroy(m);
  avm_volume_destroy(ct);
  return st == AVM_OK ? 0 : -1;
}
