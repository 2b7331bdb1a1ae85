#pragma once
// Internal to the implicit route: the result of stage 1 (the state, contacts, counts, where the
// residual sits) from the last force evaluation, and stage 2 (Ipopt) at that geometry.
#include "relax/implicit/context.hpp"

namespace packrelax::implicit::detail {

// Fills res.state, res.history and the summary's end-of-solve fields from `last`, the kernel's
// forces at the final geometry (springs already projected and capped there).
void build_stage1_result(const BedState& bed, const ForceEvaluation& last, ImplicitResult& res);

// Stage 2 at the stage-1 geometry, warm-started from the stage-1 forces, when options and outcome
// call for it; records what happened in summary.friction_stage.
void run_friction_stage(const BedState& bed, const ForceEvaluation& last, const ImplicitOptions& opt, ImplicitResult& res);

}  // namespace packrelax::implicit::detail
