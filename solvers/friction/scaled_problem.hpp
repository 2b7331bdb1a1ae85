#pragma once
// Internal to the friction module (not part of its API): a FrictionProblem in the units of the
// solve, and the maps between physical forces and the scaled unknowns.
//
// Units: forces in F0, the mean external force on the balanced spheres (the weight): the
// history-free network carries the load and no self-stress, so its forces are of the order of the
// weights even where the stage-1 network (and so the warm start) holds ~10³ times more, trapped by
// the noise behind the fixed boundary. Torques in F0 L0 (L0: FrictionProblem::length_scale, else
// 2 × the mean lever arm ≈ d). Energies: with k̄ the mean normal stiffness and ξ0 = (F0/k̄)^{2/3}
// the overlap carrying F0, J_c's coefficients are a_c = (k̄/k_c)^{2/3} and b_c = F0 / (K_t,c ξ0)
// (friction/contact_terms.hpp).
#include <array>
#include <cstddef>
#include <vector>

#include "friction/friction.hpp"
#include "friction/friction_nlp.hpp"
#include "model/types.hpp"

namespace packrelax::friction::detail {

struct ScaledProblem {
  ScaledProgram program;                    // what Ipopt solves
  std::vector<std::array<Vec3, 3>> frames;  // per contact (n, t1, t2): the directions of its unknowns
  double force_scale = 1;                   // F0 [N]
  double length_scale = 1;                  // L0 [m]
  std::size_t n_balanced_spheres = 0;
};

// The scaled program of `problem` (its start left for the caller to set). Records in `summary` the
// scales, the program's size and the dependent balance rows dropped.
ScaledProblem scale_problem(const FrictionProblem& problem, const FrictionOptions& options, FrictionSummary& summary);

// A start strictly inside every (rounded) cone from forces on i [N] (world frame, one per contact).
std::vector<Vec3> start_inside_cones(const ScaledProblem& scaled, const std::vector<Vec3>& forces);

// The cold start: f̂_n = 0.5, f̂_t = 0 on every contact.
std::vector<Vec3> cold_start(const ScaledProblem& scaled);

// Physical contact forces [N] of a scaled solution vector x, classified with `options`' thresholds;
// `lambda` (Ipopt's constraint multipliers; empty for the elastic problems) gives the slip ratios.
std::vector<ContactForceResult> physical_forces(const ScaledProblem& scaled, const FrictionOptions& options,
                                                const std::vector<double>& x, const std::vector<double>& lambda);

}  // namespace packrelax::friction::detail
