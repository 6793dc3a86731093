// Thin C++ bridge from the fit (avm_fit*.c) to Ceres: the 12-parameter affine of stage 1
// and the per-component sparse problems of stages 3 and 4 (loss terms in avm_fit.h).
// Progress goes out through avm_fit_report() from a Ceres IterationCallback. With the corner
// barrier (avm_fit.h, corner_barrier) each solve is one iteration, followed by the barrier's
// pull-back (avm_fit_guard_restore) and then the progress report.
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

#include "avm_fit_internal.h"
#include "avm_internal.h"
#include "avm_quad_metrics.h"

namespace {

// ---------------------------------------------------------------- residual functors

// Chamfer, point-to-surface: r = sqrt(w) [n.(x-c); t (x-c)], c and n frozen in a round.
class ChamferCost final : public ceres::SizedCostFunction<4, 3> {
 public:
  ChamferCost(const double* c, const double* n, double sw, double tangential) : c_(c), n_(n), sw_(sw), t_(tangential) {}
  bool Evaluate(double const* const* p, double* r, double** J) const override {
    const double* x = p[0];
    double d[3] = {x[0] - c_[0], x[1] - c_[1], x[2] - c_[2]};
    r[0] = sw_ * (n_[0] * d[0] + n_[1] * d[1] + n_[2] * d[2]);
    for (int k = 0; k < 3; ++k) r[1 + k] = sw_ * t_ * d[k];
    if (J && J[0]) {
      double* j = J[0];
      for (int k = 0; k < 12; ++k) j[k] = 0;
      for (int k = 0; k < 3; ++k) j[k] = sw_ * n_[k];
      for (int k = 0; k < 3; ++k) j[3 * (1 + k) + k] = sw_ * t_;
    }
    return true;
  }

 private:
  const double *c_, *n_;
  double sw_, t_;
};

// Boundary pull: r = sqrt(a_b) (x - y).
class BoundaryCost final : public ceres::SizedCostFunction<3, 3> {
 public:
  BoundaryCost(const double* y, double sw) : y_(y), sw_(sw) {}
  bool Evaluate(double const* const* p, double* r, double** J) const override {
    for (int k = 0; k < 3; ++k) r[k] = sw_ * (p[0][k] - y_[k]);
    if (J && J[0])
      for (int k = 0; k < 9; ++k) J[0][k] = (k % 4 == 0) ? sw_ : 0.0;
    return true;
  }

 private:
  const double* y_;
  double sw_;
};

// Umbrella / mean curvature (eq. 1) of the displacement from the stage-2 layout:
// r = sqrt(a_mc) [(1/deg) sum_j (v_j - v_i) - U_i], U_i the same sum at stage 2.
// Parameter block 0 is v_i, blocks 1..deg the neighbours.
class UmbrellaCost final : public ceres::CostFunction {
 public:
  UmbrellaCost(int degree, double sw, const double* ref) : deg_(degree), sw_(sw), ref_(ref) {
    set_num_residuals(3);
    for (int i = 0; i <= degree; ++i) mutable_parameter_block_sizes()->push_back(3);
  }
  bool Evaluate(double const* const* p, double* r, double** J) const override {
    const double inv = 1.0 / deg_;
    for (int k = 0; k < 3; ++k) {
      double acc = 0;
      for (int j = 1; j <= deg_; ++j) acc += p[j][k] - p[0][k];
      r[k] = sw_ * (inv * acc - ref_[k]);
    }
    if (J)
      for (int b = 0; b <= deg_; ++b)
        if (J[b]) {
          double v = b == 0 ? -sw_ : sw_ * inv;
          for (int k = 0; k < 9; ++k) J[b][k] = (k % 4 == 0) ? v : 0.0;
        }
    return true;
  }

 private:
  int deg_;
  double sw_;
  const double* ref_;
};

template <typename T>
inline T Norm3(const T* v) {
  return ceres::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2] + T(1e-18));
}
template <typename T>
inline void Sub3(const T* a, const T* b, T* out) {
  for (int k = 0; k < 3; ++k) out[k] = a[k] - b[k];
}

