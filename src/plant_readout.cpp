// The plants' per-step readout in one compiled call: wbc.simulation._readout.
//
// Before `mj_step`, the torques' check and saturation into MuJoCo's ctrl.
// After it, the MuJoCo plant turns MuJoCo's contacts into the sole
// slots' forces, normal forces and points and the touch points' forces,
// the slots in contact, the slots' centre of pressure (the measured ZMP)
// and MuJoCo's
// (qpos, qvel) into Pinocchio's (q, v). Doing it in NumPy took about 70
// small calls (1-2 us each right after `mj_step`, whose work leaves the
// caches cold); here it is one call on MuJoCo's own arrays, read in
// place (strided views: no copy).
//
// The rules are those documented in wbc/simulation/mujoco_plant.py
// (`MujocoPlant._read_contacts`); the centre of pressure is the one of
// both plants (wbc/simulation/plant_base.py, `centre_of_pressure`), defined
// here once. No MuJoCo or Pinocchio header: only the arrays.

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

namespace py = pybind11;

namespace {

using Arr = py::array_t<double, 0>;  // no conversion: MuJoCo's own float64
using IArr = py::array_t<int, 0>;    // MuJoCo's int32 (contact.geom)
using LArr = py::array_t<long long, py::array::forcecast>;
using CArr = py::array_t<double, py::array::c_style | py::array::forcecast>;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// The point of the plane z = z_bar where the point forces' wrench has no
// horizontal moment; flat: the vertical-force-weighted mean of the points.
// NaN when the total vertical force is below min_normal [N].
void centre_of_pressure(int n, const double* points, const double* forces,
                        bool flat, double min_normal, double* zmp) {
  double total = 0.0;
  for (int i = 0; i < n; ++i) total += forces[3 * i + 2];
  if (!(total >= min_normal)) {
    zmp[0] = zmp[1] = kNaN;
    return;
  }
  double x = 0.0, y = 0.0;
  for (int i = 0; i < n; ++i) {
    x += forces[3 * i + 2] * points[3 * i];
    y += forces[3 * i + 2] * points[3 * i + 1];
  }
  if (!flat) {
    double z_bar = 0.0;
    for (int i = 0; i < n; ++i)
      z_bar += forces[3 * i + 2] * points[3 * i + 2];
    z_bar /= total;
    for (int i = 0; i < n; ++i) {
      const double dz = points[3 * i + 2] - z_bar;
      x -= dz * forces[3 * i];
      y -= dz * forces[3 * i + 1];
    }
  }
  zmp[0] = x / total;
  zmp[1] = y / total;
}

// Pinocchio's (q, v) of MuJoCo's (qpos, qvel): the index maps, and the
// base's linear velocity from the world frame to the base frame (by the
// conjugate of the base quaternion, w x y z at qpos[3:7]).
void to_pinocchio(const double* qp, const double* qv,
                  const std::vector<long long>& q_from_mj,
                  const std::vector<long long>& v_from_mj, double* q,
                  double* v) {
  for (size_t i = 0; i < q_from_mj.size(); ++i) q[i] = qp[q_from_mj[i]];
  for (size_t i = 0; i < v_from_mj.size(); ++i) v[i] = qv[v_from_mj[i]];
  const double w = qp[3], x = -qp[4], y = -qp[5], z = -qp[6];
  const double a[3] = {v[0], v[1], v[2]};
  // t = 2 u x a; a' = a + w t + u x t (u = (x, y, z), unit quaternion)
  const double t0 = 2.0 * (y * a[2] - z * a[1]);
  const double t1 = 2.0 * (z * a[0] - x * a[2]);
  const double t2 = 2.0 * (x * a[1] - y * a[0]);
  v[0] = a[0] + w * t0 + (y * t2 - z * t1);
  v[1] = a[1] + w * t1 + (z * t0 - x * t2);
  v[2] = a[2] + w * t2 + (x * t1 - y * t0);
}

// The torques of a step, saturated: out = clip(tau, -tau_max, tau_max),
// written into MuJoCo's ctrl and into `applied`. False (nothing written)
// unless tau has the limits' shape (n,) and finite entries.
bool saturate(const py::array_t<double, 0>& tau, const double* tau_max,
              double* ctrl, double* applied, py::ssize_t n) {
  if (tau.ndim() != 1 || tau.shape(0) != n) return false;
  auto t = tau.unchecked<1>();
  double sum = 0.0;
  for (py::ssize_t i = 0; i < n; ++i) sum += t(i);
  if (!std::isfinite(sum)) return false;
  for (py::ssize_t i = 0; i < n; ++i) {
    const double x = t(i) < -tau_max[i] ? -tau_max[i]
                     : t(i) > tau_max[i] ? tau_max[i] : t(i);
    ctrl[i] = applied[i] = x;
  }
  return true;
}

void check(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument(what);
}

std::vector<long long> indices(const LArr& a, const char* what) {
  check(a.ndim() == 1, std::string("expected ") + what + " of one axis");
  std::vector<long long> out(a.data(), a.data() + a.size());
  return out;
}

class MujocoReadout {
 public:
  MujocoReadout(LArr foot_bodies, Arr homes_in_body, LArr foot_of_geom,
                LArr touch_of_geom, bool floor_only, bool flat,
                LArr q_from_mj, LArr v_from_mj, double min_normal,
                double contact_threshold)
      : floor_only_(floor_only), flat_(flat), min_normal_(min_normal),
        threshold_(contact_threshold) {
    bodies_ = indices(foot_bodies, "foot_bodies");
    check(bodies_.size() == 2, "expected 2 foot bodies");
    check(homes_in_body.ndim() == 3 && homes_in_body.shape(0) == 2 &&
              homes_in_body.shape(2) == 3,
          "expected homes_in_body of shape (2, n, 3)");
    per_foot_ = static_cast<int>(homes_in_body.shape(1));
    n_ = 2 * per_foot_;
    auto h = homes_in_body.unchecked<3>();
    homes_.resize(3 * n_);
    for (int k = 0; k < 2; ++k)
      for (int i = 0; i < per_foot_; ++i)
        for (int j = 0; j < 3; ++j)
          homes_[3 * (k * per_foot_ + i) + j] = h(k, i, j);
    foot_of_geom_ = indices(foot_of_geom, "foot_of_geom");
    touch_of_geom_ = indices(touch_of_geom, "touch_of_geom");
    check(touch_of_geom_.size() == foot_of_geom_.size(),
          "expected foot_of_geom and touch_of_geom of one length");
    n_touch_ = 0;
    for (auto t : touch_of_geom_)
      if (t + 1 > n_touch_) n_touch_ = static_cast<int>(t + 1);
    q_from_mj_ = indices(q_from_mj, "q_from_mj");
    v_from_mj_ = indices(v_from_mj, "v_from_mj");
    check(q_from_mj_.size() >= 7 && v_from_mj_.size() >= 6,
          "expected a free-flyer state");
    forces_ = Arr({n_, 3});
    normal_ = Arr(n_);
    in_contact_ = py::array_t<bool>(n_);
    points_ = Arr({n_, 3});
    touch_ = Arr({n_touch_, 3});
    zmp_ = Arr(2);
    q_ = Arr(static_cast<py::ssize_t>(q_from_mj_.size()));
    v_ = Arr(static_cast<py::ssize_t>(v_from_mj_.size()));
  }

