// Perturbation statistics and reproducibility.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "fixtures.hpp"
#include "geometry/perturb.hpp"

namespace packrelax {
namespace {

constexpr double kD = 1.59e-3;

Packing ideal(int n_side) {
  return packrelax::testing::make_packing(packrelax::testing::cubic_lattice(n_side, n_side, n_side), kD);
}

// Standard deviation of N(0,1) truncated to |g| ≤ t.
double truncated_sd(double t) {
  const double phi = std::exp(-0.5 * t * t) / std::sqrt(2 * std::numbers::pi);
  const double mass = std::erf(t / std::sqrt(2.0));
  return std::sqrt(1.0 - 2.0 * t * phi / mass);
}

struct Moments {
  double mean = 0, sd = 0;
};
Moments moments(const std::vector<double>& v) {
  Moments m;
  for (double x : v) m.mean += x;
  m.mean /= static_cast<double>(v.size());
  for (double x : v) m.sd += (x - m.mean) * (x - m.mean);
  m.sd = std::sqrt(m.sd / static_cast<double>(v.size() - 1));
  return m;
}

TEST(Perturb, StatisticsMatchTheRequest) {
  const Packing p0 = ideal(28);  // 21952 spheres
  const double n = static_cast<double>(p0.size());
  PerturbOptions o;
  o.polydispersity = 0.02;
  o.position_noise = 1e-3;
  o.seed = 42;
  PerturbSummary sum;
  const Packing p = perturb(p0, o, &sum);
  ASSERT_EQ(p.radii.size(), p0.size());

  std::vector<double> rel(p.size());
  for (std::size_t k = 0; k < p.size(); ++k) rel[k] = p.radii[k] / (0.5 * kD);
  const Moments r = moments(rel);
  const double sd_want = o.polydispersity * truncated_sd(o.truncation);
  EXPECT_NEAR(r.mean, 1.0, 4 * sd_want / std::sqrt(n));
  EXPECT_NEAR(r.sd / sd_want, 1.0, 4 / std::sqrt(2 * n));
  EXPECT_NEAR(sum.radius_spread, r.sd, 1e-12);
  for (double x : rel) {
    EXPECT_GE(x, 1 - o.truncation * o.polydispersity);
    EXPECT_LE(x, 1 + o.truncation * o.polydispersity);
  }

  // Per-coordinate jitter: each component N(0, E d); |Δx| has rms √3 E d.
  std::vector<double> comp;
  double sq = 0;
  for (std::size_t k = 0; k < p.size(); ++k) {
    const Vec3 dx = (p.centres[k] - p0.centres[k]) / kD;
    for (int a = 0; a < 3; ++a) comp.push_back(dx[a]);
    sq += dx.squaredNorm();
  }
  const Moments c = moments(comp);
  const double E = o.position_noise;
  EXPECT_NEAR(c.mean, 0.0, 4 * E / std::sqrt(3 * n));
  EXPECT_NEAR(c.sd / E, 1.0, 4 / std::sqrt(2 * 3 * n));
  EXPECT_NEAR(std::sqrt(sq / n) / (std::sqrt(3.0) * E), 1.0, 4 / std::sqrt(2 * 3 * n));
  EXPECT_NEAR(sum.rms_displacement, std::sqrt(sq / n), 1e-12);
  // Mean length of a 3-D Gaussian vector: σ √(8/π).
  EXPECT_NEAR(sum.mean_displacement / (E * std::sqrt(8 / std::numbers::pi)), 1.0, 0.01);
  EXPECT_EQ(p.ids, p0.ids);
  EXPECT_EQ(p.nominal_diameter, p0.nominal_diameter);
}

TEST(Perturb, IsotropicJitterHasRmsLengthE) {
  const Packing p0 = ideal(28);
  PerturbOptions o;
  o.position_noise = 0.01;
  o.jitter = JitterModel::Isotropic;
  PerturbSummary sum;
  perturb(p0, o, &sum);
  EXPECT_NEAR(sum.rms_displacement / o.position_noise, 1.0, 4 / std::sqrt(2 * 3 * 21952.0));
}

TEST(Perturb, ReproducibleForASeedAndIndependentStreams) {
  const Packing p0 = ideal(10);
  PerturbOptions o;
  o.polydispersity = 0.03;
  o.position_noise = 0.002;
  o.seed = 7;
  const Packing a = perturb(p0, o), b = perturb(p0, o);
  EXPECT_EQ(a.radii, b.radii);
  for (std::size_t k = 0; k < a.size(); ++k) ASSERT_EQ(a.centres[k], b.centres[k]);
  o.seed = 8;
  const Packing c = perturb(p0, o);
  EXPECT_NE(a.radii, c.radii);
  EXPECT_NE(a.centres[0], c.centres[0]);
  // Changing S leaves the centres alone (separate streams).
  o.seed = 7;
  o.polydispersity = 0.05;
  const Packing d = perturb(p0, o);
  for (std::size_t k = 0; k < a.size(); ++k) ASSERT_EQ(a.centres[k], d.centres[k]);
  EXPECT_NE(a.radii, d.radii);
  // Zero noise is the identity (radii = d/2).
  const Packing e = perturb(p0, PerturbOptions{});
  for (std::size_t k = 0; k < e.size(); ++k) {
    ASSERT_EQ(e.centres[k], p0.centres[k]);
    ASSERT_EQ(e.radii[k], 0.5 * kD);
  }
}

TEST(Perturb, NormalSourceIsPinned) {
  // The generator is our own Box–Muller on mt19937_64: same numbers on every platform.
  NormalSource a(123), b(123);
  for (int k = 0; k < 100; ++k) ASSERT_EQ(a(), b());
  NormalSource g(1);
  double s = 0, s2 = 0;
  const int n = 200000;
  for (int k = 0; k < n; ++k) {
    const double x = g();
    s += x;
    s2 += x * x;
  }
  EXPECT_NEAR(s / n, 0.0, 4 / std::sqrt(n));
  EXPECT_NEAR(s2 / n, 1.0, 4 * std::sqrt(2.0 / n));
}

TEST(Perturb, RejectsBadOptions) {
  const Packing p0 = ideal(3);
  PerturbOptions o;
  o.polydispersity = -0.1;
  EXPECT_THROW(perturb(p0, o), InputError);
  o = {};
  o.position_noise = std::nan("");
  EXPECT_THROW(o.validate(), InputError);
  o = {};
  o.polydispersity = 0.3;  // 0.3 × 4 ≥ 1: radii could reach zero
  EXPECT_THROW(o.validate(), InputError);
  o.truncation = 3.0;       // 0.9 < 1: fine
  EXPECT_NO_THROW(o.validate());
  o = {};
  o.truncation = 0.5;
  EXPECT_THROW(o.validate(), InputError);
  Packing bad = p0;
  bad.nominal_diameter = 0;
  EXPECT_THROW(perturb(bad, PerturbOptions{}), InputError);
}

}  // namespace
}  // namespace packrelax
