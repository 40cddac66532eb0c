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
    wrenches_ = RowMat::Zero(2, 6);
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
  RowMat wrenches_;  // (2, 6): where wrench tasks evaluate their error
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
class Constraint {
 public:
  explicit Constraint(std::string name) : name_(std::move(name)) {}
  virtual ~Constraint() = default;
  virtual int n_eq() const { return 0; }
  virtual int n_in() const { return 0; }
  virtual void fill(Tick& t, RRef A, VRef b, RRef C, VRef l, VRef u,
                    VRef lb, VRef ub) = 0;
  std::string name_;
};

// A rigid sole contact with its wrench cone (16 rows U [f; tau] <= 0 in the
// sole frame). Added: J dv + drift = -kd nu - kp e (e the pose error to the
// anchor) and the cone; removed: its wrench pinned to zero by the same 6
// rows, the cone rows freed.
class SoleContact : public Constraint {
 public:
  SoleContact(const std::string& name, int frame_id, const Cone& cone,
              double kp, double kd)
      : Constraint(name), frame_id_(frame_id), cone_(cone),
        kp_(gain(kp, "kp")), kd_(gain(kd, "kd")) {}
  int n_eq() const override { return 6; }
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
  int frame_id_;
  Cone cone_;
  double kp_, kd_;
  bool active_ = false;
  Mat3 anchor_R_ = Mat3::Identity();
  Vec3 anchor_p_ = Vec3::Zero();
  int column_ = -1;  // first column of its wrench in x (set by Assembly)
};

using Contacts = std::vector<std::shared_ptr<SoleContact>>;

// -J^T blocks of the active contacts in rows of the dynamics (`dofs`:
// first velocity index, count).
void contact_columns(Tick& t, const Contacts& cs, RRef rows, int first,
                     int count) {
  for (const auto& c : cs)
    if (c->active_)
      rows.block(0, c->column_, count, 6) =
          -t.jacobian(c->frame_id_).middleCols(first, count).transpose();
}

// M_b dv - sum J_b^T w = -h_b (6 equalities).
class FloatingBaseDynamics : public Constraint {
 public:
  explicit FloatingBaseDynamics(Contacts contacts)
      : Constraint("floating_base_dynamics"), contacts_(std::move(contacts)) {}
  int n_eq() const override { return 6; }
  void fill(Tick& t, RRef A, VRef b, RRef, VRef, VRef, VRef, VRef) override {
    A.setZero();
    A.leftCols(t.model_.nv) = t.data_.M.topRows<6>();
    contact_columns(t, contacts_, A, 0, 6);
    b = -t.data_.nle.head<6>();
  }
  Contacts contacts_;
};

// |M_j dv + h_j - sum J_j^T w| <= tau_max (nv - 6 inequalities).
class TorqueLimits : public Constraint {
 public:
  TorqueLimits(Contacts contacts, const Vec& tau_max)
      : Constraint("torque_limits"), contacts_(std::move(contacts)),
        tau_max_(tau_max) {}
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
  Contacts contacts_;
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

// ---------------------------------------------------------------------------
// Tasks on the contact wrenches: w |J x_w|^2, J (dim x 6 per contact).
class WrenchTask : public Task {
 public:
  WrenchTask(int dim, double weight, std::string name)
      : Task(dim, WRENCHES, weight, std::move(name)) {}
  virtual void wrench_jacobian(Tick& t, RRef J) = 0;
  void add_objective(Tick& t, RRef H, VRef) override {
    if (J_.rows() != dim_ || J_.cols() != H.cols()) J_.resize(dim_, H.cols());
    wrench_jacobian(t, J_);
    H.noalias() += weight_ * (J_.transpose() * J_);
  }
  RowMat jacobian(Tick& t, int cols) {
    RowMat J(dim_, cols);
    wrench_jacobian(t, J);
    return J;
  }

