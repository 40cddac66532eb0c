// Python bindings of the QP checks of src/qp_check.hpp (the definitions the
// core's Assembly uses).

#include <string>
#include <utility>

#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>

#include "qp_check.hpp"

namespace py = pybind11;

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
