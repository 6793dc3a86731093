/* AorticValveMesher network inference: CT -> localisation -> crop -> UNet-Disp or UNet-GCN -> quad mesh.
 *
 * The networks are ONNX files run by OpenCV dnn (a thin C++ bridge); everything around them
 * is here in C and mirrors Resources/Training/avm_net_common.py exactly:
 *
 *   intensity   n = clamp((HU - hu_min) / (hu_max - hu_min), 0, 1) * 2 - 1; HU outside the CT is
 *               hu_outside (trilinear, avm_volume_sample_lps).
 *   localiser   patient space only: every input is resampled from the CT at fixed LPS points, so
 *               the CT's voxel order, slice order, direction matrix and spacing never change the
 *               centre. The fine network takes L^3 trilinear samples over a box [lo, lo + E]: the
 *               sample t along LPS axis a at lo + (t + 0.5) E / L; its heat map H^3 is
 *               soft-argmaxed and heat voxel t stands for lo + (t + 0.5) E / H. The box is, with the
 *               sidecar's "window_mm" W, the LPS box of size W centred on the coarse centre (or on
 *               the CT's box centre without a coarse network), re-centred "passes" times on the
 *               previous answer, and kept inside the CT's cell box (shrunk to the CT's extent along
 *               an axis where the CT is shorter than W, shifted inwards where it would stick out);
 *               without "window_mm", the CT's cell box (the LPS-aligned bounding
 *               box of its voxel cells). An optional "coarse" network {"network", "spacing_mm" s,
 *               "stride" r} first sees the whole cell box on a grid of spacing s (each point the
 *               mean of the voxels whose centres lie in its s-cube; padded with hu_outside to a
 *               multiple of r, centred on the box) and gives a heat map at stride r over it.
 *   crop        S^3 voxels at s mm, axis-aligned in LPS around the centre c: voxel (a, b, k) is at
 *               c + s ((a, b, k) - (S - 1) / 2); tensor order [k][b][a].
 *   nodes       initial template nodes T (crop-normalised, from the model's nodes file); the
 *               displacement field D (3 x S^3) is sampled trilinearly at T (u = -1 / +1 are the
 *               first / last voxel centres, clamped to the border), and node i in LPS is
 *               c + h (T_i + D(T_i)) with h = s (S - 1) / 2.
 *
 *   UNet-GCN    (sidecar format "avm-unetgcn", Resources/Training/avm_gcn.py and GCN_SPEC.md
 *               there) NAME.onnx is the CNN, whose named outputs are the feature maps of the
 *               sidecar's "feature_outputs"; graph-convolution blocks over the template's quad
 *               edges (weights: the safetensors file "gcn_weights", float32) sample them at the
 *               current nodes (the trilinear convention above) and each add a displacement to
 *               the crop-normalised nodes u, starting from T; node i in LPS is c + h u_i.
 *
 * A model is NAME.onnx plus its sidecar NAME.json naming the architecture ("format":
 * "avm-unetdisp" as written by Resources/Training/train_unetdisp.py, or "avm-unetgcn"), the crop
 * size, spacing, normalisation, node count, the nodes file and the localiser network. Loading
 * refuses, with a message naming the file, a sidecar that is missing or malformed, a node (or,
 * for UNet-GCN, quad) count that differs from the template's, an ONNX file OpenCV cannot read,
 * networks whose input or output shapes do not match, and a weights file that is not valid
 * safetensors or whose tensor names, dtypes or shapes differ from what the sidecar describes.
 */
#ifndef AVM_INFER_H
#define AVM_INFER_H

#include "avm_core.h"
#include "avm_geometry.h"
#include "avm_volume.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct AvmInferModel AvmInferModel;

/* Seconds spent in each step of avm_infer_run (wall clock): localise = resampling + localiser
 * network + soft-argmax (0 when the centre is given), crop, unet = the UNet-Disp network + node
 * sampling and mapping (UNet-GCN: its CNN + the graph blocks + mapping). */
typedef struct AvmInferTimes {
  double localise, crop, unet;
} AvmInferTimes;

/* Load a model: onnx_path (its sidecar is the same path with .json instead of .onnx) and the
 * template whose nodes and arrays the predicted mesh takes (node count must match the model).
 * templ is copied; the caller keeps ownership. */
AVM_API AvmStatus avm_infer_model_load(AvmContext* ctx, const char* onnx_path, const AvmQuadMesh* templ,
                                       AvmInferModel** out);
/* Destroy a model; NULL is allowed. */
AVM_API void avm_infer_model_destroy(AvmInferModel* model);
/* The model's architecture: "unet-disp" or "unet-gcn" (a static string). */
AVM_API const char* avm_infer_architecture(const AvmInferModel* model);
/* Crop edge length S in voxels and spacing s in mm. */
AVM_API int32_t avm_infer_crop_size(const AvmInferModel* model);
AVM_API double avm_infer_crop_spacing(const AvmInferModel* model);

