// Compiled assembly of wbc's task-space QP (wbc.control._assembly).
//
// The same problem as the Python assembly of wbc/control/task_space_qp.py
// (tasks.py, constraints.py, contacts.py), in one call per tick: the tick's
// Pinocchio pass on a copy of the controller's model, then every row of the
// built-in tasks and constraints written in place into the arrays of the
// Python QpProblem. The Python assembly stays the reference; the tests
// compare both on recorded walk states (tests/test_native_assembly.py).
//
// Header-only Pinocchio (the headers of the installed libpinocchio wheel, no
// link to its libraries): the model is rebuilt here from the Python model's
// joints, placements, inertias and armature (Assembly::add_joint).
//
// Variables x = [dv (nv), w_left (6), w_right (6)]; rows as in
// task_space_qp.py: equalities 6 floating-base rows, then 6 per sole;
// inequalities nv - 6 torque rows, then 16 cone rows per sole; joint
// limits as bounds on the joint accelerations.

#include <algorithm>
#include <cmath>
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
using Mat6 = Eigen::Matrix<double, 6, 6>;
using RowMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic,
                             Eigen::RowMajor>;
using RowMap = Eigen::Map<RowMat, 0, Eigen::OuterStride<>>;
using VecMap = Eigen::Map<Vec>;
using Mat6x = Eigen::Matrix<double, 6, Eigen::Dynamic>;

namespace {

constexpr double BIG = 1e20;
constexpr pin::ReferenceFrame LWA = pin::LOCAL_WORLD_ALIGNED;

// Frames the assembly reads: the two soles, the torso and the base.
enum FrameSlot { LEFT = 0, RIGHT = 1, TORSO = 2, BASE = 3, N_FRAMES = 4 };

// Gains and weights, in the order of Assembly::GAIN_NAMES.
enum Gain {
  KP_COM, KD_COM, W_COM,
  KP_SOLE_L, KD_SOLE_L, W_SOLE_L,
  KP_SOLE_R, KD_SOLE_R, W_SOLE_R,
  KP_TORSO, KD_TORSO, W_TORSO,
  KP_BASE, KD_BASE, W_BASE,
  KD_MOMENTUM, W_MOMENTUM,
  KP_POSTURE, KD_POSTURE, W_POSTURE,
  W_WRENCH, W_LOAD,
  KP_CONTACT_L, KD_CONTACT_L, KP_CONTACT_R, KD_CONTACT_R,
  N_GAINS
};

// Built-in tasks that can be switched off (removed from the QP).
enum TaskBit {
  T_COM = 1, T_SOLE_L = 2, T_SOLE_R = 4, T_TORSO = 8, T_BASE = 16,
  T_MOMENTUM = 32, T_POSTURE = 64, T_WRENCH = 128, T_LOAD = 256
};

RowMap row_map(py::array_t<double> a) {
  if (a.ndim() == 2 && a.size() == 0)  // numpy gives empty arrays 0 strides
    return RowMap(a.mutable_data(), a.shape(0), a.shape(1),
                  Eigen::OuterStride<>(std::max<py::ssize_t>(a.shape(1), 1)));
  if (a.ndim() != 2 || a.strides(1) != sizeof(double) || !a.writeable())
    throw std::invalid_argument(
        "Expected a writable 2-D float64 array with contiguous rows");
  return RowMap(a.mutable_data(), a.shape(0), a.shape(1),
                Eigen::OuterStride<>(a.strides(0) / sizeof(double)));
}

VecMap vec_map(py::array_t<double> a) {
  if (a.ndim() == 1 && a.size() == 0) return VecMap(a.mutable_data(), 0);
  if (a.ndim() != 1 || a.strides(0) != sizeof(double) || !a.writeable())
    throw std::invalid_argument(
        "Expected a writable contiguous 1-D float64 array");
  return VecMap(a.mutable_data(), a.shape(0));
}

}  // namespace

// The tick's Pinocchio pass and the QP's rows, on preallocated storage.
class Assembly {
 public:
  explicit Assembly(const Eigen::Vector3d& gravity) {
    model_.gravity.linear(gravity);
    model_.gravity.angular().setZero();
  }

