#include "relax/explicit/explicit_relax.hpp"
#include "relax/explicit/checkpoint.hpp"
#include "relax/run_dir.hpp"
#include "relax/stop_signal.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <limits>
#include <sstream>

#include "io/atomic_file.hpp"
#include "io/binary_io.hpp"
#include "io/json_io.hpp"
#include "io/state_io.hpp"
#include "io/vtk.hpp"
#include "geometry/neighbors.hpp"
#include "model/progress_rate.hpp"

namespace packrelax::relax {

namespace {

using Clock = std::chrono::steady_clock;

// `r` in the stop criterion's forces `forces`; the static columns reuse it when those are static.
TraceRow sample(const dem::DemSystem& s, const dem::Residuals& r, dem::ResidualForces forces, double z0) {
  TraceRow t;
  t.step = s.steps();
  t.time = s.time();
  const double d = s.nominal_diameter();
  double zsum = 0, dsum = 0, dmax = 0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s.is_fixed(i)) continue;
    const Vec3 x = s.position(i);
    zsum += x.z();
    const double disp = (x - s.initial_position(i)).norm();
    dsum += disp;
    dmax = std::max(dmax, disp);
  }
  const double nm = static_cast<double>(s.n_mobile());
  t.barycentre_height = zsum / nm / d;
  t.barycentre_change = (zsum / nm - z0) / d;
  t.mean_displacement = dsum / nm / d;
  t.max_displacement = dmax / d;
  t.mean_contacts = r.z_mean;
  t.kinetic_energy = s.kinetic_energy();
  t.max_force_ratio = r.max_force_ratio;
  t.mean_force_ratio = r.mean_force_ratio;
  t.sliding_fraction = r.n_contacts > 0 ? static_cast<double>(r.n_sliding) / static_cast<double>(r.n_contacts) : 0.0;
  const dem::Residuals st = forces == dem::ResidualForces::Static ? r : s.residuals(dem::ResidualForces::Static);
  t.static_max_force_ratio = st.max_force_ratio;
  t.static_max_torque_ratio = st.max_torque_ratio;
  return t;
}

bool state_finite(const dem::DemSystem& s) {
  for (std::size_t i = 0; i < s.size(); ++i)
    if (!s.is_fixed(i) && !(s.position(i).allFinite() && s.velocity(i).allFinite() && s.spin(i).allFinite())) return false;
  return true;
}

// The mobile sphere farthest from its start position: packing index and distance [m].
std::pair<std::size_t, double> farthest_sphere(const dem::DemSystem& s) {
  std::size_t at = 0;
  double dmax = -1;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s.is_fixed(i)) continue;
    const double disp = (s.position(i) - s.initial_position(i)).norm();
    if (disp > dmax) dmax = disp, at = i;
  }
  return {at, dmax};
}

// The mobile sphere with the largest speed: packing index and |v| [m/s].
std::pair<std::size_t, double> fastest_sphere(const dem::DemSystem& s) {
  std::size_t at = 0;
  double vmax = -1;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s.is_fixed(i)) continue;
    const double v = s.velocity(i).norm();
    if (v > vmax) vmax = v, at = i;
  }
  return {at, vmax};
}

// Σ m |g| over the mobile spheres (physical masses) [N].
double total_weight(const dem::DemSystem& s, const Vec3& gravity) {
  double mg = 0;
  for (std::size_t i = 0; i < s.size(); ++i)
    if (!s.is_fixed(i)) mg += s.mass(i) * gravity.norm();
  return mg;
}

// −Σ m g·x0 over the mobile spheres at their start positions [J].
double initial_gravitational_energy(const dem::DemSystem& s, const Vec3& gravity) {
  double e = 0;
  for (std::size_t i = 0; i < s.size(); ++i)
    if (!s.is_fixed(i)) e -= s.mass(i) * gravity.dot(s.initial_position(i));
  return e;
}

std::string fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

double share_of(std::int64_t part, std::int64_t whole) {
  return whole > 0 ? static_cast<double>(part) / static_cast<double>(whole) : 0.0;
}

// The note printed when the dashpot limiter binds most final contacts: the run's dissipation was set
// by the time step, which a user comparing runs at another dt (or another code) must know.
std::string limiter_note(const ExplicitSummary& s) {
  char buf[400];
  std::snprintf(buf, sizeof buf,
                "note: the dashpot limiter (kappa = %.3g) caps the normal dashpot of %.0f %% of the final contacts "
                "(%.0f %% of the tangential): the dissipation of this run was kappa m*/dt, set by the time step "
                "(dt = %.3g T_R), not the law's beta_n; another --dt-fraction follows another path "
                "(docs/routes.md, 'Damping and the time step')",
                s.dashpot_stability, 100.0 * share_of(s.dashpot_limiter.normal_capped, s.dashpot_limiter.contacts),
                100.0 * share_of(s.dashpot_limiter.tangential_capped, s.dashpot_limiter.contacts), s.dt_over_rayleigh);
  return buf;
}

// The explicit scheme's bound on the dashpots' load (DemSystem::DashpotLimiterShare): at or above it
// the final contacts' dashpots alone may be unstable.
constexpr double kStabilityLoad = 2.0;

std::string stability_note(const ExplicitSummary& s) {
  const auto& l = s.dashpot_limiter;
  return "warning: the dashpots of the final contacts load the explicit scheme up to its stability bound of " +
         fmt("%g", kStabilityLoad) + " (normal " + fmt("%.3g", l.normal_load) + " at sphere id " +
         std::to_string(l.normal_load_id) + ", tangential " + fmt("%.3g", l.tangential_load) +
         "; dt sum c (1 + [partner mobile]) / m over a sphere's contacts, summary.json damping.stability_load): " +
         "with kappa = " + fmt("%g", s.dashpot_stability) + " it is kappa times the capped contacts of a sphere; " +
         "a lower --dashpot-limiter or --dt-fraction keeps the dashpots stable";
}

}  // namespace

