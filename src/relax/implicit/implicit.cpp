#include "relax/implicit/implicit.hpp"

#include <Eigen/Geometry>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <ostream>
#include <sstream>
#include <stdexcept>

#include "contact/energy.hpp"
#include "contact/hertz_mindlin.hpp"
#include "geometry/neighbors.hpp"
#include "model/progress_rate.hpp"
#include "contact/static_law.hpp"
#include "newton/linear.hpp"
#include "newton/sparse_lu.hpp"
#include "relax/implicit/stage1.hpp"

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
  if (!(step_damping >= 0 && std::isfinite(step_damping))) fail("step_damping must be >= 0");
  if (!(lag_relaxation > 0 && lag_relaxation <= 1)) fail("lag_relaxation must lie in (0, 1]");
  if (!(lag_relaxation_min > 0 && lag_relaxation_min <= lag_relaxation)) fail("lag_relaxation_min must lie in (0, lag_relaxation]");
  if (skin > 1.0) fail("skin must be <= 1 (in units of d)");
  if (max_outer_iterations < 0) fail("max_outer_iterations must be >= 0");
  if (!(std::isfinite(max_wall_seconds) && max_wall_seconds >= 0)) fail("max_wall_seconds must be finite and >= 0");
  if (max_newton_iterations < 1) fail("max_newton_iterations must be >= 1");
  if (stall_outer_iterations < 1) fail("stall_outer_iterations must be >= 1");
  if (load_steps < 1) fail("load_steps must be >= 1");
  if (!(load_step_tolerance >= 0 && std::isfinite(load_step_tolerance))) fail("load_step_tolerance must be >= 0 (0 = target)");
  if (rattler_patience < 1) fail("rattler_patience must be >= 1");
  if (polish != ConsistentPolish::Off && polish != ConsistentPolish::Auto) fail("unknown polish mode");
  if (!(polish_contraction > 0 && polish_contraction <= 1)) fail("polish_contraction must lie in (0, 1]");
  if (!(polish_start_ratio >= 0 && std::isfinite(polish_start_ratio))) fail("polish_start_ratio must be >= 0");
  if (max_polish_iterations < 1) fail("max_polish_iterations must be >= 1");
  if (polish_cooldown < 0) fail("polish_cooldown must be >= 0");
  if (polish_watchdog_steps < 0) fail("polish_watchdog_steps must be >= 0");
  if (pseudo_transient != PseudoTransient::Off && pseudo_transient != PseudoTransient::On &&
      pseudo_transient != PseudoTransient::Auto)
    fail("unknown pseudo_transient mode");
  if (pseudo_transient == PseudoTransient::On && load_steps != 1)
    fail("pseudo_transient On is a load path of its own: it needs load_steps = 1");
  if (!(transient_switch_ratio > 0 && std::isfinite(transient_switch_ratio))) fail("transient_switch_ratio must be > 0");
  if (max_transient_steps < 0) fail("max_transient_steps must be >= 0");
  if (transient_stall_steps < 1) fail("transient_stall_steps must be >= 1");
  pos(transient_initial_drag, "transient_initial_drag");
  pos(transient_max_step, "transient_max_step");
  if (!(transient_reject_growth > 1 && std::isfinite(transient_reject_growth))) fail("transient_reject_growth must be > 1");
  if (!(transient_creep_factor > 0 && transient_creep_factor < 1)) fail("transient_creep_factor must lie in (0, 1)");
  pos(transient_krylov_tolerance, "transient_krylov_tolerance");
  if (transient_krylov_iterations < 0) fail("transient_krylov_iterations must be >= 0");
  if (transient_restarts < 0) fail("transient_restarts must be >= 0");
  if (!(transient_overshoot >= 0 && std::isfinite(transient_overshoot))) fail("transient_overshoot must be >= 0");
  if (!(polish_max_ratio > 0)) fail("polish_max_ratio must be > 0");
  if (!(patch_fraction >= 0 && patch_fraction < 1)) fail("patch_fraction must lie in [0, 1)");
  if (polish_krylov_iterations < 0) fail("polish_krylov_iterations must be >= 0");
  pos(polish_krylov_tolerance, "polish_krylov_tolerance");
  pos(patch_radius, "patch_radius");
  if (patch_rounds < 0) fail("patch_rounds must be >= 0");
  if (polish_branches != PolishBranches::Kernel && polish_branches != PolishBranches::ActiveSet)
    fail("unknown polish_branches mode");
  if (rattlers != RattlerPolicy::FreezeIsolated && rattlers != RattlerPolicy::Error &&
      rattlers != RattlerPolicy::FreezeUnderconstrained)
    fail("unknown rattler policy");
  if (!gravity.allFinite()) fail("gravity must be finite");
  newton.validate();
  friction.validate();
}

const char* to_string(RattlerPolicy p) {
  switch (p) {
    case RattlerPolicy::FreezeIsolated: return "freeze_isolated";
    case RattlerPolicy::Error: return "error";
    case RattlerPolicy::FreezeUnderconstrained: return "freeze_underconstrained";
  }
  return "?";
}

const char* to_string(PolishBranches b) {
  switch (b) {
    case PolishBranches::Kernel: return "kernel";
    case PolishBranches::ActiveSet: return "active_set";
  }
  return "?";
}

nlohmann::json ImplicitOptions::to_json() const {
  nlohmann::json j;
  j["target_force_ratio"] = target_force_ratio;
  j["load_steps"] = load_steps;
  j["load_step_tolerance"] = load_step_tolerance;
  j["max_outer_iterations"] = max_outer_iterations;
  j["max_wall_seconds"] = max_wall_seconds;
  j["max_newton_iterations"] = max_newton_iterations;
  j["inner_relative_tolerance"] = inner_relative_tolerance;
  j["skin_d"] = skin;
  j["max_step_d"] = max_step;
  j["max_rotation_rad"] = max_rotation;
  j["step_damping"] = step_damping;
  j["lag_relaxation_mode"] = lag_relaxation_mode == LagRelaxation::None ? "none" : lag_relaxation_mode == LagRelaxation::Fixed ? "fixed" : "aitken";
  j["lag_relaxation"] = lag_relaxation;
  j["lag_relaxation_min"] = lag_relaxation_min;
  j["stall_outer_iterations"] = stall_outer_iterations;
  j["gravity_m_s2"] = {gravity.x(), gravity.y(), gravity.z()};
  j["rattlers"] = to_string(rattlers);
  j["rattler_patience"] = rattler_patience;
  j["friction_stage"] = friction_stage == FrictionStage::Off ? "off" : friction_stage == FrictionStage::On ? "on" : "always";
  j["sliding_tolerance"] = sliding_tolerance;
  j["polish"] = polish == ConsistentPolish::Off ? "off" : "auto";
  j["polish_contraction"] = polish_contraction;
  j["polish_start_ratio"] = polish_start_ratio;
  j["max_polish_iterations"] = max_polish_iterations;
  j["polish_cooldown"] = polish_cooldown;
  j["polish_watchdog_steps"] = polish_watchdog_steps;
  j["polish_max_ratio"] = polish_max_ratio;
  j["polish_branches"] = to_string(polish_branches);
  j["patch_fraction"] = patch_fraction;
  j["polish_krylov_iterations"] = polish_krylov_iterations;
  j["polish_krylov_tolerance"] = polish_krylov_tolerance;
  j["patch_radius_d"] = patch_radius;
  j["patch_rounds"] = patch_rounds;
  j["pseudo_transient"] = pseudo_transient == PseudoTransient::Off ? "off" : pseudo_transient == PseudoTransient::On ? "on" : "auto";
  j["transient_switch_ratio"] = transient_switch_ratio;
  j["max_transient_steps"] = max_transient_steps;
  j["transient_stall_steps"] = transient_stall_steps;
  j["transient_initial_drag"] = transient_initial_drag;
  j["transient_max_step_d"] = transient_max_step;
  j["transient_reject_growth"] = transient_reject_growth;
  j["transient_creep_factor"] = transient_creep_factor;
  j["transient_krylov_tolerance"] = transient_krylov_tolerance;
  j["transient_krylov_iterations"] = transient_krylov_iterations;
  j["transient_restarts"] = transient_restarts;
  j["transient_overshoot"] = transient_overshoot;
  j["linear_solver"] = newton.linear_solver == newton::LinearSolver::CholmodSupernodal ? "cholmod_supernodal_llt" : "eigen_simplicial_ldlt";
  j["friction"] = {{"tolerance", friction.tolerance}, {"constraint_tolerance", friction.constraint_tolerance},
                   {"feasibility_threshold", friction.feasibility_threshold}, {"max_iterations", friction.max_iterations},
                   {"mobilisation_tolerance", friction.mobilisation_tolerance},
                   {"slip_ratio_threshold", friction.slip_ratio_threshold}};
  return j;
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
    Vec3 spring = Vec3::Zero();  // capped spring at this state (the history if committed)
  };
  std::vector<Pair> contacts;
  std::vector<Vec3> net_force, net_torque;
  double mean_contact_force = 0;
  double max_force_ratio = 0, mean_force_ratio = 0, max_torque_ratio = 0;
  double ratio() const { return std::max(max_force_ratio, max_torque_ratio); }
};

