// Tasks: a weighted least squares w |J dv + drift - ref|^2 on the
// accelerations (kind ROWS: the formulation stacks sqrt(w) J and
// sqrt(w) (ref - drift) into one matrix; kind JOINTS: the task adds its
// block to the accelerations' Hessian itself) or w |J x_w|^2 on the
// contact wrenches (kind WRENCHES). Every built-in task is defined here,
// once; a task written in Python derives from Task (src/bindings.cpp).
#pragma once

#include <algorithm>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "common.hpp"
#include "contacts.hpp"
#include "tick.hpp"

namespace wbc {

// The kinds of task (above).
enum Kind { ROWS = 0, JOINTS = 1, WRENCHES = 2 };

class Task {
 public:
  Task(int dim, int kind, double weight, std::string name)
      : dim_(dim), kind_(kind), weight_(gain(weight, "task weight")),
        name_(std::move(name)) {
    if (dim < 0) throw ConfigError("Expected a task dimension >= 0");
    if (kind < ROWS || kind > WRENCHES)
      throw ConfigError("Expected a task kind in 0..2, got " +
                        std::to_string(kind));
  }
  virtual ~Task() = default;

  // Whether the task is in this tick's objective.
  virtual bool engaged() const { return active_; }
  // ROWS: write sqrt(w) J (dim x nv) and sqrt(w) (ref - drift) (dim).
  virtual void write(Tick&, RRef, VRef) {
    throw ConfigError("Task '" + name_ + "' writes no rows (define write)");
  }
  // JOINTS / WRENCHES: add the objective's block (nv or wrench columns).
  virtual void add_objective(Tick&, RRef, VRef) {
    throw ConfigError("Task '" + name_ +
                      "' adds no objective (define add_objective)");
  }

  int dim_, kind_;
  double weight_;
  bool active_ = true;
  std::string name_;
};

// A task on the accelerations defined by J, drift, reference and error.
class MotionTask : public Task {
 public:
  MotionTask(int dim, double kp, double kd, double weight, std::string name)
      : Task(dim, ROWS, weight, std::move(name)), kp_(gain(kp, "kp")),
        kd_(gain(kd, "kd")), drift_(Vec::Zero(dim)) {}

  // The task's one definition: J (dim x nv), drift, reference (dim).
  virtual void compute(Tick& t, RRef J, VRef drift, VRef ref) = 0;
  virtual void error(Tick& t, VRef e) = 0;

  void write(Tick& t, RRef J, VRef r) override {
    compute(t, J, drift_, r);
    const double sw = std::sqrt(weight_);
    r -= drift_;
    r *= sw;
    J *= sw;
  }
  RowMat jacobian(Tick& t) {
    RowMat J(dim_, t.model_.nv);
    Vec d(dim_), r(dim_);
    compute(t, J, d, r);
    return J;
  }
  Vec drift(Tick& t) {
    RowMat J(dim_, t.model_.nv);
    Vec d(dim_), r(dim_);
    compute(t, J, d, r);
    return d;
  }
  Vec reference(Tick& t) {
    RowMat J(dim_, t.model_.nv);
    Vec d(dim_), r(dim_);
    compute(t, J, d, r);
    return r;
  }
  Vec error_of(Tick& t) {
    Vec e(dim_);
    error(t, e);
    return e;
  }

  double kp_, kd_;

