#pragma once
// Event-driven driver of the explicit (DEM) route: runs dem::DemSystem until a static state, and
// produces the StaticState, a Summary, traces, checkpoints and progress lines.
//
// The loop advances the DEM in chunks of `check_every` steps. After every chunk the driver collects
// the events of the chunk — contact made, contact lost, stick→slip, slip→stick (counted per pair by
// the integrator) — evaluates the residuals, and emits the driver events: equilibrium reached,
// diverged (NaN/inf state, runaway kinetic energy, an overlap beyond the bound, a sphere far from
// its start, mechanical energy gained), limit reached, interrupted (SIGINT/SIGTERM). From these it decides to stop, to sample a trace row, to write a
// checkpoint, and to print progress.
//
// Equilibrium (all of them, at a check):
//   max_i |F_i + m_i g| / ⟨|F_c|⟩ ≤ stop.max_force_ratio      (net force incl. gravity, mobile spheres)
//   ⟨|F_i + m_i g|⟩ / ⟨|F_c|⟩     ≤ stop.mean_force_ratio
//   max_i |T_i| / (⟨|F_c|⟩ R_i)   ≤ stop.max_force_ratio      (torque balance, same tolerance)
//   E_kin / E_el                  ≤ stop.kinetic_energy_ratio (E_el: elastic energy stored in contacts)
// F_i, T_i and F_c are the static law's (stop.forces = Static, default): the springs and Hertz forces
// at the current positions, no dashpot — see StopCriteria::forces for why the dashpots must not count.
// ⟨|F_c|⟩ is the mean magnitude of the contact forces touching a mobile sphere. A step or simulated-
// time limit ends the run with converged = false, never true (even if the criteria were met at the
// very last step they are checked first: a run that met them stops as converged before the limit).
//
// Divergence: any non-finite position/velocity/energy; E_kin > divergence.runaway_factor · E_avail
// with E_avail = E_el(start) + n_mobile m |g| d + E_kin(start) (the energy the system can draw on when
// every sphere falls one diameter); a contact overlap > divergence.max_overlap · d; a mobile sphere
// farther than divergence.max_displacement · d from its start (named: a stray sphere in free fall);
// E_kin + E_el + E_grav above its start value by divergence.energy_growth · E_avail (energy created
// by an unstable integration; the fastest sphere is named).
//
// Refused up front (InputError): dt above the Rayleigh time T_R of the smallest sphere (the bound of
// IntegratorOptions::dt_fraction), and a fresh run in which no mobile sphere is within the Verlet
// skin of any other sphere or touches a wall (the diameter is wrong; the message gives the median
// nearest-neighbour spacing of the mobile centres).
//
// Checkpoints: binary file (relax/explicit/checkpoint.hpp: driver counters + traces + DemSystem::save)
// written atomically every `checkpoint_every_steps` steps, every `checkpoint_every_seconds` of wall
// time, on SIGINT/SIGTERM (relax/stop_signal.hpp; the run then stops with stop_reason "interrupted"),
// and at the end. `resume_from` continues a run bit-for-bit: same packing, material and options are
// required (checked: the route and input fingerprint the checkpoint records, then sizes, dt, radii).
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "explicit/dem.hpp"
#include "model/material.hpp"
#include "model/packing.hpp"
#include "model/static_state.hpp"
#include "relax/stop_signal.hpp"

