// End-to-end checks of `packrelax info` and `packrelax perturb`, run as a user runs them.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>

#include "io/reader.hpp"
#include "run_cli.hpp"
#include "testing.hpp"

using packrelax::testing::run_cli;
using packrelax::testing::scratch_dir;
using packrelax::testing::source_dir;

namespace {

std::string cylinder() { return (source_dir() / "data/voropp_pack_cylinder.txt").string(); }

void write(const std::filesystem::path& p, const std::string& text) {
  std::ofstream(p) << text;
}

}  // namespace

TEST(CliInfo, CylinderSampleFitsTheKnownWallAndSelectsAShell) {
  auto r = run_cli("info " + cylinder() + " --length-unit d --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["n"], 2300);
  EXPECT_EQ(j["container"]["kind"], "cylinder");
  // Voro++ built this packing in a cylinder of radius 6 d; centres reach 5.5 d.
  EXPECT_NEAR(j["container"]["wall_radius_d"].get<double>(), 6.0, 0.06);
  EXPECT_EQ(j["container"]["floor"]["kind"], "flat");
  const int mobile = j["region"]["mobile"], fixed = j["region"]["fixed"];
  EXPECT_EQ(mobile + fixed, 2300);
  EXPECT_GT(mobile, 50);
  EXPECT_GE(j["region"]["min_mobile_clearance_d"].get<double>(), 4.0);
  EXPECT_NEAR(j["nearest_neighbour_distance_over_d"]["median"].get<double>(), 1.0, 1e-3);
  // In d units with the median nearest-neighbour distance as d, the physical d is the preset's.
  EXPECT_DOUBLE_EQ(j["nominal_diameter"]["metres"].get<double>(), 1.59e-3);
}

TEST(CliInfo, HumanReadableOutputNamesTheContainer) {
  auto r = run_cli("info " + cylinder() + " --length-unit d");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("cylinder"), std::string::npos);
  EXPECT_NE(r.out.find("mobile"), std::string::npos);
  EXPECT_NE(r.out.find("overlaps at nominal d"), std::string::npos);
}

// info compares the overlaps at the nominal diameter with tomography of 1-3 % polydisperse beads
// (mean 0.6-1.7 % d): the polydisperse pour read at its mean diameter is like it; the monodisperse
// Voro++ sample is far below (a note, no warning); the polydisperse pour read 4 % too large is far
// above, and that is a warning naming --diameter.
TEST(CliInfo, OverlapsAreComparedWithTomography) {
  const std::string poly = (source_dir() / "data/poured_cylinder_10k_poly2.csv").string();
  const std::string mono = (source_dir() / "data/voropp_cylinder_tomo.csv").string();
  struct Case {
    std::string args, verdict;
    bool warns;
  };
  for (const Case& c : {Case{poly + " --length-unit d", "like_tomography", false},
                        Case{mono + " --length-unit d --diameter 1", "below_tomography", false},
                        Case{poly + " --length-unit d --diameter 1.04", "above_tomography", true}}) {
    const auto r = run_cli("info " + c.args + " --json");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto j = nlohmann::json::parse(r.out);
    const auto& ov = j["overlap_at_nominal_diameter"];
    EXPECT_EQ(ov["assessment"], c.verdict) << c.args;
    const double mean = ov["overlap_over_d"]["mean"].get<double>();
    if (c.verdict == "like_tomography") EXPECT_GT(mean, 0.006) << c.args;
    if (c.verdict == "below_tomography") EXPECT_LT(mean, 0.003) << c.args;
    if (c.verdict == "above_tomography") EXPECT_GT(mean, 0.03) << c.args;
    EXPECT_EQ(j["warnings"].size(), c.warns ? 1u : 0u) << c.args << "\n" << r.err;
    EXPECT_EQ(r.err.find("--diameter) too large") != std::string::npos, c.warns) << c.args << "\n" << r.err;
  }
}

// The nominal diameter is the median measured diameter unless --diameter-statistic mean asks for the
// mean. On the shipped sample they agree (no warning: the test above); with 1 % of the beads read
// as merged pairs (2^{1/3} times their diameter, as a segmentation that misses a neck gives) the
// mean moves by ~0.26 % and the median hardly: `info` warns and says which one it uses.
TEST(CliInfo, NominalDiameterStatisticAndItsOutlierWarning) {
  const auto dir = scratch_dir("cli_info_statistic");
  packrelax::Packing p = packrelax::read_packing((source_dir() / "data/poured_cylinder_10k_poly2.csv").string());
  for (std::size_t i = 0; i < p.size(); i += 100) p.radii[i] *= std::cbrt(2.0);
  const auto file = (dir / "merged.txt").string();
  {
    std::ofstream out(file);
    out.precision(17);
    out << "id x y z r\n";
    for (std::size_t i = 0; i < p.size(); ++i)
      out << p.ids[i] << ' ' << p.centres[i].x() << ' ' << p.centres[i].y() << ' ' << p.centres[i].z() << ' '
          << p.radii[i] << '\n';
  }
  double mean = 0;
  for (const double r : p.radii) mean += 2 * r / static_cast<double>(p.size());
  for (const std::string statistic : {"median", "mean"}) {
    const auto r = run_cli("info " + file + " --length-unit d --json --diameter-statistic " + statistic);
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto j = nlohmann::json::parse(r.out);
    EXPECT_EQ(j["nominal_diameter"]["source"], statistic + " measured diameter");
    const double d = j["nominal_diameter"]["file_units"].get<double>();
    if (statistic == "mean") EXPECT_NEAR(d, mean, 1e-12);
    else EXPECT_NEAR(d, 1.0, 2e-3);  // the clean spread's median, not pulled up by the 100 merged beads
    ASSERT_EQ(j["warnings"].size(), 1u) << r.err;
    const std::string w = j["warnings"][0];
    EXPECT_NE(w.find("mean measured diameter is 1.002"), std::string::npos) << w;
    EXPECT_NE(w.find("100 of them more than 10 %"), std::string::npos) << w;
    EXPECT_NE(w.find("the nominal diameter is the " + statistic), std::string::npos) << w;
  }
  // --diameter sets d; the statistics then do not matter and are not warned about.
  const auto r = run_cli("info " + file + " --length-unit d --json --diameter 1");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(r.out)["warnings"].size(), 0u) << r.err;
  EXPECT_EQ(run_cli("info " + file + " --length-unit d --diameter-statistic mode").exit_code, 2);
}