// The unknowns of a Newton system: 6 per active sphere (mobile, not frozen), in index order.
// dof[i] is the first unknown of sphere i (-1 if inactive); sphere_of[b] the sphere of block b.
struct ActiveDofs {
  std::vector<int> dof;
  std::vector<Index> sphere_of;
  Eigen::Index size() const { return 6 * static_cast<Eigen::Index>(sphere_of.size()); }
};
template <class Inactive>
ActiveDofs number_active_spheres(std::size_t n, Inactive inactive) {
  ActiveDofs a;
  a.dof.assign(n, -1);
  for (std::size_t i = 0; i < n; ++i) {
    if (inactive(i)) continue;
    a.dof[i] = 6 * static_cast<int>(a.sphere_of.size());
    a.sphere_of.push_back(static_cast<Index>(i));
  }
  return a;
}

}  // namespace

nlohmann::json ImplicitResult::summary_json() const {
  const auto& s = summary;
  nlohmann::json j;
  j["route"] = "implicit";
  j["converged"] = s.converged;
  j["stop_reason"] = s.stop_reason;
  j["message"] = s.message;
  j["iterations"] = {{"outer", s.outer_iterations}, {"newton", s.newton_iterations},
                     {"load_steps", s.load_steps}, {"outer_per_load_step", s.outer_iterations_per_load_step},
                     {"factorizations", s.factorizations}, {"symbolic_analyses", s.symbolic_analyses},
                     {"shifted_factorizations", s.shifted_factorizations}, {"neighbor_rebuilds", s.neighbor_rebuilds}};
  j["residual"] = {{"max_force_ratio", s.max_force_ratio}, {"mean_force_ratio", s.mean_force_ratio},
                   {"max_torque_ratio", s.max_torque_ratio}, {"target_force_ratio", options.target_force_ratio}};
  j["residual_history"] = s.residual_history;
  j["consistent_polish"] = {{"passes", s.polish_passes}, {"failed_passes", s.failed_polish_passes},
                            {"iterations", s.polish_iterations}, {"factorizations", s.polish_factorizations},
                            {"seconds", s.seconds_polish}, {"residual_history", s.polish_residual_history},
                            {"terminations", s.polish_terminations},
                            {"branches", to_string(options.polish_branches)},
                            {"branch_changes", s.polish_branch_changes},
                            {"krylov_iterations", s.polish_krylov_iterations},
                            {"linear_solver", newton::SparseLu::name()}};
  j["local_patches"] = {{"fraction", options.patch_fraction}, {"radius_d", options.patch_radius}, {"rounds", s.patch_rounds},
                        {"spheres", s.patch_spheres}, {"seconds", s.seconds_patches}};
  j["pseudo_transient"] = {{"used", s.transient_used}, {"steps", s.transient_steps}, {"rejected_steps", s.transient_rejections},
                           {"factorizations", s.transient_factorizations}, {"krylov_iterations", s.transient_krylov_iterations},
                           {"restarts", s.transient_restarts}, {"overshoot_rejections", s.transient_overshoots},
                           {"terminations", s.transient_terminations},
                           {"seconds", s.seconds_transient}};
  {
    nlohmann::json w = nlohmann::json::array();
    for (const auto& q : s.worst_spheres)
      w.push_back({{"index", q.index}, {"id", q.id}, {"force_ratio", q.force_ratio}, {"torque_ratio", q.torque_ratio},
                   {"contacts", q.contacts}, {"sliding", q.sliding}});
    j["worst_spheres"] = w;
  }
  j["residual_seconds"] = s.residual_seconds;
  j["lag_relaxation_history"] = s.lag_relaxation_history;
  j["newton_residual_history"] = s.newton_residual_history;
  j["newton_terminations"] = s.newton_terminations;
  j["n_mobile"] = s.n_mobile;
  j["n_fixed"] = s.n_fixed;
  j["n_contacts"] = s.n_contacts;
  j["z_mean"] = s.z_mean;
  j["sliding_fraction"] = s.sliding_fraction;  // Newton: |F_t| at the cap
  j["n_sliding"] = s.n_sliding;
  j["q"] = {{"newton", s.sliding_fraction}, {"ipopt", nullptr}};
  if (friction && friction->ok() && friction->summary.n_contacts)
    j["q"]["ipopt"] = static_cast<double>(friction->summary.n_sliding) / static_cast<double>(friction->summary.n_contacts);
  j["rattlers"] = {{"policy", to_string(options.rattlers)},
                   {"frozen", s.frozen_rattlers},
                   {"frozen_few_contacts", s.frozen_few_contacts},
                   {"fewer_than_two_contacts", s.underconstrained}};
  j["seconds"] = {{"total", s.seconds_total}, {"stage1", s.seconds_stage1}, {"stage2", s.seconds_stage2},
                  {"transient", s.seconds_transient},
                  {"newton", s.seconds_newton}, {"factorize", s.seconds_factorize}, {"residual", s.seconds_residual},
                  {"neighbors", s.seconds_neighbors}};
  j["scales"] = {{"force_N", s.force_scale}, {"length_m", s.length_scale}};
  j["options"] = options.to_json();
  const Material& m = state.material;
  j["material"] = {{"name", m.name}, {"youngs_modulus_Pa", m.youngs_modulus}, {"poisson_ratio", m.poisson_ratio},
                   {"density_kg_m3", m.density}, {"friction", m.friction}, {"bead_diameter_m", state.diameter}};
  if (!friction) j["friction_stage"] = {{"status", s.friction_stage}};
  if (friction) {
    const auto& f = friction->summary;
    nlohmann::json fj;
    fj["status"] = friction::to_string(f.status);
    fj["ipopt_status"] = f.ipopt_status_name;
    fj["message"] = f.message;
    fj["iterations"] = f.iterations;
    fj["seconds"] = f.seconds;
    fj["warm_started"] = f.warm_started;
    fj["warm_start"] = friction::to_string(options.friction.warm_start);
    fj["start_choice"] = f.start_choice;
    fj["initial_force_scale_F0"] = f.initial_force_scale;
    fj["attempts"] = f.attempts;
    fj["kkt_ordering"] = friction::to_string(options.friction.ordering);
    fj["cone_curvature"] = friction::to_string(options.friction.cone_curvature);
    fj["cone_smoothing_F0"] = options.friction.cone_smoothing;
    fj["dependent_balance_rows"] = f.dependent_rows;
    {
      nlohmann::json ids = nlohmann::json::array();
      for (const Index i : f.reduced_spheres)
        ids.push_back(static_cast<std::size_t>(i) < state.ids.size() ? state.ids[i] : static_cast<std::int64_t>(i));
      fj["spheres_with_dependent_rows"] = ids;
    }
    if (f.attempts > 1) fj["first_attempt"] = {{"ipopt_status", f.first_attempt_status}, {"iterations", f.first_attempt_iterations}};
    nlohmann::json log = nlohmann::json::array();
    for (const auto& at : f.attempt_log)
      log.push_back({{"start", at.start},
                     {"ipopt_status", at.ipopt_status},
                     {"iterations", at.iterations},
                     {"seconds", at.seconds},
                     {"hessian_evaluations", at.hessian_evaluations},
                     {"hessians_with_positive_cone_multipliers", at.positive_multiplier_hessians}});
    fj["attempt_log"] = log;
    fj["force_scale_N"] = f.force_scale;
    fj["complementary_energy_J"] = f.complementary_energy;
    {  // the history-free network carries no trapped (self-)stress: compare with the stage-1 forces
      double fn = 0;
      for (const auto& c : friction->forces) fn += c.normal;
      fj["mean_normal_force_N"] = friction->forces.empty() ? 0.0 : fn / static_cast<double>(friction->forces.size());
    }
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
  contact::PairProperties pp_trial = pp;  // no Coulomb cap: the kernel returns the trial spring
  pp_trial.mu = std::numeric_limits<double>::infinity();
  const double F0 = mg.norm() > 0 ? mg.norm() : pp.kn * std::pow(d, 1.5) * 1e-9;
  const auto t_start = Clock::now();
  const int K = opt.load_steps;
  const bool patches = opt.patch_fraction > 0 && pp.mu > 0;  // local patches (see patch_round)

  ImplicitResult res;
  res.options = opt;
  res.options.progress = nullptr;
  res.options.on_progress = nullptr;
  res.options.friction.progress = nullptr;
  ImplicitSummary& S = res.summary;
  S.force_scale = F0;
  S.length_scale = d;
  S.load_steps = K;
  std::vector<bool> fixed(n);
  for (std::size_t i = 0; i < n; ++i) {
    fixed[i] = packing.mobility[i] == Mobility::Fixed;
    (fixed[i] ? S.n_fixed : S.n_mobile)++;
  }
  auto id_of = [&](std::size_t i) {
    return packing.ids.size() == n ? packing.ids[i] : static_cast<std::int64_t>(i);
  };
  // Centroid-relative SI positions (halves the round-off of overlaps, see the header).
  Vec3 centroid = Vec3::Zero();
  for (const auto& x : packing.centres) centroid += x;
  if (n > 0) centroid /= static_cast<double>(n);
  std::vector<Vec3> X(n);
  for (std::size_t i = 0; i < n; ++i) X[i] = packing.centres[i] - centroid;
  // Load-step start: geometry, committed springs; rotations since the step start.
  std::vector<Vec3> Xn = X, theta(n, Vec3::Zero());
  std::map<Key, Vec3> springs_n;
  if (carry_over) springs_n = carry_over->springs;
  std::vector<bool> isolated(n, false), frozen_few(n, false);
  auto frozen = [&](std::size_t i) { return isolated[i] || frozen_few[i]; };
  auto inactive = [&](std::size_t i) { return fixed[i] || frozen(i); };
  // Why the solve must stop, once it must (sticky: a stop request is not withdrawn by the next poll).
  const char* stop_cause = nullptr;
  auto out_of_time = [&] {
    if (!stop_cause && opt.stop_requested && opt.stop_requested()) stop_cause = "interrupted";
    if (!stop_cause && opt.max_wall_seconds > 0 && since(t_start) >= opt.max_wall_seconds) stop_cause = "wall_time_limit";
    return stop_cause != nullptr;
  };
  std::vector<NeighborPair> pairs;

  // Contact candidates (pairs within d + skin, fixed–fixed excluded) and isolated rattlers.
  auto rebuild_pairs = [&]() {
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
      isolated[i] = !fixed[i] && partners[i] == 0;
      if (isolated[i] && opt.rattlers == RattlerPolicy::Error)
        throw InputError("implicit: mobile sphere " + std::to_string(id_of(i)) + " has no neighbour within reach (rattler)");
    }
  };

  // The DEM kernel for one pair at the current geometry X, with the history of the step start and
  // the displacements since (fraction `frac` of them for a pair that closed during the step).
  auto pair_input = [&](const NeighborPair& p) {
    contact::StaticPairInput in;
    in.xi = X[p.i];
    in.xj = X[p.j];
    in.xi0 = Xn[p.i];
    in.xj0 = Xn[p.j];
    in.thi = theta[p.i];
    in.thj = theta[p.j];
    in.mobile_i = !fixed[p.i];
    in.mobile_j = !fixed[p.j];
    if (const auto it = springs_n.find({p.i, p.j}); it != springs_n.end()) {
      in.has_history = true;
      in.history = it->second;
    }
    return in;
  };
  auto pair_force = [&](const NeighborPair& p, const contact::PairProperties& props, Vec3& spring) {
    return contact::static_pair_force(props, pair_input(p), spring);
  };

  auto state_forces = [&](double lambda) {
    StateForces st;
    st.net_force.assign(n, Vec3::Zero());
    st.net_torque.assign(n, Vec3::Zero());
    for (std::size_t i = 0; i < n; ++i)
      if (!fixed[i]) st.net_force[i] = lambda * mg;
    for (const auto& p : pairs) {
      Vec3 spring;
      const auto cf = pair_force(p, pp, spring);
      if (!cf.in_contact) continue;
      const bool sl = pp.mu > 0 && cf.tangential_force.norm() >= pp.mu * cf.normal_force_elastic * (1.0 - opt.sliding_tolerance);
      st.contacts.push_back({{p.i, p.j}, cf, sl, spring});
      st.net_force[p.i] += cf.force_on_i;
      st.net_force[p.j] -= cf.force_on_i;
      st.net_torque[p.i] += cf.torque_on_i;
      st.net_torque[p.j] += cf.torque_on_j;
      st.mean_contact_force += cf.force_on_i.norm();
    }
    st.mean_contact_force = st.contacts.empty() ? F0 : st.mean_contact_force / static_cast<double>(st.contacts.size());
    std::size_t na = 0;
    for (std::size_t i = 0; i < n; ++i) {
      if (fixed[i] || frozen(i)) continue;
      const double fr = st.net_force[i].norm() / st.mean_contact_force;
      st.max_force_ratio = std::max(st.max_force_ratio, fr);
      st.mean_force_ratio += fr;
      st.max_torque_ratio = std::max(st.max_torque_ratio, st.net_torque[i].norm() / (R * st.mean_contact_force));
      ++na;
    }
    if (na) st.mean_force_ratio /= static_cast<double>(na);
    return st;
  };

  // FreezeUnderconstrained: freeze the unbalanced spheres with ≤ 2 force-carrying contacts.
  auto freeze_few = [&](const StateForces& st, bool mechanisms) {
    std::vector<int> nc(n, 0), nsl(n, 0);
    for (const auto& c : st.contacts) {
      ++nc[c.key.first];
      ++nc[c.key.second];
      nsl[c.key.first] += c.sliding;
      nsl[c.key.second] += c.sliding;
    }
    std::size_t count = 0;
    for (std::size_t i = 0; i < n; ++i) {
      // ≤ 2 contacts, or 3 contacts that all slide (a mechanism: the tangential forces are fixed at
      // μN along the slip, the sphere keeps sliding until its contact set changes).
      if (fixed[i] || frozen(i) || (nc[i] > 2 && !(mechanisms && nc[i] == 3 && nsl[i] == 3))) continue;
      const double fr = std::max(st.net_force[i].norm(), st.net_torque[i].norm() / R) / st.mean_contact_force;
      if (fr <= opt.target_force_ratio) continue;
      frozen_few[i] = true;
      ++count;
    }
    return count;
  };

  // The static law's residual R (scaled: force/F0, torque/(F0 R) per active sphere block, the
  // block order of `dof`) and, when `trip` is given, the triplets of K = −∂R/∂z (unknowns u/d, θ),
  // at the current X, theta with the history of the step start (Xn, springs_n).
  auto assemble_static = [&](double lambda, const std::vector<int>& dof, std::size_t nblocks, newton::Vector& r,
                             std::vector<Eigen::Triplet<double>>* trip, const std::vector<contact::SlipBranch>* branch = nullptr) {
    const double fs = 1.0 / F0, ts = 1.0 / (F0 * R);
    const Vec3 w = lambda * mg;
    const Eigen::Index N = 6 * static_cast<Eigen::Index>(nblocks);
    r.setZero(N);
    for (std::size_t b = 0; b < nblocks; ++b) r.segment<3>(6 * b) = fs * w;
    contact::Mat9x12 J;
    for (std::size_t k = 0; k < pairs.size(); ++k) {
      const auto& p = pairs[k];
      const int di = dof[p.i], dj = dof[p.j];
      if (di < 0 && dj < 0) continue;
      const auto in = pair_input(p);
      const contact::SlipBranch b = branch ? (*branch)[k] : contact::SlipBranch::Kernel;
      contact::ContactForce cf;
      if (trip) {
        cf = contact::static_pair_jacobian(pp, in, J, nullptr, b);
      } else {
        Vec3 spring;
        cf = contact::static_pair_force_on(pp, in, b, spring);
      }
      if (!cf.in_contact) continue;
      if (di >= 0) {
        r.segment<3>(di) += fs * cf.force_on_i;
        r.segment<3>(di + 3) += ts * cf.torque_on_i;
      }
      if (dj >= 0) {
        r.segment<3>(dj) -= fs * cf.force_on_i;
        r.segment<3>(dj + 3) += ts * cf.torque_on_j;
      }
      if (!trip) continue;
      // rows: (F on i, τ_i, τ_j); columns: (x_i, θ_i, x_j, θ_j). K = −∂R/∂z.
      const int cols[4] = {di, di >= 0 ? di + 3 : -1, dj, dj >= 0 ? dj + 3 : -1};
      const double cscale[4] = {d, 1.0, d, 1.0};
      struct RowBlock { int row; int src; double scale; };
      const RowBlock rows[4] = {{di, 0, fs}, {di >= 0 ? di + 3 : -1, 3, ts}, {dj, 0, -fs}, {dj >= 0 ? dj + 3 : -1, 6, ts}};
      for (const auto& rb : rows) {
        if (rb.row < 0) continue;
        for (int cb = 0; cb < 4; ++cb) {
          if (cols[cb] < 0) continue;
          for (int a = 0; a < 3; ++a)
            for (int k = 0; k < 3; ++k) {
              const double v = -rb.scale * cscale[cb] * J(rb.src + a, 3 * cb + k);
              if (v != 0.0) trip->emplace_back(rb.row + a, cols[cb] + k, v);
            }
        }
      }
    }
  };

  // ---- consistent Newton polish -----------------------------------------------------------------
  // Newton on the residual of the static law R(u, θ) = Σ kernel forces/torques + λ m g over the
  // active mobile spheres, with the exact Jacobian of contact::static_pair_jacobian (non-symmetric,
  // sparse LU). Scaled: rows force/F0 and torque/(F0 R), unknowns u/d and θ. Per-sphere
  // Levenberg–Marquardt damping as in Stage1 (vanishes with the residual) plus a tiny relative floor
  // for exactly free modes; per-sphere step limits; backtracking line search on ½‖R‖². Returns after
  // max_polish_iterations steps, at the target, when a sphere moved skin/4 (the caller rebuilds the
  // pair list), or when the line search fails.
  struct PolishOutcome {
    int iterations = 0, factorizations = 0, branch_changes = 0;
    double r_start = 0, r_end = 0;
    std::string termination;
  };
  newton::StaleLuGmres polish_solver;  // used when polish_krylov_iterations > 0
  auto polish = [&](double lambda, double target, double r_start) {
    PolishOutcome out;
    out.r_start = out.r_end = r_start;
    const ActiveDofs active = number_active_spheres(n, inactive);
    const std::vector<int>& dof = active.dof;
    const std::vector<Index>& sphere_of = active.sphere_of;
    const Eigen::Index N = active.size();
    if (N == 0) {
      out.termination = "no_active_spheres";
      return out;
    }
    // Active set (PolishBranches::ActiveSet): each pair's stick/slip branch is the kernel's choice at
    // the iterate and stays fixed through the step's Jacobian and line search, so the line search
    // minimises a smooth ‖R‖²; it is updated after every accepted step (a primal–dual active-set
    // iteration: at convergence every pair is on the branch the kernel itself takes, so the residual
    // is the true one).
    const bool active_set = opt.polish_branches == PolishBranches::ActiveSet && pp.mu > 0;
    std::vector<contact::SlipBranch> branch;
    auto classify = [&]() {
      int changed = 0;
      if (!active_set) return changed;
      branch.resize(pairs.size(), contact::SlipBranch::Kernel);
      for (std::size_t k = 0; k < pairs.size(); ++k) {
        Vec3 spring;
        bool slip = false;
        contact::static_pair_force_on(pp, pair_input(pairs[k]), contact::SlipBranch::Kernel, spring, &slip);
        const contact::SlipBranch b = slip ? contact::SlipBranch::Slip : contact::SlipBranch::Stick;
        changed += branch[k] != contact::SlipBranch::Kernel && branch[k] != b;
        branch[k] = b;
      }
      return changed;
    };
    classify();
    auto evaluate = [&](newton::Vector& r, std::vector<Eigen::Triplet<double>>* trip) {
      assemble_static(lambda, dof, sphere_of.size(), r, trip, active_set ? &branch : nullptr);
    };
    auto merit = [&](const newton::Vector& r) { return 0.5 * r.squaredNorm(); };
    const std::vector<Vec3> X_start = X;
    const double rebuild = 0.25 * opt.skin * d;
    const double max_u = std::min(opt.max_step, 0.25 * opt.skin), max_t = opt.max_rotation;
    newton::SparseLu lu;
    newton::Vector r, r_trial, delta;
    std::vector<Eigen::Triplet<double>> trip;
    bool watchdog = false;
    int wd_count = 0;
    double wd_merit = 0;
    std::vector<Vec3> wd_X, wd_th;
    out.termination = "max_polish_iterations";
    double best_in_pass = r_start;
    int flat_steps = 0;
    for (int it = 0; it < opt.max_polish_iterations; ++it) {
      if (out_of_time()) {
        out.termination = stop_cause;
        break;
      }
      trip.clear();
      evaluate(r, &trip);
      newton::SparseMatrix K(N, N);
      K.setFromTriplets(trip.begin(), trip.end());
      double dmax = 0;
      for (Eigen::Index k = 0; k < N; ++k) dmax = std::max(dmax, std::abs(K.coeff(k, k)));
      const double floor = 1e-12 * (dmax > 0 ? dmax : 1.0);
      {
        std::vector<Eigen::Triplet<double>> diag;
        for (std::size_t b = 0; b < sphere_of.size(); ++b) {
          const int k0 = static_cast<int>(6 * b);
          const double lu_ = opt.step_damping * r.segment<3>(k0).norm() / max_u + floor;
          const double lt = opt.step_damping * r.segment<3>(k0 + 3).norm() / max_t + floor;
          for (int k = 0; k < 3; ++k) {
            diag.emplace_back(k0 + k, k0 + k, lu_);
            diag.emplace_back(k0 + 3 + k, k0 + 3 + k, lt);
          }
        }
        newton::SparseMatrix Dg(N, N);
        Dg.setFromTriplets(diag.begin(), diag.end());
        K += Dg;
      }
      K.makeCompressed();
      const auto tf = Clock::now();
      if (opt.polish_krylov_iterations > 0) {
        // Inexact Newton: GMRES on the LU of an earlier polish step (refactorised when that is not
        // enough); near balance the Jacobian changes only where a contact changed branch.
        const int f0 = polish_solver.stats.factorizations, k0 = polish_solver.stats.krylov_iterations;
        const bool ok = polish_solver.solve(K, r, delta, opt.polish_krylov_tolerance, opt.polish_krylov_iterations);
        S.seconds_factorize += since(tf);
        out.factorizations += polish_solver.stats.factorizations - f0;
        S.polish_krylov_iterations += polish_solver.stats.krylov_iterations - k0;
        if (!ok) {
          out.termination = "factorization_failed";
          break;
        }
      } else {
        const bool factorized = lu.compute(K);
        S.seconds_factorize += since(tf);
        ++out.factorizations;
        if (!factorized) {
          out.termination = "factorization_failed";
          break;
        }
        delta = lu.solve(r);
      }
      if (!delta.allFinite()) {
        out.termination = "non_finite_step";
        break;
      }
      for (std::size_t b = 0; b < sphere_of.size(); ++b) {  // per-sphere step limits
        const double du = delta.segment<3>(6 * b).norm(), dt = delta.segment<3>(6 * b + 3).norm();
        if (du > max_u) delta.segment<3>(6 * b) *= max_u / du;
        if (dt > max_t) delta.segment<3>(6 * b + 3) *= max_t / dt;
      }
      const double m0 = merit(r);
      const std::vector<Vec3> X0 = X, th0 = theta;
      auto apply = [&](double a) {
        for (std::size_t b = 0; b < sphere_of.size(); ++b) {
          const Index i = sphere_of[b];
          X[i] = X0[i] + a * d * Vec3(delta.segment<3>(6 * b));
          theta[i] = th0[i] + a * Vec3(delta.segment<3>(6 * b + 3));
        }
      };
      bool accepted = false;
      double alpha = 1.0;
      for (int ls = 0; ls < 30; ++ls, alpha *= 0.5) {
        apply(alpha);
        evaluate(r_trial, nullptr);
        if (merit(r_trial) <= (1.0 - 1e-4 * alpha) * m0) {
          accepted = true;
          break;
        }
      }
      // Watchdog (Chamberlain et al.): at a kink of the law (stick/slip, contact onset) the exact
      // Newton step may raise ‖R‖ although the iteration is in the basin of quadratic convergence;
      // take up to polish_watchdog_steps full steps and keep them only if ‖R‖² then falls below the
      // value where the watchdog started.
      if (accepted && watchdog) {
        if (merit(r_trial) <= (1.0 - 1e-4) * wd_merit) {
          watchdog = false;
        } else if (++wd_count >= opt.polish_watchdog_steps) {
          accepted = false;
        }
      } else if (!accepted && opt.polish_watchdog_steps > 0) {
        if (!watchdog) {
          watchdog = true;
          wd_count = 0;
          wd_X = X0;
          wd_th = th0;
          wd_merit = m0;
          apply(1.0);
          alpha = 1.0;
          accepted = true;
        } else if (++wd_count < opt.polish_watchdog_steps) {
          apply(1.0);
          alpha = 1.0;
          accepted = true;
        }
      }
      if (!accepted) {
        X = watchdog ? wd_X : X0;
        theta = watchdog ? wd_th : th0;
        if (watchdog) S.polish_residual_history.push_back(state_forces(lambda).ratio());
        out.termination = "line_search_failed";
        break;
      }
      ++out.iterations;
      out.branch_changes += classify();
      const StateForces sf = state_forces(lambda);
      out.r_end = sf.ratio();
      S.polish_residual_history.push_back(out.r_end);
      if (out.r_end <= target) {
        out.termination = "target";
        break;
      }
      // With local patches: a pass that has not gained 10 % in 4 steps hands over to a patch round.
      if (patches) {
        if (out.r_end < 0.9 * best_in_pass) {
          best_in_pass = out.r_end;
          flat_steps = 0;
        } else if (++flat_steps >= 4) {
          out.termination = "stalled";
          break;
        }
      }
      bool moved = false;
      for (const Index i : sphere_of) moved = moved || (X[i] - X_start[i]).norm() > rebuild;
      if (moved) {
        out.termination = "rebuild";
        break;
      }
    }
    // However the pass ends (but at the target), the watchdog's full steps are kept only if they paid
    // off. A pass that stalled (patches) or ran out of time in the middle of them once handed the
    // patch round a bed at 1.3e2 from a start at 4.6e-5.
    if (watchdog && out.termination != "target") {
      evaluate(r, nullptr);
      if (merit(r) > wd_merit) {  // the watchdog's full steps did not pay off: back to where it started
        X = wd_X;
        theta = wd_th;
        out.r_end = state_forces(lambda).ratio();
      }
    }
    return out;
  };

  // Relaxation of the lagged overlap ξ̄ (→ N̄ = k_n ξ̄^{3/2}, k̄_t = k_t ξ̄^{1/2}) between outer
  // iterations: ξ̄ ← ξ̄ + ω (ξ(X) − ξ̄), ω by Aitken's Δ² (Irons–Tuck) on the vector of residuals.
  std::map<Key, double> xibar, lag_res_prev;
  double omega = opt.lag_relaxation;
  S.lag_relaxation_history.clear();

  StateForces st;
  double best = std::numeric_limits<double>::infinity();
  int no_improve = 0, step = 1, outer_in_step = 0;
  bool polishing = false;
  double best_progress = std::numeric_limits<double>::infinity();
  int no_progress = 0;
  int slow_count = 0, polish_cool = 0;
  double prev_r = 0;
  std::ostringstream msg;
  newton::Workspace workspace;
  S.stop_reason = "max_outer_iterations";

  // ---- pseudo-transient continuation: the load path from the input (see the header) -------------
  // Implicit steps of an overdamped motion, one consistent Newton step each,
  //   (K + D) δ = R,   K = −∂R/∂z at the step start (history committed there, no increment yet),
  // D = σ_i k_ref per sphere (a drag: k_ref is the median translational diagonal of K at the input),
  // the step limited per sphere (transient_max_step, max_rotation) and by the continuous-collision
  // filter for open pairs; the kernel is evaluated at the new geometry and, if ‖R‖₂ did not grow by
  // more than transient_reject_growth, the step is COMMITTED (its capped springs become the history,
  // exactly as a DEM step stores them) — else it is discarded without a trace and the drag of the
  // spheres that got worse is raised 4× (everybody's after three rejections in a row). Drag control
  // per sphere: switched evolution relaxation σ_i ← σ_i · clamp(r_i'/r_i, 0.1, 4) on the sphere's own
  // residual, and σ_i ← 0.3 σ_i (transient_creep_factor) for a sphere whose residual did not fall by
  // 10 %: a sphere that rolls or slides towards its next contact accelerates instead of creeping.
  // Ends at transient_switch_ratio ("switch"), after max_transient_steps, or when the best ratio has
  // not improved by 10 % for transient_stall_steps steps ("stalled"); the outer loop then polishes the
  // state with the history frozen at the last committed step.
  struct TransientOutcome {
    int steps = 0, rejections = 0;
    double r_start = 0, r_end = 0;
    std::string termination;
  };
  auto residual_norm = [&](const StateForces& sf) {
    double s2 = 0;
    for (std::size_t i = 0; i < n; ++i) {
      if (fixed[i] || frozen(i)) continue;
      s2 += sf.net_force[i].squaredNorm() / (F0 * F0) + sf.net_torque[i].squaredNorm() / (F0 * F0 * R * R);
    }
    return std::sqrt(s2);
  };
  auto sphere_residual = [&](const StateForces& sf, std::size_t i) {
    return std::sqrt(sf.net_force[i].squaredNorm() / (F0 * F0) + sf.net_torque[i].squaredNorm() / (F0 * F0 * R * R));
  };
  // The kernel's capped springs at the current geometry become the history; the step starts here.
  auto commit = [&](const StateForces& sf) {
    springs_n.clear();
    for (const auto& c : sf.contacts) springs_n[c.key] = c.spring;
    Xn = X;
    std::fill(theta.begin(), theta.end(), Vec3::Zero());
  };
  // The fields of a progress report common to the pseudo-transient steps and the outer iterations.
  auto progress_at = [&](const StateForces& sf) {
    ImplicitProgress pr;
    pr.newton_iterations = S.newton_iterations;
    pr.max_force_ratio = sf.max_force_ratio;
    pr.max_torque_ratio = sf.max_torque_ratio;
    pr.mean_force_ratio = sf.mean_force_ratio;
    pr.target_force_ratio = opt.target_force_ratio;
    pr.n_contacts = sf.contacts.size();
    for (std::size_t i = 0; i < n; ++i) pr.n_frozen += frozen(i);
    pr.elapsed_seconds = since(t_start);
    return pr;
  };
  newton::StaleLuGmres transient_solver;
  // Rates and ETAs of the progress lines (model/progress_rate.hpp): a fit of ln(ratio) over the last
  // 30 s of pseudo-transient steps (ETA to the switch ratio), and of outer iterations (to the target).
  ProgressRate transient_rate(30.0), outer_rate(30.0);
  double k_ref = 0;
  std::vector<double> drag(n, opt.transient_initial_drag);
  // record_start: the starting reference is not yet in residual_history (it is after an outer iteration).
  auto transient = [&](double switch_ratio, int max_steps, bool record_start) {
    TransientOutcome out;
    const auto t_tr = Clock::now();
    const int facts0 = transient_solver.stats.factorizations;
    const int kry0 = transient_solver.stats.krylov_iterations;
    rebuild_pairs();
    std::vector<Vec3> X_list = X;
    StateForces cur = state_forces(1.0);
    double rn = residual_norm(cur);
    out.r_start = out.r_end = cur.ratio();
    double best = out.r_end;
    int since_best = 0, rejected_in_row = 0;
    std::vector<Eigen::Triplet<double>> trip;
    newton::Vector r, delta, dvec;
    out.termination = "max_transient_steps";
    // One residual_history entry and progress report per reference (the final line only prints).
    auto report = [&](bool record, bool force_line) {
      if (record) {
        S.residual_history.push_back(cur.ratio());
        S.residual_seconds.push_back(since(t_start));
      }
      if (!(opt.progress || opt.on_progress)) return;
      ImplicitProgress pr = progress_at(cur);
      pr.transient_step = S.transient_steps;
      if (record) transient_rate.add(pr.elapsed_seconds, S.transient_steps, cur.ratio());
      const ProgressEstimate est = transient_rate.estimate(switch_ratio);
      pr.rate_per_second = est.rate_per_second;
      pr.eta_seconds = est.eta_seconds;
      pr.at_target = est.at_target;
      if (opt.on_progress && record) opt.on_progress(pr);
      if (opt.progress && (force_line || S.transient_steps % 10 == 0)) {
        std::size_t nsl = 0;
        for (const auto& c : cur.contacts) nsl += c.sliding;
        char line[256];
        std::snprintf(line, sizeof line,
                      "implicit: transient %5d (rejected %4d) | force %.3e torque %.3e mean %.3e (switch %.1e) | "
                      "contacts %zu sliding %zu frozen %zu | %.2f steps/s, switch ETA %s | %.2f s\n",
                      S.transient_steps, S.transient_rejections, pr.max_force_ratio, pr.max_torque_ratio, pr.mean_force_ratio,
                      switch_ratio, pr.n_contacts, nsl, pr.n_frozen, pr.rate_per_second, format_eta(est).c_str(),
                      pr.elapsed_seconds);
        *opt.progress << line << std::flush;
      }
    };
    report(record_start, true);
    for (int attempt = 0;; ++attempt) {
      const double ratio = cur.ratio();
      if (ratio <= switch_ratio) {
        out.termination = "switch";
        break;
      }
      if (attempt >= max_steps) break;
      if (since_best >= opt.transient_stall_steps) {
        out.termination = "stalled";
        break;
      }
      if (out_of_time()) {
        out.termination = stop_cause;
        break;
      }
      const ActiveDofs active = number_active_spheres(n, inactive);
      const std::vector<int>& dof = active.dof;
      const std::vector<Index>& sphere_of = active.sphere_of;
      const Eigen::Index N = active.size();
      if (N == 0) {
        out.termination = "no_active_spheres";
        break;
      }
      auto t0 = Clock::now();
      trip.clear();
      assemble_static(1.0, dof, sphere_of.size(), r, &trip);
      newton::SparseMatrix Km(N, N);
      Km.setFromTriplets(trip.begin(), trip.end());
      if (k_ref == 0) {
        // The drag scale: the median translational stiffness at the input, at least the Hertz
        // stiffness (3/2) k_n ξ^{1/2} of a contact carrying max(⟨|F_c|⟩, m g) (a start without any
        // overlap has no stiffness at all, and a step that reaches 2 overlaps at once overshoots).
        const double f_typ = std::max(cur.contacts.empty() ? 0.0 : cur.mean_contact_force, F0) / F0;
        const double kn_s = pp.kn * std::pow(d, 1.5) / F0;
        k_ref = 1.5 * kn_s * std::pow(f_typ / kn_s, 1.0 / 3.0);
        std::vector<double> dg;
        for (std::size_t b = 0; b < sphere_of.size(); ++b)
          for (int a = 0; a < 3; ++a) {
            const double v = Km.coeff(6 * b + a, 6 * b + a);
            if (v > 0) dg.push_back(v);
          }
        if (!dg.empty()) {
          std::nth_element(dg.begin(), dg.begin() + dg.size() / 2, dg.end());
          k_ref = std::max(k_ref, dg[dg.size() / 2]);
        }
      }
      dvec.resize(N);
      {
        std::vector<Eigen::Triplet<double>> diag;
        diag.reserve(N);
        for (Eigen::Index q = 0; q < N; ++q) {
          dvec[q] = (drag[sphere_of[q / 6]] + 1e-12) * k_ref;
          diag.emplace_back(q, q, dvec[q]);
        }
        newton::SparseMatrix Dg(N, N);
        Dg.setFromTriplets(diag.begin(), diag.end());
        Km += Dg;
      }
      Km.makeCompressed();
      S.seconds_residual += since(t0);
      t0 = Clock::now();
      const bool solved =
          transient_solver.solve(Km, r, delta, opt.transient_krylov_tolerance, opt.transient_krylov_iterations) &&
          delta.allFinite();
      S.seconds_factorize += since(t0);
      auto reject = [&](bool everybody, const StateForces* trial) {
        X = Xn;
        std::fill(theta.begin(), theta.end(), Vec3::Zero());
        ++out.rejections;
        ++S.transient_rejections;
        ++since_best;
        if (everybody || ++rejected_in_row >= 3 || !trial) {
          for (const Index i : sphere_of) drag[i] *= 4.0;
          rejected_in_row = 0;
        } else {
          for (const Index i : sphere_of)
            if (sphere_residual(*trial, i) > sphere_residual(cur, i)) drag[i] *= 4.0;
        }
        for (const Index i : sphere_of) drag[i] = std::min(drag[i], 1e12);
      };
      if (!solved) {
        reject(true, nullptr);
        continue;
      }
      // Per-sphere limits, then the continuous-collision filter for the pairs open at the step start
      // (a sphere crossing a gap may close it by at most gap + twice a typical overlap).
      std::vector<double> c(sphere_of.size(), 1.0);
      const double max_u = std::min(opt.transient_max_step, 0.25 * opt.skin), max_t = opt.max_rotation;
      for (std::size_t b = 0; b < sphere_of.size(); ++b) {
        const double du = delta.segment<3>(6 * b).norm(), dt = delta.segment<3>(6 * b + 3).norm();
        if (du > max_u) c[b] = max_u / du;
        if (dt > max_t) delta.segment<3>(6 * b + 3) *= max_t / dt;
      }
      const double allowed_overlap = 2.0 * std::pow(cur.mean_contact_force / (pp.kn * std::pow(d, 1.5)), 2.0 / 3.0);
      for (const auto& p : pairs) {
        const Vec3 dv = (X[p.i] - X[p.j]) / d;
        const double dist = dv.norm(), gap = dist - 1.0;
        if (!(gap >= 0)) continue;
        const int di = dof[p.i], dj = dof[p.j];
        const Vec3 ui = di >= 0 ? Vec3(c[di / 6] * delta.segment<3>(di)) : Vec3::Zero();
        const Vec3 uj = dj >= 0 ? Vec3(c[dj / 6] * delta.segment<3>(dj)) : Vec3::Zero();
        const double approach = -(ui - uj).dot(dv / dist), allowed = gap + allowed_overlap;
        if (approach > allowed) {
          const double f = allowed / approach;
          if (di >= 0) c[di / 6] *= f;
          if (dj >= 0) c[dj / 6] *= f;
        }
      }
      for (std::size_t b = 0; b < sphere_of.size(); ++b) {
        const Index i = sphere_of[b];
        X[i] = Xn[i] + d * c[b] * Vec3(delta.segment<3>(6 * b));
        theta[i] = Vec3(delta.segment<3>(6 * b + 3));
      }
      t0 = Clock::now();
      const StateForces trial = state_forces(1.0);
      S.seconds_residual += since(t0);
      const double rn_t = residual_norm(trial);
      if (!std::isfinite(rn_t) || rn_t > opt.transient_reject_growth * rn) {
        reject(!std::isfinite(rn_t), &trial);
        continue;
      }
      // Overshoot: a sphere whose imbalance now points back against its old one by more than
      // transient_overshoot of it has been pushed past its equilibrium (a step, not the load, did it:
      // it would unload its springs). The step is discarded and those spheres' drag raised.
      if (opt.transient_overshoot > 0) {
        bool overshoot = false;
        for (const Index i : sphere_of) {
          const Vec3 f0 = cur.net_force[i] / F0, f1 = trial.net_force[i] / F0;
          if (f1.dot(f0) < -opt.transient_overshoot * f0.squaredNorm()) {
            drag[i] *= 4.0;
            overshoot = true;
          }
        }
        if (overshoot) {
          X = Xn;
          std::fill(theta.begin(), theta.end(), Vec3::Zero());
          ++out.rejections;
          ++S.transient_rejections;
          ++since_best;
          ++S.transient_overshoots;
          continue;
        }
      }
      rejected_in_row = 0;
      for (const Index i : sphere_of) {
        const double r0 = sphere_residual(cur, i), r1 = sphere_residual(trial, i);
        double f = r0 > 0 ? std::clamp(r1 / r0, 0.1, 4.0) : 1.0;
        if (r1 > 0.9 * r0 && r1 <= 2.0 * r0) f = std::min(f, opt.transient_creep_factor);
        drag[i] = std::clamp(drag[i] * f, 1e-14, 1e12);
      }
      commit(trial);
      ++out.steps;
      ++S.transient_steps;
      ++S.newton_iterations;
      bool moved = false;
      for (const Index i : sphere_of) moved = moved || (X[i] - X_list[i]).norm() > 0.25 * opt.skin * d;
      if (moved) {
        t0 = Clock::now();
        rebuild_pairs();
        X_list = X;
        S.seconds_neighbors += since(t0);
      }
      t0 = Clock::now();
      cur = state_forces(1.0);
      S.seconds_residual += since(t0);
      rn = residual_norm(cur);
      if (cur.ratio() < 0.9 * best) {
        best = cur.ratio();
        since_best = 0;
      } else {
        ++since_best;
      }
      report(true, false);
    }
    report(false, true);
    out.r_end = cur.ratio();
    S.transient_factorizations += transient_solver.stats.factorizations - facts0;
    S.factorizations += transient_solver.stats.factorizations - facts0;
    S.transient_krylov_iterations += transient_solver.stats.krylov_iterations - kry0;
    S.seconds_transient += since(t_tr);
    S.transient_terminations.push_back(out.termination);
    return out;
  };
  // Auto: the initial transient with friction from the input (no carried-over history); the
  // restarts also after a carried-over history (hybrid: instead of freezing what the outer loop
  // cannot balance, the transient resumes from there).
  const bool frictional_single_step = pp.mu > 0 && K == 1;
  const bool use_transient =
      opt.pseudo_transient == PseudoTransient::On ||
      (opt.pseudo_transient == PseudoTransient::Auto && frictional_single_step && !carry_over);
  S.transient_used = use_transient;
  int transient_restarts_left =
      opt.pseudo_transient == PseudoTransient::On ||
              (opt.pseudo_transient == PseudoTransient::Auto && frictional_single_step)
          ? opt.transient_restarts
          : 0;
  // ---- local patches (ImplicitOptions::patch_fraction; header) -------------------------------------
  // One round: the active spheres whose force or torque ratio exceeds patch_fraction × the current
  // max are the seeds; they and every active sphere within patch_radius of them are relaxed by a
  // nested implicit solve (everything else held fixed, the committed history carried in); the
  // patch's positions and the springs of its pairs are adopted and the step restarts there.
  int patch_rounds_left = patches ? opt.patch_rounds : 0;
  auto patch_round = [&]() -> bool {
    const auto t_patch = Clock::now();
    rebuild_pairs();
    const StateForces sf = state_forces(1.0);
    const double r0 = sf.ratio();
    std::vector<char> seed(n, 0), selected(n, 0);
    std::size_t nseed = 0, nsel = 0;
    for (std::size_t i = 0; i < n; ++i) {
      if (inactive(i)) continue;
      const double fr = std::max(sf.net_force[i].norm(), sf.net_torque[i].norm() / R) / sf.mean_contact_force;
      if (fr > std::max(opt.target_force_ratio, opt.patch_fraction * r0)) {
        seed[i] = selected[i] = 1;
        ++nseed;
      }
    }
    if (nseed == 0) return false;
    for (const auto& pr : find_pairs_within(X, opt.patch_radius * d)) {
      if (seed[pr.i] && !inactive(pr.j)) selected[pr.j] = 1;
      if (seed[pr.j] && !inactive(pr.i)) selected[pr.i] = 1;
    }
    // A patch holding most of the bed is the whole problem again (near the round-off floor every
    // sphere is "above" the threshold): then there is nothing local to do.
    std::size_t nactive = 0;
    for (std::size_t i = 0; i < n; ++i) {
      nactive += !inactive(i);
      nsel += selected[i];
    }
    if (2 * nsel > nactive) return false;
    nsel = 0;
    Packing sub = packing;
    for (std::size_t i = 0; i < n; ++i) {
      sub.centres[i] = X[i] + centroid;
      sub.mobility[i] = selected[i] ? Mobility::Mobile : Mobility::Fixed;
      nsel += selected[i];
    }
    ImplicitOptions so = opt;
    so.patch_fraction = 0;
    so.friction_stage = FrictionStage::Off;
    so.progress = nullptr;
    so.on_progress = nullptr;
    if (opt.max_wall_seconds > 0) so.max_wall_seconds = std::max(1e-3, opt.max_wall_seconds - since(t_start));
    TangentialHistory h;
    h.springs = springs_n;
    const ImplicitResult pr = relax_implicit(sub, material, so, &h);
    // Adopt the patch: its spheres' positions, and the springs of every pair touching them (a pair
    // that the patch opened has none); the rest of the history is unchanged.
    for (std::size_t i = 0; i < n; ++i)
      if (selected[i]) X[i] = pr.state.positions[i] - centroid;
    for (auto it = springs_n.begin(); it != springs_n.end();)
      it = selected[it->first.first] || selected[it->first.second] ? springs_n.erase(it) : std::next(it);
    for (const auto& [key, sp] : pr.history.springs)
      if (selected[key.first] || selected[key.second]) springs_n[key] = sp;
    Xn = X;
    std::fill(theta.begin(), theta.end(), Vec3::Zero());
    rebuild_pairs();
    ++S.patch_rounds;
    S.patch_spheres += static_cast<int>(nsel);
    S.seconds_patches += since(t_patch);
    if (opt.progress) {
      char line[256];
      std::snprintf(line, sizeof line,
                    "implicit: patch %d: %zu spheres above %.1e, %zu mobile in the patch: %s at %.3e; whole bed %.3e -> %.3e | %.2f s\n",
                    S.patch_rounds, nseed, std::max(opt.target_force_ratio, opt.patch_fraction * r0), nsel,
                    pr.summary.stop_reason.c_str(), pr.summary.max_force_ratio, r0, state_forces(1.0).ratio(), since(t_start));
      *opt.progress << line << std::flush;
    }
    return true;
  };
  if (patches && patch_rounds_left > 0 && !out_of_time() && patch_round()) --patch_rounds_left;
  if (use_transient) transient(opt.transient_switch_ratio, opt.max_transient_steps, true);

  for (int outer = 0;; ++outer, ++outer_in_step) {
    const double lambda = static_cast<double>(step) / K;
    // --- contact candidates and isolated rattlers ---
    auto t0 = Clock::now();
    rebuild_pairs();
    S.seconds_neighbors += since(t0);

    // --- true residual at the reference: the DEM kernel ---
    t0 = Clock::now();
    st = state_forces(lambda);
    S.seconds_residual += since(t0);
    const double r_true = st.ratio();
    const double step_target =
        step < K && opt.load_step_tolerance > 0 ? opt.load_step_tolerance : opt.target_force_ratio;
    S.residual_history.push_back(r_true);
    S.residual_seconds.push_back(since(t_start));
    S.outer_iterations = outer;
    if (opt.progress || opt.on_progress) {
      ImplicitProgress pr = progress_at(st);
      pr.load_step = step;
      pr.load_steps = K;
      pr.outer_iteration = outer;
      outer_rate.add(pr.elapsed_seconds, outer, r_true);
      const ProgressEstimate est = outer_rate.estimate(step_target);
      pr.rate_per_second = est.rate_per_second;
      pr.eta_seconds = est.eta_seconds;
      pr.at_target = est.at_target;
      if (opt.on_progress) opt.on_progress(pr);
      if (opt.progress) {
        char line[256];
        std::snprintf(line, sizeof line,
                      "implicit: step %d/%d outer %4d newton %5d | force %.3e torque %.3e mean %.3e (target %.1e) | "
                      "contacts %zu frozen %zu | %.2f outer/s, ETA %s | %.2f s\n",
                      step, K, outer, S.newton_iterations, pr.max_force_ratio, pr.max_torque_ratio, pr.mean_force_ratio,
                      step_target, pr.n_contacts, pr.n_frozen, pr.rate_per_second, format_eta(est).c_str(),
                      pr.elapsed_seconds);
        *opt.progress << line << std::flush;
      }
    }
    if (r_true <= step_target) {
      S.outer_iterations_per_load_step.push_back(outer_in_step);
      if (step == K) {
        S.converged = true;
        S.stop_reason = "converged";
        msg << "force and torque ratios " << st.max_force_ratio << ", " << st.max_torque_ratio << " <= target "
            << opt.target_force_ratio << " after ";
        if (S.transient_used)
          msg << S.transient_steps << " pseudo-transient steps (" << S.transient_rejections << " rejected) and ";
        msg << outer << " outer iterations (" << K << " load step" << (K > 1 ? "s" : "") << ")";
        if (S.patch_rounds > 0) msg << ", " << S.patch_rounds << " local patch" << (S.patch_rounds > 1 ? "es" : "");
        break;
      }
      // Commit the load step: the capped springs become the history, the geometry the start.
      springs_n.clear();
      for (const auto& c : st.contacts) springs_n[c.key] = c.spring;
      Xn = X;
      std::fill(theta.begin(), theta.end(), Vec3::Zero());
      xibar.clear();
      lag_res_prev.clear();
      omega = opt.lag_relaxation;
      polishing = false;
      slow_count = polish_cool = 0;
      prev_r = 0;
      ++step;
      outer_in_step = -1;
      best = best_progress = std::numeric_limits<double>::infinity();
      no_improve = no_progress = 0;
      continue;
    }
    if (out_of_time()) {
      S.stop_reason = stop_cause;
      if (S.stop_reason == "interrupted") msg << "stop requested";
      else msg << "reached max_wall_seconds = " << opt.max_wall_seconds;
      msg << " with residual " << r_true << " after " << S.transient_steps << " pseudo-transient steps and " << outer
          << " outer iterations";
      break;
    }
    if (r_true < best * (1.0 - 1e-3)) {
      best = r_true;
      no_improve = 0;
    } else {
      ++no_improve;
    }
    // Progress in the sense of the freeze test: a 10 % gain (a residual wiggling by 0.1 % around a
    // sphere that cannot be balanced is not progress).
    if (r_true < 0.9 * best_progress) {
      best_progress = r_true;
      no_progress = 0;
    } else {
      ++no_progress;
    }
    // Near balance (r ≤ polish_start_ratio) a few local culprits are what is left: there the
    // freeze also follows the 10 % progress test and takes the three-sliding-contact mechanisms.
    const bool near = r_true <= opt.polish_start_ratio;
    const bool stuck = (near ? std::max(no_improve, no_progress) : no_improve) >= std::max(2, opt.stall_outer_iterations / 2) ||
                       (outer_in_step > 0 && outer_in_step % opt.rattler_patience == 0);
    const bool may_freeze = opt.rattlers == RattlerPolicy::FreezeUnderconstrained && stuck;
    // Pseudo-transient restart, before any freeze: the outer loop has stopped improving, so the
    // transient resumes from here (the state reached is a point of the path: its springs are committed).
    if (transient_restarts_left > 0 && step == K && stuck) {
      --transient_restarts_left;
      ++S.transient_restarts;
      S.transient_used = true;
      commit(st);
      std::fill(drag.begin(), drag.end(), opt.transient_initial_drag);  // a damped start again
      transient(std::min(opt.transient_switch_ratio, 0.1 * best), opt.max_transient_steps, false);
      polishing = false;
      slow_count = polish_cool = 0;
      prev_r = 0;
      xibar.clear();
      lag_res_prev.clear();
      omega = opt.lag_relaxation;
      best = best_progress = std::numeric_limits<double>::infinity();
      no_improve = no_progress = 0;
      --outer;
      continue;
    }
    if (may_freeze && freeze_few(st, near) > 0) {
      best = best_progress = std::numeric_limits<double>::infinity();
      no_improve = no_progress = 0;
      --outer;  // re-evaluate the residual without the frozen spheres (not an iteration)
      S.residual_history.pop_back();
      S.residual_seconds.pop_back();
      continue;
    }
    if (no_improve >= opt.stall_outer_iterations) {
      S.stop_reason = "stalled";
      msg << "true residual stuck at " << best << " (target " << opt.target_force_ratio << ") for "
          << opt.stall_outer_iterations << " outer iterations (load step " << step << "/" << K << ")";
      break;
    }
    if (outer >= opt.max_outer_iterations) {
      msg << "reached max_outer_iterations = " << opt.max_outer_iterations << " with residual " << r_true
          << " (load step " << step << "/" << K << ")";
      break;
    }

    // --- consistent Newton polish (see `polish` above) ---
    if (opt.polish == ConsistentPolish::Auto) {
      const bool slow = prev_r > 0 && r_true > opt.polish_contraction * prev_r;
      slow_count = slow ? slow_count + 1 : 0;
      if (polish_cool > 0) --polish_cool;
      if (!polishing && polish_cool == 0 && r_true <= opt.polish_max_ratio &&
          (r_true <= opt.polish_start_ratio || slow_count >= 2 || no_improve >= 2))
        polishing = true;
    }
    prev_r = r_true;
    if (polishing) {
      t0 = Clock::now();
      const double tgt = step < K && opt.load_step_tolerance > 0 ? opt.load_step_tolerance : opt.target_force_ratio;
      const PolishOutcome po = polish(lambda, tgt, r_true);
      S.seconds_polish += since(t0);
      ++S.polish_passes;
      S.polish_iterations += po.iterations;
      S.polish_branch_changes += po.branch_changes;
      S.polish_factorizations += po.factorizations;
      S.factorizations += po.factorizations;
      S.newton_iterations += po.iterations;
      S.lag_relaxation_history.push_back(0.0);
      S.newton_terminations.push_back("consistent: " + po.termination);
      S.polish_terminations.push_back(po.termination);
      const bool progressed = po.r_end <= 0.5 * po.r_start || po.termination == "target" ||
                              (po.termination == "rebuild" && po.r_end < po.r_start);
      // Local patches: where the polish stalls, the few spheres holding the residual are relaxed in
      // their neighbourhood and the polish resumes.
      if (patch_rounds_left > 0 && (po.termination == "stalled" || !progressed) && !out_of_time() && patch_round()) {
        --patch_rounds_left;
        continue;
      }
      if (!progressed) {  // back to the lagged iteration for a while, from the current overlaps
        ++S.failed_polish_passes;
        polishing = false;
        polish_cool = opt.polish_cooldown;
        slow_count = 0;
        xibar.clear();
        lag_res_prev.clear();
        omega = opt.lag_relaxation;
      }
      continue;
    }

    // --- the lagged potential of this outer iteration ---
    Stage1 obj;
    const ActiveDofs active = number_active_spheres(n, inactive);
    const std::vector<int>& dof = active.dof;
    const std::vector<Index>& sphere_of = active.sphere_of;
    obj.weight.assign(sphere_of.size(), lambda * mg / F0);
    obj.kn = pp.kn * std::pow(d, 1.5) / F0;
    obj.rsum = 1.0;
    obj.lever = R / d;
    obj.mean_force = st.mean_contact_force / F0;
    obj.max_theta = opt.max_rotation;
    obj.rebuild_u = 0.25 * opt.skin;
    obj.max_u = std::min(opt.max_step, obj.rebuild_u);
    obj.damping = opt.step_damping;
    // A step may push an open pair to twice the overlap of a typical contact (F = ⟨|F_c|⟩).
    obj.allowed_overlap = 2.0 * std::pow(obj.mean_force / obj.kn, 2.0 / 3.0);
    // Lagged overlaps: relaxed towards the current ones (see above).
    {
      std::map<Key, double> res_now;
      for (const auto& c : st.contacts) {
        const auto it = xibar.find(c.key);
        if (it != xibar.end()) res_now[c.key] = (c.force.overlap - it->second) / d;
      }
      if (opt.lag_relaxation_mode == LagRelaxation::Aitken && !lag_res_prev.empty()) {
        double num = 0, den = 0;
        for (const auto& [k, r1] : res_now) {
          const auto it = lag_res_prev.find(k);
          if (it == lag_res_prev.end()) continue;
          const double dr = r1 - it->second;
          num += it->second * dr;
          den += dr * dr;
        }
        if (den > 0) omega = std::clamp(-omega * num / den, opt.lag_relaxation_min, 1.0);
      }
      std::map<Key, double> next;
      for (const auto& c : st.contacts) {
        const auto it = xibar.find(c.key);
        const double w = opt.lag_relaxation_mode == LagRelaxation::None ? 1.0 : omega;
        next[c.key] = it == xibar.end() ? c.force.overlap : it->second + w * (c.force.overlap - it->second);
      }
      xibar.swap(next);
      lag_res_prev.swap(res_now);
      S.lag_relaxation_history.push_back(opt.lag_relaxation_mode == LagRelaxation::None ? 1.0 : omega);
    }
    for (const auto& p : pairs) {
      PairTerm t;
      t.i = p.i;
      t.j = p.j;
      t.dof_i = dof[p.i];
      t.dof_j = dof[p.j];
      if (t.dof_i < 0 && t.dof_j < 0) continue;
      t.D = (X[p.i] - X[p.j]) / d;
      Vec3 trial;
      if (pair_force(p, pp_trial, trial).in_contact) {  // lag at the reference, uncapped trial spring
        t.lagged = true;
        t.lag = contact::lag_from_contact(pp, X[p.i], X[p.j], trial);
        if (const auto it = xibar.find({p.i, p.j}); it != xibar.end() && it->second > 0) {
          const double sq = std::sqrt(it->second);
          t.lag.stiffness = pp.kt * sq;
          t.lag.normal_force = pp.kn * it->second * sq;
        }
        t.lag.lever_i /= d;
        t.lag.lever_j /= d;
        t.lag.stiffness *= d / F0;
        t.lag.normal_force /= F0;
        t.lag.spring0 /= d;
      }
      obj.terms.push_back(t);
    }

    // --- inner Newton (inexact) ---
    newton::NewtonOptions no = opt.newton;
    no.max_iterations = opt.max_newton_iterations;
    no.residual_tolerance = std::max(0.1 * opt.target_force_ratio, opt.inner_relative_tolerance * r_true);
    newton::Vector x = newton::Vector::Zero(obj.size());
    t0 = Clock::now();
    if (opt.max_wall_seconds > 0 || opt.stop_requested) obj.out_of_time = out_of_time;
    const newton::NewtonSummary ns = newton::minimize(obj, x, no, &workspace);
    S.seconds_newton += since(t0);
    S.seconds_factorize += ns.seconds_factorize;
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
    // --- move the reference (the history stays that of the load-step start) ---
    for (std::size_t b = 0; b < sphere_of.size(); ++b) {
      X[sphere_of[b]] += d * Vec3(x.segment<3>(6 * b));
      theta[sphere_of[b]] += Vec3(x.segment<3>(6 * b + 3));
    }
  }
  S.load_steps = K;
  std::map<Key, Vec3> springs;  // the history at the end: the kernel's capped springs
  for (const auto& c : st.contacts) springs[c.key] = c.spring;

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
    if (isolated[i]) S.frozen_rattlers.push_back(static_cast<Index>(i));
    else if (frozen_few[i]) S.frozen_few_contacts.push_back(static_cast<Index>(i));
    else if (ncont[i] < 2) S.underconstrained.push_back(static_cast<Index>(i));
  }
  S.z_mean = S.n_mobile ? zsum / static_cast<double>(S.n_mobile) : 0.0;
  {
    std::vector<int> nsl(n, 0);
    for (const auto& c : st.contacts) {
      nsl[c.key.first] += c.sliding;
      nsl[c.key.second] += c.sliding;
    }
    std::vector<std::pair<double, std::size_t>> worst;
    for (std::size_t i = 0; i < n; ++i)
      if (!fixed[i] && !frozen(i) && i < st.net_force.size())
        worst.push_back({std::max(st.net_force[i].norm(), st.net_torque[i].norm() / R), i});
    const std::size_t nw = std::min<std::size_t>(5, worst.size());
    std::partial_sort(worst.begin(), worst.begin() + nw, worst.end(), std::greater<>());
    for (std::size_t q = 0; q < nw; ++q) {
      const std::size_t i = worst[q].second;
      ImplicitSummary::ResidualSphere w;
      w.index = static_cast<Index>(i);
      w.id = id_of(i);
      w.force_ratio = st.net_force[i].norm() / st.mean_contact_force;
      w.torque_ratio = st.net_torque[i].norm() / (R * st.mean_contact_force);
      w.contacts = ncont[i];
      w.sliding = nsl[i];
      S.worst_spheres.push_back(w);
    }
  }
  res.history.springs = springs;
  S.seconds_stage1 = since(t_start);

  // --- stage 2: Ipopt at the stage-1 geometry, warm-started from the stage-1 forces ---
  S.friction_stage = opt.friction_stage == FrictionStage::Off ? "off" : "run";
  if (opt.friction_stage == FrictionStage::On && !S.converged)
    S.friction_stage = "skipped: stage 1 did not converge (" + S.stop_reason + "); use FrictionStage::Always to force it";
  if (opt.friction_stage != FrictionStage::Off && S.stop_reason == "interrupted") S.friction_stage = "skipped: interrupted";
  if (S.friction_stage == "run") {
    const auto t2 = Clock::now();
    // The program friction_problem_at builds for a finished state, here at the route's own
    // centroid-relative geometry, with the frozen spheres held like the fixed ones.
    std::vector<friction::BalanceMode> balance(n, friction::BalanceMode::Fixed);
    for (std::size_t i = 0; i < n; ++i)
      if (!fixed[i] && !frozen(i)) balance[i] = friction::BalanceMode::ForceAndTorque;
    std::vector<std::pair<Index, Index>> contact_pairs;
    for (const auto& c : st.contacts) contact_pairs.push_back(c.key);
    friction::FrictionProblem fp =
        friction::build_friction_problem(X, std::vector<double>(n, R), balance, contact_pairs, material, opt.gravity);
    if (fp.contacts.size() != st.contacts.size())
      throw std::logic_error("implicit: a stage-1 contact does not overlap at the stage-1 geometry");
    fp.length_scale = d;
    for (const auto& c : st.contacts) fp.initial_forces.push_back(c.force.force_on_i);
    friction::FrictionOptions fo = opt.friction;
    if (!fo.stop_requested) fo.stop_requested = opt.stop_requested;
    res.friction = friction::solve_friction(fp, fo);
    S.seconds_stage2 = since(t2);
  }
  S.seconds_total = since(t_start);
  return res;
}

