// Fits on synthetic data with known parameters.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "analysis/fits.hpp"
#include "analysis/structure.hpp"

namespace packrelax::analysis {
namespace {

TEST(PowerLaw, RecoversKnownAlphaInsideItsInterval) {
  // z(r) = z_c + z1 (r − d)^α for r ∈ [d, 1.4d]: draw the neighbour distances by inverting the
  // cumulative count, plus z_c contacts just below d (which the fit must ignore). Repeated over
  // independent samples: the 95 % interval must cover α in most of them, and the mean be unbiased.
  const double alpha = 0.62, z1 = 7.0, xmax = 0.4;
  const int n_ref = 4000, reps = 40;
  const int n_near = static_cast<int>(std::lround(z1 * std::pow(xmax, alpha) * n_ref));
  int covered = 0;
  double mean = 0, mean_z1 = 0;
  for (int rep = 0; rep < reps; ++rep) {
    std::mt19937_64 rng(1000 + rep);
    std::uniform_real_distribution<double> u(0, 1);
    std::vector<double> dist;
    for (int k = 0; k < n_near; ++k) dist.push_back(1.0 + xmax * std::pow(u(rng), 1.0 / alpha));
    for (int k = 0; k < 5 * n_ref; ++k) dist.push_back(1.0 - 1e-5 * u(rng));
    const PowerLawFit f = fit_dzdr_power_law(dist, n_ref, PowerLawOptions{});
    ASSERT_EQ(f.status, FitStatus::Converged);
    ASSERT_LT(f.ci_high - f.ci_low, 0.1);
    covered += f.ci_low <= alpha && alpha <= f.ci_high;
    mean += f.alpha / reps;
    mean_z1 += f.z1 / reps;
  }
  EXPECT_GE(covered, 32) << "95 % interval covered alpha in " << covered << " of " << reps;
  EXPECT_NEAR(mean, alpha, 0.01);
  EXPECT_NEAR(mean_z1, z1, 0.03 * z1);
}

TEST(PowerLaw, StudentQuantile) {
  EXPECT_NEAR(student_t_quantile(0.975, 10), 2.228138851986, 1e-9);
  EXPECT_NEAR(student_t_quantile(0.975, 1e6), 1.959966, 1e-5);
}

TEST(LinearRegression, ExactLine) {
  const LinearFit f = linear_regression({0, 1, 2, 3}, {1, 3, 5, 7});
  ASSERT_TRUE(f.ok);
  EXPECT_NEAR(f.slope, 2, 1e-12);
  EXPECT_NEAR(f.intercept, 1, 1e-12);
  EXPECT_NEAR(f.slope_se, 0, 1e-12);
}

TEST(ErfFit, RecoversKnownAmplitude) {
  const double A = 5.6, r0 = 0.985, s = 0.012;
  std::vector<double> r, z;
  std::mt19937_64 rng(7);
  std::normal_distribution<double> noise(0, 0.005);
  for (double x = 0.9; x < 1.0 - 1e-12; x += 0.001) {
    r.push_back(x);
    z.push_back(0.5 * A * (1 + std::erf((x - r0) / (std::numbers::sqrt2 * s))) + noise(rng));
  }
  const ErfFit f = fit_erf_step(r, z, ErfCentre::Free);
  ASSERT_EQ(f.status, FitStatus::Converged) << f.message;
  EXPECT_NEAR(f.amplitude, A, 0.05);
  EXPECT_NEAR(f.centre, r0, 1e-3);
  EXPECT_NEAR(f.width, s, 1e-3);
}

TEST(ErfFit, AtContactFromSampledDistances) {
  // Contacts smeared by Gaussian noise about d: z(r) below d is half of z_DE at r = d.
  const double zc = 6.0, s = 0.015;
  const int n_ref = 20000;
  std::mt19937_64 rng(3);
  std::normal_distribution<double> g(1.0, s);
  NeighbourDistances nd;
  for (int k = 0; k < zc * n_ref; ++k) nd.sorted.push_back(g(rng));
  std::sort(nd.sorted.begin(), nd.sorted.end());
  nd.n_ref = n_ref;
  std::vector<double> r, z;
  for (double x = 0.9; x < 1.0 - 1e-12; x += 0.001) {
    r.push_back(x);
    z.push_back(nd.z_at(x));
  }
  const ErfFit f = fit_erf_step(r, z, ErfCentre::AtContact);
  ASSERT_EQ(f.status, FitStatus::Converged) << f.message;
  EXPECT_NEAR(f.amplitude, zc, 0.1);
  EXPECT_NEAR(f.width, s, 1e-3);
}

std::vector<double> sample_counts(const std::vector<double>& p, int n, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::discrete_distribution<int> dist(p.begin(), p.end());
  std::vector<double> c(p.size(), 0.0);
  for (int k = 0; k < n; ++k) c[dist(rng)] += 1;
  while (!c.empty() && c.back() == 0) c.pop_back();
  return c;
}

TEST(PzFit, GrandCanonicalRecoversZStar) {
  const double zs = 14.4;
  const auto p = pz_grand_canonical(zs, 14);
  double sum = 0, mean = 0;
  for (std::size_t z = 0; z < p.size(); ++z) {
    sum += p[z];
    mean += z * p[z];
  }
  EXPECT_NEAR(sum, 1.0, 1e-12);
  const auto c = sample_counts(p, 20000, 11);
  const PzFit f = fit_pz_grand_canonical(c);
  ASSERT_EQ(f.status, FitStatus::Converged) << f.message;
  EXPECT_GT(f.z_star_se, 0);
  EXPECT_NEAR(f.z_star, zs, std::max(4 * f.z_star_se, 0.05));
  EXPECT_LT(f.z_star_se, 0.3);
  EXPECT_LT(f.chi2 / std::max(f.dof, 1), 3.0);
}

TEST(PzFit, LambdaFormRecoversLambda) {
  const double lambda = 0.7, zs = isostatic_free_volume_z_star();
  EXPECT_NEAR(zs, 14.928203, 1e-6);
  const auto p = pz_lambda(lambda, zs, 14);
  const auto c = sample_counts(p, 20000, 5);
  const PzFit f = fit_pz_lambda(c);
  ASSERT_EQ(f.status, FitStatus::Converged) << f.message;
  EXPECT_NEAR(f.lambda, lambda, std::max(4 * f.lambda_se, 0.01));
  EXPECT_LT(f.lambda_se, 0.05);
  EXPECT_DOUBLE_EQ(f.z_star, zs);
}

TEST(LevenbergMarquardt, ExponentialDecay) {
  std::vector<double> t, y;
  for (int k = 0; k < 30; ++k) {
    t.push_back(0.1 * k);
    y.push_back(3.0 * std::exp(-1.7 * t.back()));
  }
  const ResidualFunction f = [&](const Eigen::VectorXd& p, Eigen::VectorXd& r) {
    for (int k = 0; k < 30; ++k) r[k] = p[0] * std::exp(-p[1] * t[k]) - y[k];
  };
  Eigen::VectorXd p0(2);
  p0 << 1.0, 1.0;
  const LmResult res = levenberg_marquardt(f, 30, p0);
  ASSERT_EQ(res.status, FitStatus::Converged);
  EXPECT_NEAR(res.params[0], 3.0, 1e-8);
  EXPECT_NEAR(res.params[1], 1.7, 1e-8);
}

}  // namespace
}  // namespace packrelax::analysis
