// Faults during a relaxation, through the CLI binary: the process killed (SIGKILL) mid-run,
// interrupted (SIGINT) and resumed, and the output file system running full. The contract they
// check: a run directory is complete iff summary.json exists (it is written last); every file in
// it is either complete or absent (no half-written file, no temporary file left behind); a
// checkpoint that is there loads, and a resume from it gives the results of an uninterrupted run.
#include <gtest/gtest.h>
#include <sys/mount.h>

#include <algorithm>
#include <cerrno>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "io/json_io.hpp"
#include "io/state_io.hpp"
#include "run_cli.hpp"
#include "testing.hpp"

namespace fs = std::filesystem;
using packrelax::read_json;
using packrelax::testing::CliResult;
using packrelax::testing::run_cli;
using packrelax::testing::run_cli_interrupted;
using packrelax::testing::scratch_dir;
using packrelax::testing::source_dir;

namespace {

// The small shipped sample: 2 300 spheres, 707 of them mobile with the default shell.
std::string relax_sample() {
  return "relax " + (source_dir() / "data/voropp_cylinder_tomo.csv").string() + " --length-unit d --diameter 1 ";
}
constexpr std::size_t kSampleSpheres = 2300;

// The first progress line of the explicit route (also the hybrid's DEM stage). With
// --checkpoint-every at most the residual-check interval (100 steps) a checkpoint is written at
// every check, before that check's progress line: when the marker appears a checkpoint exists.
const std::string kProgressMarker = "[explicit] step ";

// The files a run directory holds when it is complete.
const std::vector<std::string> kResultFiles = {"summary.json", "spheres.csv", "contacts.csv",
                                               "traces.csv",   "state.vtp",   "contacts.vtp"};

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

std::vector<std::string> names_in(const fs::path& dir) {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

std::string listing(const fs::path& dir) {
  std::string s;
  for (const auto& n : names_in(dir)) s += " " + n;
  return "[" + s + " ]";
}

// A temporary file of the atomic writer (".NAME.tmp.PID.N") or any other hidden leftover.
bool is_temporary(const std::string& name) { return name.front() == '.' || name.find(".tmp") != std::string::npos; }

void expect_no_temporary_files(const fs::path& dir) {
  for (const auto& n : names_in(dir)) EXPECT_FALSE(is_temporary(n)) << "left behind in " << dir << ": " << n;
}

// Complete: summary.json parses, every result file is there, the state reads back whole. (Temporary
// files are checked on their own: expect_no_temporary_files.)
void expect_complete_run_directory(const fs::path& dir) {
  for (const auto& f : kResultFiles) EXPECT_TRUE(fs::exists(dir / f)) << f << " missing: " << listing(dir);
  ASSERT_TRUE(fs::exists(dir / "summary.json")) << listing(dir);
  EXPECT_NO_THROW(read_json(dir / "summary.json"));
  const auto state = packrelax::read_state(dir);
  EXPECT_EQ(state.positions.size(), kSampleSpheres);
}

}  // namespace

// SIGKILL (no handler, no clean-up) during an explicit relaxation that checkpoints at every check:
// the directory holds no result file, only the checkpoint, which loads: --resume from it ends in
// equilibrium (exit 0) with a complete directory. The loose stop criterion (1e-2) lets the resumed
// run converge within seconds; the kill comes at the first progress line, long before that. (A
// temporary file of a checkpoint write the kill cut short is the next test's subject.)
TEST(CliFaults, KillDuringExplicitRunLeavesOnlyACheckpointThatResumes) {
  const auto out = scratch_dir("faults_kill9") / "run";
  const std::string relax = relax_sample() + "--mode explicit --max-force-ratio 1e-2 -o " + out.string();
  const CliResult killed =
      run_cli_interrupted(relax + " --checkpoint-every 100 --progress-every 0.01", kProgressMarker, SIGKILL);
  ASSERT_TRUE(killed.marker_seen) << "the run ended before its first progress line: " << killed.err;
  ASSERT_EQ(killed.exit_code, 128 + SIGKILL) << killed.err;

  for (const auto& f : kResultFiles) EXPECT_FALSE(fs::exists(out / f)) << f << " written by a killed run: " << listing(out);
  ASSERT_TRUE(fs::exists(out / "checkpoint.bin")) << listing(out);
  EXPECT_EQ(slurp(out / "checkpoint.bin").substr(0, 6), "PRXREL");

  const CliResult resumed = run_cli(relax + " --resume " + out.string());
  ASSERT_EQ(resumed.exit_code, 0) << resumed.err;
  EXPECT_NE(resumed.err.find("resumed from '"), std::string::npos) << resumed.err;
  expect_complete_run_directory(out);
  const auto s = read_json(out / "summary.json");
  EXPECT_TRUE(s["converged"].get<bool>());
  EXPECT_GT(s["resumed_from_step"].get<std::int64_t>(), 0);
}

// SIGKILL while a checkpoint is being written leaves no partial file: the directory holds the last
// complete checkpoint.bin and nothing under a result name. The writer fills an anonymous file and
// names it only to rename it, so at most a hidden ".checkpoint.bin.tmp.PID.N" survives a kill that
// lands between the link and the rename. The kill is sent as soon as a temporary file shows in the
// directory (polled every 10 ms), or else at the 20th progress line (a checkpoint is written at
// every check, before that check's progress line).
TEST(CliFaults, KillDuringACheckpointWriteLeavesNoPartialFile) {
  const auto out = scratch_dir("faults_kill9_temporary") / "run";
  const auto writing = [&](const std::string& err) {
    std::error_code ec;
    for (fs::directory_iterator it(out, ec), end; !ec && it != end; it.increment(ec))
      if (is_temporary(it->path().filename().string())) return true;
    std::size_t lines = 0;
    for (auto at = err.find(kProgressMarker); at != std::string::npos; at = err.find(kProgressMarker, at + 1)) ++lines;
    return lines >= 20;
  };
  const CliResult killed = packrelax::testing::run_cli_interrupted_when(
      relax_sample() + "--mode explicit --checkpoint-every 100 --progress-every 0.01 -o " + out.string(), writing, SIGKILL);
  ASSERT_TRUE(killed.marker_seen) << killed.err;
  ASSERT_EQ(killed.exit_code, 128 + SIGKILL) << killed.err;
  for (const auto& n : names_in(out)) {
    if (is_temporary(n)) EXPECT_EQ(n.rfind(".checkpoint.bin.tmp.", 0), 0u) << n << " in " << listing(out);
    else EXPECT_EQ(n, "checkpoint.bin") << "a result file after a kill: " << listing(out);
  }
}

// Ctrl-C and --resume give the same bytes as one uninterrupted run, on every route with a
// checkpoint: the explicit route and the hybrid's DEM stage (the hybrid resumes its DEM from the
// checkpoint, then runs its implicit stages on the same DEM state). The implicit route has no
// checkpoint: its Newton stages keep no resumable state (a SIGINT there writes the state reached,
// exit 3: tests/app/relax_test.cpp), and --resume continues only a DEM (the explicit route, the
// hybrid's first stage).
// The hybrid's switch ratio is out of reach, so that its DEM runs to --max-steps and the signal
// lands in the DEM stage; its friction stage is off: it reads only the stage-1 state, and Ipopt's CPU
// cap would make its bytes depend on the machine's speed. The interrupted run writes its checkpoint
// at the step it stops (no periodic checkpoints needed).
class CliResumeAfterSigint : public ::testing::TestWithParam<std::string> {};

TEST_P(CliResumeAfterSigint, GivesTheBytesOfAnUninterruptedRun) {
  const std::string route = GetParam();
  const auto dir = scratch_dir("faults_sigint_" + route);
  const std::string relax = relax_sample() + "--mode " + route + " --max-steps 6000 " +
                            (route == "hybrid" ? "--hybrid-switch-ratio 1e-30 --friction-stage off " : "");
  const CliResult whole = run_cli(relax + "-o " + (dir / "whole").string());
  ASSERT_TRUE(whole.exit_code == 0 || whole.exit_code == 3) << whole.err;

  const auto cut = dir / "cut";
  const CliResult stopped = run_cli_interrupted(relax + "--progress-every 0.01 -o " + cut.string(), kProgressMarker, SIGINT);
  ASSERT_TRUE(stopped.marker_seen) << stopped.err;
  ASSERT_EQ(stopped.exit_code, 3) << stopped.err;
  const auto s = read_json(cut / "summary.json");
  ASSERT_EQ(s["stop_reason"], "interrupted") << "the signal did not land in the DEM: " << stopped.err;
  const auto cut_step = s["steps"].get<std::int64_t>();
  ASSERT_LT(cut_step, 6000);

  const CliResult rest = run_cli(relax + "--resume " + cut.string() + " -o " + cut.string());
  ASSERT_EQ(rest.exit_code, whole.exit_code) << rest.err;
  EXPECT_NE(rest.err.find("at step " + std::to_string(cut_step)), std::string::npos) << rest.err;
  expect_complete_run_directory(cut);
  expect_no_temporary_files(cut);
  for (const std::string f : {"spheres.csv", "contacts.csv"}) {
    const std::string a = slurp(dir / "whole" / f), b = slurp(cut / f);
    EXPECT_FALSE(a.empty()) << f;
    EXPECT_TRUE(a == b) << f << " of the resumed run differs from the uninterrupted run's";
  }
}

INSTANTIATE_TEST_SUITE_P(RoutesWithACheckpoint, CliResumeAfterSigint, ::testing::Values("explicit", "hybrid"),
                         [](const auto& info) { return info.param; });

// The output directory on a file system that runs full: a tmpfs of a given size (mount(2) needs
// root or CAP_SYS_ADMIN; without it the test is skipped and says so). The run fails with the
// system's reason and a non-zero exit (not a signal); every file it leaves is byte-identical to the
// file of the same run on a roomy disk, no temporary file is left, and there is no summary.json (the
// directory says it is incomplete). The sizes cut the run's output at several points; the tmpfs is
// unmounted in TearDown whatever the test's outcome.
class CliFullDisk : public ::testing::Test {
 protected:
  // Mounts a tmpfs of `bytes` at `dir`; false (with the reason in `why`) when it cannot.
  bool mount_tmpfs(const fs::path& dir, std::size_t bytes, std::string& why) {
    const std::string opts = "size=" + std::to_string(bytes) + ",mode=0755";
    if (::mount("tmpfs", dir.c_str(), "tmpfs", MS_NOSUID | MS_NODEV, opts.c_str()) != 0) {
      why = "cannot mount a tmpfs at " + dir.string() + " (" + std::strerror(errno) +
            "): the full-disk test needs root or CAP_SYS_ADMIN";
      return false;
    }
    mounted_ = dir;
    return true;
  }
  void unmount() {
    if (mounted_.empty()) return;
    if (::umount2(mounted_.c_str(), 0) != 0) ::umount2(mounted_.c_str(), MNT_DETACH);
    mounted_.clear();
  }
  void TearDown() override { unmount(); }