  // Append a joint (after its parent): kind 0 free flyer, 1/2/3 revolute
  // about x/y/z, 4 revolute about `axis`; `placement` joint to parent
  // (4x4); the joint's whole inertia (mass [kg], COM lever [m], rotational
  // inertia about the COM [kg m^2]).
  int add_joint(int kind, int parent, const Eigen::Matrix4d& placement,
                const Vec3& axis, double mass, const Vec3& lever,
                const Mat3& inertia, const std::string& name) {
    if (parent < 0 || parent >= model_.njoints)
      throw std::invalid_argument("Expected a parent joint already added");
    pin::SE3 M(placement.topLeftCorner<3, 3>(), placement.topRightCorner<3, 1>());
    pin::JointIndex j;
    switch (kind) {
      case 0: j = model_.addJoint(parent, pin::JointModelFreeFlyer(), M, name); break;
      case 1: j = model_.addJoint(parent, pin::JointModelRX(), M, name); break;
      case 2: j = model_.addJoint(parent, pin::JointModelRY(), M, name); break;
      case 3: j = model_.addJoint(parent, pin::JointModelRZ(), M, name); break;
      case 4: j = model_.addJoint(parent, pin::JointModelRevoluteUnaligned(axis), M, name); break;
      default: throw std::invalid_argument("Unknown joint kind");
    }
    model_.appendBodyToJoint(j, pin::Inertia(mass, lever, inertia), pin::SE3::Identity());
    return static_cast<int>(j);
  }

  // Set the frames read (left sole, right sole, torso, base: parent joint
  // and placement), the armature (nv) and the constant rows: the sole
  // wrench cone U (16 x 6, sole frame), the corner-force metric K (6 x 6),
  // torque limits (nv - 6), position limits (nq), velocity limits (nv - 6)
  // and the limit horizons [s]. Then bind the QpProblem's arrays.
  void finalize(const std::vector<int>& frame_parents,
                const std::vector<Eigen::Matrix4d>& frame_placements,
                const Vec& armature, const Eigen::Matrix<double, 16, 6>& cone,
                const Mat6& metric, const Vec& tau_max, const Vec& q_min,
                const Vec& q_max, const Vec& v_max, double position_horizon,
                double velocity_horizon) {
    if (frame_parents.size() != N_FRAMES || frame_placements.size() != N_FRAMES)
      throw std::invalid_argument("Expected 4 frames: left, right, torso, base");
    const char* names[N_FRAMES] = {"left_sole", "right_sole", "torso", "base"};
    for (int k = 0; k < N_FRAMES; ++k) {
      const Eigen::Matrix4d& T = frame_placements[k];
      pin::SE3 M(T.topLeftCorner<3, 3>(), T.topRightCorner<3, 1>());
      frames_[k] = model_.addFrame(
          pin::Frame(names[k], frame_parents[k], M, pin::OP_FRAME), false);
    }
    nv_ = model_.nv;
    nq_ = model_.nq;
    nj_ = nv_ - 6;
    n_ = nv_ + 12;
    if (armature.size() != nv_ || tau_max.size() != nj_ || q_min.size() != nq_ ||
        q_max.size() != nq_ || v_max.size() != nj_)
      throw std::invalid_argument("Expected limits of the model's sizes");
    model_.armature = armature;
    data_ = pin::Data(model_);
    cone_ = cone;
    metric_ = metric;
    tau_max_ = tau_max;
    q_lo_ = q_min;
    q_hi_ = q_max;
    v_max_ = v_max;
    Tp_ = position_horizon;
    Tv_ = velocity_horizon;
    for (int k = 0; k < N_FRAMES; ++k) J_[k] = Mat6x::Zero(6, nv_);
    Jt_ = RowMat::Zero(24, nv_);
    rt_ = Vec::Zero(24);
    q_ = pin::neutral(model_);
    v_ = Vec::Zero(nv_);
    dq_ = Vec::Zero(nv_);
    ready_ = true;
  }

  void bind(py::array_t<double> H, py::array_t<double> g, py::array_t<double> A,
            py::array_t<double> b, py::array_t<double> C, py::array_t<double> l,
            py::array_t<double> u, py::array_t<double> l_box,
            py::array_t<double> u_box) {
    require_ready();
    RowMap mH = row_map(H), mA = row_map(A), mC = row_map(C);
    VecMap mg = vec_map(g), mb = vec_map(b), ml = vec_map(l), mu = vec_map(u),
           mlb = vec_map(l_box), mub = vec_map(u_box);
    if (mH.rows() != n_ || mH.cols() != n_ || mg.size() != n_ ||
        mA.rows() != 18 || mA.cols() != n_ || mb.size() != 18 ||
        mC.rows() != nj_ + 32 || mC.cols() != n_ || ml.size() != nj_ + 32 ||
        mu.size() != nj_ + 32 || mlb.size() != n_ || mub.size() != n_)
      throw std::invalid_argument("Expected a QpProblem of the model's sizes");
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
    Cx_ = Vec::Zero(nj_ + 32);
    tau_ = Vec::Zero(nj_);
    bound_ = true;
  }

