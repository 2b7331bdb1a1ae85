#include "relax/hybrid/hybrid.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

namespace packrelax::relax {

void HybridOptions::validate() const {
  if (!(std::isfinite(switch_ratio) && switch_ratio > 0)) throw InputError("hybrid: switch ratio must be > 0");
  if (switch_hold_checks < 1) throw InputError("hybrid: switch_hold_checks must be >= 1");
  if (!(std::isfinite(max_wall_seconds) && max_wall_seconds >= 0)) throw InputError("hybrid: max_wall_seconds must be >= 0");
  if (!(patch_fraction >= 0 && patch_fraction < 1)) throw InputError("hybrid: patch_fraction must lie in [0, 1)");
  if (polish_krylov_iterations < 0) throw InputError("hybrid: polish_krylov_iterations must be >= 0");
  if (!(std::isfinite(max_ratio_growth) && (max_ratio_growth == 0 || max_ratio_growth > 1)))
    throw InputError("hybrid: max_ratio_growth must be 0 (off) or > 1");
  dem.validate();
  implicit.validate();
}

const char* to_string(HybridFinalState s) {
  switch (s) {
    case HybridFinalState::Implicit: return "implicit";
    case HybridFinalState::Dem: return "dem_transient";
  }
  return "?";
}

nlohmann::json HybridResult::summary_json() const {
  // The top-level fields describe the state that was written: the DEM's when the implicit stage
  // was discarded (its own summary then sits under "implicit_attempt").
  const bool dem_state = dem_failed || final_state == HybridFinalState::Dem;
  nlohmann::json j = dem_state ? dem.summary.to_json() : implicit.summary_json();
  if (!dem_failed && final_state == HybridFinalState::Dem) j["implicit_attempt"] = implicit.summary_json();
  j["route"] = "hybrid";
  j["converged"] = converged;
  j["message"] = message;
  j["final_state"] = dem_failed ? "dem_transient" : to_string(final_state);
  j["dem_transient"] = dem.summary.to_json();
  return j;
}

HybridResult relax_hybrid(const Packing& packing, const Material& material, const HybridOptions& options,
                          ProgressSink* sink) {
  options.validate();
  HybridResult out;
  ExplicitOptions eo = options.dem;
  eo.stop.max_force_ratio = options.switch_ratio;
  eo.stop.mean_force_ratio = std::max(eo.stop.mean_force_ratio, 0.1 * options.switch_ratio);
  eo.stop.kinetic_energy_ratio = 1e300;  // what kinetic energy is left, the implicit stage removes
  eo.stop.consecutive_checks = options.switch_hold_checks;
  // The DEM's own forces (dashpots included): spheres still creeping at the switch are what the
  // implicit stage balances in the static law; with the static law's forces the DEM would run much
  // longer before the switch on large beds.
  eo.stop.forces = dem::ResidualForces::Dynamic;
  const auto t0 = std::chrono::steady_clock::now();
  out.dem = relax_explicit(packing, material, eo, sink);
  const StopReason why = out.dem.summary.stop_reason;
  if (why == StopReason::Diverged || why == StopReason::Interrupted) {
    out.dem_failed = true;
    out.message = "hybrid: the DEM transient ended before the switch: " + out.dem.summary.message;
    return out;
  }
  Packing after = packing;
  after.centres = out.dem.state.positions;
  implicit::TangentialHistory carry;
  for (const auto& h : out.dem.histories) carry.springs[{std::min(h.i, h.j), std::max(h.i, h.j)}] = h.spring;
  implicit::ImplicitOptions io = options.implicit;
  io.patches.fraction = options.patch_fraction;
  io.polish.krylov_iterations = options.polish_krylov_iterations;
  io.max_ratio_growth = options.max_ratio_growth;
  if (options.max_wall_seconds > 0) {
    const double left = options.max_wall_seconds -
                        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const double cap = std::max(left, 1e-3);  // > 0: 0 would mean "no limit"
    io.max_wall_seconds = io.max_wall_seconds > 0 ? std::min(io.max_wall_seconds, cap) : cap;
  }
  out.implicit = implicit::relax_implicit(after, material, io, &carry);
  out.implicit.state.initial_positions = out.dem.state.initial_positions;
  out.implicit.state.route = "hybrid";
  out.converged = out.implicit.summary.converged;
  out.implicit_end_force_ratio = out.implicit.summary.max_force_ratio;
  const double dem_ratio = out.dem.summary.residual.max_force_ratio;
  char buf[160];
  std::snprintf(buf, sizeof buf, "hybrid: DEM %lld steps to force ratio %.3e, then implicit ",
                static_cast<long long>(out.dem.summary.steps), dem_ratio);
  out.message = buf + std::string(implicit::to_string(out.implicit.summary.stop_reason)) + ": " + out.implicit.summary.message;
  if (!out.converged && !(out.implicit_end_force_ratio <= dem_ratio)) {
    out.final_state = HybridFinalState::Dem;
    out.implicit.state = out.dem.state;
    out.implicit.state.route = "hybrid";
    std::snprintf(buf, sizeof buf, "; it ended at force ratio %.3e, above the DEM's %.3e: the DEM's state is returned",
                  out.implicit_end_force_ratio, dem_ratio);
    out.message += buf;
  }
  return out;
}

}  // namespace packrelax::relax
