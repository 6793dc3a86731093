// Thin C++ bridge from the fit (avm_fit*.c) to Ceres, stages 3 and 4: one sparse problem per
// component (its residuals in avm_fit_ceres_costs.h, loss terms in avm_fit.h), the solve
// rounds, and the two workers of a stage (a helper thread for the wall). Progress goes out
// through avm_fit_report() from a Ceres IterationCallback. With the corner barrier (avm_fit.h,
// corner_barrier) each solve is one iteration, followed by the barrier's pull-back
// (avm_fit_guard_restore) and then the progress report. Stage 1's affine is
// avm_fit_ceres_affine.cxx; the terms' values for the reports, avm_fit_ceres_terms.cxx.
#include <ceres/ceres.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <mutex>
#include <string>
#include <thread>
#include <utility>
#include <new>
#include <vector>

#include "avm_fit_ceres_costs.h"
#include "avm_internal.h"

namespace {

using namespace avm_fit_ceres;

// What the two workers of one stage share: the lock that serialises the progress callback
// against the helper's copies into the caller's positions, and the cancel flag.
struct StageShared {
  std::mutex mu;
  std::atomic<int> cancel{0};
  double last_fraction = 0; /* last fraction reported (under mu) */
};

// Ceres callback of one component solve. The reporting worker (the calling thread) reports
// progress through avm_fit_report() under the lock; the helper copies its component's
// positions from its private state into the caller's positions under the lock (so that the
// callback's points are consistent) and only watches the cancel flag.
class ComponentCallback final : public ceres::IterationCallback {
 public:
  ComponentCallback(AvmFitState* s, AvmFitState* main, StageShared* shared, int stage, int c, int include_boundary,
                    double f0, double f1)
      : s_(s), main_(main), shared_(shared), stage_(stage), c_(c), boundary_(include_boundary), f0_(f0), f1_(f1) {}
  ceres::CallbackReturnType operator()(const ceres::IterationSummary&) override { return Step(); }
  ceres::CallbackReturnType Step() {
    if (s_ != main_) {
      std::lock_guard<std::mutex> lock(shared_->mu);
      for (size_t k = 0; k < s_->comp_node_count[c_]; ++k) {
        int32_t i = s_->comp_nodes[c_][k];
        for (int d = 0; d < 3; ++d) main_->x[3 * i + d] = s_->x[3 * i + d];
      }
      return shared_->cancel.load() ? ceres::SOLVER_ABORT : ceres::SOLVER_CONTINUE;
    }
    if (shared_->cancel.load()) return ceres::SOLVER_ABORT;
    if (!s_->progress) return ceres::SOLVER_CONTINUE;
    AvmFitTerms t;
    avm_fit_ceres_terms(s_, c_, boundary_, &t);
    std::lock_guard<std::mutex> lock(shared_->mu);
    shared_->last_fraction = f0_ + (f1_ - f0_) * fraction_;
    if (avm_fit_report(s_, stage_, c_, &t, -1.0, shared_->last_fraction)) {
      shared_->cancel.store(1);
      return ceres::SOLVER_ABORT;
    }
    return ceres::SOLVER_CONTINUE;
  }
  double fraction_ = 0;

