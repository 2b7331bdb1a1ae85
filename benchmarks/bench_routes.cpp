// Explicit vs implicit vs hybrid, side by side in one run (issue 4, "Benchmark"). A comparison
// driver, not a timed test: nothing here is asserted.
//
// For every bed given on the command line (a packing file with the CLI's packing and region
// options: src/app/cli_common, the same code as `packrelax relax`) and every friction case, the
// driver runs the requested routes from the SAME input (the packing with its mobile region selected)
// and reports, per route:
//   * the wall time from the start of the route (set-up included) at which the max force ratio
//     max_i |F_i + m_i g| / <|F_c|> over the mobile spheres FIRST drops to each threshold
//     (default 1e-2, 1e-4, ..., 1e-12), or "never" within the route's budget;
//   * the final force and torque ratios, the stop reason, the total wall time;
//   * z_c (mean contacts per mobile sphere, fixed partners included), q (analysis::slip_fraction,
//     |F_t| >= mu F_n (1 - 1e-6), over the contacts touching a mobile sphere), the number of contacts
//     and the spheres the implicit stage froze;
// and, per pair of routes, the contact-set overlap (common contacts / union, pairs keyed by sphere
// index) and the mean |F_n^A - F_n^B| over the common contacts, relative to their mean F_n.
//
// Where the force ratios come from:
//   explicit  relax::relax_explicit with a ProgressSink whose progress() is called after EVERY residual
//             check (progress_every_seconds ~ 0): the driver checks every `--check-every` steps (the
//             route's default, 100) and the sink records (wall time, max force ratio) there. The final
//             check (the one that stops the run) is taken from the summary at the time of the
//             "equilibrium reached" / "interrupted" event. The cost of a check (residuals, energies,
//             finiteness scan) is calibrated on the input state before the run and printed, with the
//             time spent in the sink itself. The explicit stop is max force AND torque ratio <= --target
//             (mean ratio too; the kinetic-energy criterion is disabled, as the hybrid route does), a
//             step limit (--max-steps) or the wall budget (--budget-seconds: the sink raises
//             relax::interrupt_flag(), the driver stops at the next check, stop reason "interrupted").
//             Its ratios are the static law's (relax::StopCriteria::forces, no dashpot), as the implicit
//             stages' are; the hybrid's DEM part switches on the DEM's own forces (relax/hybrid.cpp).
//   implicit  implicit::relax_implicit; ImplicitOptions::on_progress is called at every entry of
//             ImplicitSummary::residual_history (ratio and elapsed seconds) and gives the force
//             ratio on its own, which is what is compared with the explicit route (residual_history is the
//             max(force, torque) ratio: its crossing times are the CSV's t_force_or_torque_* columns, and
//             both ratios go to --traces). The implicit stages report once per outer iteration (and per
//             pseudo-transient step where the solver takes them; a single iteration can cross several
//             thresholds) and stop at ImplicitOptions::max_wall_seconds = --budget-seconds (stop
//             "wall_time_limit", checked at every pseudo-transient step and outer iteration), returning
//             the state reached. --max-outer-iterations is the other implicit budget.
//   hybrid    relax::relax_hybrid (DEM until --hybrid-switch-ratio has held at --hybrid-switch-hold
//             successive checks, then the implicit stages with the DEM's springs): the DEM part as
//             explicit, the implicit part as implicit, on one clock; the wall budget covers both (the DEM
//             part is interrupted, the implicit part gets HybridOptions::max_wall_seconds).
//             --relax-stops: explicit and hybrid as `relax` runs them — the explicit stop's own
//             criteria (E_kin/E_el included) instead of --target, and the hybrid without a route wall
//             limit, so that its implicit stage has its own budget and the DEM runs on to the explicit
//             stop when that stage does not balance (the sink still interrupts at the budget).
// A second table gives, per threshold, the time after which every later sample stayed below it (to
// the end of the run): the DEM ratio fluctuates, and the hybrid's implicit stage may start above the
// DEM's last value, so the first crossing alone can flatter a route.
// Ratios of the implicit stages exclude the spheres they froze (rattlers, unbalanceable spheres on
// <= 2 contacts); the explicit ratio includes every mobile sphere. The "frozen" column says how many.
//
// Usage:
//   bench_routes [driver options] --bed FILE [bed options] [--bed FILE [bed options] ...]
// Bed options (per bed, the CLI's): --length-unit m|mm|um|d --diameter D --bead-diameter M --columns ..
//   --format --frame --container auto|cylinder|box|cluster --region shell|box|cylinder|sphere|mobile-count
//   --shell S --box .. --centre .. --radius R --z-range .. --mobile-count N --about-container-centre,
//   and --name LABEL (default: the file's stem).
// Driver options: --routes explicit,implicit,hybrid  --thresholds 1e-2,...,1e-12  --target R
//   --budget-seconds 300  --max-steps N  --max-outer-iterations N  --threads 1  --dt-fraction 0.15
//   --check-every 100  --hybrid-switch-ratio 1e-4  --relax-stops  --frictionless | --friction-cases material,0
//   --material/--friction/...  --csv FILE  --pairs-csv FILE  --traces FILE  --save-runs DIR  --quiet
//   --dry-run (read the beds, print their selection, stop). Later options override earlier ones.
// benchmarks/run_routes.sh runs it on the shipped beds. Exit code 0 when every route ran (converged or not), 2 on bad input.
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#ifdef _OPENMP
#include <omp.h>
#endif

#include <CLI/CLI.hpp>

#include "analysis/compare.hpp"
#include "analysis/contacts.hpp"
#include "app/cli_common.hpp"
#include "explicit/dem.hpp"
#include "relax/implicit/implicit.hpp"
#include "relax/explicit/explicit_relax.hpp"
#include "relax/hybrid/hybrid.hpp"
#include "relax/run_dir.hpp"

using namespace packrelax;
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

std::string loadavg() {
  std::ifstream in("/proc/loadavg");
  std::string a, b, c;
  in >> a >> b >> c;
  return a + " " + b + " " + c;
}

std::string now_string() {
  const std::time_t t = std::time(nullptr);
  char buf[64];
  std::strftime(buf, sizeof buf, "%Y-%m-%d %H:%M:%S", std::localtime(&t));
  return buf;
}

std::string fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  for (std::string t; std::getline(ss, t, sep);)
    if (!t.empty()) out.push_back(t);
  return out;
}

// ---- beds ----------------------------------------------------------------------------------------

struct BedSpec {
  std::string name;
  cli::PackingInputOptions input;
  cli::RegionCliOptions region;
};

struct Bed {
  std::string name, file, container, region;
  Packing packing;  // SI, mobility selected
  std::string diameter_source;
  double file_diameter = 0;
};

