/* libFuzzer harness: Slicer markups JSON from a buffer, as a curve and as landmarks. */
#include "fuzz_common.h"

#include "avm/avm_geometry.h"
#include "avm/avm_markups.h"

int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static AvmContext* ctx = NULL;
  if (!ctx) ctx = fuzz_context();
  AvmPolyline* curve = NULL;
  AvmStatus st = avm_markups_parse_curve(ctx, "fuzz.mrk.json", (const char*)data, size, &curve);
  fuzz_check_message(ctx, st);
  if (st == AVM_OK) {
    if (!curve || avm_polyline_point_count(curve) < 2) abort(); /* a curve has >= 2 points */
    (void)avm_polyline_length(curve);
  } else if (curve) {
    abort(); /* NULL on failure */
  }
  avm_polyline_destroy(curve);
  AvmLandmarks* marks = NULL;
  st = avm_markups_parse_landmarks(ctx, NULL, (const char*)data, size, &marks);
  fuzz_check_message(ctx, st);
  if (st == AVM_OK) {
    double p[3];
    for (size_t i = 0; i < avm_landmarks_count(marks); ++i) (void)avm_landmarks_get(marks, i, p);
    (void)avm_landmarks_require_valve_labels(ctx, "fuzz", marks, 1);
  } else if (marks) {
    abort();
  }
  avm_landmarks_destroy(marks);
  return 0;
}
