// ProxQP's dense solver compiled into wbc's core (wbc.control._assembly),
// from the headers of the installed proxsuite wheel: the definitions of
// src/core/solver.hpp's ProxQp (bound in src/bindings.cpp).
//
// Why not proxsuite's own Python module: the wheel loads a build with AVX2
// or AVX-512 kernels, whose rounding depends on where the LDLT factor's
// storage lands in memory. proxsuite 0.8 allocates that storage
// (Ldlt::ld_storage, through SimdAlignedSystemAlloc) aligned to
// min(alignof(max_align_t), vector size) = 16 bytes instead of the vector
// size, so its address modulo 32 is whatever malloc returns: with glibc a
// fresh mmap or a reused heap chunk, depending on what the process
// allocated and freed before. Vectorised loops split at the first aligned
// element, so their sums are taken in another order: the same problem gave
// solutions 6e-15 apart, grown into torques 0.2 N m apart over a walk, and
// a walk was not a pure function of its setup. Built here without
// proxsuite's vectorisation and with 16-byte (SSE2) packets, every buffer
// is as aligned as malloc guarantees, and the arithmetic no longer depends
// on the heap.

#include <stdexcept>
#include <string>

#include <proxsuite/proxqp/dense/dense.hpp>

#include "core/solver.hpp"

#if defined(__AVX__) || defined(PROXSUITE_VECTORIZE)
// packets wider than malloc's 16-byte alignment make the rounding depend
// on the addresses of the solver's buffers again (see above)
#error "build wbc's core without -mavx or PROXSUITE_VECTORIZE"
#endif

namespace wbc {

namespace {

namespace dense = proxsuite::proxqp::dense;
using proxsuite::proxqp::InitialGuessStatus;
using proxsuite::proxqp::QPSolverOutput;

const char* status_name(QPSolverOutput s) {
  switch (s) {
    case QPSolverOutput::PROXQP_SOLVED: return "PROXQP_SOLVED";
    case QPSolverOutput::PROXQP_MAX_ITER_REACHED:
      return "PROXQP_MAX_ITER_REACHED";
    case QPSolverOutput::PROXQP_PRIMAL_INFEASIBLE:
      return "PROXQP_PRIMAL_INFEASIBLE";
    case QPSolverOutput::PROXQP_SOLVED_CLOSEST_PRIMAL_FEASIBLE:
      return "PROXQP_SOLVED_CLOSEST_PRIMAL_FEASIBLE";
    case QPSolverOutput::PROXQP_DUAL_INFEASIBLE:
      return "PROXQP_DUAL_INFEASIBLE";
    case QPSolverOutput::PROXQP_NOT_RUN: return "PROXQP_NOT_RUN";
  }
  return "unknown";
}

InitialGuessStatus initial_guess(const std::string& name) {
  if (name == "none") return InitialGuessStatus::NO_INITIAL_GUESS;
  if (name == "equality_constrained")
    return InitialGuessStatus::EQUALITY_CONSTRAINED_INITIAL_GUESS;
  if (name == "previous_result")
    return InitialGuessStatus::WARM_START_WITH_PREVIOUS_RESULT;
  throw std::invalid_argument(
      "initial guess '" + name +
      "': expected none, equality_constrained or previous_result");
}

}  // namespace

struct ProxQp::Impl {
  Impl(int n, int n_eq, int n_in)
      : qp(n, n_eq, n_in, true, proxsuite::proxqp::HessianType::Dense),
        H(n, n), A(n_eq, n), C(n_in, n) {}
  dense::QP<double> qp;
  Eigen::MatrixXd H, A, C;  // column-major copies
};

ProxQp::ProxQp(int n, int n_eq, int n_in, double eps_abs, int max_iter,
               int max_iter_in, double eps_primal_inf)
    : impl_(std::make_unique<Impl>(n, n_eq, n_in)) {
  auto& s = impl_->qp.settings;
  s.eps_abs = eps_abs;
  s.eps_rel = 0.0;
  s.max_iter = max_iter;
  s.max_iter_in = max_iter_in;
  s.eps_primal_inf = eps_primal_inf;
  s.verbose = false;
}

ProxQp::~ProxQp() = default;

void ProxQp::init(MatIn H, VecIn g, MatIn A, VecIn b, MatIn C, VecIn l,
                  VecIn u, VecIn l_box, VecIn u_box) {
  Impl& p = *impl_;
  p.H = H;
  p.A = A;
  p.C = C;
  p.qp.init(p.H, g, p.A, b, p.C, l, u, l_box, u_box);
}

void ProxQp::update(MatIn H, VecIn g, MatIn A, VecIn b, MatIn C, VecIn l,
                    VecIn u, VecIn l_box, VecIn u_box) {
  Impl& p = *impl_;
  p.H = H;
  p.A = A;
  p.C = C;
  p.qp.update(p.H, g, p.A, b, p.C, l, u, l_box, u_box, false);
}

void ProxQp::solve() { impl_->qp.solve(); }

void ProxQp::set_initial_guess(const std::string& name) {
  impl_->qp.settings.initial_guess = initial_guess(name);
}

const Vec& ProxQp::x() const { return impl_->qp.results.x; }
int ProxQp::status() const {
  return static_cast<int>(impl_->qp.results.info.status);
}
const char* ProxQp::status_name() const {
  return wbc::status_name(impl_->qp.results.info.status);
}
long ProxQp::iterations() const {
  return static_cast<long>(impl_->qp.results.info.iter);
}
double ProxQp::primal_residual() const { return impl_->qp.results.info.pri_res; }
double ProxQp::dual_residual() const { return impl_->qp.results.info.dua_res; }

const char* proxsuite_version() { return PROXSUITE_VERSION; }

}  // namespace wbc
