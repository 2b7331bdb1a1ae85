// `relax --law` and the law's switches on the command line: recorded in summary.json, bad values
// refused with exit 2.
#include <gtest/gtest.h>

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

std::string relax_args(const std::string& extra, const std::filesystem::path& out) {
  return "relax " + (source_dir() / "data/voropp_cylinder_tomo.csv").string() +
         " --length-unit d --max-steps 300 --progress-every 0 " + extra + " -o " + out.string();
}

}  // namespace

TEST(CliLaw, PresetAndSwitchesAreRecordedInTheSummary) {
  struct Case {
    std::string args, dashpot, cap, damping;
    bool limit;
  };
  for (const Case& c : {Case{"", "outside-cap", "elastic", "critical-ratio", true},
                        Case{"--law liggghts --restitution 0.4", "off-while-sliding", "total", "restitution", false},
                        Case{"--law lammps", "inside-cap", "total", "restitution", false},
                        Case{"--law liggghts --tangential-dashpot outside-cap --limit-normal-force true", "outside-cap",
                             "total", "restitution", true},
                        Case{"--cap-normal-force total", "outside-cap", "total", "critical-ratio", true}}) {
    const auto out = scratch_dir("law_cli");
    const auto r = run_cli(relax_args(c.args, out));
    ASSERT_EQ(r.exit_code, 3) << c.args << "\n" << r.err;  // 300 steps: a state, not converged
    const auto law = read_json(out / "summary.json")["law"];
    EXPECT_EQ(law["tangential_dashpot"], c.dashpot) << c.args;
    EXPECT_EQ(law["cap_normal_force"], c.cap) << c.args;
    EXPECT_EQ(law["damping_model"], c.damping) << c.args;
    EXPECT_EQ(law["limit_normal_force"], c.limit) << c.args;
    if (c.damping == "restitution")
      EXPECT_DOUBLE_EQ(law["restitution"].get<double>(), c.args.find("0.4") != std::string::npos ? 0.4 : 0.5);
    else
      EXPECT_TRUE(law["restitution"].is_null());
    // The dashpot limiter is the integrator's, the same under every law unless --dashpot-limiter.
    const double kappa = read_json(out / "summary.json")["damping"]["dashpot_stability_kappa"].get<double>();
    EXPECT_DOUBLE_EQ(kappa, 0.15) << c.args;
  }
  for (const double kappa : {0.0, 0.1}) {
    const auto out = scratch_dir("law_cli_limiter");
    const auto r = run_cli(relax_args("--law liggghts --dashpot-limiter " + std::to_string(kappa), out));
    ASSERT_EQ(r.exit_code, 3) << r.err;
    const auto damping = read_json(out / "summary.json")["damping"];
    EXPECT_DOUBLE_EQ(damping["dashpot_stability_kappa"].get<double>(), kappa);
    EXPECT_EQ(damping["max_normal_dashpot"].is_null(), kappa == 0.0) << damping.dump();
    // Without a limiter it binds no contact; the counts are the run's final contacts.
    const auto binds = damping["limiter_binds"];
    EXPECT_EQ(binds["contacts"].get<std::int64_t>(), read_json(out / "summary.json")["n_contacts"].get<std::int64_t>());
    if (kappa == 0.0) {
      EXPECT_EQ(binds["normal_fraction"].get<double>(), 0.0) << binds.dump();
    }
    // The dashpots' load on the scheme: at most κ per capped contact of a sphere (≤ 14 contacts), and
    // below its bound of 2 no warning.
    const auto load = damping["stability_load"];
    EXPECT_GT(load["normal"].get<double>(), 0.0) << load.dump();
    if (kappa > 0) {
      EXPECT_LE(load["normal"].get<double>(), 14 * kappa + 1e-12) << load.dump();
    }
    EXPECT_GT(load["normal_sphere_id"].get<std::int64_t>(), 0) << load.dump();
    EXPECT_EQ(r.err.find("stability bound"), std::string::npos) << r.err;
  }
  // κ = 0.5: a sphere with four capped contacts reaches the bound; the run says which one.
  const auto out = scratch_dir("law_cli_limiter_bound");
  const auto r = run_cli(relax_args("--dashpot-limiter 0.5", out));
  const auto load = read_json(out / "summary.json")["damping"]["stability_load"];
  const bool above = load["normal"].get<double>() >= 2.0 || load["tangential"].get<double>() >= 2.0;
  EXPECT_TRUE(above) << load.dump();
  EXPECT_NE(r.err.find("up to its stability bound of 2 (normal "), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("at sphere id " + std::to_string(load["normal_sphere_id"].get<std::int64_t>())), std::string::npos)
      << r.err;
}

TEST(CliLaw, BadLawValuesAreInputErrors) {
  for (const std::string bad : {"--law hooke", "--restitution 0.3", "--law liggghts --restitution 0",
                                "--law liggghts --restitution 1.5", "--tangential-dashpot sideways",
                                "--limit-normal-force maybe", "--settle-drag-steps -1", "--settle-drag-steps 0.25",
                                "--dashpot-limiter -0.1", "--dashpot-limiter nan"}) {
    const auto out = scratch_dir("law_cli_bad");
    const auto r = run_cli(relax_args(bad, out));
    EXPECT_EQ(r.exit_code, 2) << bad << "\n" << r.err;
    EXPECT_FALSE(std::filesystem::exists(out / "summary.json")) << bad;
  }
}

TEST(CliSettling, TheSettlingDragIsAnOptionRecordedInTheSummary) {
  for (const std::string v : {"0", "500", "2000"}) {
    const auto out = scratch_dir("settle_cli");
    const auto r = run_cli(relax_args("--settle-drag-steps " + v, out));
    ASSERT_EQ(r.exit_code, 3) << v << "\n" << r.err;
    EXPECT_DOUBLE_EQ(read_json(out / "summary.json")["settling"]["drag_steps"].get<double>(), std::stod(v)) << v;
  }
}
