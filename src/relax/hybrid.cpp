#include "relax/hybrid.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

namespace packrelax::relax {

void HybridOptions::validate() const {
  if (!(std::isfinite(switch_ratio) && switch_ratio > 0)) throw InputError("hybrid: switch ratio must be > 0");
  if (switch_hold_checks < 1) throw InputError("hybrid: switch_hold_checks must be >= 1");
  if (!(std::isfinite(max_wall_seconds) && max_wall_seconds >= 0)) throw InputError("hybrid: max_wall_seconds must be >= 0");
  dem.validate();
  implicit.validate();
}

nlohmann::json HybridResult::summary_json() const {
  nlohmann::json j = dem_failed ? dem.summary.to_json() : implicit.summary_json();
  j["route"] = "hybrid";
  j["converged"] = converged;
  j["message"] = message;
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
  char buf[160];
  std::snprintf(buf, sizeof buf, "hybrid: DEM %lld steps to force ratio %.3e, then implicit ",
                static_cast<long long>(out.dem.summary.steps), out.dem.summary.residual.max_force_ratio);
  out.message = buf + out.implicit.summary.stop_reason + ": " + out.implicit.summary.message;
  return out;
}

}  // namespace packrelax::relax