 private:
  fs::path mounted_;
};

TEST_F(CliFullDisk, RelaxationFailsCleanlyAndLeavesOnlyCompleteFiles) {
  const auto dir = scratch_dir("faults_full_disk");
  const std::string relax = relax_sample() + "--mode explicit --max-steps 2000 -o ";
  const CliResult roomy = run_cli(relax + (dir / "roomy").string());
  ASSERT_EQ(roomy.exit_code, 3) << roomy.err;  // 2 000 steps: not in equilibrium yet
  std::map<std::string, std::string> reference;
  std::size_t total = 0, pages = 0;  // tmpfs stores a file in whole pages
  constexpr std::size_t kPage = 4096;
  for (const auto& n : names_in(dir / "roomy")) {
    reference[n] = slurp(dir / "roomy" / n);
    total += reference[n].size();
    pages += (reference[n].size() + kPage - 1) / kPage;
  }
  ASSERT_TRUE(reference.count("checkpoint.bin") && reference.count("spheres.csv")) << listing(dir / "roomy");

  // 64 KiB: less than the first file. Fractions of the output: a cut inside one of the larger files.
  // One page short of the whole output: the last file written (summary.json) is the one that fails.
  std::vector<std::size_t> sizes = {64 * 1024};
  for (const double f : {0.25, 0.5, 0.75, 0.9}) sizes.push_back(static_cast<std::size_t>(f * static_cast<double>(total)));
  sizes.push_back((pages - 1) * kPage);
  for (const std::size_t size : sizes) {
    SCOPED_TRACE("tmpfs of " + std::to_string(size) + " bytes (the run writes " + std::to_string(total) + ")");
    const auto mnt = dir / ("tmpfs_" + std::to_string(size));
    fs::create_directories(mnt);
    std::string why;
    if (!mount_tmpfs(mnt, size, why)) GTEST_SKIP() << why;
    const auto out = mnt / "run";
    const CliResult r = run_cli(relax + out.string());
    EXPECT_NE(r.exit_code, 0) << r.err;
    EXPECT_LT(r.exit_code, 128) << "killed by a signal: " << r.err;
    EXPECT_NE(r.err.find("No space left on device"), std::string::npos) << r.err;
    EXPECT_EQ(r.err.find("internal error"), std::string::npos) << r.err;
    if (fs::exists(out)) {
      EXPECT_FALSE(fs::exists(out / "summary.json")) << "a failed run left a summary.json: " << listing(out);
      expect_no_temporary_files(out);
      for (const auto& n : names_in(out)) {
        if (n == "summary.json" || is_temporary(n)) continue;
        ASSERT_TRUE(reference.count(n)) << "unexpected file " << n;
        EXPECT_TRUE(slurp(out / n) == reference[n]) << n << " is not the complete file (" << fs::file_size(out / n)
                                                     << " of " << reference[n].size() << " bytes)";
      }
    }
    unmount();
  }
}
