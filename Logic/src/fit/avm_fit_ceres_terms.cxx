// The loss terms of stages 3 and 4 (avm_fit.h) evaluated on one component, without Ceres's
// solver: the values the progress reports carry (avm_fit_report), from the same residuals the
// problem holds (avm_fit_ceres_costs.h).
#include "avm_fit_ceres_costs.h"

namespace {

using namespace avm_fit_ceres;

double Sq(const double* r, int n) {
  double a = 0;
  for (int k = 0; k < n; ++k) a += r[k] * r[k];
  return 0.5 * a;
}

void ComponentTerms(const AvmFitState* s, int c, int include_boundary, AvmFitTerms* t) {
  for (double& v : t->v) v = 0;
  const AvmFitParams* p = s->params;
  const double sc = std::sqrt(p->chamfer_weight), smc = std::sqrt(p->smoothness_weight);
  const double sb = std::sqrt(p->boundary_weight);
  const double* x = s->x;
  for (size_t k = 0; k < s->comp_node_count[c]; ++k) {
    int32_t i = s->comp_nodes[c][k];
    double r[4];
    const double* pi = x + 3 * i;
    ChamferCost(s->closest + 3 * i, s->normal + 3 * i, sc, p->chamfer_tangential).Evaluate(&pi, r, nullptr);
    t->v[AVM_TERM_CHAMFER] += Sq(r, 4);
    if (s->role[i] == AVM_NODE_INTERIOR) {
      double acc[3] = {0, 0, 0};
      int deg = Degree(s, i);
      for (int j = s->nbr_offset[i]; j < s->nbr_offset[i + 1]; ++j)
        for (int d = 0; d < 3; ++d) acc[d] += (x[3 * s->nbr[j] + d] - pi[d]) * smc / deg;
      for (int d = 0; d < 3; ++d) acc[d] -= smc * s->umbrella_ref[3 * i + d];
      t->v[AVM_TERM_SMOOTHNESS] += Sq(acc, 3);
    } else if (include_boundary) {
      double b[3];
      BoundaryCost(s->y + 3 * i, sb).Evaluate(&pi, b, nullptr);
      t->v[AVM_TERM_BOUNDARY] += Sq(b, 3);
    }
  }
  FlatnessFunctor flat{std::sqrt(p->flatness_weight)};
  for (size_t k = 0; k < s->comp_quad_count[c]; ++k) {
    const int32_t* q = s->quads + 4 * s->comp_quads[c][k];
    const double *a = x + 3 * q[0], *b = x + 3 * q[1], *cc = x + 3 * q[2], *d = x + 3 * q[3];
    double r[1];
    flat(a, b, cc, d, r);
    t->v[AVM_TERM_FLATNESS] += Sq(r, 1);
    MakeAspect(s, q)(a, b, cc, d, r);
    t->v[AVM_TERM_ASPECT] += Sq(r, 1);
    double n[3], ra[8];
    QuadNormal(x, q, n);
    MakeAngle(s, q, n)(a, b, cc, d, ra);
    t->v[AVM_TERM_ANGLE] += Sq(ra, 8);
  }
  for (size_t k = 0; include_boundary && k < s->comp_line_count[c]; ++k) { /* stage 3's term only */
    const int32_t* l = s->comp_lines[c] + 3 * k;
    double r[1];
    MakeGrading(s, l)(x + 3 * l[0], x + 3 * l[1], x + 3 * l[2], r);
    t->v[AVM_TERM_GRADING] += Sq(r, 1);
  }
}

}  // namespace

extern "C" {

void avm_fit_ceres_terms(const AvmFitState* s, int c, int include_boundary, AvmFitTerms* terms) {
  ComponentTerms(s, c, include_boundary, terms);
}

}  // extern "C"
