/* Private: the graph-convolution part of UNet-GCN (after Kong et al.'s MeshDeformNet), run in
 * C on the CNN's feature maps; mirrors Resources/Training/avm_gcn.py (spec: GCN_SPEC.md there).
 *
 * Block b (of the sidecar's gcn.blocks) samples its feature maps trilinearly at the current
 * crop-normalised nodes u (align_corners=True, border clamp, (x, y, z) = (W, H, D)), forms
 * x = [u, f_A(u), f_B(u), ...] and computes
 *   h = lrelu(G_in(x)); per residual unit r: h = lrelu(h + G_r.b(lrelu(G_r.a(h)))); u += s G_out(h)
 * with the graph convolution G(x)_i = x_i W0 + mean_{j in N(i)} x_j W1 + b over the template's
 * quad edges, s = disp_scale. Weights come from a safetensors file with the tensors
 * block<b>.{in,res<r>.a,res<r>.b,out}.{w0,w1,b} (w [Cin, Cout], b [Cout]), nothing else. */
#ifndef AVM_GCN_H
#define AVM_GCN_H

#include <stddef.h>

#include "avm/avm_core.h"
#include "avm/avm_geometry.h"

#ifdef __cplusplus
extern "C" {
#endif

#define AVM_GCN_MAX_FEATURES 8
#define AVM_GCN_MAX_BLOCKS 8
#define AVM_GCN_MAX_CHANNELS 512
#define AVM_GCN_MAX_RESIDUAL 16

typedef struct AvmGcnFeature {
  char name[64]; /* the ONNX output's name */
  int channels, size;
} AvmGcnFeature;

typedef struct AvmGcnBlockSpec {
  int n_feat, feat[AVM_GCN_MAX_FEATURES]; /* indices into AvmGcnSpec.features */
  int hidden, residual;
} AvmGcnBlockSpec;

typedef struct AvmGcnSpec {
  int n_features, n_blocks;
  AvmGcnFeature features[AVM_GCN_MAX_FEATURES];
  AvmGcnBlockSpec blocks[AVM_GCN_MAX_BLOCKS];
  float slope, disp_scale;
} AvmGcnSpec;

typedef struct AvmGcn AvmGcn;
struct cJSON;

/* The sidecar's "feature_outputs", "gcn" and "adjacency" entries -> spec; refuses (naming the
 * sidecar path side) anything this implementation does not run exactly. crop bounds the sizes. */
AvmStatus avm_gcn_parse_spec(AvmContext* ctx, const char* side, const struct cJSON* sidecar, int crop, AvmGcnSpec* spec);
/* The GCN of spec with the weights of weights_path over templ's quad-edge adjacency. */
AvmStatus avm_gcn_create(AvmContext* ctx, const AvmGcnSpec* spec, const char* weights_path, const AvmQuadMesh* templ,
                         AvmGcn** out);
void avm_gcn_destroy(AvmGcn* gcn);
/* Deform: fmaps[f] is feature f as the CNN gives it ([C][S][S][S] floats), u0 the N x 3 initial
 * nodes; writes the N x 3 nodes after every block into u_blocks[b] when u_blocks is not NULL
 * and the final nodes into u. */
AvmStatus avm_gcn_run(AvmContext* ctx, AvmGcn* gcn, const float* const* fmaps, const float* u0, float* u,
                      float* const* u_blocks);

#ifdef __cplusplus
}
#endif
#endif