namespace packrelax::relax {

struct StopCriteria {
  double max_force_ratio = 1e-4;       // also the torque tolerance
  double mean_force_ratio = 1e-5;
  double kinetic_energy_ratio = 1e-10; // E_kin / E_el
  std::int64_t max_steps = 20'000'000; // limit ⇒ converged = false
  double max_simulated_time = 0.0;     // [s]; 0 = none; limit ⇒ converged = false
  std::int64_t check_every = 100;      // steps between residual checks
  int consecutive_checks = 1;          // the criteria must hold at this many successive checks: the DEM
                                       // residual oscillates, and one check below a threshold can be a
                                       // balanced instant of a moving bed
  // The forces the max/mean force and torque criteria balance. Static (default): the static law at
  // the current positions and springs, no dashpot — a static state is balanced without them. Dynamic:
  // the integrator's net forces, dashpots included; these also vanish on a sphere creeping at constant
  // speed on sliding contacts, its excess load carried by its tangential dashpots (the paper's law
  // adds the dashpot outside the Coulomb cap), and the kinetic-energy criterion does not see it:
  // measured on the shipped 10 000-sphere sample, the Dynamic run to 1e-10 stopped with sphere 939
  // rolling at 4 µm/s on three sliding contacts, 7e-5 in the static law. The hybrid route's switch
  // uses Dynamic (its implicit stage balances the static law). Static costs one more pass over the
  // pairs per check (~1 % of the run at check_every = 100).
  dem::ResidualForces forces = dem::ResidualForces::Static;
  // Stall: the run ends (converged = false, stop_reason "stalled") when the worst criterion relative
  // to its tolerance, max(F/tol, T/tol, mean/tol_mean, (E_kin/E_el)/tol_E), has not fallen below
  // (1 − stall_improvement) × its best value for stall_steps steps; 0 = off (default). Why it
  // exists: in the static law a sphere creeping on its dashpots can hold a large bed just above the
  // tolerance for as long as the step limit allows (6 980-mobile sample: 1.1e-4 from step ~300 000 to
  // 856 000 and on). Why it is off by default: runs that converge have long plateaus too, mostly on
  // E_kin/E_el — measured on the three tomo_5k samples (README; sampled at their progress lines,
  // every ~20 000 steps), windows without a 10 % gain of
  // 256 000, 493 000 and 956 000 steps before they converged at 483 100, 948 200 and 3 083 500
  // steps (up to 1.6 times the step of the best value) — so no window is safe for every bed.
  std::int64_t stall_steps = 0;
  double stall_improvement = 0.1;
  // Settling. A frictional bed can keep kinetic energy in motions its contacts do not dissipate: the
  // law has no rolling or twisting resistance, so a sphere held by two contacts spins about the axis
  // through them without loss (on a 586-mobile crop of the polydisperse sample, `--shell 7`, one
  // sphere spinning at 585 rad/s holds E_kin/E_el at 1.5e-5 for millions of steps with every force
  // criterion met). Once the force, mean and torque criteria have held and E_kin/E_el alone is above
  // its tolerance at every check for settle_after_steps steps, the driver switches on a drag on the
  // rotations (IntegratorOptions::spin_drag_time) with τ = settle_drag_steps · dt, and back to the
  // run's own when a force criterion fails again. The wait is short because near balance a spinning
  // sphere's contacts slip now and then and lift the max force ratio above its tolerance for a check
  // or two, which restarts it: on the 2 843-mobile polydisperse sample a quiet window of 50 000
  // steps came only after 283 400 (--diameter 1) and 393 100 steps (median diameter), and the runs
  // ended 3 700 and 1 300 steps later; with 5 000 they end after 204 500 and 168 800 steps.
  // The drag vanishes at rest and is not a contact force: it never changes what is balanced, it
  // removes the spin left in a bed that is balanced. It acts on the rotations only, and only while
  // the bed is balanced, because it must not slow the sliding and rolling by which a bed comes to
  // rest. 0 = off: the law's own dynamics until E_kin/E_el falls below its tolerance by itself.
  double settle_drag_steps = 500;
  std::int64_t settle_after_steps = 5'000;
};

struct DivergenceCriteria {
  double max_overlap = 0.05;      // in units of d
  double runaway_factor = 100.0;  // E_kin > factor · E_avail ⇒ diverged
  // A mobile sphere farther than this from its start [d] ⇒ diverged, named. A relaxation moves the
  // spheres of a packing by a fraction of d (0.03 d at most on the shipped cylinder); a sphere without
  // contact falls freely and passes 5 d within ~1e5 steps at the default dt.
  double max_displacement = 5.0;
  // Mechanical energy E_kin + E_el + E_grav gained since the start > energy_growth · E_avail ⇒
  // diverged, naming the fastest sphere. The dashpots, the Coulomb slip and the drag only dissipate,
  // so a gain is energy the integrator made: an unstable time step.
  double energy_growth = 0.1;
};

struct ExplicitOptions {
  dem::IntegratorOptions integrator;
  StopCriteria stop;
  DivergenceCriteria divergence;
  std::int64_t trace_every = 1000;        // steps between trace rows (a row is also taken at the start and end)
  double progress_every_seconds = 2.0;    // wall seconds between progress lines; ≤ 0 = never
  // > 0: a progress line at every N-th residual check of the run instead, whatever the wall time
  // (tests and tools that need a line at known checks); 0 = off (the wall-time interval applies).
  int progress_every_checks = 0;
  std::filesystem::path checkpoint_path;  // empty = no checkpoints
  std::int64_t checkpoint_every_steps = 0;     // 0 = off
  double checkpoint_every_seconds = 600.0;     // wall clock; ≤ 0 = off
  bool handle_signals = true;                  // SIGINT/SIGTERM ⇒ checkpoint and stop
  std::filesystem::path resume_from;           // a checkpoint written by a previous run; empty = fresh
  // The route recorded in the checkpoints, which a resume must match (relax/explicit/checkpoint.hpp):
  // "explicit", or "hybrid" for the hybrid route's DEM stage.
  std::string checkpoint_route = "explicit";
  // Throws InputError naming the bad field (integrator options included).
  void validate() const;
};

enum class StopReason : std::uint8_t { Equilibrium, StepLimit, TimeLimit, Diverged, Interrupted, Stalled };
const char* to_string(StopReason r);

struct TraceRow {
  std::int64_t step = 0;
  double time = 0;                   // [s]
  double barycentre_height = 0;      // mean z of the mobile spheres, in d
  double barycentre_change = 0;      // its change since the start, in d
  double mean_displacement = 0;      // mean |x − x0| of the mobile spheres, in d
  double max_displacement = 0;       // in d
  double mean_contacts = 0;          // z: contacts per mobile sphere (fixed partners included)
  double kinetic_energy = 0;         // [J]
  double max_force_ratio = 0;
  double mean_force_ratio = 0;
  double sliding_fraction = 0;       // sliding contacts / contacts
  // max_force_ratio/mean_force_ratio above are those of the stop criterion's forces (StopCriteria::
  // forces); these are always the static law's (no dashpot): the balance of the state if it were
  // stopped here.
  double static_max_force_ratio = 0, static_max_torque_ratio = 0;
};

struct EventCounts {
  std::int64_t contacts_made = 0, contacts_lost = 0, stick_to_slip = 0, slip_to_stick = 0;
  std::int64_t equilibrium_reached = 0, diverged = 0, checkpoints = 0, interrupts = 0, rebuilds = 0;
  std::int64_t settling_on = 0;       // settling drag switched on (StopCriteria::settle_drag_steps)
  std::int64_t first_settling_step = -1;
};

struct ExplicitSummary {
  std::string route = "explicit";
  bool converged = false;
  StopReason stop_reason = StopReason::StepLimit;
  std::string message;               // why it stopped, in words
  std::int64_t steps = 0;
  std::int64_t resumed_from_step = -1;  // -1: fresh run
  double simulated_time = 0, dt = 0, rayleigh_time = 0, dt_over_rayleigh = 0;
  double mass_scaling = 1.0;
  dem::Residuals residual;           // in the stop criterion's forces (residual_forces)
  dem::ResidualForces residual_forces = dem::ResidualForces::Static;
  // The final state's residual in the static law (no dashpot forces), whichever forces the criterion
  // used: with Dynamic it exceeds `residual` where dashpots still carry load.
  dem::Residuals static_residual;
  std::vector<dem::SphereResidual> worst_spheres;  // the 5 most unbalanced mobile spheres (static law)
  double kinetic_energy_ratio = 0;
  std::size_t n_mobile = 0, n_fixed = 0;
  std::int64_t n_contacts = 0;
  double z_mean = 0, sliding_fraction = 0;
  Material material;
  contact::DampingOptions damping;
  contact::LawOptions law;
  double settle_drag_steps = 0;      // StopCriteria::settle_drag_steps of the run
  std::int64_t settle_after_steps = 0;
  double dashpot_stability = 0;      // κ of the integrator's dashpot limiter (0 = none)
  // The final contacts whose normal / tangential dashpot that limiter binds (DemSystem::
  // dashpot_limiter_share): where it binds, the run's dissipation was κ m*/dt, not the law's β.
  dem::DemSystem::DashpotLimiterShare dashpot_limiter;
  contact::PairProperties pair;      // mobile–mobile pair properties used (k_n, k_t, γ_n, γ_t, ξ_ref)
  EventCounts events;
  double wall_seconds = 0, mobile_sphere_steps_per_second = 0;
  int threads = 1;
  // The progress interval used (ExplicitOptions::progress_every_seconds / progress_every_checks).
  double progress_every_seconds = 0;
  int progress_every_checks = 0;
  // Every field above, named as summary.json has them (route, converged, stop_reason, steps,
  // simulated_time_s, dt_s, dt_over_rayleigh, residual{max_force_ratio, mean_force_ratio}, n_mobile,
  // n_fixed, n_contacts, z_mean, sliding_fraction, material, damping, events, progress{every_seconds,
  // every_checks}).
  nlohmann::json to_json() const;
};

struct ExplicitResult {
  StaticState state;
  ExplicitSummary summary;
  std::vector<TraceRow> traces;
  // The Mindlin springs of the final contacts: what the hybrid route hands to the implicit stage.
  std::vector<dem::DemSystem::HistoryRecord> histories;
};

// What the driver reports while running. The default implementation prints a progress line on
// stderr; override to silence it or route it elsewhere.
struct ProgressLine {
  std::int64_t step = 0;
  double simulated_time = 0, max_force_ratio = 0, target_force_ratio = 0;
  double max_torque_ratio = 0, kinetic_energy_ratio = 0;
  std::string unmet;            // the equilibrium criteria not met at this check: "force torque mean E_kin
                                // contacts" (the last: no contact yet),
                                // or "hold" (all met, not yet at stop.consecutive_checks successive checks)
  double steps_per_second = 0;  // wall-clock rate
  // Estimated wall time to equilibrium: a log-linear fit over the checks of the last 30 s
  // (model/progress_rate.hpp) of the worst criterion relative to its tolerance,
  // max(F/tol, T/tol, mean/tol_mean, (E_kin/E_el)/tol_E); < 0 unknown (not falling).
  double eta_seconds = -1;
  bool at_target = false;       // every criterion met at this check (the hold is not)
  // With a force or torque criterion unmet: the most unbalanced sphere (static law), as in the summary.
  bool has_worst = false;
  dem::SphereResidual worst;
  double worst_speed_d_per_s = 0;  // its speed in diameters per second
  // With only E_kin/E_el unmet: the mobile sphere holding the most kinetic energy, so that what keeps
  // a balanced bed moving (a sphere spinning or rolling on two contacts, a rattler in its cage) is seen.
  bool has_kinetic = false;
  std::int64_t kinetic_id = 0;
  int kinetic_contacts = 0;
  double kinetic_share = 0;           // its fraction of E_kin
  double kinetic_rotational = 0;      // the rotational fraction of its own kinetic energy
};
class ProgressSink {
 public:
  virtual ~ProgressSink() = default;
  virtual void progress(const ProgressLine& line);                  // default: one line on stderr
  virtual void event(const std::string& what, std::int64_t step) {}  // driver events (equilibrium, …)
  virtual void message(const std::string& text);                    // default: stderr
  // Whether ProgressLine::worst is filled (one more static-law pass over the pairs per line): a sink
  // called at every check to time the run (benchmarks) declines it.
  virtual bool wants_worst_sphere() const { return true; }
};

// Runs the explicit route. The packing must have its mobility selected. `sink` may be null (silent).
// Throws InputError for bad input/options or an unreadable/mismatched checkpoint.
ExplicitResult relax_explicit(const Packing& packing, const Material& material, const ExplicitOptions& options,
                           ProgressSink* sink = nullptr);

// Writes DIR/summary.json, spheres.csv, contacts.csv (io/state_io.hpp), traces.csv and state.vtp
// (every file atomically). Creates DIR if needed.
void write_explicit_run(const std::filesystem::path& dir, const ExplicitResult& result);

// Writes traces.csv (header: step,time_s,barycentre_height_d,barycentre_change_d,mean_displacement_d,
// max_displacement_d,mean_contacts,kinetic_energy_J,max_force_ratio,mean_force_ratio,sliding_fraction,
// static_max_force_ratio,static_max_torque_ratio).
void write_traces_csv(const std::filesystem::path& path, const std::vector<TraceRow>& rows);

}  // namespace packrelax::relax
