#pragma once
// The relaxation step shared by `relax` and `run`: route options on the command line, and one
// function that relaxes a packing (mobility selected) by the chosen route into a run directory.
#include <CLI/CLI.hpp>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "model/material.hpp"
#include "model/packing.hpp"
#include "model/static_state.hpp"

namespace packrelax::cli {

enum class Route { Explicit, Implicit, Hybrid };
Route parse_route(const std::string& name);

struct RouteCliOptions {
  std::string mode = "explicit";
  std::optional<double> dt;
  double dt_fraction = 0.15;
  std::int64_t max_steps = 20'000'000;
  std::int64_t stall_steps = 0;  // explicit: relax::StopCriteria::stall_steps (0 = off, the default)
  double max_force_ratio = -1;  // < 0: the route's default (explicit 1e-4, implicit 1e-10)
  int threads = 1;
  std::string resume;
  std::int64_t checkpoint_every = 0;
  double mass_scaling = 1.0;
  double progress_every = 2.0;
  std::vector<double> gravity = {0, 0, -9.81};
  // Ipopt stage 2 (friction-constrained force network), run after a converged stage 1 ("on").
  std::string friction_stage = "on";
  std::string friction_start = "auto";
  std::string friction_ordering = "scotch";  // FrictionOptions::ordering
  std::string friction_curvature = "convex";  // FrictionOptions::cone_curvature
  double friction_seconds = 120;  // FrictionOptions::max_seconds
  double hybrid_switch_ratio = 1e-4;  // hybrid: DEM until this max force ratio, then the implicit stages
  int hybrid_switch_hold = 10;        // hybrid: ... held at this many successive DEM checks
  double hybrid_patch_fraction = 0.01;  // hybrid: local patches (relax::HybridOptions::patch_fraction)
};

void add_route_options(CLI::App& cmd, RouteCliOptions& o);

struct RelaxOutcome {
  bool converged = false;
  std::string message;
  StaticState state;
  nlohmann::json summary;
  std::vector<double> barycentre_trace_time, barycentre_trace_height;  // explicit traces (height in d)
};

// Relaxes `packing` and writes the run directory `out` (relax/run_dir.hpp; plus traces.csv).
RelaxOutcome relax_to_directory(const Packing& packing, const Material& material, const RouteCliOptions& o,
                                const std::filesystem::path& out);

}  // namespace packrelax::cli