const char* to_string(StopReason r) {
  switch (r) {
    case StopReason::Equilibrium: return "equilibrium";
    case StopReason::StepLimit: return "step_limit";
    case StopReason::TimeLimit: return "time_limit";
    case StopReason::Diverged: return "diverged";
    case StopReason::Interrupted: return "interrupted";
    case StopReason::Stalled: return "stalled";
  }
  return "unknown";
}

void ExplicitOptions::validate() const {
  auto bad = [](const std::string& what) { throw InputError("explicit relaxation: " + what); };
  integrator.validate();
  if (!(stop.max_force_ratio > 0 && std::isfinite(stop.max_force_ratio))) bad("stop.max_force_ratio must be > 0");
  if (!(stop.mean_force_ratio > 0 && std::isfinite(stop.mean_force_ratio))) bad("stop.mean_force_ratio must be > 0");
  if (!(stop.kinetic_energy_ratio > 0 && std::isfinite(stop.kinetic_energy_ratio))) bad("stop.kinetic_energy_ratio must be > 0");
  if (stop.max_steps <= 0) bad("stop.max_steps must be > 0");
  if (!(stop.max_simulated_time >= 0 && std::isfinite(stop.max_simulated_time))) bad("stop.max_simulated_time must be >= 0");
  if (stop.check_every <= 0) bad("stop.check_every must be > 0 steps");
  if (stop.consecutive_checks < 1) bad("stop.consecutive_checks must be >= 1");
  if (!(std::isfinite(stop.settle_drag_steps) && (stop.settle_drag_steps == 0 || stop.settle_drag_steps > 0.5)))
    bad("stop.settle_drag_steps must be 0 (off) or > 0.5 steps");
  if (stop.settle_after_steps < 0) bad("stop.settle_after_steps must be >= 0");
  if (stop.stall_steps < 0) bad("stop.stall_steps must be >= 0 (0 = off)");
  if (!(stop.stall_improvement > 0 && stop.stall_improvement < 1)) bad("stop.stall_improvement must lie in (0, 1)");
  if (!(divergence.max_overlap > 0 && divergence.max_overlap < 1)) bad("divergence.max_overlap must lie in (0, 1) diameters");
  if (!(divergence.runaway_factor > 1)) bad("divergence.runaway_factor must be > 1");
  if (!(std::isfinite(divergence.max_displacement) && divergence.max_displacement > 0))
    bad("divergence.max_displacement must be > 0 diameters");
  if (!(std::isfinite(divergence.energy_growth) && divergence.energy_growth > 0))
    bad("divergence.energy_growth must be > 0 (a fraction of the energy budget)");
  if (trace_every <= 0) bad("trace_every must be > 0 steps");
  if (progress_every_checks < 0) bad("progress_every_checks must be >= 0 (0 = off)");
  if (checkpoint_every_steps < 0) bad("checkpoint_every_steps must be >= 0");
  if ((checkpoint_every_steps > 0) && checkpoint_path.empty()) bad("checkpoint_every_steps needs checkpoint_path");
}

void ProgressSink::progress(const ProgressLine& l) {
  ProgressEstimate e;
  e.eta_seconds = l.eta_seconds;
  e.at_target = l.at_target;
  char worst[160] = "";
  if (l.has_worst)
    std::snprintf(worst, sizeof worst, "  worst id %lld: contacts %d, sliding %d, %.1e d/s", static_cast<long long>(l.worst.id),
                  l.worst.contacts, l.worst.sliding, l.worst_speed_d_per_s);
  else if (l.has_kinetic)
    std::snprintf(worst, sizeof worst, "  most kinetic id %lld: contacts %d, %.0f %% of E_kin (%.0f %% rotational)",
                  static_cast<long long>(l.kinetic_id), l.kinetic_contacts, 100 * l.kinetic_share,
                  100 * l.kinetic_rotational);
  std::fprintf(stderr,
               "[explicit] step %lld  t = %.4e s  max|F|/<Fc> = %.3e (target %.1e)  torque %.3e  E_kin/E_el %.1e  "
               "unmet: %s%s  %.0f steps/s  ETA %s\n",
               static_cast<long long>(l.step), l.simulated_time, l.max_force_ratio, l.target_force_ratio,
               l.max_torque_ratio, l.kinetic_energy_ratio, l.unmet.empty() ? "-" : l.unmet.c_str(), worst,
               l.steps_per_second, format_eta(e).c_str());
}

void ProgressSink::message(const std::string& text) { std::fprintf(stderr, "[explicit] %s\n", text.c_str()); }

