#pragma once

// The state estimator's numerics in wbc's core (bound in src/bindings.cpp
// as wbc.control._assembly.EstimatorCore): the contact-aided
// right-invariant EKF with IMU biases and the legs' kinematics to the
// soles, one call per tick. No pybind11 here.
//
// The filter, its error state, the contact detection and the trust rules
// are documented once, in wbc/control/estimator.py (StateEstimator is the
// Python face of this object; its settings come from
// wbc.control.settings.EstimatorConfig and the description's [sensors]).
// Error state xi (21): rotation 0:3, velocity 3:6, position 6:9, the left
// and right soles' contact points 9:12 and 12:15, gyroscope bias 15:18,
// accelerometer bias 18:21.
//
// The kinematics run on a kinematics-only copy of the Python model, rebuilt
// joint by joint and frame by frame by the Tick's builder
// (src/core/model_copy.hpp; wbc/control/tick.py copy_model), with the root
// joint held at the identity.

#include <array>
#include <cmath>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <pinocchio/multibody.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/spatial.hpp>

#include "model_copy.hpp"

namespace wbc {

// The estimator's names (its error state's layout, its helpers) kept apart
// from the QP core's.
namespace est {

namespace pin = pinocchio;

constexpr int N_ERR = 21;
constexpr int ROT = 0, VEL = 3, POS = 6, BG = 15, BA = 18;
constexpr int CONTACT[2] = {9, 12};  // left, right

using Vec = Eigen::VectorXd;
using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using Mat4 = Eigen::Matrix4d;
using MatN = Eigen::Matrix<double, N_ERR, N_ERR>;
using VecN = Eigen::Matrix<double, N_ERR, 1>;
using RowMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic,
                             Eigen::RowMajor>;
using Mat26 = Eigen::Matrix<double, 2, 6, Eigen::RowMajor>;
using Mat23 = Eigen::Matrix<double, 2, 3, Eigen::RowMajor>;
using CRef = Eigen::Ref<const Vec>;

inline Mat3 skew(const Vec3& x) {
  Mat3 k;
  k << 0.0, -x[2], x[1], x[2], 0.0, -x[0], -x[1], x[0], 0.0;
  return k;
}

// The left Jacobian of SO(3) at phi.
inline Mat3 left_jacobian(const Vec3& phi) {
  const double theta = phi.norm();
  const Mat3 k = skew(phi);
  if (theta < 1e-8) return Mat3::Identity() + 0.5 * k;
  return Mat3::Identity() +
         ((1 - std::cos(theta)) / std::pow(theta, 2.0)) * k +
         ((theta - std::sin(theta)) / std::pow(theta, 3.0)) * (k * k);
}

inline void check(Eigen::Index got, Eigen::Index expected,
                  const char* what) {
  if (got != expected)
    throw std::invalid_argument(std::string("Expected ") + what +
                                " of size " + std::to_string(expected) +
                                ", got " + std::to_string(got));
}

// One tick's estimate (EstimatorCore::update): the controller's q, v (the
// root joint from the IMU's pose and place on the robot), the feet's world
// forces (2, 3), contact and trusted (2,: 1 or 0).
struct Estimate {
  Eigen::VectorXd q, v;
  Mat23 forces;
  Eigen::Vector2d contact, trusted;
};

class EstimatorCore {
 public:

 public:
  explicit EstimatorCore(const Vec3& gravity) : g_(gravity) {}

  // --- the model: src/core/model_copy.hpp's copy, as the Tick's ------
  int add_joint(int kind, int parent, const Mat4& placement, const Vec3& axis,
                double mass, const Vec3& lever, const Mat3& inertia,
                const std::string& name) {
    if (ready_) throw std::invalid_argument("Expected joints before finalize()");
    return wbc::add_joint(model_, kind, parent, placement, axis, mass, lever,
                          inertia, name);
  }

  int add_frame(const std::string& name, int parent_joint, int parent_frame,
                const Mat4& placement, int type) {
    if (ready_) throw std::invalid_argument("Expected frames before finalize()");
    return wbc::add_frame(model_, name, parent_joint, parent_frame,
                          placement, type);
  }

