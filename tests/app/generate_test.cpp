// End-to-end `packrelax generate`: the file it writes is a standard packing that `info` reads back as
// a cylinder with a flat floor of the requested diameter; the same seed gives the same file; a pour
// that does not settle exits 3 and writes nothing; bad options exit 2. A polydisperse pour writes each
// bead's own radius, with the requested spread, and read at the nominal diameter its contacts overlap
// as a polydisperse bed's do.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <sstream>

#include <nlohmann/json.hpp>

#include "io/json_io.hpp"
#include "io/reader.hpp"
#include "run_cli.hpp"
#include "testing.hpp"

using packrelax::read_json;
using packrelax::testing::run_cli;
using packrelax::testing::scratch_dir;

namespace {
std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}
const std::string kSmall = "generate -n 300 --container-diameter 8 --seed 11 ";
}  // namespace

TEST(CliGenerate, WritesAReproduciblePackingThatInfoReadsAsACylinder) {
  const auto dir = scratch_dir("generate_cli");
  const auto a = dir / "a.csv", b = dir / "b.csv";
  auto r = run_cli(kSmall + "-o " + a.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("[generate] step"), std::string::npos) << "no progress line: " << r.err;
  ASSERT_EQ(run_cli(kSmall + "--threads 2 -o " + b.string()).exit_code, 0);
  EXPECT_EQ(slurp(a), slurp(b));  // same seed, other thread count: the same bytes
  const auto j = read_json(a.string() + ".json");
  EXPECT_EQ(j.at("settled"), true);
  EXPECT_EQ(j.at("n_spheres"), 300);
  EXPECT_EQ(j.at("read_with"), "--length-unit d --diameter 1");

  auto info = run_cli("info " + a.string() + " --length-unit d --diameter 1 --shell 1 --json");
  ASSERT_EQ(info.exit_code, 0) << info.err;
  const auto ij = nlohmann::json::parse(info.out);
  EXPECT_EQ(ij["n"], 300);
  EXPECT_EQ(ij["container"]["kind"], "cylinder");
  EXPECT_NEAR(ij["container"]["wall_radius_d"].get<double>(), 4.0, 0.05);
  EXPECT_EQ(ij["container"]["floor"]["kind"], "flat");
}

