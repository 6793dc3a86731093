// Thin C++ bridge from the stage-2 placement's chart (avm_fit_place_chart.c) to Eigen's sparse
// Cholesky factorisation (SimplicialLDLT, fill-reducing AMD ordering): the symmetric positive
// definite Tutte system, factored once and solved for both chart coordinates. Eigen comes with
// Ceres (libeigen3-dev, a dependency of libceres-dev).
#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>

#include <new>
#include <vector>

#include "avm_fit_place.h"

extern "C" int avm_fit_place_solve_spd(int32_t n, size_t n_entries, const int32_t* row, const int32_t* col,
                                       const double* val, int n_rhs, double* rhs) {
  try {
    std::vector<Eigen::Triplet<double>> triplets;
    triplets.reserve(n_entries);
    for (size_t k = 0; k < n_entries; ++k) {
      if (row[k] < 0 || row[k] >= n || col[k] < 0 || col[k] >= n) return 1;
      triplets.emplace_back(row[k], col[k], val[k]);
    }
    Eigen::SparseMatrix<double> A(n, n);
    A.setFromTriplets(triplets.begin(), triplets.end());
    Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver(A);
    if (solver.info() != Eigen::Success) return 1;
    for (int r = 0; r < n_rhs; ++r) {
      Eigen::Map<Eigen::VectorXd> b(rhs + static_cast<size_t>(r) * static_cast<size_t>(n), n);
      Eigen::VectorXd x = solver.solve(b);
      if (solver.info() != Eigen::Success) return 1;
      b = x;
    }
    return 0;
  } catch (const std::bad_alloc&) {
    return 1;
  }
}
