// Stage 1 of Algorithm 1 (avm_fit.h) in Ceres: the 12-parameter affine map of the template's
// landmarks onto the targets', weighted least squares (dense QR).
#include <ceres/ceres.h>

#include <cmath>
#include <new>

#include "avm_fit_internal.h"
#include "avm_internal.h"

namespace {

// The affine residual: sqrt(w) (A x + t - y), parameters A (9, row-major) then t (3).
struct AffineFunctor {
  double x[3], y[3], sw;
  template <typename T>
  bool operator()(const T* a, T* r) const {
    for (int i = 0; i < 3; ++i)
      r[i] = T(sw) * (a[3 * i] * T(x[0]) + a[3 * i + 1] * T(x[1]) + a[3 * i + 2] * T(x[2]) + a[9 + i] - T(y[i]));
    return true;
  }
};

}  // namespace

extern "C" {

AvmStatus avm_fit_ceres_affine(AvmContext* ctx, size_t n, const double* x, const double* y, const double* w,
                               int iterations, double affine[12]) {
  try {
    double cx[3] = {0, 0, 0}, cy[3] = {0, 0, 0};
    for (size_t i = 0; i < n; ++i)
      for (int d = 0; d < 3; ++d) cx[d] += x[3 * i + d] / n, cy[d] += y[3 * i + d] / n;
    for (int k = 0; k < 12; ++k) affine[k] = 0;
    affine[0] = affine[4] = affine[8] = 1;
    for (int d = 0; d < 3; ++d) affine[9 + d] = cy[d] - cx[d];
    ceres::Problem problem;
    for (size_t i = 0; i < n; ++i) {
      auto* f = new AffineFunctor;
      for (int d = 0; d < 3; ++d) f->x[d] = x[3 * i + d], f->y[d] = y[3 * i + d];
      f->sw = std::sqrt(w ? w[i] : 1.0);
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<AffineFunctor, 3, 12>(f), nullptr, affine);
    }
    ceres::Solver::Options o;
    o.linear_solver_type = ceres::DENSE_QR;
    o.max_num_iterations = iterations;
    o.logging_type = ceres::SILENT;
    o.minimizer_progress_to_stdout = false;
    ceres::Solver::Summary summary;
    ceres::Solve(o, &problem, &summary);
    for (int k = 0; k < 12; ++k)
      if (!std::isfinite(affine[k])) return avm_fail(ctx, AVM_ERR_NUMERIC, "fit: affine stage diverged");
    if (!summary.IsSolutionUsable())
      return avm_fail(ctx, AVM_ERR_NUMERIC, "fit: affine stage failed: %s", summary.message.c_str());
    return AVM_OK;
  } catch (const std::bad_alloc&) {
    return avm_fail(ctx, AVM_ERR_NO_MEMORY, "fit: out of memory in the affine stage");
  } catch (const std::exception& e) {
    return avm_fail(ctx, AVM_ERR_INTERNAL, "fit: affine stage: %s", e.what());
  }
}

}  // extern "C"
