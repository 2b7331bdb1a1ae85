// End-to-end `packrelax analyze` on raw packings (geometry only) and its error paths.
#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>

#include "io/json_io.hpp"
#include "run_cli.hpp"
#include "testing.hpp"

using packrelax::read_json;
using packrelax::testing::run_cli;
using packrelax::testing::scratch_dir;
using packrelax::testing::shared_dir;
using packrelax::testing::source_dir;

TEST(CliAnalyze, FinneyCoreHasTheMeasuredPackingFraction) {
  const auto finney = shared_dir() / "data/external/finney1970/finney_4021_centres.txt";
  if (!std::filesystem::exists(finney)) PACKRELAX_SKIP_OR_FAIL_ON_CI("Finney data not found at " << finney);
  const auto out = scratch_dir("analyze_finney");
  // Finney's centres are in units of the ball radius: d = 2.
  auto r = run_cli("analyze " + finney.string() + " --length-unit d --diameter 2 -o " + out.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  auto j = read_json(out / "analysis.json");
  EXPECT_NEAR(j["phi"].get<double>(), 0.637, 0.01);  // Finney (1970): 0.6366
  EXPECT_TRUE(j["q"].is_null());                      // no forces in a raw packing
  EXPECT_TRUE(std::filesystem::exists(out / "tables.md"));
  EXPECT_TRUE(std::filesystem::exists(out / "gr.csv"));
  EXPECT_TRUE(std::filesystem::exists(out / "spheres.vtp"));  // ParaView, with local phi
}

TEST(CliAnalyze, RawCylinderSampleGivesGeometryAndSaysWhatNeedsForces) {
  const auto out = scratch_dir("analyze_cyl");
  auto r = run_cli("analyze " + (source_dir() / "data/voropp_pack_cylinder.txt").string() +
                   " --length-unit d -o " + out.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  auto j = read_json(out / "analysis.json");
  EXPECT_GT(j["n"].get<int>(), 50);
  EXPECT_GT(j["phi"].get<double>(), 0.55);
  EXPECT_LT(j["phi"].get<double>(), 0.66);
  EXPECT_NE(r.err.find("unavailable"), std::string::npos);
}

TEST(CliAnalyze, BadInputsExitTwo) {
  const auto empty_dir = scratch_dir("analyze_empty_dir");
  EXPECT_EQ(run_cli("analyze " + empty_dir.string() + " -o " + (empty_dir / "out").string()).exit_code, 2);
  EXPECT_EQ(run_cli("analyze /nonexistent.txt -o " + (empty_dir / "out").string()).exit_code, 2);
}