  // imu: the IMU's frame; soles: left, right sole frames; ft: the ankle
  // force/torque sensors' frames (left, right) or empty; noise: the
  // continuous densities squared (gyro, accel, gyro_walk, accel_walk,
  // contact); kinematic_noise [m], slip_speed [m/s], slip_gate (chi-square
  // of 3), contact_force (of the weight), contact_height [m],
  // observer_force (a landing sole's observed load, of the weight);
  // weight [N].
  void finalize(int imu, const std::array<int, 2>& soles,
                const std::vector<int>& ft, const std::array<double, 5>& noise,
                double kinematic_noise, double slip_speed, double slip_gate,
                double contact_force, double contact_height,
                double observer_force, double weight) {
    for (int f : {imu, soles[0], soles[1]}) check_frame(f);
    if (!(ft.empty() || ft.size() == 2))
      throw std::invalid_argument("Expected 0 or 2 force/torque frames");
    for (int f : ft) check_frame(f);
    data_ = pin::Data(model_);
    qk_ = pin::neutral(model_);
    vk_ = Vec::Zero(model_.nv);
    imu_ = imu;
    soles_ = soles;
    ft_ = ft;
    noise_ = noise;
    kin_cov_ = kinematic_noise * kinematic_noise * Mat3::Identity();
    slip_speed_ = slip_speed;
    slip_gate_ = slip_gate;
    contact_limit_ = contact_force * weight;
    observer_limit_ = observer_force * weight;
    contact_height_ = contact_height;
    weight_ = weight;
    ready_ = true;
  }

  // The start: the IMU frame's rotation, velocity and position, the error
  // covariance (21, 21) and the encoders; both soles in contact.
  void reset(const Mat3& R, const Vec3& v, const Vec3& p, const MatN& P,
             const CRef& qj, const CRef& vj) {
    require_ready();
    R_ = R;
    v_ = v;
    p_ = p;
    d_[0].setZero();
    d_[1].setZero();
    bg_.setZero();
    ba_.setZero();
    P_ = P;
    in_contact_ = {false, false};
    kinematics(qj, vj);
    for (int s = 0; s < 2; ++s) anchor(s);
    trusted_ = {true, true};
    has_t_ = false;
  }

  // One tick (StateEstimator.update): propagate with the IMU sample of time
  // t_imu [s] (rate [rad/s], specific force [m/s^2]), the kinematics at the
  // encoders, the contacts (the ankle wrenches (2, 6) in their frames when
  // given, else the plan's stance and landing rise [m] when has_plan, a
  // landing sole in contact within contact_height of its surface and
  // loaded above observer_force by the dynamics (load [N], per side),
  // else both), the soles' updates.
  // Returns q, v, the feet's world forces (2, 3), contact and trusted (2,).
  Estimate update(double t_imu, const Vec3& gyro, const Vec3& accel,
                   const CRef& qj, const CRef& vj,
                   const std::optional<Mat26>& wrenches, bool has_plan,
                   const std::array<bool, 2>& stance,
                   const std::array<double, 2>& rise,
                   const std::array<double, 2>& load) {
    require_ready();
    if (has_t_ && t_imu > t_imu_) propagate(gyro, accel, t_imu - t_imu_);
    t_imu_ = t_imu;
    has_t_ = true;
    kinematics(qj, vj);
    const bool sensed = !ft_.empty() && wrenches.has_value();
    std::array<bool, 2> contact = {true, true};
    if (sensed) {
      for (int k = 0; k < 2; ++k)
        contact[k] = (sensor_rotation(k) * wrenches->row(k).head<3>().transpose())[2]
                     > contact_limit_;
    } else if (has_plan) {
      for (int s = 0; s < 2; ++s) {
        const int o = 1 - s;
        if (stance[s]) continue;
        const double ground = (in_contact_[o] ? d_[o][2] : 0.0) + rise[s];
        const double z = (p_ + R_ * h_[s])[2];
        contact[s] = std::abs(z - ground) <= contact_height_ &&
                     load[s] > observer_limit_;
      }
    }
    const Vec3 w_world = R_ * (gyro - bg_);
    Eigen::Matrix<double, 6, 1> z;
    int used[2], n = 0;
    for (int s = 0; s < 2; ++s) {
      if (!contact[s]) {
        in_contact_[s] = false;
        trusted_[s] = false;
        continue;
      }
      const Vec3 v_still =
          -(w_world.cross(R_ * h_[s]) + R_ * hdot_[s]);
      const bool slipping = (v_still - v_).norm() > slip_speed_;
      if (!in_contact_[s]) {
        if (slipping) {
          trusted_[s] = false;
          continue;
        }
        anchor(s);
        trusted_[s] = true;
        continue;
      }
      const Vec3 zs = R_ * h_[s] - (d_[s] - p_);
      const Mat3 S = innovation_cov(s, s);
      const double d2 = zs.dot(S.partialPivLu().solve(zs));
      if (slipping || d2 > slip_gate_) {
        in_contact_[s] = false;
        trusted_[s] = false;
        continue;
      }
      trusted_[s] = true;
      z.segment<3>(3 * n) = zs;
      used[n++] = s;
    }
    if (n == 1) correct<3>(z.head<3>(), used);
    if (n == 2) correct<6>(z, used);
    return estimate(gyro, qj, vj, wrenches, sensed, contact);
  }

