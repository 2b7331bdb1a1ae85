#pragma once
// The Hertz–Mindlin contact law of packrelax — the only place it is written (DESIGN.md, paper §III).
// The explicit route (src/explicit) calls the force kernel `hertz_mindlin_step`; the implicit route
// (solvers/newton) calls the energy terms in contact/energy.hpp. tests/contact checks one against
// the other and every gradient/Hessian against finite differences. Container walls (a plane, the
// inside of a vertical cylinder; used by `generate` to pour packings) go through the same law,
// hertz_mindlin_at, with the wall as an immobile partner of infinite radius and mass ("container
// walls" below).
//
// Conventions (SI units). Spheres i, j with radii R_i, R_j, centres x_i, x_j, r = |x_i − x_j|,
// overlap ξ = R_i + R_j − r (contact iff ξ > 0), unit normal n = (x_i − x_j)/r (from j to i).
//
//   Effective properties   R* = R_iR_j/(R_i+R_j),  m* = m_im_j/(m_i+m_j)  (m* = m_i when j is fixed)
//                          E* = [(1−ν_i²)/E_i + (1−ν_j²)/E_j]⁻¹,  G* = [(2−ν_i)/G_i + (2−ν_j)/G_j]⁻¹
//   Stiffnesses            k_n = (4/3) E* √R*   (equal spheres of diameter d: √d E / (3(1−ν²)), paper)
//                          k_t = 8 G* √R*       (Mindlin; the tangential spring is k_t ξ^{1/2})
//   Lever arms             a_i = R_i − ξ/2,  a_j = R_j − ξ/2  (centre to the contact point)
//   Contact-point velocity v_rel = (v_i − v_j) − a_i ω_i × n − a_j ω_j × n   (point of i minus point of j)
//                          v_n = n·v_rel = n·(v_i − v_j) = −ξ̇ (separation rate),  v_t = v_rel − v_n n
//   Normal force on i      F_n = k_n ξ^{3/2} − min(γ_n ξ^{1/2}, c_max) v_n   (= k_n ξ^{3/2} + γ_n ξ^{1/2} ξ̇, paper eq. 5:
//                          the dashpot opposes the normal relative motion), clamped at F_n ≥ 0 so that
//                          a separating contact never attracts. c_max = +inf unless the explicit
//                          integrator sets its stability limiter (PairProperties::max_normal_dashpot).
//   Tangential spring      ξ_t = ∫ v_t dt since the contact formed. At every step the stored ξ_t is first
//                          brought into the current tangent plane (projected on I − nnᵀ and rescaled to
//                          its previous length, so that a rigid rotation of the pair neither creates nor
//                          destroys spring), then incremented by v_t dt.
//                          F_s = −k_t ξ^{1/2} ξ_t.
//   Coulomb cap            |F_s| ≤ μ F_n^el with F_n^el = k_n ξ^{3/2} (elastic part only). Beyond it the
//                          spring is rescaled to the cap, ξ_t ← ξ_t μF_n^el/|F_s|, and the contact is
//                          flagged `sliding` (paper eq. 3: F_t = −min(|k_tξ^{1/2}ξ_t|, μF_n) sign(v_t)).
//   Tangential viscous     F_v = −γ_t v_t (paper eq. 6), added to the capped spring: F_t = F_s + F_v.
//   Totals                 force on i  F = F_n n + F_t;  force on j  −F;
//                          torque on i τ_i = (−a_i n) × F_t = −a_i n × F_t;  torque on j τ_j = −a_j n × F_t.
//   When the contact opens (ξ ≤ 0) the history ξ_t is reset to zero.
//
// Damping, relative to critical damping (DampingOptions). A contact behaves locally like an oscillator
// of mass m*. Linearised about an overlap ξ the normal stiffness is dF_n/dξ = (3/2) k_n ξ^{1/2} and the
// dashpot coefficient is γ_n ξ^{1/2}, so the normal damping ratio is
//        ζ_n(ξ) = γ_n ξ^{1/2} / (2 √(m* (3/2) k_n ξ^{1/2})) = γ_n ξ^{1/4} / (2 √((3/2) m* k_n)).
// It grows only as ξ^{1/4} (as F_n^{1/6}). We fix γ_n by asking ζ_n = β_n at a reference overlap
// ξ_ref = (F_ref/k_n)^{2/3}, the overlap under a reference load F_ref = L·m g₀ (L bead weights, g₀ =
// 9.80665 m/s², independent of the gravity used in a run):
//        γ_n = 2 β_n √((3/2) m* k_n) ξ_ref^{−1/4}.
// The tangential spring k_t ξ^{1/2} with the constant dashpot γ_t gives ζ_t(ξ) = γ_t/(2√(m* k_t ξ^{1/2}))
// (translational mass; with the rotational inertia of solid spheres the tangential effective mass is
// (2/7) m*, which only increases ζ_t by √(7/2)); we ask ζ_t = β_t at ξ_ref:
//        γ_t = 2 β_t √(m* k_t ξ_ref^{1/2}).
// Defaults β_n = 1, β_t = 0.5, L = 10 (a typical contact force ~10 bead weights deep in a 20 d bed).
// Then ζ_n = (F_n/F_ref)^{1/6} ≥ 1 for every contact carrying more than F_ref: the load-bearing
// contacts are critically to over-damped (the initial, unphysical overlaps of tomography data even
// more so, ζ_n ~ 2–3), contacts relax without ringing, and the relaxation is quasi-static as in the
// paper (§IV "large values of γ_n and γ_t"). The tangential dashpot acts on the tangential mode whose
// effective mass is (2/7) m* (rotations included), so β_t = 0.5 gives it a true damping ratio
// 0.5·√(7/2) ≈ 0.94. Much larger β would slow the approach to equilibrium (over-damped creep, time
// ∝ β) and, in an explicit scheme, make the dashpots unstable (explicit/dem.hpp caps them).
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>

