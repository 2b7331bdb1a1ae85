#pragma once
// The per-contact terms of stage 2's scaled program (friction.hpp), each with its value, gradient
// and Hessian, in the contact frame f = (f_n, f_t1, f_t2) (forces in units of F0):
//
//   complementary energy   J_c(f) = (3/5) a φ_ε(f_n) + (b/2) (f_t1² + f_t2²),
//                          φ_ε(f) = (f² + ε²)^{5/6} − ε^{5/3}  (the smooth-safe f^{5/3});
//   Coulomb cone           g_c(f) = √(1 + μ²) f_n − √(|f|² + δ²)  ≥ 0,   |f|² = f_n² + f_t1² + f_t2²,
//                          ⇔  μ² f_n² ≥ |f_t|² + δ²  (f_n > 0): a hyperboloid sheet inside the cone
//                          |f_t| ≤ μ f_n, asymptotic to it, its vertex at f_n = δ/μ, f_t = 0.
//
// The form of the cone. "The force lies in the cone of half-angle atan μ about the normal",
// √(1 + μ²) f_n − |F| ≥ 0 ⇔ |f_t| ≤ μ f_n (f_n ≥ 0), is a linear function minus a norm: concave and
// exact, so that the whole program is convex. Its curvature, ∇²|F| = (I − F Fᵀ/|F|²)/|F|, is bounded
// by 1/f_n. The hyperbolic form μ f_n − |f_t|²/(μ f_n) ≥ 0, also concave, has the curvature
// 2/(μ f_n) in every direction, which blows up as contacts open (f_n → 0, many of them in the
// history-free network) and costs Ipopt many more iterations; the quadratic form
// μ² f_n² − |f_t|² ≥ 0 is not concave (Ipopt needs large inertia corrections on it).
//
// The rounded apex (δ = FrictionOptions::cone_smoothing, 1e-8 F0). With δ = 0 the feasible cone's
// apex F = 0 is a non-smooth point of g_c, and it is where every contact the solution opens ends.
// A barrier path that reaches it along the cone (g_c → 0 with f_n → 0) keeps a cone multiplier of
// the size of the load there, the block λ ∇²g ~ λ/|f| grows without bound, and the iteration
// crawls (one such contact can hold the primal infeasibility for hundreds of iterations). Rounded,
// g_c is smooth everywhere (curvature ≤ 1/δ), its gradient never vanishes, and an open contact ends
// at the vertex with a finite multiplier: a regular point. The price is a normal force of δ/μ
// (3.6e-8 F0 at μ = 0.28) on contacts that would open, and a mobilisation below 1 by
// δ²/(2 μ² f_n²) (6e-15 at f_n = F0) on sliding ones. Every network returned is strictly inside the
// true cone, so it is admissible.
//
// Curvature of the cone rows in the Lagrangian. Ipopt's Hessian is σ ∇²J + Σ_c λ_c ∇²g_c. At a
// solution the multiplier of a "≥" row is λ_c ≤ 0, so every λ_c ∇²g_c is positive semi-definite and
// the program is convex. Between iterates Ipopt's multiplier estimates are not sign-constrained
// (they are those of the equality d(x) − s = 0 of its slack formulation; only the slacks' bound
// multipliers are): a λ_c > 0 (seen where a contact's force has left its cone, f_n → 0 with f_t
// large) makes that block negative semi-definite, MUMPS reports the wrong inertia, and Ipopt adds
// δ_w I to the WHOLE Hessian until it is right. With ConeCurvature::Exact on the 6 980-mobile
// stage-2 state (18 607 contacts, SCOTCH, cold start): δ_w up to 1e6 over dozens of iterations, step
// sizes of 1e-3–1e-2, the barrier parameter pinned at 260, each iteration several factorisations,
// not solved after 58 iterations.
// ConeCurvature::Convex weights each cone's curvature by −|λ_c| instead: exact where λ_c ≤ 0 (so
// at a solution, and the local convergence rate is Ipopt's), and where λ_c > 0 a positive
// semi-definite block of the same size, a proximal term on exactly the contacts whose multiplier
// has the wrong sign. The Lagrangian Hessian is then positive definite at every iterate (∇²J is:
// a > 0, b > 0) and no δ_w is needed. Cold / warm starts, Ipopt iterations, SCOTCH (AMD where it
// differs):
//   state (FrictionalBed.DISABLED_FrictionStageStarts, bench_friction)   Exact       Convex
//   shipped tomography bed after the implicit route                       47 / 60     53 / 53
//     after the hybrid                                                    77 / 88     52 / 122 (148)
//   shipped cylinder after the implicit route                             49 / 55     37 / 85
//   relax suite's case                                                    79 / 69     40 / 55
//   10 000-sphere hybrid state (7 748 contacts)                           96 / -      55 / 58
//   its 1.4 d shell state (18 607 contacts)                        failed (58)       83
// (Dropping the wrong-sign curvature instead, min(λ_c, 0), is not robust: the relax suite case's
// warm start runs into 1 000 iterations.)
//
#include <cmath>
#include <cstdint>

