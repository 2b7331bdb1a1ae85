#include "newton/implicit.hpp"

#include <Eigen/Geometry>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <sstream>

#include "contact/energy.hpp"
#include "contact/hertz_mindlin.hpp"
#include "geometry/neighbors.hpp"
#include "newton/stage1.hpp"

namespace packrelax::implicit {

void ImplicitOptions::validate() const {
  auto fail = [](const std::string& m) { throw InputError("implicit options: " + m); };
  auto pos = [&](double v, const char* name) {
    if (!(std::isfinite(v) && v > 0)) fail(std::string(name) + " must be > 0 and finite");
  };
  pos(target_force_ratio, "target_force_ratio");
  pos(skin, "skin");
  pos(max_step, "max_step");
  pos(max_rotation, "max_rotation");
  pos(inner_relative_tolerance, "inner_relative_tolerance");
  pos(sliding_tolerance, "sliding_tolerance");
  if (skin > 1.0) fail("skin must be <= 1 (in units of d)");
  if (max_outer_iterations < 0) fail("max_outer_iterations must be >= 0");
  if (max_newton_iterations < 1) fail("max_newton_iterations must be >= 1");
  if (stall_outer_iterations < 1) fail("stall_outer_iterations must be >= 1");
  if (!gravity.allFinite()) fail("gravity must be finite");
  newton.validate();
  friction.validate();
}

namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }
using Key = std::pair<Index, Index>;
using detail::PairTerm;
using detail::Stage1;

// The DEM force law at a configuration with the stored springs (updated in place: projected on
// the tangent plane and capped, exactly as the explicit route stores them).
struct StateForces {
  struct Pair {
    Key key;
    contact::ContactForce force;
    bool sliding = false;
  };
  std::vector<Pair> contacts;
  std::vector<Vec3> net_force, net_torque;
  double mean_contact_force = 0;
  double max_force_ratio = 0, mean_force_ratio = 0, max_torque_ratio = 0;
  double ratio() const { return std::max(max_force_ratio, max_torque_ratio); }
};

}  // namespace

nlohmann::json ImplicitResult::summary_json() const {
  const auto& s = summary;
  nlohmann::json j;
  j["route"] = "implicit";
  j["converged"] = s.converged;
  j["stop_reason"] = s.stop_reason;
  j["message"] = s.message;
  j["iterations"] = {{"outer", s.outer_iterations}, {"newton", s.newton_iterations},
                     {"factorizations", s.factorizations}, {"symbolic_analyses", s.symbolic_analyses},
                     {"shifted_factorizations", s.shifted_factorizations}, {"neighbor_rebuilds", s.neighbor_rebuilds}};
  j["residual"] = {{"max_force_ratio", s.max_force_ratio}, {"mean_force_ratio", s.mean_force_ratio},
                   {"max_torque_ratio", s.max_torque_ratio}};
  j["residual_history"] = s.residual_history;
  j["newton_residual_history"] = s.newton_residual_history;
  j["newton_terminations"] = s.newton_terminations;
  j["n_mobile"] = s.n_mobile;
  j["n_fixed"] = s.n_fixed;
  j["n_contacts"] = s.n_contacts;
  j["z_mean"] = s.z_mean;
  j["sliding_fraction"] = s.sliding_fraction;  // Newton: |F_t| at the cap
  j["n_sliding"] = s.n_sliding;
  j["rattlers"] = {{"frozen", s.frozen_rattlers}, {"fewer_than_two_contacts", s.underconstrained}};
  j["seconds"] = {{"stage1", s.seconds_stage1}, {"stage2", s.seconds_stage2}, {"newton", s.seconds_newton},
                  {"neighbors", s.seconds_neighbors}};
  j["scales"] = {{"force_N", s.force_scale}, {"length_m", s.length_scale}};
  if (friction) {
    const auto& f = friction->summary;
    nlohmann::json fj;
    fj["status"] = friction::to_string(f.status);
    fj["ipopt_status"] = f.ipopt_status_name;
    fj["message"] = f.message;
    fj["iterations"] = f.iterations;
    fj["seconds"] = f.seconds;
    fj["warm_started"] = f.warm_started;
    fj["max_imbalance_ratio"] = f.max_imbalance_ratio;
    fj["n_sliding"] = f.n_sliding;
    fj["sliding_fraction"] = f.n_contacts ? static_cast<double>(f.n_sliding) / static_cast<double>(f.n_contacts) : 0.0;
    nlohmann::json mob = nlohmann::json::array(), slip = nlohmann::json::array();
    for (const auto& t : f.sliding_by_mobilisation) mob.push_back({{"tolerance", t.threshold}, {"count", t.count}});
    for (const auto& t : f.sliding_by_slip_ratio) slip.push_back({{"threshold", t.threshold}, {"count", t.count}});
    fj["sliding_by_mobilisation"] = mob;
    fj["sliding_by_slip_ratio"] = slip;
    if (f.diagnosed) fj["least_imbalance_ratio"] = f.least_imbalance_ratio;
    j["friction_stage"] = fj;
  }
  return j;
}