 protected:
  Vec drift_;
};

// CoM: ref = a_t + kp (c_t - c) + kd (v_t - v_c).
class ComTask : public MotionTask {
 public:
  ComTask(double kp, double kd, double weight)
      : MotionTask(3, kp, kd, weight, "com") {}
  void compute(Tick& t, RRef J, VRef drift, VRef ref) override {
    const Vec3& c = target();
    const auto& d = t.data_;
    J = d.Jcom;
    drift = d.acom[0];
    ref = acceleration_ + kp_ * (c - d.com[0]) + kd_ * (velocity_ - d.vcom[0]);
  }
  void error(Tick& t, VRef e) override { e = t.data_.com[0] - target(); }
  const Vec3& target() const {
    if (!has_target_)
      throw ConfigError(
          "CoM task needs a target: call set_target(position), got None");
    return position_;
  }
  Vec3 position_ = Vec3::Zero(), velocity_ = Vec3::Zero(),
       acceleration_ = Vec3::Zero();
  bool has_target_ = false;
};

// A frame's pose, on the rows of `mask` (0..2 position, 3..5 rotation):
// e = [p - p_t, R log3(R_t^T R)] (world-aligned);
// ref = a_t - kp e - kd (nu - nu_t). The position rows weigh `weight`,
// the rotation rows `orientation_weight` (< 0: `weight` too).
class FrameTask : public MotionTask {
 public:
  FrameTask(int frame_id, const std::vector<int>& mask, double kp, double kd,
            double weight, const std::string& name, bool needs_target)
      : MotionTask(static_cast<int>(mask.size()), kp, kd, weight, name),
        frame_id_(frame_id), rows_(mask), has_target_(!needs_target) {
    if (mask.empty()) throw ConfigError("Expected a non-empty row mask");
    for (size_t i = 0; i < mask.size(); ++i)
      if (mask[i] < 0 || mask[i] > 5 || (i && mask[i] <= mask[i - 1]))
        throw ConfigError(
            "Expected increasing mask rows in 0..5 (position 0..2, "
            "rotation 3..5)");
  }
  void error6(Tick& t, Vec6& e) {
    if (!has_target_)
      throw ConfigError("Frame task '" + name_ +
                        "' needs a target (pin.SE3): call set_target() "
                        "first, got None");
    const pin::SE3& M = t.placement(frame_id_);
    e.head<3>() = M.translation() - translation_;
    e.tail<3>() = M.rotation() *
                  pin::log3(Mat3(rotation_.transpose() * M.rotation()));
  }
  void compute(Tick& t, RRef J, VRef drift, VRef ref) override {
    Vec6 e;
    error6(t, e);
    const Mat6x& Jf = t.jacobian(frame_id_);
    const Vec6& nu = t.velocity(frame_id_);
    const Vec6& ac = t.acceleration(frame_id_);
    for (int i = 0; i < dim_; ++i) {
      const int k = rows_[i];
      J.row(i) = Jf.row(k);
      drift[i] = ac[k];
      ref[i] = acceleration_[k] - kp_ * e[k] - kd_ * (nu[k] - velocity_[k]);
    }
  }
  void error(Tick& t, VRef out) override {
    Vec6 e;
    error6(t, e);
    for (int i = 0; i < dim_; ++i) out[i] = e[rows_[i]];
  }
  void write(Tick& t, RRef J, VRef r) override {
    compute(t, J, drift_, r);
    r -= drift_;
    const double sp = std::sqrt(weight_);
    const double so = std::sqrt(orientation_weight());
    for (int i = 0; i < dim_; ++i) {
      const double sw = rows_[i] < 3 ? sp : so;
      r[i] *= sw;
      J.row(i) *= sw;
    }
  }
  double orientation_weight() const {
    return orientation_weight_ < 0.0 ? weight_ : orientation_weight_;
  }
  int frame_id_;
  double orientation_weight_ = -1.0;
  std::vector<int> rows_;
  Mat3 rotation_ = Mat3::Identity();
  Vec3 translation_ = Vec3::Zero();
  Vec6 velocity_ = Vec6::Zero(), acceleration_ = Vec6::Zero();
  bool has_target_;
};

// Centroidal angular momentum: e = k - k_t, J the angular rows of A_G,
// ref = -kd e.
class AngularMomentumTask : public MotionTask {
 public:
  AngularMomentumTask(double kd, double weight)
      : MotionTask(3, 0.0, kd, weight, "angular_momentum") {}
  void compute(Tick& t, RRef J, VRef drift, VRef ref) override {
    t.centroidal();
    const auto& d = t.data_;
    J = d.Ag.bottomRows<3>();
    drift = d.dhg.angular();
    ref = -kd_ * (d.hg.angular() - momentum_);
  }
  void error(Tick& t, VRef e) override {
    t.centroidal();  // the hg of the drift's pass
    e = t.data_.hg.angular() - momentum_;
  }
  Vec3 momentum_ = Vec3::Zero();
};

// Joint posture: e = q (-) q_t on the joints, J = [0 I],
// ref = kp (q_t (-) q) - kd v_j; added to the Hessian's diagonal.
class PostureTask : public MotionTask {
 public:
  PostureTask(const Tick& t, const Vec& q_target, double kp, double kd,
              double weight)
      : MotionTask(t.model_.nv - 6, kp, kd, weight, "posture"),
        dq_(Vec::Zero(t.model_.nv)), ref_(Vec::Zero(t.model_.nv - 6)) {
    kind_ = JOINTS;
    set_target(q_target, t.model_.nq);
  }
  void set_target(const Vec& q, int nq) {
    check_size(q.size(), nq, "target configuration");
    q_target_ = q;
  }
  void compute(Tick& t, RRef J, VRef drift, VRef ref) override {
    J.setZero();
    J.rightCols(dim_).setIdentity();
    drift.setZero();
    reference_into(t, ref);
  }
  void error(Tick& t, VRef e) override {
    t.difference(q_target_, dq_);
    e = -dq_.tail(dim_);
  }
  void add_objective(Tick& t, RRef H, VRef g) override {
    reference_into(t, ref_);
    H.diagonal().tail(dim_).array() += weight_;
    g.tail(dim_) -= weight_ * ref_;
  }
  Vec q_target_;