  // The tick's one Pinocchio pass (as TickState.update), then the frame
  // quantities of the four frames and the centroidal drift.
  void update(const Eigen::Ref<const Vec>& q, const Eigen::Ref<const Vec>& v) {
    require_ready();
    if (q.size() != nq_ || v.size() != nv_)
      throw std::invalid_argument("Expected q of size nq and v of size nv");
    q_ = q;
    v_ = v;
    pin::computeAllTerms(model_, data_, q_, v_);
    // the pass fills M's upper triangle; the rows below read it whole (as
    // the Python binding returns it)
    data_.M.triangularView<Eigen::StrictlyLower>() =
        data_.M.transpose().triangularView<Eigen::StrictlyLower>();
    for (int k = 0; k < N_FRAMES; ++k) {
      pin::updateFramePlacement(model_, data_, frames_[k]);
    }
    pin::centerOfMass(model_, data_, pin::ACCELERATION, false);
    for (int k = 0; k < N_FRAMES; ++k) {
      pin::getFrameJacobian(model_, data_, frames_[k], LWA, J_[k]);
      nu_[k] = pin::getFrameVelocity(model_, data_, frames_[k], LWA).toVector();
      acc_[k] = pin::getFrameClassicalAcceleration(model_, data_, frames_[k], LWA).toVector();
    }
    centroidal_done_ = false;
  }