Bed load_bed(const BedSpec& spec, const Material& material) {
  Bed b;
  b.file = spec.input.path;
  b.name = spec.name.empty() ? fs::path(spec.input.path).stem().string() : spec.name;
  cli::LoadedPacking lp = cli::load_packing(spec.input, material, 2);
  b.packing = std::move(lp.packing);
  b.diameter_source = lp.diameter_source;
  b.file_diameter = lp.file_diameter;
  const ContainerFit fit = fit_container(b.packing, cli::make_container_options(spec.region));
  const RegionSummary rs = select_region(b.packing, fit, cli::make_region_options(spec.region));
  b.container = fit.describe();
  b.region = rs.describe();
  return b;
}

// ---- residual curves ----------------------------------------------------------------------------

struct Point {
  double t = 0;           // wall seconds since the start of the route
  double force = 0;       // max force ratio
  double torque = NAN;    // max torque ratio (NaN: not known at this point)
  std::int64_t k = 0;     // DEM step or implicit outer iteration
  char phase = 'E';       // 'E' DEM, 'I' implicit stage, 'B' DEM end known only as a bound (force <= value)
};

// Records the DEM's residual at every check; raises the interrupt flag at the wall budget.
class TimingSink : public relax::ProgressSink {
 public:
  TimingSink(Clock::time_point t0, double budget, bool verbose, std::string label)
      : t0_(t0), budget_(budget), verbose_(verbose), label_(std::move(label)) {}
  void progress(const relax::ProgressLine& l) override {
    const auto in = Clock::now();
    const double t = std::chrono::duration<double>(in - t0_).count();
    points.push_back({t, l.max_force_ratio, NAN, l.step, 'E'});
    if (budget_ > 0 && t >= budget_ && !budget_hit) {
      budget_hit = true;
      relax::interrupt_flag().store(SIGTERM);
    }
    if (verbose_ && t >= next_print_) {
      std::fprintf(stderr, "  [%s] %7.1f s  DEM step %lld  max force ratio %.3e\n", label_.c_str(), t,
                   static_cast<long long>(l.step), l.max_force_ratio);
      next_print_ = t + 15.0;
    }
    ++calls;
    sink_seconds += std::chrono::duration<double>(Clock::now() - in).count();
  }
  bool wants_worst_sphere() const override { return false; }  // called at every check: keep it cheap
  void event(const std::string& what, std::int64_t step) override {
    last_event_time = since(t0_);
    last_event = what;
  }
  void message(const std::string& text) override {
    const double t = since(t0_);
    if (setup_seconds < 0) setup_seconds = t;  // "dt = ...": the DemSystem is built, the loop starts
    last_message_time = t;
  }

  std::vector<Point> points;
  bool budget_hit = false;
  double sink_seconds = 0, setup_seconds = -1, last_event_time = -1, last_message_time = -1;
  std::string last_event;
  std::int64_t calls = 0;

 private:
  Clock::time_point t0_;
  double budget_;
  bool verbose_;
  std::string label_;
  double next_print_ = 0;
};

// The check that relax_explicit runs every check_every steps, timed on the input state: residuals,
// kinetic and elastic energy, the finiteness scan over the mobile spheres.
struct CheckCost {
  double check_seconds = 0, chunk_seconds = 0;  // per check, per check_every steps
};
CheckCost calibrate_check(const Packing& p, const Material& m, const dem::IntegratorOptions& io, std::int64_t every) {
  dem::DemSystem s(p, m, io);
  s.step(every);  // warm caches, first rebuild
  CheckCost c;
  const int reps_step = 2, reps_check = 5;
  auto t0 = Clock::now();
  for (int r = 0; r < reps_step; ++r) s.step(every);
  c.chunk_seconds = since(t0) / reps_step;
  double sink = 0;
  t0 = Clock::now();
  for (int r = 0; r < reps_check; ++r) {
    const dem::Residuals res = s.residuals(relax::ExplicitOptions{}.stop.forces);  // what the explicit route's check costs
    const double ke = s.kinetic_energy(), ee = s.elastic_energy();
    bool finite = true;
    for (std::size_t i = 0; i < s.size(); ++i)
      if (!s.is_fixed(i)) finite = finite && s.position(i).allFinite() && s.velocity(i).allFinite() && s.spin(i).allFinite();
    sink += res.max_force_ratio + ke + ee + (finite ? 0.0 : 1.0);
  }
  c.check_seconds = since(t0) / reps_check;
  if (!std::isfinite(sink)) c.check_seconds = NAN;  // keeps the loop alive; never expected
  return c;
}

// ---- one route ---------------------------------------------------------------------------------

struct Options {
  std::vector<std::string> routes = {"explicit", "implicit", "hybrid"};
  std::vector<double> thresholds = {1e-2, 1e-4, 1e-6, 1e-8, 1e-10, 1e-12};
  double target = -1;  // < 0: the smallest threshold
  double budget = 300;
  std::int64_t max_steps = 20'000'000;
  int max_outer = 300;
  int threads = 1;
  double dt_fraction = 0.15;
  std::int64_t check_every = 100;
  double switch_ratio = 1e-4;
  int switch_hold = 10;
  implicit::PseudoTransient transient = implicit::PseudoTransient::Auto;
  bool implicit_log = false;  // the implicit stages' own progress lines on stderr
  implicit::PolishBranches polish_branches = implicit::ImplicitOptions{}.polish.branches;
  double polish_start_ratio = implicit::ImplicitOptions{}.polish.start_ratio;
  double patch_fraction = -1;  // < 0: each route's default (implicit: off; hybrid: HybridOptions)
  double patch_radius = implicit::ImplicitOptions{}.patches.radius;
  int patch_rounds = implicit::ImplicitOptions{}.patches.rounds;
  int polish_krylov = -1;  // < 0: each route's default (implicit: ImplicitOptions, hybrid: HybridOptions)
  // The explicit and hybrid routes as `relax` runs them: the explicit stop's own criteria (E_kin/E_el
  // included, not --target), and the hybrid without a route wall limit (its implicit stage within
  // its own budget, the DEM running on to the explicit stop when it does not balance). The bench's
  // --budget-seconds still interrupts every route.
  bool relax_stops = false;
  bool quiet = false;
};

