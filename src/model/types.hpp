#pragma once
// Basic numeric types shared by every module.
#include <Eigen/Core>
#include <cstdint>
#include <stdexcept>
#include <string>

namespace packrelax {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using Index = std::int32_t;  // sphere index inside a Packing (0..n-1); not the file's id

// A user error: bad input, bad option, impossible request. The CLI prints what() and exits 2.
// Internal invariants are asserts, never this.
class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace packrelax
