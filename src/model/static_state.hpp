#pragma once
// StaticState: what a relaxation route hands to the analysis, and what `analyze` reads back from
// a run directory (spheres.csv + contacts.csv + summary.json). The analysis never knows which
// route produced it. SI units throughout; the analysis reports lengths in units of `diameter`.
#include <cstdint>
#include <string>
#include <vector>

#include "model/material.hpp"
#include "model/packing.hpp"
#include "model/types.hpp"

namespace packrelax {

// One contact of the final state. Sign conventions: `normal` is the unit vector from sphere j
// to sphere i; `normal_force` ≥ 0 is the magnitude of the elastic+viscous normal force on i
// (repulsive); `tangential_force` is the force on i in the tangent plane.
struct ContactRecord {
  Index i = 0, j = 0;       // sphere indices, i < j
  double overlap = 0.0;      // ξ = R_i + R_j − |x_i − x_j| > 0 [m]
  Vec3 normal = Vec3::Zero();
  double normal_force = 0.0;           // F_n [N]
  Vec3 tangential_force = Vec3::Zero();  // F_t [N]
  double mobilisation = 0.0;           // |F_t| / (μ F_n) ∈ [0, 1]
  bool sliding = false;                // at the Coulomb threshold, as the route decided it
  bool with_fixed = false;             // one partner is a fixed sphere
};

struct StaticState {
  std::vector<std::int64_t> ids;
  std::vector<Vec3> positions;         // final centres [m]
  std::vector<Vec3> initial_positions; // centres before relaxation [m] (same as positions for raw input)
  std::vector<double> radii;           // radius used for each sphere [m] (nominal d/2 after the protocol)
  std::vector<Mobility> mobility;
  std::vector<ContactRecord> contacts; // empty for a raw packing
  std::vector<Vec3> net_force;         // per sphere: Σ contact forces + m g [N]; empty for raw input
  std::vector<Vec3> net_torque;        // per sphere: Σ contact torques [N m]; empty for raw input
  double diameter = 0.0;               // nominal d [m]
  Material material;
  Vec3 gravity = Vec3(0, 0, -9.81);    // [m/s²]
  std::string route;                   // "explicit", "implicit", "hybrid", or "raw"
  bool has_forces = false;             // false for a raw packing: force quantities are unavailable

  std::size_t size() const { return positions.size(); }
};

}  // namespace packrelax

namespace packrelax {

// The state of an unrelaxed packing under the virtual-packing protocol: every sphere gets the
// nominal diameter, no contacts or forces are known (route "raw", has_forces = false). Mobility
// is copied (empty mobility means every sphere is mobile).
StaticState raw_state(const Packing& packing, const Material& material);

}  // namespace packrelax
