// The tick: the controller's Pinocchio model (rebuilt from the Python
// model, model_copy.hpp), its one data and the measured state. The pass
// (update) runs once a tick; frame terms are computed on first use in a
// tick and kept until the next update.
#pragma once

#include <vector>

#include <pinocchio/multibody.hpp>
#include <pinocchio/algorithm/model.hpp>
#include <pinocchio/algorithm/compute-all-terms.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/center-of-mass.hpp>
#include <pinocchio/algorithm/centroidal.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/spatial.hpp>

#include "common.hpp"
#include "model_copy.hpp"

namespace wbc {

namespace pin = pinocchio;
constexpr pin::ReferenceFrame LWA = pin::LOCAL_WORLD_ALIGNED;

class Tick {
 public:
  explicit Tick(const Vec3& gravity) {
    model_.gravity.linear(gravity);
    model_.gravity.angular().setZero();
  }

  // Append a joint (model_copy.hpp add_joint) or a frame (add_frame),
  // before finalize().
  int add_joint(int kind, int parent, const Mat4& placement, const Vec3& axis,
                double mass, const Vec3& lever, const Mat3& inertia,
                const std::string& name) {
    if (ready_) throw ConfigError("Expected joints before finalize()");
    return wbc::add_joint(model_, kind, parent, placement, axis, mass, lever,
                          inertia, name);
  }
  int add_frame(const std::string& name, int parent_joint, int parent_frame,
                const Mat4& placement, int type) {
    if (ready_) throw ConfigError("Expected frames before finalize()");
    return wbc::add_frame(model_, name, parent_joint, parent_frame,
                          placement, type);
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

}  // namespace wbc
