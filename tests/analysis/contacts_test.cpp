// q, z_iso and l* on hand-made contact sets with known answers.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "analysis/analysis.hpp"
#include "lattices.hpp"

namespace packrelax::analysis {
namespace {

ContactRecord contact(double fn, double ft) {
  ContactRecord c;
  c.i = 0;
  c.j = 1;
  c.normal_force = fn;
  c.tangential_force = Vec3(0, ft, 0);
  return c;
}

TEST(SlipFraction, CountsContactsAtTheCoulombCap) {
  const double mu = 0.28;
  std::vector<ContactRecord> cs;
  for (int k = 0; k < 3; ++k) cs.push_back(contact(2.0, mu * 2.0));                 // exactly at the cap
  cs.push_back(contact(1.0, mu * 1.0 * (1 - 1e-9)));                                 // cap up to round-off
  cs.push_back(contact(1.0, mu * 1.0 * 0.99));                                       // 1 % below
  for (int k = 0; k < 5; ++k) cs.push_back(contact(1.0, 0.5 * mu));                  // sticking
  cs.push_back(contact(0.0, 0.0));                                                   // no normal force: skipped
  std::vector<char> scope(cs.size(), 1);
  EXPECT_DOUBLE_EQ(slip_fraction(cs, scope, mu, 0.0).q, 0.3);
  EXPECT_DOUBLE_EQ(slip_fraction(cs, scope, mu, 1e-6).q, 0.4);
  EXPECT_DOUBLE_EQ(slip_fraction(cs, scope, mu, 0.02).q, 0.5);
  EXPECT_EQ(slip_fraction(cs, scope, mu, 1e-6).skipped, 1u);
  scope[0] = 0;
  EXPECT_DOUBLE_EQ(slip_fraction(cs, scope, mu, 1e-6).q, 3.0 / 9.0);
}

TEST(Isostatic, Formula) {
  EXPECT_DOUBLE_EQ(isostatic_z(0.0), 4.0);
  EXPECT_DOUBLE_EQ(isostatic_z(1.0), 6.0);
  EXPECT_NEAR(isostatic_z(0.15), 4.2105263, 1e-6);
}

// Simple-cubic lattice with its 6 nearest-neighbour contacts: a cell holding m spheres per axis
// has Z_int = 2[3 − 3/m] = 6 − 6/m, so for integer l, Z_int(l) = 6 − 6/l exactly.
TEST(CriticalCluster, SimpleCubicKnownCurve) {
  auto pts = test::lattice_points(test::Lattice::SC, 16, 1.0);
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> u(-1e-6, 1e-6);  // break ties with cell faces
  for (auto& p : pts) p += Vec3(u(rng), u(rng), u(rng));
  const StaticState s = test::make_state(pts, 1.0, 0.0, true, 1e-3);
  std::vector<std::pair<Index, Index>> pairs;
  for (const auto& c : s.contacts) pairs.emplace_back(c.i, c.j);
  ASSERT_EQ(pairs.size(), 3u * 16 * 16 * 15);
  ClusterOptions o;
  o.l_min = 2;
  o.l_max = 8;
  o.l_step = 1;
  const Table t = internal_contact_curve(pts, std::vector<char>(pts.size(), 1), pairs, o);
  ASSERT_EQ(t.size(), 7u);
  for (const auto& row : t.rows) {
    EXPECT_NEAR(row[1], 6.0 - 6.0 / row[0], 1e-12) << "l = " << row[0];
    EXPECT_NEAR(row[2], 0.0, 1e-12);
  }
  // q = 0.4 → z_iso = 12/2.6 = 4.615…, between Z(4) = 4.5 and Z(5) = 4.8.
  const double ziso = isostatic_z(0.4);
  const LStar ls = critical_cluster_size(t, ziso);
  EXPECT_EQ(ls.status, LStarStatus::Found);
  EXPECT_NEAR(ls.value, 4.0 + (ziso - 4.5) / 0.3, 1e-12);
  EXPECT_EQ(critical_cluster_size(t, 3.0).status, LStarStatus::AtMinimum);
  EXPECT_EQ(critical_cluster_size(t, 5.9).status, LStarStatus::NotReached);
  EXPECT_TRUE(std::isnan(critical_cluster_size(t, 5.9).value));
}

// End to end through analyze(): SC lattice, fixed shell, 40 % of contacts at the Coulomb cap.
TEST(CriticalCluster, ThroughAnalyze) {
  auto pts = test::lattice_points(test::Lattice::SC, 22, 1.0);
  std::mt19937_64 rng(2);
  std::uniform_real_distribution<double> u(-1e-6, 1e-6);
  for (auto& p : pts) p += Vec3(u(rng), u(rng), u(rng));
  StaticState s = test::make_state(pts, 1.0, 3.0, true, 1e-3);
  s.has_forces = true;
  const double mu = s.material.friction;
  for (std::size_t c = 0; c < s.contacts.size(); ++c) {
    const bool slip = (c % 5) < 2;
    s.contacts[c].tangential_force = Vec3(0, 0, (slip ? 1.0 : 0.3) * mu * s.contacts[c].normal_force);
    s.contacts[c].sliding = slip;
  }
  AnalysisOptions o;
  o.cluster.l_min = 2;
  o.cluster.l_max = 8;
  o.cluster.l_step = 1;
  const AnalysisResult r = analyze(s, o);
  EXPECT_NEAR(r.q, 0.4, 0.01);
  EXPECT_NEAR(r.q_sliding_flag, r.q, 1e-12);
  EXPECT_NEAR(r.z_iso, isostatic_z(r.q), 1e-12);
  EXPECT_DOUBLE_EQ(r.z_c, 6.0);
  EXPECT_EQ(r.l_star.status, LStarStatus::Found);
  EXPECT_NEAR(r.l_star.value, 4.0 + (r.z_iso - 4.5) / 0.3, 1e-9);
}

}  // namespace
}  // namespace packrelax::analysis