TEST(CliGenerate, PolydispersePourHasTheSpreadAndTheOverlapsAtTheNominalDiameter) {
  const double s = 0.02;
  const auto dir = scratch_dir("generate_poly");
  const auto a = dir / "a.csv", b = dir / "b.csv";
  const std::string cmd = kSmall + "--polydispersity 0.02 ";
  auto r = run_cli(cmd + "-o " + a.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  ASSERT_EQ(run_cli(cmd + "--threads 2 -o " + b.string()).exit_code, 0);
  // Same seed, other thread count: the same bytes. (300 beads list fewer pairs than the DEM's
  // min_parallel_pairs, so both runs take the serial force loop; Pour.PolydisperseParallelPourIs-
  // ThreadIndependent in tests/generate runs the parallel one.)
  EXPECT_EQ(slurp(a), slurp(b));

  const packrelax::Packing p = packrelax::read_packing(a);
  ASSERT_EQ(p.size(), 300u);
  ASSERT_TRUE(p.has_radii());
  const double n = static_cast<double>(p.size());
  double sum = 0, dev = 0;
  for (double x : p.radii) {
    sum += 2 * x;
    dev = std::max(dev, std::abs(2 * x - 1.0));
  }
  const double mean = sum / n;
  double ss = 0;
  for (double x : p.radii) ss += (2 * x - mean) * (2 * x - mean);
  const double spread = std::sqrt(ss / (n - 1)) / mean;
  // Standard errors for N = 300: the mean S/√N = 1.2·10⁻³; the sample sd √((κ − 1)/(4N)) S ≈ 0.040 S
  // (kurtosis κ ≈ 2.9 for the normal truncated at ±2.95 sd). Bounds at 4 standard errors.
  EXPECT_NEAR(mean, 1.0, 4 * s / std::sqrt(n));
  EXPECT_NEAR(spread, s, 0.16 * s);
  EXPECT_LE(dev, 3 * s + 1e-12);  // truncated at the nominal mean ± 3 S
  const auto j = read_json(a.string() + ".json");
  EXPECT_EQ(j.at("polydispersity"), s);
  EXPECT_NEAR(j.at("diameters_written").at("sd_over_mean").get<double>(), spread, 1e-12);

  // Touching neighbours (overlapping with their own radii) sit at |x_i − x_j| ≈ (D_i + D_j)/2, so read
  // at the nominal diameter 1 their overlap 1 − |x_i − x_j| ≈ −(ε_i + ε_j)/2 (D = 1 + ε) is normal with
  // sd S/√2, and those where it is positive overlap by S/√π on average (the mean of a half-normal,
  // σ √(2/π)); the elastic overlaps of the pour (~2·10⁻⁴ d on average, < 2·10⁻³ d: checked) raise
  // it by ~2 %. Statistical error: ~300 positive overlaps (half of N z/2 ≈ 600 contacts) of a
  // half-normal (sd/mean 0.76), contacts sharing beads, and the sample sd of 300 diameters (±4 %):
  // measured over seeds 1–10 of this pour, mean overlap / (S/√π) = 0.83–1.06 (sd 0.065). Bounds
  // ±30 %, 4.6 of those sd (a monodisperse pour gives ~2·10⁻⁴ d, 50× below the lower bound).
  double pos_sum = 0, max_true = 0;
  std::size_t touching = 0, pos = 0;
  for (std::size_t i = 0; i < p.size(); ++i)
    for (std::size_t k = i + 1; k < p.size(); ++k) {
      const double dist = (p.centres[i] - p.centres[k]).norm();
      const double true_overlap = p.radii[i] + p.radii[k] - dist;
      if (true_overlap <= 0) continue;
      ++touching;
      max_true = std::max(max_true, true_overlap);
      if (dist < 1.0) {
        ++pos;
        pos_sum += 1.0 - dist;
      }
    }
  ASSERT_GT(pos, 100u) << touching << " touching pairs";
  const double mean_overlap = pos_sum / static_cast<double>(pos), expected = s / std::sqrt(std::numbers::pi);
  std::printf("touching pairs %zu, overlapping at d: %zu, mean overlap %.5f d (expected S/sqrt(pi) = %.5f d), "
              "max elastic overlap %.2e d\n", touching, pos, mean_overlap, expected, max_true);
  EXPECT_LT(max_true, 2e-3);
  EXPECT_NEAR(mean_overlap, expected, 0.3 * expected);
}

TEST(CliGenerate, UnsettledPourExitsThreeAndWritesNothing) {
  const auto out = scratch_dir("generate_unsettled") / "x.csv";
  auto r = run_cli(kSmall + "--max-steps 1000 -o " + out.string());
  EXPECT_EQ(r.exit_code, 3);
  EXPECT_NE(r.err.find("not settled"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(out));
  EXPECT_FALSE(std::filesystem::exists(out.string() + ".json"));
}

TEST(CliGenerate, BadOptionsExitTwo) {
  const auto out = scratch_dir("generate_bad") / "x.csv";
  for (const std::string bad : {"-n 0", "--container-diameter 0.5", "--friction -1", "--initial-packing-fraction 0.6",
                                 "--polydispersity -0.1", "--polydispersity 0.4"}) {
    auto r = run_cli("generate " + bad + " -o " + out.string());
    EXPECT_EQ(r.exit_code, 2) << bad;
    EXPECT_NE(r.err.find("error"), std::string::npos) << bad << ": " << r.err;
    EXPECT_FALSE(std::filesystem::exists(out)) << bad;
  }
}
