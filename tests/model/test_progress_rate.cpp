// The progress lines' rate and ETA (model/progress_rate.hpp) against sequences whose answer is known.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "model/progress_rate.hpp"

using packrelax::format_eta;
using packrelax::ProgressEstimate;
using packrelax::ProgressRate;

// r(t) = r0 e^{−t/τ}, 10 counter units per second: ETA to r_target is τ ln(r(t_last)/r_target).
TEST(ProgressRate, ExponentialDecayGivesTheExactEtaAndRate) {
  ProgressRate pr(30.0);
  const double r0 = 1.0, tau = 5.0;
  for (int k = 0; k <= 20; ++k) pr.add(k, 10 * k, r0 * std::exp(-k / tau));
  const ProgressEstimate e = pr.estimate(1e-10);
  EXPECT_NEAR(e.rate_per_second, 10.0, 1e-12);
  EXPECT_NEAR(e.eta_seconds, tau * std::log(std::exp(-20 / tau) / 1e-10), 1e-9);
  EXPECT_FALSE(e.at_target);
}

// An oscillating residual (the DEM's, by factors of ~10 between checks) around a decaying trend
// still gives the trend's ETA; a two-point estimate would flip between "?" and "0s".
TEST(ProgressRate, OscillationAroundATrendGivesTheTrendsEta) {
  ProgressRate pr(1000.0);
  const double tau = 20.0;
  for (int k = 0; k <= 200; ++k) pr.add(k, k, std::exp(-k / tau) * (k % 2 ? 10.0 : 0.1));
  const ProgressEstimate e = pr.estimate(1e-8);
  ASSERT_GE(e.eta_seconds, 0);
  // The fit's line at t = 200 is the trend e^{−10} (the ±ln 10 alternation averages out, up to its
  // small correlation with t): ETA ≈ τ ln(e^{−10} / target), whichever side the last sample is on.
  EXPECT_NEAR(e.eta_seconds, tau * std::log(std::exp(-10.0) / 1e-8), 0.02 * tau * std::log(std::exp(-10.0) / 1e-8));
  pr.add(201, 201, std::exp(-201 / tau) * 10.0);
  EXPECT_NEAR(pr.estimate(1e-8).eta_seconds, e.eta_seconds - 1.0, 0.02 * e.eta_seconds);
}

TEST(ProgressRate, RisingOrFlatResidualHasNoEstimate) {
  ProgressRate rising(30.0), flat(30.0);
  for (int k = 0; k < 10; ++k) {
    rising.add(k, k, 1e-3 * (1 + k));
    flat.add(k, k, 1e-3);
  }
  EXPECT_LT(rising.estimate(1e-10).eta_seconds, 0);
  EXPECT_LT(flat.estimate(1e-10).eta_seconds, 0);
  EXPECT_EQ(format_eta(rising.estimate(1e-10)), "?");
  EXPECT_NEAR(flat.estimate(1e-10).rate_per_second, 1.0, 1e-12);
}

TEST(ProgressRate, AtTargetIsReportedAsSuchNotAsZeroSeconds) {
  ProgressRate pr(30.0);
  pr.add(0, 0, 1e-3);
  pr.add(1, 100, 5e-5);
  const ProgressEstimate e = pr.estimate(1e-4);
  EXPECT_TRUE(e.at_target);
  EXPECT_EQ(e.eta_seconds, 0);
  EXPECT_EQ(format_eta(e), "at target");
}

TEST(ProgressRate, WindowForgetsOldSamplesButKeepsEnoughToFit) {
  ProgressRate pr(10.0, 3);
  // A fast decay long ago, then a slow one: only the last 10 s count.
  for (int k = 0; k <= 50; ++k) pr.add(k, k, k < 30 ? std::exp(-k) : std::exp(-30.0 - 0.1 * (k - 30)));
  const ProgressEstimate e = pr.estimate(std::exp(-40.0));
  EXPECT_NEAR(e.eta_seconds, 80.0, 1e-6);  // ln(e^{−32}/e^{−40}) / 0.1
  // A solve that reports once a minute keeps its last min_samples reports.
  ProgressRate slow(10.0, 3);
  for (int k = 0; k < 5; ++k) slow.add(60.0 * k, k, std::exp(-0.01 * 60 * k));
  EXPECT_NEAR(slow.estimate(std::exp(-5.0)).eta_seconds, (5.0 - 2.4) / 0.01, 1e-6);
  EXPECT_NEAR(slow.estimate(std::exp(-5.0)).rate_per_second, 2.0 / 120.0, 1e-12);
}

TEST(ProgressRate, NonFiniteRatiosAreLeftOutOfTheFit) {
  ProgressRate pr(30.0);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  pr.add(0, 0, 1.0);
  pr.add(1, 1, nan);
  pr.add(2, 2, std::exp(-2.0));
  pr.add(3, 3, 0.0);
  pr.add(4, 4, std::exp(-4.0));
  EXPECT_NEAR(pr.estimate(std::exp(-10.0)).eta_seconds, 6.0, 1e-9);
  EXPECT_EQ(format_eta(ProgressEstimate{}), "?");
}

TEST(ProgressRate, EtaFormatsInSecondsMinutesHours) {
  ProgressEstimate e;
  e.eta_seconds = 0.44;
  EXPECT_EQ(format_eta(e), "0.4s");
  e.eta_seconds = 42.4;
  EXPECT_EQ(format_eta(e), "42s");
  e.eta_seconds = 600;
  EXPECT_EQ(format_eta(e), "10.0min");
  e.eta_seconds = 3 * 3600;
  EXPECT_EQ(format_eta(e), "3.0h");
}