TEST(CliInfo, MobileCountRegion) {
  auto r = run_cli("info " + cylinder() + " --length-unit d --region mobile-count --mobile-count 300 --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(r.out)["region"]["mobile"], 300);
}

struct BadInput {
  const char* name;
  const char* content;
  const char* message;  // a fragment the error must contain
  friend void PrintTo(const BadInput& b, std::ostream* os) { *os << b.name; }
};

class CliBadInput : public ::testing::TestWithParam<BadInput> {};

TEST_P(CliBadInput, ExitsWithCodeTwoAndNamesTheProblem) {
  const auto& c = GetParam();
  const auto file = scratch_dir(std::string("bad_") + c.name) / "packing.txt";
  write(file, c.content);
  auto r = run_cli("info " + file.string() + " --length-unit d");
  EXPECT_EQ(r.exit_code, 2) << r.out << r.err;
  EXPECT_NE(r.err.find(c.message), std::string::npos) << r.err;
  EXPECT_NE(r.err.find(file.string()), std::string::npos) << "the error must name the file: " << r.err;
  EXPECT_TRUE(r.out.empty()) << r.out;
}

INSTANTIATE_TEST_SUITE_P(
    Files, CliBadInput,
    ::testing::Values(BadInput{"empty", "", "no"},
                      BadInput{"malformed", "1 0 0 0\n2 1 0 zero\n3 2 0 0\n", ":2:"},
                      BadInput{"nan", "1 0 0 0\n2 1 0 nan\n3 2 0 0\n", ":2:"},
                      BadInput{"short", "1 0 0 0\n2 1 0\n3 2 0 0\n", ":2:"},
                      BadInput{"negative_radius", "1 0 0 0 0.5\n2 1 0 0 -0.5\n3 2 0 0 0.5\n", ":2:"},
                      BadInput{"duplicate_id", "1 0 0 0\n2 1 0 0\n1 2 0 0\n", "duplicate"},
                      BadInput{"coincident", "1 0 0 0\n2 1 0 0\n3 1 0 0\n", "coincident"}),
    [](const auto& info) { return std::string(info.param.name); });

TEST(CliInfo, MissingFileAndBadOptionsExitTwo) {
  EXPECT_EQ(run_cli("info /nonexistent/packing.txt").exit_code, 2);
  EXPECT_EQ(run_cli("info " + cylinder() + " --length-unit furlong").exit_code, 2);
  EXPECT_EQ(run_cli("info " + cylinder() + " --length-unit d --shell 50").exit_code, 2);
  EXPECT_EQ(run_cli("frobnicate").exit_code, 2);
}

TEST(CliPerturb, IsReproducibleAndHasTheRequestedStatistics) {
  const auto dir = scratch_dir("perturb_cli");
  const std::string a = (dir / "a.csv").string(), b = (dir / "b.csv").string(), c = (dir / "c.csv").string();
  const std::string base = "perturb " + cylinder() + " --polydispersity 0.02 --position-noise 0.001 ";
  ASSERT_EQ(run_cli(base + "--seed 7 -o " + a).exit_code, 0);
  ASSERT_EQ(run_cli(base + "--seed 7 -o " + b).exit_code, 0);
  ASSERT_EQ(run_cli(base + "--seed 8 -o " + c).exit_code, 0);
  auto slurp = [](const std::string& p) {
    std::ifstream in(p);
    return std::string(std::istreambuf_iterator<char>(in), {});
  };
  EXPECT_EQ(slurp(a), slurp(b));
  EXPECT_NE(slurp(a), slurp(c));

  const auto orig = packrelax::read_packing(cylinder());
  const auto pert = packrelax::read_packing(a);
  ASSERT_EQ(pert.size(), orig.size());
  ASSERT_TRUE(pert.has_radii());
  // Diameter 0.9997 (median nearest-neighbour distance of this sample): radius spread 2 %,
  // per-coordinate jitter 0.1 % d: the rms displacement is √3 · 1e-3 d.
  double sr = 0, srr = 0, sdd = 0;
  const double n = static_cast<double>(pert.size());
  for (std::size_t i = 0; i < pert.size(); ++i) {
    sr += pert.radii[i];
    srr += pert.radii[i] * pert.radii[i];
    sdd += (pert.centres[i] - orig.centres[i]).squaredNorm();
  }
  const double mean_r = sr / n, sd_r = std::sqrt(srr / n - mean_r * mean_r);
  EXPECT_NEAR(mean_r, 0.5, 0.5 * 0.02 * 4 / std::sqrt(n));
  EXPECT_NEAR(sd_r / mean_r, 0.02, 0.02 * 0.1);
  EXPECT_NEAR(std::sqrt(sdd / n), std::sqrt(3.0) * 1e-3, std::sqrt(3.0) * 1e-3 * 0.1);
}