struct RouteRun {
  std::string bed, route;
  double mu = 0;
  bool converged = false, has_state = false;  // has_state: set once the route returned its state
  std::string stop, message;
  double wall = 0, setup = NAN;                 // total wall, time to the first residual
  double dem_seconds = NAN, implicit_seconds = NAN;
  std::int64_t steps = 0;
  int outer = 0, newton = 0;
  double final_force = NAN, final_torque = NAN, min_force = NAN;
  std::vector<Point> points;
  std::vector<double> t_first;                  // per threshold; NaN never
  std::vector<double> t_stay;                   // per threshold: from here on every sample stayed <= it (NaN: not so at the end)
  std::string dem_stop;                         // hybrid: how its DEM stage ended
  std::vector<bool> after_budget;               // reached, but after the budget (reported as never)
  std::vector<double> t_first_ft;               // implicit route: max(force, torque) from residual_history
  std::int64_t checks = 0;
  double sink_seconds = 0;
  CheckCost check;
  std::size_t n_frozen = 0, n_contacts = 0, n_with_fixed = 0;
  double z_c = NAN, q = NAN, q_flag = NAN, mean_fn = NAN;
  std::string load_start;
  StaticState state;
  nlohmann::json summary;
};

relax::ExplicitOptions explicit_options(const Options& o, double target) {
  relax::ExplicitOptions e;
  e.integrator.dt_fraction = o.dt_fraction;
  e.integrator.threads = o.threads;
  if (!o.relax_stops) {
    e.stop.max_force_ratio = target;
    e.stop.mean_force_ratio = target;
    e.stop.kinetic_energy_ratio = 1e300;  // residual criteria only (as the hybrid route does)
  }
  e.stop.max_steps = o.max_steps;
  e.stop.check_every = o.check_every;
  e.progress_every_seconds = 1e-300;    // progress() after every check
  e.checkpoint_every_seconds = 0;
  e.handle_signals = true;              // the budget uses the interrupt flag
  return e;
}

implicit::ImplicitOptions implicit_options(const Options& o, double target) {
  implicit::ImplicitOptions i;
  i.target_force_ratio = target;
  i.max_outer_iterations = o.max_outer;
  i.max_wall_seconds = o.budget;
  i.friction_stage = implicit::FrictionStage::Off;  // timed to force ratios: stage 1 only (stage 2 is reported by relax)
  i.transient.mode = o.transient;
  i.polish.branches = o.polish_branches;
  i.polish.start_ratio = o.polish_start_ratio;
  if (o.patch_fraction >= 0) i.patches.fraction = o.patch_fraction;
  i.patches.radius = o.patch_radius;
  i.patches.rounds = o.patch_rounds;
  if (o.polish_krylov >= 0) i.polish.krylov_iterations = o.polish_krylov;
  if (o.implicit_log) i.progress = &std::cerr;
  return i;
}

// Contacts touching a mobile sphere (the routes never list fixed-fixed pairs; filtered anyway).
std::vector<const ContactRecord*> mobile_contacts(const StaticState& s) {
  std::vector<const ContactRecord*> out;
  for (const auto& c : s.contacts) {
    const bool fi = s.mobility[c.i] == Mobility::Fixed, fj = s.mobility[c.j] == Mobility::Fixed;
    if (!(fi && fj) && c.overlap > 0) out.push_back(&c);
  }
  return out;
}

void fill_metrics(RouteRun& r, double mu) {
  const StaticState& s = r.state;
  const auto cs = mobile_contacts(s);
  std::size_t nmob = 0;
  for (auto m : s.mobility) nmob += m == Mobility::Mobile;
  double ends = 0, fn = 0;
  std::size_t flagged = 0;
  std::vector<ContactRecord> copy;
  copy.reserve(cs.size());
  for (const ContactRecord* c : cs) {
    ends += (s.mobility[c->i] == Mobility::Mobile) + (s.mobility[c->j] == Mobility::Mobile);
    r.n_with_fixed += (s.mobility[c->i] == Mobility::Fixed) || (s.mobility[c->j] == Mobility::Fixed);
    fn += c->normal_force;
    flagged += c->sliding;
    copy.push_back(*c);
  }
  r.n_contacts = cs.size();
  r.z_c = nmob ? ends / static_cast<double>(nmob) : NAN;
  r.mean_fn = cs.empty() ? NAN : fn / static_cast<double>(cs.size());
  r.q_flag = cs.empty() ? NAN : static_cast<double>(flagged) / static_cast<double>(cs.size());
  if (mu > 0) r.q = analysis::slip_fraction(copy, std::vector<char>(copy.size(), 1), mu, 1e-6).q;
}

void first_crossings(RouteRun& r, const std::vector<double>& thr, double budget) {
  r.t_first.assign(thr.size(), NAN);
  r.after_budget.assign(thr.size(), false);
  double mn = INFINITY;
  for (const Point& p : r.points) {
    mn = std::min(mn, p.force);
    for (std::size_t k = 0; k < thr.size(); ++k)
      if (std::isnan(r.t_first[k]) && p.force <= thr[k]) r.t_first[k] = p.t;
  }
  r.min_force = std::isfinite(mn) ? mn : NAN;
  // Sustained: the first sample after which no sample (to the end of the run) is above the threshold.
  r.t_stay.assign(thr.size(), NAN);
  for (std::size_t k = 0; k < thr.size(); ++k) {
    for (std::size_t q = r.points.size(); q-- > 0;) {
      if (r.points[q].force > thr[k]) break;
      r.t_stay[k] = r.points[q].t;
    }
    if (budget > 0 && r.t_stay[k] > budget) r.t_stay[k] = NAN;
  }
  for (std::size_t k = 0; k < thr.size(); ++k)
    if (budget > 0 && r.t_first[k] > budget) {
      r.after_budget[k] = true;
      r.t_first[k] = NAN;
    }
}

// Records the implicit stages' residuals on the route's clock.
struct ImplicitRecorder {
  Clock::time_point t0;
  std::vector<Point>* points = nullptr;
  bool verbose = false;
  std::string label;
  double offset = NAN;  // route clock - relax_implicit's elapsed_seconds
  double next_print = 0;
  std::size_t frozen = 0;
  void operator()(const implicit::ImplicitProgress& p) {
    const double t = since(t0);
    if (std::isnan(offset)) offset = t - p.elapsed_seconds;
    points->push_back({t, p.max_force_ratio, p.max_torque_ratio, p.outer_iteration, 'I'});
    frozen = p.n_frozen;
    if (verbose && t >= next_print) {
      std::fprintf(stderr, "  [%s] %7.1f s  implicit outer %d  force %.3e torque %.3e  frozen %zu\n", label.c_str(), t,
                   p.outer_iteration, p.max_force_ratio, p.max_torque_ratio, p.n_frozen);
      next_print = t + 5.0;
    }
  }
};

void finish(RouteRun& r, const Options& o) {
  first_crossings(r, o.thresholds, o.budget);
  if (!o.quiet)
    std::fprintf(stderr, "[%s mu=%g %s] %s: %s in %.2f s, final force %.3e torque %.3e\n", r.bed.c_str(), r.mu,
                 r.route.c_str(), r.converged ? "converged" : "not converged", r.stop.c_str(), r.wall, r.final_force,
                 r.final_torque);
}

