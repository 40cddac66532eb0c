// The formulation: the registered tasks and constraints, the QP's arrays
// (bound to the caller's memory), the loop that writes them, the check of
// a solution, its torques and the reduced fallback problem.
#pragma once

#include <algorithm>
#include <array>
#include <memory>
#include <string>
#include <vector>

#include "../qp_check.hpp"
#include "common.hpp"
#include "constraints.hpp"
#include "contacts.hpp"
#include "tasks.hpp"
#include "tick.hpp"

namespace wbc {

// Weight of the contact accelerations in the fallback objective (relaxed
// from equalities; the CoM task weighs 1e4).
constexpr double FALLBACK_CONTACT_WEIGHT = 1e6;

// A dense QP in the caller's memory (row-major matrices, contiguous rows):
//   min 1/2 x' H x + g' x  s.t.  A x = b,  l <= C x <= u,  lb <= x <= ub
struct QpArrays {
  RowMap H, A, C;
  VecMap g, b, l, u, lb, ub;
  // Whether the arrays have the sizes (n, n_eq, n_in).
  bool has_sizes(int n, int n_eq, int n_in) const {
    return H.rows() == n && H.cols() == n && g.size() == n &&
           A.rows() == n_eq && A.cols() == n && b.size() == n_eq &&
           C.rows() == n_in && C.cols() == n && l.size() == n_in &&
           u.size() == n_in && lb.size() == n && ub.size() == n;
  }
  static QpArrays none() {
    const Eigen::OuterStride<> s(1);
    return {RowMap(nullptr, 0, 0, s), RowMap(nullptr, 0, 0, s),
            RowMap(nullptr, 0, 0, s), VecMap(nullptr, 0), VecMap(nullptr, 0),
            VecMap(nullptr, 0), VecMap(nullptr, 0), VecMap(nullptr, 0),
            VecMap(nullptr, 0)};
  }
};

// (first equality row, n_eq, first inequality row, n_in) of a constraint.
struct RowBlock {
  int eq0, n_eq, in0, n_in;
};

// The formulation: the registered tasks, constraints and contacts (shared
// with their owners), the QP's arrays, the loop that writes them, the
// check of a solution against them, its torques, and the reduced problem
// that always has a solution.
class Assembly {
 public:
  explicit Assembly(std::shared_ptr<Tick> tick) : tick_(std::move(tick)) {
    tick_->require_ready();
    nv_ = tick_->model_.nv;
    columns();
    tau_ = Vec::Zero(nv_ - 6);
  }
  virtual ~Assembly() {
    for (auto& c : contacts_) c->column_ = c->wcol_ = -1;
  }
  Assembly(const Assembly&) = delete;
  Assembly& operator=(const Assembly&) = delete;

  // A contact: its variables after the others' (x grows by its dim), its
  // rows after the other constraints'.
  void add_contact(const std::shared_ptr<Contact>& c) {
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
      insert_constraint(c, c);
    } catch (...) {
      contacts_.pop_back();
      c->column_ = c->wcol_ = -1;
      columns();
      throw;
    }
  }
  void remove_contact(const std::shared_ptr<Contact>& c) {
    auto it = std::find(contacts_.begin(), contacts_.end(), c);
    if (it == contacts_.end())
      throw ConfigError("Contact '" + c->name_ + "' is not in the QP");
    contacts_.erase(it);
    c->column_ = c->wcol_ = -1;
    columns();
    erase_constraint(c);
  }

