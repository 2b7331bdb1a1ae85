#include "relax/hybrid/hybrid.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <system_error>

#include <unistd.h>

namespace packrelax::relax {

void HybridOptions::validate() const {
  if (!(std::isfinite(switch_ratio) && switch_ratio > 0)) throw InputError("hybrid: switch ratio must be > 0");
  if (switch_hold_checks < 1) throw InputError("hybrid: switch_hold_checks must be >= 1");
  if (!(std::isfinite(max_wall_seconds) && max_wall_seconds >= 0)) throw InputError("hybrid: max_wall_seconds must be >= 0");
  if (!(patch_fraction >= 0 && patch_fraction < 1)) throw InputError("hybrid: patch_fraction must lie in [0, 1)");
  if (polish_krylov_iterations < 0) throw InputError("hybrid: polish_krylov_iterations must be >= 0");
  if (!(std::isfinite(max_ratio_growth) && (max_ratio_growth == 0 || max_ratio_growth > 1)))
    throw InputError("hybrid: max_ratio_growth must be 0 (off) or > 1");
  if (!(std::isfinite(implicit_budget) && implicit_budget >= 0)) throw InputError("hybrid: implicit_budget must be >= 0");
  if (!(std::isfinite(implicit_budget_floor_seconds) && implicit_budget_floor_seconds >= 0))
    throw InputError("hybrid: implicit_budget_floor_seconds must be >= 0");
  dem.validate();
  implicit.validate();
}

const char* to_string(HybridFinalState s) {
  switch (s) {
    case HybridFinalState::Implicit: return "implicit";
    case HybridFinalState::Dem: return "dem_transient";
    case HybridFinalState::DemFinished: return "dem_finished";
  }
  return "?";
}

nlohmann::json HybridResult::summary_json() const {
  // The top-level fields describe the state that was written: the DEM's when the implicit stage
  // was discarded (its own summary then sits under "implicit_attempt").
  const bool dem_state = dem_failed || final_state != HybridFinalState::Implicit;
  nlohmann::json j = dem_state ? dem.summary.to_json() : implicit.summary_json();
  if (!dem_failed && final_state != HybridFinalState::Implicit) j["implicit_attempt"] = implicit.summary_json();
  j["route"] = "hybrid";
  j["converged"] = converged;
  j["message"] = message;
  j["final_state"] = dem_failed ? "dem_transient" : to_string(final_state);
  j["dem_transient"] = dem_switch.to_json();
  if (final_state == HybridFinalState::DemFinished) j["dem_finished"] = dem.summary.to_json();
  j["implicit_budget"] = {{"seconds", implicit_budget_seconds}, {"spent", implicit_budget_spent}};
  return j;
}

namespace {

// An implicit stage that does not converge is kept only when it has at least halved the DEM's
// static-law ratio (the polish's own test of progress) and is within the explicit route's own
// tolerance; otherwise the DEM's path, run on to that tolerance, is the result.
constexpr double kKeptImplicitGain = 0.5;

// A checkpoint file for the DEM's switch state: the run's own (the CLI's run directory), or, when
// the caller gave none and the DEM may run on, a temporary one, removed with this object.
class SwitchCheckpoint {
 public:
  SwitchCheckpoint(const std::filesystem::path& given, bool needed) : path_(given) {
    if (!path_.empty() || !needed) return;
    static std::atomic<unsigned> counter{0};
    path_ = std::filesystem::temp_directory_path() /
            ("packrelax_hybrid_" + std::to_string(::getpid()) + "_" + std::to_string(counter++) + ".bin");
    temporary_ = true;
  }
  ~SwitchCheckpoint() {
    std::error_code ec;
    if (temporary_) std::filesystem::remove(path_, ec);
  }
  SwitchCheckpoint(const SwitchCheckpoint&) = delete;
  SwitchCheckpoint& operator=(const SwitchCheckpoint&) = delete;
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
  bool temporary_ = false;
};

// Step 1: the DEM until its ratio, in its own forces, holds below the switch.
ExplicitResult dem_to_switch(const Packing& packing, const Material& material, const HybridOptions& options,
                             const std::filesystem::path& checkpoint, ProgressSink* sink) {
  ExplicitOptions eo = options.dem;
  eo.stop.max_force_ratio = options.switch_ratio;
  eo.stop.mean_force_ratio = std::max(eo.stop.mean_force_ratio, 0.1 * options.switch_ratio);
  eo.stop.kinetic_energy_ratio = 1e300;  // what kinetic energy is left, the implicit stage removes
  eo.stop.consecutive_checks = options.switch_hold_checks;
  // The DEM's own forces (dashpots included): spheres still creeping at the switch are what the
  // implicit stage balances in the static law; with the static law's forces the DEM would run much
  // longer before the switch on large beds.
  eo.stop.forces = dem::ResidualForces::Dynamic;
  eo.checkpoint_path = checkpoint;  // written at the end: the state step 3 resumes from
  return relax_explicit(packing, material, eo, sink);
}

// The implicit stage's wall-time budget (HybridOptions::implicit_budget), 0 when there is none.
double implicit_budget_seconds(const HybridOptions& options, const ExplicitResult& dem) {
  if (!(options.implicit_budget > 0)) return 0.0;
  return std::max(options.implicit_budget * dem.summary.wall_seconds, options.implicit_budget_floor_seconds);
}

// The implicit stage's wall-time limit (0: none): the least of its own (implicit.max_wall_seconds),
// what the route's max_wall_seconds leaves after the DEM, and the budget; `budget` says whether the
// budget is the one that binds.
struct ImplicitWallLimit {
  double seconds = 0;
  bool budget = false;
};
ImplicitWallLimit implicit_wall_limit(const HybridOptions& options, double budget,
                                      std::chrono::steady_clock::time_point t0) {
  ImplicitWallLimit limit{options.implicit.max_wall_seconds, false};
  if (options.max_wall_seconds > 0) {
    const double left = options.max_wall_seconds -
                        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const double cap = std::max(left, 1e-3);  // > 0: 0 would mean "no limit"
    limit.seconds = limit.seconds > 0 ? std::min(limit.seconds, cap) : cap;
  }
  if (budget > 0 && (limit.seconds == 0 || budget < limit.seconds)) limit = {budget, true};
  return limit;
}

// Step 2: the implicit stage from the DEM's geometry, with its springs as the tangential history.
implicit::ImplicitResult implicit_from(const Packing& packing, const Material& material, const HybridOptions& options,
                                       const ExplicitResult& dem, double wall_limit) {
  Packing after = packing;
  after.centres = dem.state.positions;
  implicit::TangentialHistory carry;
  for (const auto& h : dem.histories) carry.springs[{std::min(h.i, h.j), std::max(h.i, h.j)}] = h.spring;
  implicit::ImplicitOptions io = options.implicit;
  io.patches.fraction = options.patch_fraction;
  io.polish.krylov_iterations = options.polish_krylov_iterations;
  io.max_ratio_growth = options.max_ratio_growth;
  io.transient.restarts = options.transient_restarts;
  io.settle.integrator = options.dem.integrator;  // the settling passes are its DEM
  const double n_mobile = static_cast<double>(std::max<std::size_t>(packing.count_mobile(), 1));
  const double window = std::clamp(options.transient_stall_work / n_mobile, 20.0,
                                   static_cast<double>(std::max(io.transient.stall_steps, 20)));
  io.transient.stall_steps = std::min(io.transient.stall_steps, static_cast<int>(window));
  io.max_wall_seconds = wall_limit;
  implicit::ImplicitResult r = implicit::relax_implicit(after, material, io, &carry);
  r.state.initial_positions = dem.state.initial_positions;
  r.state.route = "hybrid";
  return r;
}

// Step 3 (fallback): the DEM from its switch checkpoint to the explicit route's own stop.
void finish_dem(const Packing& packing, const Material& material, const HybridOptions& options,
                const std::filesystem::path& checkpoint, ProgressSink* sink, HybridResult& out) {
  ExplicitOptions fo = options.dem;
  fo.resume_from = checkpoint;
  fo.checkpoint_path = checkpoint;
  if (sink) sink->message("the implicit stage did not balance the DEM's state: the DEM runs on to its own stop");
  out.dem = relax_explicit(packing, material, fo, sink);
  out.final_state = HybridFinalState::DemFinished;
  out.implicit.state = out.dem.state;
  out.implicit.state.route = "hybrid";
  const ExplicitSummary& f = out.dem.summary;
  char buf[200];
  std::snprintf(buf, sizeof buf, "; the DEM ran on from the switch, %lld steps in all, to its own stop: ",
                static_cast<long long>(f.steps));
  out.message += buf + f.message;
}

}  // namespace

HybridResult relax_hybrid(const Packing& packing, const Material& material, const HybridOptions& options,
                          ProgressSink* sink) {
  options.validate();
  HybridResult out;
  const auto t0 = std::chrono::steady_clock::now();
  const bool may_run_on = options.finish_with_dem && options.max_wall_seconds == 0;
  const SwitchCheckpoint checkpoint(options.dem.checkpoint_path, may_run_on);
  out.dem = dem_to_switch(packing, material, options, checkpoint.path(), sink);
  out.dem_switch = out.dem.summary;
  const StopReason why = out.dem.summary.stop_reason;
  if (why == StopReason::Diverged || why == StopReason::Interrupted) {
    out.dem_failed = true;
    out.message = "hybrid: the DEM transient ended before the switch: " + out.dem.summary.message;
    return out;
  }
  out.implicit_budget_seconds = implicit_budget_seconds(options, out.dem);
  const ImplicitWallLimit limit = implicit_wall_limit(options, out.implicit_budget_seconds, t0);
  out.implicit = implicit_from(packing, material, options, out.dem, limit.seconds);
  out.converged = out.implicit.summary.converged;
  const bool at_time_limit = out.implicit.summary.stop_reason == implicit::StopReason::WallTimeLimit;
  out.implicit_budget_spent = at_time_limit && limit.budget;
  out.implicit_end_force_ratio = out.implicit.summary.max_force_ratio;
  // The implicit stage's ratio is the static law's; so is the DEM's it is compared with (the switch
  // itself is judged in the DEM's forces, dashpots included).
  const double dem_ratio = out.dem.summary.static_residual.max_force_ratio;
  char buf[200];
  std::snprintf(buf, sizeof buf, "hybrid: DEM %lld steps to force ratio %.3e (static law %.3e), then implicit ",
                static_cast<long long>(out.dem.summary.steps), out.dem.summary.residual.max_force_ratio, dem_ratio);
  out.message = buf + std::string(implicit::to_string(out.implicit.summary.stop_reason)) + ": " + out.implicit.summary.message;
  const double keep_below = std::min(kKeptImplicitGain * dem_ratio, options.dem.stop.max_force_ratio);
  if (out.converged || out.implicit_end_force_ratio <= keep_below) return out;
  std::snprintf(buf, sizeof buf, "; it ended at force ratio %.3e, not below half the DEM's %.3e and the explicit stop's %.1e",
                out.implicit_end_force_ratio, dem_ratio, options.dem.stop.max_force_ratio);
  out.message += buf;
  // A stop request or the route's wall-time limit ends the route where it is: the DEM's run on is
  // not bounded in wall time, so it runs only without a limit. The implicit stage's own budget
  // does not: it is the stage that failed, not the route.
  if (out.implicit_budget_spent) {
    std::snprintf(buf, sizeof buf, " (its budget: %.3g s, %g x the DEM's %.3g s to the switch, at least %g s)",
                  out.implicit_budget_seconds, options.implicit_budget, out.dem.summary.wall_seconds,
                  options.implicit_budget_floor_seconds);
    out.message += buf;
  }
  const bool stopped = out.implicit.summary.stop_reason == implicit::StopReason::Interrupted ||
                       (at_time_limit && !out.implicit_budget_spent);
  if (may_run_on && !stopped) {
    finish_dem(packing, material, options, checkpoint.path(), sink, out);
    return out;
  }
  out.final_state = HybridFinalState::Dem;
  out.implicit.state = out.dem.state;
  out.implicit.state.route = "hybrid";
  out.message += ": the DEM's state is returned";
  return out;
}

}  // namespace packrelax::relax