 private:
  AvmFitState *s_, *main_;
  StageShared* shared_;
  int stage_, c_, boundary_;
  double f0_, f1_;
};

// Keeps the trust region radius of the last iteration (for the barrier's one-iteration solves).
class RadiusCallback final : public ceres::IterationCallback {
 public:
  ceres::CallbackReturnType operator()(const ceres::IterationSummary& summary) override {
    radius = summary.trust_region_radius;
    return ceres::SOLVER_CONTINUE;
  }
  double radius = 0;
};

// Outcome of one component solve, kept apart from the context (which only the calling
// thread may touch).
struct SolveResult {
  AvmStatus status = AVM_OK;
  std::string message;
  int64_t steps = 0, rejected = 0; /* Ceres steps tried and rejected over the rounds */
  int64_t pulled = 0;               /* nodes the corner barrier pulled back (summed over its steps) */
};

// Stages 3 and 4 for component c on state s (the caller's, or the helper's private copy).
SolveResult SolveComponent(AvmFitState* s, AvmFitState* main, StageShared* shared, int stage, int c, int rounds,
                           int iterations, int fix_boundary, double f0, double f1) {
  SolveResult res;
  try {
    const AvmFitParams* p = s->params;
    ceres::Problem::Options po;
    ceres::Problem problem(po);
    const double sc = std::sqrt(p->chamfer_weight), smc = std::sqrt(p->smoothness_weight);
    const double sb = std::sqrt(p->boundary_weight);
    std::vector<double*> blocks;
    std::vector<double> quad_normal(3 * s->comp_quad_count[c]);
    auto update_quad_normals = [&]() {
      for (size_t k = 0; k < s->comp_quad_count[c]; ++k)
        QuadNormal(s->x, s->quads + 4 * s->comp_quads[c][k], quad_normal.data() + 3 * k);
    };
    update_quad_normals();
    for (size_t k = 0; k < s->comp_node_count[c]; ++k) {
      int32_t i = s->comp_nodes[c][k];
      double* xi = s->x + 3 * i;
      problem.AddParameterBlock(xi, 3);
    }
    for (size_t k = 0; k < s->comp_node_count[c]; ++k) {
      int32_t i = s->comp_nodes[c][k];
      double* xi = s->x + 3 * i;
      if (p->chamfer_weight > 0)
        problem.AddResidualBlock(new ChamferCost(s->closest + 3 * i, s->normal + 3 * i, sc, p->chamfer_tangential),
                                 nullptr, xi);
      if (s->role[i] == AVM_NODE_INTERIOR) {
        int deg = Degree(s, i);
        if (p->smoothness_weight > 0 && deg > 0) {
          blocks.assign(1, xi);
          for (int j = s->nbr_offset[i]; j < s->nbr_offset[i + 1]; ++j) blocks.push_back(s->x + 3 * s->nbr[j]);
          problem.AddResidualBlock(new UmbrellaCost(deg, smc, s->umbrella_ref + 3 * i), nullptr, blocks);
        }
      } else if (fix_boundary || s->guard.enforced) { /* with the barrier, stage 3 holds them too */
        problem.SetParameterBlockConstant(xi);
      } else {
        problem.AddResidualBlock(new BoundaryCost(s->y + 3 * i, sb), nullptr, xi);
      }
    }
    for (size_t k = 0; k < s->comp_quad_count[c]; ++k) {
      const int32_t* q = s->quads + 4 * s->comp_quads[c][k];
      double *a = s->x + 3 * q[0], *b = s->x + 3 * q[1], *cc = s->x + 3 * q[2], *d = s->x + 3 * q[3];
      if (p->flatness_weight > 0)
        problem.AddResidualBlock(new ceres::AutoDiffCostFunction<FlatnessFunctor, 1, 3, 3, 3, 3>(
                                     new FlatnessFunctor{std::sqrt(p->flatness_weight)}),
                                 nullptr, a, b, cc, d);
      if (p->aspect_weight > 0)
        problem.AddResidualBlock(new ceres::AutoDiffCostFunction<AspectFunctor, 1, 3, 3, 3, 3>(
                                     new AspectFunctor(MakeAspect(s, q))),
                                 nullptr, a, b, cc, d);
      if (p->angle_weight > 0)
        problem.AddResidualBlock(new ceres::AutoDiffCostFunction<AngleFunctor, 8, 3, 3, 3, 3>(
                                     new AngleFunctor(MakeAngle(s, q, quad_normal.data() + 3 * k))),
                                 nullptr, a, b, cc, d);
    }
    if (p->grading_weight > 0 && !fix_boundary) /* stage 3 only: see avm_fit.h */
      for (size_t k = 0; k < s->comp_line_count[c]; ++k) {
        const int32_t* l = s->comp_lines[c] + 3 * k;
        problem.AddResidualBlock(
            new ceres::AutoDiffCostFunction<GradingFunctor, 1, 3, 3, 3>(new GradingFunctor(MakeGrading(s, l))), nullptr,
            s->x + 3 * l[0], s->x + 3 * l[1], s->x + 3 * l[2]);
      }
    ComponentCallback callback(s, main, shared, stage, c, !fix_boundary, f0, f1);
    ceres::Solver::Options o;
    o.linear_solver_type = ceres::CGNR;
    o.preconditioner_type = ceres::JACOBI;
    o.max_linear_solver_iterations = 50;
    o.max_num_iterations = iterations;
    o.num_threads = 1; /* parallelism is across components (avm_fit_ceres_stage) */
    o.logging_type = ceres::SILENT;
    o.minimizer_progress_to_stdout = false;
    o.update_state_every_iteration = true;
    const bool barrier = s->guard.enforced != 0;
    RadiusCallback radius;
    std::vector<double> prev, full;
    std::vector<float> scale;
    if (barrier) { /* one Ceres iteration per solve, each followed by the barrier (guarded_solve) */
      o.max_num_iterations = 1;
      o.callbacks.push_back(&radius);
      prev.resize(3 * s->n_nodes);
      full.resize(3 * s->n_nodes);
      scale.resize(s->n_nodes);
    } else {
      o.callbacks.push_back(&callback);
    }
    // The corner barrier: after each Ceres iteration the nodes whose move would make a corner
    // valid at the stage's start invalid are pulled back towards where the iteration started
    // (avm_fit_guard_restore), so every iterate the stage keeps, reports and ends with has them
    // valid. The trust region radius carries over from one iteration to the next.
    auto guarded_solve = [&](ceres::Solver::Summary& summary) {
      for (int it = 0; it < iterations; ++it) {
        for (size_t k = 0; k < s->comp_node_count[c]; ++k) {
          const int32_t i = s->comp_nodes[c][k];
          for (int d = 0; d < 3; ++d) prev[3 * i + d] = s->x[3 * i + d];
        }
        ceres::Solve(o, &problem, &summary);
        res.steps += summary.num_successful_steps + summary.num_unsuccessful_steps;
        res.rejected += summary.num_unsuccessful_steps;
        if (summary.termination_type == ceres::FAILURE) return;
        for (size_t k = 0; k < s->comp_node_count[c]; ++k) {
          const int32_t i = s->comp_nodes[c][k];
          for (int d = 0; d < 3; ++d) full[3 * i + d] = s->x[3 * i + d];
        }
        res.pulled += avm_fit_guard_restore(s, c, s->x, prev.data(), full.data(), scale.data());
        if (radius.radius > 0) o.initial_trust_region_radius = radius.radius;
        if (callback.Step() == ceres::SOLVER_ABORT || shared->cancel.load()) return;
        if (summary.termination_type == ceres::CONVERGENCE) return;
      }
    };
    for (int r = 0; r < rounds; ++r) {
      avm_fit_update_closest(s, c);
      update_quad_normals();
      callback.fraction_ = (double)r / rounds;
      ceres::Solver::Summary summary;
      if (barrier) {
        o.initial_trust_region_radius = 1e4; /* Ceres's default, at every round's start */
        guarded_solve(summary);
      } else {
        ceres::Solve(o, &problem, &summary);
        res.steps += summary.num_successful_steps + summary.num_unsuccessful_steps;
        res.rejected += summary.num_unsuccessful_steps;
      }
      if (shared->cancel.load()) {
        res.status = AVM_ERR_CANCELLED;
        res.message = "fit: cancelled in stage " + std::to_string(stage);
        break;
      }
      if (summary.termination_type == ceres::FAILURE) {
        res.status = AVM_ERR_NUMERIC;
        res.message = "fit: stage " + std::to_string(stage) + ", " + avm_component_name(c) +
                      ": solver failed: " + summary.message;
        break;
      }
    }
    callback.Step(); /* the helper's last positions into the caller's */
  } catch (const std::bad_alloc&) {
    res.status = AVM_ERR_NO_MEMORY;
    res.message = "fit: out of memory in stage " + std::to_string(stage);
  } catch (const std::exception& e) {
    res.status = AVM_ERR_INTERNAL;
    res.message = "fit: stage " + std::to_string(stage) + ": " + e.what();
  }
  return res;
}

}  // namespace

