// The checks of a dense QP and of its solution, defined once for the core
// (Assembly) and for Python (wbc.control.qp_backends, through
// src/bindings.cpp):
//
//   min 1/2 x' H x + g' x  s.t.  A x = b,  l <= C x <= u,  lb <= x <= ub
#pragma once

#include <algorithm>
#include <cmath>

#include <Eigen/Dense>

namespace wbc_qp {

using CheckMat = Eigen::Ref<
    const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic,
                        Eigen::RowMajor>,
    0, Eigen::OuterStride<>>;
using CheckVec = Eigen::Ref<const Eigen::VectorXd, 0, Eigen::InnerStride<>>;

// Whether the gradient and every bound are finite (a NaN or infinite task
// target shows there; the matrices come from the checked state; BIG bounds
// are finite).
inline bool finite(const CheckVec& g, const CheckVec& b, const CheckVec& l,
                   const CheckVec& u, const CheckVec& lb,
                   const CheckVec& ub) {
  return std::isfinite(g.sum() + b.sum() + l.sum() + u.sum() + lb.sum() +
                       ub.sum());
}

// The blocks of rows a violation is found in.
enum Block { NONE = 0, EQUALITY = 1, INEQUALITY = 2, BOUNDS = 3 };

inline const char* block_name(int block) {
  switch (block) {
    case EQUALITY: return "equality rows";
    case INEQUALITY: return "inequality rows";
    case BOUNDS: return "bounds";
  }
  return "none";
}

struct Violation {
  double worst;  // largest violation, in the rows' own units (>= 0)
  int block;     // where (NONE if none)
};

// Largest violation of the constraints by x: |A x - b|, the excess of C x
// over [l, u] and of x over [lb, ub]; a non-finite x violates by +inf in
// the first block whose rows it enters.
inline Violation violation(const CheckMat& A, const CheckVec& b,
                           const CheckMat& C, const CheckVec& l,
                           const CheckVec& u, const CheckVec& lb,
                           const CheckVec& ub,
                           const Eigen::Ref<const Eigen::VectorXd>& x) {
  Violation v{0.0, NONE};
  auto take = [&v](double e, int block) {
    if (!(e <= v.worst)) {  // a NaN is worse than anything
      v.worst = std::isnan(e) ? INFINITY : e;
      v.block = block;
    }
  };
  for (Eigen::Index i = 0; i < A.rows(); ++i)
    take(std::abs(A.row(i).dot(x) - b[i]), EQUALITY);
  for (Eigen::Index i = 0; i < C.rows(); ++i) {
    const double y = C.row(i).dot(x);
    take(std::max(y - u[i], l[i] - y), INEQUALITY);
  }
  for (Eigen::Index i = 0; i < x.size(); ++i)
    take(std::max(x[i] - ub[i], lb[i] - x[i]), BOUNDS);
  return v;
}

}  // namespace wbc_qp
