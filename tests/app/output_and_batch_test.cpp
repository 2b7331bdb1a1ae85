// The output path is checked before any work, and `run` validates every input before the first
// relaxation: a batch is not lost to one bad file found late.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <string>

#include "run_cli.hpp"
#include "testing.hpp"

using packrelax::testing::run_cli;
using packrelax::testing::scratch_dir;
using packrelax::testing::source_dir;

namespace {

const std::string kCylinder = (source_dir() / "data/voropp_cylinder_tomo.csv").string();

std::filesystem::path regular_file(const std::string& name) {
  const auto path = scratch_dir(name) / "not_a_directory";
  std::ofstream(path) << "x\n";
  return path;
}

}  // namespace

TEST(CliOutput, OutputNamingARegularFileIsAnInputErrorBeforeAnyWork) {
  const auto file = regular_file("out_is_file");
  for (const std::string& cmd : std::initializer_list<std::string>{"relax " + kCylinder + " --length-unit d --diameter 1 --max-steps 10 -o ",
                                "analyze " + kCylinder + " --length-unit d --diameter 1 -o ",
                                "run " + kCylinder + " --length-unit d --diameter 1 --max-steps 10 --figures off --out "}) {
    const auto r = run_cli(cmd + file.string());
    EXPECT_EQ(r.exit_code, 2) << cmd << "\n" << r.err;
    EXPECT_NE(r.err.find("exists and is not a directory"), std::string::npos) << r.err;
    EXPECT_EQ(r.err.find("internal error"), std::string::npos) << r.err;
    // Refused before the packing was read or relaxed.
    EXPECT_EQ(r.err.find("mobile"), std::string::npos) << r.err;
  }
}

TEST(CliOutput, OutputThatCannotBeCreatedIsAnInputError) {
  // A directory below a regular file can never be created, whoever runs the test (root included).
  const auto below_file = regular_file("out_below_file") / "run";
  const auto r = run_cli("relax " + kCylinder + " --length-unit d --diameter 1 --max-steps 10 -o " + below_file.string());
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("cannot create the directory"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("internal error"), std::string::npos) << r.err;
}

TEST(CliRunBatch, EveryInputIsValidatedBeforeTheFirstRelaxation) {
  const auto dir = scratch_dir("run_batch_bad");
  const auto bad = dir / "bad.csv";
  std::ofstream(bad) << "id,x,y,z\n1,0,0,0\n2,1,0,nonsense\n";
  const auto out = dir / "out";
  const auto r = run_cli("run " + kCylinder + " " + bad.string() + " " + kCylinder +
                         " --length-unit d --diameter 1 --max-steps 10 --figures off --out " + out.string());
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("bad.csv:3"), std::string::npos) << r.err;  // file and line of the bad token
  EXPECT_NE(r.err.find("no sample was relaxed"), std::string::npos) << r.err;
  // Nothing was relaxed: the first (good) sample has no run directory.
  EXPECT_FALSE(std::filesystem::exists(out / "voropp_cylinder_tomo" / "relaxed")) << r.err;
}

TEST(CliOptions, NonFiniteNumbersAndANonPositiveForceRatioAreRefused) {
  const auto out = scratch_dir("options_nan") / "run";
  for (const std::string& opt : std::initializer_list<std::string>{
           "--progress-every nan", "--progress-every inf", "--dt-fraction nan", "--friction nan", "--shell nan",
           "--gravity 0 0 nan", "--max-force-ratio 0", "--max-force-ratio -1", "--max-force-ratio nan"}) {
    const auto r = run_cli("relax " + kCylinder + " --length-unit d --diameter 1 --max-steps 10 " + opt + " -o " +
                           out.string());
    EXPECT_EQ(r.exit_code, 2) << opt << "\n" << r.err;
    EXPECT_FALSE(std::filesystem::exists(out / "summary.json")) << opt;
  }
}