  // Write the QP's rows. `tasks`: TaskBit flags of the tasks in the QP and
  // active; `left`, `right`: whether each sole is in contact; targets as
  // the Python tasks hold them (a sole task's target: rotation, position,
  // velocity and feed-forward acceleration, world-aligned); `share` the
  // left load share (read with T_LOAD); the contacts' anchors (rotation,
  // position); `gains` in the order of the Gain enum.
  void assemble(int tasks, bool left, bool right, const Vec3& com_pos,
                const Vec3& com_vel, const Vec3& com_acc, const Mat3& sole_R_l,
                const Vec3& sole_p_l, const Vec6& sole_v_l, const Vec6& sole_a_l,
                const Mat3& sole_R_r, const Vec3& sole_p_r, const Vec6& sole_v_r,
                const Vec6& sole_a_r, const Mat3& torso_R, const Mat3& base_R,
                const Vec3& momentum, const Eigen::Ref<const Vec>& q_posture, double share,
                const Mat3& anchor_R_l, const Vec3& anchor_p_l,
                const Mat3& anchor_R_r, const Vec3& anchor_p_r,
                const Eigen::Ref<const Vec>& gains) {
    require_ready();
    if (!bound_) throw std::runtime_error("Call bind() before assemble()");
    if (gains.size() != N_GAINS) throw std::invalid_argument("Expected N_GAINS gains");
    if (q_posture.size() != nq_) throw std::invalid_argument("Expected q_posture of size nq");
    const bool stance[2] = {left, right};
    stance_[0] = left;
    stance_[1] = right;
    const Mat3* sole_R[2] = {&sole_R_l, &sole_R_r};
    const Vec3* sole_p[2] = {&sole_p_l, &sole_p_r};
    const Vec6* sole_v[2] = {&sole_v_l, &sole_v_r};
    const Vec6* sole_a[2] = {&sole_a_l, &sole_a_r};
    const Mat3* anchor_R[2] = {&anchor_R_l, &anchor_R_r};
    const Vec3* anchor_p[2] = {&anchor_p_l, &anchor_p_r};
    const Eigen::Ref<const Vec>& G = gains;
    int k = 0;  // stacked rows
    // CoM: rows sqrt(w) Jcom, rhs sqrt(w) (a* - acom)
    if (tasks & T_COM) {
      const double sw = std::sqrt(G[W_COM]);
      Vec3 ref = com_acc + G[KP_COM] * (com_pos - data_.com[0]) +
                 G[KD_COM] * (com_vel - data_.vcom[0]);
      Jt_.middleRows(k, 3) = sw * data_.Jcom;
      rt_.segment<3>(k) = sw * (ref - data_.acom[0]);
      k += 3;
    }
    for (int s = 0; s < 2; ++s) {
      const int bit = s == 0 ? T_SOLE_L : T_SOLE_R;
      if (!(tasks & bit)) continue;
      const int o = s == 0 ? KP_SOLE_L : KP_SOLE_R;
      const double sw = std::sqrt(G[o + 2]);
      const pin::SE3& oMf = data_.oMf[frames_[s]];
      Vec6 err;
      err.head<3>() = oMf.translation() - *sole_p[s];
      err.tail<3>() = oMf.rotation() * pin::log3(Mat3(sole_R[s]->transpose() * oMf.rotation()));
      Vec6 ref = *sole_a[s] - G[o] * err - G[o + 1] * (nu_[s] - *sole_v[s]);
      Jt_.middleRows(k, 6) = sw * J_[s];
      rt_.segment<6>(k) = sw * (ref - acc_[s]);
      k += 6;
    }
    for (int f = TORSO; f <= BASE; ++f) {
      const int bit = f == TORSO ? T_TORSO : T_BASE;
      if (!(tasks & bit)) continue;
      const int o = f == TORSO ? KP_TORSO : KP_BASE;
      const double sw = std::sqrt(G[o + 2]);
      const Mat3& Rd = f == TORSO ? torso_R : base_R;
      Vec3 e = Rd * pin::log3(Mat3(Rd.transpose() * data_.oMf[frames_[f]].rotation()));
      Vec3 ref = -G[o] * e - G[o + 1] * nu_[f].tail<3>();
      Jt_.middleRows(k, 3) = sw * J_[f].bottomRows<3>();
      rt_.segment<3>(k) = sw * (ref - acc_[f].tail<3>());
      k += 3;
    }
    if (tasks & T_MOMENTUM) {
      if (!centroidal_done_) {
        pin::computeCentroidalMomentumTimeVariation(model_, data_);
        centroidal_done_ = true;
      }
      const double sw = std::sqrt(G[W_MOMENTUM]);
      Vec3 ref = -G[KD_MOMENTUM] * (data_.hg.angular() - momentum);
      Jt_.middleRows(k, 3) = sw * data_.Ag.bottomRows<3>();
      rt_.segment<3>(k) = sw * (ref - data_.dhg.angular());
      k += 3;
    }
    auto Hv = H_.topLeftCorner(nv_, nv_);
    Hv.noalias() = Jt_.topRows(k).transpose() * Jt_.topRows(k);
    g_.head(nv_).noalias() = -(Jt_.topRows(k).transpose() * rt_.head(k));
    if (tasks & T_POSTURE) {
      const double w = G[W_POSTURE];
      pin::difference(model_, q_, q_posture, dq_);
      Hv.diagonal().tail(nj_).array() += w;
      g_.segment(6, nj_) -= w * (G[KP_POSTURE] * dq_.tail(nj_) -
                                  G[KD_POSTURE] * v_.tail(nj_));
    }
    // wrench block: corner-force metric and load share
    auto Hw = H_.bottomRightCorner(12, 12);
    Hw.setZero();
    g_.tail(12).setZero();
    if (tasks & T_WRENCH) {
      for (int s = 0; s < 2; ++s) {
        Mat6 B = Mat6::Zero();
        const Mat3& R = data_.oMf[frames_[s]].rotation();
        B.topLeftCorner<3, 3>() = R;
        B.bottomRightCorner<3, 3>() = R;
        Hw.block<6, 6>(6 * s, 6 * s) += G[W_WRENCH] * (B * metric_ * B.transpose());
      }
    }
    if ((tasks & T_LOAD) && stance[0] && stance[1]) {
      Eigen::Matrix<double, 12, 1> c = Eigen::Matrix<double, 12, 1>::Zero();
      c[2] = 1.0 - share;
      c[8] = -share;
      c *= std::sqrt(G[W_LOAD]);
      Hw += c * c.transpose();
    }
    // floating-base rows: M_b dv - J_b^T w = -h_b
    A_.topLeftCorner(6, nv_) = data_.M.topRows(6);
    b_.head<6>() = -data_.nle.head<6>();
    // torque rows: |M_j dv + h_j - J_j^T w| <= tau_max
    C_.topLeftCorner(nj_, nv_) = data_.M.bottomRows(nj_);
    l_.head(nj_) = -tau_max_ - data_.nle.tail(nj_);
    u_.head(nj_) = tau_max_ - data_.nle.tail(nj_);
    for (int s = 0; s < 2; ++s) {
      const int col = nv_ + 6 * s, eq = 6 + 6 * s, cone = nj_ + 16 * s;
      if (stance[s]) {
        A_.block(0, col, 6, 6) = -J_[s].leftCols<6>().transpose();
        C_.block(0, col, nj_, 6) = -J_[s].rightCols(nj_).transpose();
        const double kp = G[s == 0 ? KP_CONTACT_L : KP_CONTACT_R];
        const double kd = G[s == 0 ? KD_CONTACT_L : KD_CONTACT_R];
        const pin::SE3& oMf = data_.oMf[frames_[s]];
        const Mat3& R = oMf.rotation();
        Vec6 a_des = -kd * nu_[s] - acc_[s];
        if (kp > 0.0) {
          a_des.head<3>() -= kp * (oMf.translation() - *anchor_p[s]);
          a_des.tail<3>() -= kp * (R * pin::log3(Mat3(anchor_R[s]->transpose() * R)));
        }
        A_.block(eq, 0, 6, nv_) = J_[s];
        A_.block(eq, col, 6, 6).setZero();
        b_.segment<6>(eq) = a_des;
        // world-aligned wrench -> sole frame: blockdiag(R^T, R^T)
        C_.block(cone, col, 16, 3).noalias() = cone_.leftCols<3>() * R.transpose();
        C_.block(cone, col + 3, 16, 3).noalias() = cone_.rightCols<3>() * R.transpose();
        l_.segment<16>(cone).setConstant(-BIG);
        u_.segment<16>(cone).setZero();
      } else {
        A_.block(0, col, 6, 6).setZero();
        C_.block(0, col, nj_, 6).setZero();
        A_.block(eq, 0, 6, nv_).setZero();
        A_.block(eq, col, 6, 6).setIdentity();
        b_.segment<6>(eq).setZero();
        C_.block(cone, col, 16, 6).setZero();
        l_.segment<16>(cone).setConstant(-BIG);
        u_.segment<16>(cone).setConstant(BIG);
      }
    }
    // joint limits as acceleration bounds
    const auto qj = q_.tail(nj_);
    const auto vj = v_.tail(nj_);
    for (int i = 0; i < nj_; ++i) {
      const double vT = vj[i] * Tp_;
      double hi = std::min(2.0 * (q_hi_[7 + i] - qj[i] - vT) / (Tp_ * Tp_),
                           (v_max_[i] - vj[i]) / Tv_);
      double lo = std::max(2.0 * (q_lo_[7 + i] - qj[i] - vT) / (Tp_ * Tp_),
                           (-v_max_[i] - vj[i]) / Tv_);
      ub_[6 + i] = hi;
      lb_[6 + i] = std::min(lo, hi);
    }
  }

