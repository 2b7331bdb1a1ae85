#pragma once
// The assertions of the frictional-bed tests (test_frictional_bed.cpp, long/): what the implicit
// route reports, and what the balance oracle recomputes from the state.
#include <gtest/gtest.h>

#include <cstdio>

#include "balance_oracle.hpp"
#include "relax/implicit/implicit.hpp"

namespace packrelax::beds {

// Converged at the target of bed_options(): as the route reports it, and as the balance oracle
// recomputes it from the state's contact records.
inline void expect_converged(const implicit::ImplicitResult& r) {
  const implicit::ImplicitSummary& s = r.summary;
  EXPECT_TRUE(s.converged) << implicit::to_string(s.stop_reason) << ": " << s.message;
  EXPECT_LE(s.max_force_ratio, 1e-10);
  EXPECT_LE(s.max_torque_ratio, 1e-10);
  EXPECT_TRUE(packrelax::testing::forces_balanced(packrelax::testing::recompute_balance(r.state), 1e-10));
}

// Force and torque balance on every mobile sphere, recomputed from the contact records (frozen
// spheres are not excused), forces inside the Coulomb cone, fixed spheres where they were.
inline void expect_every_mobile_sphere_balanced(const StaticState& s, double tol = 1e-10) {
  ASSERT_FALSE(s.contacts.empty());
  const packrelax::testing::BalanceReport r = packrelax::testing::expect_balanced(s, tol);
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s.mobility[i] == Mobility::Fixed) {
      EXPECT_EQ(s.positions[i], s.initial_positions[i]);
    }
  }
  std::printf("  every mobile sphere: %s\n", r.describe().c_str());
}

}  // namespace packrelax::beds
