/* AorticValveMesher: is a CT like the ones a model was trained on?
 *
 * A model's sidecar may record its training data in "training_data" (written by the training
 * scripts, Resources/Training/avm_data_stats.py): per index axis the range of voxel spacing
 * ("spacing_mm": {"min": [3], "max": [3]}) and of field of view ("field_of_view_mm"), and the
 * range over the training crops of the crops' 1st, 50th and 99th intensity percentiles, in the
 * network's normalised units ("crop_percentiles": {"p": [1, 50, 99], "min": [3], "max": [3]}).
 * avm_infer_run compares each CT (and its crop) with these ranges and records warnings; it
 * never refuses. Spacing and field of view count as outside when more than 5% beyond the range,
 * a percentile when more than 0.05 beyond it. A sidecar without "training_data" (the models
 * shipped before it existed) gives no warning and says that nothing is known.
 */
#ifndef AVM_INFER_DOMAIN_H
#define AVM_INFER_DOMAIN_H

#include "avm_infer.h"

#ifdef __cplusplus
extern "C" {
#endif

#define AVM_DOMAIN_MAX_WARNINGS 8
#define AVM_DOMAIN_WARNING_CAPACITY 200

typedef struct AvmInferDomain {
  int known;                 /* the sidecar records its training data */
  double spacing_mm[3];      /* the CT's voxel spacing per index axis */
  double fov_mm[3];          /* the CT's field of view (dims x spacing) per index axis */
  double crop_percentiles[3];/* the crop's 1st, 50th and 99th percentiles (normalised units) */
  int n_warnings;
  char warnings[AVM_DOMAIN_MAX_WARNINGS][AVM_DOMAIN_WARNING_CAPACITY];
} AvmInferDomain;

/* The check of the last avm_infer_run's CT against the model's training data (zeroed before
 * the first run). */
AVM_API const AvmInferDomain* avm_infer_last_domain(const AvmInferModel* model);

/* How a model's localiser stands to a CT's size (avm_infer_localiser_fit). */
typedef enum AvmLocaliserFit {
  AVM_LOCALISER_FIT_UNKNOWN = -1, /* no localiser, or the sidecar records no training data */
  AVM_LOCALISER_FIT_OUTSIDE = 0,  /* the CT is larger than the training CTs: the valve may be lost */
  AVM_LOCALISER_FIT_INSIDE = 1,   /* the CT is no larger than the training CTs */
  AVM_LOCALISER_FIT_ANY = 2       /* coarse + windowed localiser: any field of view by construction */
} AvmLocaliserFit;

/* Whether the model's localiser was trained on CTs as large as ct. A localiser whose one network
 * sees the CT's whole LPS cell box (resampled to a fixed grid) only knows the fields of view it was
 * trained on: the CT is OUTSIDE when its cell box, along some LPS axis, is more than 5% longer than
 * the largest training field of view the sidecar records (training_data.field_of_view_mm.max, the
 * largest of its three axes, so that storage order does not matter). extent_mm and trained_mm (may
 * be NULL) receive the CT's longest box edge and that training field of view (0 when unknown). */
AVM_API AvmLocaliserFit avm_infer_localiser_fit(const AvmInferModel* model, const AvmVolume* ct, double* extent_mm,
                                                double* trained_mm);

/* The localiser to run on ct, by one rule shared by the CLI and the viewer: *model is kept when its
 * localiser fits ct (avm_infer_localiser_fit: INSIDE, ANY, or UNKNOWN when the sidecar records no
 * training field of view); when ct is larger than its training CTs (OUTSIDE) and anyfov_onnx names a
 * readable model, that model is loaded with templ and replaces *model (the old one destroyed; *switched,
 * may be NULL, set to 1). summary (may be NULL) receives one line naming the localiser and why, and
 * says when the valve may be lost because no any-field-of-view model is installed. Fails only when
 * that model exists but does not load; *model is then unchanged. */
AVM_API AvmStatus avm_infer_model_for_ct(AvmContext* ctx, AvmInferModel** model, const AvmQuadMesh* templ,
                                         const AvmVolume* ct, const char* anyfov_onnx, int* switched, char* summary,
                                         size_t capacity);

/* The check as a JSON object ({"known": .., "warnings": [..], "spacing_mm": .., ...}) into buf
 * (NUL-terminated, truncated to capacity); returns the length it needed. */
AVM_API size_t avm_infer_domain_json(const AvmInferDomain* domain, char* buf, size_t capacity);

#ifdef __cplusplus
}
#endif
#endif
