/* Private: the refinement's least-squares problem (avm_refine.c builds it, avm_refine_ceres.cxx solves
 * it with Ceres; the objective is documented in avm_refine.h). */
#ifndef AVM_REFINE_INTERNAL_H
#define AVM_REFINE_INTERNAL_H

#include <stddef.h>
#include <stdint.h>

#include "avm/avm_core.h"

#ifdef __cplusplus
extern "C" {
#endif

/* A leaflet attachment node l tied to the point (1 - s) x_a + s x_b of the wall's attachment row. */
typedef struct AvmRefineTie {
  int32_t leaflet_node, wall_a, wall_b;
  double s;
} AvmRefineTie;

typedef struct AvmRefineProblem {
  size_t n_nodes;
  const double* start;   /* 3n: the iteration's start x' (also the solver's initial value) */
  const double* input;   /* 3n: the input mesh p */
  const double* normal;  /* 3n: unit normals at start */
  const double* target;  /* n: target offset along the normal, mm */
  const double* weight;  /* n: evidence in [0, 1]; 0: no data term */
  size_t n_edges;
  const int32_t* edges;  /* 2 n_edges node ids */
  size_t n_ties;
  const AvmRefineTie* ties;
  double smoothness, prior, attachment, robust_mm;
} AvmRefineProblem;

/* Minimise the problem's objective from start; writes 3n positions into out. */
AvmStatus avm_refine_solve(AvmContext* ctx, const AvmRefineProblem* problem, double* out);

#ifdef __cplusplus
}
#endif
#endif
