#pragma once
// One step of the history polish (relax/implicit/history_polish.hpp).
//
// A frictional static state is a geometry and, per contact, a tangential spring: the spring is the
// memory of the loading path and no measurement fixes it. Near a DEM's quasi-static stop the
// geometry is balanced to ~1e-5 of the mean contact force, and what is left sits on spheres whose
// tangential forces are at or near their Coulomb cones. The step finds, about a linearisation point
// (centres x, contact forces F_c = F_n n + F_t), the displacements δx of the balanced spheres and
// the new contact forces f_c = (f_n, f_t1, f_t2) in the contact frame (n, t1, t2) that
//
//   * balance every balanced sphere in force and torque, to first order in δx:
//       Σ_c ±[f_n n + f_t1 t1 + f_t2 t2 + G_c (δx_i − δx_j)] + m g = 0,
//       G_c = (F_n I − n F_tᵀ) (I − n nᵀ) / r           (the normal and the tangent plane turn),
//       Σ_c [−a_s n × (f_t1 t1 + f_t2 t2) + H_c,s (δx_i − δx_j)] = 0,
//       H_c,s = −½ (n × F_t) nᵀ + a_s [F_t]× (I − n nᵀ) / r   (lever arm a_s = R_s − ξ/2 and n turn);
//   * keep each normal force on the Hertz law, to first order:  f_n = F_n − k' nᵀ(δx_i − δx_j)
//     with k' = dF_n/dξ (the overlap ξ = R_i + R_j − r shrinks as the pair separates);
//   * keep every force inside its Coulomb cone:  √(1 + μ²) f_n − √(|f|² + δ²) ≥ 0
//     (friction/contact_terms.hpp, the apex rounded by δ);
//   * let the balance rows of each sphere take an imbalance p − n (p, n ≥ 0, six pairs per sphere)
//     at a cost ρ (p + n): an exact penalty, zero whenever the rows can be met, so that a step in
//     which some sphere cannot be balanced within its trust region still balances the others;
//   * move each balanced sphere within its trust region |δx_k| ≤ max_displacement;
//
// and among those is closest to the target forces f̂_c (the polish gives the current ones):
//   minimise  ½ Σ_c |f_c − f̂_c|² + ½ w Σ_b |δx_b / h|² + ρ Σ (p + n),
// the small displacement term (w) fixing the directions in which no force changes; Ipopt sees the
// objective scaled by 1/r0, r0 the step's starting imbalance (solve_history_step). The program is
// convex (linear rows, concave cone rows, a convex quadratic objective). Scales: forces in units of
// S (force_scale), torques of S L (torque_length), displacements of h = S / ⟨k'⟩ (a unit
// displacement changes a normal force by ~S).
//
// The caller evaluates the contact law at x + δx, with each new tangential force projected on its
// new tangent plane: the balance is exact to second order in δx, and a second step removes what
// the linearisation left.
#include <cstdint>
#include <string>
#include <vector>

#include "model/types.hpp"

