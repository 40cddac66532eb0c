// The compiled core of wbc's task-space QP (wbc.control._assembly).
//
// Every built-in task and constraint of the QP is defined here, once, as a
// C++ object; the Python classes of wbc/control/tasks.py, constraints.py
// and contacts.py are thin subclasses of these objects (their targets,
// gains, weights and flags are the fields below, exposed as properties),
// in the manner of TSID's TaskBase / ConstraintBase. The formulation
// (Assembly) loops over the tasks and constraints registered on it, as
// TSID's InverseDynamicsFormulationAccForce loops over TaskBase::compute;
// a task or a constraint written in Python derives from the same bases
// (Task, Constraint) and is called by the same loop. The Tick owns the one
// Pinocchio data of a tick and exposes it to Python as read-only views.
//
// Header-only Pinocchio (the headers of the installed libpinocchio wheel, no
// link to its libraries): the model is rebuilt here from the Python model's
// joints, inertias, frames and armature (Tick::add_joint, Tick::add_frame).
//
// Variables x = [dv (nv), one wrench per contact (6 each: force and moment
// about the sole origin, world-aligned)]. Rows: each registered constraint
// owns a block of equality and inequality rows, in registration order.

#include <algorithm>
#include <cmath>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <pinocchio/multibody.hpp>
#include <pinocchio/algorithm/model.hpp>
#include <pinocchio/algorithm/compute-all-terms.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/center-of-mass.hpp>
#include <pinocchio/algorithm/centroidal.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/spatial.hpp>

#include <pybind11/pybind11.h>
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include "qp_check.hpp"

namespace pin = pinocchio;
namespace py = pybind11;

using Vec = Eigen::VectorXd;
using Vec3 = Eigen::Vector3d;
using Vec6 = Eigen::Matrix<double, 6, 1>;
using Mat3 = Eigen::Matrix3d;
using Mat4 = Eigen::Matrix4d;
using Mat6 = Eigen::Matrix<double, 6, 6>;
using RowMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic,
                             Eigen::RowMajor>;
using RowMap = Eigen::Map<RowMat, 0, Eigen::OuterStride<>>;
using VecMap = Eigen::Map<Vec>;
using RRef = Eigen::Ref<RowMat>;
using VRef = Eigen::Ref<Vec>;
using Mat6x = Eigen::Matrix<double, 6, Eigen::Dynamic>;
using Cone = Eigen::Matrix<double, 16, 6>;

namespace {

constexpr double BIG = 1e20;
constexpr pin::ReferenceFrame LWA = pin::LOCAL_WORLD_ALIGNED;

// Errors raised as wbc.exceptions.InvalidConfig / InvalidState.
struct ConfigError : std::runtime_error {
  using std::runtime_error::runtime_error;
};
struct StateError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

std::string str(double x) {
  std::ostringstream os;
  os << x;
  return os.str();
}

double gain(double value, const char* name) {
  if (!(std::isfinite(value) && value >= 0.0))
    throw ConfigError(std::string("Expected a finite ") + name +
                      " >= 0, got " + str(value));
  return value;
}

RowMap row_map(py::array_t<double> a) {
  if (a.ndim() == 2 && a.size() == 0)  // numpy gives empty arrays 0 strides
    return RowMap(a.mutable_data(), a.shape(0), a.shape(1),
                  Eigen::OuterStride<>(std::max<py::ssize_t>(a.shape(1), 1)));
  if (a.ndim() != 2 || a.strides(1) != sizeof(double) || !a.writeable())
    throw ConfigError(
        "Expected a writable 2-D float64 array with contiguous rows");
  return RowMap(a.mutable_data(), a.shape(0), a.shape(1),
                Eigen::OuterStride<>(a.strides(0) / sizeof(double)));
}

VecMap vec_map(py::array_t<double> a) {
  if (a.ndim() == 1 && a.size() == 0) return VecMap(a.mutable_data(), 0);
  if (a.ndim() != 1 || a.strides(0) != sizeof(double) || !a.writeable())
    throw ConfigError("Expected a writable contiguous 1-D float64 array");
  return VecMap(a.mutable_data(), a.shape(0));
}

// Writable numpy views of core memory, for the tasks and constraints
// written in Python (no copy: `base` keeps the owner alive).
py::array view(RRef m, py::handle base) {
  return py::array_t<double>(
      {m.rows(), m.cols()},
      {static_cast<py::ssize_t>(m.outerStride() * sizeof(double)),
       static_cast<py::ssize_t>(sizeof(double))},
      m.data(), base);
}
py::array view(VRef v, py::handle base) {
  return py::array_t<double>({v.size()}, {sizeof(double)}, v.data(), base);
}

void check_size(Eigen::Index got, Eigen::Index expected, const char* what) {
  if (got != expected)
    throw ConfigError(std::string("Expected ") + what + " of size " +
                      std::to_string(expected) + ", got " +
                      std::to_string(got));
}

}  // namespace

// ---------------------------------------------------------------------------
// The tick: the model, its one data and the measured state; frame terms are
// computed on first use in a tick and kept until the next update.
class Tick {
 public:
  explicit Tick(const Vec3& gravity) {
    model_.gravity.linear(gravity);
    model_.gravity.angular().setZero();
  }

  // Append a joint (after its parent): kind 0 free flyer, 1/2/3 revolute
  // about x/y/z, 4 revolute about `axis`; `placement` joint to parent
  // (4x4); the joint's whole inertia (mass [kg], COM lever [m], rotational
  // inertia about the COM [kg m^2]).
  int add_joint(int kind, int parent, const Mat4& placement, const Vec3& axis,
                double mass, const Vec3& lever, const Mat3& inertia,
                const std::string& name) {
    if (ready_) throw ConfigError("Expected joints before finalize()");
    if (parent < 0 || parent >= model_.njoints)
      throw ConfigError("Expected a parent joint already added, got " +
                        std::to_string(parent));
    pin::SE3 M(placement.topLeftCorner<3, 3>(),
               placement.topRightCorner<3, 1>());
    pin::JointIndex j;
    switch (kind) {
      case 0: j = model_.addJoint(parent, pin::JointModelFreeFlyer(), M, name); break;
      case 1: j = model_.addJoint(parent, pin::JointModelRX(), M, name); break;
      case 2: j = model_.addJoint(parent, pin::JointModelRY(), M, name); break;
      case 3: j = model_.addJoint(parent, pin::JointModelRZ(), M, name); break;
      case 4: j = model_.addJoint(parent, pin::JointModelRevoluteUnaligned(axis), M, name); break;
      default: throw ConfigError("Unknown joint kind " + std::to_string(kind));
    }
    model_.appendBodyToJoint(j, pin::Inertia(mass, lever, inertia),
                             pin::SE3::Identity());
    return static_cast<int>(j);
  }

