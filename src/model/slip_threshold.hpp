#pragma once
// The slipping threshold of a contact: the one definition behind the `sliding` flag every route
// writes into its StaticState (contacts.csv, summary.json) and behind the analysis' q (analysis.json,
// Table I). The paper's q is the fraction of contacts "at the slipping threshold, that cannot hold
// any extra tangential load".
//
// A contact with normal force F_n > 0 and tangential force F_t is at the threshold when
//
//   |F_t| ≥ μ F_n (1 − ε),   i.e. its mobilisation |F_t| / (μ F_n) ≥ 1 − ε,
//
// with ε = kSlipThresholdEpsilon unless stated otherwise. ε is relative to the cap μ F_n and is set
// by the accuracy of the static states, not by round-off (docs/analysis.md, "q", gives the measured
// q(ε) curves behind the value): a contact that slips in the explicit route sits on the cap to
// round-off, the implicit route's within 1e-9 of it, and balancing a DEM state further (the hybrid
// route) moves a contact that was on the cap up to a few 1e-7 inside it. A contact within ε of the
// cap can take at most ε μ F_n more, the size of the force changes that remove a state's residual:
// it cannot hold extra load within the accuracy of the state. The sticking contacts form a
// continuum above, with no second gap.
//
// The classification uses only the forces, never the route's own stick/slip state, so one state is
// classified the same whichever route produced it. Contacts with F_n ≤ 0 carry no cone and are
// never at the threshold; a frictionless contact (μ = 0, F_n > 0) holds no tangential load at all
// and is at it (q = 1, z_iso = 6).
#include <cmath>

#include "model/static_state.hpp"

namespace packrelax {

inline constexpr double kSlipThresholdEpsilon = 1e-6;

// |F_t| / (μ F_n); 0 when the contact carries no tangential force, +inf when it carries one
// without a cone (μ F_n ≤ 0).
inline double contact_mobilisation(double tangential_force, double normal_force, double mu) {
  const double cap = mu * normal_force;
  if (cap > 0) return tangential_force / cap;
  return tangential_force > 0 ? INFINITY : 0.0;
}

// |F_t| ≥ μ F_n (1 − ε) with F_n > 0.
inline bool at_slip_threshold(double tangential_force, double normal_force, double mu,
                              double epsilon = kSlipThresholdEpsilon) {
  return normal_force > 0 && tangential_force >= mu * normal_force * (1.0 - epsilon);
}

inline bool at_slip_threshold(const ContactRecord& c, double mu, double epsilon = kSlipThresholdEpsilon) {
  return at_slip_threshold(c.tangential_force.norm(), c.normal_force, mu, epsilon);
}

}  // namespace packrelax
