#pragma once
// Elastic energy terms of the Hertz–Mindlin law for the implicit route (solvers/newton): each term
// returns its value, gradient and Hessian (ipc-toolkit style) with respect to the degrees of freedom
// it touches. The forces of contact/hertz_mindlin.hpp are minus these gradients (checked in
// tests/contact/test_energy_vs_force.cpp); every gradient and Hessian is checked against finite
// differences in tests/contact/test_energy_fd.cpp.
//
// 1. Hertz normal energy, dof q = (x_i, x_j) ∈ R⁶:
//      E_n = (2/5) k_n ξ^{5/2},   ξ = R_i + R_j − r,  r = |x_i − x_j|,  n = (x_i − x_j)/r    (ξ ≤ 0: E_n = 0)
//      ∂E_n/∂x_i = −F_n n = −∂E_n/∂x_j,   F_n = k_n ξ^{3/2}
//      ∂²E_n/∂x_i² = H = (3/2) k_n ξ^{1/2} nnᵀ − (F_n/r)(I − nnᵀ),   Hessian = [[H, −H], [−H, H]].
//    H has the eigenvalue (3/2)k_nξ^{1/2} along n and −F_n/r (twice) across: it is indefinite. The PSD
//    projection clamps the transverse part: H⁺ = (3/2) k_n ξ^{1/2} nnᵀ (`project_psd = true`).
//    At onset (ξ → 0⁺) value, gradient and Hessian all tend to zero continuously (C² at ξ = 0).
//
// 2. Lagged Coulomb-capped Mindlin potential (Huber type), dof q = (u_i, θ_i, u_j, θ_j) ∈ R¹²:
//    small translations u and rotation vectors θ of the two spheres from the reference configuration
//    in which the lagged quantities were taken: normal n̄, lever arms ā_i, ā_j, tangential stiffness
//    k̄ = k_t ξ̄^{1/2}, normal force N̄, and the accumulated spring s̄₀ (the DEM history ξ_t, or 0).
//    Linearised rotation kinematics of the contact point (point of i at x_i − ā_i n̄, of j at x_j + ā_j n̄):
//        δp_i = u_i + θ_i × (−ā_i n̄) = u_i + ā_i [n̄]ₓ θ_i,     δp_j = u_j + θ_j × (ā_j n̄) = u_j − ā_j [n̄]ₓ θ_j
//    tangential relative displacement (P̄ = I − n̄n̄ᵀ; P̄[n̄]ₓ = [n̄]ₓ):
//        s(q) = P̄ s̄₀ + J q,   J = [ P̄ ,  ā_i [n̄]ₓ ,  −P̄ ,  ā_j [n̄]ₓ ]   (3×12, constant)
//    potential, with the slip threshold s* = μN̄/k̄:
//        ψ(s) = ½ k̄ |s|²                     for |s| ≤ s*
//        ψ(s) = μN̄ |s| − (μN̄)²/(2k̄)        for |s| > s*
//    ∇ψ = k̄ s (stick) or μN̄ ŝ (slip) — exactly minus the DEM capped spring force F_s;
//    ∇²ψ = k̄ I (stick) or (μN̄/|s|)(I − ŝŝᵀ) (slip, PSD); gradient Jᵀ∇ψ, Hessian Jᵀ∇²ψ J (PSD).
//    The generalised forces −∂ψ/∂u_i = F_s and −∂ψ/∂θ_i = −ā_i n̄ × F_s are the DEM force and torque.
//    Lever arms: by default ā = R − ξ̄/2 as in the DEM kernel (`lag_from_contact`); pass ā = R to use the
//    undeformed radius — both are legal choices, the DEM uses R − ξ/2.
//    ψ is C¹ across the threshold (the Hessian jumps from k̄ to 0 along ŝ there), convex, and is
//    identically 0 when μN̄ = 0 or k̄ = 0.
//
// 3. Gravity: E_g = −m g·x, gradient −m g, Hessian 0.
#include <Eigen/Core>

