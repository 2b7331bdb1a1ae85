#pragma once
// The STATIC force law of one load step of the implicit route and its exact (non-symmetric) Jacobian,
// for the consistent Newton steps of relax/implicit (the pseudo-transient path and the polish).
//
// The static law of a pair within a load step is the DEM kernel contact::hertz_mindlin_step with
// dt = 1, the spring committed at the step start as history and, as "velocities", the displacements
// and rotations since the step start (times frac, the fraction of the step during which the pair was
// in contact, for a pair without history that was open at the step start: frac = ξ/(g₀ + ξ)).
// static_pair_force() evaluates exactly that (it is the one the convergence check uses);
// static_pair_jacobian() returns the same force and its derivatives with respect to the current
// centres and rotations q = (x_i, θ_i, x_j, θ_j): rows (F on i, τ_i, τ_j), 9 × 12. The Jacobian is
// the chain rule through the kernel's steps (normal, lever arms, contact-point velocity, projection of
// the stored spring on the current tangent plane with its length kept, Coulomb cap μ k_n ξ^{3/2}
// with its dependence on the current overlap and on the spring direction, frac). It is not symmetric
// (Coulomb friction is non-associated): the lagged potential's Hessian cannot see ∂cap/∂ξ.
// Damping must be off (the implicit route uses DampingOptions::none()); checked against finite
// differences of hertz_mindlin_step in tests/contact/test_static_law.cpp.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cassert>
#include <cmath>
#include <cstdint>
#include <limits>

#include "contact/hertz_mindlin.hpp"
#include "model/types.hpp"