#include <Eigen/Geometry>

#include "model/material.hpp"
#include "model/types.hpp"

namespace packrelax::contact {

// Standard gravity used to define the reference load of the damping defaults (not the run's gravity).
inline constexpr double kStandardGravity = 9.80665;

// Damping expressed relative to critical damping at a reference overlap (see the header comment).
struct DampingOptions {
  double normal_ratio = 1.0;      // β_n: normal damping ratio at ξ_ref
  double tangential_ratio = 0.5;  // β_t: tangential damping ratio at ξ_ref
  double reference_load = 10.0;   // L: F_ref = L · m_bead · g₀ defines ξ_ref = (F_ref/k_n)^{2/3}
  // Throws InputError for negative or non-finite ratios, or L ≤ 0.
  void validate() const;
  // β_n = β_t = 0: no dissipation at all (energy-conservation tests).
  static DampingOptions none() { return {0.0, 0.0, 10.0}; }
};

// Variants of the law (LawOptions). The default is the paper's law, as written above; the others are
// the conventions of two codes users compare with, so that a difference between codes can be traced to
// one switch (docs/validation.md). Each switch only changes the dynamics: at rest (v = 0) every variant
// gives the same forces, so the static states all routes balance are the same law.
//   TangentialDashpot  how the tangential dashpot combines with the Coulomb cap:
//     OutsideCap       F_t = F_s − γ_t v_t with F_s the capped spring (paper eqs. 3 and 6): a sliding
//                      contact carries μF_n + γ_t|v_t|;
//     OffWhileSliding  as OutsideCap while the spring is below the cap; a sliding contact carries the
//                      capped spring alone, F_t = F_s, |F_t| = μF_n (LIGGGHTS 3.8, tangential history);
//     InsideCap        F_t = −k_t ξ^{1/2} ξ_t − γ_t v_t, and if |F_t| > μF_n it is scaled to the cap and
//                      the spring rewound to ξ_t = −(F_t + γ_t v_t)/(k_t ξ^{1/2}) (LAMMPS, pair granular
//                      tangential mindlin).
//   CapNormalForce     the F_n of the cap μ|F_n|: Elastic, k_n ξ^{3/2} (default), or Total, with the
//                      normal dashpot, as LIGGGHTS and LAMMPS do.
//   limit_normal_force true (default): F_n ≥ 0 as above. false: F_n = k_n ξ^{3/2} − c_n v_n may turn
//                      negative (the dashpot pulls a separating contact), as LIGGGHTS (limitForce off)
//                      and LAMMPS (without limit_damping) do by default. With the Restitution model this
//                      is what makes the rebound speed exactly e times the impact speed; with the limit
//                      the rebound is faster (e = 0.5 gives 0.550, tests/contact/test_kernel.cpp).
//   DampingModel       CriticalRatio: γ_n, γ_t from β_n, β_t at ξ_ref (DampingOptions, above; normal
//                      dashpot γ_n ξ^{1/2}, tangential γ_t constant). Restitution: the dashpots of the
//                      Hertz model of LIGGGHTS, from a restitution coefficient e per contact:
//                      β = ln e / √(ln²e + π²), S_n = 2E*√(R*ξ), S_t = 8G*√(R*ξ),
//                      c_n = 2√(5/6)|β|√(S_n m*), c_t = 2√(5/6)|β|√(S_t m*), both ∝ ξ^{1/4}; the
//                      normal force is k_n ξ^{3/2} − c_n v_n, the tangential dashpot −c_t v_t.
enum class TangentialDashpot : std::uint8_t { OutsideCap = 0, OffWhileSliding = 1, InsideCap = 2 };
enum class CapNormalForce : std::uint8_t { Elastic = 0, Total = 1 };
enum class DampingModel : std::uint8_t { CriticalRatio = 0, Restitution = 1 };
const char* to_string(TangentialDashpot v);
const char* to_string(CapNormalForce v);
const char* to_string(DampingModel v);

struct LawOptions {
  TangentialDashpot tangential_dashpot = TangentialDashpot::OutsideCap;
  CapNormalForce cap_normal_force = CapNormalForce::Elastic;
  DampingModel damping_model = DampingModel::CriticalRatio;
  double restitution = 0.5;  // e, used by DampingModel::Restitution; 0 < e ≤ 1
  bool limit_normal_force = true;  // F_n ≥ 0
  // Throws InputError for e outside (0, 1] or not finite.
  void validate() const;
  // Presets: the paper's law (the default), LIGGGHTS 3.8's `model hertz tangential history`, and
  // LAMMPS's `pair granular hertz/material … tangential mindlin`, each with restitution e where the
  // code derives its damping from one. Throws InputError for an unknown name.
  static LawOptions preset(const std::string& name, double restitution = 0.5);
};

// Everything the force kernel needs for one pair (computed once per pair type, not per step).
struct PairProperties {
  double radius_i = 0, radius_j = 0;  // R_i, R_j [m]
  double effective_radius = 0;        // R* [m]
  double effective_mass = 0;          // m* [kg]
  double kn = 0;                      // (4/3) E* √R* [N/m^{3/2}]
  double kt = 0;                      // 8 G* √R* [N/m^{3/2}]
  double gamma_n = 0;                 // normal dashpot [N s/m^{3/2}] (force γ_n ξ^{1/2} v_n)
  double gamma_t = 0;                 // tangential dashpot [N s/m]
  double mu = 0;                      // Coulomb coefficient
  double reference_overlap = 0;       // ξ_ref used for the damping [m]
  // Stability limiter of the explicit integrator (set by it; +inf = none): the normal dashpot
  // coefficient γ_n ξ^{1/2} is capped at this value [N s/m]. See explicit/dem.hpp.
  double max_normal_dashpot = std::numeric_limits<double>::infinity();
  // The tangential dashpot coefficient is capped at this value [N s/m] (the same limiter; +inf = none).
  double max_tangential_dashpot = std::numeric_limits<double>::infinity();
  TangentialDashpot tangential_dashpot = TangentialDashpot::OutsideCap;
  CapNormalForce cap_normal_force = CapNormalForce::Elastic;
  bool limit_normal_force = true;  // LawOptions::limit_normal_force
  // CriticalRatio: normal dashpot γ_n ξ^{1/2}, tangential γ_t. Restitution: γ_n ξ^{1/4}, γ_t ξ^{1/4}
  // (γ_n, γ_t then hold the ξ-independent prefactors; units N s/m^{5/4}).
  DampingModel damping_model = DampingModel::CriticalRatio;
};

// E* and G* for two (possibly different) materials.
double effective_youngs_modulus(const Material& a, const Material& b);
double effective_shear_modulus(const Material& a, const Material& b);

// Pair properties for spheres of one material. mass_j = +inf (or 0 meaning "fixed") gives m* = m_i.
// `reference_mass` is the bead mass used for F_ref (the mass of a sphere of the nominal diameter);
// pass 0 to use m_i. Throws InputError for non-positive radii/masses.
PairProperties pair_properties(const Material& material, double radius_i, double radius_j, double mass_i,
                               double mass_j, const DampingOptions& damping, double reference_mass = 0.0,
                               const LawOptions& law = {});

// Rayleigh time T_R = π R √(ρ/G) / (0.1631 ν + 0.8766) [s].
double rayleigh_time(const Material& material, double radius);

// Duration of an undamped head-on Hertz impact at relative speed v:
// t_c = 2 (ξ_max/v) ∫₀¹ (1 − x^{5/2})^{−1/2} dx with ξ_max = (15 m* v² / (16 E* √R*))^{2/5},
// i.e. t_c = 2.868 (m*² / (R* E*² v))^{1/5}.
double hertz_contact_duration(double effective_mass, double effective_radius, double effective_youngs,
                              double impact_speed);

// Per-pair tangential history (the Mindlin spring ξ_t) and its Coulomb state.
struct ContactHistory {
  Vec3 spring = Vec3::Zero();  // ξ_t [m], in the tangent plane
  bool sliding = false;        // the spring was at the Coulomb cap in the last step
};

// Output of one kernel evaluation.
struct ContactForce {
  bool in_contact = false;
  double overlap = 0;           // ξ [m]
  Vec3 normal = Vec3::Zero();   // n, from j to i
  double normal_force_elastic = 0;  // k_n ξ^{3/2}
  double normal_force = 0;      // F_n (elastic + viscous; ≥ 0 unless PairProperties::limit_normal_force is off)
  Vec3 tangential_force = Vec3::Zero();  // F_t = F_s + F_v, force on i
  Vec3 spring_force = Vec3::Zero();      // F_s (capped spring part), force on i
  Vec3 force_on_i = Vec3::Zero();        // F_n n + F_t (force on j is −force_on_i)
  Vec3 torque_on_i = Vec3::Zero();
  Vec3 torque_on_j = Vec3::Zero();
};

// The contact point of sphere i (centre x_i, radius R_i) on a contact of overlap ξ and unit normal n
// (from j to i): x_i − a_i n with the lever arm a_i = R_i − ξ/2 (see the header comment).
inline Vec3 contact_point(const Vec3& centre_i, double radius_i, double overlap, const Vec3& n) {
  return centre_i - (radius_i - 0.5 * overlap) * n;
}

// The dashpot coefficients of a contact at overlap ξ (given as ξ^{1/2}), after the explicit
// integrator's stability limiter, and whether the limiter bound them. The law's own coefficients are
// γ_n ξ^{1/2} and γ_t (CriticalRatio) or γ_n ξ^{1/4} and γ_t ξ^{1/4} (Restitution).
struct DashpotCoefficients {
  double normal = 0, tangential = 0;  // [N s/m]
  bool normal_capped = false, tangential_capped = false;
};
inline DashpotCoefficients dashpot_coefficients(const PairProperties& p, double sqrt_overlap) {
  DashpotCoefficients c;
  const bool restitution = p.damping_model == DampingModel::Restitution;
  const double qr = restitution ? std::sqrt(sqrt_overlap) : 0.0;  // ξ^{1/4}
  c.normal = p.gamma_n * (restitution ? qr : sqrt_overlap);
  c.tangential = restitution ? p.gamma_t * qr : p.gamma_t;
  if (c.normal >= p.max_normal_dashpot) {
    c.normal = p.max_normal_dashpot;
    c.normal_capped = true;
  }
  if (c.tangential >= p.max_tangential_dashpot) {  // ≥: the CriticalRatio γ_t is stored capped
    c.tangential = p.max_tangential_dashpot;
    c.tangential_capped = true;
  }
  return c;
}

// The law at a given contact geometry: unit normal n (from j to i), overlap ξ > 0, lever arms a_i, a_j
// and contact-point velocity v_rel (point of i minus point of j). Shared by the sphere–sphere and the
// sphere–wall evaluations, so that both are one law.
inline ContactForce hertz_mindlin_at(const PairProperties& p, const Vec3& n, double xi_n, double ai, double aj,
                                     const Vec3& vrel, double dt, ContactHistory& history) {
  ContactForce out;
  const double vn = n.dot(vrel);
  const Vec3 vt = vrel - vn * n;
  // Bring the stored spring into the current tangent plane, keeping its length.
  Vec3 s = history.spring;
  const double s2_old = s.squaredNorm();
  if (s2_old > 0) {
    s -= n.dot(s) * n;
    const double s2_new = s.squaredNorm();
    if (s2_new > 0) s *= std::sqrt(s2_old / s2_new);
  }
  s += vt * dt;
  const double sq = std::sqrt(xi_n);
  const double fn_el = p.kn * xi_n * sq;
  const DashpotCoefficients c = dashpot_coefficients(p, sq);
  const double cn = c.normal, ct = c.tangential;
  double fn = fn_el - cn * vn;
  if (fn < 0 && p.limit_normal_force) fn = 0;
  const double kt_eff = p.kt * sq;
  Vec3 fs = -kt_eff * s;
  const double cap = p.mu * (p.cap_normal_force == CapNormalForce::Total ? std::abs(fn) : fn_el);
  bool sliding = false;
  Vec3 ft;
  if (p.tangential_dashpot == TangentialDashpot::InsideCap) {
    ft = fs - ct * vt;
    const double ft2 = ft.squaredNorm();
    if (ft2 > cap * cap) {
      ft *= cap / std::sqrt(ft2);
      s = -(ft + ct * vt) / kt_eff;  // the spring that gives the capped total with this step's dashpot
      fs = -kt_eff * s;
      sliding = true;
    }
  } else {
    const double fs2 = fs.squaredNorm();
    if (fs2 > cap * cap) {
      const double scale = cap / std::sqrt(fs2);
      s *= scale;
      fs *= scale;
      sliding = true;
    }
    ft = sliding && p.tangential_dashpot == TangentialDashpot::OffWhileSliding ? fs : Vec3(fs - ct * vt);
  }
  history.spring = s;
  history.sliding = sliding;
  const Vec3 nxft = n.cross(ft);
  out.in_contact = true;
  out.overlap = xi_n;
  out.normal = n;
  out.normal_force_elastic = fn_el;
  out.normal_force = fn;
  out.spring_force = fs;
  out.tangential_force = ft;
  out.force_on_i = fn * n + ft;
  out.torque_on_i = -ai * nxft;
  out.torque_on_j = -aj * nxft;
  return out;
}

// One evaluation of the law, updating the history by one step dt (dt = 0 evaluates the force of the
// stored spring without advancing it: used for the final static state). See the header comment.
inline ContactForce hertz_mindlin_step(const PairProperties& p, const Vec3& xi, const Vec3& xj, const Vec3& vi,
                                       const Vec3& vj, const Vec3& wi, const Vec3& wj, double dt,
                                       ContactHistory& history) {
  const Vec3 d = xi - xj;
  const double r2 = d.squaredNorm();
  const double rsum = p.radius_i + p.radius_j;
  if (r2 >= rsum * rsum) {
    history.spring.setZero();
    history.sliding = false;
    return ContactForce{};
  }
  const double r = std::sqrt(r2);
  const double xi_n = rsum - r;
  const Vec3 n = d * (1.0 / r);  // one division instead of three (hot path of the explicit route)
  const double ai = p.radius_i - 0.5 * xi_n, aj = p.radius_j - 0.5 * xi_n;
  const Vec3 vrel = (vi - vj) + n.cross(ai * wi + aj * wj);  // = − a_i ω_i×n − a_j ω_j×n
  return hertz_mindlin_at(p, n, xi_n, ai, aj, vrel, dt, history);
}

// ---- container walls ----------------------------------------------------------------------------------
// A wall is a rigid, immobile surface of the beads' material (the experiments' containers are acrylic
// or glass like the beads), acting on sphere i through the same law with the wall as partner j:
//   Plane           {x : (x − p)·n = 0}, spheres on the side of the unit normal n:
//                   gap distance h = (x_i − p)·n,  ξ = R_i − h,  contact normal n.
//   Cylinder inside a vertical cylinder (axis parallel to z through (a_x, a_y)) of radius R_c, spheres
//                   inside: ρ = |(x_i − a)_xy|, ξ = R_i − (R_c − ρ), contact normal −(x_i − a)_xy/ρ (towards
//                   the axis).
// Properties (wall_properties): R* = R_i (the wall is flat, R_j → ∞), m* = m_i, k_n = (4/3) E* √R_i,
// k_t = 8 G* √R_i with E*, G* of two bodies of the beads' material; damping as for a sphere pair with
// that m*. The concave curvature of the cylinder is neglected (for R_c ≥ 10 R_i the Hertz contact
// radius changes by less than ~2 %). Lever arm a_i = R_i − ξ/2 as for a sphere pair; the wall has no
// velocity or spin, so v_rel = v_i − a_i ω_i × n.
enum class WallKind : std::uint8_t { Plane = 0, CylinderInside = 1 };

struct Wall {
  WallKind kind = WallKind::Plane;
  Vec3 point = Vec3::Zero();         // Plane: a point of the plane; CylinderInside: a point of the axis
  Vec3 normal = Vec3(0, 0, 1);       // Plane: unit normal towards the spheres (CylinderInside: unused, axis ∥ z)
  double radius = 0;                 // CylinderInside: R_c [m]
  // Throws InputError for a non-unit/non-finite normal or a non-positive cylinder radius.
  void validate() const;
  static Wall floor(double z) { return Wall{WallKind::Plane, Vec3(0, 0, z), Vec3(0, 0, 1), 0.0}; }
  static Wall cylinder(double axis_x, double axis_y, double radius) {
    return Wall{WallKind::CylinderInside, Vec3(axis_x, axis_y, 0), Vec3(0, 0, 1), radius};
  }
  // Gap between the wall and a point (the centre): h such that ξ = R − h; sets the contact normal.
  double gap(const Vec3& x, Vec3& contact_normal) const {
    if (kind == WallKind::Plane) {
      contact_normal = normal;
      return (x - point).dot(normal);
    }
    const double dx = x.x() - point.x(), dy = x.y() - point.y();
    const double rho = std::sqrt(dx * dx + dy * dy);
    if (rho > 0) contact_normal = Vec3(-dx / rho, -dy / rho, 0);
    else contact_normal = Vec3(-1, 0, 0);  // on the axis: cannot touch a wall of radius > R
    return radius - rho;
  }
};

// Properties of the contact between a sphere (radius R_i, mass m_i) and a wall of the same material.
PairProperties wall_properties(const Material& material, double radius_i, double mass_i, const DampingOptions& damping,
                               double reference_mass = 0.0, const LawOptions& law = {});

// The law between sphere i and a wall; the history is that of this (sphere, wall) contact.
inline ContactForce hertz_mindlin_wall_step(const PairProperties& p, const Wall& wall, const Vec3& xi, const Vec3& vi,
                                            const Vec3& wi, double dt, ContactHistory& history) {
  Vec3 n;
  const double h = wall.gap(xi, n);
  const double xi_n = p.radius_i - h;
  if (!(xi_n > 0)) {
    history.spring.setZero();
    history.sliding = false;
    return ContactForce{};
  }
  const double ai = p.radius_i - 0.5 * xi_n;
  const Vec3 vrel = vi + n.cross(ai * wi);
  return hertz_mindlin_at(p, n, xi_n, ai, 0.0, vrel, dt, history);
}

}  // namespace packrelax::contact