RouteRun run_route(const Bed& bed, const Material& m, const std::string& route, const Options& o) {
  const double target = o.target > 0 ? o.target : *std::min_element(o.thresholds.begin(), o.thresholds.end());
  RouteRun r;
  r.bed = bed.name;
  r.route = route;
  r.mu = m.friction;
  r.load_start = loadavg();
  const std::string label = bed.name + " mu=" + fmt("%g", m.friction) + " " + route;
  if (!o.quiet) std::fprintf(stderr, "[%s] start (load %s)\n", label.c_str(), r.load_start.c_str());
#ifdef _OPENMP
  omp_set_num_threads(o.threads);  // CHOLMOD's OpenMP regions in the implicit stages
#endif
  if (route == "explicit" || route == "hybrid") {
    r.check = calibrate_check(bed.packing, m, explicit_options(o, target).integrator, o.check_every);
  }
  const auto t0 = Clock::now();
  if (route == "explicit") {
    TimingSink sink(t0, o.budget, !o.quiet, label);
    const relax::ExplicitResult res = relax::relax_explicit(bed.packing, m, explicit_options(o, target), &sink);
    r.wall = since(t0);
    relax::interrupt_flag().store(0);
    const auto& S = res.summary;
    r.points = sink.points;
    const double t_end = sink.last_event_time >= 0 && (r.points.empty() || sink.last_event_time >= r.points.back().t)
                             ? sink.last_event_time
                             : sink.last_message_time;
    r.points.push_back({t_end, S.residual.max_force_ratio, S.residual.max_torque_ratio, S.steps, 'E'});
    r.converged = S.converged;
    r.stop = sink.budget_hit && S.stop_reason == relax::StopReason::Interrupted ? "wall_budget" : relax::to_string(S.stop_reason);
    r.message = S.message;
    r.setup = sink.setup_seconds;
    r.dem_seconds = r.wall;
    r.steps = S.steps;
    r.final_force = S.residual.max_force_ratio;
    r.final_torque = S.residual.max_torque_ratio;
    r.checks = sink.calls + 1;
    r.sink_seconds = sink.sink_seconds;
    r.state = res.state;
    r.summary = S.to_json();
  } else if (route == "implicit") {
    implicit::ImplicitOptions io = implicit_options(o, target);
    ImplicitRecorder rec{t0, &r.points, !o.quiet, label};
    io.on_progress = [&rec](const implicit::ImplicitProgress& p) { rec(p); };
    implicit::ImplicitResult res = implicit::relax_implicit(bed.packing, m, io);
    r.wall = since(t0);
    const auto& S = res.summary;
    r.converged = S.converged;
    r.stop = implicit::to_string(S.stop_reason);
    r.message = S.message;
    r.setup = r.points.empty() ? NAN : r.points.front().t;
    r.implicit_seconds = r.wall;
    r.outer = S.outer_iterations;
    r.newton = S.newton_iterations;
    r.final_force = S.max_force_ratio;
    r.final_torque = S.max_torque_ratio;
    r.n_frozen = S.frozen_rattlers.size() + S.frozen_few_contacts.size();
    // max(force, torque) from residual_history, on the route's clock.
    r.t_first_ft.assign(o.thresholds.size(), NAN);
    const double off = std::isnan(rec.offset) ? 0.0 : rec.offset;
    for (const auto& point : S.residual_history)
      for (std::size_t k = 0; k < o.thresholds.size(); ++k)
        if (std::isnan(r.t_first_ft[k]) && point.ratio <= o.thresholds[k]) r.t_first_ft[k] = point.seconds + off;
    for (auto& t : r.t_first_ft)
      if (o.budget > 0 && t > o.budget) t = NAN;
    r.summary = res.summary_json();
    r.state = std::move(res.state);
  } else {  // hybrid
    relax::HybridOptions ho;
    ho.dem = explicit_options(o, target);
    ho.implicit = implicit_options(o, target);
    ho.switch_ratio = o.switch_ratio;
    if (o.patch_fraction >= 0) ho.patch_fraction = o.patch_fraction;
    if (o.polish_krylov >= 0) ho.polish_krylov_iterations = o.polish_krylov;
    TimingSink sink(t0, o.budget, !o.quiet, label);
    ho.switch_hold_checks = o.switch_hold;
    ho.max_wall_seconds = o.relax_stops ? 0.0 : o.budget;  // 0: the DEM may run on (the sink still interrupts)
    ImplicitRecorder rec{t0, &r.points, !o.quiet, label};
    ho.implicit.on_progress = [&rec](const implicit::ImplicitProgress& p) { rec(p); };
    relax::HybridResult res = relax::relax_hybrid(bed.packing, m, ho, &sink);
    r.wall = since(t0);
    relax::interrupt_flag().store(0);
    const auto& D = res.dem.summary;
    // DEM points first (the sink), its final check, then the implicit stage's points.
    std::vector<Point> pts = sink.points;
    const double t_dem_end = sink.last_event_time >= 0 ? sink.last_event_time : sink.last_message_time;
    pts.push_back({t_dem_end, D.residual.max_force_ratio, D.residual.max_torque_ratio, D.steps, 'E'});
    pts.insert(pts.end(), r.points.begin(), r.points.end());
    // With a run-on the DEM's later points follow the implicit stage's: the samples in time order.
    std::stable_sort(pts.begin(), pts.end(), [](const Point& a, const Point& b) { return a.t < b.t; });
    r.points = std::move(pts);
    r.setup = sink.setup_seconds;
    r.steps = D.steps;
    r.dem_seconds = sink.last_message_time;
    r.checks = sink.calls + 1;
    r.sink_seconds = sink.sink_seconds;
    r.converged = res.converged;
    r.message = res.message;
    r.dem_stop = relax::to_string(D.stop_reason);
    if (res.dem_failed) {
      r.stop = sink.budget_hit ? "wall_budget (DEM)" : std::string("dem_") + relax::to_string(D.stop_reason);
      r.final_force = D.residual.max_force_ratio;
      r.final_torque = D.residual.max_torque_ratio;
      r.state = res.dem.state;
    } else {
      const auto& S = res.implicit.summary;
      r.stop = implicit::to_string(S.stop_reason);
      if (D.stop_reason != relax::StopReason::Equilibrium) r.stop += " (DEM: " + std::string(relax::to_string(D.stop_reason)) + ")";
      r.implicit_seconds = r.wall - (std::isnan(rec.offset) ? r.dem_seconds : rec.offset);
      r.outer = S.outer_iterations;
      r.newton = S.newton_iterations;
      r.final_force = S.max_force_ratio;
      r.final_torque = S.max_torque_ratio;
      r.n_frozen = S.frozen_rattlers.size() + S.frozen_few_contacts.size();
      if (res.final_state != relax::HybridFinalState::Implicit) {  // the route discarded its implicit stage
        r.final_force = D.residual.max_force_ratio;
        r.final_torque = D.residual.max_torque_ratio;
        if (res.final_state == relax::HybridFinalState::Dem) {
          r.stop += " (DEM state kept)";
        } else {  // ... and the DEM ran on; the implicit stage's own stop is in the summary
          r.implicit_seconds = S.seconds_total;
          r.stop = std::string("ran on: ") + relax::to_string(D.stop_reason);
        }
      }
      r.state = std::move(res.implicit.state);
    }
    r.summary = res.summary_json();
  }
  r.has_state = true;
  fill_metrics(r, m.friction);
  finish(r, o);
  return r;
}