// Flatness: h = 1/2 (x0 - x1 + x2 - x3) . n^, n^ = (x2-x0) x (x3-x1) / |.|  (mm).
struct FlatnessFunctor {
  double sw;
  template <typename T>
  bool operator()(const T* x0, const T* x1, const T* x2, const T* x3, T* r) const {
    T d1[3], d2[3], n[3], w[3];
    Sub3(x2, x0, d1);
    Sub3(x3, x1, d2);
    n[0] = d1[1] * d2[2] - d1[2] * d2[1];
    n[1] = d1[2] * d2[0] - d1[0] * d2[2];
    n[2] = d1[0] * d2[1] - d1[1] * d2[0];
    T ln = Norm3(n);
    for (int k = 0; k < 3; ++k) w[k] = x0[k] - x1[k] + x2[k] - x3[k];
    r[0] = T(sw) * T(0.5) * (w[0] * n[0] + w[1] * n[1] + w[2] * n[2]) / ln;
    return true;
  }
};

// Aspect ratio relative to the template: (s_u - s_v) / (s_u + s_v).
struct AspectFunctor {
  double sw, ref_u, ref_v;  // template |e01|+|e32| and |e12|+|e03|
  template <typename T>
  bool operator()(const T* x0, const T* x1, const T* x2, const T* x3, T* r) const {
    T e01[3], e32[3], e12[3], e03[3];
    Sub3(x1, x0, e01);
    Sub3(x2, x3, e32);
    Sub3(x2, x1, e12);
    Sub3(x3, x0, e03);
    T su = (Norm3(e01) + Norm3(e32)) / T(ref_u), sv = (Norm3(e12) + Norm3(e03)) / T(ref_v);
    r[0] = T(sw) * (su - sv) / (su + sv);
    return true;
  }
};

// Corner angles relative to the template, as points on the unit circle so that a folded
// corner (same cosine, opposite sine) is penalised: for corner k,
// r = [cos theta_k - cos theta_k0, sin theta_k - sin theta_k0], sin signed about the quad
// normal n_q of the current round (the template's own normal for theta_k0).
struct AngleFunctor {
  double sw, ref_cos[4], ref_sin[4];
  const double* normal;  // 3 doubles, frozen within a round
  template <typename T>
  bool operator()(const T* x0, const T* x1, const T* x2, const T* x3, T* r) const {
    const T* x[4] = {x0, x1, x2, x3};
    for (int k = 0; k < 4; ++k) {
      T a[3], b[3];
      Sub3(x[(k + 1) % 4], x[k], a);
      Sub3(x[(k + 3) % 4], x[k], b);
      T inv = T(1.0) / (Norm3(a) * Norm3(b));
      T c = (a[0] * b[0] + a[1] * b[1] + a[2] * b[2]) * inv;
      T sn = ((a[1] * b[2] - a[2] * b[1]) * T(normal[0]) + (a[2] * b[0] - a[0] * b[2]) * T(normal[1]) +
              (a[0] * b[1] - a[1] * b[0]) * T(normal[2])) * inv;
      r[2 * k] = T(sw) * (c - T(ref_cos[k]));
      r[2 * k + 1] = T(sw) * (sn - T(ref_sin[k]));
    }
    return true;
  }
};

// Grading along a leaflet column a-b-c relative to the template: 1/2 log(|c-b|^2 / |b-a|^2) minus
// the template's value. Unbounded in the log ratio, so that a stretch between the attachment and
// the free edge is spread over the rows rather than taken by one of them, as the bounded aspect
// and angle residuals alone let happen near the commissures.
struct GradingFunctor {
  double sw, ref, eps2;  // eps2 keeps a collapsed edge finite: (1e-3 template edge)^2
  template <typename T>
  bool operator()(const T* a, const T* b, const T* c, T* r) const {
    T e1[3], e2[3];
    Sub3(b, a, e1);
    Sub3(c, b, e2);
    T l1 = e1[0] * e1[0] + e1[1] * e1[1] + e1[2] * e1[2] + T(eps2);
    T l2 = e2[0] * e2[0] + e2[1] * e2[1] + e2[2] * e2[2] + T(eps2);
    r[0] = T(sw) * (T(0.5) * ceres::log(l2 / l1) - T(ref));
    return true;
  }
};

