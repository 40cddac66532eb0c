// The core's types, errors and argument checks (no Python inside: the
// bindings, src/bindings.cpp, translate ConfigError into
// wbc.exceptions.InvalidConfig and StateError into InvalidState).
#pragma once

#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>

#include <Eigen/Dense>

namespace wbc {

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

// "Infinite" bound of the QP's rows and boxes.
constexpr double BIG = 1e20;

// Bad input (a setting, a size, a call out of order).
struct ConfigError : std::runtime_error {
  using std::runtime_error::runtime_error;
};
// A state the tick cannot take (non-finite, wrong sizes).
struct StateError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

inline std::string str(double x) {
  std::ostringstream os;
  os << x;
  return os.str();
}

// A finite, non-negative gain or weight, else ConfigError naming it.
inline double gain(double value, const char* name) {
  if (!(std::isfinite(value) && value >= 0.0))
    throw ConfigError(std::string("Expected a finite ") + name +
                      " >= 0, got " + str(value));
  return value;
}

inline void check_size(Eigen::Index got, Eigen::Index expected,
                       const char* what) {
  if (got != expected)
    throw ConfigError(std::string("Expected ") + what + " of size " +
                      std::to_string(expected) + ", got " +
                      std::to_string(got));
}

}  // namespace wbc
