// DAQP (a dual active-set QP solver, src/third_party/daqp) compiled into
// wbc's core (wbc.control._assembly), solving the task-space QP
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
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include "api.h"    // DAQP's C API (extern "C")
#include "utils.h"  // daqp_update_ldp

namespace py = pybind11;

namespace {

using RowMat =
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using Vec = Eigen::VectorXd;
using RowMap = Eigen::Map<const RowMat, 0, Eigen::OuterStride<>>;
using VecMap = Eigen::Map<const Vec, 0, Eigen::InnerStride<>>;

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

RowMap row_map(const py::array_t<double>& a, const char* name) {
  if (a.ndim() != 2 || a.strides(1) != static_cast<py::ssize_t>(sizeof(double)))
    throw std::invalid_argument(std::string("Expected ") + name +
                                " as a 2-D array with contiguous rows");
  return RowMap(a.data(), a.shape(0), a.shape(1),
                Eigen::OuterStride<>(a.strides(0) / sizeof(double)));
}

VecMap vec_map(const py::array_t<double>& a, const char* name) {
  if (a.ndim() != 1)
    throw std::invalid_argument(std::string("Expected ") + name +
                                " as a 1-D array");
  return VecMap(a.data(), a.shape(0),
                Eigen::InnerStride<>(a.strides(0) / sizeof(double)));
}

// One DAQP workspace kept alive across ticks for problems of one size.
class Daqp {
 public:
  Daqp(int n, int n_eq, int n_in, double primal_tol, int iter_limit)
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
  ~Daqp() {
    free_daqp_workspace(work_);  // and the settings
    free_daqp_ldp(work_);
    std::free(work_);
  }
  Daqp(const Daqp&) = delete;
  Daqp& operator=(const Daqp&) = delete;

  // The arrays a solve reads (a QpProblem's, kept referenced).
  void bind(py::array_t<double> H, py::array_t<double> g,
            py::array_t<double> A, py::array_t<double> b,
            py::array_t<double> C, py::array_t<double> l,
            py::array_t<double> u, py::array_t<double> l_box,
            py::array_t<double> u_box) {
    RowMap mH = row_map(H, "H"), mA = row_map(A, "A"), mC = row_map(C, "C");
    VecMap mg = vec_map(g, "g"), mb = vec_map(b, "b"), ml = vec_map(l, "l"),
           mu = vec_map(u, "u"), mlb = vec_map(l_box, "l_box"),
           mub = vec_map(u_box, "u_box");
    if (mH.rows() != n_ || mH.cols() != n_ || mg.size() != n_ ||
        mA.rows() != n_eq_ || mA.cols() != n_ || mb.size() != n_eq_ ||
        mC.rows() != n_in_ || mC.cols() != n_ || ml.size() != n_in_ ||
        mu.size() != n_in_ || mlb.size() != n_ || mub.size() != n_)
      throw std::invalid_argument(
          "Expected a QpProblem of sizes (n, n_eq, n_in) = (" +
          std::to_string(n_) + ", " + std::to_string(n_eq_) + ", " +
          std::to_string(n_in_) + ")");
    keep_ = py::make_tuple(H, g, A, b, C, l, u, l_box, u_box);
    src_ = std::make_unique<Source>(mH, mg, mA, mb, mC, ml, mu, mlb, mub);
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

 private:
  struct Source {
    RowMap H, A, C;
    VecMap g, b, l, u, lb, ub;
    Source(RowMap H_, VecMap g_, RowMap A_, VecMap b_, RowMap C_, VecMap l_,
           VecMap u_, VecMap lb_, VecMap ub_)
        : H(H_), A(A_), C(C_), g(g_), b(b_), l(l_), u(u_), lb(lb_), ub(ub_) {}
  };

  // Copy the bound problem into DAQP's layout (plain copies: no sums).
  void load() {
    const Source& s = *src_;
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
  std::unique_ptr<Source> src_;  // the bound arrays (held by keep_)
  py::object keep_;
};

}  // namespace

void bind_daqp(py::module_& m) {
  m.attr("DAQP_VERSION") = "0.11.0";  // src/third_party/daqp/README.md
  py::class_<Daqp>(m, "Daqp")
      .def(py::init<int, int, int, double, int>(), py::arg("n"),
           py::arg("n_eq"), py::arg("n_in"), py::arg("primal_tol"),
           py::arg("iter_limit"))
      .def("bind", &Daqp::bind)
      .def("solve", &Daqp::solve)
      .def("reset", &Daqp::reset)
      .def_property_readonly("x", [](py::object self) {
        // a read-only view, valid until the next solve
        const Vec& x = self.cast<Daqp&>().x();
        return py::cast(x, py::return_value_policy::reference_internal,
                        self);
      })
      .def_property_readonly("lam", [](py::object self) {
        const Vec& lam = self.cast<Daqp&>().lam();
        return py::cast(lam, py::return_value_policy::reference_internal,
                        self);
      })
      .def_property_readonly("exitflag", &Daqp::exitflag)
      .def_property_readonly("status_name", [](const Daqp& d) {
        return std::string(exit_name(d.exitflag())); })
      .def_property_readonly("iterations", &Daqp::iterations)
      .def_property_readonly("cold_restarts", &Daqp::cold_restarts)
      .def_property_readonly("primal_tol", &Daqp::primal_tol);
}