// Unit normal of a quad from its diagonals: (x2 - x0) x (x3 - x1) / |.|.
void QuadNormal(const double* x, const int32_t* q, double n[3]) {
  const double *a = x + 3 * q[0], *b = x + 3 * q[1], *c = x + 3 * q[2], *d = x + 3 * q[3];
  double d1[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]}, d2[3] = {d[0] - b[0], d[1] - b[1], d[2] - b[2]};
  n[0] = d1[1] * d2[2] - d1[2] * d2[1];
  n[1] = d1[2] * d2[0] - d1[0] * d2[2];
  n[2] = d1[0] * d2[1] - d1[1] * d2[0];
  double l = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
  for (int k = 0; k < 3; ++k) n[k] = l > 0 ? n[k] / l : 0.0;
}

double Len(const double* a, const double* b) {
  double d[3] = {a[0] - b[0], a[1] - b[1], a[2] - b[2]};
  return std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
}

// Length scale of a template quad, sqrt of its area from the diagonals: dimensionless
// residuals times this have the same stiffness (per mm of node motion) in small and
// large cells.
double QuadSize(const double* x, const int32_t* q) {
  const double *a = x + 3 * q[0], *b = x + 3 * q[1], *c = x + 3 * q[2], *d = x + 3 * q[3];
  double d1[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]}, d2[3] = {d[0] - b[0], d[1] - b[1], d[2] - b[2]};
  double n[3] = {d1[1] * d2[2] - d1[2] * d2[1], d1[2] * d2[0] - d1[0] * d2[2], d1[0] * d2[1] - d1[1] * d2[0]};
  return std::sqrt(0.5 * std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]));
}

AspectFunctor MakeAspect(const AvmFitState* s, const int32_t* q) {
  const double* x0 = s->shape_ref;
  AspectFunctor f;
  f.sw = std::sqrt(s->params->aspect_weight) * QuadSize(s->shape_ref, q);
  f.ref_u = Len(x0 + 3 * q[1], x0 + 3 * q[0]) + Len(x0 + 3 * q[2], x0 + 3 * q[3]) + 1e-12;
  f.ref_v = Len(x0 + 3 * q[2], x0 + 3 * q[1]) + Len(x0 + 3 * q[3], x0 + 3 * q[0]) + 1e-12;
  return f;
}

GradingFunctor MakeGrading(const AvmFitState* s, const int32_t* t) {
  const double* x0 = s->shape_ref;
  const double l1 = Len(x0 + 3 * t[1], x0 + 3 * t[0]) + 1e-12, l2 = Len(x0 + 3 * t[2], x0 + 3 * t[1]) + 1e-12;
  GradingFunctor f;
  f.sw = std::sqrt(s->params->grading_weight) * std::sqrt(l1 * l2);
  f.eps2 = 1e-6 * l1 * l2;
  f.ref = 0.5 * std::log((l2 * l2 + f.eps2) / (l1 * l1 + f.eps2));
  return f;
}

// The angle term's reference is the template's own corners (near right angles) even where the
// wall's rows are adapted to the valve (s->shape_ref): adapted rows follow a steep crown, and
// corners taken from them would hold the shear a steep crown gives axial columns. Only in a band
// too thin for the template's corners (s->angle_from_shape) are the adapted corners the reference.
AngleFunctor MakeAngle(const AvmFitState* s, const int32_t* q, const double* quad_normal) {
  AngleFunctor unit;
  unit.sw = 1.0;
  double n0[3], r[8];
  const size_t index = (size_t)(q - s->quads) / 4;
  const double* x0 = s->angle_from_shape && s->angle_from_shape[index] ? s->shape_ref : s->x0;
  QuadNormal(x0, q, n0);
  unit.normal = n0;
  for (int k = 0; k < 4; ++k) unit.ref_cos[k] = unit.ref_sin[k] = 0.0;
  unit(x0 + 3 * q[0], x0 + 3 * q[1], x0 + 3 * q[2], x0 + 3 * q[3], r);
  AngleFunctor f;
  f.sw = std::sqrt(s->params->angle_weight) * QuadSize(s->shape_ref, q);
  f.normal = quad_normal;
  for (int k = 0; k < 4; ++k) f.ref_cos[k] = r[2 * k], f.ref_sin[k] = r[2 * k + 1];
  return f;
}

int Degree(const AvmFitState* s, int32_t i) { return s->nbr_offset[i + 1] - s->nbr_offset[i]; }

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

void avm_fit_ceres_terms(const AvmFitState* s, int c, int include_boundary, AvmFitTerms* terms) {
  ComponentTerms(s, c, include_boundary, terms);
}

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

namespace {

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
    ComponentTerms(s_, c_, boundary_, &t);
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