#include "model/types.hpp"

namespace packrelax::friction {

// How the cone rows' curvature enters the Hessian of the Lagrangian (see the header comment).
enum class ConeCurvature : std::uint8_t {
  Convex = 0,  // −|λ_c| ∇²g_c: positive semi-definite at every iterate, exact where λ_c ≤ 0
  Exact = 1,   // λ_c ∇²g_c as Ipopt's multiplier estimate gives it
};
const char* to_string(ConeCurvature c);

// A scalar function of one contact's three scaled force components.
struct ContactTerm {
  double value = 0;
  Vec3 gradient = Vec3::Zero();
  Mat3 hessian = Mat3::Zero();
};

// J_c: a = (scaled) Hertz normal coefficient > 0, b = (scaled) Mindlin compliance ≥ 0, ε > 0.
inline ContactTerm complementary_energy(double a, double b, double eps, const Vec3& f) {
  const double q = f[0] * f[0] + eps * eps;
  ContactTerm t;
  t.value = 0.6 * a * (std::pow(q, 5.0 / 6.0) - std::pow(eps, 5.0 / 3.0)) + 0.5 * b * (f[1] * f[1] + f[2] * f[2]);
  // (3/5) a φ' = a f (f² + ε²)^{−1/6};  (3/5) a φ'' = a (f² + ε²)^{−7/6} ((2/3) f² + ε²)
  t.gradient = Vec3(a * f[0] * std::pow(q, -1.0 / 6.0), b * f[1], b * f[2]);
  t.hessian.diagonal() = Vec3(a * std::pow(q, -7.0 / 6.0) * ((2.0 / 3.0) * f[0] * f[0] + eps * eps), b, b);
  return t;
}

// g_c (concave) with the apex rounded off by δ > 0 (see the header comment):
//   g_c = √(1 + μ²) f_n − ρ,  ρ = √(|f|² + δ²),  ∇g = (√(1+μ²), 0, 0) − f/ρ,  ∇²g = −(I − f fᵀ/ρ²)/ρ.
inline ContactTerm coulomb_cone(double mu, double delta, const Vec3& f) {
  const double rho = std::sqrt(f.squaredNorm() + delta * delta);
  ContactTerm t;
  t.value = std::sqrt(1.0 + mu * mu) * f[0] - rho;
  t.gradient = -f / rho;
  t.gradient[0] += std::sqrt(1.0 + mu * mu);
  t.hessian = -(Mat3::Identity() - f * f.transpose() / (rho * rho)) / rho;
  return t;
}

// The weight of ∇²g_c in the Hessian of the Lagrangian for Ipopt's multiplier λ_c.
inline double cone_hessian_weight(double lambda, ConeCurvature curvature) {
  return curvature == ConeCurvature::Convex ? -std::abs(lambda) : lambda;
}

// The Euclidean projection P(v) of a contact force v = (v_n, v_t1, v_t2) onto the exact Coulomb
// cone K = {|f_t| ≤ μ f_n}, and its Jacobian D = ∂P/∂v (symmetric, 0 ≤ D ≤ I), for the history
// step's dual Newton iteration (history_step_dual.cpp). With s = |v_t| and ŝ = v_t / s:
//   inside K (s ≤ μ v_n):         P = v,                          D = I;
//   in the polar cone (μ s ≤ −v_n): P = 0,                         D = 0;
//   otherwise, onto the ray e = (1, μ ŝ):  P = c β e,  c = 1/(1 + μ²),  β = v_n + μ s,
//                                  D = c e eᵀ + (c β μ / s) diag(0, I − ŝ ŝᵀ).
// D is the derivative where P is differentiable and an element of its generalised Jacobian on the
// two boundaries, which is what a semismooth Newton iteration needs.
struct ConeProjection {
  Vec3 point = Vec3::Zero();
  Mat3 jacobian = Mat3::Zero();
};
inline ConeProjection project_on_cone(double mu, const Vec3& v) {
  ConeProjection p;
  const double s = std::hypot(v[1], v[2]);
  if (s <= mu * v[0]) {
    p.point = v;
    p.jacobian.setIdentity();
    return p;
  }
  if (mu * s <= -v[0]) return p;
  const double c = 1.0 / (1.0 + mu * mu), beta = v[0] + mu * s;
  const Vec3 e(1.0, mu * v[1] / s, mu * v[2] / s);
  p.point = c * beta * e;
  Mat3 q = Mat3::Zero();
  q(1, 1) = 1.0 - v[1] * v[1] / (s * s);
  q(2, 2) = 1.0 - v[2] * v[2] / (s * s);
  q(1, 2) = q(2, 1) = -v[1] * v[2] / (s * s);
  p.jacobian = c * e * e.transpose() + (c * beta * mu / s) * q;
  return p;
}

}  // namespace packrelax::friction
