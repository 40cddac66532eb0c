// The constraints written over the formulation's contacts (the
// floating-base dynamics, the torque limits) and the joint limits as
// acceleration boxes.
#pragma once

#include <algorithm>

#include "common.hpp"
#include "contacts.hpp"
#include "tick.hpp"

namespace wbc {

// M_b dv - sum J_b^T w = -h_b (6 equalities), over the contacts of the
// formulation it is registered on.
class FloatingBaseDynamics : public Constraint {
 public:
  FloatingBaseDynamics() : Constraint("floating_base_dynamics") {}
  int n_eq() const override { return 6; }
  void fill(Tick& t, RRef A, VRef b, RRef, VRef, VRef, VRef, VRef) override {
    A.setZero();
    A.leftCols(t.model_.nv) = t.data_.M.topRows<6>();
    contact_columns(t, contacts_, A, 0, 6);
    b = -t.data_.nle.head<6>();
  }
  void attach(const Contacts* cs) override { contacts_ = cs; }
  const Contacts* contacts_ = nullptr;
};

// |M_j dv + h_j - sum J_j^T w| <= tau_max (nv - 6 inequalities), over the
// contacts of the formulation it is registered on.
class TorqueLimits : public Constraint {
 public:
  explicit TorqueLimits(const Vec& tau_max)
      : Constraint("torque_limits"), tau_max_(tau_max) {}
  int n_in() const override { return static_cast<int>(tau_max_.size()); }
  void fill(Tick& t, RRef, VRef, RRef C, VRef l, VRef u, VRef, VRef) override {
    const int nv = t.model_.nv, nj = nv - 6;
    check_size(tau_max_.size(), nj, "torque limits");
    C.setZero();
    C.leftCols(nv) = t.data_.M.bottomRows(nj);
    contact_columns(t, contacts_, C, 6, nj);
    l = -tau_max_ - t.data_.nle.tail(nj);
    u = tau_max_ - t.data_.nle.tail(nj);
  }
  void attach(const Contacts* cs) override { contacts_ = cs; }
  const Contacts* contacts_ = nullptr;
  Vec tau_max_;
};

// Joint position and velocity limits as boxes on the joint accelerations:
// a <= min(2 (q_max - q - v Tp) / Tp^2, (v_max - v) / Tv), and the
// symmetric lower bound; a joint beyond a limit gets the decelerating one.
class JointLimits : public Constraint {
 public:
  JointLimits(const Vec& q_min, const Vec& q_max, const Vec& v_max,
              double position_horizon, double velocity_horizon)
      : Constraint("joint_limits"), q_lo_(q_min), q_hi_(q_max),
        v_max_(v_max), Tp_(position_horizon), Tv_(velocity_horizon) {
    if (!(Tp_ > 0.0 && Tv_ > 0.0))
      throw ConfigError("Expected limit horizons > 0 s, got " + str(Tp_) +
                        " and " + str(Tv_));
  }
  void fill(Tick& t, RRef, VRef, RRef, VRef, VRef, VRef lb, VRef ub) override {
    const int nj = t.model_.nv - 6;
    check_size(q_lo_.size(), t.model_.nq, "lower position limits");
    check_size(q_hi_.size(), t.model_.nq, "upper position limits");
    check_size(v_max_.size(), nj, "velocity limits");
    const auto qj = t.q_.tail(nj);
    const auto vj = t.v_.tail(nj);
    for (int i = 0; i < nj; ++i) {
      const double vT = vj[i] * Tp_;
      const double hi = std::min(2.0 * (q_hi_[7 + i] - qj[i] - vT) / (Tp_ * Tp_),
                                 (v_max_[i] - vj[i]) / Tv_);
      const double lo = std::max(2.0 * (q_lo_[7 + i] - qj[i] - vT) / (Tp_ * Tp_),
                                 (-v_max_[i] - vj[i]) / Tv_);
      ub[6 + i] = hi;
      lb[6 + i] = std::min(lo, hi);
    }
  }
  Vec q_lo_, q_hi_, v_max_;
  double Tp_, Tv_;
};

}  // namespace wbc