  // Largest violation of the bound problem's rows by x, in the rows' own
  // units (as QpProblem.violation: |A x - b|, the excess of C x over
  // [l, u] and of x over the boxes), and the torques of x kept for
  // torques(): tau = C[:nv-6] x + nle[6:] (the torque rows).
  double violation(const Eigen::Ref<const Vec>& x) {
    require_bound();
    if (x.size() != n_) throw std::invalid_argument("Expected x of size n");
    // x and the rows live in numpy memory: Eigen's matrix-vector kernels
    // peel by address, so their sums would differ in the last bits from
    // one process to another; the torques go to the plant, so they are
    // computed from Eigen's own (aligned) copies: the same in every process
    x_ = x;
    tau_.noalias() = data_.M.bottomRows(nj_) * x_.head(nv_);
    tau_ += data_.nle.tail(nj_);
    for (int s = 0; s < 2; ++s)
      if (stance_[s])
        tau_.noalias() -= J_[s].rightCols(nj_).transpose() * x_.segment<6>(nv_ + 6 * s);
    Cx_.noalias() = C_ * x_;
    double worst = (A_ * x_ - b_).cwiseAbs().maxCoeff();
    worst = std::max(worst, (Cx_ - u_).maxCoeff());
    worst = std::max(worst, (l_ - Cx_).maxCoeff());
    worst = std::max(worst, (x_ - ub_).maxCoeff());
    worst = std::max(worst, (lb_ - x_).maxCoeff());
    return std::max(worst, 0.0);
  }