  // The slots' home points in the world (no force anywhere), from the
  // feet's body poses; the zmp NaN.
  void clear(const Arr& xmat, const Arr& xpos) {
    homes(xmat, xpos);
    std::fill_n(forces_.mutable_data(), 3 * n_, 0.0);
    std::fill_n(normal_.mutable_data(), n_, 0.0);
    std::fill_n(in_contact_.mutable_data(), n_, false);
    std::fill_n(touch_.mutable_data(), 3 * n_touch_, 0.0);
    zmp_.mutable_data()[0] = zmp_.mutable_data()[1] = kNaN;
  }

  // One step's readout. Returns false (and writes nothing) when qpos or
  // qvel holds a non-finite value.
  bool read(int ncon, int nefc, const Arr& efc_force, const IArr& geom,
            const Arr& frame, const Arr& pos, const Arr& xmat,
            const Arr& xpos, const Arr& qpos, const Arr& qvel) {
    const double* qp = qpos.data();
    const double* qv = qvel.data();
    check(qpos.ndim() == 1 && qvel.ndim() == 1 &&
              static_cast<size_t>(qpos.shape(0)) == q_from_mj_.size() &&
              static_cast<size_t>(qvel.shape(0)) == v_from_mj_.size(),
          "expected qpos and qvel of the model's sizes");
    double sum = 0.0;
    for (py::ssize_t i = 0; i < qpos.shape(0); ++i) sum += qp[i];
    for (py::ssize_t i = 0; i < qvel.shape(0); ++i) sum += qv[i];
    if (!std::isfinite(sum)) return false;
    contacts(ncon, nefc, efc_force, geom, frame, pos, xmat, xpos);
    const double* N = normal_.data();
    bool* C = in_contact_.mutable_data();
    for (int s = 0; s < n_; ++s) C[s] = N[s] > threshold_;
    centre_of_pressure(n_, points_.data(), forces_.data(), flat_,
                       min_normal_, zmp_.mutable_data());
    state(qp, qv);
    return true;
  }