  // The mean moved by minus `error` (21,): a start error put in.
  void perturb(const VecN& error) { apply(-error); }

  // the sole's kinematic position in the IMU frame, [m] (after update)
  Vec3 sole_in_imu(int s) const { return h_.at(s); }

  Mat3 R_ = Mat3::Identity();
  Vec3 v_ = Vec3::Zero(), p_ = Vec3::Zero(), bg_ = Vec3::Zero(),
       ba_ = Vec3::Zero();
  std::array<Vec3, 2> d_{Vec3::Zero(), Vec3::Zero()};
  MatN P_ = MatN::Zero();
  std::array<bool, 2> in_contact_{false, false}, trusted_{false, false};

 private:
  void require_ready() const {
    if (!ready_) throw std::invalid_argument("Call finalize() first");
  }
  void check_frame(int fid) const {
    if (fid < 0 || fid >= model_.nframes)
      throw std::invalid_argument("Expected a frame id in [0, " +
                                  std::to_string(model_.nframes) + "), got " +
                                  std::to_string(fid));
  }

  // The kinematics from the encoders, the root joint at the identity: the
  // IMU's placement and twist on the robot, each sole in the IMU frame and
  // the rate of that position.
  void kinematics(const CRef& qj, const CRef& vj) {
    check(qj.size(), model_.nq - 7, "q_joints");
    check(vj.size(), model_.nv - 6, "v_joints");
    qk_.tail(model_.nq - 7) = qj;
    vk_.tail(model_.nv - 6) = vj;
    pin::forwardKinematics(model_, data_, qk_, vk_);
    const pin::SE3& imu = pin::updateFramePlacement(model_, data_, imu_);
    for (int f : ft_) pin::updateFramePlacement(model_, data_, f);
    const pin::SE3& root = data_.oMi[1];
    root_in_imu_ = imu.actInv(root);
    imu_twist_ = pin::getFrameVelocity(model_, data_, imu_, pin::LOCAL);
    const Vec3 w = imu_twist_.angular();
    const Vec3 v_imu = pin::getFrameVelocity(model_, data_, imu_,
                                             pin::LOCAL_WORLD_ALIGNED).linear();
    for (int s = 0; s < 2; ++s) {
      const pin::SE3& sole = pin::updateFramePlacement(model_, data_, soles_[s]);
      h_[s] = imu.actInv(sole).translation();
      const Vec3 v_sole = pin::getFrameVelocity(
          model_, data_, soles_[s], pin::LOCAL_WORLD_ALIGNED).linear();
      hdot_[s] = imu.rotation().transpose() * (v_sole - v_imu) - w.cross(h_[s]);
    }
  }

  // An ankle sensor's estimated world rotation.
  Mat3 sensor_rotation(int k) const {
    return R_ * (data_.oMf[imu_].rotation().transpose() *
                 data_.oMf[ft_[k]].rotation());
  }