  // Writes the torques of the last violation() into `out` (nv - 6,).
  void torques(py::array_t<double> out) const {
    VecMap o = vec_map(out);
    if (o.size() != nj_) throw std::invalid_argument("Expected an array of nv - 6");
    o = tau_;
  }

  // Register a reduced layout (wbc.control.qp_backends.Elimination): the
  // solved rows and columns, the free columns, the kept equality and
  // inequality rows, whether the map has the closed form of
  // ContactElimination (floating base and one stance sole), and the
  // Elimination's arrays: [T | t] (n x nf+1), [H_r | g_r] (nf x nf+1),
  // [A_r | A t] and [C_r | C t] (kept rows x nf+1), b_r, l_r, u_r and the
  // reduced boxes. Returns the layout's key for reduce().
  int add_layout(const std::vector<int>& solve_rows, const std::vector<int>& solve_cols,
                 const std::vector<int>& free_cols, const std::vector<int>& keep_rows,
                 const std::vector<int>& keep_in, bool closed_form,
                 py::array_t<double> Tt, py::array_t<double> HG, py::array_t<double> AT,
                 py::array_t<double> CT, py::array_t<double> b, py::array_t<double> l,
                 py::array_t<double> u, py::array_t<double> l_box, py::array_t<double> u_box) {
    require_bound();
    Layout L{solve_rows, solve_cols, free_cols, keep_rows, keep_in, closed_form,
             row_map(Tt), row_map(HG), row_map(AT), row_map(CT), vec_map(b),
             vec_map(l), vec_map(u), vec_map(l_box), vec_map(u_box), py::object()};
    const int nf = static_cast<int>(free_cols.size());
    if (solve_rows.size() != solve_cols.size() || L.Tt.rows() != n_ ||
        L.Tt.cols() != nf + 1 || L.HG.rows() != nf || L.HG.cols() != nf + 1 ||
        L.AT.rows() != static_cast<int>(keep_rows.size()) || L.AT.cols() != nf + 1 ||
        L.CT.rows() != static_cast<int>(keep_in.size()) || L.CT.cols() != nf + 1 ||
        L.lb.size() != nf || L.ub.size() != nf)
      throw std::invalid_argument("Expected an Elimination of the problem's sizes");
    if (closed_form) {
      // solve_cols = base (0..5) + one sole's wrench; solve_rows = the
      // floating-base rows (0..5) + that sole's rows; free = the joints,
      // then the other sole's wrench (double support)
      bool ok = solve_rows.size() == 12 && static_cast<int>(free_cols.size()) >= nj_;
      for (int i = 0; ok && i < 6; ++i) ok = solve_rows[i] == i && solve_cols[i] == i;
      for (int i = 0; ok && i < nj_; ++i) ok = free_cols[i] == 6 + i;
      if (!ok) throw std::invalid_argument("Expected the layout of ContactElimination");
    }
    L.keep = py::make_tuple(Tt, HG, AT, CT, b, l, u, l_box, u_box);
    layouts_.push_back(std::move(L));
    return static_cast<int>(layouts_.size()) - 1;
  }