/* Valve centre (LPS mm) of a CT by the localiser network. */
AVM_API AvmStatus avm_infer_localise(AvmContext* ctx, AvmInferModel* model, const AvmVolume* ct, double centre[3]);
/* The normalised crop around centre: crop must hold S^3 floats ([k][b][a] order). */
AVM_API AvmStatus avm_infer_crop(AvmContext* ctx, const AvmInferModel* model, const AvmVolume* ct,
                                 const double centre[3], float* crop);
/* The model's network(s) on a crop (S^3 floats) and the node mapping: writes N x 3 LPS mm into
 * xyz (N = the template's node count). */
AVM_API AvmStatus avm_infer_nodes_from_crop(AvmContext* ctx, AvmInferModel* model, const float* crop,
                                            const double centre[3], double* xyz);
/* Frame models (sidecar "crop_frame": {"kind": "valve", "first_pass": FILE.onnx}, UNet-Disp): the
 * first-pass model (a plain model beside it) localises and predicts the nodes; their frame (axis:
 * the normal of the wall crown row's least-squares plane, inflow to outflow; rotation: the crown's
 * phase about it; Resources/Training/avm_frame.py) and the first pass's centre c (its localiser's,
 * or the one given) place the crop: voxel (a, b, k) at c + R s ((a, b, k) - (S - 1) / 2), node i at
 * c + h R (T_i + D(T_i)). crop_frame "passes" P (1..4, default 1): the frame model runs P times, each
 * time in the frame of its previous nodes (c unchanged).
 * avm_infer_valve_frame gives that centre and R (row-major, columns the frame axes in LPS) for a
 * frame model, and the centre (localised or given) with R = identity for a plain one. The _frame
 * variants of the crop and the node mapping take R (NULL: identity, the plain functions above). */
AVM_API AvmStatus avm_infer_valve_frame(AvmContext* ctx, AvmInferModel* model, const AvmVolume* ct,
                                        const double* centre_or_null, double centre[3], double R[9]);
AVM_API AvmStatus avm_infer_crop_frame(AvmContext* ctx, const AvmInferModel* model, const AvmVolume* ct,
                                       const double centre[3], const double* R, float* crop);
AVM_API AvmStatus avm_infer_nodes_from_crop_frame(AvmContext* ctx, AvmInferModel* model, const float* crop,
                                                  const double centre[3], const double* R, double* xyz);
/* Threads of the network steps (OpenCV dnn's parallel loops and the UNet-GCN graph blocks),
 * process-wide (OpenCV's setting is global): n > 0 exactly n, 0 the default (2, one per core of
 * the target machine; when the environment sets OpenCV's OPENCV_FOR_THREADS_NUM, that). Applies
 * to the calls after it. */
AVM_API void avm_infer_set_threads(int n);
/* The split of the model's last avm_infer_nodes_from_crop (also inside avm_infer_run), wall
 * clock: *cnn_s the network forward through OpenCV dnn (UNet-Disp: the whole network; UNet-GCN:
 * the CNN giving the feature maps), *rest_s everything after it (UNet-Disp: node sampling and
 * mapping; UNet-GCN: the graph blocks and the mapping to LPS). 0 and 0 before the first call;
 * either pointer may be NULL. */
AVM_API void avm_infer_last_step_times(const AvmInferModel* model, double* cnn_s, double* rest_s);
/* Re-centring (sidecar "recentre_passes" P, 0..4, default 0; not with "crop_frame"): after the
 * localised crop's prediction the crop is taken again P times around the predicted nodes'
 * bounding-box centre (the centre of the training crops) and predicted again, so the result does
 * not depend on where the localiser put the first crop. A centre given to avm_infer_run is kept. */
AVM_API int32_t avm_infer_recentre_passes(const AvmInferModel* model);
/* The last avm_infer_run's network input: the crop's centre and frame R (row-major, identity for a
 * plain model) of its last pass, and the centre before any re-centring (localised or given). */
AVM_API AvmStatus avm_infer_last_crop(AvmContext* ctx, const AvmInferModel* model, double centre[3], double R[9],
                                      double localised[3]);
/* The whole pipeline: centre (localiser unless centre_or_null is given), crop, network, nodes;
 * *out is a new mesh with the template's quads, components, node sets and landmarks. times may
 * be NULL. */
AVM_API AvmStatus avm_infer_run(AvmContext* ctx, AvmInferModel* model, const AvmVolume* ct,
                                const double* centre_or_null, AvmQuadMesh** out, AvmInferTimes* times);

#ifdef __cplusplus
}
#endif
#endif /* AVM_INFER_H */
