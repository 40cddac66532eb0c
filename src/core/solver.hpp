// The QP solvers built into the core, driven by the backends of
// wbc/control/qp_backends.py: ProxQP's dense solver (src/proxqp.cpp) and
// DAQP (src/daqp_solver.cpp, on the C sources of src/third_party/daqp).
// Declarations only: the solvers' own headers and their build settings
// (no vectorisation, src/proxqp.cpp says why) stay in the two .cpp files.
//
//   min 1/2 x' H x + g' x  s.t.  A x = b,  l <= C x <= u,  lb <= x <= ub
#pragma once

#include <memory>
#include <string>

#include "common.hpp"

namespace wbc {

using MatIn = Eigen::Ref<const RowMat>;
using VecIn = Eigen::Ref<const Vec>;

// One dense QP with box constraints (ProxQP); the matrices are copied into
// column-major buffers kept for its life (no allocation per update).
class ProxQp {
 public:
  // eps_primal_inf: how closely a certificate of primal infeasibility
  // must hold before ProxQP reports one (its settings' eps_primal_inf)
  ProxQp(int n, int n_eq, int n_in, double eps_abs, int max_iter,
         int max_iter_in, double eps_primal_inf);
  ~ProxQp();
  ProxQp(const ProxQp&) = delete;
  ProxQp& operator=(const ProxQp&) = delete;

  // ProxQP's init: a new preconditioner, then the solve starts from the
  // initial guess (set the warm start only once a result exists).
  void init(MatIn H, VecIn g, MatIn A, VecIn b, MatIn C, VecIn l, VecIn u,
            VecIn l_box, VecIn u_box);
  void update(MatIn H, VecIn g, MatIn A, VecIn b, MatIn C, VecIn l, VecIn u,
              VecIn l_box, VecIn u_box);
  void solve();
  // "none", "equality_constrained" or "previous_result"
  void set_initial_guess(const std::string& name);

  const Vec& x() const;  // valid until the next solve
  int status() const;
  const char* status_name() const;
  long iterations() const;
  double primal_residual() const;
  double dual_residual() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// ProxQP's version (its headers' PROXSUITE_VERSION).
const char* proxsuite_version();

// A QP's arrays in the caller's memory, read only.
using ConstRowMap = Eigen::Map<const RowMat, 0, Eigen::OuterStride<>>;
using ConstVecMap = Eigen::Map<const Vec, 0, Eigen::InnerStride<>>;
struct QpInput {
  ConstRowMap H, A, C;
  ConstVecMap g, b, l, u, lb, ub;
};

// One DAQP workspace kept alive across ticks for problems of one size,
// reading the arrays bound once (a solve is one call without arguments).
// DAQP's stack: the n simple bounds first, then the rows [A; C]; each
// solve after the first starts from the working set the previous one
// ended with; a failed warm-started solve is retried once from the
// equalities alone (counted in cold_restarts).
class Daqp {
 public:
  Daqp(int n, int n_eq, int n_in, double primal_tol, int iter_limit);
  ~Daqp();
  Daqp(const Daqp&) = delete;
  Daqp& operator=(const Daqp&) = delete;

  // The arrays a solve reads (the caller keeps them alive).
  void bind(const QpInput& problem);
  // Solve the bound problem; returns DAQP's exit flag (1: optimal).
  int solve();
  // The next solve starts from the equalities alone.
  void reset();

  int exitflag() const;
  const char* status_name() const;
  int iterations() const;
  long cold_restarts() const;
  const Vec& x() const;
  const Vec& lam() const;
  double primal_tol() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// src/third_party/daqp/README.md
constexpr const char* DAQP_VERSION = "0.11.0";

}  // namespace wbc