 private:
  RowMat J_;
};

// Least sum of squared corner forces: J = blockdiag(L^T B_k^T), with
// K = L L^T the corner-force metric in the sole frame and B_k =
// blockdiag(R_k, R_k) the rotation of contact k's sole.
class WrenchRegularizationTask : public WrenchTask {
 public:
  WrenchRegularizationTask(Contacts contacts, const Mat6& metric,
                           double weight)
      : WrenchTask(6 * static_cast<int>(contacts.size()), weight,
                   "wrench_regularization"),
        contacts_(std::move(contacts)), metric_(metric) {
    Eigen::LLT<Mat6> llt(metric);
    if (llt.info() != Eigen::Success)
      throw ConfigError("Expected a positive definite corner-force metric");
    Lt_ = llt.matrixL().transpose();
  }
  void wrench_jacobian(Tick& t, RRef J) override {
    J.setZero();
    for (size_t k = 0; k < contacts_.size(); ++k) {
      const Mat3& R = t.placement(contacts_[k]->frame_id_).rotation();
      const int o = 6 * static_cast<int>(k);
      J.block<6, 3>(o, o).noalias() = Lt_.leftCols<3>() * R.transpose();
      J.block<6, 3>(o, o + 3).noalias() = Lt_.rightCols<3>() * R.transpose();
    }
  }
  Contacts contacts_;
  Mat6 metric_, Lt_;
};

// Share s of the vertical force on the first contact while both are added:
// J = [(1 - s) e_fz,0, -s e_fz,1] (one row).
class LoadShareTask : public WrenchTask {
 public:
  LoadShareTask(Contacts contacts, double weight)
      : WrenchTask(1, weight, "load_share"), contacts_(std::move(contacts)) {
    if (contacts_.size() != 2)
      throw ConfigError("Expected two contacts for the load share, got " +
                        std::to_string(contacts_.size()));
  }
  bool engaged() const override {
    return active_ && has_share_ && contacts_[0]->active_ &&
           contacts_[1]->active_;
  }
  void wrench_jacobian(Tick&, RRef J) override {
    if (!has_share_)
      throw ConfigError(
          "Load share task needs a target: call set_target(share), got None");
    J.setZero();
    J(0, 2) = 1.0 - share_;
    J(0, 8) = -share_;
  }
  Contacts contacts_;
  double share_ = 0.0;
  bool has_share_ = false;
};

// ---------------------------------------------------------------------------
// The formulation: the registered tasks and constraints, the QP's arrays
// (bound from Python), the loop that writes them.
class Assembly {
 public:
  Assembly(std::shared_ptr<Tick> tick, Contacts contacts)
      : tick_(std::move(tick)), contacts_(std::move(contacts)) {
    tick_->require_ready();
    nv_ = tick_->model_.nv;
    n_ = nv_ + 6 * static_cast<int>(contacts_.size());
    for (size_t k = 0; k < contacts_.size(); ++k) {
      if (contacts_[k]->column_ >= 0)
        throw ConfigError("Contact '" + contacts_[k]->name_ +
                          "' already belongs to a QP");
      contacts_[k]->column_ = nv_ + 6 * static_cast<int>(k);
    }
    x_ = Vec::Zero(n_);
    tau_ = Vec::Zero(nv_ - 6);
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
    for (const auto& e : constraints_)
      if (e.ptr == c)
        throw ConfigError("Constraint '" + c->name_ + "' is already in the QP");
    const int m_eq = c->n_eq(), m_in = c->n_in();
    if (m_eq < 0 || m_in < 0)
      throw ConfigError("Constraint '" + c->name_ + "' has negative row counts");
    constraints_.push_back({c, obj, m_eq, m_in, 0, 0});
    offsets();
  }
  void remove_constraint(py::object obj) {
    auto c = obj.cast<std::shared_ptr<Constraint>>();
    for (auto it = constraints_.begin(); it != constraints_.end(); ++it)
      if (it->ptr == c) {
        constraints_.erase(it);
        offsets();
        return;
      }
    throw ConfigError("Constraint '" + c->name_ +
                      "' is not in the QP: expected one of " +
                      names(constraints_));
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
    Cx_ = Vec::Zero(n_in_);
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
    return std::isfinite(g_.sum() + b_.sum() + l_.sum() + u_.sum() +
                         lb_.sum() + ub_.sum());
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
      if (c->active_)
        tau_.noalias() -= tick_->jacobian(c->frame_id_).rightCols(nj).transpose() *
                          x_.segment<6>(c->column_);
    double worst = 0.0;
    if (n_eq_) worst = (A_ * x_ - b_).cwiseAbs().maxCoeff();
    if (n_in_) {
      Cx_.noalias() = C_ * x_;
      worst = std::max(worst, (Cx_ - u_).maxCoeff());
      worst = std::max(worst, (l_ - Cx_).maxCoeff());
    }
    worst = std::max(worst, (x_ - ub_).maxCoeff());
    worst = std::max(worst, (lb_ - x_).maxCoeff());
    return std::max(worst, 0.0);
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
  Vec rt_, x_, tau_, Cx_;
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
void bind_estimator(py::module_& m);  // src/estimator.cpp

PYBIND11_MODULE(_assembly, m) {
  m.doc() = "The compiled core of wbc's task-space QP (see src/assembly.cpp)";
  m.attr("PINOCCHIO_VERSION") = PINOCCHIO_VERSION;
  m.attr("ROWS") = static_cast<int>(ROWS);
  m.attr("JOINTS") = static_cast<int>(JOINTS);
  m.attr("WRENCHES") = static_cast<int>(WRENCHES);
  bind_proxqp(m);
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
          [](const Tick& t) { return RowMat(t.wrenches_); },
          [](Tick& t, const RowMat& w) {
            if (w.rows() != 2 || w.cols() != 6)
              throw ConfigError("Expected wrenches of shape (2, 6)");
            t.wrenches_ = w;
          })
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
      .def("compute_jacobian", [](WrenchTask& t, Tick& tick) {
        return t.jacobian(tick, 12); })
      .def("compute_error", [](WrenchTask& t, Tick& tick) {
        RowMat J = t.jacobian(tick, 12);
        Eigen::Map<const Eigen::Matrix<double, 12, 1>> w(tick.wrenches_.data());
        return Vec(J * w); });

  py::class_<WrenchRegularizationTask, WrenchTask,
             std::shared_ptr<WrenchRegularizationTask>>(m, "WrenchRegularizationTask")
      .def(py::init<Contacts, const Mat6&, double>(), py::arg("contacts"),
           py::arg("metric"), py::arg("weight"))
      .def_property_readonly("metric", [](const WrenchRegularizationTask& t) {
        return t.metric_; });

  py::class_<LoadShareTask, WrenchTask, std::shared_ptr<LoadShareTask>>(m, "LoadShareTask")
      .def(py::init<Contacts, double>(), py::arg("contacts"), py::arg("weight"))
      .def_property_readonly("share", [](const LoadShareTask& t) -> py::object {
        if (!t.has_share_) return py::none();
        return py::float_(t.share_); })
      .def("_set_target", [](LoadShareTask& t, double s) {
        if (!(s >= 0.0 && s <= 1.0))
          throw ConfigError("Expected a left load share in [0, 1], got " + str(s));
        t.share_ = s; t.has_share_ = true; })
      .def("clear_target", [](LoadShareTask& t) { t.has_share_ = false; });

  py::class_<Constraint, PyConstraint, std::shared_ptr<Constraint>>(m, "Constraint")
      .def(py::init<std::string>(), py::arg("name"))
      .def_property_readonly("name", [](const Constraint& c) { return c.name_; })
      .def("n_eq", &Constraint::n_eq)
      .def("n_in", &Constraint::n_in);

  py::class_<SoleContact, Constraint, std::shared_ptr<SoleContact>>(m, "SoleContact")
      .def(py::init<const std::string&, int, const Cone&, double, double>(),
           py::arg("name"), py::arg("frame_id"), py::arg("wrench_cone"),
           py::arg("kp"), py::arg("kd"))
      .def_property_readonly("frame_id", [](const SoleContact& c) { return c.frame_id_; })
      .def_property_readonly("wrench_cone", [](const SoleContact& c) { return c.cone_; })
      .def_property_readonly("column", [](const SoleContact& c) { return c.column_; })
      .def_property("kp", [](const SoleContact& c) { return c.kp_; },
                    [](SoleContact& c, double k) { c.kp_ = gain(k, "kp"); })
      .def_property("kd", [](const SoleContact& c) { return c.kd_; },
                    [](SoleContact& c, double k) { c.kd_ = gain(k, "kd"); })
      .def_property_readonly("active", [](const SoleContact& c) { return c.active_; })
      .def_property_readonly("anchor_rotation", [](const SoleContact& c) { return c.anchor_R_; })
      .def_property_readonly("anchor_translation", [](const SoleContact& c) { return c.anchor_p_; })
      .def("_add", [](SoleContact& c, const Mat3& R, const Vec3& p) {
        c.anchor_R_ = R; c.anchor_p_ = p; c.active_ = true; })
      .def("remove", [](SoleContact& c) { c.active_ = false; });

  py::class_<FloatingBaseDynamics, Constraint, std::shared_ptr<FloatingBaseDynamics>>(
      m, "FloatingBaseDynamics")
      .def(py::init<Contacts>(), py::arg("contacts"));
  py::class_<TorqueLimits, Constraint, std::shared_ptr<TorqueLimits>>(m, "TorqueLimits")
      .def(py::init<Contacts, const Vec&>(), py::arg("contacts"), py::arg("tau_max"))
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
      .def(py::init<std::shared_ptr<Tick>, Contacts>(), py::arg("tick"),
           py::arg("contacts"))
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
