#pragma once
// Internal to the implicit route: what the stages of one solve share — the options, the summary they
// report into, the bed, the wall clock and the stop request.
#include <cmath>
#include <limits>
#include <optional>

#include "relax/implicit/bed.hpp"
#include "relax/implicit/options.hpp"
#include "relax/implicit/summary.hpp"

namespace packrelax::implicit::detail {

class SolveContext {
 public:
  SolveContext(const ImplicitOptions& options, ImplicitSummary& summary, BedState& bed)
      : opt(options), summary(summary), bed(bed), t_start(Clock::now()) {}

  const ImplicitOptions& opt;
  ImplicitSummary& summary;
  BedState& bed;
  const Clock::time_point t_start;
  // Why the solve must stop, once it must (sticky: a stop request is not withdrawn by the next poll).
  std::optional<StopReason> stop;
  // ImplicitOptions::max_ratio_growth × the true ratio at the start (infinite when off): no stage
  // may leave the bed above it.
  double ceiling = std::numeric_limits<double>::infinity();
  bool has_ceiling() const { return std::isfinite(ceiling); }
  bool above_ceiling(double ratio) const { return !(ratio <= ceiling); }
  // The bed before a stage that the ceiling may undo (empty when there is no ceiling).
  BedSnapshot snapshot_for_ceiling() const { return has_ceiling() ? bed.snapshot() : BedSnapshot{}; }
  // With a ceiling and `ratio` (the bed's after a stage) above it: back to `before`, counted in
  // summary.reverted_stages; true when undone.
  bool undo_above_ceiling(const BedSnapshot& before, double ratio) {
    if (!has_ceiling() || !above_ceiling(ratio)) return false;
    bed.restore(before);
    bed.rebuild_pairs();
    ++summary.reverted_stages;
    return true;
  }

  // Polls the stop request and the wall-time limit (in that order; neither once a stop is due).
  bool out_of_time() {
    if (!stop && opt.stop_requested && opt.stop_requested()) stop = StopReason::Interrupted;
    if (!stop && opt.max_wall_seconds > 0 && since(t_start) >= opt.max_wall_seconds) stop = StopReason::WallTimeLimit;
    return stop.has_value();
  }
  bool interrupted() const { return stop == StopReason::Interrupted; }
  double elapsed() const { return since(t_start); }

  // A reference of residual_history (a pseudo-transient step or an outer iteration).
  void record_reference(double ratio) { summary.residual_history.push_back({ratio, elapsed()}); }

  // The fields of a progress report common to the pseudo-transient steps and the outer iterations.
  ImplicitProgress progress_at(const ForceEvaluation& f) const {
    ImplicitProgress pr;
    pr.newton_iterations = summary.newton_iterations;
    pr.max_force_ratio = f.max_force_ratio;
    pr.max_torque_ratio = f.max_torque_ratio;
    pr.mean_force_ratio = f.mean_force_ratio;
    pr.target_force_ratio = opt.target_force_ratio;
    pr.n_contacts = f.contacts.size();
    pr.n_frozen = bed.frozen_count();
    pr.elapsed_seconds = elapsed();
    return pr;
  }
};

}  // namespace packrelax::implicit::detail