  void add_task(const std::shared_ptr<Task>& t) {
    for (const auto& e : tasks_)
      if (e == t)
        throw ConfigError("Task '" + t->name_ + "' is already in the QP");
    tasks_.push_back(t);
    resize_rows();
  }
  void remove_task(const std::shared_ptr<Task>& t) {
    for (auto it = tasks_.begin(); it != tasks_.end(); ++it)
      if (*it == t) {
        tasks_.erase(it);
        resize_rows();
        return;
      }
    std::string s = "[";
    for (size_t i = 0; i < tasks_.size(); ++i)
      s += (i ? ", '" : "'") + tasks_[i]->name_ + "'";
    throw ConfigError("Task '" + t->name_ +
                      "' is not in the QP: expected one of " + s + "]");
  }
  void add_constraint(const std::shared_ptr<Constraint>& c) {
    if (std::dynamic_pointer_cast<Contact>(c))
      throw ConfigError("Constraint '" + c->name_ +
                        "' is a contact: add it with add_contact");
    insert_constraint(c, nullptr);
  }
  void remove_constraint(const std::shared_ptr<Constraint>& c) {
    if (std::dynamic_pointer_cast<Contact>(c))
      throw ConfigError("Constraint '" + c->name_ +
                        "' is a contact: remove it with remove_contact");
    erase_constraint(c);
  }
  // In registration order (the contacts: their columns' order).
  const Contacts& contacts() const { return contacts_; }
  const std::vector<std::shared_ptr<Task>>& tasks() const { return tasks_; }
  std::vector<std::shared_ptr<Constraint>> constraints() const {
    std::vector<std::shared_ptr<Constraint>> out;
    for (const auto& e : constraints_) out.push_back(e.ptr);
    return out;
  }
  RowBlock rows_of(const std::shared_ptr<Constraint>& c) const {
    for (const auto& e : constraints_)
      if (e.ptr == c) return {e.eq0, e.n_eq, e.in0, e.n_in};
    throw ConfigError("Constraint '" + c->name_ + "' is not in the QP");
  }
  // (n, n_eq, n_in)
  std::array<int, 3> sizes() const { return {n_, n_eq_, n_in_}; }

