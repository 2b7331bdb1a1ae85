// analysis::compare_states on hand-built states whose differences are known: contacts lost and
// gained, a normal force changed, a contact that leaves the slipping threshold, spheres moved, and
// the inputs it refuses.
#include <gtest/gtest.h>

#include <cmath>

#include "analysis/compare.hpp"
#include "model/types.hpp"

namespace packrelax::analysis {
namespace {

constexpr double kMu = 0.5, kD = 1e-3;

ContactRecord contact(Index i, Index j, double fn, double mobilisation) {
  ContactRecord c;
  c.i = i;
  c.j = j;
  c.overlap = 1e-6;
  c.normal = Vec3(0, 0, 1);
  c.normal_force = fn;
  c.tangential_force = Vec3(0.6, 0.8, 0) * (mobilisation * kMu * fn);
  c.mobilisation = mobilisation;
  return c;
}

// Five spheres in a row, sphere 4 fixed; contacts 0-1, 1-2, 2-3 and the fixed-fixed-free 3-4.
StaticState five_spheres() {
  StaticState s;
  for (int k = 0; k < 5; ++k) {
    s.ids.push_back(10 + k);
    s.positions.push_back(Vec3(k * kD, 0, 0));
    s.radii.push_back(0.5 * kD);
    s.mobility.push_back(k == 4 ? Mobility::Fixed : Mobility::Mobile);
  }
  s.initial_positions = s.positions;
  s.diameter = kD;
  s.material.friction = kMu;
  s.has_forces = true;
  s.route = "explicit";
  s.contacts = {contact(0, 1, 1.0, 1.0), contact(1, 2, 2.0, 0.5), contact(2, 3, 3.0, 1.0), contact(3, 4, 2.0, 0.2)};
  return s;
}

TEST(CompareStates, AStateAgainstItselfSharesEverything) {
  const StaticState a = five_spheres();
  const StateComparison r = compare_states(a, a);
  EXPECT_EQ(r.contacts_a, 4u);
  EXPECT_EQ(r.common, 4u);
  EXPECT_DOUBLE_EQ(r.common_over_union, 1.0);
  EXPECT_DOUBLE_EQ(r.bearing_common_over_union, 1.0);
  EXPECT_DOUBLE_EQ(r.mean_normal_change, 0.0);
  EXPECT_EQ(r.threshold_a, 2u);
  EXPECT_EQ(r.threshold_kept, 2u);
  EXPECT_DOUBLE_EQ(r.max_displacement, 0.0);
  EXPECT_EQ(r.spheres_compared, 4u);  // the mobile ones
  EXPECT_EQ(r.mobility_differs, 0u);
  ASSERT_EQ(r.q_a.size(), r.epsilons.size());
  for (std::size_t k = 0; k < r.q_a.size(); ++k) EXPECT_DOUBLE_EQ(r.q_a[k], r.q_b[k]);
}

TEST(CompareStates, CountsWhatChangedBetweenTwoStates) {
  const StaticState a = five_spheres();
  StaticState b = a;
  // 0-1 opens, 0-2 forms (weak: 1e-4 of the mean), 1-2 doubles, 2-3 leaves the cap by 1e-3.
  b.contacts = {contact(0, 2, 2e-4, 0.0), contact(1, 2, 4.0, 0.5), contact(2, 3, 3.0, 1.0 - 1e-3), contact(3, 4, 2.0, 0.2)};
  b.positions[1] += Vec3(0, 0.02 * kD, 0);
  b.positions[3] += Vec3(0, 0, 0.01 * kD);
  const StateComparison r = compare_states(a, b);
  EXPECT_EQ(r.contacts_a, 4u);
  EXPECT_EQ(r.contacts_b, 4u);
  EXPECT_EQ(r.common, 3u);
  EXPECT_DOUBLE_EQ(r.common_of_a, 0.75);
  EXPECT_DOUBLE_EQ(r.common_over_union, 3.0 / 5.0);
  // The new contact is below 1e-3 of b's mean (2.0005): the bearing sets are {0-1,1-2,2-3,3-4} and
  // {1-2,2-3,3-4}.
  EXPECT_EQ(r.bearing_a, 4u);
  EXPECT_EQ(r.bearing_b, 3u);
  EXPECT_DOUBLE_EQ(r.bearing_common_over_union, 3.0 / 4.0);
  // Σ|ΔF_n| = 2 over Σ ½(F_a + F_b) = 3 + 3 + 2.
  EXPECT_NEAR(r.mean_normal_change, 2.0 / 8.0, 1e-15);
  EXPECT_NEAR(r.max_normal_change, 2.0 / (8.0 / 3.0), 1e-15);
  // Of a's common contacts at the threshold (2-3; 0-1 was lost), none is at it in b, 1e-3 inside.
  EXPECT_EQ(r.threshold_a, 1u);
  EXPECT_EQ(r.threshold_kept, 0u);
  EXPECT_NEAR(r.threshold_left_median_gap, 1e-3, 1e-12);
  EXPECT_NEAR(r.max_displacement, 0.02, 1e-12);
  EXPECT_EQ(r.max_displacement_id, 11);
  EXPECT_NEAR(r.mean_displacement, 0.03 / 4.0, 1e-12);  // over the 4 mobile spheres
  // q at ε = 1e-6: a has 2 of 4 contacts at the cap, b none; at ε = 1e-2 b has 2-3 again.
  const std::size_t k6 = 2, k2 = 5;
  ASSERT_DOUBLE_EQ(r.epsilons[k6], 1e-6);
  ASSERT_DOUBLE_EQ(r.epsilons[k2], 1e-2);
  EXPECT_DOUBLE_EQ(r.q_a[k6], 0.5);
  EXPECT_DOUBLE_EQ(r.q_b[k6], 0.0);
  EXPECT_DOUBLE_EQ(r.q_b[k2], 0.25);
}

TEST(CompareStates, ContactsBetweenFixedSpheresAreNotCompared) {
  StaticState a = five_spheres();
  a.mobility[3] = Mobility::Fixed;  // 3-4: two fixed spheres
  StaticState b = a;
  b.contacts[3].normal_force = 100.0;
  const StateComparison r = compare_states(a, b);
  EXPECT_EQ(r.contacts_a, 3u);
  EXPECT_DOUBLE_EQ(r.mean_normal_change, 0.0);
  StaticState c = five_spheres();
  EXPECT_EQ(compare_states(a, c).mobility_differs, 1u);
}

TEST(CompareStates, RefusesStatesOfDifferentPackingsAndRawInput) {
  const StaticState a = five_spheres();
  StaticState other = a;
  other.ids[2] = 99;
  EXPECT_THROW(compare_states(a, other), InputError);
  StaticState fewer = a;
  fewer.ids.pop_back();
  fewer.positions.pop_back();
  fewer.initial_positions.pop_back();
  fewer.radii.pop_back();
  fewer.mobility.pop_back();
  fewer.contacts.pop_back();
  EXPECT_THROW(compare_states(a, fewer), InputError);
  StaticState raw = a;
  raw.has_forces = false;
  raw.contacts.clear();
  EXPECT_THROW(compare_states(a, raw), InputError);
  CompareOptions bad;
  bad.q_epsilon = 1.0;
  EXPECT_THROW(compare_states(a, a, bad), InputError);
  bad = CompareOptions{};
  bad.bearing_fraction = -1;
  EXPECT_THROW(compare_states(a, a, bad), InputError);
}

}  // namespace
}  // namespace packrelax::analysis