 private:
  void reference_into(Tick& t, VRef ref) {
    t.difference(q_target_, dq_);
    ref = kp_ * dq_.tail(dim_) - kd_ * t.v_.tail(dim_);
  }
  Vec dq_, ref_;
};

// The inertial torque of the joints no contact wrench acts on (Talos: the
// torso, arms and head), as a fraction of each joint's torque limit:
// e_j = M_jJ dv_J / tau_max_j, target zero (M_JJ their block of the mass
// matrix). Rows sqrt(w) M_jJ / tau_max_j in the joints' columns, right-hand
// side zero. Columns: velocity indices (>= 6); tau_max [N.m] (> 0).
class InertialTorqueTask : public Task {
 public:
  InertialTorqueTask(const std::vector<int>& columns, const Vec& tau_max,
                     double weight)
      : Task(static_cast<int>(columns.size()), ROWS, weight,
             "inertial_torque"),
        columns_(columns), tau_max_(tau_max) {
    check_size(tau_max.size(), dim_, "torque limits");
    for (int i = 0; i < dim_; ++i)
      if (columns_[i] < 6 || !(tau_max_[i] > 0.0))
        throw ConfigError(
            "Expected joint velocity indices >= 6 and torque limits > 0, "
            "got " + std::to_string(columns_[i]) + " and " +
            str(tau_max_[i]));
  }
  // M_jJ / tau_max_j scaled by `scale` into J (dim x nv, zero elsewhere).
  void rows(const Tick& t, RRef J, double scale) const {
    const int nv = t.model_.nv;
    for (int c : columns_)
      if (c >= nv)
        throw ConfigError("Task '" + name_ + "' has joint column " +
                          std::to_string(c) + ", expected < nv = " +
                          std::to_string(nv));
    J.setZero();
    const auto& M = t.data_.M;
    for (int i = 0; i < dim_; ++i) {
      const double s = (1.0 / tau_max_[i]) * scale;
      for (int j = 0; j < dim_; ++j)
        J(i, columns_[j]) = M(columns_[i], columns_[j]) * s;
    }
  }
  void write(Tick& t, RRef J, VRef r) override {
    rows(t, J, std::sqrt(weight_));
    r.setZero();
  }
  RowMat jacobian(const Tick& t) const {
    RowMat J(dim_, t.model_.nv);
    rows(t, J, 1.0);
    return J;
  }
  std::vector<int> columns_;
  Vec tau_max_;
};

// A contact's wrench columns, counted from the first wrench column; the
// contact must be registered on a formulation.
inline int wrench_column(const Contact& c, const std::string& task) {
  if (c.wcol_ < 0)
    throw ConfigError("Task '" + task + "' acts on contact '" + c.name_ +
                      "', which is in no QP: add the contact first");
  return c.wcol_;
}

// ---------------------------------------------------------------------------
// Tasks on the contact wrenches: w |J x_w|^2, J (dim x the wrench columns).
class WrenchTask : public Task {
 public:
  WrenchTask(int dim, double weight, std::string name)
      : Task(dim, WRENCHES, weight, std::move(name)) {}
  virtual void wrench_jacobian(Tick& t, RRef J) = 0;
  // The wrench columns its Jacobian reaches (the end of its last contact's).
  virtual int columns_needed() const = 0;
  void add_objective(Tick& t, RRef H, VRef) override {
    check_columns(static_cast<int>(H.cols()));
    if (J_.rows() != dim_ || J_.cols() != H.cols()) J_.resize(dim_, H.cols());
    wrench_jacobian(t, J_);
    H.noalias() += weight_ * (J_.transpose() * J_);
  }
  RowMat jacobian(Tick& t, int cols) {
    check_columns(cols);
    RowMat J(dim_, cols);
    wrench_jacobian(t, J);
    return J;
  }
  void check_columns(int cols) const {
    const int need = columns_needed();
    if (cols < need)
      throw ConfigError("Task '" + name_ + "' needs " + std::to_string(need) +
                        " wrench columns, got " + std::to_string(cols) +
                        " (its contacts belong to another QP?)");
  }