// ---- pairs -------------------------------------------------------------------------------------

struct PairRow {
  std::string bed, a, b;
  double mu = 0;
  std::size_t n_a = 0, n_b = 0, common = 0;
  double jaccard = NAN, mean_dfn = NAN, max_dfn = NAN, mean_fn = NAN;
  double bearing_jaccard = NAN;  // the same over the contacts carrying ≥ 1e-3 × their route's mean F_n
};

// A contact below 1e-3 of the mean normal force is, to the resolution of the input, as well open as
// closed: 1e-3 ⟨F_n⟩ is an overlap of 1e-2 of the mean one (Hertz, ξ ∝ F^(2/3)), ~1e-5 d here,
// against ~1e-3 d of tomographic precision (analysis::CompareOptions::bearing_fraction).
PairRow compare(const RouteRun& A, const RouteRun& B) {
  PairRow p;
  p.bed = A.bed;
  p.mu = A.mu;
  p.a = A.route;
  p.b = B.route;
  if (!A.has_state || !B.has_state) return p;  // a route that did not run: nothing to compare
  const analysis::StateComparison c = analysis::compare_states(A.state, B.state);
  p.n_a = c.contacts_a;
  p.n_b = c.contacts_b;
  p.common = c.common;
  p.jaccard = c.common_over_union;
  p.bearing_jaccard = c.bearing_common_over_union;
  if (c.common > 0) {
    p.mean_fn = c.mean_normal_force;
    p.mean_dfn = c.mean_normal_change;
    p.max_dfn = c.max_normal_change;
  }
  return p;
}

// ---- output ------------------------------------------------------------------------------------

std::string thr_label(double t) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.0e", t);
  std::string s = buf;  // "1e-02" -> "1e-2"
  const auto e = s.find("e-0");
  if (e != std::string::npos) s.erase(e + 2, 1);
  return s;
}

std::string time_cell(double t, bool after_budget) {
  if (std::isnan(t)) return after_budget ? "never*" : "never";
  return t < 10 ? fmt("%.3f", t) : fmt("%.1f", t);
}

std::string num(double v, const char* f) { return std::isfinite(v) ? fmt(f, v) : "-"; }

void print_tables(const std::vector<RouteRun>& runs, const std::vector<PairRow>& pairs, const Options& o) {
  std::printf("\nWall time [s] from the start of each route (set-up included) to the first max force ratio <= threshold\n");
  std::printf("%-22s %5s %-8s", "bed", "mu", "route");
  for (double t : o.thresholds) std::printf(" %8s", thr_label(t).c_str());
  std::printf(" %9s %9s %9s %-22s %6s %6s %8s %6s %9s\n", "final F", "final T", "wall[s]", "stop", "z_c", "q", "contacts",
              "frozen", "steps/its");
  for (const RouteRun& r : runs) {
    std::printf("%-22s %5.2f %-8s", r.bed.c_str(), r.mu, r.route.c_str());
    for (std::size_t k = 0; k < o.thresholds.size(); ++k) std::printf(" %8s", time_cell(r.t_first[k], r.after_budget[k]).c_str());
    std::string its;
    if (r.route == "explicit") its = std::to_string(r.steps);
    else if (r.route == "implicit") its = std::to_string(r.outer);
    else its = std::to_string(r.steps) + "+" + std::to_string(r.outer);
    std::printf(" %9s %9s %9.2f %-22s %6s %6s %8s %6zu %9s\n", num(r.final_force, "%.2e").c_str(),
                num(r.final_torque, "%.2e").c_str(), r.wall, r.stop.substr(0, 22).c_str(), num(r.z_c, "%.3f").c_str(),
                r.mu > 0 ? num(r.q, "%.4f").c_str() : "-", r.has_state ? std::to_string(r.n_contacts).c_str() : "-",
                r.n_frozen, its.c_str());
  }
  std::printf("\nWall time [s] after which the max force ratio stayed <= threshold at every later sample to the end of the run\n"
              "(differs from the first crossing where the DEM ratio fluctuates, or where the hybrid's implicit stage starts higher)\n");
  std::printf("%-22s %5s %-8s", "bed", "mu", "route");
  for (double t : o.thresholds) std::printf(" %8s", thr_label(t).c_str());
  std::printf("  %-22s\n", "hybrid DEM stage");
  for (const RouteRun& r : runs) {
    std::printf("%-22s %5.2f %-8s", r.bed.c_str(), r.mu, r.route.c_str());
    for (std::size_t k = 0; k < o.thresholds.size(); ++k) std::printf(" %8s", time_cell(r.t_stay[k], false).c_str());
    std::printf("  %-22s\n", r.dem_stop.c_str());
  }
  std::printf("(never = not reached within the route's budget: %g s wall and %lld DEM steps; implicit stages %d outer "
              "iterations;\n the implicit stages stop at the wall budget with stop 'wall_time_limit' and return the state reached;"
              " never* = reached only after the wall budget. steps/its: DEM steps, implicit outer iterations, "
              "hybrid DEM steps + outer iterations.\n z_c = contacts per mobile sphere incl. fixed partners; q = |F_t| >= "
              "mu F_n (1 - 1e-6) over those contacts; frozen = spheres the implicit stage froze.)\n",
              o.budget, static_cast<long long>(o.max_steps), o.max_outer);
  bool any_dem = false;
  for (const RouteRun& r : runs) any_dem = any_dem || r.route != "implicit";
  if (any_dem) {
    std::printf("\nResidual-check cost (DEM routes; check every %lld steps, calibrated on the input state):\n",
                static_cast<long long>(o.check_every));
    for (const RouteRun& r : runs) {
      if (r.route == "implicit") continue;
      std::printf("  %-22s mu %.2f %-8s check %.3f ms per %lld steps of %.3f ms (%.2f %%); %lld checks, sink %.3f ms in all;"
                  " set-up %.3f s; DEM %.2f s",
                  r.bed.c_str(), r.mu, r.route.c_str(), 1e3 * r.check.check_seconds, static_cast<long long>(o.check_every),
                  1e3 * r.check.chunk_seconds, 100.0 * r.check.check_seconds / r.check.chunk_seconds,
                  static_cast<long long>(r.checks), 1e3 * r.sink_seconds, r.setup, r.dem_seconds);
      if (r.route == "hybrid") std::printf(", implicit stage %.2f s", r.implicit_seconds);
      std::printf("\n");
    }
  }
  if (!pairs.empty()) {
    std::printf("\nFinal contact networks, pair by pair (contacts touching a mobile sphere, keyed by sphere pair)\n");
    std::printf("%-22s %5s %-19s %8s %8s %8s %10s %10s %12s %12s\n", "bed", "mu", "routes A / B", "n_A", "n_B", "common",
                "common/all", "bearing", "<|dFn|>/<Fn>", "max|dFn|/<Fn>");
    for (const PairRow& p : pairs) {
      if (std::isnan(p.jaccard)) {
        std::printf("%-22s %5.2f %-19s   (a route has no final state)\n", p.bed.c_str(), p.mu,
                    (p.a + " / " + p.b).c_str());
        continue;
      }
      std::printf("%-22s %5.2f %-19s %8zu %8zu %8zu %10.4f %10.4f %12s %12s\n", p.bed.c_str(), p.mu,
                  (p.a + " / " + p.b).c_str(), p.n_a, p.n_b, p.common, p.jaccard, p.bearing_jaccard,
                  num(p.mean_dfn, "%.3e").c_str(), num(p.max_dfn, "%.3e").c_str());
    }
    std::printf("(common/all = common / union; bearing = the same over the contacts with F_n >= %g of their route's mean; "
                "dFn over the common contacts, relative to their mean normal force)\n", analysis::CompareOptions{}.bearing_fraction);
  }
}