  // Append a frame (in the Python model's order, so that ids agree).
  int add_frame(const std::string& name, int parent_joint, int parent_frame,
                const Mat4& placement, int type) {
    if (ready_) throw ConfigError("Expected frames before finalize()");
    pin::SE3 M(placement.topLeftCorner<3, 3>(),
               placement.topRightCorner<3, 1>());
    return static_cast<int>(model_.addFrame(
        pin::Frame(name, parent_joint, parent_frame, M,
                   static_cast<pin::FrameType>(type)),
        false));
  }

  void finalize(const Vec& armature) {
    check_size(armature.size(), model_.nv, "armature");
    model_.armature = armature;
    data_ = pin::Data(model_);
    const auto nf = static_cast<size_t>(model_.nframes);
    J_.assign(nf, Mat6x());
    nu_.assign(nf, Vec6::Zero());
    ac_.assign(nf, Vec6::Zero());
    s_place_.assign(nf, 0);
    s_jac_.assign(nf, 0);
    s_vel_.assign(nf, 0);
    s_acc_.assign(nf, 0);
    q_ = pin::neutral(model_);
    v_ = Vec::Zero(model_.nv);
    wrenches_ = Vec::Zero(0);
    ready_ = true;
  }

  // The tick's one Pinocchio pass: computeAllTerms (M, nle, Jacobians,
  // CoM and its Jacobian, centroidal map), the CoM bias acceleration.
  void update(const Eigen::Ref<const Vec>& q, const Eigen::Ref<const Vec>& v) {
    require_ready();
    if (q.size() != model_.nq || v.size() != model_.nv)
      throw StateError("Expected q of size " + std::to_string(model_.nq) +
                       " and v of size " + std::to_string(model_.nv) +
                       ", got " + std::to_string(q.size()) + " and " +
                       std::to_string(v.size()));
    if (!(std::isfinite(q.sum()) && std::isfinite(v.sum())))
      throw StateError("Expected finite q and v, got NaN or inf");
    q_ = q;
    v_ = v;
    pin::computeAllTerms(model_, data_, q_, v_);
    // the pass fills M's upper triangle; the rows read it whole
    data_.M.triangularView<Eigen::StrictlyLower>() =
        data_.M.transpose().triangularView<Eigen::StrictlyLower>();
    pin::centerOfMass(model_, data_, pin::ACCELERATION, false);
    ++stamp_;
    ++passes_;
  }

  const pin::SE3& placement(int fid) {
    check_frame(fid);
    if (s_place_[fid] != stamp_) {
      pin::updateFramePlacement(model_, data_, fid);
      s_place_[fid] = stamp_;
    }
    return data_.oMf[fid];
  }
  const Mat6x& jacobian(int fid) {
    placement(fid);
    if (s_jac_[fid] != stamp_) {
      if (J_[fid].cols() != model_.nv) J_[fid] = Mat6x::Zero(6, model_.nv);
      pin::getFrameJacobian(model_, data_, fid, LWA, J_[fid]);
      s_jac_[fid] = stamp_;
    }
    return J_[fid];
  }
  const Vec6& velocity(int fid) {
    placement(fid);
    if (s_vel_[fid] != stamp_) {
      nu_[fid] = pin::getFrameVelocity(model_, data_, fid, LWA).toVector();
      s_vel_[fid] = stamp_;
    }
    return nu_[fid];
  }
  const Vec6& acceleration(int fid) {
    placement(fid);
    if (s_acc_[fid] != stamp_) {
      ac_[fid] = pin::getFrameClassicalAcceleration(model_, data_, fid, LWA)
                     .toVector();
      s_acc_[fid] = stamp_;
    }
    return ac_[fid];
  }
  // dhg (and Ag, hg again, which the momentum task and Python read, so
  // that error, Jacobian and drift come from one pass): on first use
  void centroidal() {
    if (s_centroidal_ != stamp_) {
      pin::computeCentroidalMomentumTimeVariation(model_, data_);
      s_centroidal_ = stamp_;
    }
  }
  // q1 (-) q of the tick, in the tangent space. Shape (nv,).
  void difference(const Vec& q1, Vec& out) const {
    pin::difference(model_, q_, q1, out);
  }

  void require_ready() const {
    if (!ready_) throw ConfigError("Call finalize() first");
  }
  void check_frame(int fid) const {
    if (fid < 0 || fid >= model_.nframes)
      throw ConfigError("Expected a frame id in [0, " +
                        std::to_string(model_.nframes) + "), got " +
                        std::to_string(fid));
  }

  pin::Model model_;
  pin::Data data_;
  Vec q_, v_;
  Vec wrenches_;  // the wrench variables where wrench tasks evaluate their error
  unsigned long stamp_ = 1, passes_ = 0, s_centroidal_ = 0;
  bool ready_ = false;

 private:
  std::vector<Mat6x> J_;
  std::vector<Vec6> nu_, ac_;
  std::vector<unsigned long> s_place_, s_jac_, s_vel_, s_acc_;
};

// ---------------------------------------------------------------------------
// Tasks: a weighted least squares w |J dv + drift - ref|^2 on the
// accelerations (kind ROWS: the formulation stacks sqrt(w) J and
// sqrt(w) (ref - drift) into one matrix; kind JOINTS: the task adds its
// block to the accelerations' Hessian itself) or w |J x_w|^2 on the
// contact wrenches (kind WRENCHES).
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

// ---------------------------------------------------------------------------
// Contacts and constraints. A constraint owns n_eq equality and n_in
// inequality rows and writes all of them (and, if it wants, the boxes).
class Contact;
using Contacts = std::vector<std::shared_ptr<Contact>>;

class Constraint {
 public:
  explicit Constraint(std::string name) : name_(std::move(name)) {}
  virtual ~Constraint() = default;
  virtual int n_eq() const { return 0; }
  virtual int n_in() const { return 0; }
  virtual void fill(Tick& t, RRef A, VRef b, RRef C, VRef l, VRef u,
                    VRef lb, VRef ub) = 0;
  // The contacts of the formulation it is registered on (nullptr: none),
  // for the constraints written over every contact.
  virtual void attach(const Contacts*) {}
  std::string name_;
};

