// Contacts: the base of every constraint (Constraint: a block of equality
// and inequality rows it writes whole) and the rigid contacts, constraints
// that also own variables of x (SoleContact: a 6-D wrench in its sole's
// wrench cone; PointContact: a 3-D force in a friction pyramid).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "common.hpp"
#include "tick.hpp"

namespace wbc {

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
inline void contact_columns(Tick& t, const Contacts* cs, RRef rows,
                            int first, int count) {
  if (!cs) return;
  for (const auto& c : *cs)
    if (c->active_) c->dynamics_columns(t, rows, first, count);
}

}  // namespace wbc