void write_csv(const fs::path& path, const std::vector<RouteRun>& runs, const Options& o, const std::map<std::string, Bed*>& beds) {
  std::ofstream f(path);
  f << "bed,file,n_spheres,n_mobile,n_fixed,mu,route,threads,budget_s,max_steps,max_outer_iterations,target,converged,stop,";
  for (double t : o.thresholds) f << "t_force_" << thr_label(t) << "_s,";
  for (double t : o.thresholds) f << "t_force_or_torque_" << thr_label(t) << "_s,";
  for (double t : o.thresholds) f << "t_stay_force_" << thr_label(t) << "_s,";
  f << "final_max_force_ratio,final_max_torque_ratio,min_max_force_ratio,wall_s,setup_s,dem_s,implicit_s,dem_steps,"
       "outer_iterations,newton_iterations,checks,check_ms,chunk_ms,sink_ms,n_contacts,n_contacts_with_fixed,z_c,q,"
       "q_route_flag,mean_fn_N,n_frozen,hybrid_dem_stop,loadavg_at_start\n";
  auto cell = [](double v) { return std::isfinite(v) ? fmt("%.6g", v) : std::string(); };
  for (const RouteRun& r : runs) {
    const Bed& b = *beds.at(r.bed);
    f << r.bed << ",\"" << b.file << "\"," << b.packing.size() << ',' << b.packing.count_mobile() << ',' << b.packing.count_fixed()
      << ',' << r.mu << ',' << r.route << ',' << o.threads << ',' << o.budget << ',' << o.max_steps << ',' << o.max_outer << ','
      << (o.target > 0 ? o.target : *std::min_element(o.thresholds.begin(), o.thresholds.end())) << ','
      << (r.converged ? 1 : 0) << ',' << '"' << r.stop << '"' << ',';
    for (std::size_t k = 0; k < o.thresholds.size(); ++k) f << (std::isnan(r.t_first[k]) ? "never" : cell(r.t_first[k])) << ',';
    for (std::size_t k = 0; k < o.thresholds.size(); ++k)
      f << (r.t_first_ft.empty() ? "" : (std::isnan(r.t_first_ft[k]) ? "never" : cell(r.t_first_ft[k]))) << ',';
    for (std::size_t k = 0; k < o.thresholds.size(); ++k) f << (std::isnan(r.t_stay[k]) ? "never" : cell(r.t_stay[k])) << ',';
    const bool dem = r.route != "implicit";
    f << cell(r.final_force) << ',' << cell(r.final_torque) << ',' << cell(r.min_force) << ',' << cell(r.wall) << ','
      << cell(r.setup) << ',' << cell(r.dem_seconds) << ',' << cell(r.implicit_seconds) << ',' << r.steps << ',' << r.outer
      << ',' << r.newton << ',' << (dem ? std::to_string(r.checks) : "") << ','
      << (dem ? cell(1e3 * r.check.check_seconds) : "") << ',' << (dem ? cell(1e3 * r.check.chunk_seconds) : "") << ','
      << (dem ? cell(1e3 * r.sink_seconds) : "") << ',' << r.n_contacts << ',' << r.n_with_fixed << ',' << cell(r.z_c)
      << ',' << cell(r.q) << ',' << cell(r.q_flag) << ',' << cell(r.mean_fn) << ',' << r.n_frozen << ",\"" << r.dem_stop
      << "\",\"" << r.load_start
      << "\"\n";
  }
  if (!f) throw InputError("cannot write " + path.string());
}

void write_pairs_csv(const fs::path& path, const std::vector<PairRow>& pairs) {
  std::ofstream f(path);
  f << "bed,mu,route_a,route_b,n_a,n_b,common,common_over_union,bearing_common_over_union,mean_abs_dfn_over_mean_fn,"
       "max_abs_dfn_over_mean_fn,mean_fn_N\n";
  auto cell = [](double v) { return std::isfinite(v) ? fmt("%.6g", v) : std::string(); };
  for (const PairRow& p : pairs)
    f << p.bed << ',' << p.mu << ',' << p.a << ',' << p.b << ',' << p.n_a << ',' << p.n_b << ',' << p.common << ','
      << cell(p.jaccard) << ',' << cell(p.bearing_jaccard) << ',' << cell(p.mean_dfn) << ',' << cell(p.max_dfn) << ','
      << cell(p.mean_fn) << '\n';
  if (!f) throw InputError("cannot write " + path.string());
}

