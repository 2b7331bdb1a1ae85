// The run directory as a contract: one Status per route ending; an output location that holds an
// earlier run's files is refused unless --overwrite, which removes only what packrelax writes; a
// resume continues only the run its checkpoint belongs to; a directory without summary.json is
// incomplete and is not analysed.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include <nlohmann/json.hpp>

#include "io/json_io.hpp"
#include "relax/route.hpp"
#include "run_cli.hpp"
#include "testing.hpp"

using packrelax::read_json;
using packrelax::testing::run_cli;
using packrelax::testing::scratch_dir;
using packrelax::testing::source_dir;
namespace relax = packrelax::relax;
namespace fs = std::filesystem;

namespace {

const std::string kCylinder = (source_dir() / "data/voropp_cylinder_tomo.csv").string();
const std::string kPack = (source_dir() / "data/voropp_pack_cylinder.txt").string();
// A short explicit run: not converged (exit 3), with its checkpoint.bin.
const std::string kShortExplicit = " --length-unit d --diameter 1 --max-steps 200 --progress-every 0 ";

void touch(const fs::path& p, const std::string& text = "mine\n") { std::ofstream(p) << text; }

bool contains(const std::string& s, const std::string& what) { return s.find(what) != std::string::npos; }

}  // namespace

TEST(RouteOutcome, RouteNamesRoundTripAndAnUnknownOneIsAnInputError) {
  for (const relax::Route r : {relax::Route::Explicit, relax::Route::Implicit, relax::Route::Hybrid})
    EXPECT_EQ(relax::parse_route(relax::to_string(r)), r);
  EXPECT_THROW(relax::parse_route("dem"), packrelax::InputError);
}

TEST(RouteOutcome, EveryExplicitStopReasonHasItsStatus) {
  using relax::Status;
  using relax::StopReason;
  const std::pair<StopReason, Status> cases[] = {
      {StopReason::Equilibrium, Status::Converged}, {StopReason::StepLimit, Status::LimitReached},
      {StopReason::TimeLimit, Status::LimitReached}, {StopReason::Stalled, Status::Stalled},
      {StopReason::Diverged, Status::Diverged},     {StopReason::Interrupted, Status::Interrupted}};
  for (const auto& [reason, status] : cases) {
    relax::ExplicitSummary s;
    s.stop_reason = reason;
    EXPECT_EQ(relax::status_of(s), status) << relax::to_string(reason);
  }
}

TEST(RouteOutcome, EveryImplicitStopReasonHasItsStatusAndAnInterruptedFrictionStageIsInterrupted) {
  using packrelax::implicit::StopReason;
  using relax::Status;
  const std::pair<StopReason, Status> cases[] = {
      {StopReason::Converged, Status::Converged},
      {StopReason::MaxOuterIterations, Status::LimitReached},
      {StopReason::WallTimeLimit, Status::LimitReached},
      {StopReason::Stalled, Status::Stalled},
      {StopReason::NewtonNonFinite, Status::Failed},
      {StopReason::NewtonFactorizationFailed, Status::Failed},
      {StopReason::Interrupted, Status::Interrupted}};
  for (const auto& [reason, status] : cases) {
    packrelax::implicit::ImplicitResult r;
    r.summary.stop_reason = reason;
    EXPECT_EQ(relax::status_of(r), status) << packrelax::implicit::to_string(reason);
  }
  packrelax::implicit::ImplicitResult r;
  r.summary.stop_reason = StopReason::Converged;
  r.friction.emplace();
  r.friction->summary.status = packrelax::friction::FrictionStatus::Solved;
  EXPECT_EQ(relax::status_of(r), Status::Converged);
  r.friction->summary.status = packrelax::friction::FrictionStatus::Interrupted;
  EXPECT_EQ(relax::status_of(r), Status::Interrupted);
}

TEST(RouteOutcome, HybridTakesTheFailedDemsStatusElseTheImplicitStages) {
  relax::HybridResult h;
  h.dem_failed = true;
  h.dem.summary.stop_reason = relax::StopReason::Diverged;
  h.implicit.summary.stop_reason = packrelax::implicit::StopReason::Converged;
  EXPECT_EQ(relax::status_of(h), relax::Status::Diverged);
  h.dem.summary.stop_reason = relax::StopReason::Interrupted;
  EXPECT_EQ(relax::status_of(h), relax::Status::Interrupted);
  h.dem_failed = false;
  h.dem.summary.stop_reason = relax::StopReason::StepLimit;  // the switch was not reached: the implicit stage ran
  EXPECT_EQ(relax::status_of(h), relax::Status::Converged);
  h.implicit.summary.stop_reason = packrelax::implicit::StopReason::Stalled;
  EXPECT_EQ(relax::status_of(h), relax::Status::Stalled);
  // The DEM ran on after the stalled implicit stage: the implicit stage's ending is the route's
  // when the run on reached the explicit stop, the run on's when it did not.
  h.final_state = relax::HybridFinalState::DemFinished;
  h.dem.summary.stop_reason = relax::StopReason::Equilibrium;
  EXPECT_EQ(relax::status_of(h), relax::Status::Stalled);
  h.dem.summary.stop_reason = relax::StopReason::StepLimit;
  EXPECT_EQ(relax::status_of(h), relax::Status::LimitReached);
}

