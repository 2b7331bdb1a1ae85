// `generate`: the poured cylinder packing is reproducible for a seed (bit for bit, any thread count),
// stays inside its container, comes to rest, packs denser with lower friction, and rejects bad options;
// the polydisperse diameters have the requested distribution, and a polydisperse bed rests on each
// bead's own radius.
#include <gtest/gtest.h>

#include <algorithm>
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
  o = small_pour();
  o.polydispersity = -0.01;
  expect_bad(o);
  o = small_pour();
  o.polydispersity = 1.0 / 3.0;
  expect_bad(o);
  o = small_pour();
  o.container_diameter = 1.1;  // holds a sphere of 1 d, not the largest of S = 0.1 (1.3 d)
  o.polydispersity = 0.1;
  expect_bad(o);
}

TEST(PourDiameters, TruncatedNormalWithTheRequestedSpread) {
  const DiameterTruncation tr = diameter_truncation();
  EXPECT_NEAR(tr.t, 3.0 * tr.c, 1e-12);  // |D/d − 1| ≤ S t / c = 3 S
  EXPECT_NEAR(tr.t, 2.954, 2e-3);
  const double s = 0.02;
  const std::size_t n = 200000;
  const std::vector<double> dia = draw_diameters(n, s, 3);
  ASSERT_EQ(dia.size(), n);
  double sum = 0, dev = 0;
  for (double x : dia) {
    sum += x;
    dev = std::max(dev, std::abs(x - 1.0));
  }
  const double mean = sum / static_cast<double>(n);
  double ss = 0;
  for (double x : dia) ss += (x - mean) * (x - mean);
  const double sd = std::sqrt(ss / static_cast<double>(n - 1));
  // Standard errors for n = 2·10⁵: mean S/√n = 4.5·10⁻⁵; sample sd √((κ − 1)/(4n)) S = 1.5·10⁻³ S
  // (kurtosis κ ≈ 2.9 once truncated). Bounds at ~4 standard errors.
  EXPECT_NEAR(mean, 1.0, 2e-4);
  EXPECT_NEAR(sd / mean, s, 0.007 * s);
  EXPECT_LE(dev, 3 * s * (1 + 1e-12));
  EXPECT_GT(dev, 2.9 * s);  // truncated at 3 S, not earlier (~230 of 2·10⁵ lie beyond 2.9 S)
  // Monodisperse: exactly 1; another seed: other diameters.
  for (double x : draw_diameters(10, 0.0, 3)) EXPECT_EQ(x, 1.0);
  EXPECT_NE(draw_diameters(10, s, 3), draw_diameters(10, s, 4));
  EXPECT_THROW(draw_diameters(10, -0.01, 3), InputError);
  EXPECT_THROW(draw_diameters(10, 0.34, 3), InputError);
  EXPECT_THROW(draw_diameters(10, std::nan(""), 3), InputError);
}

TEST(Pour, PolydisperseBedRestsOnEachBeadsOwnRadius) {
  PourOptions o = small_pour(5);
  o.polydispersity = 0.03;
  const PourResult r = pour_cylinder(o);
  ASSERT_TRUE(r.summary.settled()) << r.summary.message;
  const double d = o.material.bead_diameter, rc = 0.5 * o.container_diameter * d;
  const Packing& p = r.packing;
  const std::vector<double> dia = draw_diameters(o.n_spheres, o.polydispersity, o.seed);
  ASSERT_EQ(p.radii.size(), p.size());
  std::size_t touching = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    EXPECT_DOUBLE_EQ(2 * p.radii[i] / d, dia[i]) << i;
    const Vec3& c = p.centres[i];
    EXPECT_LT(std::hypot(c.x(), c.y()), rc - p.radii[i] + 1e-2 * d) << i;
    EXPECT_GT(c.z(), p.radii[i] - 1e-2 * d) << i;
    for (std::size_t j = i + 1; j < p.size(); ++j) {
      const double gap = (c - p.centres[j]).norm() - p.radii[i] - p.radii[j];
      EXPECT_GT(gap, -1e-2 * d) << i << " " << j;  // overlaps with the own radii ≪ d
      touching += gap < 0;
    }
  }
  // The contacts the DEM counted are those of the own radii (to one contact: a pair at zero overlap may
  // round either way).
  const double n = static_cast<double>(p.size());
  EXPECT_NEAR(2.0 * static_cast<double>(touching) / n, r.summary.z_mean, 2.0 / n + 1e-12);
  EXPECT_NEAR(r.summary.diameters.sd_over_mean, 0.03, 0.01);
  EXPECT_LE(r.summary.diameters.max, 1.09 + 1e-12);
  const auto j = r.summary.to_json(o);
  EXPECT_EQ(j.at("polydispersity"), 0.03);
  EXPECT_DOUBLE_EQ(j.at("diameters_written").at("sd_over_mean").get<double>(), r.summary.diameters.sd_over_mean);
}

TEST(Pour, PolydisperseParallelPourIsThreadIndependent) {
  // min_parallel_pairs = 0: the parallel force loop runs even on this small bed.
  PourOptions o = small_pour(7, 1);
  o.polydispersity = 0.02;
  o.settle_kinetic = 1e-4;
  o.settle_force_ratio = 1.0;
  o.min_parallel_pairs = 0;
  PourOptions o2 = o;
  o2.threads = 2;
  const PourResult a = pour_cylinder(o), b = pour_cylinder(o2);
  EXPECT_EQ(a.summary.steps, b.summary.steps);
  for (std::size_t i = 0; i < a.packing.size(); ++i) {
    EXPECT_EQ(a.packing.centres[i], b.packing.centres[i]) << i;
    EXPECT_EQ(a.packing.radii[i], b.packing.radii[i]) << i;
  }
}