void write_traces(const fs::path& path, const std::vector<RouteRun>& runs) {
  std::ofstream f(path);
  f << "bed,mu,route,phase,step_or_outer_iteration,wall_s,max_force_ratio,max_torque_ratio\n";
  for (const RouteRun& r : runs)
    for (const Point& p : r.points)
      f << r.bed << ',' << r.mu << ',' << r.route << ',' << (p.phase == 'E' ? "dem" : p.phase == 'B' ? "dem_end_upper_bound" : "implicit") << ',' << p.k << ','
        << fmt("%.6g", p.t) << ',' << fmt("%.6e", p.force) << ',' << (std::isnan(p.torque) ? "" : fmt("%.6e", p.torque))
        << '\n';
  if (!f) throw InputError("cannot write " + path.string());
}

// Splits argv at every "--bed": the first segment holds the driver options, each other one a bed.
std::vector<std::vector<std::string>> segments(int argc, char** argv) {
  std::vector<std::vector<std::string>> seg(1);
  for (int a = 1; a < argc; ++a) {
    const std::string s = argv[a];
    if (s == "--bed") seg.emplace_back();
    else seg.back().push_back(s);
  }
  return seg;
}

int parse_app(CLI::App& app, const std::string& prog, const std::vector<std::string>& args) {
  std::vector<const char*> v{prog.c_str()};
  for (const auto& s : args) v.push_back(s.c_str());
  try {
    app.parse(static_cast<int>(v.size()), v.data());
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? -1 : 2;  // -1: help printed
  }
  return 0;
}

void add_bed_options(CLI::App& app, BedSpec& b) {
  cli::add_packing_options(app, b.input);
  cli::add_region_options(app, b.region);
  app.add_option("--name", b.name, "Label of the bed in the tables (default: the file's stem)");
}

}  // namespace

