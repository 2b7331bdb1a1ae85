// `packrelax relax --mode explicit` on input it cannot relax: refused up front with the reason (exit
// 2, nothing written), or ended as diverged by name (exit 3, the state written).
#include <gtest/gtest.h>

#include <fstream>
#include <string>

#include "io/json_io.hpp"
#include "run_cli.hpp"
#include "testing.hpp"

using packrelax::read_json;
using packrelax::testing::run_cli;
using packrelax::testing::scratch_dir;
using packrelax::testing::source_dir;

namespace {
std::string cylinder() { return (source_dir() / "data/voropp_cylinder_tomo.csv").string(); }
}  // namespace

// Half the beads' real diameter: 707 mobile spheres and no contact. Refused with the spacing (this
// run died with SIGSEGV after its first progress line).
TEST(CliRelaxGuards, DiameterWithoutAnyContactIsAnInputError) {
  const auto out = scratch_dir("relax_no_contact");
  auto r = run_cli("relax " + cylinder() + " --length-unit d --diameter 0.5 --mode explicit -o " + out.string());
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("no mobile sphere touches any other"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("diameter is probably wrong"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("nearest neighbour is "), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(out / "summary.json"));
}

// --dt above the Rayleigh time, the bound --dt-fraction is checked against.
TEST(CliRelaxGuards, TimeStepAboveTheRayleighTimeIsAnInputError) {
  const auto out = scratch_dir("relax_big_dt");
  auto r = run_cli("relax " + cylinder() + " --length-unit d --diameter 1 --mode explicit --dt 1.0 -o " + out.string());
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("Rayleigh time"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(out / "summary.json"));
  auto f = run_cli("relax " + cylinder() + " --length-unit d --diameter 1 --mode explicit --dt-fraction 1.5 -o " +
                   out.string());
  EXPECT_EQ(f.exit_code, 2) << f.err;
}

// A stray sphere 12 d above the bed, made mobile with a column of the bed by a region box, falls:
// the run ends diverged once it is 5 d from its start, naming it, with exit 3 and the state written.
TEST(CliRelaxGuards, StraySphereEndsTheRunDivergedByName) {
  const auto dir = scratch_dir("relax_stray");
  const auto in = dir / "stray.csv";
  {
    std::ifstream src(cylinder());
    std::ofstream o(in);
    o << src.rdbuf();
    o << "99999,0.0,0.0,30.0,0.5\n";
  }
  const auto out = dir / "run";
  auto r = run_cli("relax " + in.string() + " --length-unit d --diameter 1 --mode explicit --region box --box -2 -2 5 2 2 31 -o " +
                   out.string());
  EXPECT_EQ(r.exit_code, 3) << r.err;
  EXPECT_NE(r.err.find("sphere id 99999 is "), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("free flight"), std::string::npos) << r.err;
  auto s = read_json(out / "summary.json");
  EXPECT_EQ(s["stop_reason"], "diverged");
  EXPECT_FALSE(s["converged"].get<bool>());
}