extern "C" {

AvmStatus avm_fit_ceres_stage(AvmFitState* s, int stage, int rounds, int iterations, int fix_boundary,
                              double fraction_begin, double fraction_share) {
  const int ncomp = AVM_COMPONENT_COUNT;
  double f[AVM_COMPONENT_COUNT + 1];
  f[0] = fraction_begin;
  for (int c = 0; c < ncomp; ++c)
    f[c + 1] = f[c] + fraction_share * (double)s->comp_node_count[c] / (double)s->n_nodes;
  StageShared shared;
  SolveResult results[AVM_COMPONENT_COUNT];
  /* With num_threads >= 2 a helper thread solves the wall (component 0, the largest: about
     60% of the work) while the calling thread solves the three leaflets and reports; one
     thread solves all four otherwise. Components share no nodes and each solve is
     single-threaded, so the result does not depend on the split. */
  std::vector<double> helper_x;
  AvmFitState helper_state;
  auto run = [&](AvmFitState* state, int first, int last) {
    for (int c = first; c < last; ++c) {
      results[c] = SolveComponent(state, s, &shared, stage, c, rounds, iterations, fix_boundary, f[c], f[c + 1]);
      if (results[c].status != AVM_OK) shared.cancel.store(1);
    }
  };
  std::thread helper;
  std::atomic<int> helper_done{0};
  bool threaded = false;
  if (s->params->num_threads >= 2) {
    try {
      helper_x.assign(s->x, s->x + 3 * s->n_nodes);
      helper_state = *s;
      helper_state.x = helper_x.data();
      helper_state.progress = nullptr;
      helper = std::thread([&]() {
        run(&helper_state, 0, 1);
        helper_done.store(1);
      });
      threaded = true;
    } catch (const std::exception&) {
      threaded = false; /* no thread: the caller does every component */
    }
  }
  run(s, threaded ? 1 : 0, ncomp);
  if (threaded) {
    /* keep the progress callback going (and cancellable) while the helper finishes */
    while (!helper_done.load()) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
      if (!s->progress || shared.cancel.load()) continue;
      std::lock_guard<std::mutex> lock(shared.mu);
      if (avm_fit_report(s, stage, -1, nullptr, -1.0, shared.last_fraction)) shared.cancel.store(1);
    }
    helper.join();
  }
  AvmFitCornerStats* stats = s->corner_stats + stage;
  stats->steps = stats->rejected_steps = 0;
  stats->pulled = 0;
  for (int c = 0; c < ncomp; ++c) {
    stats->steps += results[c].steps, stats->rejected_steps += results[c].rejected;
    stats->pulled += results[c].pulled;
  }
  for (int c = 0; c < ncomp; ++c)
    if (results[c].status != AVM_OK && results[c].status != AVM_ERR_CANCELLED)
      return avm_fail(s->ctx, results[c].status, "%s", results[c].message.c_str());
  if (shared.cancel.load()) return avm_fail(s->ctx, AVM_ERR_CANCELLED, "fit: cancelled in stage %d", stage);
  return AVM_OK;
}

}  // extern "C"
