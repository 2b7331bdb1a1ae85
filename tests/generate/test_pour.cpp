// `generate`: the poured cylinder packing is reproducible for a seed (bit for bit, any thread count),
// stays inside its container, comes to rest, packs denser with lower friction, and rejects bad options.
#include <gtest/gtest.h>

#include <cmath>

#include "generate/pour.hpp"

using namespace packrelax;
using namespace packrelax::generate;

namespace {

// A small, quick pour: 150 spheres in a 6 d cylinder, settle criteria loose enough for a unit test.
PourOptions small_pour(std::uint64_t seed = 5, int threads = 1) {
  PourOptions o;
  o.n_spheres = 150;
  o.container_diameter = 6.0;
  o.seed = seed;
  o.threads = threads;
  o.max_steps = 400000;
  return o;
}

double mean_height(const Packing& p) {
  double z = 0;
  for (const Vec3& c : p.centres) z += c.z();
  return z / static_cast<double>(p.size());
}

}  // namespace

TEST(Pour, ReproducibleForASeedAndThreadIndependent) {
  PourOptions o = small_pour(5, 1);
  o.settle_kinetic = 1e-4;  // reproducibility does not need a full settle
  o.settle_force_ratio = 1.0;
  const PourResult a = pour_cylinder(o);
  const PourResult b = pour_cylinder(o);
  PourOptions o2 = o;
  o2.threads = 2;
  const PourResult c = pour_cylinder(o2);
  PourOptions o3 = o;
  o3.seed = 6;
  const PourResult d = pour_cylinder(o3);
  ASSERT_EQ(a.packing.size(), 150u);
  EXPECT_EQ(a.summary.steps, b.summary.steps);
  EXPECT_EQ(a.summary.steps, c.summary.steps);
  double diff_seed = 0;
  for (std::size_t i = 0; i < a.packing.size(); ++i) {
    EXPECT_EQ(a.packing.centres[i], b.packing.centres[i]) << i;
    EXPECT_EQ(a.packing.centres[i], c.packing.centres[i]) << i;
    diff_seed = std::max(diff_seed, (a.packing.centres[i] - d.packing.centres[i]).norm());
  }
  EXPECT_GT(diff_seed, 0.1 * o.material.bead_diameter);  // another seed gives another packing
}

TEST(Pour, SettlesInsideTheContainer) {
  const PourOptions o = small_pour();
  const PourResult r = pour_cylinder(o);
  ASSERT_TRUE(r.summary.settled()) << r.summary.message;
  const double d = o.material.bead_diameter, rc = 0.5 * o.container_diameter * d;
  const Packing& p = r.packing;
  EXPECT_EQ(p.radii.size(), p.size());
  for (std::size_t i = 0; i < p.size(); ++i) {
    const Vec3& c = p.centres[i];
    EXPECT_LT(std::hypot(c.x(), c.y()), rc - 0.5 * d + 1e-2 * d) << i;  // overlaps with the wall ≪ d
    EXPECT_GT(c.z(), 0.5 * d - 1e-2 * d) << i;
    for (std::size_t j = i + 1; j < p.size(); ++j) EXPECT_GT((c - p.centres[j]).norm(), 0.99 * d) << i << " " << j;
  }
  // A bed, not a gas: most spheres carry contacts, and the deposit column has collapsed.
  EXPECT_GT(r.summary.z_mean, 3.0);
  EXPECT_LT(r.summary.bed_height, 0.75 * r.summary.deposit_height);
  EXPECT_LE(r.summary.kinetic_per_sphere, o.settle_kinetic);
  EXPECT_LE(r.summary.max_force_ratio, o.settle_force_ratio);
  EXPECT_GT(r.summary.n_wall_contacts, 0);
  // The summary says what was used.
  const auto j = r.summary.to_json(o);
  EXPECT_EQ(j.at("settled"), true);
  EXPECT_EQ(j.at("seed"), 5);
  EXPECT_DOUBLE_EQ(j.at("youngs_modulus_pour_Pa").get<double>(), o.stiffness_scale * o.material.youngs_modulus);
}

TEST(Pour, LowerFrictionPacksDenser) {
  // Same N, container and seed: the low-friction pour fills less height (barycentre ∝ 1/φ). (μ = 0
  // itself has no angle of repose: its free surface keeps flowing flat under the drag for a long time.)
  PourOptions lo = small_pour(9), hi = small_pour(9);
  lo.material.friction = 0.05;
  hi.material.friction = 0.8;
  const PourResult a = pour_cylinder(lo), b = pour_cylinder(hi);
  ASSERT_TRUE(a.summary.settled()) << a.summary.message;
  ASSERT_TRUE(b.summary.settled()) << b.summary.message;
  const double za = mean_height(a.packing), zb = mean_height(b.packing);
  std::printf("mean centre height: mu = 0.05: %.4f d, mu = 0.8: %.4f d\n", za / lo.material.bead_diameter,
              zb / hi.material.bead_diameter);
  EXPECT_LT(za, 0.97 * zb);
}

TEST(Pour, StepLimitIsReportedNotSettled) {
  PourOptions o = small_pour();
  o.max_steps = 2000;  // still falling
  const PourResult r = pour_cylinder(o);
  EXPECT_FALSE(r.summary.settled());
  EXPECT_EQ(r.summary.stop, PourStop::StepLimit);
  EXPECT_NE(r.summary.message.find("not settled"), std::string::npos);
}

TEST(Pour, BadOptionsAreRejected) {
  auto expect_bad = [](PourOptions o) { EXPECT_THROW(o.validate(), InputError); };
  PourOptions o = small_pour();
  o.n_spheres = 0;
  expect_bad(o);
  o = small_pour();
  o.container_diameter = 0.9;
  expect_bad(o);
  o = small_pour();
  o.initial_packing_fraction = 0.5;
  expect_bad(o);
  o = small_pour();
  o.stiffness_scale = 0;
  expect_bad(o);
  o = small_pour();
  o.material.friction = -0.1;
  expect_bad(o);
  o = small_pour();
  o.drag_time = std::nan("");
  expect_bad(o);
}