  // Write the reduced problem of the bound (assembled) problem for a
  // layout: the map [T | t] of x = T y + t, then the blocks (as
  // Elimination.reduce, with T's identity and zero rows not multiplied).
  void reduce(int key) {
    require_bound();
    if (key < 0 || key >= static_cast<int>(layouts_.size()))
      throw std::out_of_range("Unknown layout");
    Layout& L = layouts_[key];
    const int nf = static_cast<int>(L.free.size());
    const int ns = static_cast<int>(L.solved.size());
    // S = the solved rows of [T | t] (ns x nf+1)
    RowMat& S = S_;
    S.resize(ns, nf + 1);
    if (L.closed_form) {
      const int r0 = L.solve_rows[6];  // the stance sole's first row
      Mat6 Jb = A_.block(r0, 0, 6, 6);
      Mat3 Rt = Jb.bottomRightCorner<3, 3>().transpose();
      Mat6 P = Mat6::Zero();
      P.topLeftCorner<3, 3>() = Rt;
      P.bottomRightCorner<3, 3>() = Rt;
      P.topRightCorner<3, 3>() = -Rt * (Jb.topRightCorner<3, 3>() * Rt);
      // base rows: dv_b = P (a_0 - J_0^j dv_j)
      S.topLeftCorner(6, nj_).noalias() = -P * A_.block(r0, 6, 6, nj_);
      S.block(0, nj_, 6, nf - nj_).setZero();
      S.block(0, nf, 6, 1).noalias() = P * b_.segment<6>(r0);
      // w_0 = P^T (M_b dv + h_b - J_1b^T w_1): the floating-base rows hold
      // M_b, -J^T blocks and -h_b
      Mat6 Mbb = A_.topLeftCorner<6, 6>();
      RowMat tmp(6, nf + 1);
      tmp.leftCols(nj_).noalias() = Mbb * S.topLeftCorner(6, nj_);
      tmp.leftCols(nj_) += A_.block(0, 6, 6, nj_);
      for (int j = nj_; j < nf; ++j) tmp.col(j) = A_.block(0, L.free[j], 6, 1);
      tmp.col(nf).noalias() = Mbb * S.block(0, nf, 6, 1);
      tmp.col(nf) -= b_.head<6>();
      S.bottomRows(6).noalias() = P.transpose() * tmp;
    } else {
      RowMat As(ns, ns), rhs(ns, nf + 1);
      for (int i = 0; i < ns; ++i) {
        for (int j = 0; j < ns; ++j) As(i, j) = A_(L.solve_rows[i], L.solved[j]);
        for (int j = 0; j < nf; ++j) rhs(i, j) = A_(L.solve_rows[i], L.free[j]);
        rhs(i, nf) = -b_[L.solve_rows[i]];
      }
      S = -As.partialPivLu().solve(rhs);
    }
    for (int i = 0; i < ns; ++i) L.Tt.row(L.solved[i]) = S.row(i);
    // [H T | H t + g] = H[:, f] + H[:, s] S, then T^T of it
    RowMat& KT = KT_;
    KT.resize(n_, nf + 1);
    RowMat Hs(n_, ns);
    for (int j = 0; j < ns; ++j) Hs.col(j) = H_.col(L.solved[j]);
    KT.noalias() = Hs * S;
    for (int j = 0; j < nf; ++j) KT.col(j) += H_.col(L.free[j]);
    KT.col(nf) += g_;
    RowMat KTs(ns, nf + 1);
    for (int i = 0; i < ns; ++i) KTs.row(i) = KT.row(L.solved[i]);
    for (int i = 0; i < nf; ++i) L.HG.row(i) = KT.row(L.free[i]);
    L.HG.noalias() += S.leftCols(nf).transpose() * KTs;
    // kept rows of A and C: [A T | A t] = A[:, f] + A[:, s] S
    reduce_rows(A_, L.keep_eq, L, S, L.AT);
    for (int i = 0; i < L.AT.rows(); ++i) L.b[i] = b_[L.keep_eq[i]] - L.AT(i, nf);
    reduce_rows(C_, L.keep_in, L, S, L.CT);
    for (int i = 0; i < L.CT.rows(); ++i) {
      L.l[i] = l_[L.keep_in[i]] - L.CT(i, nf);
      L.u[i] = u_[L.keep_in[i]] - L.CT(i, nf);
    }
    for (int j = 0; j < nf; ++j) {
      L.lb[j] = lb_[L.free[j]];
      L.ub[j] = ub_[L.free[j]];
    }
  }

  // Outputs of the pass (copies only where Python asks).
  Vec3 com() const { return data_.com[0]; }
  Vec3 vcom() const { return data_.vcom[0]; }
  Vec nle() const { return data_.nle; }
  RowMat M() const { return data_.M; }
  Eigen::Matrix4d frame_placement(int slot) const {
    check_slot(slot);
    return data_.oMf[frames_[slot]].toHomogeneousMatrix();
  }
  Mat6x frame_jacobian(int slot) const { check_slot(slot); return J_[slot]; }
  Vec6 frame_velocity(int slot) const { check_slot(slot); return nu_[slot]; }
  Vec6 frame_acceleration(int slot) const { check_slot(slot); return acc_[slot]; }
  // Writes com (3) and vcom (3) into `out` (6,) without allocating.
  void com_state(py::array_t<double> out) const {
    VecMap o = vec_map(out);
    if (o.size() != 6) throw std::invalid_argument("Expected an array of 6");
    o.head<3>() = data_.com[0];
    o.tail<3>() = data_.vcom[0];
  }
  // Writes nle[6:] into `out` (nv - 6,).
  void joint_bias(py::array_t<double> out) const {
    VecMap o = vec_map(out);
    if (o.size() != nj_) throw std::invalid_argument("Expected an array of nv - 6");
    o = data_.nle.tail(nj_);
  }
  int nq() const { return model_.nq; }
  int nv() const { return model_.nv; }