  // Write into these arrays from now on (the caller keeps them alive).
  void bind(const QpArrays& q) {
    if (!q.has_sizes(n_, n_eq_, n_in_)) throw sizes_error("QpProblem", n_eq_);
    q_.~QpArrays();
    new (&q_) QpArrays(q);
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
      Task& task = *e;
      if (task.kind_ != ROWS || !task.engaged()) continue;
      const int m = task.dim_;
      task.write(t, Jt_.middleRows(k, m), rt_.segment(k, m));
      k += m;
    }
    q_.H.setZero();
    q_.g.setZero();
    auto Hv = q_.H.topLeftCorner(nv_, nv_);
    Hv.noalias() = Jt_.topRows(k).transpose() * Jt_.topRows(k);
    q_.g.head(nv_).noalias() = -(Jt_.topRows(k).transpose() * rt_.head(k));
    const int nw = n_ - nv_;
    for (auto& e : tasks_) {
      Task& task = *e;
      if (task.kind_ == ROWS || !task.engaged()) continue;
      if (task.kind_ == JOINTS)
        task.add_objective(t, Hv, q_.g.head(nv_));
      else
        task.add_objective(t, q_.H.bottomRightCorner(nw, nw), q_.g.tail(nw));
    }
    q_.lb.setConstant(-BIG);
    q_.ub.setConstant(BIG);
    for (auto& e : constraints_)
      e.ptr->fill(t, q_.A.middleRows(e.eq0, e.n_eq),
                  q_.b.segment(e.eq0, e.n_eq), q_.C.middleRows(e.in0, e.n_in),
                  q_.l.segment(e.in0, e.n_in), q_.u.segment(e.in0, e.n_in),
                  q_.lb, q_.ub);
    return wbc_qp::finite(q_.g, q_.b, q_.l, q_.u, q_.lb, q_.ub);
  }

  // The largest violation of the bound problem's rows by x, in the rows'
  // own units (|A x - b|, the excess of C x over [l, u] and of x over the
  // boxes), and its block (qp_check.hpp).
  wbc_qp::Violation check(const Eigen::Ref<const Vec>& x) {
    if (!bound_) throw ConfigError("Call bind() first");
    check_size(x.size(), n_, "x");
    x_ = x;  // as the torques' (below)
    return wbc_qp::violation(q_.A, q_.b, q_.C, q_.l, q_.u, q_.lb, q_.ub, x_);
  }

  // The joint torques of x at the tick: tau = M_j dv + h_j - sum J_j^T w
  // (the joint rows of the dynamics, the active contacts' variables).
  const Vec& torques(const Eigen::Ref<const Vec>& x) {
    check_size(x.size(), n_, "x");
    // x lives in numpy memory: Eigen's kernels peel by address, so sums
    // over it could differ in the last bits between processes; the
    // torques go to the plant, so they are computed from Eigen's own
    // (aligned) copy: the same in every process
    x_ = x;
    const Tick& t = *tick_;
    const int nj = nv_ - 6;
    tau_.noalias() = t.data_.M.bottomRows(nj) * x_.head(nv_);
    tau_ += t.data_.nle.tail(nj);
    for (const auto& c : contacts_)
      if (c->active_) c->subtract_torques(*tick_, tau_, x_);
    return tau_;
  }

  // Equality rows of the fallback problem: the active contacts' move into
  // the objective.
  int fallback_n_eq() const {
    int m = n_eq_;
    for (const auto& e : constraints_)
      if (e.contact && e.contact->active_) m -= e.n_eq;
    return m;
  }
  // The reduced problem of the last assemble() into `f`, sizes (n,
  // fallback_n_eq(), n_in): the active contacts' equality rows
  // A_c dv = b_c become the objective's w |A_c dv - b_c|^2
  // (w = FALLBACK_CONTACT_WEIGHT), the joint-limit boxes are dropped;
  // the floating-base dynamics, the cones, the torque limits and a
  // removed contact's zero wrench stay. The free fall satisfies every
  // row, so it always has a solution.
  void fallback(QpArrays f) const {
    if (!bound_) throw ConfigError("Call bind() first");
    const int m = fallback_n_eq();
    if (!f.has_sizes(n_, m, n_in_)) throw sizes_error("fallback problem", m);
    f.H = q_.H;
    f.g = q_.g;
    const double w = FALLBACK_CONTACT_WEIGHT;
    int k = 0;
    for (const auto& e : constraints_) {
      if (e.contact && e.contact->active_) {
        const auto Ac = q_.A.block(e.eq0, 0, e.n_eq, nv_);
        f.H.topLeftCorner(nv_, nv_).noalias() += w * (Ac.transpose() * Ac);
        f.g.head(nv_).noalias() -=
            w * (Ac.transpose() * q_.b.segment(e.eq0, e.n_eq));
      } else {
        f.A.middleRows(k, e.n_eq) = q_.A.middleRows(e.eq0, e.n_eq);
        f.b.segment(k, e.n_eq) = q_.b.segment(e.eq0, e.n_eq);
        k += e.n_eq;
      }
    }
    f.C = q_.C;
    f.l = q_.l;
    f.u = q_.u;
    f.lb.setConstant(-BIG);
    f.ub.setConstant(BIG);
  }

  // Unregister every task, constraint and contact.
  void clear() {
    tasks_.clear();
    for (auto& e : constraints_) e.ptr->attach(nullptr);
    constraints_.clear();
    for (auto& c : contacts_) c->column_ = c->wcol_ = -1;
    contacts_.clear();
    columns();
    resize_rows();
    offsets();
  }

  // f(p) for every shared pointer the formulation holds (its tasks,
  // contacts and constraints), for an owner that counts them.
  template <class F>
  void for_each_held(F&& f) const {
    for (const auto& t : tasks_) f(t);
    for (const auto& c : contacts_) f(c);
    for (const auto& e : constraints_) {
      f(e.ptr);
      if (e.contact) f(e.contact);
    }
  }

  std::shared_ptr<Tick> tick_;

 private:
  struct CEntry {
    std::shared_ptr<Constraint> ptr;
    std::shared_ptr<Contact> contact;  // the same when it is a contact
    int n_eq, n_in, eq0, in0;
  };
  ConfigError sizes_error(const char* what, int n_eq) const {
    return ConfigError(std::string("Expected a ") + what +
                       " of sizes (n, n_eq, n_in) = (" + std::to_string(n_) +
                       ", " + std::to_string(n_eq) + ", " +
                       std::to_string(n_in_) + ")");
  }
  void insert_constraint(const std::shared_ptr<Constraint>& c,
                         const std::shared_ptr<Contact>& contact) {
    for (const auto& e : constraints_)
      if (e.ptr == c)
        throw ConfigError("Constraint '" + c->name_ + "' is already in the QP");
    const int m_eq = c->n_eq(), m_in = c->n_in();
    if (m_eq < 0 || m_in < 0)
      throw ConfigError("Constraint '" + c->name_ + "' has negative row counts");
    constraints_.push_back({c, contact, m_eq, m_in, 0, 0});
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
    std::string s = "[";
    for (size_t i = 0; i < constraints_.size(); ++i)
      s += (i ? ", '" : "'") + constraints_[i].ptr->name_ + "'";
    throw ConfigError("Constraint '" + c->name_ +
                      "' is not in the QP: expected one of " + s + "]");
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
      if (e->kind_ == ROWS) m += e->dim_;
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

  Contacts contacts_;
  std::vector<std::shared_ptr<Task>> tasks_;
  std::vector<CEntry> constraints_;
  int nv_ = 0, n_ = 0, n_eq_ = 0, n_in_ = 0;
  bool bound_ = false;
  RowMat Jt_;
  Vec rt_, x_, tau_;
  QpArrays q_ = QpArrays::none();
};

}  // namespace wbc