nlohmann::json ExplicitSummary::to_json() const {
  nlohmann::json j;
  j["route"] = route;
  j["converged"] = converged;
  j["stop_reason"] = to_string(stop_reason);
  j["message"] = message;
  j["steps"] = steps;
  j["resumed_from_step"] = resumed_from_step;
  j["simulated_time_s"] = simulated_time;
  j["dt_s"] = dt;
  j["rayleigh_time_s"] = rayleigh_time;
  j["dt_over_rayleigh"] = dt_over_rayleigh;
  j["mass_scaling"] = mass_scaling;
  j["residual"] = {{"max_force_ratio", residual.max_force_ratio},
                   {"mean_force_ratio", residual.mean_force_ratio},
                   {"max_torque_ratio", residual.max_torque_ratio},
                   {"kinetic_energy_ratio", kinetic_energy_ratio},
                   {"mean_contact_force_N", residual.mean_contact_force},
                   {"forces", residual_forces == dem::ResidualForces::Static ? "static" : "dynamic"}};
  j["static_residual"] = {{"max_force_ratio", static_residual.max_force_ratio},
                          {"mean_force_ratio", static_residual.mean_force_ratio},
                          {"max_torque_ratio", static_residual.max_torque_ratio},
                          {"definition", "the same ratios with the static law's forces (no dashpot)"}};
  nlohmann::json w = nlohmann::json::array();
  for (const dem::SphereResidual& q : worst_spheres)
    w.push_back({{"id", q.id}, {"force_ratio", q.force_ratio}, {"torque_ratio", q.torque_ratio},
                 {"dynamic_force_ratio", q.dynamic_force_ratio}, {"contacts", q.contacts}, {"sliding", q.sliding},
                 {"speed_m_per_s", q.speed}, {"spin_rad_per_s", q.spin}});
  j["worst_spheres"] = w;
  j["n_mobile"] = n_mobile;
  j["n_fixed"] = n_fixed;
  j["n_contacts"] = n_contacts;
  j["z_mean"] = z_mean;
  j["sliding_fraction"] = sliding_fraction;
  j["material"] = {{"name", material.name},           {"youngs_modulus", material.youngs_modulus},
                   {"poisson_ratio", material.poisson_ratio}, {"density", material.density},
                   {"friction", material.friction},   {"bead_diameter", material.bead_diameter}};
  j["damping"] = {{"normal_ratio_beta_n", damping.normal_ratio},
                  {"tangential_ratio_beta_t", damping.tangential_ratio},
                  {"reference_load_bead_weights", damping.reference_load},
                  {"reference_overlap_m", pair.reference_overlap},
                  {"gamma_n", pair.gamma_n},
                  {"gamma_t", pair.gamma_t},
                  {"max_normal_dashpot", std::isfinite(pair.max_normal_dashpot) ? nlohmann::json(pair.max_normal_dashpot) : nlohmann::json(nullptr)},
                  {"dashpot_stability_kappa", dashpot_stability},
                  {"limiter_binds",
                   {{"contacts", dashpot_limiter.contacts},
                    {"normal_fraction", share_of(dashpot_limiter.normal_capped, dashpot_limiter.contacts)},
                    {"tangential_fraction", share_of(dashpot_limiter.tangential_capped, dashpot_limiter.contacts)},
                    {"definition", "final contacts whose dashpot coefficient the stability limiter caps at "
                                   "kappa m*/dt (normal) or kappa (2/7) m*/dt (tangential)"}}},
                  {"stability_load",
                   {{"normal", dashpot_limiter.normal_load},
                    {"tangential", dashpot_limiter.tangential_load},
                    {"normal_sphere_id", dashpot_limiter.normal_load_id},
                    {"definition", "max over the mobile spheres of dt sum_contacts c (1 + [partner mobile]) / m "
                                   "(tangential: times 7/2), the Gershgorin bound of dt lambda_max of the final "
                                   "contacts' dashpots; the explicit scheme keeps them stable while it is below 2"}}},
                  {"kn", pair.kn},
                  {"kt", pair.kt},
                  {"definition",
                   law.damping_model == contact::DampingModel::Restitution
                       ? "restitution model (law.restitution = e): normal dashpot gamma_n xi^(1/4), tangential "
                         "gamma_t xi^(1/4), gamma = 2 sqrt(5/6) |ln e| / sqrt(ln^2 e + pi^2) sqrt(s E sqrt(R*) m*); "
                         "beta_n, beta_t and L unused"
                       : "zeta_n = gamma_n xi^(1/4) / (2 sqrt(1.5 m* k_n)) = beta_n at xi_ref = (F_ref/k_n)^(2/3), "
                         "F_ref = L m g0; zeta_t = gamma_t / (2 sqrt(m* k_t xi_ref^(1/2))) = beta_t"}};
  j["settling"] = {{"drag_steps", settle_drag_steps},
                   {"after_steps", settle_after_steps},
                   {"switched_on", events.settling_on},
                   {"first_step", events.first_settling_step},
                   {"definition", "drag on the rotations, tau = drag_steps * dt, once the force criteria have "
                                  "held after_steps steps and while E_kin/E_el does not (0: off)"}};
  j["law"] = {{"tangential_dashpot", contact::to_string(law.tangential_dashpot)},
              {"cap_normal_force", contact::to_string(law.cap_normal_force)},
              {"damping_model", contact::to_string(law.damping_model)},
              {"limit_normal_force", law.limit_normal_force},
              {"restitution", law.damping_model == contact::DampingModel::Restitution ? nlohmann::json(law.restitution)
                                                                                   : nlohmann::json(nullptr)}};
  j["events"] = {{"contacts_made", events.contacts_made},     {"contacts_lost", events.contacts_lost},
                 {"stick_to_slip", events.stick_to_slip},     {"slip_to_stick", events.slip_to_stick},
                 {"equilibrium_reached", events.equilibrium_reached}, {"diverged", events.diverged},
                 {"checkpoints", events.checkpoints},         {"interrupts", events.interrupts},
                 {"verlet_rebuilds", events.rebuilds},        {"settling_on", events.settling_on},
                 {"first_settling_step", events.first_settling_step}};
  j["performance"] = {{"wall_seconds", wall_seconds},
                      {"mobile_sphere_steps_per_second", mobile_sphere_steps_per_second},
                      {"threads", threads}};
  j["progress"] = {{"every_seconds", progress_every_seconds}, {"every_checks", progress_every_checks}};
  return j;
}

