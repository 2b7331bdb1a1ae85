#pragma once
// The route options of `relax` and `run` on the command line, and their mapping to the route
// layer's relax::RouteOptions (relax/route.hpp).
#include <CLI/CLI.hpp>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "relax/route.hpp"

namespace packrelax::cli {

struct RouteCliOptions {
  std::string mode = "explicit";
  std::optional<double> dt;
  double dt_fraction = 0.15;
  std::int64_t max_steps = 20'000'000;
  std::int64_t stall_steps = 0;  // explicit: relax::StopCriteria::stall_steps (0 = off, the default)
  double settle_drag_steps = 500;  // explicit: relax::StopCriteria::settle_drag_steps (0 = off)
  std::int64_t settle_after_steps = relax::StopCriteria{}.settle_after_steps;  // explicit: its StopCriteria field
  double max_force_ratio = -1;  // < 0: the route's default (explicit 1e-4, implicit 1e-10)
  int threads = 1;
  std::string resume;
  std::int64_t checkpoint_every = 0;
  double mass_scaling = 1.0;
  double progress_every = 2.0;
  int progress_every_checks = 0;  // > 0: a progress line every N DEM checks / Ipopt iterations instead
  // Explicit (and the hybrid's DEM): the contact law's variants (contact::LawOptions). `law` is a
  // preset; the switches below, when given, override it one by one.
  std::string law = "paper";
  std::optional<std::string> tangential_dashpot, cap_normal_force, damping_model;
  std::optional<double> restitution;
  std::optional<bool> limit_normal_force;
  // The integrator's dashpot limiter κ (dem::IntegratorOptions::dashpot_stability), under every law;
  // unset: its default. The peer codes have none (0).
  std::optional<double> dashpot_limiter;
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
  double hybrid_max_growth = relax::HybridOptions{}.max_ratio_growth;  // hybrid: its max_ratio_growth
  int hybrid_transient_restarts = relax::HybridOptions{}.transient_restarts;  // hybrid: its transient_restarts
  double hybrid_implicit_budget = relax::HybridOptions{}.implicit_budget;    // hybrid: its implicit_budget
  std::string hybrid_history_polish = "auto";  // hybrid: implicit::HistoryPolishOptions::mode
  int hybrid_history_polish_max = implicit::HistoryPolishOptions{}.max_spheres;  // ... its max_spheres
  std::string hybrid_history_step = "dual";  // ... its step.method: dual | ipopt
  int hybrid_settle_rounds = implicit::SettleOptions{}.rounds;       // hybrid: implicit::SettleOptions::rounds
  std::int64_t hybrid_settle_steps = implicit::SettleOptions{}.max_steps;  // ... its max_steps
  double hybrid_settle_handover = implicit::SettleOptions{}.handover_ratio;  // ... its handover_ratio
  double hybrid_settle_polish = implicit::SettleOptions{}.polish_ratio;  // ... its polish_ratio
  double hybrid_settle_free_drag = implicit::SettleOptions{}.underconstrained_drag_steps;  // ... underconstrained_drag_steps
};

void add_route_options(CLI::App& cmd, RouteCliOptions& o);

// The route layer's options for `o`, with the explicit driver's checkpoint at out/checkpoint.bin.
// Throws InputError for an unknown --mode.
relax::RouteOptions route_options(const RouteCliOptions& o, const std::filesystem::path& out);

// The exit code of a relaxation: 0 converged, 3 otherwise (a state was reached and written).
int exit_code(relax::Status status);

}  // namespace packrelax::cli