  // The strapdown mean and the error's covariance over one IMU sample
  // (Hartley et al. 2020, (45); the transition to third order).
  void propagate(const Vec3& gyro, const Vec3& accel, double dt) {
    const Vec3 w = gyro - bg_, a = accel - ba_;
    const Mat3 rot = R_;
    const Vec3 acc = rot * a + g_;
    MatN A = MatN::Zero();
    A.block<3, 3>(VEL, ROT) = skew(g_);
    A.block<3, 3>(POS, VEL).setIdentity();
    A.block<3, 3>(ROT, BG) = -rot;
    A.block<3, 3>(VEL, BG) = -skew(v_) * rot;
    A.block<3, 3>(POS, BG) = -skew(p_) * rot;
    A.block<3, 3>(VEL, BA) = -rot;
    for (int s = 0; s < 2; ++s)
      A.block<3, 3>(CONTACT[s], BG) = -skew(d_[s]) * rot;
    const MatN Adt = A * dt;
    const MatN A2 = Adt * Adt;
    const MatN A3 = A2 * Adt;
    const MatN phi = MatN::Identity() + Adt + A2 / 2 + A3 / 6;
    // the noise through the adjoint of the mean: G diag(q) G^T dt
    MatN G = MatN::Zero();
    G.block<3, 3>(ROT, ROT) = rot;
    G.block<3, 3>(VEL, ROT) = skew(v_) * rot;
    G.block<3, 3>(VEL, VEL) = rot;
    G.block<3, 3>(POS, ROT) = skew(p_) * rot;
    G.block<3, 3>(POS, POS) = rot;
    for (int s = 0; s < 2; ++s) {
      G.block<3, 3>(CONTACT[s], ROT) = skew(d_[s]) * rot;
      G.block<3, 3>(CONTACT[s], CONTACT[s]) = rot;
    }
    G.block<3, 3>(BG, BG).setIdentity();
    G.block<3, 3>(BA, BA).setIdentity();
    VecN q = VecN::Zero();
    q.segment<3>(ROT).setConstant(noise_[0]);
    q.segment<3>(VEL).setConstant(noise_[1]);
    for (int s = 0; s < 2; ++s)
      // a sole off the ground is re-anchored at its touchdown
      q.segment<3>(CONTACT[s]).setConstant(in_contact_[s] ? noise_[4] : 1.0);
    q.segment<3>(BG).setConstant(noise_[2]);
    q.segment<3>(BA).setConstant(noise_[3]);
    const MatN Q = (G * q.asDiagonal()) * G.transpose() * dt;
    const MatN P = phi * (P_ + Q) * phi.transpose();
    P_ = 0.5 * (P + P.transpose());
    p_ = p_ + v_ * dt + (0.5 * acc) * (dt * dt);
    v_ = v_ + acc * dt;
    R_ = rot * pin::exp3(Vec3(w * dt));
  }

  // A sole joins the state at p + R h, its error that of the position.
  void anchor(int s) {
    const int c = CONTACT[s];
    d_[s] = p_ + R_ * h_[s];
    // P <- F P F^T with F the identity but for the rows c: [0 I(pos) 0]
    P_.middleRows<3>(c) = P_.middleRows<3>(POS).eval();
    P_.middleCols<3>(c) = P_.middleCols<3>(POS).eval();
    P_.block<3, 3>(c, c) += R_ * kin_cov_ * R_.transpose();
    in_contact_[s] = true;
  }

  // The innovations' covariance H_a P H_b^T (+ N when a == b) of the soles
  // a, b, with z_s = H_s xi: H_s = [.. I (position) .. -I (contact s) ..].
  Mat3 innovation_cov(int a, int b) const {
    const int ca = CONTACT[a], cb = CONTACT[b];
    const Eigen::Matrix<double, 3, N_ERR> HP =
        P_.middleRows<3>(POS) - P_.middleRows<3>(ca);
    Mat3 S = HP.middleCols<3>(POS) - HP.middleCols<3>(cb);
    if (a == b) S += R_ * kin_cov_ * R_.transpose();
    return S;
  }

