// End-to-end: damaged or mis-scaled packing files through the common loader of every command
// (byte-order marks, old line endings, ignored header columns, stray spheres, wrong length unit).
#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "io/reader.hpp"
#include "run_cli.hpp"
#include "testing.hpp"

using packrelax::testing::run_cli;
using packrelax::testing::scratch_dir;
using packrelax::testing::source_dir;

namespace {

std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

std::filesystem::path write(const std::filesystem::path& p, const std::string& text) {
  std::ofstream(p, std::ios::binary) << text;
  return p;
}

std::filesystem::path tomo_csv() { return source_dir() / "data/voropp_cylinder_tomo.csv"; }

// The tomography sample with line `line` (1-based; the header is line 1) replaced.
std::string tomo_with_line(std::size_t line, const std::string& replacement) {
  std::istringstream in(slurp(tomo_csv()));
  std::string out, l;
  for (std::size_t k = 1; std::getline(in, l); ++k) out += (k == line ? replacement : l) + "\n";
  return out;
}

}  // namespace

TEST(CliInputHygiene, ByteOrderMarkKeepsTheIdColumn) {
  const auto dir = scratch_dir("hygiene_bom");
  const auto bom = write(dir / "bom.csv", "\xEF\xBB\xBF" + slurp(tomo_csv()));
  auto r = run_cli("info " + bom.string() + " --length-unit d --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(r.out)["n"], 2300);
  EXPECT_EQ(r.err.find("warning"), std::string::npos) << r.err;
  // The ids survive: perturb without noise writes them back out.
  const auto out = dir / "out.csv";
  r = run_cli("perturb " + bom.string() + " --polydispersity 0 --position-noise 0 -o " + out.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(packrelax::read_packing(out).ids, packrelax::read_packing(tomo_csv()).ids);
}

TEST(CliInputHygiene, UnknownHeaderColumnIsAWarningOnStderrAndInJson) {
  const auto dir = scratch_dir("hygiene_unknown_column");
  std::string text = "id,x,y,z,r,grain_colour\n";
  std::istringstream in(slurp(tomo_csv()));
  std::string l;
  std::getline(in, l);
  while (std::getline(in, l)) text += l + ",3\n";
  const auto f = write(dir / "extra.csv", text);
  auto r = run_cli("info " + f.string() + " --length-unit d --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("warning: " + f.string() + ":1: header column 'grain_colour'"), std::string::npos) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j["warnings"].size(), 1u);
  EXPECT_NE(j["warnings"][0].get<std::string>().find("'grain_colour'"), std::string::npos);
}

TEST(CliInputHygiene, CarriageReturnLineEndingsAreRead) {
  const auto dir = scratch_dir("hygiene_cr");
  std::string text = slurp(tomo_csv());
  for (auto& c : text)
    if (c == '\n') c = '\r';
  const auto f = write(dir / "mac.csv", text);
  auto r = run_cli("info " + f.string() + " --length-unit d --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(r.out)["n"], 2300);
}

TEST(CliInputHygiene, StraySphereFarAwayStopsEveryCommandWithItsIdAndLine) {
  const auto dir = scratch_dir("hygiene_outlier");
  // Line 101 is sphere id 104; its x becomes 1e9 (a tomography artefact).
  const auto f = write(dir / "stray.csv",
                       tomo_with_line(101, "104,1e9,-1.9900568001023853,1.2275285171658528,0.49538651105048048"));
  const std::string file = f.string() + " --length-unit d";
  for (const std::string& cmd : {"info " + file, "info " + file + " --json", "analyze " + file + " -o " + (dir / "a").string(),
                                 "relax " + file + " -o " + (dir / "r").string(),
                                 "run " + file + " -o " + (dir / "run").string()}) {
    const auto r = run_cli(cmd, "timeout 120");
    EXPECT_EQ(r.exit_code, 2) << cmd << "\n" << r.err;
    EXPECT_NE(r.err.find(f.string() + ":101:"), std::string::npos) << cmd << "\n" << r.err;
    EXPECT_NE(r.err.find("far outside the bulk"), std::string::npos) << cmd << "\n" << r.err;
    EXPECT_NE(r.err.find("id 104 at line 101"), std::string::npos) << cmd << "\n" << r.err;
    EXPECT_TRUE(r.out.empty()) << cmd << "\n" << r.out;
  }
}

TEST(CliInputHygiene, HugeCoordinateIsAnOutlierNotACoincidence) {
  const auto dir = scratch_dir("hygiene_huge");
  for (const char* far : {"1e20", "1e300"}) {
    const auto f = write(dir / "huge.csv", tomo_with_line(3, std::string("8,") + far + ",1.322760176926012,0.49923183525370257,0.49285253308498617"));
    const auto r = run_cli("info " + f.string() + " --length-unit d", "timeout 120");
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_NE(r.err.find("id 8 at line 3"), std::string::npos) << r.err;
    EXPECT_EQ(r.err.find("coincides"), std::string::npos) << r.err;
  }
}

TEST(CliInputHygiene, SpacingImplausibleForTheBeadWarnsAboutTheLengthUnit) {
  const auto dir = scratch_dir("hygiene_units");
  // The shipped sample is in units of d (spacing 1): read as metres it is 630x an acrylic bead.
  const std::string sample = (source_dir() / "data/voropp_pack_cylinder.txt").string();
  auto r = run_cli("info " + sample + " --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("warning: " + sample + ": the median nearest-neighbour spacing is 1 m"), std::string::npos)
      << r.err;
  EXPECT_NE(r.err.find("--length-unit mm gives 1 mm"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("--length-unit d"), std::string::npos) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j["warnings"].size(), 1u);
  EXPECT_NE(j["warnings"][0].get<std::string>().find("acrylic bead diameter 1.59 mm"), std::string::npos);
  // The same file in mm is plausible; so is --length-unit d. So is a file in mm read as mm,
  // and glass beads (0.25 mm) read with their preset.
  for (const char* ok : {" --length-unit mm", " --length-unit d", " --length-unit mm --material glass"}) {
    r = run_cli("info " + sample + ok + " --json");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_TRUE(nlohmann::json::parse(r.out)["warnings"].empty()) << ok << ": " << r.err;
    EXPECT_EQ(r.err.find("warning"), std::string::npos) << ok << ": " << r.err;
  }
  // A file in micrometres read as mm: 1/1000 of the bead.
  r = run_cli("info " + sample + " --length-unit um");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("1/"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("--length-unit mm gives"), std::string::npos) << r.err;
  // relax and run load through the same loader: they warn before they start (here they then stop
  // on a region without mobile spheres, so the test stays fast).
  for (const std::string& cmd : {"relax " + sample + " --shell 50 -o " + (dir / "r").string(),
                                 "run " + sample + " --shell 50 -o " + (dir / "run").string()}) {
    r = run_cli(cmd, "timeout 120");
    EXPECT_NE(r.err.find("warning: " + sample + ": the median nearest-neighbour spacing is 1 m"), std::string::npos)
        << cmd << "\n" << r.err;
  }
}
