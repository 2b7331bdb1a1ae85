// The explicit-route driver: stop criteria, divergence, events, checkpoint/resume (also through a
// signal), outputs of the run directory.
#include <gtest/gtest.h>

#include <csignal>
#include <fstream>
#include <numbers>
#include <random>

#include <nlohmann/json.hpp>

#include "balance_oracle.hpp"
#include "relax/explicit/checkpoint.hpp"
#include "relax/explicit/explicit_relax.hpp"
#include "fcc_block.hpp"
#include "testing.hpp"

using namespace packrelax;
using namespace packrelax::relax;

namespace {

constexpr double kD = 1.59e-3;

// A small perturbed FCC block (4×4×4 cells) with a fixed outer layer: ~50 mobile spheres.
Packing small_block(unsigned seed) { return packrelax::testing::fcc_block(4, kD, 0.001, seed, "small_block"); }

ExplicitOptions quiet() {
  ExplicitOptions o;
  o.progress_every_seconds = 0;
  o.handle_signals = false;
  o.trace_every = 500;
  return o;
}

}  // namespace

TEST(ExplicitDriver, ReachesEquilibriumAndReportsIt) {
  const Packing p = small_block(1);
  const Material m = Material::preset("acrylic");
  const ExplicitResult r = relax_explicit(p, m, quiet());
  EXPECT_TRUE(r.summary.converged) << r.summary.message;
  EXPECT_EQ(r.summary.stop_reason, StopReason::Equilibrium);
  EXPECT_LE(r.summary.residual.max_force_ratio, 1e-4);
  // ... and so it is, recomputed from the state's contact records.
  const auto balance = packrelax::testing::expect_balanced(r.state, 1e-4);
  EXPECT_NEAR(balance.max_force_ratio, r.summary.residual.max_force_ratio, 1e-3 * r.summary.residual.max_force_ratio);
  EXPECT_EQ(r.summary.events.equilibrium_reached, 1);
  EXPECT_GT(r.summary.events.contacts_made + r.summary.events.contacts_lost, 0);
  EXPECT_GE(r.traces.size(), 2u);
  EXPECT_EQ(r.traces.back().step, r.summary.steps);
  EXPECT_NEAR(r.summary.dt_over_rayleigh, 0.15, 1e-12);
  EXPECT_EQ(r.state.route, "explicit");
  EXPECT_GT(r.summary.n_mobile, 30u);
}

namespace {
// Every residual check's max force ratio (progress() is called at every check with
// progress_every_checks = 1).
struct RatioRecorder : ProgressSink {
  std::vector<std::pair<std::int64_t, double>> checks;
  void progress(const ProgressLine& l) override { checks.emplace_back(l.step, l.max_force_ratio); }
  void message(const std::string&) override {}
};
// Every progress line, whole.
struct LineRecorder : ProgressSink {
  std::vector<ProgressLine> lines;
  void progress(const ProgressLine& l) override { lines.push_back(l); }
  void message(const std::string&) override {}
};
}  // namespace

// stop.consecutive_checks: the criteria must hold at that many successive checks (the hybrid switch
// uses it). Same trajectory as the one-check stop, so it stops at least 19 checks later, and the last
// 20 checks are all below the target.
TEST(ExplicitDriver, ConsecutiveChecksHoldTheCriteria) {
  const Packing p = small_block(1);
  const Material m = Material::preset("acrylic");
  ExplicitOptions o = quiet();
  const ExplicitResult once = relax_explicit(p, m, o);
  ASSERT_TRUE(once.summary.converged) << once.summary.message;
  o.stop.consecutive_checks = 20;
  o.progress_every_checks = 1;
  RatioRecorder rec;
  const ExplicitResult held = relax_explicit(p, m, o, &rec);
  ASSERT_TRUE(held.summary.converged) << held.summary.message;
  EXPECT_GE(held.summary.steps, once.summary.steps + 19 * o.stop.check_every);
  EXPECT_LE(held.summary.residual.max_force_ratio, o.stop.max_force_ratio);
  // The recorder sees every check but the last (the stop is taken before the progress line).
  ASSERT_GE(rec.checks.size(), 19u);
  for (std::size_t k = rec.checks.size() - 19; k < rec.checks.size(); ++k)
    EXPECT_LE(rec.checks[k].second, o.stop.max_force_ratio) << "check at step " << rec.checks[k].first;
  o.stop.consecutive_checks = 0;
  EXPECT_THROW(relax_explicit(p, m, o), InputError);
}