namespace packrelax::contact {

using Mat9x12 = Eigen::Matrix<double, 9, 12>;

struct StaticPairInput {
  Vec3 xi = Vec3::Zero(), xj = Vec3::Zero();    // current centres
  Vec3 xi0 = Vec3::Zero(), xj0 = Vec3::Zero();  // centres at the load-step start
  Vec3 thi = Vec3::Zero(), thj = Vec3::Zero();  // rotation vectors since the step start
  bool mobile_i = true, mobile_j = true;        // a fixed sphere has no displacement
  bool has_history = false;                     // a spring was committed at the step start
  Vec3 history = Vec3::Zero();                  // that spring
};

// frac and dfrac/dξ (ξ the current overlap).
inline double static_pair_fraction(const contact::PairProperties& p, const StaticPairInput& in, double* dfrac = nullptr) {
  if (dfrac) *dfrac = 0.0;
  if (in.has_history) return 1.0;
  const double rsum = p.radius_i + p.radius_j;
  const double g0 = (in.xi0 - in.xj0).norm() - rsum;
  if (!(g0 > 0)) return 1.0;
  const double xi1 = rsum - (in.xi - in.xj).norm();
  if (!(xi1 > 0)) return 1.0;
  if (dfrac) *dfrac = g0 / ((g0 + xi1) * (g0 + xi1));
  return xi1 / (g0 + xi1);
}

// The static law (the kernel itself). `spring` receives the kernel's capped spring.
inline contact::ContactForce static_pair_force(const contact::PairProperties& p, const StaticPairInput& in, Vec3& spring) {
  const double frac = static_pair_fraction(p, in);
  contact::ContactHistory h;
  if (in.has_history) h.spring = in.history;
  const Vec3 vi = in.mobile_i ? Vec3(frac * (in.xi - in.xi0)) : Vec3::Zero();
  const Vec3 vj = in.mobile_j ? Vec3(frac * (in.xj - in.xj0)) : Vec3::Zero();
  const auto cf = contact::hertz_mindlin_step(p, in.xi, in.xj, vi, vj, frac * in.thi, frac * in.thj, 1.0, h);
  spring = h.spring;
  return cf;
}

// Which branch of the Coulomb cap a pair's law takes, stick or slip. Kernel: the kernel's own choice
// (slip iff the trial spring force exceeds μ k_n ξ^{3/2}). Stick / Slip: that branch whatever the
// trial says — the stick branch is the uncapped spring F_s = −k_t ξ^{1/2} s, the slip branch
// F_s = −μ k_n ξ^{3/2} ŝ. With the branch fixed the law is smooth, so a Newton line search never
// crosses the stick/slip kink (the active-set polish of relax/implicit/polish.cpp fixes it per pair
// during a step and updates it after).
enum class SlipBranch : std::uint8_t { Kernel = 0, Stick = 1, Slip = 2 };

// The static law on a given branch (Kernel: exactly static_pair_force). `slipping` receives the
// branch taken, `trial_over_cap` (if given) |F_trial| / (μ k_n ξ^{3/2}) — the kernel slips iff > 1.
inline contact::ContactForce static_pair_force_on(const contact::PairProperties& p, const StaticPairInput& in, SlipBranch branch,
                                                  Vec3& spring, bool* slipping = nullptr, double* trial_over_cap = nullptr) {
  if (slipping) *slipping = false;
  if (trial_over_cap) *trial_over_cap = 0.0;
  if (branch == SlipBranch::Kernel || !(p.mu > 0)) {
    contact::ContactForce cf = static_pair_force(p, in, spring);
    if (cf.in_contact && (slipping || trial_over_cap) && p.mu > 0) {
      // Recover the trial from the kernel's result: on the cap the spring was scaled down.
      contact::PairProperties pt = p;
      pt.mu = std::numeric_limits<double>::infinity();
      Vec3 s_trial;
      const contact::ContactForce ct = static_pair_force(pt, in, s_trial);
      const double cap = p.mu * ct.normal_force_elastic, ft2 = ct.spring_force.squaredNorm();
      if (slipping) *slipping = ft2 > cap * cap;
      if (trial_over_cap) *trial_over_cap = std::sqrt(ft2) / cap;
    }
    return cf;
  }
  contact::PairProperties pt = p;  // no cap: the kernel returns the trial spring (the stick branch)
  pt.mu = std::numeric_limits<double>::infinity();
  contact::ContactForce cf = static_pair_force(pt, in, spring);
  if (!cf.in_contact) return cf;
  const double cap = p.mu * cf.normal_force_elastic, ft2 = cf.spring_force.squaredNorm();
  if (trial_over_cap) *trial_over_cap = std::sqrt(ft2) / cap;
  if (branch == SlipBranch::Slip && ft2 > 0) {
    const double scale = cap / std::sqrt(ft2);  // the kernel's own operations on its slip branch
    spring *= scale;
    const Vec3 fs = cf.spring_force * scale;
    const double ai = p.radius_i - 0.5 * cf.overlap, aj = p.radius_j - 0.5 * cf.overlap;
    const Vec3 nxft = cf.normal.cross(fs);
    cf.spring_force = fs;
    cf.tangential_force = fs;
    cf.force_on_i = cf.normal_force * cf.normal + fs;
    cf.torque_on_i = -ai * nxft;
    cf.torque_on_j = -aj * nxft;
    if (slipping) *slipping = true;
  }
  return cf;
}

inline Mat3 skew(const Vec3& v) {
  Mat3 m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

// Force (from the kernel) and its exact Jacobian J (9×12; zero when not in contact).
inline contact::ContactForce static_pair_jacobian(const contact::PairProperties& p, const StaticPairInput& in,
                                                  Mat9x12& J, bool* sliding = nullptr, SlipBranch branch = SlipBranch::Kernel) {
  assert(p.gamma_n == 0 && p.gamma_t == 0);
  Vec3 spring_out;
  bool slip = false;
  const bool forced = branch != SlipBranch::Kernel && p.mu > 0;
  const contact::ContactForce cf =
      forced ? static_pair_force_on(p, in, branch, spring_out, &slip) : static_pair_force(p, in, spring_out);
  J.setZero();
  if (sliding) *sliding = false;
  if (!cf.in_contact) return cf;
  using Mat3x12 = Eigen::Matrix<double, 3, 12>;
  using Row12 = Eigen::Matrix<double, 1, 12>;
  const Mat3 I = Mat3::Identity();
  const Vec3 dvec = in.xi - in.xj;
  const double r = dvec.norm(), xn = cf.overlap;
  const Vec3 n = cf.normal;
  const Mat3 P = I - n * n.transpose();
  const double ai = p.radius_i - 0.5 * xn, aj = p.radius_j - 0.5 * xn;
  double dfrac = 0;
  const double frac = static_pair_fraction(p, in, &dfrac);
  // Derivatives of the pair vector d = x_i − x_j: +I on x_i, −I on x_j.
  Mat3x12 Dd = Mat3x12::Zero();
  Dd.block<3, 3>(0, 0) = I;
  Dd.block<3, 3>(0, 6) = -I;
  const Mat3x12 Dn = (P / r) * Dd;                          // ∂n/∂q
  const Row12 Dxi = -n.transpose() * Dd;                    // ∂ξ/∂q
  const Row12 Da = -0.5 * Dxi;                              // ∂a_i/∂q = ∂a_j/∂q
  const Row12 Dfrac = dfrac * Dxi;
  // Contact-point relative "velocity" v = frac [(Δx_i − Δx_j) + n × (a_i θ_i + a_j θ_j)].
  const Vec3 Ui = in.mobile_i ? Vec3(in.xi - in.xi0) : Vec3::Zero();
  const Vec3 Uj = in.mobile_j ? Vec3(in.xj - in.xj0) : Vec3::Zero();
  const Vec3 w1 = ai * in.thi + aj * in.thj;
  const Vec3 v1 = (Ui - Uj) + n.cross(w1);
  const Vec3 v = frac * v1;
  Mat3x12 Dv = Mat3x12::Zero();
  if (in.mobile_i) Dv.block<3, 3>(0, 0) += I;
  if (in.mobile_j) Dv.block<3, 3>(0, 6) -= I;
  Dv += -skew(w1) * Dn + n.cross(in.thi + in.thj) * Da;
  Dv.block<3, 3>(0, 3) += ai * skew(n);
  Dv.block<3, 3>(0, 9) += aj * skew(n);
  Dv = frac * Dv + v1 * Dfrac;
  const double vn = n.dot(v);
  const Mat3x12 Dvt = P * Dv - (n * v.transpose() + vn * I) * Dn;
  // Stored spring projected on the current tangent plane, length kept.
  Mat3x12 Ds = Dvt;
  Vec3 s = v - vn * n;
  if (in.has_history && in.history.squaredNorm() > 0) {
    const Vec3& h0 = in.history;
    const Vec3 pr = h0 - n.dot(h0) * n;
    const double p2 = pr.squaredNorm();
    if (p2 > 0) {
      const double c = std::sqrt(h0.squaredNorm() / p2);
      const Vec3 ph = pr / std::sqrt(p2);
      const Mat3x12 Dp = -(n.dot(h0) * I + n * h0.transpose()) * Dn;
      Ds += c * (I - ph * ph.transpose()) * Dp;
      s += c * pr;
    } else {
      s += pr;
    }
  }
  const double sq = std::sqrt(xn);
  const double fn = p.kn * xn * sq;
  const Row12 Dfn = 1.5 * p.kn * sq * Dxi;
  const double kt = p.kt * sq;
  const double cap = p.mu * fn;
  Mat3x12 Dfs = Mat3x12::Zero();
  Vec3 fs = Vec3::Zero();
  if (cap > 0) {
    const Vec3 trial = -kt * s;
    // The kernel's test, or the branch imposed (static_pair_force_on slips only a non-zero spring).
    if (forced ? slip : trial.squaredNorm() > cap * cap) {
      const double sn = s.norm();
      const Vec3 sh = s / sn;
      fs = -cap * sh;
      Dfs = -p.mu * sh * Dfn - (cap / sn) * (I - sh * sh.transpose()) * Ds;
      if (sliding) *sliding = true;
    } else {
      fs = trial;
      Dfs = -kt * Ds - (0.5 * p.kt / sq) * s * Dxi;
    }
  }
  const Mat3x12 DF = n * Dfn + fn * Dn + Dfs;
  const Vec3 c = n.cross(fs);
  const Mat3x12 Dc = -skew(fs) * Dn + skew(n) * Dfs;
  J.block<3, 12>(0, 0) = DF;
  J.block<3, 12>(3, 0) = -c * Da - ai * Dc;
  J.block<3, 12>(6, 0) = -c * Da - aj * Dc;
  return cf;
}

}  // namespace packrelax::contact
