#include "relax/explicit/explicit_relax.hpp"
#include "relax/run_dir.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <csignal>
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
#include "model/progress_rate.hpp"

namespace packrelax::relax {

namespace {

using Clock = std::chrono::steady_clock;

std::atomic<int> g_interrupt{0};

extern "C" void on_signal(int sig) { g_interrupt.store(sig); }

// Format 02: the stall window (best criteria ratio and its step) follows the energy budget. Format 01
// (before it) also had a shorter TraceRow; it is refused with a clear message, not misread.
constexpr char kDriverMagic[8] = {'P', 'R', 'X', 'R', 'E', 'L', '0', '2'};
constexpr char kDriverMagicPrefix[6] = {'P', 'R', 'X', 'R', 'E', 'L'};

using binary::get;
using binary::put;

struct DriverState {
  EventCounts events;
  std::vector<TraceRow> traces;
  double z0 = 0;       // barycentre height at the start [m]
  double e_avail = 0;  // energy budget for the runaway test [J]
  // Stall window (StopCriteria::stall_steps): the best worst-criterion ratio so far, and its step.
  double best_criteria_ratio = std::numeric_limits<double>::infinity();
  std::int64_t best_step = 0;
};

void save_checkpoint(const std::filesystem::path& path, const dem::DemSystem& sys, const DriverState& d) {
  write_file_atomically(path, [&](std::ostream& o) {
    o.write(kDriverMagic, sizeof kDriverMagic);
    put(o, d.events);
    put(o, d.z0);
    put(o, d.e_avail);
    put(o, d.best_criteria_ratio);
    put(o, d.best_step);
    put(o, static_cast<std::uint64_t>(d.traces.size()));
    o.write(reinterpret_cast<const char*>(d.traces.data()), static_cast<std::streamsize>(d.traces.size() * sizeof(TraceRow)));
    sys.save(o);
  });
}

void load_checkpoint(const std::filesystem::path& path, dem::DemSystem& sys, DriverState& d) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError("cannot open checkpoint '" + path.string() + "'");
  char magic[8];
  in.read(magic, sizeof magic);
  if (in && std::string(magic, 6) == std::string(kDriverMagicPrefix, 6) && std::string(magic, 8) != std::string(kDriverMagic, 8))
    throw InputError("'" + path.string() + "' is a checkpoint of an older packrelax (format " + std::string(magic + 6, 2) +
                     ", this one reads " + std::string(kDriverMagic + 6, 2) + "): start the run afresh");
  if (!in || std::string(magic, 8) != std::string(kDriverMagic, 8))
    throw InputError("'" + path.string() + "' is not a packrelax explicit-route checkpoint");
  get(in, d.events);
  get(in, d.z0);
  get(in, d.e_avail);
  get(in, d.best_criteria_ratio);
  get(in, d.best_step);
  std::uint64_t nt = 0;
  get(in, nt);
  if (nt > (std::uint64_t(1) << 32)) throw InputError("checkpoint: corrupt trace count");
  d.traces.resize(nt);
  in.read(reinterpret_cast<char*>(d.traces.data()), static_cast<std::streamsize>(nt * sizeof(TraceRow)));
  if (!in) throw InputError("checkpoint: truncated traces");
  try {
    sys.load(in);
  } catch (const InputError& e) {
    throw InputError("'" + path.string() + "': " + e.what());
  }
}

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

std::string fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

}  // namespace

std::atomic<int>& interrupt_flag() { return g_interrupt; }

StopSignals::StopSignals(bool active) : active_(active) {
  if (!active_) return;
  g_interrupt.store(0);
  old_int_ = std::signal(SIGINT, on_signal);
  old_term_ = std::signal(SIGTERM, on_signal);
}