#include "contact/hertz_mindlin.hpp"
#include "model/types.hpp"

namespace packrelax::contact {

using Vec6 = Eigen::Matrix<double, 6, 1>;
using Mat6 = Eigen::Matrix<double, 6, 6>;
using Vec12 = Eigen::Matrix<double, 12, 1>;
using Mat12 = Eigen::Matrix<double, 12, 12>;
using Mat3x12 = Eigen::Matrix<double, 3, 12>;

template <int N>
struct EnergyTerm {
  double value = 0.0;
  Eigen::Matrix<double, N, 1> gradient = Eigen::Matrix<double, N, 1>::Zero();
  Eigen::Matrix<double, N, N> hessian = Eigen::Matrix<double, N, N>::Zero();
};

// ---- Hertz normal term ------------------------------------------------------------------------------
double hertz_energy(double kn, double radius_sum, const Vec3& xi, const Vec3& xj);
// Value, gradient (6) and Hessian (6×6) in q = (x_i, x_j). project_psd: use H⁺ (analytic clamp).
EnergyTerm<6> hertz_energy_derivatives(double kn, double radius_sum, const Vec3& xi, const Vec3& xj,
                                       bool project_psd = false);
// The 3×3 block H (and its PSD version) alone; the 6×6 Hessian is [[H, −H], [−H, H]].
Mat3 hertz_hessian_block(double kn, double radius_sum, const Vec3& xi, const Vec3& xj, bool project_psd = false);

// ---- lagged Mindlin / Coulomb (Huber) term ------------------------------------------------------------
struct TangentialLag {
  Vec3 normal = Vec3::UnitZ();   // n̄ (unit, from j to i)
  double lever_i = 0, lever_j = 0;  // ā_i, ā_j [m]
  double stiffness = 0;          // k̄ = k_t ξ̄^{1/2} [N/m]
  double normal_force = 0;       // N̄ [N]
  double mu = 0;                 // μ
  Vec3 spring0 = Vec3::Zero();   // s̄₀ [m] (projected on the tangent plane of n̄ by the term)
  double threshold() const { return stiffness > 0 ? mu * normal_force / stiffness : 0.0; }  // s* [m]
};

// Lag taken from a DEM contact: n̄, ξ̄, ā = R − ξ̄/2, k̄ = k_t ξ̄^{1/2}, N̄ = k_n ξ̄^{3/2} (elastic), s̄₀ = history.
// Requires the spheres to overlap (asserts).
TangentialLag lag_from_contact(const PairProperties& p, const Vec3& xi, const Vec3& xj, const Vec3& history_spring);

Mat3x12 tangential_jacobian(const TangentialLag& lag);
Vec3 tangential_displacement(const TangentialLag& lag, const Vec12& q);  // s(q)
// ψ and its derivatives in s (3-vectors); `sliding` reports |s| > s*.
double huber_value(const TangentialLag& lag, const Vec3& s);
Vec3 huber_gradient(const TangentialLag& lag, const Vec3& s);
Mat3 huber_hessian(const TangentialLag& lag, const Vec3& s);
// Value, gradient (12) and Hessian (12×12, PSD) in q = (u_i, θ_i, u_j, θ_j).
EnergyTerm<12> tangential_energy(const TangentialLag& lag, const Vec12& q, bool* sliding = nullptr);

// ---- gravity ------------------------------------------------------------------------------------------
inline double gravity_energy(double mass, const Vec3& g, const Vec3& x) { return -mass * g.dot(x); }
inline Vec3 gravity_gradient(double mass, const Vec3& g) { return -mass * g; }

// ---- PSD projection -----------------------------------------------------------------------------------
// Symmetric eigen-decomposition, eigenvalues clamped to ≥ floor, reassembled. Input must be symmetric.
template <int N>
Eigen::Matrix<double, N, N> project_psd(const Eigen::Matrix<double, N, N>& h, double floor = 0.0);

}  // namespace packrelax::contact

#include "contact/energy_impl.hpp"
