// The Python bindings of wbc's compiled core (wbc.control._assembly): the
// one place Python meets the C++ of src/core (tick, tasks, contacts,
// constraints, the formulation, the estimator), src/qp_check.hpp and the QP
// drivers (src/proxqp.cpp, src/daqp_solver.cpp).
//
// The core holds its tasks and constraints as std::shared_ptr. Every class
// of the hierarchy uses pybind11's smart holder, and a Python subclass of
// any of them is built as its trampoline (PyTask, PyConstraint, Keep<T>,
// each a py::trampoline_self_life_support): a shared_ptr the core holds
// keeps the Python object, its attributes and its overrides alive, and
// the core hands the same object back (Assembly.tasks()). The core's C++
// errors become wbc.exceptions (ConfigError: InvalidConfig, StateError:
// InvalidState).

#include <algorithm>
#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <stdexcept>

#include <pybind11/pybind11.h>
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include "core/estimator.hpp"
#include "core/formulation.hpp"
#include "core/solver.hpp"
#include "qp_check.hpp"

namespace py = pybind11;
using namespace wbc;

namespace {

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

// A QP's arrays read by a solver (any row and element strides numpy gives).
ConstRowMap input_rows(const py::array_t<double>& a, const char* name) {
  if (a.ndim() != 2 || a.strides(1) != static_cast<py::ssize_t>(sizeof(double)))
    throw std::invalid_argument(std::string("Expected ") + name +
                                " as a 2-D array with contiguous rows");
  return ConstRowMap(a.data(), a.shape(0), a.shape(1),
                     Eigen::OuterStride<>(a.strides(0) / sizeof(double)));
}

ConstVecMap input_vec(const py::array_t<double>& a, const char* name) {
  if (a.ndim() != 1)
    throw std::invalid_argument(std::string("Expected ") + name +
                                " as a 1-D array");
  return ConstVecMap(a.data(), a.shape(0),
                     Eigen::InnerStride<>(a.strides(0) / sizeof(double)));
}

// A QP's arrays (a wbc.control.qp_backends.QpProblem's) as the core's maps.
QpArrays arrays(py::array_t<double> H, py::array_t<double> g,
                py::array_t<double> A, py::array_t<double> b,
                py::array_t<double> C, py::array_t<double> l,
                py::array_t<double> u, py::array_t<double> l_box,
                py::array_t<double> u_box) {
  return {row_map(H), row_map(A), row_map(C), vec_map(g), vec_map(b),
          vec_map(l), vec_map(u), vec_map(l_box), vec_map(u_box)};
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

void set_wbc_error(const char* cls, const char* what) {
  py::object exc = py::module_::import("wbc.exceptions").attr(cls);
  PyErr_SetString(exc.ptr(), what);
}

template <class T>
py::object ref(T& x, py::handle owner) {
  return py::cast(x, py::return_value_policy::reference_internal, owner);
}

}  // namespace

// ---------------------------------------------------------------------------
// Trampolines. Tasks and constraints written in Python: the loop calls
// their methods with writable views of the rows they own.
class PyTask : public Task, public py::trampoline_self_life_support {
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

class PyConstraint : public Constraint,
                     public py::trampoline_self_life_support {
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

// A built-in task or constraint subclassed in Python (the handles of
// wbc/control/tasks.py, constraints.py, contacts.py): nothing overridden,
// only the Python object kept alive with the C++ one.
template <class T>
class Keep : public T, public py::trampoline_self_life_support {
 public:
  using T::T;
};

// The formulation as Python holds it: the arrays it writes are kept alive
// here, not in the core.
class PyAssembly : public Assembly {
 public:
  using Assembly::Assembly;
  void bind_arrays(py::array_t<double> H, py::array_t<double> g,
                   py::array_t<double> A, py::array_t<double> b,
                   py::array_t<double> C, py::array_t<double> l,
                   py::array_t<double> u, py::array_t<double> l_box,
                   py::array_t<double> u_box) {
    bind(arrays(H, g, A, b, C, l, u, l_box, u_box));
    arrays_ = py::make_tuple(H, g, A, b, C, l, u, l_box, u_box);
  }
  // For Python's garbage collector: the Python objects the core's shared
  // pointers keep alive (a task written in Python may refer back to the
  // QP that holds this formulation). An object is visited only when every
  // owner of its C++ object is this formulation (a contact a wrench task
  // also holds is not: never more visits than references).
  int traverse(visitproc visit, void* arg) const {
    using Life = py::detail::smart_holder_type_caster_support::shared_ptr_trampoline_self_life_support;
    std::map<const Life*, std::pair<long, long>> held;  // (here, in all)
    for_each_held([&held](const auto& p) {
      if (const Life* d = std::get_deleter<Life>(p)) {
        auto& h = held[d];
        ++h.first;
        h.second = p.use_count();
      }
    });
    for (const auto& [life, h] : held)
      if (h.first == h.second) Py_VISIT(life->self);
    return 0;
  }
  py::object arrays_;
};

// The estimator (src/core/estimator.hpp); its tick's estimate as the tuple
// (q, v, forces, contact, trusted).
void bind_estimator(py::module_& m) {
  using est::Mat26;
  using est::Vec3;
  py::class_<EstimatorCore>(m, "EstimatorCore")
      .def(py::init<const Vec3&>(), py::arg("gravity"))
      .def("add_joint", &EstimatorCore::add_joint)
      .def("add_frame", &EstimatorCore::add_frame)
      .def("finalize", &EstimatorCore::finalize, py::arg("imu"),
           py::arg("soles"), py::arg("force_torque"), py::arg("noise"),
           py::arg("kinematic_noise"), py::arg("slip_speed"),
           py::arg("slip_gate"), py::arg("contact_force"),
           py::arg("contact_height"), py::arg("observer_force"),
           py::arg("weight"))
      .def("reset", &EstimatorCore::reset, py::arg("rotation"),
           py::arg("velocity"), py::arg("position"), py::arg("covariance"),
           py::arg("q_joints"), py::arg("v_joints"))
      .def("update",
           [](EstimatorCore& e, double t_imu, const Vec3& gyro,
              const Vec3& accel, const est::CRef& qj, const est::CRef& vj,
              const std::optional<Mat26>& wrenches, bool has_plan,
              const std::array<bool, 2>& stance,
              const std::array<double, 2>& rise,
              const std::array<double, 2>& load) {
             const Estimate r = e.update(t_imu, gyro, accel, qj, vj,
                                         wrenches, has_plan, stance, rise,
                                         load);
             return py::make_tuple(r.q, r.v, r.forces, r.contact,
                                   r.trusted);
           },
           py::arg("t_imu"),
           py::arg("gyro"), py::arg("accel"), py::arg("q_joints"),
           py::arg("v_joints"), py::arg("wrenches"), py::arg("has_plan"),
           py::arg("stance"), py::arg("rise"), py::arg("load"))
      .def("perturb", &EstimatorCore::perturb, py::arg("error"))
      .def("sole_in_imu", &EstimatorCore::sole_in_imu)
      .def_readonly("rotation", &EstimatorCore::R_)
      .def_readonly("velocity", &EstimatorCore::v_)
      .def_readonly("position", &EstimatorCore::p_)
      .def_readonly("gyro_bias", &EstimatorCore::bg_)
      .def_readonly("accel_bias", &EstimatorCore::ba_)
      .def_property_readonly("contacts", [](const EstimatorCore& e) {
        return py::make_tuple(e.d_[0], e.d_[1]);
      })
      .def_readonly("covariance", &EstimatorCore::P_)
      .def_readonly("in_contact", &EstimatorCore::in_contact_)
      .def_readonly("trusted", &EstimatorCore::trusted_);
}

namespace {

// DAQP as Python holds it: the arrays it reads are kept alive here.
class PyDaqp : public Daqp {
 public:
  using Daqp::Daqp;
  void bind_arrays(py::array_t<double> H, py::array_t<double> g,
                   py::array_t<double> A, py::array_t<double> b,
                   py::array_t<double> C, py::array_t<double> l,
                   py::array_t<double> u, py::array_t<double> l_box,
                   py::array_t<double> u_box) {
    bind({input_rows(H, "H"), input_rows(A, "A"), input_rows(C, "C"),
          input_vec(g, "g"), input_vec(b, "b"), input_vec(l, "l"),
          input_vec(u, "u"), input_vec(l_box, "l_box"),
          input_vec(u_box, "u_box")});
    arrays_ = py::make_tuple(H, g, A, b, C, l, u, l_box, u_box);
  }
  py::object arrays_;
};

void bind_solvers(py::module_& m) {
  m.attr("PROXSUITE_VERSION") = proxsuite_version();
  py::class_<ProxQp>(m, "ProxQp")
      .def(py::init<int, int, int, double, int, int, double>(),
           py::arg("n"), py::arg("n_eq"), py::arg("n_in"),
           py::arg("eps_abs"), py::arg("max_iter"), py::arg("max_iter_in"),
           py::arg("eps_primal_inf"))
      .def("init", &ProxQp::init)
      .def("update", &ProxQp::update)
      .def("solve", &ProxQp::solve)
      .def("set_initial_guess", &ProxQp::set_initial_guess)
      .def_property_readonly("x", [](py::object self) {
        // a read-only view, valid until the next solve
        return ref(self.cast<const ProxQp&>().x(), self); })
      .def_property_readonly("status", &ProxQp::status)
      .def_property_readonly("status_name", [](const ProxQp& q) {
        return std::string(q.status_name()); })
      .def_property_readonly("iterations", &ProxQp::iterations)
      .def_property_readonly("primal_residual", &ProxQp::primal_residual)
      .def_property_readonly("dual_residual", &ProxQp::dual_residual);

  m.attr("DAQP_VERSION") = DAQP_VERSION;
  py::class_<PyDaqp>(m, "Daqp")
      .def(py::init<int, int, int, double, int>(), py::arg("n"),
           py::arg("n_eq"), py::arg("n_in"), py::arg("primal_tol"),
           py::arg("iter_limit"))
      .def("bind", &PyDaqp::bind_arrays)
      .def("solve", &Daqp::solve)
      .def("reset", &Daqp::reset)
      .def_property_readonly("x", [](py::object self) {
        // a read-only view, valid until the next solve
        return ref(self.cast<const PyDaqp&>().x(), self); })
      .def_property_readonly("lam", [](py::object self) {
        return ref(self.cast<const PyDaqp&>().lam(), self); })
      .def_property_readonly("exitflag", &Daqp::exitflag)
      .def_property_readonly("status_name", [](const PyDaqp& d) {
        return std::string(d.status_name()); })
      .def_property_readonly("iterations", &Daqp::iterations)
      .def_property_readonly("cold_restarts", &Daqp::cold_restarts)
      .def_property_readonly("primal_tol", &Daqp::primal_tol);
}


void bind_qp_check(py::module_& m) {
  m.def("qp_finite", &wbc_qp::finite, py::arg("g"), py::arg("b"),
        py::arg("l"), py::arg("u"), py::arg("l_box"), py::arg("u_box"),
        "Whether g and every bound of a QP are finite.");
  m.def(
      "qp_violation",
      [](const wbc_qp::CheckMat& A, const wbc_qp::CheckVec& b,
         const wbc_qp::CheckMat& C, const wbc_qp::CheckVec& l,
         const wbc_qp::CheckVec& u, const wbc_qp::CheckVec& lb,
         const wbc_qp::CheckVec& ub,
         const Eigen::Ref<const Eigen::VectorXd>& x) {
        if (A.cols() != x.size() || C.cols() != x.size() ||
            b.size() != A.rows() || l.size() != C.rows() ||
            u.size() != C.rows() || lb.size() != x.size() ||
            ub.size() != x.size())
          throw std::invalid_argument(
              "Expected the arrays of one QP and an x of its size");
        const wbc_qp::Violation v = wbc_qp::violation(A, b, C, l, u, lb, ub, x);
        return std::make_pair(v.worst, std::string(wbc_qp::block_name(v.block)));
      },
      py::arg("A"), py::arg("b"), py::arg("C"), py::arg("l"), py::arg("u"),
      py::arg("l_box"), py::arg("u_box"), py::arg("x"),
      "(largest violation of the constraints by x in the rows' units, the "
      "name of its block: 'equality rows', 'inequality rows', 'bounds' or "
      "'none').");
}

}  // namespace

PYBIND11_MODULE(_assembly, m) {
  m.doc() = "The compiled core of wbc's task-space QP (src/core, bound in "
            "src/bindings.cpp)";
  m.attr("PINOCCHIO_VERSION") = PINOCCHIO_VERSION;
  m.attr("ROWS") = static_cast<int>(ROWS);
  m.attr("JOINTS") = static_cast<int>(JOINTS);
  m.attr("WRENCHES") = static_cast<int>(WRENCHES);
  m.attr("FALLBACK_CONTACT_WEIGHT") = FALLBACK_CONTACT_WEIGHT;
  bind_solvers(m);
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

  py::class_<Task, PyTask, py::smart_holder>(m, "Task")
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

  py::class_<MotionTask, Task, py::smart_holder>(m, "MotionTask")
      .def_property("kp", [](const MotionTask& t) { return t.kp_; },
                    [](MotionTask& t, double k) { t.kp_ = gain(k, "kp"); })
      .def_property("kd", [](const MotionTask& t) { return t.kd_; },
                    [](MotionTask& t, double k) { t.kd_ = gain(k, "kd"); })
      .def("compute_error", &MotionTask::error_of)
      .def("compute_jacobian", &MotionTask::jacobian)
      .def("compute_drift", &MotionTask::drift)
      .def("compute_reference", &MotionTask::reference);

  py::class_<ComTask, MotionTask, Keep<ComTask>, py::smart_holder>(m, "ComTask")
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

  py::class_<FrameTask, MotionTask, Keep<FrameTask>, py::smart_holder>(m, "FrameTask")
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

  py::class_<AngularMomentumTask, MotionTask, Keep<AngularMomentumTask>, py::smart_holder>(
      m, "AngularMomentumTask")
      .def(py::init<double, double>(), py::arg("kd"), py::arg("weight"))
      .def_property_readonly("momentum", [](const AngularMomentumTask& t) { return t.momentum_; })
      .def("_set_target", [](AngularMomentumTask& t, const Vec3& k) { t.momentum_ = k; });

  py::class_<PostureTask, MotionTask, Keep<PostureTask>, py::smart_holder>(m, "PostureTask")
      .def(py::init<const Tick&, const Vec&, double, double, double>(),
           py::arg("tick"), py::arg("q_target"), py::arg("kp"), py::arg("kd"),
           py::arg("weight"))
      .def_property_readonly("q_target", [](const PostureTask& t) { return t.q_target_; })
      .def("_set_target", [](PostureTask& t, const Vec& q) {
        t.set_target(q, static_cast<int>(t.q_target_.size())); });

  py::class_<InertialTorqueTask, Task, Keep<InertialTorqueTask>, py::smart_holder>(
      m, "InertialTorqueTask")
      .def(py::init<const std::vector<int>&, const Vec&, double>(),
           py::arg("columns"), py::arg("tau_max"), py::arg("weight"))
      .def_property_readonly("columns", [](const InertialTorqueTask& t) {
        Eigen::Matrix<long, Eigen::Dynamic, 1> c(t.columns_.size());
        for (size_t i = 0; i < t.columns_.size(); ++i) c[i] = t.columns_[i];
        return c; })
      .def_property_readonly("tau_max", [](const InertialTorqueTask& t) { return t.tau_max_; })
      .def("compute_jacobian", &InertialTorqueTask::jacobian, py::arg("tick"))
      .def("compute_error", [](const InertialTorqueTask& t, const Tick&) {
        return Vec(Vec::Zero(t.dim_)); }, py::arg("tick"))
      .def("compute_drift", [](const InertialTorqueTask& t, const Tick&) {
        return Vec(Vec::Zero(t.dim_)); }, py::arg("tick"))
      .def("compute_reference", [](const InertialTorqueTask& t, const Tick&) {
        return Vec(Vec::Zero(t.dim_)); }, py::arg("tick"));

  py::class_<WrenchTask, Task, py::smart_holder>(m, "WrenchTask")
      .def("compute_jacobian", [](WrenchTask& t, Tick& tick, int columns) {
        if (columns < 0) throw ConfigError("Expected columns >= 0");
        return t.jacobian(tick, columns); },
        py::arg("tick"), py::arg("columns"))
      .def("compute_error", [](WrenchTask& t, Tick& tick) {
        RowMat J = t.jacobian(tick, static_cast<int>(tick.wrenches_.size()));
        return Vec(J * tick.wrenches_); });

  py::class_<WrenchRegularizationTask, WrenchTask, Keep<WrenchRegularizationTask>, py::smart_holder>(m, "WrenchRegularizationTask")
      .def(py::init<Contacts, std::vector<RowMat>, double>(), py::arg("contacts"),
           py::arg("metrics"), py::arg("weight"))
      .def_property_readonly("contacts", [](const WrenchRegularizationTask& t) {
        return t.contacts_; })
      .def_property_readonly("metrics", [](const WrenchRegularizationTask& t) {
        return t.metrics_; });

  py::class_<LoadShareTask, WrenchTask, Keep<LoadShareTask>, py::smart_holder>(m, "LoadShareTask")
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

  py::class_<ContactForceTask, WrenchTask, Keep<ContactForceTask>, py::smart_holder>(
      m, "ContactForceTask")
      .def(py::init<std::shared_ptr<Contact>, double>(), py::arg("contact"),
           py::arg("weight"))
      .def_property_readonly("contact", [](const ContactForceTask& t) { return t.contact_; })
      .def_property_readonly("target", [](const ContactForceTask& t) { return t.target_; })
      .def("_set_target", [](ContactForceTask& t, const Vec& f) {
        check_size(f.size(), t.dim_, "contact force target");
        t.target_ = f; });

  py::class_<Constraint, PyConstraint, py::smart_holder>(m, "Constraint")
      .def(py::init<std::string>(), py::arg("name"))
      .def_property_readonly("name", [](const Constraint& c) { return c.name_; })
      .def("n_eq", &Constraint::n_eq)
      .def("n_in", &Constraint::n_in);

  py::class_<Contact, Constraint, py::smart_holder>(m, "Contact")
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

  py::class_<SoleContact, Contact, Keep<SoleContact>, py::smart_holder>(m, "SoleContact")
      .def(py::init<const std::string&, int, const Cone&, double, double>(),
           py::arg("name"), py::arg("frame_id"), py::arg("wrench_cone"),
           py::arg("kp"), py::arg("kd"))
      .def_property_readonly("wrench_cone", [](const SoleContact& c) { return c.cone_; });

  py::class_<PointContact, Contact, Keep<PointContact>, py::smart_holder>(m, "PointContact")
      .def(py::init<const std::string&, int, const RowMat&, const Mat3&, double,
                    double>(),
           py::arg("name"), py::arg("frame_id"), py::arg("friction_cone"),
           py::arg("surface_rotation"), py::arg("kp"), py::arg("kd"))
      .def_property_readonly("friction_cone", [](const PointContact& c) { return c.cone_; })
      .def_property_readonly("surface_rotation", [](const PointContact& c) {
        return c.surface_R_; });

  py::class_<FloatingBaseDynamics, Constraint, Keep<FloatingBaseDynamics>, py::smart_holder>(
      m, "FloatingBaseDynamics")
      .def(py::init<>());
  py::class_<TorqueLimits, Constraint, Keep<TorqueLimits>, py::smart_holder>(m, "TorqueLimits")
      .def(py::init<const Vec&>(), py::arg("tau_max"))
      .def_property_readonly("tau_max", [](const TorqueLimits& c) { return c.tau_max_; });
  py::class_<JointLimits, Constraint, Keep<JointLimits>, py::smart_holder>(m, "JointLimits")
      .def(py::init<const Vec&, const Vec&, const Vec&, double, double>(),
           py::arg("q_min"), py::arg("q_max"), py::arg("v_max"),
           py::arg("position_horizon"), py::arg("velocity_horizon"))
      .def_property_readonly("q_min", [](const JointLimits& c) { return c.q_lo_; })
      .def_property_readonly("q_max", [](const JointLimits& c) { return c.q_hi_; })
      .def_property_readonly("v_max", [](const JointLimits& c) { return c.v_max_; })
      .def_property_readonly("position_horizon", [](const JointLimits& c) { return c.Tp_; })
      .def_property_readonly("velocity_horizon", [](const JointLimits& c) { return c.Tv_; });

  py::class_<PyAssembly>(m, "Assembly", py::custom_type_setup([](PyHeapTypeObject* heap) {
    auto* type = &heap->ht_type;
    type->tp_flags |= Py_TPFLAGS_HAVE_GC;
    type->tp_traverse = [](PyObject* self, visitproc visit, void* arg) {
      Py_VISIT(Py_TYPE(self));
      if (py::detail::is_holder_constructed(self))
        return py::cast<const PyAssembly&>(py::handle(self)).traverse(visit, arg);
      return 0;
    };
    type->tp_clear = [](PyObject* self) {
      if (py::detail::is_holder_constructed(self))
        py::cast<PyAssembly&>(py::handle(self)).clear();
      return 0;
    };
  }))
      .def(py::init<std::shared_ptr<Tick>>(), py::arg("tick"))
      .def("add_contact", &Assembly::add_contact, py::arg("contact"))
      .def("remove_contact", &Assembly::remove_contact, py::arg("contact"))
      .def("contacts", &Assembly::contacts)
      .def("add_task", &Assembly::add_task, py::arg("task"))
      .def("remove_task", &Assembly::remove_task, py::arg("task"))
      .def("add_constraint", &Assembly::add_constraint, py::arg("constraint"))
      .def("remove_constraint", &Assembly::remove_constraint,
           py::arg("constraint"))
      .def("tasks", &Assembly::tasks)
      .def("constraints", &Assembly::constraints)
      .def("rows_of", [](const PyAssembly& a, const std::shared_ptr<Constraint>& c) {
        const RowBlock r = a.rows_of(c);
        return py::make_tuple(r.eq0, r.n_eq, r.in0, r.n_in); },
        py::arg("constraint"))
      .def("sizes", [](const PyAssembly& a) {
        const auto s = a.sizes();
        return py::make_tuple(s[0], s[1], s[2]); })
      .def("bind", &PyAssembly::bind_arrays, py::arg("H"), py::arg("g"),
           py::arg("A"), py::arg("b"), py::arg("C"), py::arg("l"),
           py::arg("u"), py::arg("l_box"), py::arg("u_box"))
      .def("assemble", &Assembly::assemble)
      .def("check", [](PyAssembly& a, const Eigen::Ref<const Vec>& x) {
        const wbc_qp::Violation v = a.check(x);
        return std::make_pair(v.worst, std::string(wbc_qp::block_name(v.block))); },
        py::arg("x"))
      .def("torques", [](PyAssembly& a, const Eigen::Ref<const Vec>& x,
                         py::array_t<double> out) {
        VecMap o = vec_map(out);
        const Vec& tau = a.torques(x);
        check_size(o.size(), tau.size(), "torques");
        o = tau; }, py::arg("x"), py::arg("out"))
      .def("fallback_n_eq", &Assembly::fallback_n_eq)
      .def("fallback", [](const PyAssembly& a, py::array_t<double> H,
                          py::array_t<double> g, py::array_t<double> A,
                          py::array_t<double> b, py::array_t<double> C,
                          py::array_t<double> l, py::array_t<double> u,
                          py::array_t<double> l_box, py::array_t<double> u_box) {
        a.fallback(arrays(H, g, A, b, C, l, u, l_box, u_box)); },
        py::arg("H"), py::arg("g"), py::arg("A"), py::arg("b"), py::arg("C"),
        py::arg("l"), py::arg("u"), py::arg("l_box"), py::arg("u_box"));
}
