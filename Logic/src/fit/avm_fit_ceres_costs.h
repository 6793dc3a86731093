// Private to the fit's Ceres bridge: the residuals of the loss terms of stages 3 and 4
// (avm_fit.h), one class or functor per term with its definition beside it, and the makers that
// set each from the template (s->shape_ref, s->x0). avm_fit_ceres.cxx adds them to a problem,
// avm_fit_ceres_terms.cxx evaluates them for the progress reports. C++17, header only.
#ifndef AVM_FIT_CERES_COSTS_H
#define AVM_FIT_CERES_COSTS_H

#include <ceres/ceres.h>

#include <cmath>
#include <cstdint>

#include "avm_fit_internal.h"

namespace avm_fit_ceres {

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
inline void QuadNormal(const double* x, const int32_t* q, double n[3]) {
  const double *a = x + 3 * q[0], *b = x + 3 * q[1], *c = x + 3 * q[2], *d = x + 3 * q[3];
  double d1[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]}, d2[3] = {d[0] - b[0], d[1] - b[1], d[2] - b[2]};
  n[0] = d1[1] * d2[2] - d1[2] * d2[1];
  n[1] = d1[2] * d2[0] - d1[0] * d2[2];
  n[2] = d1[0] * d2[1] - d1[1] * d2[0];
  double l = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
  for (int k = 0; k < 3; ++k) n[k] = l > 0 ? n[k] / l : 0.0;
}

inline double Len(const double* a, const double* b) {
  double d[3] = {a[0] - b[0], a[1] - b[1], a[2] - b[2]};
  return std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
}

// Length scale of a template quad, sqrt of its area from the diagonals: dimensionless
// residuals times this have the same stiffness (per mm of node motion) in small and
// large cells.
inline double QuadSize(const double* x, const int32_t* q) {
  const double *a = x + 3 * q[0], *b = x + 3 * q[1], *c = x + 3 * q[2], *d = x + 3 * q[3];
  double d1[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]}, d2[3] = {d[0] - b[0], d[1] - b[1], d[2] - b[2]};
  double n[3] = {d1[1] * d2[2] - d1[2] * d2[1], d1[2] * d2[0] - d1[0] * d2[2], d1[0] * d2[1] - d1[1] * d2[0]};
  return std::sqrt(0.5 * std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]));
}

inline AspectFunctor MakeAspect(const AvmFitState* s, const int32_t* q) {
  const double* x0 = s->shape_ref;
  AspectFunctor f;
  f.sw = std::sqrt(s->params->aspect_weight) * QuadSize(s->shape_ref, q);
  f.ref_u = Len(x0 + 3 * q[1], x0 + 3 * q[0]) + Len(x0 + 3 * q[2], x0 + 3 * q[3]) + 1e-12;
  f.ref_v = Len(x0 + 3 * q[2], x0 + 3 * q[1]) + Len(x0 + 3 * q[3], x0 + 3 * q[0]) + 1e-12;
  return f;
}

inline GradingFunctor MakeGrading(const AvmFitState* s, const int32_t* t) {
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
inline AngleFunctor MakeAngle(const AvmFitState* s, const int32_t* q, const double* quad_normal) {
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

// Neighbour count of node i (its umbrella term's degree).
inline int Degree(const AvmFitState* s, int32_t i) { return s->nbr_offset[i + 1] - s->nbr_offset[i]; }

}  // namespace avm_fit_ceres

#endif
