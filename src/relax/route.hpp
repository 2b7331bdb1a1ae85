#pragma once
// The route layer's one entry point: relax a packing by the explicit, implicit or hybrid route and
// get back one Outcome — how the solve ended (Status), the static state reached, the summary that
// summary.json holds, and the traces — whatever the route. write_outcome writes it as a run
// directory (relax/run_dir.hpp), summary.json last.
//
// Each route reports its own stop reason (relax::StopReason of the DEM driver, implicit::StopReason
// of stage 1, the hybrid's result, the friction stage's status); status_of maps each to one Status,
// one function per route. Outcome is a plain value type (no references, no callbacks).
#include <cstdint>
#include <filesystem>
#include <ostream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "model/material.hpp"
#include "model/packing.hpp"
#include "model/static_state.hpp"
#include "relax/explicit/explicit_relax.hpp"
#include "relax/hybrid/hybrid.hpp"
#include "relax/implicit/implicit.hpp"

namespace packrelax::relax {

enum class Route : std::uint8_t { Explicit, Implicit, Hybrid };
const char* to_string(Route r);  // "explicit", "implicit", "hybrid"
std::ostream& operator<<(std::ostream& os, Route r);
// Throws InputError naming the unknown route and the valid ones.
Route parse_route(const std::string& name);

// How a relaxation ended.
enum class Status : std::uint8_t {
  Converged,     // the route's equilibrium criteria are met (and a friction stage was not interrupted)
  LimitReached,  // a step, simulated-time, outer-iteration or wall-time limit ended it first
  Stalled,       // the residual stopped improving (explicit stall window, implicit stall)
  Diverged,      // the DEM state blew up (non-finite, runaway energy, overlap or displacement bound)
  Interrupted,   // SIGINT/SIGTERM (or a stop request) ended it, in stage 1 or in the friction stage
  Failed,        // the implicit solver could not go on (non-finite Newton value, failed factorisation)
};
const char* to_string(Status s);  // "converged", "limit_reached", "stalled", "diverged", "interrupted", "failed"
std::ostream& operator<<(std::ostream& os, Status s);

Status status_of(const ExplicitSummary& s);
Status status_of(const implicit::ImplicitResult& r);
Status status_of(const HybridResult& r);

// The route and the options of each route; relax() uses the route's own struct (hybrid: hybrid,
// whose dem and implicit members are its stages' options).
struct RouteOptions {
  Route route = Route::Explicit;
  ExplicitOptions dem;                 // the explicit route
  implicit::ImplicitOptions implicit;  // the implicit route
  HybridOptions hybrid;                // the hybrid route
  // Implicit and hybrid: SIGINT/SIGTERM end the implicit stages where they are (Status Interrupted)
  // and the state reached is returned, as the explicit driver does with ExplicitOptions::handle_signals.
  bool handle_signals = true;
  void validate() const;  // the chosen route's options; throws InputError
};

struct Outcome {
  Route route = Route::Explicit;
  Status status = Status::Failed;
  std::string message;     // how it ended, in words (the friction stage's line included)
  StaticState state;       // the state reached (also when not converged)
  nlohmann::json summary;  // summary.json without the StaticState fields: the route's summary + route, status
  // traces.csv: the DEM trace rows (explicit, hybrid) or the max force-or-torque ratio per outer
  // iteration (implicit).
  std::vector<TraceRow> dem_traces;
  std::vector<double> residual_history;
  bool converged() const { return status == Status::Converged; }
};

// Relaxes `packing` (mobility selected) by options.route. Validates the options first. The DEM's
// progress goes to `sink` (null: silent), the implicit stages' to ImplicitOptions::progress; a note
// on a large frictional bed for the implicit route goes to stderr.
Outcome relax(const Packing& packing, const Material& material, const RouteOptions& options,
              ProgressSink* sink = nullptr);

// Writes the run directory `dir` (relax/run_dir.hpp): spheres.csv, contacts.csv, state.vtp,
// contacts.vtp, traces.csv, then summary.json last, so that a directory with summary.json is
// complete. The explicit driver writes checkpoint.bin itself, at ExplicitOptions::checkpoint_path.
void write_outcome(const std::filesystem::path& dir, const Outcome& outcome);

}  // namespace packrelax::relax
