#include "relax/implicit/dem_settle.hpp"

#include <algorithm>
#include <cstdio>
#include <iterator>
#include <ostream>

#include "explicit/dem.hpp"

namespace packrelax::implicit::detail {

const char* to_string(DemSettleEnd e) {
  switch (e) {
    case DemSettleEnd::Balanced: return "balanced";
    case DemSettleEnd::Stalled: return "stalled";
    case DemSettleEnd::MaxSteps: return "max_steps";
    case DemSettleEnd::Stopped: return "stopped";
    case DemSettleEnd::NoMobileSphere: return "no_mobile_sphere";
  }
  return "?";
}

namespace {

// The bed's packing at its current centres with only `mobile` free.
Packing settling_packing(const BedState& bed, const std::vector<bool>& mobile) {
  Packing p = bed.packing;
  for (std::size_t i = 0; i < bed.n; ++i) {
    p.centres[i] = bed.centres[i] + bed.centroid;
    p.mobility[i] = mobile[i] ? Mobility::Mobile : Mobility::Fixed;
  }
  return p;
}

std::vector<dem::DemSystem::HistoryRecord> springs_of(const BedState& bed, const std::vector<bool>& mobile) {
  std::vector<dem::DemSystem::HistoryRecord> out;
  for (const auto& [key, spring] : bed.history)
    if (mobile[key.first] || mobile[key.second]) out.push_back({key.first, key.second, spring, false});
  return out;
}

// A check of the pass: the worst static-law imbalance of the DEM's mobile spheres on ≥ 3 contacts, in
// units of `mean_force` (none: ratio 0).
struct Worst {
  double ratio = 0;
  dem::SphereResidual sphere;
};
// With tau > 0 it also puts the drag tau [s] on every mobile sphere on ≤ 2 contacts and takes it off
// the others, from the same list of spheres (one pass over the pairs per check).
Worst check_pass(dem::DemSystem& dem, double mean_force, double tau) {
  const double mean = dem.residuals(dem::ResidualForces::Static).mean_contact_force;
  Worst worst;
  bool found = false;
  for (const auto& w : dem.worst_spheres(dem.n_mobile())) {
    if (tau > 0) dem.set_sphere_drag_time(w.index, w.contacts <= 2 ? tau : 0.0);
    if (found || w.contacts < 3) continue;
    worst = {std::max(w.force_ratio, w.torque_ratio) * mean / mean_force, w};
    found = true;
    if (!(tau > 0)) break;
  }
  return worst;
}

// The DEM's positions and springs become the bed's (history committed, load step restarted).
void take_state(BedState& bed, const dem::DemSystem& dem, const std::vector<bool>& mobile, DemSettleOutcome& out) {
  for (std::size_t i = 0; i < bed.n; ++i) {
    if (!mobile[i]) continue;
    out.max_displacement = std::max(out.max_displacement, (dem.position(i) - dem.initial_position(i)).norm() / bed.scales.d);
    bed.centres[i] = dem.position(i) - bed.centroid;
  }
  for (auto it = bed.history.begin(); it != bed.history.end();)
    it = mobile[it->first.first] || mobile[it->first.second] ? bed.history.erase(it) : std::next(it);
  for (const auto& h : dem.contact_histories()) bed.history[{h.i, h.j}] = h.spring;
  bed.restart_step_here();
}

void report(const SolveContext& ctx, const DemSettleOutcome& o, const dem::DemSystem& dem, const dem::SphereResidual& w,
            double d, const char* what) {
  if (!ctx.opt.progress) return;
  const double moved = (dem.position(w.index) - dem.initial_position(w.index)).norm() / d;
  char line[384];
  std::snprintf(line, sizeof line,
                "implicit: DEM settling of %zu spheres, step %lld: max ratio %.3e -> %.3e (%s, %.2f s); worst id %lld: %d contacts "
                "(%d sliding), %.1e d/s, moved %.1e d, with its dashpots %.1e | %.2f s\n",
                o.mobile, static_cast<long long>(o.steps), o.ratio_in, o.ratio_out, what, o.seconds, static_cast<long long>(w.id),
                w.contacts, w.sliding, w.speed / d, moved, w.dynamic_force_ratio, ctx.elapsed());
  *ctx.opt.progress << line << std::flush;
}

}  // namespace

DemSettleOutcome settle_by_dem(SolveContext& ctx, const std::vector<bool>& mobile_in, bool drag_few, double mean_force,
                               double target) {
  BedState& bed = ctx.bed;
  const SettleOptions& o = ctx.opt.settle;
  const auto t0 = Clock::now();
  DemSettleOutcome out;
  std::vector<bool> mobile(bed.n, false);
  for (std::size_t i = 0; i < bed.n; ++i) {
    mobile[i] = mobile_in[i] && !bed.inactive(i);
    out.mobile += mobile[i];
  }
  if (out.mobile == 0) return out;
  dem::IntegratorOptions io = o.integrator;
  io.gravity = ctx.opt.gravity;
  io.law.tangential_dashpot = o.tangential_dashpot;
  dem::DemSystem dem(settling_packing(bed, mobile), bed.material, io);
  dem.set_springs(springs_of(bed, mobile));
  const double tau = drag_few ? o.underconstrained_drag_steps * dem.dt() : 0.0;
  Worst worst = check_pass(dem, mean_force, tau);
  out.ratio_in = out.ratio_out = worst.ratio;
  const std::int64_t check = o.check_every;
  int held = 0, flat = 0;
  double best = out.ratio_in, last_report = 0;
  out.end = DemSettleEnd::MaxSteps;
  while (out.steps < o.max_steps) {
    if (ctx.out_of_time()) {
      out.end = DemSettleEnd::Stopped;
      break;
    }
    dem.step(check);
    out.steps += check;
    worst = check_pass(dem, mean_force, tau);
    out.ratio_out = worst.ratio;
    held = out.ratio_out <= target ? held + 1 : 0;
    if (held >= o.hold_checks) {
      out.end = DemSettleEnd::Balanced;
      break;
    }
    if (out.ratio_out < 0.9 * best) {
      best = out.ratio_out;
      flat = 0;
    } else {
      ++flat;
    }
    if (flat >= o.stall_checks || (drag_few && best < o.handover_ratio && flat >= o.handover_checks)) {
      out.end = DemSettleEnd::Stalled;
      break;
    }
    out.seconds = since(t0);
    if (out.seconds - last_report >= 2.0) {
      report(ctx, out, dem, worst.sphere, bed.scales.d, "running");
      last_report = out.seconds;
    }
  }
  take_state(bed, dem, mobile, out);
  out.seconds = since(t0);
  report(ctx, out, dem, worst.sphere, bed.scales.d, to_string(out.end));
  return out;
}

}  // namespace packrelax::implicit::detail
