/* Private: the valve's frame from template nodes, mirrored from Resources/Training/avm_frame.py. */
#ifndef AVM_INFER_FRAME_H
#define AVM_INFER_FRAME_H

#include "avm/avm_core.h"
#include "avm/avm_geometry.h"

/* The frame of the nodes xyz (N x 3 LPS mm, N = templ's node count): R (row-major 3 x 3, its
 * columns the frame axes x, y, z in LPS, det +1) and centre (the nodes' bounding-box centre; a
 * frame model's crop takes its first pass's centre instead).
 * z is the normal of the least-squares plane through the wall's crown row (the row of landmark
 * C20), pointing from the inflow rim's centroid towards the outflow rim's; x is the crown's
 * phase about z: phi = arg sum_j exp(i (alpha_j - 2 pi j / nu)) over the row's columns j.
 * Fails, naming the template's fault, when it has no wall grid or no C20 on it. */
AvmStatus avm_infer_frame_from_nodes(AvmContext* ctx, const AvmQuadMesh* templ, const double* xyz, double centre[3],
                                     double R[9]);

/* The bounding-box centre of n nodes xyz (N x 3 LPS mm): the centre the networks' training crops are
 * taken around (before their jitter), so also the re-centred crop's centre. */
void avm_infer_bbox_centre(const double* xyz, size_t n, double c[3]);

/* A frame model's first pass (the model whose localiser and nodes place its crop), so that the
 * choice by field of view (avm_infer_choose.c) can replace it; NULL for a plain model. */
typedef struct AvmInferModel AvmInferModel;
AvmInferModel** avm_infer_first_pass_slot(AvmInferModel* model);

#endif