 private:
  struct Layout {
    std::vector<int> solve_rows, solved, free, keep_eq, keep_in;
    bool closed_form;
    RowMap Tt, HG, AT, CT;
    VecMap b, l, u, lb, ub;
    py::object keep;
  };

  // out = M[rows, f] + M[rows, s] S (rows x nf+1; the last column M t)
  void reduce_rows(const RowMap& M, const std::vector<int>& rows, const Layout& L,
                   const RowMat& S, RowMap& out) {
    const int nf = static_cast<int>(L.free.size());
    const int ns = static_cast<int>(L.solved.size());
    const int m = static_cast<int>(rows.size());
    RowMat Ms(m, ns);
    for (int i = 0; i < m; ++i)
      for (int j = 0; j < ns; ++j) Ms(i, j) = M(rows[i], L.solved[j]);
    out.noalias() = Ms * S;
    for (int i = 0; i < m; ++i)
      for (int j = 0; j < nf; ++j) out(i, j) += M(rows[i], L.free[j]);
  }

  void require_ready() const {
    if (!ready_) throw std::runtime_error("Call finalize() first");
  }
  void require_bound() const {
    if (!bound_) throw std::runtime_error("Call bind() first");
  }
  static void check_slot(int slot) {
    if (slot < 0 || slot >= N_FRAMES) throw std::out_of_range("frame slot in 0..3");
  }

  pin::Model model_;
  pin::Data data_;
  pin::FrameIndex frames_[N_FRAMES] = {0, 0, 0, 0};
  int nv_ = 0, nq_ = 0, nj_ = 0, n_ = 0;
  bool ready_ = false, bound_ = false, centroidal_done_ = false;
  Mat6x J_[N_FRAMES];
  Vec6 nu_[N_FRAMES], acc_[N_FRAMES];
  RowMat Jt_;
  Vec rt_, q_, v_, dq_, Cx_, tau_, x_;
  bool stance_[2] = {false, false};
  std::vector<Layout> layouts_;
  RowMat S_, KT_;
  Eigen::Matrix<double, 16, 6> cone_;
  Mat6 metric_;
  Vec tau_max_, q_lo_, q_hi_, v_max_;
  double Tp_ = 1.0, Tv_ = 1.0;
  // maps onto the bound QpProblem's arrays (kept alive by keep_)
  RowMap H_{nullptr, 0, 0, Eigen::OuterStride<>(1)};
  RowMap A_{nullptr, 0, 0, Eigen::OuterStride<>(1)};
  RowMap C_{nullptr, 0, 0, Eigen::OuterStride<>(1)};
  VecMap g_{nullptr, 0}, b_{nullptr, 0}, l_{nullptr, 0}, u_{nullptr, 0},
      lb_{nullptr, 0}, ub_{nullptr, 0};
  py::object keep_;
};

PYBIND11_MODULE(_assembly, m) {
  m.doc() = "Compiled assembly of wbc's task-space QP (see src/assembly.cpp)";
  m.attr("N_GAINS") = static_cast<int>(N_GAINS);
  m.attr("PINOCCHIO_VERSION") = PINOCCHIO_VERSION;
  py::class_<Assembly>(m, "Assembly")
      .def(py::init<const Eigen::Vector3d&>(), py::arg("gravity"))
      .def("add_joint", &Assembly::add_joint)
      .def("finalize", &Assembly::finalize)
      .def("bind", &Assembly::bind)
      .def("update", &Assembly::update, py::arg("q"), py::arg("v"))
      .def("assemble", &Assembly::assemble)
      .def("com", &Assembly::com)
      .def("vcom", &Assembly::vcom)
      .def("nle", &Assembly::nle)
      .def("M", &Assembly::M)
      .def("frame_placement", &Assembly::frame_placement)
      .def("frame_jacobian", &Assembly::frame_jacobian)
      .def("frame_velocity", &Assembly::frame_velocity)
      .def("frame_acceleration", &Assembly::frame_acceleration)
      .def("com_state", &Assembly::com_state)
      .def("violation", &Assembly::violation)
      .def("add_layout", &Assembly::add_layout)
      .def("reduce", &Assembly::reduce)
      .def("torques", &Assembly::torques)
      .def("joint_bias", &Assembly::joint_bias)
      .def_property_readonly("nq", &Assembly::nq)
      .def_property_readonly("nv", &Assembly::nv);
}