// A rigid contact of a frame: `dim` wrench variables (6: force and moment
// about the frame origin; 3: a force at the frame origin), world-aligned,
// in columns [column, column + dim) of x. Added: dim rows J dv + drift =
// -kd nu - kp e (e the error to the anchor) and its cone rows; removed:
// the same rows pin its variables to zero, the cone rows are freed.
class Contact : public Constraint {
 public:
  Contact(const std::string& name, int frame_id, int dim, double kp,
          double kd)
      : Constraint(name), frame_id_(frame_id), dim_(dim),
        kp_(gain(kp, "kp")), kd_(gain(kd, "kd")) {}
  int n_eq() const override { return dim_; }
  // -J^T of its variables in rows `first`..`first + count` of the
  // equation of motion (`rows`: those rows, every column of x).
  virtual void dynamics_columns(Tick& t, RRef rows, int first,
                                int count) const = 0;
  // tau -= J_j^T x_c (the joint rows of the equation of motion).
  virtual void subtract_torques(Tick& t, Vec& tau, const Vec& x) const = 0;
  // The rotation of the frame its cone and metric are written in.
  virtual Mat3 cone_rotation(Tick& t) const = 0;

  int frame_id_, dim_;
  double kp_, kd_;
  bool active_ = false;
  Mat3 anchor_R_ = Mat3::Identity();
  Vec3 anchor_p_ = Vec3::Zero();
  int column_ = -1;  // first column of its variables in x (set by Assembly)
  int wcol_ = -1;    // the same, counted from the first wrench column
};

// A rigid sole contact with its wrench cone (16 rows U [f; tau] <= 0 in the
// sole frame). Added: J dv + drift = -kd nu - kp e (e the pose error to the
// anchor) and the cone; removed: its wrench pinned to zero by the same 6
// rows, the cone rows freed.
class SoleContact : public Contact {
 public:
  SoleContact(const std::string& name, int frame_id, const Cone& cone,
              double kp, double kd)
      : Contact(name, frame_id, 6, kp, kd), cone_(cone) {}
  int n_in() const override { return 16; }
  void fill(Tick& t, RRef A, VRef b, RRef C, VRef l, VRef u, VRef,
            VRef) override {
    const int nv = t.model_.nv, col = column_;
    A.setZero();
    C.setZero();
    if (active_) {
      const pin::SE3& M = t.placement(frame_id_);
      const Mat3& R = M.rotation();
      Vec6 a = -kd_ * t.velocity(frame_id_) - t.acceleration(frame_id_);
      if (kp_ > 0.0) {
        a.head<3>() -= kp_ * (M.translation() - anchor_p_);
        a.tail<3>() -= kp_ * (R * pin::log3(Mat3(anchor_R_.transpose() * R)));
      }
      A.leftCols(nv) = t.jacobian(frame_id_);
      b = a;
      // world-aligned wrench -> sole frame: blockdiag(R^T, R^T)
      C.block(0, col, 16, 3).noalias() = cone_.leftCols<3>() * R.transpose();
      C.block(0, col + 3, 16, 3).noalias() =
          cone_.rightCols<3>() * R.transpose();
      l.setConstant(-BIG);
      u.setZero();
    } else {
      A.block(0, col, 6, 6).setIdentity();
      b.setZero();
      l.setConstant(-BIG);
      u.setConstant(BIG);
    }
  }
  void dynamics_columns(Tick& t, RRef rows, int first,
                        int count) const override {
    rows.block(0, column_, count, 6) =
        -t.jacobian(frame_id_).middleCols(first, count).transpose();
  }
  void subtract_torques(Tick& t, Vec& tau, const Vec& x) const override {
    const int nj = static_cast<int>(tau.size());
    tau.noalias() -=
        t.jacobian(frame_id_).rightCols(nj).transpose() * x.segment<6>(column_);
  }
  Mat3 cone_rotation(Tick& t) const override {
    return t.placement(frame_id_).rotation();
  }
  Cone cone_;
};

// A point contact: a 3-D force at the frame origin, inside a friction cone
// written in a fixed surface frame (rows U f_s <= 0, f_s = R_s^T f, R_s the
// surface's rotation to the world: its z the normal). Added: the point's
// acceleration J_p dv + drift = -kd v_p - kp (p - p_anchor) and the cone;
// removed: its force pinned to zero by the same 3 rows.
class PointContact : public Contact {
 public:
  PointContact(const std::string& name, int frame_id, const RowMat& cone,
               const Mat3& surface_rotation, double kp, double kd)
      : Contact(name, frame_id, 3, kp, kd), cone_(cone),
        surface_R_(surface_rotation) {
    if (cone.cols() != 3 || cone.rows() < 1)
      throw ConfigError("Expected a friction cone of shape (m, 3), got (" +
                        std::to_string(cone.rows()) + ", " +
                        std::to_string(cone.cols()) + ")");
  }
  int n_in() const override { return static_cast<int>(cone_.rows()); }
  void fill(Tick& t, RRef A, VRef b, RRef C, VRef l, VRef u, VRef,
            VRef) override {
    const int nv = t.model_.nv, col = column_;
    A.setZero();
    C.setZero();
    if (active_) {
      const pin::SE3& M = t.placement(frame_id_);
      Vec3 a = -kd_ * t.velocity(frame_id_).head<3>() -
               t.acceleration(frame_id_).head<3>();
      if (kp_ > 0.0) a -= kp_ * (M.translation() - anchor_p_);
      A.leftCols(nv) = t.jacobian(frame_id_).topRows<3>();
      b = a;
      C.block(0, col, cone_.rows(), 3).noalias() =
          cone_ * surface_R_.transpose();
      l.setConstant(-BIG);
      u.setZero();
    } else {
      A.block(0, col, 3, 3).setIdentity();
      b.setZero();
      l.setConstant(-BIG);
      u.setConstant(BIG);
    }
  }
  void dynamics_columns(Tick& t, RRef rows, int first,
                        int count) const override {
    rows.block(0, column_, count, 3) =
        -t.jacobian(frame_id_).topRows<3>().middleCols(first, count).transpose();
  }
  void subtract_torques(Tick& t, Vec& tau, const Vec& x) const override {
    const int nj = static_cast<int>(tau.size());
    tau.noalias() -= t.jacobian(frame_id_).topRows<3>().rightCols(nj).transpose() *
                     x.segment<3>(column_);
  }
  Mat3 cone_rotation(Tick&) const override { return surface_R_; }
  RowMat cone_;
  Mat3 surface_R_;
};

// -J^T blocks of the active contacts in rows of the dynamics (`dofs`:
// first velocity index, count).
void contact_columns(Tick& t, const Contacts* cs, RRef rows, int first,
                     int count) {
  if (!cs) return;
  for (const auto& c : *cs)
    if (c->active_) c->dynamics_columns(t, rows, first, count);
}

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