// Progress lines name the criteria still unmet and estimate the remaining time (the shared log-linear
// fit, model/progress_rate.hpp): checked line by line against the ratios they carry.
TEST(ExplicitDriver, ProgressLinesNameTheUnmetCriteriaAndEstimateTheRemainingTime) {
  LineRecorder rec;
  ExplicitOptions o = quiet();
  o.stop.consecutive_checks = 20;
  o.progress_every_checks = 1;
  const ExplicitResult r = relax_explicit(small_block(1), Material::preset("acrylic"), o, &rec);
  ASSERT_TRUE(r.summary.converged) << r.summary.message;
  ASSERT_GE(rec.lines.size(), 20u);
  const double tol = o.stop.max_force_ratio;
  int estimated = 0;
  for (std::size_t k = 0; k < rec.lines.size(); ++k) {
    const ProgressLine& l = rec.lines[k];
    const auto names = [&](const char* w) { return (" " + l.unmet + " ").find(std::string(" ") + w + " ") != std::string::npos; };
    EXPECT_EQ(names("force"), l.max_force_ratio > tol) << "step " << l.step << ": " << l.unmet;
    EXPECT_EQ(names("torque"), l.max_torque_ratio > tol) << "step " << l.step << ": " << l.unmet;
    EXPECT_EQ(names("E_kin"), l.kinetic_energy_ratio > o.stop.kinetic_energy_ratio) << "step " << l.step;
    EXPECT_EQ(names("hold"), l.at_target) << "step " << l.step << ": " << l.unmet;
    if (l.at_target) {
      EXPECT_EQ(l.unmet, "hold");
    }
    EXPECT_FALSE(l.unmet.empty());
    // The sphere that holds a force or torque criterion is the one with the line's max ratio.
    EXPECT_EQ(l.has_worst, names("force") || names("torque")) << "step " << l.step;
    if (l.has_worst) {
      EXPECT_NEAR(std::max(l.worst.force_ratio, l.worst.torque_ratio), std::max(l.max_force_ratio, l.max_torque_ratio),
                  1e-9 * std::max(l.max_force_ratio, l.max_torque_ratio))
          << "step " << l.step;
    }
    if (k > 0) {
      EXPECT_GT(l.steps_per_second, 0) << "step " << l.step;
    }
    estimated += !l.at_target && l.eta_seconds >= 0;
  }
  // The last 19 lines (the stop is taken before a 20th) are the hold.
  for (std::size_t k = rec.lines.size() - 19; k < rec.lines.size(); ++k) EXPECT_EQ(rec.lines[k].unmet, "hold");
  EXPECT_GT(estimated, 0) << "no remaining-time estimate on the way to equilibrium";
}

// A creeper through the driver: a non-rotating sphere on a big fixed sphere, gravity tilted to
// tan θ = 1.5 μ, slides at its dashpot terminal speed (DemPhysics.SphereSlidingAtItsDashpotTerminal-
// Speed... checks the physics). The run cannot converge in the static law; its progress lines name
// the sphere with its sliding contact while it runs, and the step-limit message says what balances it.
namespace {
constexpr double kCreepMu = 0.28;
Packing creeper_packing() {
  const double R = kD / 2, big = 200 * R;
  Packing p;
  p.centres = {Vec3(0, 0, R + big - 1e-7), Vec3(0, 0, 0)};
  p.radii = {R, big};
  p.ids = {7, 8};
  p.mobility = {Mobility::Mobile, Mobility::Fixed};
  p.nominal_diameter = kD;
  return p;
}
Material creeper_material() {
  Material m = Material::preset("acrylic");
  m.friction = kCreepMu;
  return m;
}
ExplicitOptions creeper_options() {
  const double g = 9.81, th = std::atan(1.5 * kCreepMu);
  ExplicitOptions o = quiet();
  o.integrator.gravity = g * Vec3(std::sin(th), 0, -std::cos(th));
  o.integrator.rotations = dem::RotationMode::Frozen;
  o.integrator.radii = dem::RadiusPolicy::Measured;
  o.integrator.skin = 0.2;
  o.stop.stall_steps = 0;
  return o;
}
}  // namespace

