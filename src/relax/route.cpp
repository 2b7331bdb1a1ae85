#include "relax/route.hpp"

#include <iostream>
#include <sstream>

#include "io/atomic_file.hpp"
#include "io/csv.hpp"
#include "relax/run_dir.hpp"
#include "relax/stop_signal.hpp"

namespace packrelax::relax {

const char* to_string(Route r) {
  switch (r) {
    case Route::Explicit: return "explicit";
    case Route::Implicit: return "implicit";
    case Route::Hybrid: return "hybrid";
  }
  return "?";
}

std::ostream& operator<<(std::ostream& os, Route r) { return os << to_string(r); }

Route parse_route(const std::string& name) {
  for (const Route r : {Route::Explicit, Route::Implicit, Route::Hybrid})
    if (name == to_string(r)) return r;
  throw InputError("unknown mode '" + name + "' (explicit, implicit, hybrid)");
}

const char* to_string(Status s) {
  switch (s) {
    case Status::Converged: return "converged";
    case Status::LimitReached: return "limit_reached";
    case Status::Stalled: return "stalled";
    case Status::Diverged: return "diverged";
    case Status::Interrupted: return "interrupted";
    case Status::Failed: return "failed";
  }
  return "?";
}

std::ostream& operator<<(std::ostream& os, Status s) { return os << to_string(s); }

Status status_of(const ExplicitSummary& s) {
  switch (s.stop_reason) {
    case StopReason::Equilibrium: return Status::Converged;
    case StopReason::StepLimit:
    case StopReason::TimeLimit: return Status::LimitReached;
    case StopReason::Stalled: return Status::Stalled;
    case StopReason::Diverged: return Status::Diverged;
    case StopReason::Interrupted: return Status::Interrupted;
  }
  return Status::Failed;
}

namespace {

// A friction stage ended by a signal: the run did not finish what it was asked to, even though
// stage 1 converged.
bool stage2_interrupted(const std::optional<friction::FrictionResult>& f) {
  return f && f->summary.status == friction::FrictionStatus::Interrupted;
}

}  // namespace

Status status_of(const implicit::ImplicitResult& r) {
  using implicit::StopReason;
  switch (r.summary.stop_reason) {
    case StopReason::Converged: return stage2_interrupted(r.friction) ? Status::Interrupted : Status::Converged;
    case StopReason::MaxOuterIterations:
    case StopReason::WallTimeLimit: return Status::LimitReached;
    case StopReason::Stalled: return Status::Stalled;
    case StopReason::NewtonNonFinite:
    case StopReason::NewtonFactorizationFailed: return Status::Failed;
    case StopReason::Interrupted: return Status::Interrupted;
  }
  return Status::Failed;
}

// A DEM transient that diverged or was interrupted ends the route there, and so does a DEM run on
// (HybridFinalState::DemFinished) that did not reach the explicit route's stop; otherwise the
// implicit stage's ending is the route's, whichever state (implicit or DEM) the route returns.
Status status_of(const HybridResult& r) {
  if (r.dem_failed) return status_of(r.dem.summary);
  if (r.final_state == HybridFinalState::DemFinished && r.dem.summary.stop_reason != StopReason::Equilibrium)
    return status_of(r.dem.summary);
  return status_of(r.implicit);
}

void RouteOptions::validate() const {
  switch (route) {
    case Route::Explicit: dem.validate(); return;
    case Route::Implicit: implicit.validate(); return;
    case Route::Hybrid: hybrid.validate(); return;
  }
}

namespace {

// One line on the friction stage for the terminal (summary.json has the full report).
std::string friction_stage_line(const std::optional<friction::FrictionResult>& f) {
  if (!f) return "";
  const auto& s = f->summary;
  double fn = 0;
  for (const auto& c : f->forces) fn += c.normal;
  std::ostringstream os;
  os << "\nfriction stage (Ipopt): " << friction::to_string(s.status) << ": " << s.message;
  // Forces of a network Ipopt did not certify (a failed or capped solve) are not a result: no numbers.
  if (f->ok())
    os << "; " << s.n_sliding << " of " << s.n_contacts << " contacts sliding; mean normal force "
       << (f->forces.empty() ? 0.0 : fn / static_cast<double>(f->forces.size()))
       << " N (the history-free network: no trapped stress)";
  return os.str();
}

// Measured (README, Known limitations): with friction, the implicit route from the input converges
// on the 155- and 334-mobile beds of the tests and not on the 2 836- and 6 980-mobile samples (above
// 1e-2 after 180 s). Say so before a user waits for it.
void warn_large_frictional_bed(const Packing& p, const Material& material) {
  constexpr std::size_t kLargeBed = 1000;
  std::size_t n_mobile = 0;
  for (const Mobility m : p.mobility) n_mobile += m == Mobility::Mobile;
  if (material.friction > 0 && n_mobile > kLargeBed)
    std::cerr << "implicit: note: " << n_mobile
              << " mobile spheres with friction. The implicit route from the input has converged on beds of up to"
                 " 334 mobile spheres, not on the 2 836-mobile sample (still above a force ratio of 1e-2 after"
                 " 180 s); --mode hybrid is the route for large beds (README, Known limitations).\n";
}

// The implicit stages poll the process-wide stop record (relax/stop_signal.hpp) besides any stop
// request of their own.
implicit::ImplicitOptions with_signal_stop(implicit::ImplicitOptions o, bool handle_signals) {
  if (!handle_signals) return o;
  auto own = o.stop_requested;
  o.stop_requested = [own] { return interrupt_flag().load() != 0 || (own && own()); };
  return o;
}

Outcome explicit_outcome(ExplicitResult result) {
  Outcome out;
  out.route = Route::Explicit;
  out.status = status_of(result.summary);
  out.message = result.summary.message;
  out.summary = result.summary.to_json();
  out.dem_traces = std::move(result.traces);
  out.state = std::move(result.state);
  return out;
}

Outcome implicit_outcome(implicit::ImplicitResult result) {
  Outcome out;
  out.route = Route::Implicit;
  out.status = status_of(result);
  out.message = std::string(implicit::to_string(result.summary.stop_reason)) + ": " + result.summary.message +
                friction_stage_line(result.friction);
  out.summary = result.summary_json();
  for (const auto& h : result.summary.residual_history) out.residual_history.push_back(h.ratio);
  out.state = std::move(result.state);
  return out;
}

// The hybrid's state is the implicit stage's (or the DEM's, when the implicit stage ended worse);
// when the DEM failed, no implicit stage ran and the DEM's state is the one reached.
Outcome hybrid_outcome(HybridResult result) {
  Outcome out;
  out.route = Route::Hybrid;
  out.status = status_of(result);
  out.message = result.message + friction_stage_line(result.implicit.friction);
  out.summary = result.summary_json();
  out.dem_traces = std::move(result.dem.traces);
  if (result.dem_failed) {
    out.state = std::move(result.dem.state);
    out.state.route = "hybrid";
  } else {
    out.state = std::move(result.implicit.state);
  }
  return out;
}

}  // namespace

Outcome relax(const Packing& packing, const Material& material, const RouteOptions& options, ProgressSink* sink) {
  options.validate();
  Outcome out;
  if (options.route == Route::Explicit) {
    out = explicit_outcome(relax_explicit(packing, material, options.dem, sink));
  } else {
    // SIGINT/SIGTERM end the implicit stages where they are, as the wall-time limit does, and the
    // state reached is returned (Status Interrupted) instead of the process dying mid-solve.
    StopSignals signals(options.handle_signals);
    if (options.route == Route::Implicit) {
      warn_large_frictional_bed(packing, material);
      out = implicit_outcome(
          implicit::relax_implicit(packing, material, with_signal_stop(options.implicit, options.handle_signals)));
    } else {
      HybridOptions ho = options.hybrid;
      ho.implicit = with_signal_stop(ho.implicit, options.handle_signals);
      out = hybrid_outcome(relax_hybrid(packing, material, ho, sink));
    }
  }
  out.summary["route"] = to_string(out.route);
  out.summary["status"] = to_string(out.status);
  return out;
}

namespace {

void write_residual_history(const std::filesystem::path& path, const std::vector<double>& history) {
  write_file_atomically(path, [&](std::ostream& os) {
    CsvWriter w(os, {"outer_iteration", "max_force_or_torque_ratio"});
    for (std::size_t k = 0; k < history.size(); ++k) {
      w << static_cast<std::int64_t>(k) << history[k];
      w.end_row();
    }
  });
}

}  // namespace

void write_outcome(const std::filesystem::path& dir, const Outcome& outcome) {
  std::filesystem::create_directories(dir);
  write_state_files(dir, outcome.state);
  if (outcome.route == Route::Implicit)
    write_residual_history(dir / "traces.csv", outcome.residual_history);
  else
    write_traces_csv(dir / "traces.csv", outcome.dem_traces);
  write_summary(dir, outcome.state, outcome.summary);
}

}  // namespace packrelax::relax