StopSignals::~StopSignals() {
  if (!active_) return;
  std::signal(SIGINT, old_int_);
  std::signal(SIGTERM, old_term_);
}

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
  if (stop.stall_steps < 0) bad("stop.stall_steps must be >= 0 (0 = off)");
  if (!(stop.stall_improvement > 0 && stop.stall_improvement < 1)) bad("stop.stall_improvement must lie in (0, 1)");
  if (!(divergence.max_overlap > 0 && divergence.max_overlap < 1)) bad("divergence.max_overlap must lie in (0, 1) diameters");
  if (!(divergence.runaway_factor > 1)) bad("divergence.runaway_factor must be > 1");
  if (trace_every <= 0) bad("trace_every must be > 0 steps");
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
                  {"kn", pair.kn},
                  {"kt", pair.kt},
                  {"definition",
                   "zeta_n = gamma_n xi^(1/4) / (2 sqrt(1.5 m* k_n)) = beta_n at xi_ref = (F_ref/k_n)^(2/3), "
                   "F_ref = L m g0; zeta_t = gamma_t / (2 sqrt(m* k_t xi_ref^(1/2))) = beta_t"}};
  j["events"] = {{"contacts_made", events.contacts_made},     {"contacts_lost", events.contacts_lost},
                 {"stick_to_slip", events.stick_to_slip},     {"slip_to_stick", events.slip_to_stick},
                 {"equilibrium_reached", events.equilibrium_reached}, {"diverged", events.diverged},
                 {"checkpoints", events.checkpoints},         {"interrupts", events.interrupts},
                 {"verlet_rebuilds", events.rebuilds}};
  j["performance"] = {{"wall_seconds", wall_seconds},
                      {"mobile_sphere_steps_per_second", mobile_sphere_steps_per_second},
                      {"threads", threads}};
  return j;
}