TEST(CliRunDirectory, SummaryNamesTheRouteAndTheStatus) {
  const auto out = scratch_dir("rundir_status");
  const auto r = run_cli("relax " + kCylinder + kShortExplicit + "-o " + out.string());
  ASSERT_EQ(r.exit_code, 3) << r.err;
  const auto s = read_json(out / "summary.json");
  EXPECT_EQ(s["route"], "explicit");
  EXPECT_EQ(s["status"], "limit_reached");
  EXPECT_EQ(s["stop_reason"], "step_limit");
}

// An implicit run into an explicit run's directory would leave its checkpoint.bin, which a later
// --resume of that directory would continue.
TEST(CliRunDirectory, NonEmptyDirectoryIsRefusedAndOverwriteRemovesOnlyPackrelaxFiles) {
  const auto out = scratch_dir("rundir_overwrite");
  ASSERT_EQ(run_cli("relax " + kCylinder + kShortExplicit + "-o " + out.string()).exit_code, 3);
  ASSERT_TRUE(fs::exists(out / "checkpoint.bin"));
  touch(out / "notes.txt");
  fs::create_directories(out / "analysis");
  touch(out / "analysis" / "mine.csv");

  const std::string implicit = "relax " + kCylinder + " --length-unit d --diameter 1 --mode implicit --friction 0 "
                               "--progress-every 0 -o " + out.string();
  auto r = run_cli(implicit);
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_TRUE(contains(r.err, out.string())) << r.err;
  EXPECT_TRUE(contains(r.err, "--overwrite")) << r.err;
  EXPECT_TRUE(fs::exists(out / "checkpoint.bin")) << "a refused run removes nothing";

  r = run_cli(implicit + " --overwrite");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_FALSE(fs::exists(out / "checkpoint.bin")) << "the explicit run's checkpoint is gone";
  EXPECT_EQ(read_json(out / "summary.json")["route"], "implicit");
  EXPECT_TRUE(fs::exists(out / "notes.txt")) << "a file packrelax does not write stays";
  EXPECT_TRUE(fs::exists(out / "analysis" / "mine.csv")) << "a directory stays";
}

TEST(CliRunDirectory, ResumeContinuesItsOwnDirectoryWithoutOverwrite) {
  const auto out = scratch_dir("rundir_resume_own");
  ASSERT_EQ(run_cli("relax " + kCylinder + kShortExplicit + "-o " + out.string()).exit_code, 3);
  const auto r = run_cli("relax " + kCylinder + " --length-unit d --diameter 1 --max-steps 400 --progress-every 0 --resume " +
                         out.string() + " -o " + out.string());
  ASSERT_EQ(r.exit_code, 3) << r.err;
  const auto s = read_json(out / "summary.json");
  EXPECT_EQ(s["resumed_from_step"], 200);
  EXPECT_EQ(s["steps"], 400);
}

TEST(CliRunDirectory, ResumeRefusesAnotherRoutesOrAnotherInputsCheckpoint) {
  const auto first = scratch_dir("rundir_resume_first");
  ASSERT_EQ(run_cli("relax " + kCylinder + kShortExplicit + "-o " + first.string()).exit_code, 3);
  const auto other = scratch_dir("rundir_resume_other");

  auto r = run_cli("relax " + kCylinder + kShortExplicit + "--mode hybrid --resume " + first.string() + " -o " +
                   (other / "hybrid").string());
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_TRUE(contains(r.err, "route: hybrid here, explicit in the checkpoint")) << r.err;

  r = run_cli("relax " + kCylinder + kShortExplicit + "--shell 3 --resume " + first.string() + " -o " +
              (other / "region").string());
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_TRUE(contains(r.err, "spheres:") || contains(r.err, "mobile/fixed selection differs")) << r.err;

  // The same sphere count, other positions: a perturbed copy of the input.
  const auto moved = other / "moved.csv";
  ASSERT_EQ(run_cli("perturb " + kCylinder + " --length-unit d --polydispersity 0 --position-noise 0.001 --seed 5 -o " +
                    moved.string()).exit_code, 0);
  r = run_cli("relax " + moved.string() + kShortExplicit + "--resume " + first.string() + " -o " +
              (other / "moved").string());
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_TRUE(contains(r.err, "input positions, ids or radii differ")) << r.err;
}

TEST(CliRunDirectory, CheckpointOfTheFormatWithoutIdentityIsRefusedByName) {
  const auto dir = scratch_dir("rundir_old_checkpoint");
  touch(dir / "checkpoint.bin", "PRXREL02" + std::string(256, '\0'));
  const auto r = run_cli("relax " + kCylinder + kShortExplicit + "--resume " + dir.string() + " -o " +
                         (dir / "out").string());
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_TRUE(contains(r.err, "older packrelax (format 02")) << r.err;
}

