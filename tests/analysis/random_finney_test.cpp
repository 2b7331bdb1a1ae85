// Disordered inputs: ideal-gas g(r), the Finney packing, a relaxed-looking state with forces and
// the written report.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>

#include "analysis/analysis.hpp"
#include "lattices.hpp"
#include "testing.hpp"

namespace packrelax::analysis {
namespace {

TEST(RandomPoints, PairCorrelationIsOneWithinStatisticalError) {
  const double L = 24.0;
  const int n = 16000;
  std::mt19937_64 rng(99);
  std::uniform_real_distribution<double> u(0, L);
  std::vector<Vec3> pts(n);
  for (auto& p : pts) p = Vec3(u(rng), u(rng), u(rng));
  StaticState s = test::make_state(pts, 1.0, 0.0, false);
  AnalysisOptions o;
  o.margin = 4.0;
  o.gr_r_max = 4.0;
  o.gr_bin = 0.1;
  o.gr_normalisation = GrNormalisation::Density;  // Voronoi density N/ΣV, no rescaling
  const AnalysisResult r = analyze(s, o);
  ASSERT_GT(r.n, 3000u);
  EXPECT_NEAR(r.gr.density, n / (L * L * L), 0.05 * n / (L * L * L));
  double worst = 0, mean = 0;
  int bins = 0;
  for (std::size_t b = 0; b < r.gr.g.size(); ++b) {
    const double expected = r.gr.n_ref[b] * r.gr.density * 4.0 / 3.0 * std::numbers::pi *
                            (std::pow(r.gr.r_hi[b], 3) - std::pow(r.gr.r_lo[b], 3));
    if (expected < 50) continue;
    // Each pair is seen from both ends: the variance is about twice the Poisson one.
    const double sigma = std::sqrt(2.0 / expected);
    worst = std::max(worst, std::abs(r.gr.g[b] - 1.0) / sigma);
    mean += r.gr.g[b];
    ++bins;
  }
  ASSERT_GT(bins, 20);
  EXPECT_LT(worst, 5.0);
  EXPECT_NEAR(mean / bins, 1.0, 0.03);
}

std::vector<Vec3> read_finney(const std::filesystem::path& f) {
  std::ifstream in(f);
  std::vector<Vec3> pts;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ss(line);
    long id;
    double x, y, z;
    if (ss >> id >> x >> y >> z) pts.emplace_back(x, y, z);
  }
  return pts;
}

TEST(Finney, CorePackingFraction) {
  const auto f = testing::shared_dir() / "data/external/finney1970/finney_4021_centres.txt";
  if (!std::filesystem::exists(f)) PACKRELAX_SKIP_OR_FAIL_ON_CI("Finney packing not found at " << f);
  const auto pts = read_finney(f);
  ASSERT_EQ(pts.size(), 4021u);
  StaticState s = test::make_state(pts, 2.0, 0.0, false);  // radius 1 units: d = 2
  s.route = "raw";
  const AnalysisResult r = analyze(s, AnalysisOptions{});
  EXPECT_EQ(r.selection_used, SelectionRule::HullMargin);
  EXPECT_GT(r.n, 300u);
  EXPECT_EQ(r.n_cells_bounded, r.n);
  EXPECT_NEAR(r.phi, 0.637, 0.01);
  EXPECT_TRUE(std::isnan(r.q));
  EXPECT_FALSE(r.unavailable.empty());
  EXPECT_GT(r.gz.max, 4.0);
  const auto dir = testing::scratch_dir("finney_analysis");
  write_analysis(dir.string(), r);
  std::ifstream js(dir / "analysis.json");
  const auto j = nlohmann::json::parse(js);
  EXPECT_EQ(j["n"].get<std::size_t>(), r.n);
  EXPECT_TRUE(j["q"].is_null());
  EXPECT_TRUE(j["l_star"].is_null());
  EXPECT_GT(j["unavailable"].size(), 3u);
  for (const char* name : {"gr.csv", "zr.csv", "gz.csv", "pz.csv", "z_vs_phi.csv", "lstar_curve.csv", "tables.md", "tables.csv"})
    EXPECT_TRUE(std::filesystem::exists(dir / name)) << name;
  EXPECT_FALSE(std::filesystem::exists(dir / "force_distribution.csv"));
  std::cout << "Finney: n = " << r.n << ", phi = " << r.phi << ", z(geom) = " << r.z_c << ", alpha = " << r.alpha.alpha
            << " [" << r.alpha.ci_low << ", " << r.alpha.ci_high << "], z_DE = " << r.erf.amplitude
            << ", gz(0.004) = " << r.gz.at_probe << ", max gz = " << r.gz.max << "\n";
  // Deconvolution estimate (erf centred at d): Finney's raw contacts smeared over ~1 % of d.
  EXPECT_EQ(r.erf.status, FitStatus::Converged);
  EXPECT_GT(r.z_de(), 4.0);
  EXPECT_LT(r.z_de(), 8.0);
  EXPECT_GT(r.alpha.alpha, 0.3);
  EXPECT_LT(r.alpha.alpha, 0.8);
}

// A jittered FCC lattice with a fixed shell, contacts with random forces: every curve present.
TEST(StateWithForces, AllCurvesAndReport) {
  const double d = 1.59e-3;
  auto pts = test::lattice_points(test::Lattice::FCC, 10, d * 1.002);
  std::mt19937_64 rng(5);
  std::normal_distribution<double> jit(0, 0.003 * d);
  for (auto& p : pts) p += Vec3(jit(rng), jit(rng), jit(rng));
  StaticState s = test::make_state(pts, d, 3.0, true, 0.0);
  s.has_forces = true;
  s.route = "implicit";
  s.material.friction = 0.28;
  std::exponential_distribution<double> ex(1.0);
  std::uniform_real_distribution<double> uu(0, 1);
  for (auto& c : s.contacts) {
    c.normal_force = 1e-3 * ex(rng);
    const double m = uu(rng) < 0.15 ? 1.0 : 0.6 * uu(rng);
    c.tangential_force = Vec3(m * 0.28 * c.normal_force, 0, 0);
  }
  ASSERT_GT(s.contacts.size(), 1000u);
  const AnalysisResult r = analyze(s, AnalysisOptions{});
  EXPECT_TRUE(r.unavailable.empty());
  EXPECT_NEAR(r.q, 0.15, 0.05);
  EXPECT_FALSE(r.force_distribution.empty());
  EXPECT_EQ(r.depth_profile.size(), 10u);
  EXPECT_FALSE(r.force_vs_z.empty());
  EXPECT_FALSE(r.force_vs_phi.empty());
  EXPECT_FALSE(r.pressure_vs_volume.empty());
  // Exponential forces: pdf of F/<F> at small f ≈ e^{−f}.
  EXPECT_NEAR(r.force_distribution.rows[0][1], std::exp(-0.05), 0.15);
  const auto dir = testing::scratch_dir("forces_analysis");
  write_analysis(dir.string(), r);
  for (const char* name : {"analysis.json", "force_distribution.csv", "depth_profile.csv", "force_vs_z.csv",
                           "force_vs_phi.csv", "pressure_vs_volume.csv", "tables.md", "tables.csv"})
    EXPECT_TRUE(std::filesystem::exists(dir / name)) << name;
  std::ifstream js(dir / "analysis.json");
  const auto j = nlohmann::json::parse(js);
  for (const char* key : {"n", "phi", "z_c", "q", "z_iso", "l_star", "alpha", "z_de", "gz_at_0004", "gz_max", "pz_fit",
                          "unavailable"})
    EXPECT_TRUE(j.contains(key)) << key;
  EXPECT_TRUE(j["alpha"].contains("ci_low"));
  EXPECT_TRUE(j["q"].is_number());
}

TEST(Options, Validation) {
  AnalysisOptions o;
  EXPECT_NO_THROW(o.validate());
  o.margin = -1;
  EXPECT_THROW(o.validate(), InputError);
  o = {};
  o.q_epsilon = 1.5;
  EXPECT_THROW(o.validate(), InputError);
  o = {};
  o.gr_bin = 0;
  EXPECT_THROW(o.validate(), InputError);
  o = {};
  o.cluster.l_step = 0;
  EXPECT_THROW(o.validate(), InputError);
}

}  // namespace
}  // namespace packrelax::analysis
