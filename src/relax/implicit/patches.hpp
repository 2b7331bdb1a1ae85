#pragma once
// Internal to the implicit route: local patch rounds (patches.fraction > 0, with friction).
//
// Near balance the residual of a large bed sits on a few spheres, mostly on ≤ 3 contacts or sliding
// ones. For them the Newton model holds only over lengths of the Coulomb slip distance
// |s| ≈ μ k_n ξ / k_t (or the overlap of a weakly loaded contact), while their Newton steps are
// orders of magnitude longer: a global step must be cut to a tiny α and the polish makes no progress.
// A round selects the active spheres whose force or torque ratio exceeds fraction × the current max
// (the seeds) and every active sphere within patch radius of them, relaxes them by a nested
// relax_implicit with everything else fixed and the committed history carried in, and adopts their
// positions and the springs of their pairs; the load step restarts there. A patch holding more than
// half of the active spheres is the whole problem again: then there is nothing local to do.
#include <optional>
#include <vector>

#include "model/material.hpp"
#include "relax/implicit/context.hpp"

namespace packrelax::implicit::detail {

class PatchStage {
 public:
  PatchStage(SolveContext& ctx, const Material& material);

  struct Selection {
    std::vector<char> selected;  // per sphere: relaxed by the patch
    std::size_t seeds = 0, mobile = 0;
    double threshold = 0;        // the seeds' ratio threshold
    double r_before = 0;         // the bed's true ratio before the round
  };
  struct Outcome {
    StopReason nested_stop = StopReason::Converged;
    double nested_ratio = 0;     // the patch's own final max force ratio
    int nested_outer_iterations = 0;
    double seconds = 0;
    bool reverted = false;       // it left the bed above the ceiling (SolveContext::ceiling): undone
  };

  // A round is possible: rounds left, and time (polls the stop request).
  bool round_available();
  // The spheres of the next round at the current geometry (rebuilds the pair list); none when there
  // is nothing local to do.
  std::optional<Selection> select();
  // Relaxes the selection and adopts the result (rebuilds the pair list); uses up one round.
  Outcome relax(const Selection& sel);

 private:
  SolveContext& ctx_;
  const Material& material_;
  int rounds_left_ = 0;
};

}  // namespace packrelax::implicit::detail