TEST(ExplicitDriver, CreeperIsNamedWhileRunningAndAtTheLimit) {
  const Packing p = creeper_packing();
  const Material m = creeper_material();
  ExplicitOptions o = creeper_options();
  o.progress_every_checks = 1;
  o.stop.max_steps = 20000;
  LineRecorder rec;
  const ExplicitResult r = relax_explicit(p, m, o, &rec);
  EXPECT_FALSE(r.summary.converged);
  EXPECT_EQ(r.summary.stop_reason, StopReason::StepLimit);
  const std::string& msg = r.summary.message;
  EXPECT_NE(msg.find("worst sphere id 7"), std::string::npos) << msg;
  EXPECT_NE(msg.find("1 contacts (1 sliding)"), std::string::npos) << msg;
  EXPECT_NE(msg.find("--mode hybrid"), std::string::npos) << msg;
  ASSERT_FALSE(rec.lines.empty());
  const ProgressLine& l = rec.lines.back();
  ASSERT_TRUE(l.has_worst);
  EXPECT_EQ(l.worst.id, 7);
  EXPECT_EQ(l.worst.sliding, 1);
  EXPECT_NE(l.unmet.find("force"), std::string::npos) << l.unmet;
  EXPECT_NEAR(l.worst_speed_d_per_s, l.worst.speed / kD, 1e-12 * l.worst_speed_d_per_s);
  EXPECT_GT(l.worst_speed_d_per_s, 0);
  std::printf("%s\n", msg.c_str());
}

// progress_every_checks = N calls the sink at every N-th check of the run, whatever the wall time
// (the wall-time interval is set so long that it never falls due), and never at the check that
// ends the run: 30 checks to the step limit, the 30th stops it, lines at checks 3, 6, …, 27. The
// option is recorded in the summary; a negative one is refused.
TEST(ExplicitDriver, ProgressEveryChecksCallsTheSinkAtEveryNthCheck) {
  const Packing p = creeper_packing();
  const Material m = creeper_material();
  ExplicitOptions o = creeper_options();
  o.progress_every_seconds = 1e9;
  o.progress_every_checks = 3;
  o.stop.max_steps = 30 * o.stop.check_every;
  LineRecorder rec;
  const ExplicitResult r = relax_explicit(p, m, o, &rec);
  ASSERT_EQ(r.summary.stop_reason, StopReason::StepLimit) << r.summary.message;
  ASSERT_EQ(rec.lines.size(), 9u);
  for (std::size_t k = 0; k < rec.lines.size(); ++k)
    EXPECT_EQ(rec.lines[k].step, static_cast<std::int64_t>(3 * (k + 1)) * o.stop.check_every) << "line " << k;
  EXPECT_EQ(r.summary.to_json()["progress"]["every_checks"], 3);
  EXPECT_EQ(r.summary.to_json()["progress"]["every_seconds"], 1e9);
  // Off (0) with the long wall-time interval: no line at all.
  o.progress_every_checks = 0;
  LineRecorder none;
  relax_explicit(p, m, o, &none);
  EXPECT_TRUE(none.lines.empty());
  o.progress_every_checks = -1;
  EXPECT_THROW(relax_explicit(p, m, o, &rec), InputError);
}

// The stall stop on the same creeper: it never balances, so after the start-up (the contact loads
// and the sphere accelerates to its terminal speed; the worst criterion there is E_kin/E_el) the worst
// criterion stops falling and the run ends "stalled" exactly stall_steps after its best check. A run
// cut at its step limit after that best check and resumed from its checkpoint keeps the window: it
// stalls at the same step, not stall_steps after the resume.
TEST(ExplicitDriver, CreeperStallsAndTheStallWindowSurvivesAResume) {
  const Packing p = creeper_packing();
  const Material m = creeper_material();
  ExplicitOptions o = creeper_options();
  o.stop.stall_steps = 3000;
  const ExplicitResult r = relax_explicit(p, m, o);
  EXPECT_FALSE(r.summary.converged);
  ASSERT_EQ(r.summary.stop_reason, StopReason::Stalled) << r.summary.message;
  EXPECT_STREQ(to_string(r.summary.stop_reason), "stalled");
  const std::string& msg = r.summary.message;
  const auto at = msg.find(" at step ");
  ASSERT_NE(at, std::string::npos) << msg;
  const std::int64_t best_step = std::stoll(msg.substr(at + 9));
  EXPECT_EQ(r.summary.steps, best_step + 3000) << msg;
  EXPECT_GT(best_step, 0);
  EXPECT_NE(msg.find("has not fallen by 10 % in 3000 steps (best"), std::string::npos) << msg;
  EXPECT_NE(r.summary.message.find("worst sphere id 7"), std::string::npos) << r.summary.message;
  EXPECT_EQ(r.summary.to_json()["stop_reason"], "stalled");

  const auto dir = packrelax::testing::scratch_dir("explicit_stall_resume");
  ExplicitOptions cut = o;
  cut.stop.max_steps = best_step + 1000;  // after the best check, before the stall
  cut.checkpoint_path = dir / "checkpoint.bin";
  const ExplicitResult part = relax_explicit(p, m, cut);
  ASSERT_EQ(part.summary.stop_reason, StopReason::StepLimit);
  ExplicitOptions cont = o;
  cont.resume_from = cut.checkpoint_path;
  const ExplicitResult rest = relax_explicit(p, m, cont);
  EXPECT_EQ(rest.summary.stop_reason, StopReason::Stalled);
  EXPECT_EQ(rest.summary.steps, r.summary.steps);
  EXPECT_EQ(rest.state.positions, r.state.positions);

  // Off (0), the same run goes on to its step limit; bad values are refused.
  ExplicitOptions off = o;
  off.stop.stall_steps = 0;
  off.stop.max_steps = 6000;
  EXPECT_EQ(relax_explicit(p, m, off).summary.stop_reason, StopReason::StepLimit);
  ExplicitOptions bad = o;
  bad.stop.stall_steps = -1;
  EXPECT_THROW(relax_explicit(p, m, bad), InputError);
  bad = o;
  bad.stop.stall_improvement = 1.0;
  EXPECT_THROW(relax_explicit(p, m, bad), InputError);
}