friction::FrictionProblem friction_problem_at(const StaticState& s) {
  Vec3 centroid = Vec3::Zero();
  for (const auto& x : s.positions) centroid += x;
  if (!s.positions.empty()) centroid /= static_cast<double>(s.positions.size());
  std::vector<Vec3> centres(s.positions);
  for (auto& x : centres) x -= centroid;
  std::vector<friction::BalanceMode> balance(s.size(), friction::BalanceMode::Fixed);
  for (std::size_t i = 0; i < s.size() && i < s.mobility.size(); ++i)
    if (s.mobility[i] == Mobility::Mobile) balance[i] = friction::BalanceMode::ForceAndTorque;
  std::vector<std::pair<Index, Index>> pairs;
  for (const auto& c : s.contacts) pairs.emplace_back(c.i, c.j);
  friction::FrictionProblem fp = friction::build_friction_problem(centres, s.radii, balance, pairs, s.material, s.gravity);
  if (fp.contacts.size() != s.contacts.size())
    throw InputError("stage 2 at a state: " + std::to_string(s.contacts.size() - fp.contacts.size()) + " of its " +
                     std::to_string(s.contacts.size()) + " contacts do not overlap at its geometry");
  fp.length_scale = s.diameter;
  for (std::size_t c = 0; c < fp.contacts.size(); ++c) {
    const auto& k = s.contacts[c];
    const double sign = fp.contacts[c].normal.dot(k.normal) > 0 ? 1.0 : -1.0;  // force on fp's sphere i
    fp.initial_forces.push_back(sign * (k.normal_force * k.normal + k.tangential_force));
  }
  return fp;
}

}  // namespace packrelax::implicit