// A run into an existing directory removes its summary.json first: a run that then fails leaves a
// directory that analyze refuses as incomplete, not the earlier run's summary beside other files.
TEST(CliRunDirectory, DirectoryWithoutSummaryIsIncompleteAndNotAnalysed) {
  const auto out = scratch_dir("rundir_incomplete");
  ASSERT_EQ(run_cli("relax " + kCylinder + kShortExplicit + "-o " + out.string()).exit_code, 3);
  ASSERT_EQ(run_cli("analyze " + out.string() + " -o " + (out / "a1").string()).exit_code, 0);

  const auto r = run_cli("relax " + kCylinder + kShortExplicit + "--shell 3 --resume " + out.string() + " -o " +
                         out.string());
  ASSERT_EQ(r.exit_code, 2) << r.err;
  EXPECT_FALSE(fs::exists(out / "summary.json"));
  const auto a = run_cli("analyze " + out.string() + " -o " + (out / "a2").string());
  EXPECT_EQ(a.exit_code, 2) << a.err;
  EXPECT_TRUE(contains(a.err, "incomplete")) << a.err;
  EXPECT_TRUE(contains(a.err, "did not finish writing")) << a.err;
}

TEST(CliRunDirectory, RunIntoAnotherSamplesDirectoryNeedsOverwriteAndLeavesNoOldSample) {
  const auto out = scratch_dir("rundir_batch");
  const std::string opts = " --length-unit d --diameter 1 --max-steps 10 --figures off --progress-every 0 --out " + out.string();
  ASSERT_EQ(run_cli("run " + kCylinder + opts).exit_code, 3);
  ASSERT_TRUE(fs::exists(out / "voropp_cylinder_tomo" / "relaxed" / "summary.json"));
  touch(out / "notes.txt");

  auto r = run_cli("run " + kPack + opts);
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_TRUE(contains(r.err, "--overwrite")) << r.err;

  r = run_cli("run " + kPack + opts + " --overwrite");
  ASSERT_EQ(r.exit_code, 3) << r.err;
  EXPECT_FALSE(fs::exists(out / "voropp_cylinder_tomo")) << "the earlier sample is gone";
  EXPECT_TRUE(fs::exists(out / "voropp_pack_cylinder" / "relaxed" / "summary.json"));
  EXPECT_TRUE(fs::exists(out / "notes.txt"));
  const auto info = read_json(out / "run_info.json");
  ASSERT_EQ(info["samples"].size(), 1u);
  EXPECT_EQ(info["samples"][0]["status"], "limit_reached");
}

TEST(CliRunDirectory, ReportRefusesASampleWhoseRunDirectoryIsIncomplete) {
  const auto out = scratch_dir("rundir_report");
  ASSERT_EQ(run_cli("run " + kCylinder + " --length-unit d --diameter 1 --max-steps 10 --figures off --progress-every 0 "
                    "--out " + out.string()).exit_code, 3);
  fs::remove(out / "voropp_cylinder_tomo" / "relaxed" / "summary.json");
  const auto r = run_cli("report " + out.string());
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_TRUE(contains(r.err, "incomplete")) << r.err;
}

TEST(CliGenerateOutput, ExistingOutputIsRefusedBeforeThePourUnlessOverwrite) {
  const auto dir = scratch_dir("generate_existing");
  const auto out = dir / "x.csv";
  touch(out, "old sample\n");
  const std::string pour = "generate -n 300 --container-diameter 8 --seed 11 --max-steps 1000 -o " + out.string();
  auto r = run_cli(pour);
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_TRUE(contains(r.err, "--overwrite")) << r.err;
  EXPECT_FALSE(contains(r.err, "pouring")) << "refused before the pour: " << r.err;

  touch(dir / "x.csv.json", "{}");
  r = run_cli(pour + " --overwrite");
  EXPECT_EQ(r.exit_code, 3) << r.err;  // the step limit is too short to settle: nothing written
  EXPECT_FALSE(fs::exists(out)) << "the old sample was removed before the pour";
  EXPECT_FALSE(fs::exists(dir / "x.csv.json"));
}

TEST(CliGenerateOutput, UnwritableOutputLocationIsRefusedBeforeThePour) {
  const auto file = scratch_dir("generate_unwritable") / "a_file";
  touch(file);
  auto r = run_cli("generate -n 300 --container-diameter 8 --seed 11 -o " + (file / "sub" / "x.csv").string());
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_TRUE(contains(r.err, "cannot create the directory")) << r.err;
  EXPECT_FALSE(contains(r.err, "pouring")) << r.err;

  const auto dir = scratch_dir("generate_out_is_dir");
  r = run_cli("generate -n 300 --container-diameter 8 --seed 11 -o " + dir.string());
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_TRUE(contains(r.err, "is a directory")) << r.err;
}
