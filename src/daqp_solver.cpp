// DAQP (a dual active-set QP solver, src/third_party/daqp) compiled into
// wbc's core (wbc.control._assembly): the definitions of
// src/core/solver.hpp's Daqp (bound in src/bindings.cpp), solving the
// task-space QP
//
//   min 1/2 x' H x + g' x  s.t.  A x = b,  l <= C x <= u,  lb <= x <= ub
//
// read from the arrays of a QpProblem bound once (the arrays the core's
// Assembly writes in place): a solve is one call without arguments.
//
// DAQP's stack: the n simple bounds first, then the rows [A; C]; the
// equalities have sense ACTIVE | IMMUTABLE. Each solve after the first
// updates the LDP (Cholesky of H, M, v, d) and starts from the working set
// the previous solve ended with; a failed warm-started solve is retried
// once from the equalities alone (counted in cold_restarts).
//
// Determinism: DAQP's C sources are built without -ffast-math or
// -fassociative-math (setup.py), so its sums are taken in the order of
// the source whatever the addresses of the buffers; the problem is copied
// into buffers owned here, and the solve depends only on the problem and
// the working set of the previous solve.

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "api.h"    // DAQP's C API (extern "C")
#include "utils.h"  // daqp_update_ldp

#include "core/solver.hpp"

namespace wbc {

namespace {

// ACTIVE | IMMUTABLE: an equality row
constexpr int kEquality = DAQP_ACTIVE | DAQP_IMMUTABLE;
constexpr int kUpdateAll = DAQP_UPDATE_Rinv | DAQP_UPDATE_M | DAQP_UPDATE_v |
                           DAQP_UPDATE_d | DAQP_UPDATE_sense;

const char* exit_name(int flag) {
  switch (flag) {
    case DAQP_EXIT_OPTIMAL: return "optimal";
    case DAQP_EXIT_SOFT_OPTIMAL: return "soft optimal";
    case DAQP_EXIT_CONSTRAINED_POINT: return "constrained point";
    case DAQP_EXIT_OPTIMAL_INEXACT: return "optimal inexact";
    case DAQP_EXIT_FEASIBLE: return "feasible";
    case DAQP_EXIT_INFEASIBLE: return "infeasible";
    case DAQP_EXIT_CYCLE: return "cycling";
    case DAQP_EXIT_UNBOUNDED: return "unbounded";
    case DAQP_EXIT_ITERLIMIT: return "iteration limit";
    case DAQP_EXIT_NONCONVEX: return "non-convex";
    case DAQP_EXIT_OVERDETERMINED_INITIAL: return "overdetermined initial set";
    case DAQP_EXIT_TIMELIMIT: return "time limit";
    case DAQP_EXIT_UNSUPPORTED: return "unsupported";
    case 0: return "not run";
  }
  return "unknown";
}

}  // namespace

struct Daqp::Impl {
  Impl(int n, int n_eq, int n_in, double primal_tol, int iter_limit)
      : n_(n), n_eq_(n_eq), n_in_(n_in), m_(n + n_eq + n_in),
        H_(RowMat::Zero(n, n)), A_(RowMat::Zero(n_eq + n_in, n)),
        f_(Vec::Zero(n)), bu_(Vec::Zero(m_)), bl_(Vec::Zero(m_)),
        x_(Vec::Zero(n)), lam_(Vec::Zero(m_)), sense0_(m_, 0) {
    if (n <= 0 || n_eq < 0 || n_in < 0)
      throw std::invalid_argument("Expected n > 0, n_eq >= 0 and n_in >= 0");
    if (!(primal_tol > 0.0) || iter_limit <= 0)
      throw std::invalid_argument(
          "Expected a positive primal tolerance and iteration limit");
    for (int i = n; i < n + n_eq; ++i) sense0_[i] = kEquality;
    work_ = static_cast<DAQPWorkspace*>(std::calloc(1, sizeof(DAQPWorkspace)));
    if (!work_) throw std::bad_alloc();
    allocate_daqp_settings(work_);
    work_->settings->primal_tol = primal_tol;
    work_->settings->iter_limit = iter_limit;
    settings_ = *work_->settings;
    qp_ = DAQPProblem{n_, m_, n_, H_.data(), f_.data(),
                      A_.rows() ? A_.data() : nullptr, bu_.data(), bl_.data(),
                      sense0_.data(), nullptr, 0, 0};
  }
  ~Impl() {
    free_daqp_workspace(work_);  // and the settings
    free_daqp_ldp(work_);
    std::free(work_);
  }
  Impl(const Impl&) = delete;
  Impl& operator=(const Impl&) = delete;