namespace {

// E_kin / E_el, infinite for a moving bed without elastic energy and 0 for one at rest.
double energy_ratio(double ke, double ee) {
  return ee > 0 ? ke / ee : (ke > 0 ? std::numeric_limits<double>::infinity() : 0.0);
}

// One run of the explicit route: the DEM system, the driver state that a checkpoint carries, and
// the loop's own bookkeeping (times, check counters, the progress-rate fit). run() advances the DEM
// a check at a time and asks, in this order, whether the run diverged, reached equilibrium, stalled,
// hit a limit or was interrupted; then it writes a due checkpoint and progress line.
class ExplicitRun {
 public:
  ExplicitRun(const Packing& packing, const Material& material, const ExplicitOptions& opt, ProgressSink* sink)
      : opt_(opt), sink_(sink), sys_(packing, material, opt.integrator), d_(sys_.nominal_diameter()) {
    check_time_step();
    if (opt_.resume_from.empty()) refuse_if_nothing_touches(packing);
  }

  ExplicitResult run();

 private:
  void start();
  void check_time_step() const;
  void refuse_if_nothing_touches(const Packing& packing) const;
  void advance(std::int64_t chunk);
  std::string divergence_reason(double ke, double ee) const;
  bool diverged(double ke, double ee);
  bool reached_equilibrium();
  bool force_criteria_met() const;
  void update_settling();
  bool stalled(double criteria_ratio);
  bool limit_reached();
  bool interrupted();
  void checkpoint();
  void maybe_checkpoint(Clock::time_point now);
  bool progress_due(Clock::time_point now) const;
  void maybe_progress(Clock::time_point now);
  void stop(StopReason reason, std::string message) {
    reason_ = reason;
    message_ = std::move(message);
  }
  ExplicitResult finish(double wall);
  void explain_worst_sphere(ExplicitSummary& s) const;
  void most_kinetic(ProgressLine& pl) const;  // fills ProgressLine's has_kinetic fields