ImplicitResult relax_implicit(const Packing& packing, const Material& material, const ImplicitOptions& opt,
                              const TangentialHistory* carry_over) {
  opt.validate();
  material.validate();
  const std::size_t n = packing.size();
  if (packing.mobility.size() != n) throw InputError("implicit: the packing has no mobile/fixed selection");
  const double d = packing.nominal_diameter > 0 ? packing.nominal_diameter : material.bead_diameter;
  const double R = 0.5 * d;
  const double mass = material.bead_mass(d);
  const Vec3 mg = mass * opt.gravity;
  const auto pp = contact::pair_properties(material, R, R, mass, 0.0, contact::DampingOptions::none());
  const double F0 = mg.norm() > 0 ? mg.norm() : pp.kn * std::pow(d, 1.5) * 1e-9;
  const auto t_start = Clock::now();

  ImplicitResult res;
  ImplicitSummary& S = res.summary;
  S.force_scale = F0;
  S.length_scale = d;
  std::vector<bool> fixed(n);
  for (std::size_t i = 0; i < n; ++i) {
    fixed[i] = packing.mobility[i] == Mobility::Fixed;
    (fixed[i] ? S.n_fixed : S.n_mobile)++;
  }
  // Centroid-relative SI positions (halves the round-off of overlaps, see the header).
  Vec3 centroid = Vec3::Zero();
  for (const auto& x : packing.centres) centroid += x;
  if (n > 0) centroid /= static_cast<double>(n);
  std::vector<Vec3> X(n);
  for (std::size_t i = 0; i < n; ++i) X[i] = packing.centres[i] - centroid;

  std::map<Key, Vec3> springs;
  if (carry_over) springs = carry_over->springs;
  std::vector<bool> frozen(n, false);
  std::vector<NeighborPair> pairs;

  auto state_forces = [&](bool update_springs) {
    StateForces st;
    st.net_force.assign(n, Vec3::Zero());
    st.net_torque.assign(n, Vec3::Zero());
    for (std::size_t i = 0; i < n; ++i)
      if (!fixed[i]) st.net_force[i] = mg;
    std::map<Key, Vec3> kept;
    for (const auto& p : pairs) {
      const Key key{p.i, p.j};
      contact::ContactHistory h;
      if (auto it = springs.find(key); it != springs.end()) h.spring = it->second;
      const auto cf = contact::hertz_mindlin_step(pp, X[p.i], X[p.j], Vec3::Zero(), Vec3::Zero(), Vec3::Zero(),
                                                  Vec3::Zero(), 0.0, h);
      if (!cf.in_contact) continue;
      kept[key] = h.spring;
      const bool sl = pp.mu > 0 && cf.tangential_force.norm() >= pp.mu * cf.normal_force_elastic * (1.0 - opt.sliding_tolerance);
      st.contacts.push_back({key, cf, sl});
      st.net_force[p.i] += cf.force_on_i;
      st.net_force[p.j] -= cf.force_on_i;
      st.net_torque[p.i] += cf.torque_on_i;
      st.net_torque[p.j] += cf.torque_on_j;
      st.mean_contact_force += cf.force_on_i.norm();
    }
    if (update_springs) springs.swap(kept);
    st.mean_contact_force = st.contacts.empty() ? F0 : st.mean_contact_force / static_cast<double>(st.contacts.size());
    std::size_t na = 0;
    for (std::size_t i = 0; i < n; ++i) {
      if (fixed[i] || frozen[i]) continue;
      const double fr = st.net_force[i].norm() / st.mean_contact_force;
      st.max_force_ratio = std::max(st.max_force_ratio, fr);
      st.mean_force_ratio += fr;
      st.max_torque_ratio = std::max(st.max_torque_ratio, st.net_torque[i].norm() / (R * st.mean_contact_force));
      ++na;
    }
    if (na) st.mean_force_ratio /= static_cast<double>(na);
    return st;
  };

  StateForces st;
  double best = std::numeric_limits<double>::infinity();
  int no_improve = 0;
  std::ostringstream msg;
  S.stop_reason = "max_outer_iterations";
  for (int outer = 0;; ++outer) {
    // --- contact candidates and rattlers ---
    auto t0 = Clock::now();
    pairs.clear();
    if (n >= 2) {
      for (const auto& p : find_pairs_within(X, d + opt.skin * d))
        if (!(fixed[p.i] && fixed[p.j])) pairs.push_back(p);
    }
    ++S.neighbor_rebuilds;
    std::vector<int> partners(n, 0);
    for (const auto& p : pairs) {
      ++partners[p.i];
      ++partners[p.j];
    }
    for (std::size_t i = 0; i < n; ++i) {
      frozen[i] = !fixed[i] && partners[i] == 0;
      if (frozen[i] && opt.rattlers == RattlerPolicy::Error)
        throw InputError("implicit: mobile sphere " + std::to_string(packing.ids.empty() ? static_cast<std::int64_t>(i) : packing.ids[i]) +
                         " has no neighbour within reach (rattler)");
    }
    S.seconds_neighbors += since(t0);

    // --- true residual at the reference ---
    st = state_forces(true);
    const double r_true = st.ratio();
    S.residual_history.push_back(r_true);
    S.outer_iterations = outer;
    if (r_true <= opt.target_force_ratio) {
      S.converged = true;
      S.stop_reason = "converged";
      msg << "force and torque ratios " << st.max_force_ratio << ", " << st.max_torque_ratio << " <= target "
          << opt.target_force_ratio << " after " << outer << " outer iterations";
      break;
    }
    if (r_true < best * (1.0 - 1e-3)) {
      best = r_true;
      no_improve = 0;
    } else if (++no_improve >= opt.stall_outer_iterations) {
      S.stop_reason = "stalled";
      msg << "true residual stuck at " << best << " (target " << opt.target_force_ratio << ") for "
          << opt.stall_outer_iterations << " outer iterations";
      break;
    }
    if (outer >= opt.max_outer_iterations) {
      msg << "reached max_outer_iterations = " << opt.max_outer_iterations << " with residual " << r_true;
      break;
    }

    // --- the lagged potential of this outer iteration ---
    Stage1 obj;
    std::vector<int> dof(n, -1);
    std::vector<Index> sphere_of;
    for (std::size_t i = 0; i < n; ++i) {
      if (fixed[i] || frozen[i]) continue;
      dof[i] = 6 * static_cast<int>(sphere_of.size());
      sphere_of.push_back(static_cast<Index>(i));
      obj.weight.push_back(mg / F0);
    }
    obj.kn = pp.kn * std::pow(d, 1.5) / F0;
    obj.rsum = 1.0;
    obj.lever = R / d;
    obj.mean_force = st.mean_contact_force / F0;
    obj.max_u = opt.max_step;
    obj.max_theta = opt.max_rotation;
    obj.rebuild_u = 0.25 * opt.skin;
    obj.max_u = std::min(obj.max_u, obj.rebuild_u);
    for (const auto& p : pairs) {
      PairTerm t;
      t.i = p.i;
      t.j = p.j;
      t.dof_i = dof[p.i];
      t.dof_j = dof[p.j];
      if (t.dof_i < 0 && t.dof_j < 0) continue;
      t.D = (X[p.i] - X[p.j]) / d;
      const Key key{p.i, p.j};
      if (auto it = springs.find(key); it != springs.end()) {  // in contact at the reference
        t.lagged = true;
        t.lag = contact::lag_from_contact(pp, X[p.i], X[p.j], it->second);
        t.lag.lever_i /= d;
        t.lag.lever_j /= d;
        t.lag.stiffness *= d / F0;
        t.lag.normal_force /= F0;
        t.lag.spring0 /= d;
      }
      obj.terms.push_back(t);
    }

    // --- inner Newton ---
    newton::NewtonOptions no = opt.newton;
    no.max_iterations = opt.max_newton_iterations;
    no.residual_tolerance = std::max(0.1 * opt.target_force_ratio, opt.inner_relative_tolerance * r_true);
    newton::Vector x = newton::Vector::Zero(obj.size());
    t0 = Clock::now();
    const newton::NewtonSummary ns = newton::minimize(obj, x, no);
    S.seconds_newton += since(t0);
    S.newton_iterations += ns.iterations;
    S.factorizations += ns.factorizations;
    S.symbolic_analyses += ns.symbolic_analyses;
    S.shifted_factorizations += ns.shifted_factorizations;
    S.newton_residual_history.insert(S.newton_residual_history.end(), ns.residual_history.begin(),
                                     ns.residual_history.end());
    S.newton_terminations.push_back(newton::to_string(ns.termination));
    if (ns.termination == newton::Termination::NonFinite || ns.termination == newton::Termination::FactorizationFailed) {
      S.stop_reason = std::string("newton_failed: ") + newton::to_string(ns.termination);
      msg << "inner Newton failed at outer iteration " << outer << ": " << ns.message;
      break;
    }
    // --- move the reference; springs become s(u, θ) (projected and capped at the next reference) ---
    for (const auto& t : obj.terms) {
      const contact::Vec12 q = Stage1::q_of(x, t);
      if (t.lagged) {
        springs[{t.i, t.j}] = contact::tangential_displacement(t.lag, q) * d;
        continue;
      }
      // A contact that formed during this inner solve: its history starts at first touch. Along the
      // (linearised) straight path of the step, touch happens when the normal approach has closed
      // the initial gap g0; the spring is the tangential relative displacement of the contact points
      // after that, i.e. the fraction ξ1 / (g0 + ξ1) of the whole step's tangential displacement.
      const Vec3 D1 = t.D + (q.segment<3>(0) - q.segment<3>(6));
      const double xi1 = 1.0 - D1.norm(), g0 = t.D.norm() - 1.0;
      if (!(xi1 > 0)) continue;
      contact::TangentialLag lag;
      lag.normal = t.D.normalized();
      lag.lever_i = lag.lever_j = R / d;
      const double frac = xi1 / (std::max(g0, 0.0) + xi1);
      springs[{t.i, t.j}] = frac * contact::tangential_displacement(lag, q) * d;
    }
    for (std::size_t b = 0; b < sphere_of.size(); ++b) X[sphere_of[b]] += d * Vec3(x.segment<3>(6 * b));
  }

  // --- final state from the last evaluation (springs already projected and capped there) ---
  S.message = msg.str();
  S.max_force_ratio = st.max_force_ratio;
  S.mean_force_ratio = st.mean_force_ratio;
  S.max_torque_ratio = st.max_torque_ratio;
  StaticState& out = res.state;
  out.ids = packing.ids;
  if (out.ids.empty())
    for (std::size_t i = 0; i < n; ++i) out.ids.push_back(static_cast<std::int64_t>(i + 1));
  out.positions.resize(n);
  for (std::size_t i = 0; i < n; ++i) out.positions[i] = fixed[i] ? packing.centres[i] : Vec3(X[i] + centroid);  // fixed: bit-exact
  out.initial_positions = packing.centres;
  out.radii.assign(n, R);
  out.mobility = packing.mobility;
  out.net_force = st.net_force;
  out.net_torque = st.net_torque;
  out.diameter = d;
  out.material = material;
  out.gravity = opt.gravity;
  out.route = "implicit";
  out.has_forces = true;
  std::vector<int> ncont(n, 0);
  for (const auto& c : st.contacts) {
    ContactRecord rec;
    rec.i = c.key.first;
    rec.j = c.key.second;
    rec.overlap = c.force.overlap;
    rec.normal = c.force.normal;
    rec.normal_force = c.force.normal_force;
    rec.tangential_force = c.force.tangential_force;
    const double cap = pp.mu * c.force.normal_force_elastic;
    rec.mobilisation = cap > 0 ? std::min(1.0, c.force.tangential_force.norm() / cap) : 0.0;
    rec.sliding = c.sliding;
    rec.with_fixed = fixed[rec.i] || fixed[rec.j];
    out.contacts.push_back(rec);
    ++ncont[rec.i];
    ++ncont[rec.j];
    S.n_sliding += c.sliding;
  }
  S.n_contacts = out.contacts.size();
  S.sliding_fraction = S.n_contacts ? static_cast<double>(S.n_sliding) / static_cast<double>(S.n_contacts) : 0.0;
  double zsum = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (fixed[i]) continue;
    zsum += ncont[i];
    if (frozen[i]) S.frozen_rattlers.push_back(static_cast<Index>(i));
    else if (ncont[i] < 2) S.underconstrained.push_back(static_cast<Index>(i));
  }
  S.z_mean = S.n_mobile ? zsum / static_cast<double>(S.n_mobile) : 0.0;
  res.history.springs = springs;
  S.seconds_stage1 = since(t_start);

  // --- stage 2: Ipopt at the stage-1 geometry, warm-started from the stage-1 forces ---
  if (opt.friction_stage == FrictionStage::On) {
    const auto t2 = Clock::now();
    friction::FrictionProblem fp;
    fp.centres = X;  // centroid-relative: same lever arms, better round-off
    fp.balance.resize(n);
    fp.external_force.assign(n, Vec3::Zero());
    for (std::size_t i = 0; i < n; ++i) {
      const bool bal = !fixed[i] && !frozen[i];
      fp.balance[i] = bal ? friction::BalanceMode::ForceAndTorque : friction::BalanceMode::Fixed;
      if (bal) fp.external_force[i] = mg;
    }
    fp.length_scale = d;
    for (const auto& c : st.contacts) {
      friction::FrictionContact fc;
      fc.i = c.key.first;
      fc.j = c.key.second;
      fc.normal = c.force.normal;
      fc.point = X[fc.i] - (R - 0.5 * c.force.overlap) * fc.normal;
      fc.normal_stiffness = pp.kn;
      fc.tangential_stiffness = pp.kt * std::sqrt(c.force.overlap);
      fc.friction = pp.mu;
      fp.contacts.push_back(fc);
      fp.initial_forces.push_back(c.force.force_on_i);
    }
    res.friction = friction::solve_friction(fp, opt.friction);
    S.seconds_stage2 = since(t2);
  }
  return res;
}

}  // namespace packrelax::implicit