  void bind(const QpInput& p) {
    if (p.H.rows() != n_ || p.H.cols() != n_ || p.g.size() != n_ ||
        p.A.rows() != n_eq_ || p.A.cols() != n_ || p.b.size() != n_eq_ ||
        p.C.rows() != n_in_ || p.C.cols() != n_ || p.l.size() != n_in_ ||
        p.u.size() != n_in_ || p.lb.size() != n_ || p.ub.size() != n_)
      throw std::invalid_argument(
          "Expected a QpProblem of sizes (n, n_eq, n_in) = (" +
          std::to_string(n_) + ", " + std::to_string(n_eq_) + ", " +
          std::to_string(n_in_) + ")");
    src_ = std::make_unique<QpInput>(p);
    bound_ = true;
  }

  // Solve the bound problem; returns DAQP's exit flag (1: optimal).
  int solve() {
    if (!bound_) throw std::invalid_argument("Call bind() before solve()");
    load();
    if (!run(set_up_)) {
      if (set_up_) {  // warm start failed: once more from scratch
        ++cold_restarts_;
        run(false);
      }
    }
    return exitflag_;
  }

  // The next solve starts from the equalities alone.
  void reset() { warm_ = false; }

  int exitflag() const { return exitflag_; }
  int iterations() const { return iterations_; }
  long cold_restarts() const { return cold_restarts_; }
  const Vec& x() const { return x_; }
  const Vec& lam() const { return lam_; }
  double primal_tol() const { return settings_.primal_tol; }

  // Copy the bound problem into DAQP's layout (plain copies: no sums).
  void load() {
    const QpInput& s = *src_;
    H_ = s.H;
    f_ = s.g;
    A_.topRows(n_eq_) = s.A;
    A_.bottomRows(n_in_) = s.C;
    bu_.head(n_) = s.ub;
    bl_.head(n_) = s.lb;
    bu_.segment(n_, n_eq_) = s.b;
    bl_.segment(n_, n_eq_) = s.b;
    bu_.tail(n_in_) = s.u;
    bl_.tail(n_in_) = s.l;
  }

  // One solve, warm-started from the last working set if `warm`; returns
  // whether it was optimal.
  bool run(bool warm) {
    warm = warm && warm_;
    int flag;
    if (!set_up_) {
      qp_.sense = sense0_.data();
      flag = setup_daqp(&qp_, work_, nullptr);
      if (flag >= 0) {
        set_up_ = true;
      } else if (work_->settings == nullptr) {  // a failed setup drops them
        allocate_daqp_settings(work_);
        *work_->settings = settings_;
      }
    } else {
      // sense from the last solve (its working set), or the initial one
      qp_.sense = warm ? work_->sense : sense0_.data();
      flag = daqp_update_ldp(kUpdateAll, work_, &qp_);
    }
    if (flag < 0) {
      exitflag_ = flag;
      iterations_ = 0;
      warm_ = false;
      return false;
    }
    DAQPResult res{x_.data(), lam_.data(), 0, 0, 0, 0, 0, 0, 0};
    daqp_solve(&res, work_);
    exitflag_ = res.exitflag;
    iterations_ = res.iter;
    const bool ok = exitflag_ == DAQP_EXIT_OPTIMAL;
    warm_ = ok;
    return ok;
  }

  int n_, n_eq_, n_in_, m_;
  RowMat H_, A_;
  Vec f_, bu_, bl_, x_, lam_;
  std::vector<int> sense0_;
  DAQPWorkspace* work_ = nullptr;
  DAQPSettings settings_{};
  DAQPProblem qp_{};
  bool bound_ = false, set_up_ = false, warm_ = false;
  int exitflag_ = 0, iterations_ = 0;
  long cold_restarts_ = 0;
  std::unique_ptr<QpInput> src_;  // the bound arrays (the caller's)
};

Daqp::Daqp(int n, int n_eq, int n_in, double primal_tol, int iter_limit)
    : impl_(std::make_unique<Impl>(n, n_eq, n_in, primal_tol, iter_limit)) {}
Daqp::~Daqp() = default;
void Daqp::bind(const QpInput& problem) { impl_->bind(problem); }
int Daqp::solve() { return impl_->solve(); }
void Daqp::reset() { impl_->reset(); }
int Daqp::exitflag() const { return impl_->exitflag(); }
const char* Daqp::status_name() const { return exit_name(impl_->exitflag()); }
int Daqp::iterations() const { return impl_->iterations(); }
long Daqp::cold_restarts() const { return impl_->cold_restarts(); }
const Vec& Daqp::x() const { return impl_->x(); }
const Vec& Daqp::lam() const { return impl_->lam(); }
double Daqp::primal_tol() const { return impl_->primal_tol(); }

}  // namespace wbc