  const ExplicitOptions& opt_;
  ProgressSink* sink_;
  dem::DemSystem sys_;
  const double d_;  // nominal diameter [m]
  DriverState ds_;
  // Mechanical energy E_kin + E_el + E_grav at the start [J] (divergence: a dissipative system never
  // gains it). Derived from the checkpointed budget on a resume: E_el + E_kin = e_avail − Σ m|g| d.
  double e_mech0_ = 0;
  std::int64_t resumed_ = -1;  // -1: fresh run
  std::int64_t start_step_ = 0, rebuilds0_ = 0, next_trace_ = 0, next_ckpt_ = -1;
  Clock::time_point t_start_, last_progress_, last_checkpoint_;
  // Rate and ETA of the progress lines: a fit of ln(worst criterion / its tolerance) over the checks
  // of the last 30 s (model/progress_rate.hpp).
  ProgressRate progress_rate_{30.0};
  dem::Residuals res_;
  double ke_ratio_ = 0;
  int checks_held_ = 0;  // successive checks meeting the criteria
  bool settling_ = false;  // the settling drag is on
  std::int64_t checks_ = 0;  // residual checks of this run (progress_every_checks counts them)
  StopReason reason_ = StopReason::StepLimit;
  std::string message_;
};

// --- start: a fresh run takes its references (barycentre, energy budget) and its first trace row;
// a resumed one reads them from the checkpoint.
void ExplicitRun::start() {
  if (!opt_.resume_from.empty()) {
    load_checkpoint(opt_.resume_from, sys_, ds_, opt_.checkpoint_route);
    resumed_ = sys_.steps();
    if (sink_) sink_->message("resumed from '" + opt_.resume_from.string() + "' at step " + std::to_string(resumed_));
  } else {
    double zsum = 0;
    for (std::size_t i = 0; i < sys_.size(); ++i)
      if (!sys_.is_fixed(i)) zsum += sys_.position(i).z();
    ds_.z0 = zsum / static_cast<double>(sys_.n_mobile());
    ds_.e_avail = sys_.elastic_energy() + sys_.kinetic_energy() + total_weight(sys_, opt_.integrator.gravity) * d_;
    ds_.traces.push_back(sample(sys_, sys_.residuals(opt_.stop.forces), opt_.stop.forces, ds_.z0));
  }
  e_mech0_ = ds_.e_avail - total_weight(sys_, opt_.integrator.gravity) * d_ +
             initial_gravitational_energy(sys_, opt_.integrator.gravity);
  if (sink_) {
    sink_->message("dt = " + fmt("%.4e", sys_.dt()) + " s = " + fmt("%.4f", sys_.dt() / sys_.rayleigh_time()) +
                   " T_R (Rayleigh time " + fmt("%.4e", sys_.rayleigh_time()) + " s); " + std::to_string(sys_.n_mobile()) +
                   " mobile, " + std::to_string(sys_.n_fixed()) + " fixed spheres" +
                   (opt_.integrator.mass_scaling != 1.0 ? "; MASS SCALING x" + fmt("%g", opt_.integrator.mass_scaling) : ""));
  }
}

ExplicitResult ExplicitRun::run() {
  start();
  StopSignals guard(opt_.handle_signals);
  t_start_ = Clock::now();
  last_progress_ = last_checkpoint_ = t_start_;
  start_step_ = sys_.steps();
  res_ = sys_.residuals(opt_.stop.forces);
  next_trace_ = (sys_.steps() / opt_.trace_every + 1) * opt_.trace_every;
  next_ckpt_ =
      opt_.checkpoint_every_steps > 0 ? (sys_.steps() / opt_.checkpoint_every_steps + 1) * opt_.checkpoint_every_steps : -1;
  rebuilds0_ = sys_.rebuilds();
  if (resumed_ >= 0) {  // the drag is the integrator's, not checkpointed: decided again from the state
    ke_ratio_ = energy_ratio(sys_.kinetic_energy(), sys_.elastic_energy());
    update_settling();
  }
  while (true) {
    // Chunk: up to the next check, never past the step limit.
    const std::int64_t chunk = std::min(opt_.stop.check_every, opt_.stop.max_steps - sys_.steps());
    if (chunk <= 0) {
      stop(StopReason::StepLimit, "step limit " + std::to_string(opt_.stop.max_steps) + " reached before equilibrium");
      break;
    }
    advance(chunk);
    ++checks_;
    const double ke = sys_.kinetic_energy(), ee = sys_.elastic_energy();
    ke_ratio_ = energy_ratio(ke, ee);
    if (diverged(ke, ee) || reached_equilibrium()) break;
    update_settling();
    const auto now = Clock::now();
    // The distance to equilibrium: the worst of the criteria, each relative to its tolerance (≤ 1: met).
    const double criteria_ratio =
        std::max({res_.max_force_ratio / opt_.stop.max_force_ratio, res_.max_torque_ratio / opt_.stop.max_force_ratio,
                  res_.mean_force_ratio / opt_.stop.mean_force_ratio, ke_ratio_ / opt_.stop.kinetic_energy_ratio});
    progress_rate_.add(std::chrono::duration<double>(now - t_start_).count(), sys_.steps(), criteria_ratio);
    if (stalled(criteria_ratio) || limit_reached() || interrupted()) break;
    maybe_checkpoint(now);
    maybe_progress(now);
  }
  return finish(std::chrono::duration<double>(Clock::now() - t_start_).count());
}

// The time step against the same bound as IntegratorOptions::dt_fraction ∈ (0, 1]: at most the
// Rayleigh time of the smallest sphere. Above it the integration of the stiffest contacts is
// unstable; the run would blow up or, damped, shake for millions of steps.
void ExplicitRun::check_time_step() const {
  if (sys_.dt() <= sys_.rayleigh_time()) return;
  throw InputError("explicit route: the time step dt = " + fmt("%.4g", sys_.dt()) + " s is " +
                   fmt("%.4g", sys_.dt() / sys_.rayleigh_time()) + " times the Rayleigh time T_R = " +
                   fmt("%.4g", sys_.rayleigh_time()) + " s of the smallest sphere; dt must not exceed T_R (the bound " +
                   "dt_fraction <= 1 is checked against; default 0.15 T_R)");
}

// A fresh run in which no mobile sphere is within the Verlet skin of another sphere, and none
// touches a wall, is free fall, not a relaxation: the spheres are far apart at this diameter, so
// the diameter (or the length unit) is wrong. Refused with the spacing the centres have.
void ExplicitRun::refuse_if_nothing_touches(const Packing& packing) const {
  if (sys_.n_listed_pairs() > 0 || sys_.residuals().n_wall_contacts > 0) return;
  const std::vector<double> nn = nearest_neighbor_distances(packing.centres);
  std::vector<double> mobile;
  for (std::size_t i = 0; i < packing.size(); ++i)
    if (!packing.is_fixed(i) && std::isfinite(nn[i])) mobile.push_back(nn[i]);
  std::string spacing = "no other sphere";
  if (!mobile.empty()) {
    const auto mid = mobile.begin() + static_cast<std::ptrdiff_t>(mobile.size() / 2);
    std::nth_element(mobile.begin(), mid, mobile.end());
    spacing = fmt("%.4g", *mid) + " m = " + fmt("%.3g", *mid / d_) + " d";
  }
  throw InputError("explicit route: no mobile sphere touches any other at the diameter d = " + fmt("%.4g", d_) +
                   " m (none is within " + fmt("%g", opt_.integrator.skin) + " d of a neighbour's surface; " +
                   std::to_string(sys_.n_mobile()) + " mobile spheres): the median distance from a mobile centre to " +
                   "its nearest neighbour is " + spacing + ". The diameter is probably wrong (in a packing it is " +
                   "about that spacing); a run would be free fall");
}

// --- one chunk of steps: the integrator's events into the run's counts, the residuals.
void ExplicitRun::advance(std::int64_t chunk) {
  sys_.step(chunk);
  const dem::StepEvents& ev = sys_.last_events();
  ds_.events.contacts_made += ev.contacts_made;
  ds_.events.contacts_lost += ev.contacts_lost;
  ds_.events.stick_to_slip += ev.stick_to_slip;
  ds_.events.slip_to_stick += ev.slip_to_stick;
  res_ = sys_.residuals(opt_.stop.forces);
}

// --- divergence: a non-finite state, runaway kinetic energy, an overlap beyond the bound, a sphere
// farther than the bound from its start, mechanical energy gained. The first that holds is the reason.
std::string ExplicitRun::divergence_reason(double ke, double ee) const {
  const DivergenceCriteria& dc = opt_.divergence;
  if (!std::isfinite(ke) || !std::isfinite(ee) || !state_finite(sys_)) return "non-finite state (NaN/inf)";
  if (ke > dc.runaway_factor * ds_.e_avail)
    return "runaway kinetic energy " + fmt("%.3e", ke) + " J > " + fmt("%g", dc.runaway_factor) + " x available " +
           fmt("%.3e", ds_.e_avail) + " J";
  if (sys_.last_max_overlap() > dc.max_overlap * d_)
    return "overlap " + fmt("%.3e", sys_.last_max_overlap() / d_) + " d beyond the bound " + fmt("%g", dc.max_overlap) +
           " d";
  if (const auto [i, disp] = farthest_sphere(sys_); disp > dc.max_displacement * d_)
    return "sphere id " + std::to_string(sys_.id(i)) + " is " + fmt("%.3g", disp / d_) + " d from its start (bound " +
           fmt("%g", dc.max_displacement) + " d), moving at " + fmt("%.3g", sys_.velocity(i).norm() / d_) + " d/s" +
           (sys_.contact_count(i) == 0 ? " with no contact: it is in free flight (a stray sphere?)" : "");
  const double gained = ke + ee + sys_.gravitational_energy() - e_mech0_;
  if (gained > dc.energy_growth * ds_.e_avail) {
    const auto [i, v] = fastest_sphere(sys_);
    return "the mechanical energy E_kin + E_el + E_grav grew by " + fmt("%.3e", gained) + " J > " +
           fmt("%g", dc.energy_growth) + " x the budget " + fmt("%.3e", ds_.e_avail) +
           " J (a dissipative system only loses it: the integration is unstable, dt too large?); fastest sphere id " +
           std::to_string(sys_.id(i)) + " at " + fmt("%.3g", v / d_) + " d/s, E_kin/E_el " + fmt("%.3g", ke / ee);
  }
  return {};
}

bool ExplicitRun::diverged(double ke, double ee) {
  const std::string why = divergence_reason(ke, ee);
  if (why.empty()) return false;
  ++ds_.events.diverged;
  if (sink_) sink_->event("diverged: " + why, sys_.steps());
  stop(StopReason::Diverged, "diverged at step " + std::to_string(sys_.steps()) + ": " + why);
  return true;
}

bool ExplicitRun::force_criteria_met() const {
  return res_.n_contacts > 0 && res_.max_force_ratio <= opt_.stop.max_force_ratio &&
         res_.mean_force_ratio <= opt_.stop.mean_force_ratio && res_.max_torque_ratio <= opt_.stop.max_force_ratio;
}

// --- settling (StopCriteria::settle_drag_steps): the drag is on while the force criteria hold and
// E_kin/E_el is above its tolerance, and back to the run's own drag when a force criterion fails.
void ExplicitRun::update_settling() {
  if (!(opt_.stop.settle_drag_steps > 0)) return;
  const bool balanced = force_criteria_met();
  if (!balanced) ds_.balanced_since = -1;
  else if (ds_.balanced_since < 0) ds_.balanced_since = sys_.steps();
  const bool patient = balanced && sys_.steps() - ds_.balanced_since >= opt_.stop.settle_after_steps;
  const bool want = balanced && (settling_ || (patient && ke_ratio_ > opt_.stop.kinetic_energy_ratio));
  if (want == settling_) return;
  settling_ = want;
  sys_.set_spin_drag_time(want ? opt_.stop.settle_drag_steps * sys_.dt() : opt_.integrator.spin_drag_time);
  if (!want) return;
  ++ds_.events.settling_on;
  if (ds_.events.first_settling_step < 0) ds_.events.first_settling_step = sys_.steps();
  if (sink_)
    sink_->event("settling: the force criteria hold, E_kin/E_el " + fmt("%.2e", ke_ratio_) +
                     " does not; drag on the rotations (tau = " + fmt("%g", opt_.stop.settle_drag_steps) + " dt)",
                 sys_.steps());
}

// --- equilibrium: every criterion met at stop.consecutive_checks successive checks. Takes the trace
// row of the check too (a due one, and always the one that ends the run).
bool ExplicitRun::reached_equilibrium() {
  const bool criteria_met = res_.n_contacts > 0 && res_.max_force_ratio <= opt_.stop.max_force_ratio &&
                            res_.mean_force_ratio <= opt_.stop.mean_force_ratio &&
                            res_.max_torque_ratio <= opt_.stop.max_force_ratio &&
                            ke_ratio_ <= opt_.stop.kinetic_energy_ratio;
  checks_held_ = criteria_met ? checks_held_ + 1 : 0;
  const bool eq = checks_held_ >= opt_.stop.consecutive_checks;
  if (sys_.steps() >= next_trace_ || eq) {
    ds_.traces.push_back(sample(sys_, res_, opt_.stop.forces, ds_.z0));
    next_trace_ = (sys_.steps() / opt_.trace_every + 1) * opt_.trace_every;
  }
  if (!eq) return false;
  ++ds_.events.equilibrium_reached;
  if (sink_) sink_->event("equilibrium reached", sys_.steps());
  // The hybrid's switch judges the DEM's own forces and no kinetic energy: the message says so.
  const bool dynamic = opt_.stop.forces == dem::ResidualForces::Dynamic;
  const bool ke_judged = std::isfinite(opt_.stop.kinetic_energy_ratio) && opt_.stop.kinetic_energy_ratio < 1e300;
  stop(StopReason::Equilibrium, "equilibrium: max force ratio " + fmt("%.3e", res_.max_force_ratio) + " <= " +
                                    fmt("%.1e", opt_.stop.max_force_ratio) + (dynamic ? " (dashpots included)" : "") +
                                    ", mean " + fmt("%.3e", res_.mean_force_ratio) + ", torque " +
                                    fmt("%.3e", res_.max_torque_ratio) + ", E_kin/E_el " + fmt("%.3e", ke_ratio_) +
                                    (ke_judged ? "" : " (not a criterion)"));
  return true;
}

// --- stall: the worst criterion has not fallen by stall_improvement within stall_steps steps.
bool ExplicitRun::stalled(double criteria_ratio) {
  if (criteria_ratio < (1.0 - opt_.stop.stall_improvement) * ds_.best_criteria_ratio) {
    ds_.best_criteria_ratio = criteria_ratio;
    ds_.best_step = sys_.steps();
    return false;
  }
  if (!(opt_.stop.stall_steps > 0 && sys_.steps() - ds_.best_step >= opt_.stop.stall_steps)) return false;
  stop(StopReason::Stalled,
       "stalled: the worst criterion (relative to its tolerance) has not fallen by " +
           fmt("%g", 100 * opt_.stop.stall_improvement) + " % in " + std::to_string(opt_.stop.stall_steps) + " steps (best " +
           fmt("%.3e", ds_.best_criteria_ratio) + " at step " + std::to_string(ds_.best_step) + ", now " +
           fmt("%.3e", criteria_ratio) + "; max force ratio " + fmt("%.3e", res_.max_force_ratio) + ")");
  return true;
}

// --- limits (never converged).
bool ExplicitRun::limit_reached() {
  if (opt_.stop.max_simulated_time > 0 && sys_.time() >= opt_.stop.max_simulated_time) {
    stop(StopReason::TimeLimit,
         "simulated-time limit " + fmt("%g", opt_.stop.max_simulated_time) + " s reached before equilibrium");
    return true;
  }
  if (sys_.steps() >= opt_.stop.max_steps) {
    stop(StopReason::StepLimit, "step limit " + std::to_string(opt_.stop.max_steps) + " reached before equilibrium");
    return true;
  }
  return false;
}

// --- interrupt: SIGINT/SIGTERM while the guard of run() is installed.
bool ExplicitRun::interrupted() {
  if (!(opt_.handle_signals && stop_requested())) return false;
  ++ds_.events.interrupts;
  if (sink_) sink_->event("interrupted by signal " + std::to_string(stop_signal()), sys_.steps());
  stop(StopReason::Interrupted,
       "interrupted by signal " + std::to_string(stop_signal()) + " at step " + std::to_string(sys_.steps()));
  return true;
}

// --- checkpoints: by step count, by wall time, and at the end (finish).
void ExplicitRun::checkpoint() {
  if (opt_.checkpoint_path.empty()) return;
  ds_.events.rebuilds += sys_.rebuilds() - rebuilds0_;  // counted into the file, then undone below
  save_checkpoint(opt_.checkpoint_path, sys_, ds_, opt_.checkpoint_route);
  ds_.events.rebuilds -= sys_.rebuilds() - rebuilds0_;
  ++ds_.events.checkpoints;
  last_checkpoint_ = Clock::now();
  if (sink_) sink_->event("checkpoint", sys_.steps());
}

void ExplicitRun::maybe_checkpoint(Clock::time_point now) {
  if ((next_ckpt_ > 0 && sys_.steps() >= next_ckpt_) ||
      (opt_.checkpoint_every_seconds > 0 && !opt_.checkpoint_path.empty() &&
       std::chrono::duration<double>(now - last_checkpoint_).count() >= opt_.checkpoint_every_seconds)) {
    checkpoint();
    if (next_ckpt_ > 0) next_ckpt_ = (sys_.steps() / opt_.checkpoint_every_steps + 1) * opt_.checkpoint_every_steps;
  }
}

// --- progress: a line at every progress_every_checks-th check when that is set, else every
// progress_every_seconds of wall time.
bool ExplicitRun::progress_due(Clock::time_point now) const {
  if (!sink_) return false;
  if (opt_.progress_every_checks > 0) return checks_ % opt_.progress_every_checks == 0;
  return opt_.progress_every_seconds > 0 &&
         std::chrono::duration<double>(now - last_progress_).count() >= opt_.progress_every_seconds;
}

void ExplicitRun::maybe_progress(Clock::time_point now) {
  if (!progress_due(now)) return;
  ProgressLine pl;
  pl.step = sys_.steps();
  pl.simulated_time = sys_.time();
  pl.max_force_ratio = res_.max_force_ratio;
  pl.target_force_ratio = opt_.stop.max_force_ratio;
  pl.max_torque_ratio = res_.max_torque_ratio;
  pl.kinetic_energy_ratio = ke_ratio_;
  if (res_.max_force_ratio > opt_.stop.max_force_ratio) pl.unmet += " force";
  if (res_.max_torque_ratio > opt_.stop.max_force_ratio) pl.unmet += " torque";
  if (res_.mean_force_ratio > opt_.stop.mean_force_ratio) pl.unmet += " mean";
  if (ke_ratio_ > opt_.stop.kinetic_energy_ratio) pl.unmet += " E_kin";
  if (res_.n_contacts == 0) pl.unmet += " contacts";  // no contact yet: nothing is balanced
  if (pl.unmet.empty()) pl.unmet = " hold";  // met at this check, not yet at consecutive_checks of them
  pl.unmet.erase(0, 1);
  // The sphere holding a force or torque criterion, so that a creeper (sliding contacts, moving at
  // its dashpot terminal speed) is seen while the run goes on, not only in its summary.
  if (sink_->wants_worst_sphere() &&
      (res_.max_force_ratio > opt_.stop.max_force_ratio || res_.max_torque_ratio > opt_.stop.max_force_ratio)) {
    const auto w = sys_.worst_spheres(1);
    if (!w.empty()) {
      pl.has_worst = true;
      pl.worst = w.front();
      pl.worst_speed_d_per_s = w.front().speed / sys_.nominal_diameter();
    }
  }
  if (!pl.has_worst && pl.unmet == "E_kin") most_kinetic(pl);
  const ProgressEstimate est = progress_rate_.estimate(1.0);
  pl.steps_per_second = est.rate_per_second;
  pl.eta_seconds = est.eta_seconds;
  pl.at_target = est.at_target;
  sink_->progress(pl);
  last_progress_ = now;
}

void ExplicitRun::most_kinetic(ProgressLine& pl) const {
  double total = 0, best = -1;
  std::size_t at = 0;
  for (std::size_t i = 0; i < sys_.size(); ++i) {
    const auto [et, er] = sys_.kinetic_energy_of(i);
    total += et + er;
    if (et + er > best) best = et + er, at = i;
  }
  if (!(total > 0)) return;
  const auto [et, er] = sys_.kinetic_energy_of(at);
  pl.has_kinetic = true;
  pl.kinetic_id = sys_.id(at);
  pl.kinetic_contacts = sys_.contact_count(at);
  pl.kinetic_share = best / total;
  pl.kinetic_rotational = er / (et + er);
}

// --- the end: final checkpoint, end-of-run trace row, summary, state.
ExplicitResult ExplicitRun::finish(double wall) {
  // Final checkpoint first (its traces must not contain the end-of-run row, which a resumed run
  // takes itself), then the end-of-run trace row.
  if (!opt_.checkpoint_path.empty()) checkpoint();
  ds_.events.rebuilds += sys_.rebuilds() - rebuilds0_;
  if (ds_.traces.empty() || ds_.traces.back().step != sys_.steps())
    ds_.traces.push_back(sample(sys_, res_, opt_.stop.forces, ds_.z0));

  ExplicitResult out;
  ExplicitSummary& s = out.summary;
  s.converged = reason_ == StopReason::Equilibrium;
  s.stop_reason = reason_;
  s.message = message_;
  s.steps = sys_.steps();
  s.resumed_from_step = resumed_;
  s.simulated_time = sys_.time();
  s.dt = sys_.dt();
  s.rayleigh_time = sys_.rayleigh_time();
  s.dt_over_rayleigh = sys_.dt() / sys_.rayleigh_time();
  s.mass_scaling = opt_.integrator.mass_scaling;
  s.residual = res_;
  s.residual_forces = opt_.stop.forces;
  s.static_residual = sys_.residuals(dem::ResidualForces::Static);
  s.worst_spheres = sys_.worst_spheres(5);
  if (!s.converged) explain_worst_sphere(s);
  s.kinetic_energy_ratio = ke_ratio_;
  s.n_mobile = sys_.n_mobile();
  s.n_fixed = sys_.n_fixed();
  s.n_contacts = res_.n_contacts;
  s.z_mean = res_.z_mean;
  s.sliding_fraction =
      res_.n_contacts > 0 ? static_cast<double>(res_.n_sliding) / static_cast<double>(res_.n_contacts) : 0.0;
  s.material = sys_.material();
  s.damping = opt_.integrator.damping;
  s.law = opt_.integrator.law;
  s.settle_drag_steps = opt_.stop.settle_drag_steps;
  s.settle_after_steps = opt_.stop.settle_after_steps;
  s.dashpot_stability = opt_.integrator.dashpot_stability;
  s.dashpot_limiter = sys_.dashpot_limiter_share();
  s.pair = sys_.mobile_pair_properties();
  s.events = ds_.events;
  s.wall_seconds = wall;
  s.mobile_sphere_steps_per_second =
      wall > 0 ? static_cast<double>(sys_.steps() - start_step_) * static_cast<double>(sys_.n_mobile()) / wall : 0.0;
  s.threads = opt_.integrator.threads;
  s.progress_every_seconds = opt_.progress_every_seconds;
  s.progress_every_checks = opt_.progress_every_checks;
  out.state = sys_.static_state();
  out.histories = sys_.contact_histories();
  out.traces = std::move(ds_.traces);
  if (sink_) sink_->message(std::string(s.converged ? "converged: " : "NOT converged: ") + out.summary.message);
  if (sink_ && s.dashpot_limiter.contacts > 0 && 2 * s.dashpot_limiter.normal_capped > s.dashpot_limiter.contacts)
    sink_->message(limiter_note(s));
  if (sink_ && std::max(s.dashpot_limiter.normal_load, s.dashpot_limiter.tangential_load) >= kStabilityLoad)
    sink_->message(stability_note(s));
  return out;
}

// Where the residual of a run that did not converge sits, in words: a sphere creeping on its
// dashpots (fast, static ≫ dynamic) is the usual reason a run stops at its limit on a large bed.
void ExplicitRun::explain_worst_sphere(ExplicitSummary& s) const {
  if (s.worst_spheres.empty()) return;
  const dem::SphereResidual& w = s.worst_spheres.front();
  char buf[256];
  std::snprintf(buf, sizeof buf,
                "; worst sphere id %lld: force ratio %.3e (%.3e with its dashpots), torque %.3e, %d contacts (%d sliding), "
                "speed %.3e d/s",
                static_cast<long long>(w.id), w.force_ratio, w.dynamic_force_ratio, w.torque_ratio, w.contacts, w.sliding,
                w.speed / sys_.nominal_diameter());
  s.message += buf;
  // A creeper: its dashpots carry most of its imbalance. Say what balances it.
  if (w.creeps())
    s.message += " (it slides at its dashpots' terminal speed, so the run can creep for a long time; --mode hybrid settles "
                 "such spheres and balances the state: docs/routes.md, 'The DEM settling')";
}

}  // namespace