  // One Kalman update with the stacked innovations of the trusted soles
  // (Joseph form).
  template <int M>
  void correct(const Eigen::Matrix<double, M, 1>& z, const int* used) {
    constexpr int k = M / 3;
    Eigen::Matrix<double, M, N_ERR> H = Eigen::Matrix<double, M, N_ERR>::Zero();
    Eigen::Matrix<double, M, M> N = Eigen::Matrix<double, M, M>::Zero();
    const Mat3 n = R_ * kin_cov_ * R_.transpose();
    for (int i = 0; i < k; ++i) {
      H.template block<3, 3>(3 * i, POS).setIdentity();
      H.template block<3, 3>(3 * i, CONTACT[used[i]]) = -Mat3::Identity();
      N.template block<3, 3>(3 * i, 3 * i) = n;
    }
    const Eigen::Matrix<double, M, N_ERR> HP = H * P_;
    const Eigen::Matrix<double, M, M> S = HP * H.transpose() + N;
    const Eigen::Matrix<double, N_ERR, M> K =
        S.partialPivLu().solve(HP).transpose();
    const VecN delta = K * z;
    const MatN IKH = MatN::Identity() - K * H;
    P_ = IKH * P_ * IKH.transpose() + K * N * K.transpose();
    apply(delta);
  }

  // The mean moved by the estimated error delta (the truth is exp(-xi) X).
  void apply(const VecN& delta) {
    const Vec3 phi = -delta.segment<3>(ROT);
    const Mat3 dR = pin::exp3(phi), J = left_jacobian(phi);
    R_ = dR * R_;
    v_ = dR * v_ - J * delta.segment<3>(VEL);
    p_ = dR * p_ - J * delta.segment<3>(POS);
    for (int s = 0; s < 2; ++s)
      d_[s] = dR * d_[s] - J * delta.segment<3>(CONTACT[s]);
    bg_ -= delta.segment<3>(BG);
    ba_ -= delta.segment<3>(BA);
  }

  // The controller's q, v (the root joint from the IMU's pose and place on
  // the robot), the feet's world forces, contact and trusted.
  Estimate estimate(const Vec3& gyro, const CRef& qj, const CRef& vj,
                     const std::optional<Mat26>& wrenches, bool sensed,
                     const std::array<bool, 2>& contact) const {
    const int nq = model_.nq, nv = model_.nv;
    Vec q(nq), v(nv);
    q.tail(nq - 7) = qj;
    v.tail(nv - 6) = vj;
    const pin::SE3 root = pin::SE3(R_, p_) * root_in_imu_;
    q.head<3>() = root.translation();
    q.segment<4>(3) = Eigen::Quaterniond(root.rotation()).coeffs();
    const pin::Motion twist(Vec3(R_.transpose() * v_), Vec3(gyro - bg_));
    const pin::Motion root_twist = root_in_imu_.actInv(twist - imu_twist_);
    v.head<3>() = root_twist.linear();
    v.segment<3>(3) = root_twist.angular();
    Mat23 forces = Mat23::Zero();
    if (sensed) {
      for (int k = 0; k < 2; ++k)
        forces.row(k) = (sensor_rotation(k) *
                         wrenches->row(k).head<3>().transpose()).transpose();
    } else {
      const int n = int(contact[0]) + int(contact[1]);
      for (int k = 0; k < 2; ++k)
        if (contact[k]) forces(k, 2) = weight_ / n;
    }
    Eigen::Vector2d c(contact[0], contact[1]), t(trusted_[0], trusted_[1]);
    return Estimate{q, v, forces, c, t};
  }

  pin::Model model_;
  pin::Data data_;
  Vec qk_, vk_;
  Vec3 g_;
  int imu_ = 0;
  std::array<int, 2> soles_{0, 0};
  std::vector<int> ft_;
  std::array<double, 5> noise_{};
  Mat3 kin_cov_ = Mat3::Zero();
  double slip_speed_ = 0, slip_gate_ = 0, contact_limit_ = 0,
         contact_height_ = 0, observer_limit_ = 0, weight_ = 0;
  bool ready_ = false, has_t_ = false;
  double t_imu_ = 0;
  pin::SE3 root_in_imu_ = pin::SE3::Identity();
  pin::Motion imu_twist_ = pin::Motion::Zero();
  std::array<Vec3, 2> h_{Vec3::Zero(), Vec3::Zero()},
      hdot_{Vec3::Zero(), Vec3::Zero()};
};

}  // namespace est

using est::Estimate;
using est::EstimatorCore;

}  // namespace wbc
