/* Which model's localiser runs on a CT: the CLI and the viewer share this one rule
 * (avm_infer_model_for_ct in avm_infer_domain.h). */
#include <stdio.h>

#include "avm/avm_infer.h"
#include "avm/avm_infer_domain.h"
#include "avm_infer_frame.h"
#include "avm_internal.h"

AvmStatus avm_infer_model_for_ct(AvmContext* ctx, AvmInferModel** model, const AvmQuadMesh* templ, const AvmVolume* ct,
                                 const char* anyfov_onnx, int* switched, char* summary, size_t capacity) {
  char scratch[8];
  if (!summary || capacity == 0) summary = scratch, capacity = sizeof scratch;
  summary[0] = '\0';
  if (switched) *switched = 0;
  if (!model || !*model || !ct) return avm_fail(ctx, AVM_ERR_INVALID_ARGUMENT, "choosing a localiser: no model or no CT");
  double extent = 0, trained = 0;
  AvmLocaliserFit fit = avm_infer_localiser_fit(*model, ct, &extent, &trained);
  switch (fit) {
    case AVM_LOCALISER_FIT_ANY:
      snprintf(summary, capacity, "coarse + windowed (the model's): any field of view");
      return AVM_OK;
    case AVM_LOCALISER_FIT_UNKNOWN:
      snprintf(summary, capacity, "the model's: its sidecar records no training field of view to compare the CT with");
      return AVM_OK;
    case AVM_LOCALISER_FIT_INSIDE:
      snprintf(summary, capacity, "whole-CT (the model's): the CT's box (longest edge %.0f mm) is within its training CTs' %.0f mm",
               extent, trained);
      return AVM_OK;
    case AVM_LOCALISER_FIT_OUTSIDE: break;
  }
  FILE* probe = anyfov_onnx ? fopen(anyfov_onnx, "rb") : NULL;
  if (!probe) {
    snprintf(summary, capacity, "whole-CT (the model's): the CT's box (longest edge %.0f mm) is larger than its training "
             "CTs' %.0f mm and no any-field-of-view model is installed%s%s: the valve may be lost",
             extent, trained, anyfov_onnx ? " at " : "", anyfov_onnx ? anyfov_onnx : "");
    return AVM_OK;
  }
  fclose(probe);
  AvmInferModel* anyfov = NULL;
  AvmStatus st = avm_infer_model_load(ctx, anyfov_onnx, templ, &anyfov);
  if (st != AVM_OK) return st;
  AvmInferModel** slot = avm_infer_first_pass_slot(*model); /* a frame model keeps its own second pass */
  if (!slot) slot = model;
  avm_infer_model_destroy(*slot);
  *slot = anyfov;
  if (switched) *switched = 1;
  snprintf(summary, capacity, "coarse + windowed (%s): the CT's box (longest edge %.0f mm) is larger than the default "
           "localiser's training CTs (%.0f mm)", anyfov_onnx, extent, trained);
  return AVM_OK;
}
