#pragma once
// Internal to the implicit route: one DEM settling pass (SettleOptions).
//
// Why: at a DEM's quasi-static stop a few light spheres still slide on their contacts, held back
// only by their tangential dashpots (the paper's law adds the dashpot outside the Coulomb cap), and
// creep at the dashpots' terminal speed: on the 4 d shell of the shipped sample they move at
// ~1e-2 d/s and would take millions of steps to stop. The history polish cannot balance them in
// place (its linearised step has no balanced solution there), and on large beds it does not run.
//
// What: the DEM (explicit/dem.hpp: the same contact law) from the bed's positions and springs at
// rest, with the spheres of `mobile` free and the others fixed, and the tangential dashpot of
// SettleOptions (by default none on a sliding contact, so a creeping sphere slides on to where its
// cones hold it), until the static law balances each mobile sphere to the pass's target: max(|F_i|,
// |τ_i|/R) ≤ target × ⟨|F_c|⟩ of the whole bed at the pass's start (the bed's own ratio, not the
// DEM's over its mobile spheres), at hold_checks successive checks. Their positions and springs
// then replace the bed's.
#include <cstdint>
#include <vector>

#include "relax/implicit/context.hpp"

namespace packrelax::implicit::detail {

enum class DemSettleEnd : std::uint8_t { Balanced, Stalled, MaxSteps, Stopped, NoMobileSphere };
const char* to_string(DemSettleEnd e);

struct DemSettleOutcome {
  DemSettleEnd end = DemSettleEnd::NoMobileSphere;
  std::int64_t steps = 0;
  std::size_t mobile = 0;
  double ratio_in = 0, ratio_out = 0;  // max ratio over the mobile spheres, in the bed's ⟨|F_c|⟩
  double max_displacement = 0;         // [d]
  double seconds = 0;
};

// Moves the active spheres of `mobile` by the DEM, the rest fixed; with `drag_few`, each while it is on
// ≤ 2 contacts under the drag of SettleOptions::underconstrained_drag_steps; `mean_force` is the bed's ⟨|F_c|⟩
// that the ratios are taken in, `target` the ratio the pass balances to. The bed is left at the DEM's
// last state, its springs committed, whatever the end.
DemSettleOutcome settle_by_dem(SolveContext& ctx, const std::vector<bool>& mobile, bool drag_few, double mean_force,
                               double target);

}  // namespace packrelax::implicit::detail
