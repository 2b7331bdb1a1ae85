#pragma once
// The balance oracle: an independent check of a static state. Every mobile sphere's net force and
// torque are recomputed from the contact records alone (StaticState::contacts), never read from the
// route's own StaticState::net_force / net_torque, which a route fills in the same loop that builds
// the records. Conventions (src/contact/hertz_mindlin.hpp): a record's force on i is
// F_c = F_n n + F_t (n from j to i), on j it is −F_c; the contact point lies at a_i = R_i − ξ/2 from
// the centre of i along −n and at a_j = R_j − ξ/2 from the centre of j along +n, so the torques are
// τ_i = −a_i n × F_t and τ_j = −a_j n × F_t. A mobile sphere also carries its weight m g, with m the
// mass of a sphere of the nominal diameter (Material::bead_mass(StaticState::diameter)) and g the
// state's gravity. Fixed spheres are held: they are not balanced.
//
// Ratios are those the routes report: max_i |F_i| / ⟨|F_c|⟩ and max_i |T_i| / (R_i ⟨|F_c|⟩), with
// ⟨|F_c|⟩ the mean magnitude of the contact forces over all contacts.
//
// Per contact the oracle checks the law's admissibility: F_n ≥ 0, the Coulomb cone
// |F_t| ≤ μ F_n (1 + cone_tolerance) + cone_slack ⟨|F_c|⟩, and F_t in the tangent plane,
// |F_t·n| ≤ plane_tolerance (F_n + |F_t|).
#include <gtest/gtest.h>

#include <cstddef>
#include <string>
#include <vector>

#include "model/static_state.hpp"
#include "model/types.hpp"

namespace packrelax::testing {

struct BalanceOptions {
  double cone_tolerance = 1e-9;   // relative excess of |F_t| over μ F_n allowed (round-off)
  double cone_slack = 0.0;        // excess allowed in units of ⟨|F_c|⟩ (a state balanced only to a force tolerance)
  double plane_tolerance = 1e-9;  // |F_t·n| relative to F_n + |F_t|
  std::vector<Index> excused;     // mobile spheres not balanced by construction (frozen rattlers)
};

struct BalanceReport {
  std::size_t mobile = 0, contacts = 0;
  double mean_contact_force = 0;  // ⟨|F_c|⟩ [N]
  // Recomputed per sphere: Σ contact forces (+ m g on mobile spheres) and Σ contact torques.
  std::vector<Vec3> net_force, net_torque;
  double max_force_ratio = 0, max_torque_ratio = 0;
  Index worst_force_sphere = -1, worst_torque_sphere = -1;  // indices into the state (-1: no mobile sphere)
  std::int64_t worst_force_id = 0, worst_torque_id = 0;     // their ids
  // Contact admissibility.
  std::size_t negative_normal = 0, cone_violations = 0, off_plane = 0;
  double max_mobilisation = 0;   // max |F_t| / (μ F_n) over frictional contacts with F_n > 0
  double max_off_plane = 0;      // max |F_t·n| / (F_n + |F_t|)
  Index worst_cone_contact = -1; // the contact of max_mobilisation
  std::string first_violation;   // the first inadmissible contact, described

  // "N mobile, M contacts, max force ratio … (sphere id …), max torque ratio … (sphere id …)".
  std::string describe() const;
};

// The recomputation. Throws std::invalid_argument for a state whose sizes disagree or whose records
// name spheres outside it.
BalanceReport recompute_balance(const StaticState& state, const BalanceOptions& options = {});

// Success iff max_force_ratio ≤ tolerance and max_torque_ratio ≤ tolerance; the failure names the
// worst spheres with their recomputed net force and torque.
::testing::AssertionResult forces_balanced(const BalanceReport& report, double tolerance);
// Success iff no contact has F_n < 0, lies outside its cone or has a tangential force off its plane.
::testing::AssertionResult contacts_admissible(const BalanceReport& report);

// Both, as EXPECTs: every mobile sphere balanced to `tolerance`, every contact admissible. Returns
// the report for further assertions or printing.
BalanceReport expect_balanced(const StaticState& state, double tolerance, const BalanceOptions& options = {});

}  // namespace packrelax::testing
