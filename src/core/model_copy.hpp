// A Pinocchio model rebuilt joint by joint and frame by frame from the
// Python model (wbc/control/tick.py copy_model), for the tick (tick.hpp)
// and the estimator (src/core/estimator.hpp): one definition of the copy.
#pragma once

#include <string>

#include <pinocchio/multibody.hpp>
#include <pinocchio/spatial.hpp>

#include "common.hpp"

namespace wbc {

// Append a joint (after its parent) to `model`: kind 0 free flyer, 1/2/3
// revolute about x/y/z, 4 revolute about `axis`; `placement` joint to
// parent (4x4); the joint's whole inertia (mass [kg], COM lever [m],
// rotational inertia about the COM [kg m^2]). Returns its index.
inline int add_joint(pinocchio::Model& model, int kind, int parent,
                     const Mat4& placement, const Vec3& axis, double mass,
                     const Vec3& lever, const Mat3& inertia,
                     const std::string& name) {
  namespace pin = pinocchio;
  if (parent < 0 || parent >= model.njoints)
    throw ConfigError("Expected a parent joint already added, got " +
                      std::to_string(parent));
  pin::SE3 M(placement.topLeftCorner<3, 3>(),
             placement.topRightCorner<3, 1>());
  pin::JointIndex j;
  switch (kind) {
    case 0: j = model.addJoint(parent, pin::JointModelFreeFlyer(), M, name); break;
    case 1: j = model.addJoint(parent, pin::JointModelRX(), M, name); break;
    case 2: j = model.addJoint(parent, pin::JointModelRY(), M, name); break;
    case 3: j = model.addJoint(parent, pin::JointModelRZ(), M, name); break;
    case 4: j = model.addJoint(parent, pin::JointModelRevoluteUnaligned(axis), M, name); break;
    default: throw ConfigError("Unknown joint kind " + std::to_string(kind));
  }
  model.appendBodyToJoint(j, pin::Inertia(mass, lever, inertia),
                          pin::SE3::Identity());
  return static_cast<int>(j);
}

// Append a frame (in the Python model's order, so that ids agree).
inline int add_frame(pinocchio::Model& model, const std::string& name,
                     int parent_joint, int parent_frame,
                     const Mat4& placement, int type) {
  namespace pin = pinocchio;
  pin::SE3 M(placement.topLeftCorner<3, 3>(),
             placement.topRightCorner<3, 1>());
  return static_cast<int>(model.addFrame(
      pin::Frame(name, parent_joint, parent_frame, M,
                 static_cast<pin::FrameType>(type)),
      false));
}

}  // namespace wbc