 private:
  RowMat J_;
};

inline int total_dim(const Contacts& cs) {
  int d = 0;
  for (const auto& c : cs) d += c->dim_;
  return d;
}

// Least sum of squared corner forces: J = blockdiag(L_k^T B_k^T), with
// K_k = L_k L_k^T contact k's metric in its cone's frame and B_k the
// rotation of that frame (a sole: blockdiag(R_k, R_k); a point: R_s).
class WrenchRegularizationTask : public WrenchTask {
 public:
  WrenchRegularizationTask(Contacts contacts, std::vector<RowMat> metrics,
                           double weight)
      : WrenchTask(total_dim(contacts), weight, "wrench_regularization"),
        contacts_(std::move(contacts)), metrics_(std::move(metrics)) {
    if (metrics_.size() != contacts_.size())
      throw ConfigError("Expected one metric per contact, got " +
                        std::to_string(metrics_.size()) + " for " +
                        std::to_string(contacts_.size()) + " contacts");
    for (size_t k = 0; k < contacts_.size(); ++k) {
      const int d = contacts_[k]->dim_;
      if (metrics_[k].rows() != d || metrics_[k].cols() != d)
        throw ConfigError("Expected the metric of contact '" +
                          contacts_[k]->name_ + "' of shape (" +
                          std::to_string(d) + ", " + std::to_string(d) + ")");
      Eigen::LLT<Eigen::MatrixXd> llt(Eigen::MatrixXd(metrics_[k]));
      if (llt.info() != Eigen::Success)
        throw ConfigError("Expected a positive definite metric for contact '" +
                          contacts_[k]->name_ + "'");
      if (d == 6) {
        Mat6 m6 = metrics_[k];
        Eigen::LLT<Mat6> l6(m6);  // the sole's fixed-size factor
        Lt6_.push_back(l6.matrixL().transpose());
        Lt3_.push_back(Mat3::Zero());
      } else {
        Mat3 m3 = metrics_[k];
        Eigen::LLT<Mat3> l3(m3);
        Lt3_.push_back(l3.matrixL().transpose());
        Lt6_.push_back(Mat6::Zero());
      }
    }
  }
  int columns_needed() const override {
    int need = 0;
    for (const auto& c : contacts_)
      need = std::max(need, wrench_column(*c, name_) + c->dim_);
    return need;
  }
  void wrench_jacobian(Tick& t, RRef J) override {
    J.setZero();
    int o = 0;
    for (size_t k = 0; k < contacts_.size(); ++k) {
      const Contact& c = *contacts_[k];
      const int cw = wrench_column(c, name_);
      const Mat3 R = c.cone_rotation(t);
      if (c.dim_ == 6) {
        const Mat6& Lt = Lt6_[k];
        J.block<6, 3>(o, cw).noalias() = Lt.leftCols<3>() * R.transpose();
        J.block<6, 3>(o, cw + 3).noalias() = Lt.rightCols<3>() * R.transpose();
      } else {
        J.block<3, 3>(o, cw).noalias() = Lt3_[k] * R.transpose();
      }
      o += c.dim_;
    }
  }
  Contacts contacts_;
  std::vector<RowMat> metrics_;