// A contact's wrench columns, counted from the first wrench column; the
// contact must be registered on a formulation.
int wrench_column(const Contact& c, const std::string& task) {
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

int total_dim(const Contacts& cs) {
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

// ---------------------------------------------------------------------------
// The formulation: the registered tasks and constraints, the QP's arrays
// (bound from Python), the loop that writes them.
class Assembly {
 public:
  explicit Assembly(std::shared_ptr<Tick> tick) : tick_(std::move(tick)) {
    tick_->require_ready();
    nv_ = tick_->model_.nv;
    columns();
    tau_ = Vec::Zero(nv_ - 6);
  }
  ~Assembly() {
    for (auto& c : contacts_) c->column_ = c->wcol_ = -1;
  }

  // A contact: its variables after the others' (x grows by its dim), its
  // rows after the other constraints'.
  void add_contact(py::object obj) {
    auto c = obj.cast<std::shared_ptr<Contact>>();
    if (c->column_ >= 0)
      throw ConfigError("Contact '" + c->name_ + "' already belongs to a QP");
    for (const auto& e : contacts_)
      if (e->name_ == c->name_)
        throw ConfigError("A contact named '" + c->name_ +
                          "' is already in the QP");
    if (c->dim_ != 3 && c->dim_ != 6)
      throw ConfigError("Expected a contact of 3 or 6 variables, got " +
                        std::to_string(c->dim_));
    contacts_.push_back(c);
    columns();
    try {
      insert_constraint(obj, c);
    } catch (...) {
      contacts_.pop_back();
      c->column_ = c->wcol_ = -1;
      columns();
      throw;
    }
  }
  void remove_contact(py::object obj) {
    auto c = obj.cast<std::shared_ptr<Contact>>();
    auto it = std::find(contacts_.begin(), contacts_.end(), c);
    if (it == contacts_.end())
      throw ConfigError("Contact '" + c->name_ + "' is not in the QP");
    contacts_.erase(it);
    c->column_ = c->wcol_ = -1;
    columns();
    erase_constraint(c);
  }

  void add_task(py::object obj) {
    auto t = obj.cast<std::shared_ptr<Task>>();
    for (const auto& e : tasks_)
      if (e.ptr == t)
        throw ConfigError("Task '" + t->name_ + "' is already in the QP");
    tasks_.push_back({t, obj});
    resize_rows();
  }
  void remove_task(py::object obj) {
    auto t = obj.cast<std::shared_ptr<Task>>();
    for (auto it = tasks_.begin(); it != tasks_.end(); ++it)
      if (it->ptr == t) {
        tasks_.erase(it);
        resize_rows();
        return;
      }
    throw ConfigError("Task '" + t->name_ + "' is not in the QP: expected one of " +
                      names(tasks_));
  }
  void add_constraint(py::object obj) {
    auto c = obj.cast<std::shared_ptr<Constraint>>();
    if (std::dynamic_pointer_cast<Contact>(c))
      throw ConfigError("Constraint '" + c->name_ +
                        "' is a contact: add it with add_contact");
    insert_constraint(obj, c);
  }
  void remove_constraint(py::object obj) {
    auto c = obj.cast<std::shared_ptr<Constraint>>();
    if (std::dynamic_pointer_cast<Contact>(c))
      throw ConfigError("Constraint '" + c->name_ +
                        "' is a contact: remove it with remove_contact");
    erase_constraint(c);
  }
  py::list contacts() const {
    py::list out;
    for (const auto& c : contacts_)
      for (const auto& e : constraints_)
        if (e.ptr == c) out.append(e.obj);
    return out;
  }
  py::list tasks() const {
    py::list out;
    for (const auto& e : tasks_) out.append(e.obj);
    return out;
  }
  py::list constraints() const {
    py::list out;
    for (const auto& e : constraints_) out.append(e.obj);
    return out;
  }
  // (first equality row, n_eq, first inequality row, n_in) of a constraint
  py::tuple rows_of(py::object obj) const {
    auto c = obj.cast<std::shared_ptr<Constraint>>();
    for (const auto& e : constraints_)
      if (e.ptr == c) return py::make_tuple(e.eq0, e.n_eq, e.in0, e.n_in);
    throw ConfigError("Constraint '" + c->name_ + "' is not in the QP");
  }
  py::tuple sizes() const { return py::make_tuple(n_, n_eq_, n_in_); }

  void bind(py::array_t<double> H, py::array_t<double> g, py::array_t<double> A,
            py::array_t<double> b, py::array_t<double> C, py::array_t<double> l,
            py::array_t<double> u, py::array_t<double> l_box,
            py::array_t<double> u_box) {
    RowMap mH = row_map(H), mA = row_map(A), mC = row_map(C);
    VecMap mg = vec_map(g), mb = vec_map(b), ml = vec_map(l), mu = vec_map(u),
           mlb = vec_map(l_box), mub = vec_map(u_box);
    if (mH.rows() != n_ || mH.cols() != n_ || mg.size() != n_ ||
        mA.rows() != n_eq_ || mA.cols() != n_ || mb.size() != n_eq_ ||
        mC.rows() != n_in_ || mC.cols() != n_ || ml.size() != n_in_ ||
        mu.size() != n_in_ || mlb.size() != n_ || mub.size() != n_)
      throw ConfigError("Expected a QpProblem of sizes (n, n_eq, n_in) = (" +
                        std::to_string(n_) + ", " + std::to_string(n_eq_) +
                        ", " + std::to_string(n_in_) + ")");
    new (&H_) RowMap(mH);
    new (&A_) RowMap(mA);
    new (&C_) RowMap(mC);
    new (&g_) VecMap(mg);
    new (&b_) VecMap(mb);
    new (&l_) VecMap(ml);
    new (&u_) VecMap(mu);
    new (&lb_) VecMap(mlb);
    new (&ub_) VecMap(mub);
    keep_ = py::make_tuple(H, g, A, b, C, l, u, l_box, u_box);
    bound_ = true;
  }

  // Write the QP: the stacked rows of the ROWS tasks (one J^T J product),
  // the blocks of the others, every constraint's rows and the boxes.
  // Returns whether g and every bound are finite (a NaN target shows
  // there; the matrices come from the checked state).
  bool assemble() {
    if (!bound_) throw ConfigError("Call bind() before assemble()");
    Tick& t = *tick_;
    int k = 0;
    for (auto& e : tasks_) {
      Task& task = *e.ptr;
      if (task.kind_ != ROWS || !task.engaged()) continue;
      const int m = task.dim_;
      task.write(t, Jt_.middleRows(k, m), rt_.segment(k, m));
      k += m;
    }
    H_.setZero();
    g_.setZero();
    auto Hv = H_.topLeftCorner(nv_, nv_);
    Hv.noalias() = Jt_.topRows(k).transpose() * Jt_.topRows(k);
    g_.head(nv_).noalias() = -(Jt_.topRows(k).transpose() * rt_.head(k));
    const int nw = n_ - nv_;
    for (auto& e : tasks_) {
      Task& task = *e.ptr;
      if (task.kind_ == ROWS || !task.engaged()) continue;
      if (task.kind_ == JOINTS)
        task.add_objective(t, Hv, g_.head(nv_));
      else
        task.add_objective(t, H_.bottomRightCorner(nw, nw), g_.tail(nw));
    }
    lb_.setConstant(-BIG);
    ub_.setConstant(BIG);
    for (auto& e : constraints_)
      e.ptr->fill(t, A_.middleRows(e.eq0, e.n_eq), b_.segment(e.eq0, e.n_eq),
                  C_.middleRows(e.in0, e.n_in), l_.segment(e.in0, e.n_in),
                  u_.segment(e.in0, e.n_in), lb_, ub_);
    return wbc_qp::finite(g_, b_, l_, u_, lb_, ub_);
  }

  // Largest violation of the bound problem's rows by x, in the rows' own
  // units (|A x - b|, the excess of C x over [l, u] and of x over the
  // boxes); keeps the torques of x for torques():
  // tau = M_j dv + h_j - sum J_j^T w (the joint rows of the dynamics).
  double violation(const Eigen::Ref<const Vec>& x) {
    if (!bound_) throw ConfigError("Call bind() first");
    check_size(x.size(), n_, "x");
    // x and the rows live in numpy memory: Eigen's kernels peel by
    // address, so sums over them could differ in the last bits between
    // processes; the torques go to the plant, so they are computed from
    // Eigen's own (aligned) copies: the same in every process
    x_ = x;
    const Tick& t = *tick_;
    const int nj = nv_ - 6;
    tau_.noalias() = t.data_.M.bottomRows(nj) * x_.head(nv_);
    tau_ += t.data_.nle.tail(nj);
    for (const auto& c : contacts_)
      if (c->active_) c->subtract_torques(*tick_, tau_, x_);
    return wbc_qp::violation(A_, b_, C_, l_, u_, lb_, ub_, x_).worst;
  }
  void torques(py::array_t<double> out) const {
    VecMap o = vec_map(out);
    check_size(o.size(), nv_ - 6, "torques");
    o = tau_;
  }

  std::shared_ptr<Tick> tick_;
  Contacts contacts_;

  // For Python's garbage collector: the registered objects (a task written
  // in Python may refer back to the QP that holds this formulation).
  int traverse(visitproc visit, void* arg) const {
    for (const auto& e : tasks_) Py_VISIT(e.obj.ptr());
    for (const auto& e : constraints_) Py_VISIT(e.obj.ptr());
    return 0;
  }
  void clear() {
    tasks_.clear();
    for (auto& e : constraints_) e.ptr->attach(nullptr);
    constraints_.clear();
    resize_rows();
    offsets();
  }

 private:
  template <class P>
  struct Entry {
    std::shared_ptr<P> ptr;
    py::object obj;
  };
  struct CEntry {
    std::shared_ptr<Constraint> ptr;
    py::object obj;
    int n_eq, n_in, eq0, in0;
  };
  template <class V>
  static std::string names(const V& v) {
    std::string s = "[";
    for (size_t i = 0; i < v.size(); ++i)
      s += (i ? ", '" : "'") + v[i].ptr->name_ + "'";
    return s + "]";
  }
  void insert_constraint(py::object obj, std::shared_ptr<Constraint> c) {
    for (const auto& e : constraints_)
      if (e.ptr == c)
        throw ConfigError("Constraint '" + c->name_ + "' is already in the QP");
    const int m_eq = c->n_eq(), m_in = c->n_in();
    if (m_eq < 0 || m_in < 0)
      throw ConfigError("Constraint '" + c->name_ + "' has negative row counts");
    constraints_.push_back({c, obj, m_eq, m_in, 0, 0});
    c->attach(&contacts_);
    offsets();
  }
  void erase_constraint(const std::shared_ptr<Constraint>& c) {
    for (auto it = constraints_.begin(); it != constraints_.end(); ++it)
      if (it->ptr == c) {
        c->attach(nullptr);
        constraints_.erase(it);
        offsets();
        return;
      }
    throw ConfigError("Constraint '" + c->name_ +
                      "' is not in the QP: expected one of " +
                      names(constraints_));
  }
  // The contacts' columns in registration order, and the size of x.
  void columns() {
    int col = nv_;
    for (auto& c : contacts_) {
      c->column_ = col;
      c->wcol_ = col - nv_;
      col += c->dim_;
    }
    n_ = col;
    x_ = Vec::Zero(n_);
    bound_ = false;
  }
  void resize_rows() {
    int m = 0;
    for (const auto& e : tasks_)
      if (e.ptr->kind_ == ROWS) m += e.ptr->dim_;
    Jt_ = RowMat::Zero(m, nv_);
    rt_ = Vec::Zero(m);
  }
  void offsets() {
    n_eq_ = n_in_ = 0;
    for (auto& e : constraints_) {
      e.eq0 = n_eq_;
      e.in0 = n_in_;
      n_eq_ += e.n_eq;
      n_in_ += e.n_in;
    }
    bound_ = false;  // the arrays must be reallocated and bound again
  }

  std::vector<Entry<Task>> tasks_;
  std::vector<CEntry> constraints_;
  int nv_ = 0, n_ = 0, n_eq_ = 0, n_in_ = 0;
  bool bound_ = false;
  RowMat Jt_;
  Vec rt_, x_, tau_;
  RowMap H_{nullptr, 0, 0, Eigen::OuterStride<>(1)};
  RowMap A_{nullptr, 0, 0, Eigen::OuterStride<>(1)};
  RowMap C_{nullptr, 0, 0, Eigen::OuterStride<>(1)};
  VecMap g_{nullptr, 0}, b_{nullptr, 0}, l_{nullptr, 0}, u_{nullptr, 0},
      lb_{nullptr, 0}, ub_{nullptr, 0};
  py::object keep_;
};

// ---------------------------------------------------------------------------
// Tasks and constraints written in Python: the loop calls their methods
// with writable views of the rows they own.
class PyTask : public Task {
 public:
  using Task::Task;
  bool engaged() const override {
    PYBIND11_OVERRIDE(bool, Task, engaged, );
  }
  void write(Tick& t, RRef J, VRef r) override {
    py::function f = py::get_override(static_cast<const Task*>(this), "write");
    if (!f) return Task::write(t, J, r);
    py::object tick = py::cast(&t, py::return_value_policy::reference);
    f(tick, view(J, tick), view(r, tick));
  }
  void add_objective(Tick& t, RRef H, VRef g) override {
    py::function f =
        py::get_override(static_cast<const Task*>(this), "add_objective");
    if (!f) return Task::add_objective(t, H, g);
    py::object tick = py::cast(&t, py::return_value_policy::reference);
    f(tick, view(H, tick), view(g, tick));
  }
};

class PyConstraint : public Constraint {
 public:
  using Constraint::Constraint;
  int n_eq() const override { PYBIND11_OVERRIDE(int, Constraint, n_eq, ); }
  int n_in() const override { PYBIND11_OVERRIDE(int, Constraint, n_in, ); }
  void fill(Tick& t, RRef A, VRef b, RRef C, VRef l, VRef u, VRef lb,
            VRef ub) override {
    py::function f =
        py::get_override(static_cast<const Constraint*>(this), "fill");
    if (!f)
      throw ConfigError("Constraint '" + name_ + "' defines no fill()");
    py::object tick = py::cast(&t, py::return_value_policy::reference);
    f(tick, view(A, tick), view(b, tick), view(C, tick), view(l, tick),
      view(u, tick), view(lb, tick), view(ub, tick));
  }
};

namespace {

void set_wbc_error(const char* cls, const char* what) {
  py::object exc = py::module_::import("wbc.exceptions").attr(cls);
  PyErr_SetString(exc.ptr(), what);
}

template <class T>
py::object ref(T& x, py::handle owner) {
  return py::cast(x, py::return_value_policy::reference_internal, owner);
}

}  // namespace

void bind_proxqp(py::module_& m);  // src/proxqp.cpp
void bind_daqp(py::module_& m);    // src/daqp_solver.cpp
void bind_qp_check(py::module_& m);  // src/qp_check.cpp
void bind_estimator(py::module_& m);  // src/estimator.cpp

PYBIND11_MODULE(_assembly, m) {
  m.doc() = "The compiled core of wbc's task-space QP (see src/assembly.cpp)";
  m.attr("PINOCCHIO_VERSION") = PINOCCHIO_VERSION;
  m.attr("ROWS") = static_cast<int>(ROWS);
  m.attr("JOINTS") = static_cast<int>(JOINTS);
  m.attr("WRENCHES") = static_cast<int>(WRENCHES);
  bind_proxqp(m);
  bind_daqp(m);
  bind_qp_check(m);
  bind_estimator(m);
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const ConfigError& e) {
      set_wbc_error("InvalidConfig", e.what());
    } catch (const StateError& e) {
      set_wbc_error("InvalidState", e.what());
    }
  });

  py::class_<Tick, std::shared_ptr<Tick>>(m, "Tick")
      .def(py::init<const Vec3&>(), py::arg("gravity"))
      .def("add_joint", &Tick::add_joint)
      .def("add_frame", &Tick::add_frame)
      .def("finalize", &Tick::finalize)
      .def("update", &Tick::update, py::arg("q"), py::arg("v"))
      .def_property_readonly("nq", [](const Tick& t) { return t.model_.nq; })
      .def_property_readonly("nv", [](const Tick& t) { return t.model_.nv; })
      .def_property_readonly("nframes",
                             [](const Tick& t) { return t.model_.nframes; })
      .def_property_readonly("passes", [](const Tick& t) { return t.passes_; })
      .def_property_readonly("q", [](py::object s) {
        return ref(static_cast<const Vec&>(s.cast<Tick&>().q_), s); })
      .def_property_readonly("v", [](py::object s) {
        return ref(static_cast<const Vec&>(s.cast<Tick&>().v_), s); })
      .def_property_readonly("M", [](py::object s) {
        return ref(static_cast<const Eigen::MatrixXd&>(s.cast<Tick&>().data_.M), s); })
      .def_property_readonly("nle", [](py::object s) {
        return ref(static_cast<const Vec&>(s.cast<Tick&>().data_.nle), s); })
      .def_property_readonly("com", [](py::object s) {
        return ref(static_cast<const Vec3&>(s.cast<Tick&>().data_.com[0]), s); })
      .def_property_readonly("vcom", [](py::object s) {
        return ref(static_cast<const Vec3&>(s.cast<Tick&>().data_.vcom[0]), s); })
      .def_property_readonly("acom", [](py::object s) {
        return ref(static_cast<const Vec3&>(s.cast<Tick&>().data_.acom[0]), s); })
      .def_property_readonly("Jcom", [](py::object s) {
        return ref(static_cast<const pin::Data::Matrix3x&>(s.cast<Tick&>().data_.Jcom), s); })
      .def_property_readonly("Ag", [](py::object s) {
        Tick& t = s.cast<Tick&>();
        t.centroidal();
        return ref(static_cast<const pin::Data::Matrix6x&>(t.data_.Ag), s); })
      .def_property_readonly("hg", [](py::object s) {
        Tick& t = s.cast<Tick&>();
        t.centroidal();
        return ref(static_cast<const Vec6&>(t.data_.hg.toVector()), s); })
      .def_property_readonly("dhg", [](py::object s) {
        Tick& t = s.cast<Tick&>();
        t.centroidal();
        return ref(static_cast<const Vec6&>(t.data_.dhg.toVector()), s); })
      .def_property(
          "wrenches",
          [](const Tick& t) { return t.wrenches_; },
          [](Tick& t, py::array_t<double, py::array::c_style | py::array::forcecast> w) {
            t.wrenches_ = Eigen::Map<const Vec>(w.data(), w.size());
          },
          "The wrench variables (flat, in the contacts' column order) where "
          "the wrench tasks' compute_error evaluates")
      .def("frame_rotation", [](py::object s, int fid) {
        return ref(static_cast<const Mat3&>(s.cast<Tick&>().placement(fid).rotation()), s); })
      .def("frame_translation", [](py::object s, int fid) {
        return ref(static_cast<const Vec3&>(s.cast<Tick&>().placement(fid).translation()), s); })
      .def("frame_placement", [](Tick& t, int fid) {
        return Mat4(t.placement(fid).toHomogeneousMatrix()); })
      .def("frame_jacobian", [](py::object s, int fid) {
        return ref(s.cast<Tick&>().jacobian(fid), s); })
      .def("frame_velocity", [](py::object s, int fid) {
        return ref(s.cast<Tick&>().velocity(fid), s); })
      .def("frame_acceleration", [](py::object s, int fid) {
        return ref(s.cast<Tick&>().acceleration(fid), s); })
      .def("difference", [](const Tick& t, const Vec& q1) {
        check_size(q1.size(), t.model_.nq, "configuration");
        Vec out(t.model_.nv);
        t.difference(q1, out);
        return out; });

  py::class_<Task, PyTask, std::shared_ptr<Task>>(m, "Task")
      .def(py::init<int, int, double, std::string>(), py::arg("dim"),
           py::arg("kind"), py::arg("weight"), py::arg("name"))
      .def_property_readonly("dim", [](const Task& t) { return t.dim_; })
      .def_property_readonly("kind", [](const Task& t) { return t.kind_; })
      .def_property_readonly("name", [](const Task& t) { return t.name_; })
      .def_property("weight", [](const Task& t) { return t.weight_; },
                    [](Task& t, double w) { t.weight_ = gain(w, "task weight"); })
      .def_property("active", [](const Task& t) { return t.active_; },
                    [](Task& t, bool a) { t.active_ = a; })
      .def("engaged", &Task::engaged)
      .def("write", [](Task& t, Tick& tick, RRef J, VRef r) { t.write(tick, J, r); })
      .def("add_objective", [](Task& t, Tick& tick, RRef H, VRef g) {
        t.add_objective(tick, H, g); });

  py::class_<MotionTask, Task, std::shared_ptr<MotionTask>>(m, "MotionTask")
      .def_property("kp", [](const MotionTask& t) { return t.kp_; },
                    [](MotionTask& t, double k) { t.kp_ = gain(k, "kp"); })
      .def_property("kd", [](const MotionTask& t) { return t.kd_; },
                    [](MotionTask& t, double k) { t.kd_ = gain(k, "kd"); })
      .def("compute_error", &MotionTask::error_of)
      .def("compute_jacobian", &MotionTask::jacobian)
      .def("compute_drift", &MotionTask::drift)
      .def("compute_reference", &MotionTask::reference);

  py::class_<ComTask, MotionTask, std::shared_ptr<ComTask>>(m, "ComTask")
      .def(py::init<double, double, double>(), py::arg("kp"), py::arg("kd"),
           py::arg("weight"))
      .def_property_readonly("position", [](const ComTask& t) -> py::object {
        if (!t.has_target_) return py::none();
        return py::cast(t.position_); })
      .def_property_readonly("velocity", [](const ComTask& t) { return t.velocity_; })
      .def_property_readonly("acceleration", [](const ComTask& t) { return t.acceleration_; })
      .def("_set_target", [](ComTask& t, const Vec3& p, const Vec3& v, const Vec3& a) {
        t.position_ = p; t.velocity_ = v; t.acceleration_ = a; t.has_target_ = true; })
      .def("clear_target", [](ComTask& t) { t.has_target_ = false; });

  py::class_<FrameTask, MotionTask, std::shared_ptr<FrameTask>>(m, "FrameTask")
      .def(py::init<int, const std::vector<int>&, double, double, double,
                    const std::string&, bool>(),
           py::arg("frame_id"), py::arg("mask"), py::arg("kp"), py::arg("kd"),
           py::arg("weight"), py::arg("name"), py::arg("needs_target"))
      .def_property_readonly("frame_id", [](const FrameTask& t) { return t.frame_id_; })
      .def_property_readonly("mask", [](const FrameTask& t) { return t.rows_; })
      .def_property(
          "orientation_weight",
          [](const FrameTask& t) { return t.orientation_weight(); },
          [](FrameTask& t, double w) {
            t.orientation_weight_ = gain(w, "orientation weight"); },
          "Weight of the rotation rows (default: the task's weight)")
      .def_property_readonly("has_target", [](const FrameTask& t) { return t.has_target_; })
      .def_property_readonly("rotation", [](const FrameTask& t) { return t.rotation_; })
      .def_property_readonly("translation", [](const FrameTask& t) { return t.translation_; })
      .def_property_readonly("velocity", [](const FrameTask& t) { return t.velocity_; })
      .def_property_readonly("acceleration", [](const FrameTask& t) { return t.acceleration_; })
      .def("_set_target", [](FrameTask& t, const Mat3& R, const Vec3& p,
                             const Vec6& v, const Vec6& a) {
        t.rotation_ = R; t.translation_ = p; t.velocity_ = v; t.acceleration_ = a;
        t.has_target_ = true; })
      .def("clear_target", [](FrameTask& t) { t.has_target_ = false; });

  py::class_<AngularMomentumTask, MotionTask, std::shared_ptr<AngularMomentumTask>>(
      m, "AngularMomentumTask")
      .def(py::init<double, double>(), py::arg("kd"), py::arg("weight"))
      .def_property_readonly("momentum", [](const AngularMomentumTask& t) { return t.momentum_; })
      .def("_set_target", [](AngularMomentumTask& t, const Vec3& k) { t.momentum_ = k; });

  py::class_<PostureTask, MotionTask, std::shared_ptr<PostureTask>>(m, "PostureTask")
      .def(py::init<const Tick&, const Vec&, double, double, double>(),
           py::arg("tick"), py::arg("q_target"), py::arg("kp"), py::arg("kd"),
           py::arg("weight"))
      .def_property_readonly("q_target", [](const PostureTask& t) { return t.q_target_; })
      .def("_set_target", [](PostureTask& t, const Vec& q) {
        t.set_target(q, static_cast<int>(t.q_target_.size())); });

  py::class_<WrenchTask, Task, std::shared_ptr<WrenchTask>>(m, "WrenchTask")
      .def("compute_jacobian", [](WrenchTask& t, Tick& tick, int columns) {
        if (columns < 0) throw ConfigError("Expected columns >= 0");
        return t.jacobian(tick, columns); },
        py::arg("tick"), py::arg("columns"))
      .def("compute_error", [](WrenchTask& t, Tick& tick) {
        RowMat J = t.jacobian(tick, static_cast<int>(tick.wrenches_.size()));
        return Vec(J * tick.wrenches_); });

  py::class_<WrenchRegularizationTask, WrenchTask,
             std::shared_ptr<WrenchRegularizationTask>>(m, "WrenchRegularizationTask")
      .def(py::init<Contacts, std::vector<RowMat>, double>(), py::arg("contacts"),
           py::arg("metrics"), py::arg("weight"))
      .def_property_readonly("contacts", [](const WrenchRegularizationTask& t) {
        return t.contacts_; })
      .def_property_readonly("metrics", [](const WrenchRegularizationTask& t) {
        return t.metrics_; });

  py::class_<LoadShareTask, WrenchTask, std::shared_ptr<LoadShareTask>>(m, "LoadShareTask")
      .def(py::init<std::shared_ptr<Contact>, std::shared_ptr<Contact>, double>(),
           py::arg("first"), py::arg("second"), py::arg("weight"))
      .def_property_readonly("first", [](const LoadShareTask& t) { return t.first_; })
      .def_property_readonly("second", [](const LoadShareTask& t) { return t.second_; })
      .def_property_readonly("share", [](const LoadShareTask& t) -> py::object {
        if (!t.has_share_) return py::none();
        return py::float_(t.share_); })
      .def("_set_target", [](LoadShareTask& t, double s) {
        if (!(s >= 0.0 && s <= 1.0))
          throw ConfigError("Expected a load share in [0, 1], got " + str(s));
        t.share_ = s; t.has_share_ = true; })
      .def("clear_target", [](LoadShareTask& t) { t.has_share_ = false; });

  py::class_<ContactForceTask, WrenchTask, std::shared_ptr<ContactForceTask>>(
      m, "ContactForceTask")
      .def(py::init<std::shared_ptr<Contact>, double>(), py::arg("contact"),
           py::arg("weight"))
      .def_property_readonly("contact", [](const ContactForceTask& t) { return t.contact_; })
      .def_property_readonly("target", [](const ContactForceTask& t) { return t.target_; })
      .def("_set_target", [](ContactForceTask& t, const Vec& f) {
        check_size(f.size(), t.dim_, "contact force target");
        t.target_ = f; });

  py::class_<Constraint, PyConstraint, std::shared_ptr<Constraint>>(m, "Constraint")
      .def(py::init<std::string>(), py::arg("name"))
      .def_property_readonly("name", [](const Constraint& c) { return c.name_; })
      .def("n_eq", &Constraint::n_eq)
      .def("n_in", &Constraint::n_in);

  py::class_<Contact, Constraint, std::shared_ptr<Contact>>(m, "Contact")
      .def_property_readonly("frame_id", [](const Contact& c) { return c.frame_id_; })
      .def_property_readonly("dim", [](const Contact& c) { return c.dim_; })
      .def_property_readonly("column", [](const Contact& c) { return c.column_; })
      .def_property("kp", [](const Contact& c) { return c.kp_; },
                    [](Contact& c, double k) { c.kp_ = gain(k, "kp"); })
      .def_property("kd", [](const Contact& c) { return c.kd_; },
                    [](Contact& c, double k) { c.kd_ = gain(k, "kd"); })
      .def_property_readonly("active", [](const Contact& c) { return c.active_; })
      .def_property_readonly("anchor_rotation", [](const Contact& c) { return c.anchor_R_; })
      .def_property_readonly("anchor_translation", [](const Contact& c) { return c.anchor_p_; })
      .def("_add", [](Contact& c, const Mat3& R, const Vec3& p) {
        c.anchor_R_ = R; c.anchor_p_ = p; c.active_ = true; })
      .def("remove", [](Contact& c) { c.active_ = false; });

  py::class_<SoleContact, Contact, std::shared_ptr<SoleContact>>(m, "SoleContact")
      .def(py::init<const std::string&, int, const Cone&, double, double>(),
           py::arg("name"), py::arg("frame_id"), py::arg("wrench_cone"),
           py::arg("kp"), py::arg("kd"))
      .def_property_readonly("wrench_cone", [](const SoleContact& c) { return c.cone_; });

  py::class_<PointContact, Contact, std::shared_ptr<PointContact>>(m, "PointContact")
      .def(py::init<const std::string&, int, const RowMat&, const Mat3&, double,
                    double>(),
           py::arg("name"), py::arg("frame_id"), py::arg("friction_cone"),
           py::arg("surface_rotation"), py::arg("kp"), py::arg("kd"))
      .def_property_readonly("friction_cone", [](const PointContact& c) { return c.cone_; })
      .def_property_readonly("surface_rotation", [](const PointContact& c) {
        return c.surface_R_; });

  py::class_<FloatingBaseDynamics, Constraint, std::shared_ptr<FloatingBaseDynamics>>(
      m, "FloatingBaseDynamics")
      .def(py::init<>());
  py::class_<TorqueLimits, Constraint, std::shared_ptr<TorqueLimits>>(m, "TorqueLimits")
      .def(py::init<const Vec&>(), py::arg("tau_max"))
      .def_property_readonly("tau_max", [](const TorqueLimits& c) { return c.tau_max_; });
  py::class_<JointLimits, Constraint, std::shared_ptr<JointLimits>>(m, "JointLimits")
      .def(py::init<const Vec&, const Vec&, const Vec&, double, double>(),
           py::arg("q_min"), py::arg("q_max"), py::arg("v_max"),
           py::arg("position_horizon"), py::arg("velocity_horizon"))
      .def_property_readonly("q_min", [](const JointLimits& c) { return c.q_lo_; })
      .def_property_readonly("q_max", [](const JointLimits& c) { return c.q_hi_; })
      .def_property_readonly("v_max", [](const JointLimits& c) { return c.v_max_; })
      .def_property_readonly("position_horizon", [](const JointLimits& c) { return c.Tp_; })
      .def_property_readonly("velocity_horizon", [](const JointLimits& c) { return c.Tv_; });

  py::class_<Assembly>(m, "Assembly", py::custom_type_setup([](PyHeapTypeObject* heap) {
    auto* type = &heap->ht_type;
    type->tp_flags |= Py_TPFLAGS_HAVE_GC;
    type->tp_traverse = [](PyObject* self, visitproc visit, void* arg) {
      Py_VISIT(Py_TYPE(self));
      if (py::detail::is_holder_constructed(self))
        return py::cast<const Assembly&>(py::handle(self)).traverse(visit, arg);
      return 0;
    };
    type->tp_clear = [](PyObject* self) {
      if (py::detail::is_holder_constructed(self))
        py::cast<Assembly&>(py::handle(self)).clear();
      return 0;
    };
  }))
      .def(py::init<std::shared_ptr<Tick>>(), py::arg("tick"))
      .def("add_contact", &Assembly::add_contact)
      .def("remove_contact", &Assembly::remove_contact)
      .def("contacts", &Assembly::contacts)
      .def("add_task", &Assembly::add_task)
      .def("remove_task", &Assembly::remove_task)
      .def("add_constraint", &Assembly::add_constraint)
      .def("remove_constraint", &Assembly::remove_constraint)
      .def("tasks", &Assembly::tasks)
      .def("constraints", &Assembly::constraints)
      .def("rows_of", &Assembly::rows_of)
      .def("sizes", &Assembly::sizes)
      .def("bind", &Assembly::bind)
      .def("assemble", &Assembly::assemble)
      .def("violation", &Assembly::violation)
      .def("torques", &Assembly::torques);
}
