// End-to-end `packrelax generate`: the file it writes is a standard packing that `info` reads back as
// a cylinder with a flat floor of the requested diameter; the same seed gives the same file; a pour
// that does not settle exits 3 and writes nothing; bad options exit 2.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "io/json_io.hpp"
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
  for (const std::string bad : {"-n 0", "--container-diameter 0.5", "--friction -1", "--initial-packing-fraction 0.6"}) {
    auto r = run_cli("generate " + bad + " -o " + out.string());
    EXPECT_EQ(r.exit_code, 2) << bad;
    EXPECT_NE(r.err.find("error"), std::string::npos) << bad << ": " << r.err;
    EXPECT_FALSE(std::filesystem::exists(out)) << bad;
  }
}
