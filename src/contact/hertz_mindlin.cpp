#include "contact/hertz_mindlin.hpp"

#include <limits>
#include <numbers>
#include <string>

namespace packrelax::contact {

void DampingOptions::validate() const {
  auto bad = [](const std::string& what, double v) {
    throw InputError("damping: " + what + " = " + std::to_string(v) + " is not valid");
  };
  if (!(std::isfinite(normal_ratio) && normal_ratio >= 0)) bad("normal damping ratio beta_n (must be >= 0)", normal_ratio);
  if (!(std::isfinite(tangential_ratio) && tangential_ratio >= 0))
    bad("tangential damping ratio beta_t (must be >= 0)", tangential_ratio);
  if (!(std::isfinite(reference_load) && reference_load > 0))
    bad("reference load L in bead weights (must be > 0)", reference_load);
}

double effective_youngs_modulus(const Material& a, const Material& b) {
  return 1.0 / ((1.0 - a.poisson_ratio * a.poisson_ratio) / a.youngs_modulus +
                (1.0 - b.poisson_ratio * b.poisson_ratio) / b.youngs_modulus);
}

double effective_shear_modulus(const Material& a, const Material& b) {
  return 1.0 / ((2.0 - a.poisson_ratio) / a.shear_modulus() + (2.0 - b.poisson_ratio) / b.shear_modulus());
}

const char* to_string(TangentialDashpot v) {
  switch (v) {
    case TangentialDashpot::OutsideCap: return "outside-cap";
    case TangentialDashpot::OffWhileSliding: return "off-while-sliding";
    case TangentialDashpot::InsideCap: return "inside-cap";
  }
  return "?";
}

const char* to_string(CapNormalForce v) { return v == CapNormalForce::Total ? "total" : "elastic"; }

const char* to_string(DampingModel v) { return v == DampingModel::Restitution ? "restitution" : "critical-ratio"; }

void LawOptions::validate() const {
  if (!(std::isfinite(restitution) && restitution > 0 && restitution <= 1))
    throw InputError("contact law: restitution coefficient e = " + std::to_string(restitution) +
                     " is not valid (0 < e <= 1)");
}

LawOptions LawOptions::preset(const std::string& name, double restitution) {
  LawOptions o;
  o.restitution = restitution;
  if (name == "paper") return o;
  if (name == "liggghts") {
    o.tangential_dashpot = TangentialDashpot::OffWhileSliding;
  } else if (name == "lammps") {
    o.tangential_dashpot = TangentialDashpot::InsideCap;
  } else {
    throw InputError("unknown contact law '" + name + "' (paper, liggghts, lammps)");
  }
  o.cap_normal_force = CapNormalForce::Total;
  o.damping_model = DampingModel::Restitution;
  o.limit_normal_force = false;
  return o;
}

namespace {
// The Restitution model's dashpot prefactors (header comment): c = 2√(5/6)|β|√(S m*) with S = s√(R*ξ),
// written as γ ξ^{1/4} with γ = 2√(5/6)|β|√(s √R* m*).
void set_restitution_damping(PairProperties& p, const Material& m, double e) {
  const double le = std::log(e);
  const double beta = le / std::sqrt(le * le + std::numbers::pi * std::numbers::pi);
  const double c = 2.0 * std::sqrt(5.0 / 6.0) * std::abs(beta);
  const double sr = std::sqrt(p.effective_radius);
  p.gamma_n = c * std::sqrt(2.0 * effective_youngs_modulus(m, m) * sr * p.effective_mass);
  p.gamma_t = c * std::sqrt(8.0 * effective_shear_modulus(m, m) * sr * p.effective_mass);
}

// k_n, k_t, μ and the dashpots from R* and m* (already set in p); see the header for the formulas.
void set_stiffness_and_damping(PairProperties& p, const Material& m, const DampingOptions& damping, double mref,
                               const LawOptions& law) {
  const double sr = std::sqrt(p.effective_radius);
  p.kn = 4.0 / 3.0 * effective_youngs_modulus(m, m) * sr;
  p.kt = 8.0 * effective_shear_modulus(m, m) * sr;
  p.mu = m.friction;
  const double fref = damping.reference_load * mref * kStandardGravity;
  p.reference_overlap = std::cbrt((fref / p.kn) * (fref / p.kn));
  p.tangential_dashpot = law.tangential_dashpot;
  p.cap_normal_force = law.cap_normal_force;
  p.limit_normal_force = law.limit_normal_force;
  p.damping_model = law.damping_model;
  if (law.damping_model == DampingModel::Restitution) {
    set_restitution_damping(p, m, law.restitution);
    return;
  }
  p.gamma_n = 2.0 * damping.normal_ratio * std::sqrt(1.5 * p.effective_mass * p.kn) /
              std::sqrt(std::sqrt(p.reference_overlap));
  p.gamma_t = 2.0 * damping.tangential_ratio * std::sqrt(p.effective_mass * p.kt * std::sqrt(p.reference_overlap));
}
}  // namespace

PairProperties pair_properties(const Material& m, double ri, double rj, double mi, double mj,
                               const DampingOptions& damping, double reference_mass, const LawOptions& law) {
  if (!(ri > 0) || !(rj > 0)) throw InputError("pair_properties: radii must be > 0");
  if (!(mi > 0)) throw InputError("pair_properties: mass of sphere i must be > 0");
  PairProperties p;
  p.radius_i = ri;
  p.radius_j = rj;
  p.effective_radius = ri * rj / (ri + rj);
  const bool j_fixed = !(mj > 0) || std::isinf(mj);
  p.effective_mass = j_fixed ? mi : mi * mj / (mi + mj);
  set_stiffness_and_damping(p, m, damping, reference_mass > 0 ? reference_mass : mi, law);
  return p;
}

PairProperties wall_properties(const Material& m, double ri, double mi, const DampingOptions& damping,
                               double reference_mass, const LawOptions& law) {
  if (!(ri > 0)) throw InputError("wall_properties: radius must be > 0");
  if (!(mi > 0)) throw InputError("wall_properties: mass must be > 0");
  PairProperties p;
  p.radius_i = ri;
  p.radius_j = std::numeric_limits<double>::infinity();
  p.effective_radius = ri;  // flat wall: R* = lim R_i R_j/(R_i + R_j) = R_i
  p.effective_mass = mi;
  set_stiffness_and_damping(p, m, damping, reference_mass > 0 ? reference_mass : mi, law);
  return p;
}

void Wall::validate() const {
  if (!point.allFinite()) throw InputError("wall: point is not finite");
  if (kind == WallKind::Plane) {
    if (!normal.allFinite() || std::abs(normal.norm() - 1.0) > 1e-12) throw InputError("wall: plane normal must be a unit vector");
  } else if (!(std::isfinite(radius) && radius > 0)) {
    throw InputError("wall: cylinder radius must be > 0");
  }
}

double rayleigh_time(const Material& m, double radius) {
  return std::numbers::pi * radius * std::sqrt(m.density / m.shear_modulus()) / (0.1631 * m.poisson_ratio + 0.8766);
}

double hertz_contact_duration(double mstar, double rstar, double estar, double v) {
  // ∫₀¹ (1 − x^a)^{−1/2} dx = Γ(1/a) Γ(1/2) / (a Γ(1/a + 1/2)), a = 5/2.
  const double a = 2.5;
  const double integral = std::tgamma(1.0 / a) * std::sqrt(std::numbers::pi) / (a * std::tgamma(1.0 / a + 0.5));
  const double xi_max = std::pow(15.0 * mstar * v * v / (16.0 * estar * std::sqrt(rstar)), 0.4);
  return 2.0 * integral * xi_max / v;
}

}  // namespace packrelax::contact
