#pragma once
// Small in-memory StaticStates for the analysis tests (no io dependency).
#include <cmath>
#include <random>
#include <vector>

#include "model/static_state.hpp"

namespace packrelax::analysis::test {

enum class Lattice { SC, BCC, FCC };

// Lattice with nearest-neighbour distance d (metres), `cells` conventional cells per side.
inline std::vector<Vec3> lattice_points(Lattice kind, int cells, double d) {
  std::vector<Vec3> basis;
  double a = d;
  switch (kind) {
    case Lattice::SC: basis = {Vec3(0, 0, 0)}; a = d; break;
    case Lattice::BCC: basis = {Vec3(0, 0, 0), Vec3(0.5, 0.5, 0.5)}; a = 2.0 * d / std::sqrt(3.0); break;
    case Lattice::FCC:
      basis = {Vec3(0, 0, 0), Vec3(0.5, 0.5, 0), Vec3(0.5, 0, 0.5), Vec3(0, 0.5, 0.5)};
      a = std::sqrt(2.0) * d;
      break;
  }
  std::vector<Vec3> p;
  for (int i = 0; i < cells; ++i)
    for (int j = 0; j < cells; ++j)
      for (int k = 0; k < cells; ++k)
        for (const auto& b : basis) p.push_back(a * (Vec3(i, j, k) + b));
  return p;
}

// State on `points` with diameter d: spheres closer than `shell` (in d) to the bounding box are
// fixed (shell ≤ 0: no mobility information); contacts = pairs at distance < d (1 + contact_tol),
// recorded with F_n = 1 and F_t = 0 when `with_forces`.
inline StaticState make_state(const std::vector<Vec3>& points, double d, double shell, bool with_contacts,
                              double contact_tol = 1e-9) {
  StaticState s;
  s.positions = points;
  s.initial_positions = points;
  s.radii.assign(points.size(), 0.5 * d);
  s.diameter = d;
  s.material.friction = 0.5;
  s.route = "test";
  Vec3 lo = points[0], hi = points[0];
  for (const auto& p : points) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  if (shell > 0) {
    for (const auto& p : points) {
      const double depth = std::min((p - lo).minCoeff(), (hi - p).minCoeff()) / d;
      s.mobility.push_back(depth < shell ? Mobility::Fixed : Mobility::Mobile);
    }
  }
  if (with_contacts) {
    for (std::size_t i = 0; i < points.size(); ++i)
      for (std::size_t j = i + 1; j < points.size(); ++j) {
        const Vec3 dx = points[i] - points[j];
        if (std::abs(dx.x()) > 1.1 * d || std::abs(dx.y()) > 1.1 * d || std::abs(dx.z()) > 1.1 * d) continue;
        const double r = dx.norm();
        if (r < d * (1 + contact_tol)) {
          ContactRecord c;
          c.i = static_cast<Index>(i);
          c.j = static_cast<Index>(j);
          c.overlap = d - r;
          c.normal = dx / r;
          c.normal_force = 1.0;
          c.with_fixed = !s.mobility.empty() && (s.mobility[i] == Mobility::Fixed || s.mobility[j] == Mobility::Fixed);
          s.contacts.push_back(c);
        }
      }
  }
  return s;
}

}  // namespace packrelax::analysis::test