  py::array forces() const { return forces_; }
  py::array normal_forces() const { return normal_; }
  py::array in_contact() const { return in_contact_; }
  py::array points() const { return points_; }
  py::array touch_forces() const { return touch_; }
  py::array zmp() const { return zmp_; }
  py::array q() const { return q_; }
  py::array v() const { return v_; }

 private:
  void homes(const Arr& xmat, const Arr& xpos) {
    auto R = xmat.unchecked<2>();
    auto p = xpos.unchecked<2>();
    double* out = points_.mutable_data();
    for (int k = 0; k < 2; ++k) {
      const auto b = bodies_[k];
      for (int i = 0; i < per_foot_; ++i) {
        const double* h = &homes_[3 * (k * per_foot_ + i)];
        double* o = out + 3 * (k * per_foot_ + i);
        for (int r = 0; r < 3; ++r)
          o[r] = R(b, 3 * r) * h[0] + R(b, 3 * r + 1) * h[1] +
                 R(b, 3 * r + 2) * h[2] + p(b, r);
      }
    }
  }

  void contacts(int ncon, int nefc, const Arr& efc_force, const IArr& geom,
                const Arr& frame, const Arr& pos, const Arr& xmat,
                const Arr& xpos) {
    homes(xmat, xpos);
    double* F = forces_.mutable_data();
    double* N = normal_.mutable_data();
    double* P = points_.mutable_data();
    double* T = touch_.mutable_data();
    std::fill_n(F, 3 * n_, 0.0);
    std::fill_n(N, n_, 0.0);
    std::fill_n(T, 3 * n_touch_, 0.0);
    if (ncon <= 0) return;
    check(nefc >= 3 * ncon && efc_force.shape(0) >= nefc,
          "expected 3 constraint rows per contact");
    auto g = geom.unchecked<2>();
    auto fr = frame.unchecked<2>();
    auto ps = pos.unchecked<2>();
    const double* efc = efc_force.data() + (nefc - 3 * ncon);
    const auto ngeom = static_cast<long long>(foot_of_geom_.size());
    wsum_.assign(3 * n_, 0.0);
    for (int c = 0; c < ncon; ++c) {
      const double* fl = efc + 3 * c;  // normal, tangent 1, tangent 2
      double f[3];
      for (int r = 0; r < 3; ++r)
        f[r] = fl[0] * fr(c, r) + fl[1] * fr(c, 3 + r) + fl[2] * fr(c, 6 + r);
      const long long g0 = g(c, 0), g1 = g(c, 1);
      check(g0 >= 0 && g0 < ngeom && g1 >= 0 && g1 < ngeom,
            "contact geometry out of range");
      if (n_touch_) {
        const long long t0 = touch_of_geom_[g0], t1 = touch_of_geom_[g1];
        if (t0 >= 0 || t1 >= 0) {
          // the force on the touch sphere: against the normal when the
          // sphere is geom[0]
          const double sign = t1 >= 0 ? 1.0 : -1.0;
          const long long t = t0 > t1 ? t0 : t1;
          for (int r = 0; r < 3; ++r) T[3 * t + r] += sign * f[r];
          continue;
        }
      }
      long long foot;
      if (floor_only_) {
        foot = foot_of_geom_[g1];
      } else {
        const long long f0 = foot_of_geom_[g0], f1 = foot_of_geom_[g1];
        foot = f0 > f1 ? f0 : f1;
        if (f1 < 0)  // the foot is geom[0]: the force is against the normal
          for (double& x : f) x = -x;
      }
      if (foot < 0) continue;  // no foot: only feet collide (never here)
      // the nearest home slot of its foot, horizontally
      int best = -1;
      double dmin = std::numeric_limits<double>::infinity();
      for (int i = 0; i < per_foot_; ++i) {
        const int s = static_cast<int>(foot) * per_foot_ + i;
        const double dx = ps(c, 0) - P[3 * s], dy = ps(c, 1) - P[3 * s + 1];
        const double d = dx * dx + dy * dy;
        if (d < dmin) dmin = d, best = s;
      }
      if (best < 0) best = static_cast<int>(foot) * per_foot_;
      // a slot's normal force: the vertical one on flat ground, else the
      // contact's normal force (a riser's is horizontal)
      const double normal = flat_ ? f[2] : fl[0];
      N[best] += normal;
      for (int r = 0; r < 3; ++r) {
        F[3 * best + r] += f[r];
        wsum_[3 * best + r] += normal * ps(c, r);
      }
    }
    for (int s = 0; s < n_; ++s)
      if (N[s] > 0.0)
        for (int r = 0; r < 3; ++r) P[3 * s + r] = wsum_[3 * s + r] / N[s];
  }

  void state(const double* qp, const double* qv) {
    to_pinocchio(qp, qv, q_from_mj_, v_from_mj_, q_.mutable_data(),
                 v_.mutable_data());
  }

