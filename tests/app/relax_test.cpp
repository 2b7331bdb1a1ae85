// End-to-end `packrelax relax` as a user runs it: perturb the shipped cylinder, relax, read back.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <map>
#include <string>
#include <nlohmann/json.hpp>

#include "io/state_io.hpp"
#include "balance_oracle.hpp"
#include "io/json_io.hpp"
#include "run_cli.hpp"
#include "testing.hpp"

using packrelax::read_json;
using packrelax::testing::run_cli;
using packrelax::testing::run_cli_interrupted;
using packrelax::testing::scratch_dir;
using packrelax::testing::source_dir;

namespace {

// A tomography-like copy of the shipped cylinder (2 % polydispersity, 0.1 % d noise), made once.
std::string perturbed_cylinder() {
  static const std::string path = [] {
    const auto p = scratch_dir("relax_input") / "cylinder_perturbed.csv";
    auto r = run_cli("perturb " + (source_dir() / "data/voropp_pack_cylinder.txt").string() +
                     " --polydispersity 0.02 --position-noise 0.001 --seed 3 -o " + p.string());
    EXPECT_EQ(r.exit_code, 0) << r.err;
    return p.string();
  }();
  return path;
}

}  // namespace

TEST(CliRelax, ExplicitRunReachesEquilibriumAndWritesTheRunDirectory) {
  const auto out = scratch_dir("relax_explicit");
  auto r = run_cli("relax " + perturbed_cylinder() + " --length-unit d --diameter 1 --mode explicit --progress-every-checks 20 -o " +
                   out.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (const char* f : {"summary.json", "spheres.csv", "contacts.csv", "traces.csv", "state.vtp", "contacts.vtp"})
    EXPECT_TRUE(std::filesystem::exists(out / f)) << f;
  auto s = read_json(out / "summary.json");
  EXPECT_EQ(s["route"], "explicit");
  EXPECT_TRUE(s["converged"].get<bool>());
  EXPECT_EQ(s["stop_reason"], "equilibrium");
  EXPECT_LE(s["residual"]["max_force_ratio"].get<double>(), 1e-4);
  EXPECT_NEAR(s["dt_over_rayleigh"].get<double>(), 0.15, 1e-12);
  for (const char* k : {"steps", "simulated_time_s", "dt_s", "n_mobile", "n_fixed", "n_contacts", "z_mean",
                        "sliding_fraction", "material", "damping", "events"})
    EXPECT_TRUE(s.contains(k)) << k;
  EXPECT_NE(r.err.find("steps/s"), std::string::npos) << "a progress line is expected on stderr";
  EXPECT_NE(r.err.find("ETA "), std::string::npos) << "with a remaining-time estimate";
  EXPECT_NE(r.err.find("unmet: "), std::string::npos) << "and the criteria still unmet";

  // The state reads back and agrees with the summary: balanced to the same tolerance, recomputed from
  // contacts.csv.
  const auto st = packrelax::read_state(out);
  EXPECT_EQ(st.contacts.size(), s["n_contacts"].get<std::size_t>());
  EXPECT_TRUE(st.has_forces);
  packrelax::testing::expect_balanced(st, 1e-4);
  // The analysis runs on it.
  auto a = run_cli("analyze " + out.string() + " -o " + (out / "analysis").string());
  ASSERT_EQ(a.exit_code, 0) << a.err;
  auto j = read_json(out / "analysis" / "analysis.json");
  EXPECT_EQ(j["route"], "explicit");
  EXPECT_FALSE(j["q"].is_null());
  EXPECT_NEAR(j["z_iso"].get<double>(), 12.0 / (3.0 - j["q"].get<double>()), 1e-12);
}

TEST(CliRelax, StepLimitIsReportedAsNotConverged) {
  const auto out = scratch_dir("relax_limit");
  auto r = run_cli("relax " + perturbed_cylinder() + " --length-unit d --diameter 1 --max-steps 200 -o " +
                   out.string());
  EXPECT_EQ(r.exit_code, 3) << r.err;
  auto s = read_json(out / "summary.json");
  EXPECT_FALSE(s["converged"].get<bool>());
  EXPECT_EQ(s["stop_reason"], "step_limit");
}

// --stall-steps: a window shorter than the transient's own plateaus ends the run "stalled" (exit 3,
// the state written); a negative window is an input error (exit 2, nothing written).
TEST(CliRelax, StallWindowEndsTheRunNotConverged) {
  const auto out = scratch_dir("relax_stall");
  auto r = run_cli("relax " + perturbed_cylinder() + " --length-unit d --diameter 1 --stall-steps 200 -o " +
                   out.string());
  EXPECT_EQ(r.exit_code, 3) << r.err;
  EXPECT_NE(r.err.find("stalled: the worst criterion"), std::string::npos) << r.err;
  auto s = read_json(out / "summary.json");
  EXPECT_FALSE(s["converged"].get<bool>());
  EXPECT_EQ(s["stop_reason"], "stalled");
  const auto bad = scratch_dir("relax_stall_bad");
  auto b = run_cli("relax " + perturbed_cylinder() + " --length-unit d --diameter 1 --stall-steps -5 -o " + bad.string());
  EXPECT_EQ(b.exit_code, 2) << b.err;
  EXPECT_NE(b.err.find("stall_steps must be >= 0"), std::string::npos) << b.err;
  EXPECT_FALSE(std::filesystem::exists(bad / "summary.json"));
}

// The hybrid's implicit budget is a factor >= 0, checked before anything runs.
TEST(CliRelax, BadHybridImplicitBudgetIsAnInputError) {
  for (const std::string opt : {"--hybrid-implicit-budget -1", "--hybrid-implicit-budget x", "--hybrid-implicit-budget nan"}) {
    const auto out = scratch_dir("relax_bad_budget");
    auto r = run_cli("relax " + perturbed_cylinder() + " --length-unit d --diameter 1 --mode hybrid " + opt + " -o " +
                     out.string());
    EXPECT_EQ(r.exit_code, 2) << opt << ": " << r.err;
    EXPECT_NE(r.err.find("--hybrid-implicit-budget"), std::string::npos) << r.err;
    EXPECT_FALSE(std::filesystem::exists(out / "summary.json")) << opt;
  }
}

// The history polish's options are checked before anything runs.
TEST(CliRelax, BadHybridHistoryPolishOptionsAreInputErrors) {
  for (const std::string opt : {"--hybrid-history-polish on", "--hybrid-history-polish-max -1",
                                "--hybrid-history-step newton", "--hybrid-settle-rounds -1"}) {
    const auto out = scratch_dir("relax_bad_history_polish");
    auto r = run_cli("relax " + perturbed_cylinder() + " --length-unit d --diameter 1 --mode hybrid " + opt + " -o " +
                     out.string());
    EXPECT_EQ(r.exit_code, 2) << opt << ": " << r.err;
    EXPECT_NE(r.err.find(opt.substr(0, opt.find(' '))), std::string::npos) << r.err;
    EXPECT_FALSE(std::filesystem::exists(out / "summary.json")) << opt;
  }
}

// The stage-2 options are checked before anything runs: a negative CPU cap, an unknown start.
TEST(CliRelax, BadFrictionStageOptionsAreInputErrors) {
  for (const std::string opt : {"--friction-seconds -1", "--friction-start lukewarm", "--friction-ordering metis",
                                "--friction-curvature concave"}) {
    const auto out = scratch_dir("relax_bad_stage2");
    auto r = run_cli("relax " + perturbed_cylinder() + " --length-unit d --diameter 1 --mode implicit " + opt + " -o " +
                     out.string());
    EXPECT_EQ(r.exit_code, 2) << opt << ": " << r.err;
    EXPECT_NE(r.err.find(opt.substr(0, opt.find(' '))), std::string::npos) << r.err;
    EXPECT_FALSE(std::filesystem::exists(out / "summary.json")) << opt;
  }
}

// --friction-ordering reaches stage 2, and both orderings find the same network (the program is
// strictly convex: only the path differs).
TEST(CliRelax, FrictionOrderingOptionReachesStage2) {
  std::map<std::string, nlohmann::json> stage2;
  for (const std::string ordering : {"amd", "scotch"}) {
    const auto out = scratch_dir("relax_ordering_" + ordering);
    auto r = run_cli("relax " + perturbed_cylinder() + " --length-unit d --diameter 1 --mode implicit --friction-ordering " +
                     ordering + " -o " + out.string());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    stage2[ordering] = read_json(out / "summary.json")["friction_stage"];
    EXPECT_EQ(stage2[ordering]["status"], "solved") << ordering;
    EXPECT_EQ(stage2[ordering]["kkt_ordering"], ordering);
  }
  EXPECT_EQ(stage2["amd"]["n_sliding"], stage2["scotch"]["n_sliding"]);
  EXPECT_NEAR(stage2["amd"]["mean_normal_force_N"].get<double>(), stage2["scotch"]["mean_normal_force_N"].get<double>(),
              1e-8 * stage2["amd"]["mean_normal_force_N"].get<double>());
}

// --friction-curvature reaches stage 2: both treatments of the cones' curvature find the same network
// (friction/contact_terms.hpp), and summary.json names the one used and counts the Hessians at which
// a cone multiplier estimate had the wrong sign.
TEST(CliRelax, FrictionCurvatureOptionReachesStage2) {
  std::map<std::string, nlohmann::json> stage2;
  for (const std::string curvature : {"convex", "exact"}) {
    const auto out = scratch_dir("relax_curvature_" + curvature);
    auto r = run_cli("relax " + perturbed_cylinder() + " --length-unit d --diameter 1 --mode implicit --friction-curvature " +
                     curvature + " -o " + out.string());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    stage2[curvature] = read_json(out / "summary.json")["friction_stage"];
    EXPECT_EQ(stage2[curvature]["status"], "solved") << curvature;
    EXPECT_EQ(stage2[curvature]["cone_curvature"], curvature);
    ASSERT_FALSE(stage2[curvature]["attempt_log"].empty());
    const auto& at = stage2[curvature]["attempt_log"][0];
    EXPECT_GE(at["hessian_evaluations"].get<int>(), at["iterations"].get<int>());
    EXPECT_LE(at["hessians_with_positive_cone_multipliers"].get<int>(), at["hessian_evaluations"].get<int>());
  }
  EXPECT_EQ(stage2["convex"]["n_sliding"], stage2["exact"]["n_sliding"]);
  EXPECT_NEAR(stage2["convex"]["mean_normal_force_N"].get<double>(), stage2["exact"]["mean_normal_force_N"].get<double>(),
              1e-7 * stage2["exact"]["mean_normal_force_N"].get<double>());
}

TEST(CliRelax, RegionWithNoMobileSphereIsAnInputError) {
  const auto out = scratch_dir("relax_nomobile");
  auto r = run_cli("relax " + perturbed_cylinder() + " --length-unit d --diameter 1 --shell 20 -o " + out.string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("error"), std::string::npos);
  EXPECT_FALSE(std::filesystem::exists(out / "summary.json"));
}

TEST(CliRelax, ImplicitRunFrictionlessConvergesToTheRoundOffFloor) {
  const auto out = scratch_dir("relax_implicit");
  auto r = run_cli("relax " + perturbed_cylinder() + " --length-unit d --diameter 1 --mode implicit --friction 0 -o " +
                   out.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  auto s = read_json(out / "summary.json");
  EXPECT_EQ(s["route"], "implicit");
  EXPECT_TRUE(s["converged"].get<bool>());
  EXPECT_LE(s["residual"]["max_force_ratio"].get<double>(), 1e-10);
  const auto st = packrelax::read_state(out);
  EXPECT_EQ(st.route, "implicit");
  EXPECT_TRUE(st.has_forces);
  EXPECT_EQ(st.contacts.size(), s["n_contacts"].get<std::size_t>());
  packrelax::testing::expect_balanced(st, 1e-10);  // recomputed from contacts.csv
}

// Ctrl-C during the implicit route (the pure implicit route needs minutes on the 10 000-sphere bed and
// never converges there: README, Performance): the stages stop where they are, the state reached is
// written as a complete run directory, not converged, exit 3 (a process killed mid-solve would exit
// 130 without a summary; one that ignored the signal would be killed 60 s later, 137). The signal is
// sent when the route prints the first progress line of its pseudo-transient path (at step 0, then
// every 10 steps), inside the solve: the same point of the run on any machine.
TEST(CliRelax, ImplicitRunStoppedBySigintWritesTheStateReached) {
  const auto out = scratch_dir("relax_implicit_sigint");
  auto r = run_cli_interrupted("relax " + (source_dir() / "data/poured_cylinder_10k_tomo.csv").string() +
                                   " --length-unit d --diameter 1 --mode implicit --progress-every 1 -o " + out.string(),
                               "implicit: transient     0 (");
  ASSERT_TRUE(r.marker_seen) << r.err;
  ASSERT_EQ(r.exit_code, 3) << r.err;
  EXPECT_NE(r.err.find("relax: interrupted: stop requested with residual"), std::string::npos) << r.err;
  auto s = read_json(out / "summary.json");
  EXPECT_TRUE(s["pseudo_transient"]["used"].get<bool>());
  // A large frictional bed on the implicit route is told what has been measured there, with its own
  // count of mobile spheres (data/README.md: 2 836 for this file with the default 4 d shell).
  EXPECT_NE(r.err.find("implicit: note: " + std::to_string(s["n_mobile"].get<int>()) + " mobile spheres with friction"),
            std::string::npos)
      << r.err;
  EXPECT_FALSE(s["converged"].get<bool>());
  EXPECT_EQ(s["stop_reason"], "interrupted");
  EXPECT_EQ(s["friction_stage"]["status"], "skipped: interrupted");
  const auto state = packrelax::read_state(out);
  EXPECT_EQ(state.positions.size(), 10000u);
}

// The frictional implicit route runs stage 2 after a converged stage 1: it prints Ipopt's progress
// lines with --progress-every, ends with a certified network, and summary.json says how (ordering,
// every attempt).
TEST(CliRelax, ImplicitFrictionalRunCertifiesStage2AndShowsItsProgress) {
  const auto out = scratch_dir("relax_implicit_stage2");
  auto r = run_cli("relax " + perturbed_cylinder() + " --length-unit d --diameter 1 --mode implicit --progress-every 1e-6 -o " +
                   out.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string all = r.out + r.err;
  // The stage-1 forces of this bed carry the self-stress its fixed shell traps: Ipopt starts cold.
  EXPECT_NE(all.find("stage 2 (Ipopt, main solve, cold start): iteration "), std::string::npos) << all;
  EXPECT_NE(all.find("iterations from the cold start"), std::string::npos) << all;
  EXPECT_NE(all.find("friction stage (Ipopt): solved: admissible static force network found"), std::string::npos) << all;
  EXPECT_EQ(all.find("implicit: note:"), std::string::npos) << "155 mobile spheres is not a large bed";
  auto s = read_json(out / "summary.json");
  ASSERT_TRUE(s["converged"].get<bool>());
  const auto& f = s["friction_stage"];
  EXPECT_EQ(f["status"], "solved");
  EXPECT_EQ(f["kkt_ordering"], "scotch");
  EXPECT_EQ(f["warm_start"], "auto");
  EXPECT_FALSE(f["warm_started"].get<bool>());
  EXPECT_GT(f["initial_force_scale_F0"].get<double>(), 100.0);
  EXPECT_NE(f["start_choice"].get<std::string>().find("self-stress"), std::string::npos) << f["start_choice"];
  ASSERT_FALSE(f["attempt_log"].empty());
  EXPECT_EQ(f["attempt_log"].size(), f["attempts"].get<std::size_t>());
  EXPECT_EQ(f["attempt_log"].back()["ipopt_status"], "Solve_Succeeded");
  EXPECT_LE(f["max_imbalance_ratio"].get<double>(), 1e-7);
  std::printf("stage 2: %s after %zu attempt(s), %d iterations, %.2f s\n", f["status"].get<std::string>().c_str(),
              f["attempt_log"].size(), f["iterations"].get<int>(), f["seconds"].get<double>());
}

namespace {

// Whether summary.json's most unbalanced sphere creeps: it slides and its dashpots carry over 90 %
// of its static-law imbalance (the test of `run`'s report.md sentence, recomputed here).
bool worst_sphere_creeps(const nlohmann::json& summary) {
  if (!summary.contains("worst_spheres") || summary["worst_spheres"].empty()) return false;
  const auto& w = summary["worst_spheres"].front();
  if (!w.contains("dynamic_force_ratio")) return false;
  return w["sliding"].get<int>() > 0 &&
         w["dynamic_force_ratio"].get<double>() < 0.1 * w["force_ratio"].get<double>();
}

}  // namespace

TEST(CliRun, EndToEndOnOneSampleWritesTablesReportAndConfig) {
  const auto out = scratch_dir("run_one");
  auto r = run_cli("run " + perturbed_cylinder() + " --length-unit d --diameter 1 --mode explicit --figures auto "
                   "--progress-every 0 -o " + out.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto sample = out / "cylinder_perturbed";
  for (const auto& f : {out / "tables.md", out / "tables.csv", out / "run_info.json", out / "config.ini",
                        sample / "report.md", sample / "relaxed" / "summary.json",
                        sample / "analysis_relaxed" / "analysis.json", sample / "analysis_input" / "analysis.json"})
    EXPECT_TRUE(std::filesystem::exists(f)) << f;
  // The combined table and the per-sample analysis agree.
  auto a = read_json(sample / "analysis_relaxed" / "analysis.json");
  std::ifstream csv(out / "tables.csv");
  std::string header, row;
  std::getline(csv, header);
  std::getline(csv, row);
  EXPECT_EQ(row.rfind("cylinder_perturbed,", 0), 0u) << row;
  EXPECT_NE(row.find("," + std::to_string(a["n"].get<int>()) + ","), std::string::npos) << row;
  char phi[32];
  std::snprintf(phi, sizeof phi, "%.6f", a["phi"].get<double>());
  EXPECT_NE(row.find(phi), std::string::npos) << row << " vs " << phi;
  // A creeping worst sphere is named in report.md exactly when summary.json says it creeps.
  {
    std::ifstream report(sample / "report.md");
    const std::string text((std::istreambuf_iterator<char>(report)), {});
    const auto summary = read_json(sample / "relaxed" / "summary.json");
    EXPECT_EQ(text.find("still moves at") != std::string::npos, worst_sphere_creeps(summary)) << text;
  }
  // The effective configuration can be fed back: the run it reproduces is the same, byte for byte
  // (the DEM is deterministic), although only --out is given on the command line.
  std::ifstream cfg(out / "config.ini");
  std::string text((std::istreambuf_iterator<char>(cfg)), {});
  EXPECT_NE(text.find("mode"), std::string::npos) << text;
  const auto again = scratch_dir("run_again");
  auto r2 = run_cli("--config " + (out / "config.ini").string() + " run --figures off --out " + again.string());
  ASSERT_EQ(r2.exit_code, 0) << r2.err;
  auto slurp = [](const std::filesystem::path& p) {
    std::ifstream in(p);
    return std::string((std::istreambuf_iterator<char>(in)), {});
  };
  const auto name = sample.filename();
  EXPECT_EQ(slurp(sample / "relaxed" / "spheres.csv"), slurp(again / name / "relaxed" / "spheres.csv"));
  EXPECT_EQ(slurp(out / "tables.csv"), slurp(again / "tables.csv"));
  // Figures when matplotlib is present (python3 or Debian's /usr/bin/python3); on CI it must be.
  const bool plotting = std::system("python3 -c 'import matplotlib' >/dev/null 2>&1") == 0 ||
                        std::system("/usr/bin/python3 -c 'import matplotlib' >/dev/null 2>&1") == 0;
  if (!plotting) PACKRELAX_SKIP_OR_FAIL_ON_CI("figures not checked: no python3 with matplotlib");
  EXPECT_TRUE(std::filesystem::exists(sample / "figures" / "fig02_gr.png"));
  EXPECT_TRUE(std::filesystem::exists(sample / "figures" / "fig01_barycentre_height.pdf"));
}

// `run` on the same small sample through the implicit and hybrid routes: every output file there
// and parseable, the relaxation converged to the implicit target, and the combined table, the
// analysis and the relaxation summary tell the same story.
class CliRunRoutes : public ::testing::TestWithParam<const char*> {};

TEST_P(CliRunRoutes, EndToEndOnOneSampleIsConvergedAndConsistent) {
  const std::string mode = GetParam();
  const auto out = scratch_dir("run_" + mode);
  auto r = run_cli("run " + perturbed_cylinder() + " --length-unit d --diameter 1 --mode " + mode +
                   " --figures off --progress-every 0 -o " + out.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto sample = out / "cylinder_perturbed";
  for (const auto& f : {out / "tables.md", out / "tables.csv", out / "run_info.json", out / "config.ini",
                        sample / "report.md", sample / "relaxed" / "summary.json", sample / "relaxed" / "spheres.csv",
                        sample / "relaxed" / "contacts.csv", sample / "analysis_relaxed" / "analysis.json",
                        sample / "analysis_input" / "analysis.json", sample / "analysis_relaxed" / "spheres.vtp"})
    EXPECT_TRUE(std::filesystem::exists(f)) << f;
  const auto summary = read_json(sample / "relaxed" / "summary.json");
  EXPECT_EQ(summary["route"], mode);
  EXPECT_EQ(summary["converged"], true) << summary["message"];
  EXPECT_LE(summary["residual"]["max_force_ratio"].get<double>(), 1e-10);
  packrelax::testing::expect_balanced(packrelax::read_state(sample / "relaxed"), 1e-10);  // from contacts.csv
  const auto a = read_json(sample / "analysis_relaxed" / "analysis.json");
  EXPECT_EQ(a["route"], mode);
  EXPECT_EQ(a["n_mobile"].get<int>(), summary["n_mobile"].get<int>());
  std::ifstream csv(out / "tables.csv");
  std::string header, row;
  std::getline(csv, header);
  std::getline(csv, row);
  EXPECT_EQ(row.rfind("cylinder_perturbed,", 0), 0u) << row;
  char buf[64];
  std::snprintf(buf, sizeof buf, ",%.6f,%.6f,%.6f,", a["phi"].get<double>(), a["z_c"].get<double>(), a["q"].get<double>());
  EXPECT_NE(row.find(buf), std::string::npos) << row << " vs " << buf;
  EXPECT_EQ(row.substr(row.size() - 2), ",1") << row;  // the converged column
  std::ifstream report(sample / "report.md");
  std::string text((std::istreambuf_iterator<char>(report)), {});
  EXPECT_NE(text.find("Route: " + mode + "; converged"), std::string::npos) << text.substr(0, 300);
  // The nominal diameter and where it comes from, with the measured diameters it replaces.
  EXPECT_NE(text.find("Nominal diameter d = 1.59 mm (option --diameter); the file's measured diameters: mean "),
            std::string::npos)
      << text.substr(0, 400);
  // The balance in bead weights, from the state's net forces: at the implicit target (1e-10 of the
  // mean contact force) far below one bead weight.
  const auto at = text.find("Largest net force on a mobile sphere: ");
  ASSERT_NE(at, std::string::npos) << text;
  const double weights = std::stod(text.substr(at + std::string("Largest net force on a mobile sphere: ").size()));
  EXPECT_LT(weights, 1e-4) << text.substr(at, 200);
  EXPECT_GE(weights, 0.0);
  EXPECT_NE(text.find(" bead weights (id "), std::string::npos);
  // The DEM's dissipation is stated when its dashpot limiter capped most final contacts (hybrid),
  // never for the implicit route, which has no dashpots.
  const auto& dem = summary.contains("dem_transient") ? summary["dem_transient"] : summary;
  const bool capped = dem.contains("damping") && dem["damping"].contains("limiter_binds") &&
                      dem["damping"]["limiter_binds"]["normal_fraction"].get<double>() > 0.5;
  if (mode == std::string("hybrid")) EXPECT_TRUE(capped) << dem.dump().substr(0, 300);  // 86 % measured
  EXPECT_EQ(text.find("Dissipation: the DEM's dashpot limiter") != std::string::npos, capped) << text;
  if (mode == std::string("implicit")) EXPECT_FALSE(capped);
  // The implicit stages' worst spheres carry no dashpot share: no creeper sentence.
  EXPECT_FALSE(worst_sphere_creeps(summary));
  EXPECT_EQ(text.find("still moves at"), std::string::npos) << text;
}

INSTANTIATE_TEST_SUITE_P(Modes, CliRunRoutes, ::testing::Values("implicit", "hybrid"));

// Ctrl-C during `run` stops the whole run, not only the sample being relaxed: the next samples are
// listed as not run, the tables hold the one done, exit 3. The signal is sent when the first
// sample's implicit route prints its large-bed note (its handler installed, the solve not started).
TEST(CliRun, SigintStopsTheRunAfterTheSampleInProgress) {
  const auto out = scratch_dir("run_sigint");
  auto r = run_cli_interrupted("run " + (source_dir() / "data/poured_cylinder_10k_tomo.csv").string() + " " +
                                   perturbed_cylinder() + " --length-unit d --diameter 1 --mode implicit --figures off -o " +
                                   out.string(),
                               "implicit: note: ");
  ASSERT_TRUE(r.marker_seen) << r.err;
  ASSERT_EQ(r.exit_code, 3) << r.err;
  EXPECT_NE(r.err.find("run: interrupted by signal 2: 1 remaining sample(s) not run"), std::string::npos) << r.err;
  const auto info = read_json(out / "run_info.json");
  EXPECT_TRUE(info["interrupted"].get<bool>());
  ASSERT_EQ(info["samples"].size(), 1u);
  EXPECT_FALSE(info["samples"][0]["converged"].get<bool>());
  ASSERT_EQ(info["samples_not_run"].size(), 1u);
  EXPECT_EQ(info["samples_not_run"][0], perturbed_cylinder());
  EXPECT_TRUE(std::filesystem::exists(out / "tables.md"));
  EXPECT_EQ(read_json(out / "poured_cylinder_10k_tomo" / "relaxed" / "summary.json")["stop_reason"], "interrupted");
}

TEST(CliRun, BadInputIsAClearError) {
  const auto out = scratch_dir("run_bad");
  const auto bad = out / "bad.txt";
  std::ofstream(bad) << "1 0 0 0\n2 1 0 x\n";
  auto r = run_cli("run " + bad.string() + " --length-unit d -o " + (out / "o").string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find(bad.string() + ":2:"), std::string::npos) << r.err;
}

// The hybrid's implicit stage polishes the DEM's state and may not replace it: no stage takes the
// bed above --hybrid-max-growth (default 100) × the DEM's ratio (here the Newton stages alone:
// --hybrid-history-polish off; the history polish balances this crop). On a 270-mobile crop of the
// polydisperse sample the unguarded stages climb to ~390× before they converge in another static
// state; guarded, the trace stays below the ceiling, the stage that crossed it is undone, and the
// route ends not converged (exit 3), with the implicit stage's state if that halved the DEM's
// static-law ratio, else with the DEM run on to its own stop. The unguarded run is part of the
// test: it shows the crop still exercises the ceiling.
TEST(CliHybrid, ImplicitStageStaysBelowTheRatioCeiling) {
  const std::string bed = (source_dir() / "data/poured_cylinder_10k_poly2.csv").string();
  const auto trace_growth = [](const nlohmann::json& s) {
    const nlohmann::json& src = s.contains("implicit_attempt") ? s["implicit_attempt"] : s;
    const auto& h = src["residual_history"];
    EXPECT_FALSE(h.empty());
    double first = h.front().get<double>(), top = first;
    for (const auto& row : h) top = std::max(top, row.get<double>());
    return top / first;
  };
  for (const double growth : {100.0, 0.0}) {
    const auto out = scratch_dir(growth > 0 ? "hybrid_ceiling" : "hybrid_no_ceiling");
    char opt[64];
    std::snprintf(opt, sizeof opt, " --hybrid-max-growth %g", growth);
    const auto r = run_cli("relax " + bed + " --length-unit d --diameter 1 --shell 8 --mode hybrid --threads 2 " +
                           "--friction-stage off --progress-every 0 --overwrite --hybrid-history-polish off" + opt +
                               " -o " + out.string(),
                           "timeout 300");
    const auto s = read_json(out / "summary.json");
    const nlohmann::json& src = s.contains("implicit_attempt") ? s["implicit_attempt"] : s;
    EXPECT_EQ(src["ratio_ceiling"]["max_ratio_growth"].get<double>(), growth);
    EXPECT_EQ(src["history_polish"]["mode"], "off");
    EXPECT_FALSE(src["history_polish"]["ran"].get<bool>());
    if (growth > 0) {
      EXPECT_LE(trace_growth(s), growth) << s["message"];
      EXPECT_GE(src["ratio_ceiling"]["reverted_stages"].get<int>(), 1);
      EXPECT_EQ(r.exit_code, 3) << r.err;
      // The implicit stage's state is kept only when it halved the DEM's static-law ratio and is
      // within the explicit tolerance; else the DEM runs on to its own stop.
      const double dem_static = s["dem_transient"]["static_residual"]["max_force_ratio"].get<double>();
      if (s["final_state"] == "implicit")
        EXPECT_LE(s["residual"]["max_force_ratio"].get<double>(), std::min(0.5 * dem_static, 1e-4)) << s["message"];
      else
        EXPECT_EQ(s["final_state"], "dem_finished") << s["message"];
    } else {
      EXPECT_GT(trace_growth(s), 100.0) << s["message"];
    }
  }
}