ExplicitResult relax_explicit(const Packing& packing, const Material& material, const ExplicitOptions& opt,
                           ProgressSink* sink) {
  opt.validate();
  ExplicitRun run(packing, material, opt, sink);
  return run.run();
}

void write_traces_csv(const std::filesystem::path& path, const std::vector<TraceRow>& rows) {
  write_file_atomically(path, [&](std::ostream& o) {
    o << "step,time_s,barycentre_height_d,barycentre_change_d,mean_displacement_d,max_displacement_d,mean_contacts,"
         "kinetic_energy_J,max_force_ratio,mean_force_ratio,sliding_fraction,static_max_force_ratio,"
         "static_max_torque_ratio\n";
    char buf[640];
    for (const TraceRow& t : rows) {
      std::snprintf(buf, sizeof buf, "%lld,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n",
                    static_cast<long long>(t.step), t.time, t.barycentre_height, t.barycentre_change, t.mean_displacement,
                    t.max_displacement, t.mean_contacts, t.kinetic_energy, t.max_force_ratio, t.mean_force_ratio,
                    t.sliding_fraction, t.static_max_force_ratio, t.static_max_torque_ratio);
      o << buf;
    }
  });
}

void write_explicit_run(const std::filesystem::path& dir, const ExplicitResult& r) {
  nlohmann::json summary = r.summary.to_json();
  summary["route"] = r.summary.route;
  write_run_directory(dir, r.state, summary);
  write_traces_csv(dir / "traces.csv", r.traces);
}

}  // namespace packrelax::relax
