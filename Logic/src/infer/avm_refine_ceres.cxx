// The refinement's least-squares solve in Ceres (objective in avm_refine.h). Every term is linear in
// the node positions; only the data term's Cauchy loss makes the problem nonlinear, so a few
// Levenberg-Marquardt steps with a sparse normal Cholesky factorisation solve it.
#include <ceres/ceres.h>

#include <cmath>
#include <new>
#include <vector>

#include "avm_refine_internal.h"

namespace {

// sqrt(w) (n . (x - x') - t): one residual, one 3-vector.
class DataCost : public ceres::SizedCostFunction<1, 3> {
 public:
  DataCost(const double* n, const double* start, double target, double weight) : sw_(std::sqrt(weight)) {
    for (int d = 0; d < 3; ++d) n_[d] = n[d];
    offset_ = n[0] * start[0] + n[1] * start[1] + n[2] * start[2] + target;
  }
  bool Evaluate(double const* const* p, double* r, double** J) const override {
    const double* x = p[0];
    r[0] = sw_ * (n_[0] * x[0] + n_[1] * x[1] + n_[2] * x[2] - offset_);
    if (J && J[0])
      for (int d = 0; d < 3; ++d) J[0][d] = sw_ * n_[d];
    return true;
  }

 private:
  double n_[3], offset_, sw_;
};

// sqrt(w) ((x_i - x_j) - (p_i - p_j)): the displacement's difference along a grid edge.
class EdgeCost : public ceres::SizedCostFunction<3, 3, 3> {
 public:
  EdgeCost(const double* pi, const double* pj, double weight) : sw_(std::sqrt(weight)) {
    for (int d = 0; d < 3; ++d) e_[d] = pi[d] - pj[d];
  }
  bool Evaluate(double const* const* p, double* r, double** J) const override {
    for (int d = 0; d < 3; ++d) r[d] = sw_ * (p[0][d] - p[1][d] - e_[d]);
    for (int b = 0; b < 2; ++b)
      if (J && J[b])
        for (int k = 0; k < 9; ++k) J[b][k] = (k % 4 == 0) ? (b ? -sw_ : sw_) : 0.0;
    return true;
  }

 private:
  double e_[3], sw_;
};

// sqrt(w) (x - p): the pull towards the input position.
class PriorCost : public ceres::SizedCostFunction<3, 3> {
 public:
  PriorCost(const double* p, double weight) : sw_(std::sqrt(weight)) {
    for (int d = 0; d < 3; ++d) p_[d] = p[d];
  }
  bool Evaluate(double const* const* p, double* r, double** J) const override {
    for (int d = 0; d < 3; ++d) r[d] = sw_ * (p[0][d] - p_[d]);
    if (J && J[0])
      for (int k = 0; k < 9; ++k) J[0][k] = (k % 4 == 0) ? sw_ : 0.0;
    return true;
  }

 private:
  double p_[3], sw_;
};

// sqrt(w) (x_l - (1 - s) x_a - s x_b): a leaflet attachment node on the wall's attachment row.
class TieCost : public ceres::SizedCostFunction<3, 3, 3, 3> {
 public:
  TieCost(double s, double weight) : s_(s), sw_(std::sqrt(weight)) {}
  bool Evaluate(double const* const* p, double* r, double** J) const override {
    for (int d = 0; d < 3; ++d) r[d] = sw_ * (p[0][d] - (1 - s_) * p[1][d] - s_ * p[2][d]);
    const double f[3] = {sw_, -sw_ * (1 - s_), -sw_ * s_};
    for (int b = 0; b < 3; ++b)
      if (J && J[b])
        for (int k = 0; k < 9; ++k) J[b][k] = (k % 4 == 0) ? f[b] : 0.0;
    return true;
  }

 private:
  double s_, sw_;
};

}  // namespace

extern "C" AvmStatus avm_refine_solve(AvmContext* ctx, const AvmRefineProblem* q, double* out) {
  try {
    const size_t n = q->n_nodes;
    for (size_t k = 0; k < 3 * n; ++k) out[k] = q->start[k];
    ceres::Problem::Options po;
    po.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    ceres::Problem problem(po);
    ceres::CauchyLoss loss(q->robust_mm);
    for (size_t i = 0; i < n; ++i) problem.AddParameterBlock(out + 3 * i, 3);
    for (size_t i = 0; i < n; ++i)
      if (q->weight[i] > 0)
        problem.AddResidualBlock(new DataCost(q->normal + 3 * i, q->start + 3 * i, q->target[i], q->weight[i]), &loss,
                                 out + 3 * i);
    if (q->smoothness > 0)
      for (size_t e = 0; e < q->n_edges; ++e) {
        const int32_t i = q->edges[2 * e], j = q->edges[2 * e + 1];
        problem.AddResidualBlock(new EdgeCost(q->input + 3 * i, q->input + 3 * j, q->smoothness), nullptr,
                                 out + 3 * i, out + 3 * j);
      }
    if (q->prior > 0)
      for (size_t i = 0; i < n; ++i)
        problem.AddResidualBlock(new PriorCost(q->input + 3 * i, q->prior), nullptr, out + 3 * i);
    if (q->attachment > 0)
      for (size_t t = 0; t < q->n_ties; ++t) {
        const AvmRefineTie* tie = q->ties + t;
        problem.AddResidualBlock(new TieCost(tie->s, q->attachment), nullptr, out + 3 * tie->leaflet_node,
                                 out + 3 * tie->wall_a, out + 3 * tie->wall_b);
      }
    ceres::Solver::Options o;
    o.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
    /* Eigen's sparse Cholesky: single-threaded, so deterministic and free of OpenMP spinning on a busy machine
     * (CHOLMOD's supernodal factorisation through libgomp took minutes here under load). */
    o.sparse_linear_algebra_library_type = ceres::EIGEN_SPARSE;
    o.max_num_iterations = 5;
    o.num_threads = 1; /* deterministic */
    o.logging_type = ceres::SILENT;
    o.minimizer_progress_to_stdout = false;
    ceres::Solver::Summary summary;
    ceres::Solve(o, &problem, &summary);
    for (size_t k = 0; k < 3 * n; ++k)
      if (!std::isfinite(out[k])) return avm_fail(ctx, AVM_ERR_NUMERIC, "refine: the solve diverged");
    if (!summary.IsSolutionUsable())
      return avm_fail(ctx, AVM_ERR_NUMERIC, "refine: the solve failed: %s", summary.message.c_str());
    return AVM_OK;
  } catch (const std::bad_alloc&) {
    return avm_fail(ctx, AVM_ERR_NO_MEMORY, "refine: out of memory in the solve");
  } catch (const std::exception& e) {
    return avm_fail(ctx, AVM_ERR_INTERNAL, "refine: solve: %s", e.what());
  }
}
