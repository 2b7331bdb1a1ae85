#pragma once
// The nest: one mobile sphere on three fixed ones whose centres form a horizontal equilateral
// triangle of circumradius a (z = 0), acrylic beads of d = 1.59 mm under 100 g. Shared by the
// route-parameterised nest tests (test_nest_routes.cpp) and the implicit route's own nest tests
// (test_implicit.cpp). Closed forms: frictionless, every contact carries F_n = W / (3 cos β) at the
// overlap ξ solving 3 k_n ξ^{3/2} cos β(ξ) = W, cos β = h/(d − ξ), h = √((d − ξ)² − a²).
//
// 100 g: overlaps ξ/d ~ 2e-4 put the round-off floor of the force ratio, ≈ (3/2) ε d / ξ, near
// 1e-12, well below the 1e-10 asserted (at 1 g, ξ/d ~ 1e-5, the floor is ~1e-10).
#include <cmath>
#include <cstdint>
#include <numbers>

#include "contact/hertz_mindlin.hpp"
#include "model/material.hpp"
#include "model/packing.hpp"

namespace packrelax::nest {

inline constexpr double kD = 1.59e-3;
inline constexpr double kG = 100 * 9.81;

// The triangle's circumradius of the nest tests: 5 % wider than touching neighbours (β ≈ 37°).
inline double circumradius() { return kD / std::sqrt(3.0) * 1.05; }

// Sphere 0 (mobile, id 100) above the triangle's centre at `gap` (> 0: above touching; 0: touching),
// spheres 1..3 fixed (ids 101..103); the triangle is turned by 0.4 rad and offset from the axes.
inline Packing nest_packing(double a, double gap) {
  Packing p;
  p.nominal_diameter = kD;
  const double h = std::sqrt(kD * kD - a * a) + gap;
  p.centres.push_back(Vec3(0.2e-3, -0.1e-3, h));
  for (int k = 0; k < 3; ++k) {
    const double ph = 2 * std::numbers::pi * k / 3 + 0.4;
    p.centres.push_back(Vec3(0.2e-3 + a * std::cos(ph), -0.1e-3 + a * std::sin(ph), 0.0));
  }
  p.mobility = {Mobility::Mobile, Mobility::Fixed, Mobility::Fixed, Mobility::Fixed};
  for (std::size_t i = 0; i < p.centres.size(); ++i) p.ids.push_back(static_cast<std::int64_t>(100 + i));
  return p;
}

// Acrylic (the Material defaults) with friction μ.
inline Material acrylic(double mu) {
  Material m;
  m.friction = mu;
  return m;
}

inline double weight(const Material& m) { return m.bead_mass(kD) * kG; }

inline double hertz_kn(const Material& m) {
  return contact::pair_properties(m, kD / 2, kD / 2, m.bead_mass(kD), 0, contact::DampingOptions::none()).kn;
}

// The frictionless overlap: an independent 1-D solve (bisection) of the vertical balance
// 3 k_n ξ^{3/2} cos β(ξ) = W.
inline double frictionless_overlap(const Material& m, double a) {
  const double W = weight(m), kn = hertz_kn(m);
  auto balance = [&](double xi) {
    const double dist = kD - xi, h = std::sqrt(dist * dist - a * a);
    return 3 * kn * std::pow(xi, 1.5) * h / dist - W;
  };
  double lo = 0, hi = 1e-5 * kD;
  while (balance(hi) < 0) hi *= 2;
  for (int it = 0; it < 200; ++it) (balance(0.5 * (lo + hi)) > 0 ? hi : lo) = 0.5 * (lo + hi);
  return 0.5 * (lo + hi);
}

}  // namespace packrelax::nest
