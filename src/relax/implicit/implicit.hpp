#pragma once
// The implicit route: stage 1 takes the packing to a static state of the DEM force law by implicit
// (Newton) steps; stage 2 (Ipopt, friction/friction.hpp) finds the friction-constrained forces at the
// stage-1 geometry.
//
// The law. Stage 1 is a sequence of backward-Euler LOAD STEPS (load_steps = K; gravity ramped g·k/K,
// k = 1..K; K = 1 by default). Within load step k the tangential history is frozen at its step-start
// value ξ_t^(k−1) (at the step-start geometry X^(k−1)); the force law at any trial geometry X is the
// DEM kernel itself, contact::hertz_mindlin_step with dt = 1 and "velocities" = the displacements and
// rotations since the step start (times the fraction of the step during which the pair was in
// contact, for a pair that closes during the step: its history starts at touch) — one implicit DEM
// step of the quasi-static loading path (contact/static_law.hpp). The spring is projected into the
// current tangent plane, incremented by the tangential relative displacement of the contact points,
// and capped at μ k_n ξ^{3/2}. The history is committed only at the converged end of a step, so the
// iteration path leaves no trace in the result. Convergence is decided on the TRUE residual, the
// kernel's forces at the reference:
//
//   max_i |Σ_c F_c + m g| / ⟨|F_c|⟩  ≤  target_force_ratio   and   max_i |Σ_c τ_c| / (R ⟨|F_c|⟩) ≤ target.
//
// The stages (relax/implicit/solver.cpp lists them and their fallbacks in one driver):
//  * Pseudo-transient continuation (transient.hpp; Auto = on with friction when no history is
//    carried over and K = 1). With friction the one-step path — the whole relaxation as ONE
//    backward-Euler step, history frozen at the input — is a bad problem: the tangential displacement
//    since the input is ~10³ times the Coulomb slip distance μN/k_t, so about half the contacts of its
//    solution slide, every sphere whose contacts slide is a near-mechanism, and the iteration cycles
//    through stick/slip flips. The route therefore first follows an overdamped quasi-static path with
//    implicit steps, (K + D) δ = R with a per-sphere drag D, committing the kernel's capped springs
//    after every accepted step exactly as a DEM step stores them, down to transient.switch_ratio. The
//    path is not monotone (a Newton step overshoots the convex Hertz law and comes back, unloading
//    springs into stick), so closed forms of a monotone loading path are checked with
//    PseudoTransient::Off.
//  * Lagged Newton outer iterations (lagged_newton.hpp). Unknowns per active mobile sphere:
//    translation u and rotation θ from the reference X_ref, scaled (u by d; energy by F0 d with
//    F0 = m g). One outer iteration minimises
//      Π(u, θ) = Σ_c (2/5) k_n ξ_c^{5/2}  +  Σ_c ψ_c(s_c(u, θ))  −  Σ_i λ_k m g·u_i
//    with the exact Hertz overlap and the Coulomb-capped Mindlin spring as the lagged Huber potential
//    (N̄ = k_n ξ̄^{3/2}, k̄_t = k_t ξ̄^{1/2}, n̄ and lever arms at X_ref, s̄₀ the uncapped trial spring of
//    the kernel at X_ref), so ∇ψ at u = θ = 0 is exactly the kernel's capped force: a Picard–Newton
//    fixed point on (N̄, k̄_t, n̄), each inner solve inexact, the lag refreshed after it. Hertz blocks
//    are PSD-projected, Huber blocks PSD by construction; every candidate pair contributes a (possibly
//    zero) block, so CHOLMOD's symbolic analysis is reused until the candidate list changes.
//  * Consistent Newton polish (polish.hpp). With friction the lagged iteration converges only
//    linearly and stalls: at a sliding contact the lagged force is μN̄ ŝ with N̄ of the previous outer
//    iteration, and the fixed point couples through ∂N/∂ξ, which the symmetric Hessian of a potential
//    cannot carry (Coulomb friction is non-associated). Once the lagged residual contracts slowly,
//    stops improving, or is below polish.start_ratio, each outer iteration is instead a pass of
//    Newton's method on the residual of the static law itself with its exact non-symmetric Jacobian
//    (contact::static_pair_jacobian, sparse LU), converging quadratically. A pass that does not
//    halve the residual hands back to the lagged iteration for polish.cooldown outer iterations.
//  * Local patches (patches.hpp; on in the hybrid route). Near balance the residual of a large bed
//    sits on a few spheres, for which the Newton model holds only over the Coulomb slip distance; a
//    patch round relaxes them and their neighbours by a nested solve with everything else fixed.
//  * Fallbacks when the outer loop stops improving: the transient resumes from the state reached
//    (transient.restarts), then spheres that cannot be balanced are frozen (Rattlers, below).
//
// Round-off floor: overlaps are differences of O(d) centre distances, so ξ carries an absolute error
// ≈ ε · |x|; the relative force error is ≈ (3/2) ε |x| / ξ. Positions are therefore handled relative
// to the centroid of the packing. For acrylic beads at 1 g (ξ/d ~ 1e-5) the floor is ~1e-11·(|x|/d):
// 1e-10 is reachable, 1e-12 is not, in general, representable in double precision.
//
// Rattlers.
//  * A mobile sphere without any partner within 2R + skin is frozen while it has none (it would
//    otherwise fall for ever), excluded from the residual, and reported (frozen_rattlers).
//  * RattlerPolicy::FreezeUnderconstrained (default) additionally freezes, once the outer loop is
//    stuck (or every rattlers.patience outer iterations), every mobile sphere with at most two
//    force-carrying contacts, or near balance with three that all slide, whose own imbalance is above
//    target: a sphere on one or two contacts that cannot be balanced there (it rolls off, slowly,
//    through a cage), or on three sliding ones (a mechanism: its tangential forces are fixed at μN
//    along the slip, it keeps sliding until its contact set changes), would otherwise dominate the
//    residual and the iteration count. "Stuck" = no 0.1 % gain for stall_outer_iterations/2 outer
//    iterations (near balance, also no 10 % gain). Frozen spheres keep their position, are excluded
//    from the residual (like the fixed spheres, they may carry a net force) and are listed in
//    frozen_few_contacts. Nothing is frozen silently.
//  * Spheres with fewer than two force-carrying contacts at the end are listed (underconstrained).
#include "friction/friction.hpp"
#include "model/material.hpp"
#include "model/packing.hpp"
#include "model/static_state.hpp"
#include "relax/implicit/options.hpp"
#include "relax/implicit/summary.hpp"

namespace packrelax::implicit {

// Stage 2's problem at a finished state (a route's result, or a run directory read back): the program
// the routes solve after stage 1 — centres relative to their centroid (round-off), torque length d,
// mobile spheres balanced in force and torque, the state's contacts with their recorded forces as the
// warm start. Throws InputError when a listed contact does not overlap at the state's geometry.
friction::FrictionProblem friction_problem_at(const StaticState& state);

// Runs stage 1 (and stage 2 when enabled) from the packing's centres; every sphere gets the
// nominal diameter (packing.nominal_diameter, or material.bead_diameter when 0). The packing must
// have its mobility selected. Throws InputError for invalid input/options; solver outcomes are
// reported in the summary (never an unconverged state marked converged).
ImplicitResult relax_implicit(const Packing& packing, const Material& material, const ImplicitOptions& options = {},
                              const TangentialHistory* carry_over = nullptr);

}  // namespace packrelax::implicit