RelaxResult relax_explicit(const Packing& packing, const Material& material, const ExplicitOptions& opt,
                           ProgressSink* sink) {
  opt.validate();
  dem::DemSystem sys(packing, material, opt.integrator);
  DriverState ds;
  std::int64_t resumed = -1;
  const double d = sys.nominal_diameter();
  if (!opt.resume_from.empty()) {
    load_checkpoint(opt.resume_from, sys, ds);
    resumed = sys.steps();
    if (sink) sink->message("resumed from '" + opt.resume_from.string() + "' at step " + std::to_string(resumed));
  } else {
    double zsum = 0;
    for (std::size_t i = 0; i < sys.size(); ++i)
      if (!sys.is_fixed(i)) zsum += sys.position(i).z();
    ds.z0 = zsum / static_cast<double>(sys.n_mobile());
    double mg = 0;
    for (std::size_t i = 0; i < sys.size(); ++i)
      if (!sys.is_fixed(i)) mg += sys.mass(i) * opt.integrator.gravity.norm();
    ds.e_avail = sys.elastic_energy() + sys.kinetic_energy() + mg * d;
    ds.traces.push_back(sample(sys, sys.residuals(opt.stop.forces), opt.stop.forces, ds.z0));
  }
  if (sink) {
    sink->message("dt = " + fmt("%.4e", sys.dt()) + " s = " + fmt("%.4f", sys.dt() / sys.rayleigh_time()) +
                  " T_R (Rayleigh time " + fmt("%.4e", sys.rayleigh_time()) + " s); " + std::to_string(sys.n_mobile()) +
                  " mobile, " + std::to_string(sys.n_fixed()) + " fixed spheres" +
                  (opt.integrator.mass_scaling != 1.0 ? "; MASS SCALING x" + fmt("%g", opt.integrator.mass_scaling) : ""));
  }

  StopSignals guard(opt.handle_signals);
  const auto t_start = Clock::now();
  auto last_progress = t_start, last_checkpoint = t_start;
  // Rate and ETA of the progress lines: a fit of ln(worst criterion / its tolerance) over the checks
  // of the last 30 s (model/progress_rate.hpp).
  ProgressRate progress_rate(30.0);
  const std::int64_t start_step = sys.steps();
  StopReason reason = StopReason::StepLimit;
  std::string message;
  bool done = false;
  dem::Residuals res = sys.residuals(opt.stop.forces);
  double ke_ratio = 0;
  std::int64_t next_trace = (sys.steps() / opt.trace_every + 1) * opt.trace_every;
  std::int64_t next_ckpt =
      opt.checkpoint_every_steps > 0 ? (sys.steps() / opt.checkpoint_every_steps + 1) * opt.checkpoint_every_steps : -1;
  const std::int64_t rebuilds0 = sys.rebuilds();

  auto checkpoint = [&]() {
    if (opt.checkpoint_path.empty()) return;
    ds.events.rebuilds += sys.rebuilds() - rebuilds0;  // counted into the file, then undone below
    save_checkpoint(opt.checkpoint_path, sys, ds);
    ds.events.rebuilds -= sys.rebuilds() - rebuilds0;
    ++ds.events.checkpoints;
    last_checkpoint = Clock::now();
    if (sink) sink->event("checkpoint", sys.steps());
  };

  int checks_held = 0;  // successive checks meeting the criteria
  while (!done) {
    // Chunk: up to the next check, never past the step limit.
    const std::int64_t chunk = std::min(opt.stop.check_every, opt.stop.max_steps - sys.steps());
    if (chunk <= 0) {
      reason = StopReason::StepLimit;
      message = "step limit " + std::to_string(opt.stop.max_steps) + " reached before equilibrium";
      break;
    }
    sys.step(chunk);
    const dem::StepEvents& ev = sys.last_events();
    ds.events.contacts_made += ev.contacts_made;
    ds.events.contacts_lost += ev.contacts_lost;
    ds.events.stick_to_slip += ev.stick_to_slip;
    ds.events.slip_to_stick += ev.slip_to_stick;

    res = sys.residuals(opt.stop.forces);
    const double ke = sys.kinetic_energy(), ee = sys.elastic_energy();
    ke_ratio = ee > 0 ? ke / ee : (ke > 0 ? std::numeric_limits<double>::infinity() : 0.0);
    // Divergence.
    std::string why;
    if (!std::isfinite(ke) || !std::isfinite(ee) || !state_finite(sys)) why = "non-finite state (NaN/inf)";
    else if (ke > opt.divergence.runaway_factor * ds.e_avail)
      why = "runaway kinetic energy " + fmt("%.3e", ke) + " J > " + fmt("%g", opt.divergence.runaway_factor) +
            " x available " + fmt("%.3e", ds.e_avail) + " J";
    else if (sys.last_max_overlap() > opt.divergence.max_overlap * d)
      why = "overlap " + fmt("%.3e", sys.last_max_overlap() / d) + " d beyond the bound " +
            fmt("%g", opt.divergence.max_overlap) + " d";
    if (!why.empty()) {
      ++ds.events.diverged;
      if (sink) sink->event("diverged: " + why, sys.steps());
      reason = StopReason::Diverged;
      message = "diverged at step " + std::to_string(sys.steps()) + ": " + why;
      break;
    }
    // Equilibrium.
    const bool criteria_met = res.n_contacts > 0 && res.max_force_ratio <= opt.stop.max_force_ratio &&
                    res.mean_force_ratio <= opt.stop.mean_force_ratio && res.max_torque_ratio <= opt.stop.max_force_ratio &&
                    ke_ratio <= opt.stop.kinetic_energy_ratio;
    checks_held = criteria_met ? checks_held + 1 : 0;
    const bool eq = checks_held >= opt.stop.consecutive_checks;
    if (sys.steps() >= next_trace || eq) {
      ds.traces.push_back(sample(sys, res, opt.stop.forces, ds.z0));
      next_trace = (sys.steps() / opt.trace_every + 1) * opt.trace_every;
    }
    if (eq) {
      ++ds.events.equilibrium_reached;
      if (sink) sink->event("equilibrium reached", sys.steps());
      reason = StopReason::Equilibrium;
      message = "equilibrium: max force ratio " + fmt("%.3e", res.max_force_ratio) + " <= " +
                fmt("%.1e", opt.stop.max_force_ratio) + ", mean " + fmt("%.3e", res.mean_force_ratio) +
                ", torque " + fmt("%.3e", res.max_torque_ratio) + ", E_kin/E_el " + fmt("%.3e", ke_ratio);
      break;
    }
    const auto now = Clock::now();
    // The distance to equilibrium: the worst of the criteria, each relative to its tolerance (≤ 1: met).
    const double criteria_ratio =
        std::max({res.max_force_ratio / opt.stop.max_force_ratio, res.max_torque_ratio / opt.stop.max_force_ratio,
                  res.mean_force_ratio / opt.stop.mean_force_ratio, ke_ratio / opt.stop.kinetic_energy_ratio});
    progress_rate.add(std::chrono::duration<double>(now - t_start).count(), sys.steps(), criteria_ratio);
    // Stall: the worst criterion has not fallen by stall_improvement within stall_steps steps.
    if (criteria_ratio < (1.0 - opt.stop.stall_improvement) * ds.best_criteria_ratio) {
      ds.best_criteria_ratio = criteria_ratio;
      ds.best_step = sys.steps();
    } else if (opt.stop.stall_steps > 0 && sys.steps() - ds.best_step >= opt.stop.stall_steps) {
      reason = StopReason::Stalled;
      message = "stalled: the worst criterion (relative to its tolerance) has not fallen by " +
                fmt("%g", 100 * opt.stop.stall_improvement) + " % in " + std::to_string(opt.stop.stall_steps) +
                " steps (best " + fmt("%.3e", ds.best_criteria_ratio) + " at step " + std::to_string(ds.best_step) +
                ", now " + fmt("%.3e", criteria_ratio) + "; max force ratio " + fmt("%.3e", res.max_force_ratio) + ")";
      break;
    }
    // Limits (never converged).
    if (opt.stop.max_simulated_time > 0 && sys.time() >= opt.stop.max_simulated_time) {
      reason = StopReason::TimeLimit;
      message = "simulated-time limit " + fmt("%g", opt.stop.max_simulated_time) + " s reached before equilibrium";
      break;
    }
    if (sys.steps() >= opt.stop.max_steps) {
      reason = StopReason::StepLimit;
      message = "step limit " + std::to_string(opt.stop.max_steps) + " reached before equilibrium";
      break;
    }
    // Interrupt.
    if (opt.handle_signals && g_interrupt.load() != 0) {
      ++ds.events.interrupts;
      if (sink) sink->event("interrupted by signal " + std::to_string(g_interrupt.load()), sys.steps());
      reason = StopReason::Interrupted;
      message = "interrupted by signal " + std::to_string(g_interrupt.load()) + " at step " + std::to_string(sys.steps());
      break;
    }
    // Checkpoints.
    if ((next_ckpt > 0 && sys.steps() >= next_ckpt) ||
        (opt.checkpoint_every_seconds > 0 && !opt.checkpoint_path.empty() &&
         std::chrono::duration<double>(now - last_checkpoint).count() >= opt.checkpoint_every_seconds)) {
      checkpoint();
      if (next_ckpt > 0) next_ckpt = (sys.steps() / opt.checkpoint_every_steps + 1) * opt.checkpoint_every_steps;
    }
    // Progress.
    if (sink && opt.progress_every_seconds > 0 &&
        std::chrono::duration<double>(now - last_progress).count() >= opt.progress_every_seconds) {
      ProgressLine pl;
      pl.step = sys.steps();
      pl.simulated_time = sys.time();
      pl.max_force_ratio = res.max_force_ratio;
      pl.target_force_ratio = opt.stop.max_force_ratio;
      pl.max_torque_ratio = res.max_torque_ratio;
      pl.kinetic_energy_ratio = ke_ratio;
      if (res.max_force_ratio > opt.stop.max_force_ratio) pl.unmet += " force";
      if (res.max_torque_ratio > opt.stop.max_force_ratio) pl.unmet += " torque";
      if (res.mean_force_ratio > opt.stop.mean_force_ratio) pl.unmet += " mean";
      if (ke_ratio > opt.stop.kinetic_energy_ratio) pl.unmet += " E_kin";
      if (res.n_contacts == 0) pl.unmet += " contacts";  // no contact yet: nothing is balanced
      if (pl.unmet.empty()) pl.unmet = " hold";  // met at this check, not yet at consecutive_checks of them
      pl.unmet.erase(0, 1);
      // The sphere holding a force or torque criterion, so that a creeper (sliding contacts, moving at
      // its dashpot terminal speed) is seen while the run goes on, not only in its summary.
      if (sink->wants_worst_sphere() &&
          (res.max_force_ratio > opt.stop.max_force_ratio || res.max_torque_ratio > opt.stop.max_force_ratio)) {
        const auto w = sys.worst_spheres(1);
        if (!w.empty()) {
          pl.has_worst = true;
          pl.worst = w.front();
          pl.worst_speed_d_per_s = w.front().speed / sys.nominal_diameter();
        }
      }
      const ProgressEstimate est = progress_rate.estimate(1.0);
      pl.steps_per_second = est.rate_per_second;
      pl.eta_seconds = est.eta_seconds;
      pl.at_target = est.at_target;
      sink->progress(pl);
      last_progress = now;
    }
  }
  const double wall = std::chrono::duration<double>(Clock::now() - t_start).count();
  // Final checkpoint first (its traces must not contain the end-of-run row, which a resumed run
  // takes itself), then the end-of-run trace row.
  if (!opt.checkpoint_path.empty()) checkpoint();
  ds.events.rebuilds += sys.rebuilds() - rebuilds0;
  if (ds.traces.empty() || ds.traces.back().step != sys.steps()) ds.traces.push_back(sample(sys, res, opt.stop.forces, ds.z0));

  RelaxResult out;
  ExplicitSummary& s = out.summary;
  s.converged = reason == StopReason::Equilibrium;
  s.stop_reason = reason;
  s.message = message;
  s.steps = sys.steps();
  s.resumed_from_step = resumed;
  s.simulated_time = sys.time();
  s.dt = sys.dt();
  s.rayleigh_time = sys.rayleigh_time();
  s.dt_over_rayleigh = sys.dt() / sys.rayleigh_time();
  s.mass_scaling = opt.integrator.mass_scaling;
  s.residual = res;
  s.residual_forces = opt.stop.forces;
  s.static_residual = sys.residuals(dem::ResidualForces::Static);
  s.worst_spheres = sys.worst_spheres(5);
  if (!s.converged && !s.worst_spheres.empty()) {
    // Where the residual sits, in words: a sphere creeping on its dashpots (fast, static ≫ dynamic)
    // is the usual reason a run stops at its limit on a large bed.
    const dem::SphereResidual& w = s.worst_spheres.front();
    char buf[256];
    std::snprintf(buf, sizeof buf,
                  "; worst sphere id %lld: force ratio %.3e (%.3e with its dashpots), torque %.3e, %d contacts (%d sliding), "
                  "speed %.3e d/s",
                  static_cast<long long>(w.id), w.force_ratio, w.dynamic_force_ratio, w.torque_ratio, w.contacts, w.sliding,
                  w.speed / sys.nominal_diameter());
    s.message += buf;
    // A creeper: its dashpots carry most of its imbalance. Say what balances it.
    if (w.sliding > 0 && w.dynamic_force_ratio < 0.1 * w.force_ratio)
      s.message += " (it slides at its dashpots' terminal speed, so the run can creep for a long time; --mode hybrid solves for a static state directly)";
  }
  s.kinetic_energy_ratio = ke_ratio;
  s.n_mobile = sys.n_mobile();
  s.n_fixed = sys.n_fixed();
  s.n_contacts = res.n_contacts;
  s.z_mean = res.z_mean;
  s.sliding_fraction = res.n_contacts > 0 ? static_cast<double>(res.n_sliding) / static_cast<double>(res.n_contacts) : 0.0;
  s.material = sys.material();
  s.damping = opt.integrator.damping;
  s.dashpot_stability = opt.integrator.dashpot_stability;
  s.pair = sys.mobile_pair_properties();
  s.events = ds.events;
  s.wall_seconds = wall;
  s.mobile_sphere_steps_per_second =
      wall > 0 ? static_cast<double>(sys.steps() - start_step) * static_cast<double>(sys.n_mobile()) / wall : 0.0;
  s.threads = opt.integrator.threads;
  out.state = sys.static_state();
  out.histories = sys.contact_histories();
  out.traces = std::move(ds.traces);
  if (sink) sink->message(std::string(s.converged ? "converged: " : "NOT converged: ") + out.summary.message);
  return out;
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

void write_explicit_run(const std::filesystem::path& dir, const RelaxResult& r) {
  nlohmann::json summary = r.summary.to_json();
  summary["route"] = r.summary.route;
  write_run_directory(dir, r.state, summary);
  write_traces_csv(dir / "traces.csv", r.traces);
}

}  // namespace packrelax::relax