// A checkpoint of the previous format (01: no stall window, a shorter trace row) is refused by name.
TEST(ExplicitDriver, CheckpointOfAnOlderFormatIsRefusedClearly) {
  const auto dir = packrelax::testing::scratch_dir("explicit_old_checkpoint");
  const auto path = dir / "old.bin";
  {
    std::ofstream f(path, std::ios::binary);
    f << "PRXREL01" << std::string(256, '\0');
  }
  ExplicitOptions o = quiet();
  o.resume_from = path;
  try {
    relax_explicit(small_block(1), Material::preset("acrylic"), o);
    FAIL() << "an old checkpoint was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("older packrelax (format 01"), std::string::npos) << e.what();
  }
}

TEST(ExplicitDriver, StepLimitIsNeverConverged) {
  const Packing p = small_block(2);
  ExplicitOptions o = quiet();
  o.stop.max_steps = 300;
  const ExplicitResult r = relax_explicit(p, Material::preset("acrylic"), o);
  EXPECT_FALSE(r.summary.converged);
  EXPECT_EQ(r.summary.stop_reason, StopReason::StepLimit);
  EXPECT_EQ(r.summary.steps, 300);
  o.stop.max_steps = 1'000'000;
  o.stop.max_simulated_time = 50 * r.summary.dt;
  const ExplicitResult t = relax_explicit(p, Material::preset("acrylic"), o);
  EXPECT_FALSE(t.summary.converged);
  EXPECT_EQ(t.summary.stop_reason, StopReason::TimeLimit);
}

TEST(ExplicitDriver, DivergenceIsDetected) {
  // A time step far beyond the stability limit of the stiffest contact (masses scaled down 1e4
  // times; a dt above the Rayleigh time itself is refused up front): the state blows up.
  const Packing p = small_block(3);
  ExplicitOptions o = quiet();
  o.integrator.mass_scaling = 1e-4;
  o.integrator.damping = contact::DampingOptions::none();
  o.stop.max_steps = 100000;
  const ExplicitResult r = relax_explicit(p, Material::preset("acrylic"), o);
  EXPECT_FALSE(r.summary.converged);
  EXPECT_EQ(r.summary.stop_reason, StopReason::Diverged) << r.summary.message;
  EXPECT_EQ(r.summary.events.diverged, 1);
}

TEST(ExplicitDriver, InvalidOptionsAreRejected) {
  const Packing p = small_block(4);
  ExplicitOptions o = quiet();
  o.stop.max_force_ratio = -1;
  EXPECT_THROW(relax_explicit(p, Material::preset("acrylic"), o), InputError);
  o = quiet();
  o.integrator.skin = 0;
  EXPECT_THROW(relax_explicit(p, Material::preset("acrylic"), o), InputError);
  o = quiet();
  o.resume_from = "/nonexistent/checkpoint.bin";
  EXPECT_THROW(relax_explicit(p, Material::preset("acrylic"), o), InputError);
}

namespace {
// Raises SIGINT once the run has passed a given step (as a user pressing Ctrl-C would).
struct InterruptAt : ProgressSink {
  std::int64_t at;
  explicit InterruptAt(std::int64_t s) : at(s) {}
  void progress(const ProgressLine& l) override {
    if (l.step >= at) std::raise(SIGINT);
  }
  void message(const std::string&) override {}
};
}  // namespace

TEST(ExplicitDriver, InterruptCheckpointAndResumeEqualTheUninterruptedRun) {
  const Packing p = small_block(5);
  const Material m = Material::preset("acrylic");
  const auto dir = packrelax::testing::scratch_dir("explicit_resume");
  ExplicitOptions o = quiet();
  const ExplicitResult ref = relax_explicit(p, m, o);
  ASSERT_TRUE(ref.summary.converged);
  ASSERT_GT(ref.summary.steps, 2000);

  ExplicitOptions first = o;
  first.handle_signals = true;
  first.checkpoint_path = dir / "checkpoint.bin";
  first.progress_every_checks = 1;  // a progress call after every check
  InterruptAt sink(ref.summary.steps / 2);
  const ExplicitResult part = relax_explicit(p, m, first, &sink);
  EXPECT_EQ(part.summary.stop_reason, StopReason::Interrupted);
  EXPECT_FALSE(part.summary.converged);
  EXPECT_EQ(part.summary.events.interrupts, 1);
  EXPECT_LT(part.summary.steps, ref.summary.steps);
  ASSERT_TRUE(std::filesystem::exists(first.checkpoint_path));
  EXPECT_EQ(packrelax::relax::interrupt_flag().load(), SIGINT);

  ExplicitOptions second = o;
  second.resume_from = first.checkpoint_path;
  const ExplicitResult rest = relax_explicit(p, m, second);
  EXPECT_EQ(rest.summary.resumed_from_step, part.summary.steps);
  EXPECT_TRUE(rest.summary.converged);
  EXPECT_EQ(rest.summary.steps, ref.summary.steps);
  for (std::size_t i = 0; i < p.size(); ++i) {
    EXPECT_EQ(rest.state.positions[i], ref.state.positions[i]);
    EXPECT_EQ(rest.state.net_force[i], ref.state.net_force[i]);
  }
  EXPECT_EQ(rest.summary.events.contacts_made, ref.summary.events.contacts_made);
  EXPECT_EQ(rest.traces.size(), ref.traces.size());
  // Periodic checkpoints by step count also resume bit-for-bit.
  ExplicitOptions periodic = o;
  periodic.checkpoint_path = dir / "periodic.bin";
  periodic.checkpoint_every_steps = 1000;
  periodic.stop.max_steps = 1500;
  const ExplicitResult cut = relax_explicit(p, m, periodic);
  EXPECT_GE(cut.summary.events.checkpoints, 2);
  ExplicitOptions cont = o;
  cont.resume_from = periodic.checkpoint_path;  // the final checkpoint, at step 1500
  const ExplicitResult done = relax_explicit(p, m, cont);
  EXPECT_EQ(done.state.positions, ref.state.positions);
}

TEST(ExplicitDriver, RunDirectoryHasTheRequiredFiles) {
  const Packing p = small_block(6);
  const ExplicitResult r = relax_explicit(p, Material::preset("acrylic"), quiet());
  const auto dir = packrelax::testing::scratch_dir("explicit_run");
  write_explicit_run(dir, r);
  for (const char* f : {"summary.json", "spheres.csv", "contacts.csv", "traces.csv", "state.vtp"})
    EXPECT_TRUE(std::filesystem::exists(dir / f)) << f;
  std::ifstream js(dir / "summary.json");
  const nlohmann::json j = nlohmann::json::parse(js);
  for (const char* k : {"route", "converged", "stop_reason", "steps", "simulated_time_s", "dt_s", "dt_over_rayleigh",
                        "residual", "n_mobile", "n_fixed", "n_contacts", "z_mean", "sliding_fraction", "material",
                        "damping", "events"})
    EXPECT_TRUE(j.contains(k)) << k;
  EXPECT_EQ(j["route"], "explicit");
  EXPECT_EQ(j["converged"].get<bool>(), r.summary.converged);
  EXPECT_TRUE(j["residual"].contains("max_force_ratio"));
  EXPECT_TRUE(j["residual"].contains("mean_force_ratio"));
  std::ifstream tr(dir / "traces.csv");
  std::string header;
  std::getline(tr, header);
  EXPECT_NE(header.find("barycentre_height_d"), std::string::npos);
  std::size_t rows = 0;
  for (std::string l; std::getline(tr, l);) ++rows;
  EXPECT_EQ(rows, r.traces.size());
}

// A sphere squeezed between two fixed spheres along x, without gravity, spinning about x: the axis
// passes through both contact points, so no contact slides or dissipates (the law has no twisting
// resistance) while every force criterion holds. The law alone keeps the spin for ever; the
// settling drag (StopCriteria::settle_drag_steps) removes it and the run ends in equilibrium, with
// the forces of the squeeze unchanged.
TEST(ExplicitDriver, SettlingDragStopsASpinTheContactsCannotDissipate) {
  const Material m = Material::preset("acrylic");
  Packing p;
  const double a = kD * (1 - 1e-4);  // overlap 1e-4 d on each side
  p.ids = {1, 2, 3};
  p.centres = {Vec3(-a, 0, 0), Vec3(0, 0, 0), Vec3(a, 0, 0)};
  p.mobility = {Mobility::Fixed, Mobility::Mobile, Mobility::Fixed};
  p.nominal_diameter = kD;
  const double spin = 100.0;  // rad/s about x
  const auto start = packrelax::testing::scratch_dir("settling") / "spinning.bin";
  {
    dem::IntegratorOptions io;
    io.gravity = Vec3::Zero();
    dem::DemSystem sys(p, m, io);
    sys.set_spin(1, Vec3(spin, 0, 0));
    DriverState ds;
    ds.e_avail = sys.elastic_energy() + sys.kinetic_energy();
    save_checkpoint(start, sys, ds);
  }
  for (const double settle : {0.0, 500.0}) {
    ExplicitOptions o = quiet();
    o.integrator.gravity = Vec3::Zero();
    o.stop.max_steps = 100'000;
    o.stop.settle_drag_steps = settle;
    o.stop.settle_after_steps = 0;
    o.resume_from = start;
    o.progress_every_checks = 100;
    LineRecorder rec;
    const ExplicitResult r = relax_explicit(p, m, o, &rec);
    if (settle == 0) {
      EXPECT_EQ(r.summary.stop_reason, StopReason::StepLimit) << r.summary.message;
      EXPECT_GT(r.summary.kinetic_energy_ratio, 1e6 * o.stop.kinetic_energy_ratio);  // the spin is all there
      EXPECT_EQ(r.summary.events.settling_on, 0);
      // Only E_kin/E_el is unmet, and the progress lines name the sphere that holds it: the spinner,
      // on its two contacts, with all of the kinetic energy, all of it rotational.
      ASSERT_FALSE(rec.lines.empty());
      for (const ProgressLine& l : rec.lines) {
        EXPECT_EQ(l.unmet, "E_kin");
        ASSERT_TRUE(l.has_kinetic) << "step " << l.step;
        EXPECT_FALSE(l.has_worst);
        EXPECT_EQ(l.kinetic_id, 2);
        EXPECT_EQ(l.kinetic_contacts, 2);
        EXPECT_DOUBLE_EQ(l.kinetic_share, 1.0);
        EXPECT_GT(l.kinetic_rotational, 1 - 1e-9);
      }
    } else {
      EXPECT_EQ(r.summary.stop_reason, StopReason::Equilibrium) << r.summary.message;
      EXPECT_EQ(r.summary.events.settling_on, 1);
      EXPECT_EQ(r.summary.events.first_settling_step, 0);  // balanced from the start: on at once
      EXPECT_LT(r.summary.steps, 20'000);  // E_kin falls as exp(-2 steps / 500)
    }
    const auto balance = packrelax::testing::expect_balanced(r.state, 1e-4);
    EXPECT_EQ(r.summary.n_contacts, 2);
  }
  // With the default patience the drag waits until the bed has been balanced for settle_after_steps.
  ExplicitOptions patient = quiet();
  patient.integrator.gravity = Vec3::Zero();
  patient.stop.max_steps = 100'000;
  patient.resume_from = start;
  const ExplicitResult late = relax_explicit(p, m, patient);
  EXPECT_EQ(late.summary.stop_reason, StopReason::Equilibrium) << late.summary.message;
  EXPECT_EQ(late.summary.events.first_settling_step, patient.stop.settle_after_steps);
  ExplicitOptions bad = quiet();
  bad.stop.settle_after_steps = -1;
  EXPECT_THROW(bad.validate(), InputError);
  bad.stop.settle_after_steps = 0;
  for (const double v : {-1.0, 0.25, std::nan("")}) {
    bad.stop.settle_drag_steps = v;
    EXPECT_THROW(bad.validate(), InputError) << v;
  }
}