int main(int argc, char** argv) try {
  Options o;
  cli::MaterialCliOptions mat;
  bool frictionless = false;
  std::string routes = "explicit,implicit,hybrid", thresholds, friction_cases = "material";
  std::string csv, pairs_csv, traces, save_runs;
  CLI::App app{"Explicit vs implicit vs hybrid relaxation routes, side by side (issue 4). Beds: --bed FILE [bed options], "
               "repeated; `--bed --help` lists the bed options."};
  app.option_defaults()->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);  // later options override (run_routes.sh)
  app.add_option("--routes", routes, "Routes to run, comma separated")->capture_default_str();
  app.add_option("--thresholds", thresholds, "Max-force-ratio thresholds, comma separated (default 1e-2,...,1e-12)");
  app.add_option("--target", o.target, "Stop target of every route (default: the smallest threshold)");
  app.add_option("--budget-seconds", o.budget, "Wall budget per route (explicit and DEM stages stop there; <= 0: none)")
      ->capture_default_str();
  app.add_option("--max-steps", o.max_steps, "DEM step budget (explicit route, hybrid DEM stage)")->capture_default_str();
  app.add_option("--max-outer-iterations", o.max_outer, "Implicit stages: outer-iteration budget")->capture_default_str();
  app.add_option("--threads", o.threads, "Threads: DEM force loop, and OpenMP (CHOLMOD) in the implicit stages")
      ->capture_default_str();
  app.add_option("--dt-fraction", o.dt_fraction, "DEM time step as a fraction of the Rayleigh time")->capture_default_str();
  app.add_option("--check-every", o.check_every, "DEM steps between residual checks")->capture_default_str();
  app.add_option("--hybrid-switch-ratio", o.switch_ratio, "Hybrid: DEM until this max force ratio")->capture_default_str();
  app.add_option("--hybrid-switch-hold", o.switch_hold, "Hybrid: ... held at this many successive DEM checks")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--implicit-transient", o.transient,
                 "Implicit stages: pseudo-transient path (auto: from the input with friction; on: also after the DEM)")
      ->transform(CLI::CheckedTransformer(std::map<std::string, implicit::PseudoTransient>{
          {"auto", implicit::PseudoTransient::Auto}, {"on", implicit::PseudoTransient::On}, {"off", implicit::PseudoTransient::Off}}));
  app.add_option("--polish-branches", o.polish_branches, "Implicit stages: stick/slip in the consistent polish")
      ->transform(CLI::CheckedTransformer(std::map<std::string, implicit::PolishBranches>{
          {"kernel", implicit::PolishBranches::Kernel}, {"active-set", implicit::PolishBranches::ActiveSet}}));
  app.add_option("--polish-start-ratio", o.polish_start_ratio, "Implicit stages: polish straight away below this ratio")
      ->capture_default_str();
  app.add_option("--patch-fraction", o.patch_fraction,
                 "Implicit stages: local patches around the spheres above this fraction of the max ratio (0: off; "
                 "default: the route's, off for implicit, 0.01 for hybrid)");
  app.add_option("--patch-radius", o.patch_radius, "Implicit stages: patch radius around those spheres [d]")->capture_default_str();
  app.add_option("--patch-rounds", o.patch_rounds, "Implicit stages: patch rounds before the global stage")->capture_default_str();
  app.add_option("--polish-krylov", o.polish_krylov,
                 "Implicit stages: GMRES iterations on a stale LU per polish step (0: an LU every step; default: the "
                 "route's, 0 for implicit, 20 for hybrid)");
  app.add_flag("--implicit-log", o.implicit_log, "Implicit stages: their own progress lines on stderr");
  app.add_flag("--frictionless", frictionless, "Only the mu = 0 case (same as --friction-cases 0)");
  app.add_option("--friction-cases", friction_cases,
                 "Friction cases, comma separated: 'material' (the material's mu, after --friction) or a number")
      ->capture_default_str();
  cli::add_material_options(app, mat);
  app.add_option("--csv", csv, "CSV file, one row per bed x friction case x route");
  app.add_option("--pairs-csv", pairs_csv, "CSV file of the pair comparisons (default: <csv stem>_pairs.csv)");
  app.add_option("--traces", traces, "CSV file of every residual sample (route clock, force and torque ratios)");
  app.add_option("--save-runs", save_runs, "Write each route's run directory (summary.json, contacts.csv, ...) under DIR");
  app.add_flag("--relax-stops", o.relax_stops,
               "Explicit and hybrid as `relax` runs them: the explicit stop's own criteria (E_kin/E_el included), "
               "the hybrid's DEM running on to it when the implicit stage does not balance (--budget-seconds still "
               "interrupts)");
  app.add_flag("--quiet", o.quiet, "No progress lines on stderr");
  bool dry_run = false;
  app.add_flag("--dry-run", dry_run, "Read the beds, print their selection (mobile/fixed counts) and stop");

  const auto seg = segments(argc, argv);
  if (const int rc = parse_app(app, argv[0], seg[0]); rc != 0) return rc < 0 ? 0 : rc;
  std::vector<BedSpec> specs;
  for (std::size_t s = 1; s < seg.size(); ++s) {
    BedSpec b;
    CLI::App bapp{"Bed options (after --bed): the packing file and the options of `packrelax relax`"};
    bapp.option_defaults()->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);
    add_bed_options(bapp, b);
    if (const int rc = parse_app(bapp, std::string(argv[0]) + " --bed", seg[s]); rc != 0) return rc < 0 ? 0 : rc;
    specs.push_back(std::move(b));
  }
  if (specs.empty()) throw InputError("no bed: give --bed FILE [bed options] (see --help)");
  o.routes = split(routes, ',');
  for (const auto& r : o.routes)
    if (r != "explicit" && r != "implicit" && r != "hybrid") throw InputError("unknown route '" + r + "'");
  if (!thresholds.empty()) {
    o.thresholds.clear();
    for (const auto& t : split(thresholds, ',')) o.thresholds.push_back(std::stod(t));
  }
  if (o.thresholds.empty()) throw InputError("--thresholds: none given");
  if (o.check_every <= 0 || o.max_steps <= 0 || o.max_outer <= 0 || o.threads < 1)
    throw InputError("--check-every, --max-steps, --max-outer-iterations and --threads must be >= 1");
  const Material base = cli::make_material(mat);
  std::vector<double> mus;
  for (const auto& c : split(frictionless ? "0" : friction_cases, ','))
    mus.push_back(c == "material" ? base.friction : std::stod(c));
  if (csv.size() && pairs_csv.empty()) {
    const fs::path p(csv);
    pairs_csv = (p.parent_path() / (p.stem().string() + "_pairs.csv")).string();
  }

  std::printf("bench_routes: %s; %ld cores online; load average at start: %s\n", now_string().c_str(),
              sysconf(_SC_NPROCESSORS_ONLN), loadavg().c_str());
  std::printf("CAVEAT: wall times on a shared machine; other jobs' load changes them (the load average is printed at the\n"
              "start of every route in the CSV and at the end): the timings are indicative, not a benchmark result.\n");
  const double target = o.target > 0 ? o.target : *std::min_element(o.thresholds.begin(), o.thresholds.end());
  std::printf("material %s (E = %.3g Pa, nu = %.2f, rho = %.0f kg/m3), friction cases:", base.name.c_str(),
              base.youngs_modulus, base.poisson_ratio, base.density);
  for (double mu : mus) std::printf(" %g", mu);
  std::printf("\nroutes:");
  for (const auto& r : o.routes) std::printf(" %s", r.c_str());
  std::printf("; target %.0e on every route; budget per route %.0f s wall, %lld DEM steps, %d implicit outer iterations; "
              "%d thread(s); DEM dt = %.3f T_R, residual check every %lld steps; hybrid switch at %.0e held %d checks; Ipopt stage off\n",
              target, o.budget, static_cast<long long>(o.max_steps), o.max_outer, o.threads, o.dt_fraction,
              static_cast<long long>(o.check_every), o.switch_ratio, o.switch_hold);
  if (o.relax_stops)
    std::printf("--relax-stops: explicit stops at relax's own criteria (max, torque 1e-4, mean 1e-5, E_kin/E_el 1e-10), "
                "not at the target; the hybrid's DEM runs on to them when its implicit stage does not balance\n");
  std::printf("implicit stages: pseudo-transient %s, polish branches %s, polish straight away below %.0e; local patches: "
              "fraction %g (implicit) / %g (hybrid), radius %g d, at most %d rounds; polish GMRES iterations %d (implicit) / %d (hybrid)\n",
              o.transient == implicit::PseudoTransient::On ? "on" : o.transient == implicit::PseudoTransient::Off ? "off" : "auto",
              o.polish_branches == implicit::PolishBranches::ActiveSet ? "active-set" : "kernel", o.polish_start_ratio,
              o.patch_fraction >= 0 ? o.patch_fraction : implicit::ImplicitOptions{}.patches.fraction,
              o.patch_fraction >= 0 ? o.patch_fraction : relax::HybridOptions{}.patch_fraction, o.patch_radius, o.patch_rounds,
              o.polish_krylov >= 0 ? o.polish_krylov : implicit::ImplicitOptions{}.polish.krylov_iterations,
              o.polish_krylov >= 0 ? o.polish_krylov : relax::HybridOptions{}.polish_krylov_iterations);

  std::vector<std::unique_ptr<Bed>> beds;
  std::map<std::string, Bed*> by_name;
  for (const BedSpec& s : specs) {
    beds.push_back(std::make_unique<Bed>(load_bed(s, base)));
    Bed& b = *beds.back();
    if (by_name.count(b.name)) b.name += "#" + std::to_string(beds.size());
    by_name[b.name] = &b;
    std::printf("bed %s: %s, %zu spheres, %zu mobile, %zu fixed; d = %.4g m (%s: %.6g file units); %s; %s\n", b.name.c_str(),
                b.file.c_str(), b.packing.size(), b.packing.count_mobile(), b.packing.count_fixed(), b.packing.nominal_diameter,
                b.diameter_source.c_str(), b.file_diameter, b.container.c_str(), b.region.c_str());
  }
  std::fflush(stdout);
  if (dry_run) return 0;

  std::vector<RouteRun> runs;
  std::vector<PairRow> pairs;
  for (const auto& bp : beds) {
    for (double mu : mus) {
      Material m = base;
      m.friction = mu;
      m.validate();
      const std::size_t first = runs.size();
      for (const auto& route : o.routes) {
        runs.push_back(run_route(*bp, m, route, o));
        if (!save_runs.empty()) {
          const fs::path dir = fs::path(save_runs) / bp->name / (fmt("mu%g", mu) + "_" + route);
          relax::write_run_directory(dir, runs.back().state, runs.back().summary);
        }
        runs.back().summary = nlohmann::json();
      }
      for (std::size_t a = first; a < runs.size(); ++a)
        for (std::size_t b = a + 1; b < runs.size(); ++b) pairs.push_back(compare(runs[a], runs[b]));
      for (std::size_t a = first; a < runs.size(); ++a) runs[a].state = StaticState{};  // memory: one group at a time
    }
  }
  print_tables(runs, pairs, o);
  if (!csv.empty()) {
    write_csv(csv, runs, o, by_name);
    std::printf("wrote %s\n", csv.c_str());
  }
  if (!pairs_csv.empty()) {
    write_pairs_csv(pairs_csv, pairs);
    std::printf("wrote %s\n", pairs_csv.c_str());
  }
  if (!traces.empty()) {
    write_traces(traces, runs);
    std::printf("wrote %s\n", traces.c_str());
  }
  std::printf("\nload average at end: %s (%ld cores online)\n", loadavg().c_str(), sysconf(_SC_NPROCESSORS_ONLN));
  return 0;
} catch (const std::exception& e) {
  std::fprintf(stderr, "bench_routes: %s\n", e.what());
  return 2;
}