 private:
  std::vector<Mat6, Eigen::aligned_allocator<Mat6>> Lt6_;
  std::vector<Mat3, Eigen::aligned_allocator<Mat3>> Lt3_;
};

// Share s of the normal (world z) force on the first of two contacts while
// both are added: J = [(1 - s) e_fz,first, -s e_fz,second] (one row).
class LoadShareTask : public WrenchTask {
 public:
  LoadShareTask(std::shared_ptr<Contact> first,
                std::shared_ptr<Contact> second, double weight)
      : WrenchTask(1, weight, "load_share"), first_(std::move(first)),
        second_(std::move(second)) {
    if (!first_ || !second_ || first_ == second_)
      throw ConfigError("Expected two different contacts for the load share");
  }
  bool engaged() const override {
    return active_ && has_share_ && first_->active_ && second_->active_;
  }
  int columns_needed() const override {
    return std::max(wrench_column(*first_, name_) + first_->dim_,
                    wrench_column(*second_, name_) + second_->dim_);
  }
  void wrench_jacobian(Tick&, RRef J) override {
    if (!has_share_)
      throw ConfigError(
          "Load share task needs a target: call set_target(share), got None");
    J.setZero();
    J(0, wrench_column(*first_, name_) + 2) = 1.0 - share_;
    J(0, wrench_column(*second_, name_) + 2) = -share_;
  }
  std::shared_ptr<Contact> first_, second_;
  double share_ = 0.0;
  bool has_share_ = false;
};

// A contact's force (or wrench) held near a target, world-aligned:
// w |x_c - x_t|^2 on its variables, while the contact is added.
class ContactForceTask : public WrenchTask {
 public:
  ContactForceTask(std::shared_ptr<Contact> contact, double weight)
      : WrenchTask(contact ? contact->dim_ : 0, weight, "contact_force"),
        contact_(std::move(contact)), target_(Vec::Zero(dim_)) {
    if (!contact_) throw ConfigError("Expected a contact for the force task");
    name_ = "contact_force_" + contact_->name_;
  }
  bool engaged() const override { return active_ && contact_->active_; }
  void wrench_jacobian(Tick&, RRef J) override {
    J.setZero();
    const int cw = wrench_column(*contact_, name_);
    for (int i = 0; i < dim_; ++i) J(i, cw + i) = 1.0;
  }
  int columns_needed() const override {
    return wrench_column(*contact_, name_) + dim_;
  }
  void add_objective(Tick&, RRef H, VRef g) override {
    check_columns(static_cast<int>(H.cols()));
    const int cw = wrench_column(*contact_, name_);
    H.diagonal().segment(cw, dim_).array() += weight_;
    g.segment(cw, dim_) -= weight_ * target_;
  }
  std::shared_ptr<Contact> contact_;
  Vec target_;
};

}  // namespace wbc
