#pragma once
// The implicit route: stage 1 (lagged sparse Newton on the incremental potential) + stage 2 (Ipopt
// friction-constrained forces at the stage-1 geometry).
//
// Stage 1. Unknowns per active mobile sphere: translation u and rotation vector θ from the current
// *reference* configuration, scaled (u by d; energy by F0 d with F0 = m g; so gradients are forces
// in units of m g and torques in units of m g d). The potential minimised in one outer iteration is
//
//   Π(u, θ) = Σ_c (2/5) k_n ξ_c^{5/2}  +  Σ_c ψ_c(s_c(u, θ))  −  Σ_i m g·u_i
//
// with the exact (nonlinear) Hertz overlap, and the Coulomb-capped Mindlin spring as the lagged
// Huber potential of src/contact (N̄, k̄_t = k_t ξ̄^{1/2}, n̄, lever arms and the accumulated spring
// s̄₀ taken at the reference). Hertz blocks are PSD-projected (contact::hertz_energy_derivatives with
// project_psd), Huber blocks are PSD by construction. After each inner Newton solve the reference
// moves to the solution, the springs become s_c(u, θ) and are then rotated into the new tangent
// plane and capped at μ k_n ξ^{3/2} by the DEM kernel itself (contact::hertz_mindlin_step, dt = 0),
// i.e. exactly as the explicit route stores its history; the lagged quantities are re-taken and the
// contact set is rebuilt (cell list with a skin). The outer loop ends when the TRUE residual — the
// DEM force law evaluated at the reference with the stored springs — is below target:
//
//   max_i |Σ_c F_c + m g| / ⟨|F_c|⟩  ≤  target_force_ratio   and   max_i |Σ_c τ_c| / (R ⟨|F_c|⟩) ≤ target.
//
// Round-off floor: overlaps are differences of O(d) centre distances, so ξ carries an absolute error
// ≈ ε · |x|; the relative force error is ≈ (3/2) ε |x| / ξ. Positions are therefore handled relative
// to the centroid of the packing (and pair vectors as fixed reference differences plus small
// displacements). For acrylic beads (ξ/d ~ 1e-5) the floor is ~1e-11·(|x|/d): 1e-10 is reachable,
// the DESIGN.md "1e-12" is not, in general, representable in double precision.
//
// Rattlers: a mobile sphere without any partner within 2R + skin is frozen for that outer iteration
// (RattlerPolicy::FreezeIsolated; it would otherwise fall for ever), excluded from the residual, and
// reported; spheres with fewer than two force-carrying contacts at the end are reported too.
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "friction/friction.hpp"
#include "model/material.hpp"
#include "model/packing.hpp"
#include "model/static_state.hpp"
#include "newton/newton.hpp"

namespace packrelax::implicit {

// Tangential springs ξ_t per pair (i < j), spring of i's contact point relative to j's [m], in the
// tangent plane; the same quantity as contact::ContactHistory::spring. Used to carry the DEM
// history into the implicit stage (hybrid) and returned at the end.
struct TangentialHistory {
  std::map<std::pair<Index, Index>, Vec3> springs;
};

enum class RattlerPolicy : std::uint8_t {
  FreezeIsolated = 0,  // freeze mobile spheres with no partner in reach; report them
  Error = 1,           // throw InputError naming the first such sphere
};

enum class FrictionStage : std::uint8_t { Off = 0, On = 1 };

struct ImplicitOptions {
  double target_force_ratio = 1e-10;  // on both force and torque ratios (see header)
  int max_outer_iterations = 200;
  int max_newton_iterations = 100;    // per outer iteration
  newton::NewtonOptions newton;       // residual_tolerance is set per outer iteration (inexact outer loop)
  double inner_relative_tolerance = 1e-3;  // inner tol = max(0.1 target, this × current true residual)
  double skin = 0.1;                  // [d] neighbour-search skin; references are rebuilt when any
                                      // sphere moved skin/4 (pairs cannot form unseen)
  double max_step = 0.02;             // [d] largest translation of a sphere per Newton step
  double max_rotation = 0.05;         // [rad] largest rotation of a sphere per Newton step
  int stall_outer_iterations = 8;     // stop when the true residual has not improved for this many
  Vec3 gravity = Vec3(0, 0, -9.81);   // [m/s²]
  RattlerPolicy rattlers = RattlerPolicy::FreezeIsolated;
  FrictionStage friction_stage = FrictionStage::On;
  friction::FrictionOptions friction;
  double sliding_tolerance = 1e-6;    // Newton sliding flag: |F_t| ≥ μ F_n (1 − tol)

  void validate() const;  // throws InputError
};

struct ImplicitSummary {
  bool converged = false;
  std::string stop_reason;  // "converged", "max_outer_iterations", "stalled", "newton_failed: ..."
  std::string message;
  int outer_iterations = 0, newton_iterations = 0, factorizations = 0, symbolic_analyses = 0;
  int shifted_factorizations = 0, neighbor_rebuilds = 0;
  std::vector<double> residual_history;         // true max force-or-torque ratio at every reference
  std::vector<double> newton_residual_history;  // all inner residuals, concatenated
  std::vector<std::string> newton_terminations; // per outer iteration
  double max_force_ratio = 0, mean_force_ratio = 0, max_torque_ratio = 0;
  std::size_t n_mobile = 0, n_fixed = 0, n_contacts = 0, n_sliding = 0;
  double z_mean = 0, sliding_fraction = 0;
  std::vector<Index> frozen_rattlers;           // frozen at the end (isolated)
  std::vector<Index> underconstrained;          // active mobile spheres with < 2 contacts at the end
  double seconds_stage1 = 0, seconds_stage2 = 0, seconds_newton = 0, seconds_neighbors = 0;
  double force_scale = 0, length_scale = 0;     // F0 = m g [N], d [m]
};

struct ImplicitResult {
  StaticState state;
  ImplicitSummary summary;
  TangentialHistory history;
  std::optional<friction::FrictionResult> friction;  // stage 2, when run
  nlohmann::json summary_json() const;
};

// Runs stage 1 (and stage 2 when enabled) from the packing's centres; every sphere gets the
// nominal diameter (packing.nominal_diameter, or material.bead_diameter when 0). The packing must
// have its mobility selected. Throws InputError for invalid input/options; solver outcomes are
// reported in the summary (never an unconverged state marked converged).
ImplicitResult relax_implicit(const Packing& packing, const Material& material, const ImplicitOptions& options = {},
                              const TangentialHistory* carry_over = nullptr);

}  // namespace packrelax::implicit