  std::vector<long long> bodies_, foot_of_geom_, touch_of_geom_, q_from_mj_,
      v_from_mj_;
  std::vector<double> homes_, wsum_;
  int per_foot_ = 0, n_ = 0, n_touch_ = 0;
  bool floor_only_, flat_;
  double min_normal_, threshold_;
  Arr forces_, normal_, points_, touch_, zmp_, q_, v_;
  py::array_t<bool> in_contact_;
};

}  // namespace

PYBIND11_MODULE(_readout, m) {
  m.doc() = "The plants' per-step readout (MuJoCo contacts, ZMP, state).";
  m.def(
      "centre_of_pressure",
      [](CArr points, CArr forces, bool flat, double min_normal) {
        check(points.ndim() == 2 && points.shape(1) == 3 &&
                  forces.ndim() == 2 && forces.shape(1) == 3 &&
                  points.shape(0) == forces.shape(0),
              "expected points and forces of one shape (P, 3)");
        Arr zmp(2);
        centre_of_pressure(static_cast<int>(points.shape(0)), points.data(),
                           forces.data(), flat, min_normal,
                           zmp.mutable_data());
        return zmp;
      },
      py::arg("points"), py::arg("forces"), py::arg("flat"),
      py::arg("min_normal"));
  m.def(
      "to_pinocchio",
      [](CArr qpos, CArr qvel, LArr q_from_mj, LArr v_from_mj) {
        const auto qi = indices(q_from_mj, "q_from_mj");
        const auto vi = indices(v_from_mj, "v_from_mj");
        check(qpos.ndim() == 1 && qvel.ndim() == 1 &&
                  static_cast<size_t>(qpos.size()) == qi.size() &&
                  static_cast<size_t>(qvel.size()) == vi.size() &&
                  qi.size() >= 7 && vi.size() >= 6,
              "expected qpos and qvel of a free-flyer model's sizes");
        for (auto i : qi)
          check(i >= 0 && i < qpos.size(), "q_from_mj out of range");
        for (auto i : vi)
          check(i >= 0 && i < qvel.size(), "v_from_mj out of range");
        Arr q(qpos.size()), v(qvel.size());
        to_pinocchio(qpos.data(), qvel.data(), qi, vi, q.mutable_data(),
                     v.mutable_data());
        return py::make_tuple(q, v);
      },
      py::arg("qpos"), py::arg("qvel"), py::arg("q_from_mj"),
      py::arg("v_from_mj"));
  m.def(
      "saturate",
      [](const py::array_t<double, 0>& tau, CArr tau_max, Arr ctrl,
         Arr applied) {
        const py::ssize_t n = tau_max.size();
        check(ctrl.ndim() == 1 && ctrl.shape(0) == n && applied.ndim() == 1 &&
                  applied.shape(0) == n && ctrl.strides(0) == sizeof(double) &&
                  applied.strides(0) == sizeof(double),
              "expected contiguous ctrl and applied of the limits' size");
        return saturate(tau, tau_max.data(), ctrl.mutable_data(),
                        applied.mutable_data(), n);
      },
      py::arg("tau"), py::arg("tau_max"), py::arg("ctrl"), py::arg("applied"));
  py::class_<MujocoReadout>(m, "MujocoReadout")
      .def(py::init<LArr, Arr, LArr, LArr, bool, bool, LArr, LArr, double,
                    double>(),
           py::arg("foot_bodies"), py::arg("homes_in_body"),
           py::arg("foot_of_geom"), py::arg("touch_of_geom"),
           py::arg("floor_only"), py::arg("flat"), py::arg("q_from_mj"),
           py::arg("v_from_mj"), py::arg("min_normal"),
           py::arg("contact_threshold"))
      .def("clear", &MujocoReadout::clear, py::arg("xmat"), py::arg("xpos"))
      .def("read", &MujocoReadout::read, py::arg("ncon"), py::arg("nefc"),
           py::arg("efc_force"), py::arg("geom"), py::arg("frame"),
           py::arg("pos"), py::arg("xmat"), py::arg("xpos"), py::arg("qpos"),
           py::arg("qvel"))
      .def_property_readonly("forces", &MujocoReadout::forces)
      .def_property_readonly("normal_forces", &MujocoReadout::normal_forces)
      .def_property_readonly("in_contact", &MujocoReadout::in_contact)
      .def_property_readonly("points", &MujocoReadout::points)
      .def_property_readonly("touch_forces", &MujocoReadout::touch_forces)
      .def_property_readonly("zmp", &MujocoReadout::zmp)
      .def_property_readonly("q", &MujocoReadout::q)
      .def_property_readonly("v", &MujocoReadout::v);
}
