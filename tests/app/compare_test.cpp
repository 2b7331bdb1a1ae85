// End-to-end `packrelax compare`: two run directories of one packing compared contact by contact,
// the JSON it writes, and its refusals (not a run directory, an unfinished one, another packing).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include <nlohmann/json.hpp>

#include "io/json_io.hpp"
#include "run_cli.hpp"
#include "testing.hpp"

using packrelax::read_json;
using packrelax::testing::run_cli;
using packrelax::testing::scratch_dir;
using packrelax::testing::source_dir;

namespace {

const std::string kCylinder = (source_dir() / "data/voropp_cylinder_tomo.csv").string();

// An explicit run of the small cylinder stopped after `steps` steps (exit 3: not converged, but a
// complete run directory).
std::filesystem::path relaxed(const std::string& name, int steps) {
  const auto out = scratch_dir(name);
  const auto r = run_cli("relax " + kCylinder + " --length-unit d --diameter 1 --mode explicit --max-steps " +
                         std::to_string(steps) + " --overwrite -o " + out.string());
  EXPECT_TRUE(r.exit_code == 0 || r.exit_code == 3) << r.err;
  return out;
}

}  // namespace

TEST(CliCompare, TwoStatesOfOneRunShareTheirContactsAndTheJsonSaysHowMany) {
  const auto early = relaxed("compare_early", 2000), late = relaxed("compare_late", 4000);
  const auto json = scratch_dir("compare_json") / "compare.json";
  const auto r = run_cli("compare " + early.string() + " " + late.string() + " -o " + json.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("common"), std::string::npos) << r.out;
  const auto j = read_json(json);
  const auto n_a = j["contacts"]["a"].get<std::size_t>(), n_b = j["contacts"]["b"].get<std::size_t>();
  const auto common = j["contacts"]["common"].get<std::size_t>();
  EXPECT_GT(n_a, 100u);
  EXPECT_LE(common, std::min(n_a, n_b));
  EXPECT_NEAR(j["contacts"]["common_over_union"].get<double>(), double(common) / double(n_a + n_b - common), 1e-12);
  EXPECT_EQ(j["a"]["route"], "explicit");
  EXPECT_EQ(j["same_input"]["mobility_differs"].get<int>(), 0);
  EXPECT_DOUBLE_EQ(j["same_input"]["max_start_difference_d"].get<double>(), 0.0);
  // A state against itself: every contact shared, nothing changed.
  const auto self = run_cli("compare " + late.string() + " " + late.string() + " -o " + json.string());
  ASSERT_EQ(self.exit_code, 0) << self.err;
  const auto js = read_json(json);
  EXPECT_DOUBLE_EQ(js["contacts"]["common_over_union"].get<double>(), 1.0);
  EXPECT_DOUBLE_EQ(js["normal_force"]["mean_change"].get<double>(), 0.0);
  EXPECT_DOUBLE_EQ(js["displacement_d"]["max"].get<double>(), 0.0);
}

TEST(CliCompare, RefusesWhatIsNotTwoFinishedRunsOfOnePacking) {
  const auto run = relaxed("compare_refuse", 500);
  auto r = run_cli("compare " + run.string() + " " + kCylinder);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("not a run directory"), std::string::npos) << r.err;
  const auto unfinished = scratch_dir("compare_unfinished");
  std::filesystem::copy(run / "spheres.csv", unfinished / "spheres.csv", std::filesystem::copy_options::overwrite_existing);
  r = run_cli("compare " + run.string() + " " + unfinished.string());
  EXPECT_EQ(r.exit_code, 2) << r.err;
  // Another packing: the FCC block has other spheres.
  const auto other = scratch_dir("compare_other");
  const auto o = run_cli("relax " + (source_dir() / "data/fcc_small.txt").string() +
                         " --length-unit d --shell 1 --mode explicit --max-steps 200 --overwrite -o " + other.string());
  ASSERT_TRUE(o.exit_code == 0 || o.exit_code == 3) << o.err;
  r = run_cli("compare " + run.string() + " " + other.string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("same packing"), std::string::npos) << r.err;
  // The same spheres relaxed from another input (the sample before its centres were jittered):
  // compared, with a note.
  const auto unjittered = scratch_dir("compare_unjittered");
  const auto u = run_cli("relax " + (source_dir() / "data/voropp_pack_cylinder.txt").string() +
                         " --length-unit d --diameter 1 --mode explicit --max-steps 200 --overwrite -o " + unjittered.string());
  ASSERT_TRUE(u.exit_code == 0 || u.exit_code == 3) << u.err;
  r = run_cli("compare " + run.string() + " " + unjittered.string());
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("relaxations of two inputs"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("internal error"), std::string::npos) << r.err;
}