namespace packrelax::friction {

struct HistoryStepContact {
  Index i = 0, j = 0;                  // the force is exerted on i; −force on j
  Vec3 normal = Vec3::Zero();          // unit, from j to i
  double distance = 0;                 // r = |x_i − x_j| [m]
  double lever_i = 0, lever_j = 0;     // a = R − ξ/2 [m]
  double normal_force = 0;             // F_n > 0 at the linearisation point [N]
  double normal_stiffness = 0;         // k' = dF_n/dξ > 0 [N/m]
  Vec3 tangential_force = Vec3::Zero();  // F_t on i, in the tangent plane [N]
  Vec3 target_force = Vec3::Zero();    // f̂: the target force on i, world frame [N]
  double friction = 0;                 // μ > 0
};

struct HistoryStepProblem {
  std::vector<bool> balanced;          // per sphere: balanced and displaced (the others are held)
  std::vector<Vec3> external_force;    // per sphere [N] (read for the balanced ones)
  std::vector<double> max_displacement;  // per sphere: the trust region |δx_k| ≤ this [m] (balanced ones)
  std::vector<HistoryStepContact> contacts;  // each with at least one balanced sphere
  double force_scale = 0;              // S [N], > 0
  double torque_length = 0;            // L [m], > 0
  void validate() const;               // throws InputError naming the first inconsistency
};

// How a step is solved. DualNewton: newton::minimize on the program's dual, with CHOLMOD
// (history_step_dual.cpp); it has no slacks and no trust region, so a sphere that cannot be
// balanced makes the step fail, and the caller judges the step by the law at x + δx. Ipopt: the
// whole program above, by an interior point with MUMPS. The dual is the faster by far on large
// beds (docs/performance.md).
enum class HistoryStepMethod : std::uint8_t { DualNewton = 0, Ipopt = 1 };
const char* to_string(HistoryStepMethod m);

struct HistoryStepOptions {
  HistoryStepMethod method = HistoryStepMethod::DualNewton;
  double displacement_weight = 1e-6;   // w
  double imbalance_penalty = 1.0;      // ρ of the elastic balance rows (above; Ipopt)
  double cone_smoothing = 1e-12;       // δ, in units of S (Ipopt)
  double constraint_tolerance = 1e-13; // Ipopt constr_viol_tol on the scaled rows
  double tolerance = 1e-10;            // Ipopt tol
  // DualNewton: solved when the scaled rows are violated by ≤ max(relative · r0, absolute), r0 the
  // step's starting violation; a Newton iteration that stalls above that but below
  // acceptable_fraction · r0 gives an Acceptable step.
  double dual_relative_tolerance = 1e-4;
  double dual_absolute_tolerance = 1e-15;
  double dual_acceptable_fraction = 1e-2;
  // DualNewton: a solve whose |λ|∞ passes divergence · r0 is ended as failed: the multipliers of
  // a sphere that no forces inside the cones balance grow without bound, while on a solvable step
  // they stay within a few r0 (3 r0 on the polydisperse crop of docs/performance.md).
  double dual_divergence = 1e3;
  int max_iterations = 300;            // Ipopt or Newton iterations
  double max_seconds = 120;            // CPU (Ipopt) or wall (Newton) limit (0: none)
  int print_level = 0;                 // Ipopt
  void validate() const;               // throws InputError
};

enum class HistoryStepStatus : std::uint8_t {
  Solved = 0,      // the solver converged
  Acceptable = 1,  // it stopped at its acceptable level
  Failed = 2,      // anything else (infeasible, iteration or time limit): no step
};
const char* to_string(HistoryStepStatus s);

struct HistoryStepResult {
  HistoryStepStatus status = HistoryStepStatus::Failed;
  std::string solver_status;          // Ipopt's return status or newton::Termination's name
  int iterations = 0;
  int factorizations = 0;             // DualNewton: CHOLMOD factorisations
  double residual = 0;                // the scaled rows' largest violation at the result (DualNewton)
  double seconds = 0;
  std::vector<Vec3> displacement;      // δx per sphere [m] (zero for the held ones)
  std::vector<double> normal_force;    // f_n per contact [N]
  std::vector<Vec3> tangential_force;  // f_t1 t1 + f_t2 t2 per contact, on i, world frame [N]
  bool ok() const { return status != HistoryStepStatus::Failed; }
};

// The step's linear rows at given unknowns (for tests of the linearisation): per contact the normal
// force f_n and the tangential force f_t on i (world frame, its tangent-plane part is used), per
// sphere the displacement δx. Per balanced sphere the modelled net force (gravity included) and
// torque [N, N m] (zero for held spheres); per contact the Hertz row's residual
// f_n − F_n + k' nᵀ(δx_i − δx_j) [N]. Throws InputError for an invalid problem or sizes.
struct HistoryStepModel {
  std::vector<Vec3> force, torque;
  std::vector<double> hertz_residual;
};
HistoryStepModel evaluate_history_step_model(const HistoryStepProblem& problem, const std::vector<double>& normal_force,
                                             const std::vector<Vec3>& tangential_force,
                                             const std::vector<Vec3>& displacement);

// Throws InputError for an invalid problem or options; solver outcomes are in the result.
HistoryStepResult solve_history_step(const HistoryStepProblem& problem, const HistoryStepOptions& options = {});

}  // namespace packrelax::friction
