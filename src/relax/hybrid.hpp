#pragma once
// The hybrid route: the DEM (explicit route) carries the packing through the transient — contacts
// made and lost, slip — until its unbalanced-force ratio reaches `switch_ratio`; the implicit
// stages then start from the DEM geometry with the DEM's Mindlin springs as the tangential history
// and take the state to the implicit target (round-off floor). This is the "polish after DEM" use
// of the implicit route.
//
// Why the switch is late by default (1e-4, the explicit route's own quasi-static stop): the
// implicit stage 1 holds the tangential history fixed within a load step; from a state far from
// balance the springs it starts with are not the ones the contacts end with, and its lagged
// Coulomb coupling then converges slowly or stalls (measured on the perturbed shipped cylinder:
// switching at 1e-3 stalls at 3.5e-4, at 3e-4 stalls at 4e-7, at 1e-4 converges to 2e-11 in 8
// outer iterations).
#include <nlohmann/json.hpp>

#include "newton/implicit.hpp"
#include "relax/explicit_relax.hpp"

namespace packrelax::relax {

struct HybridOptions {
  ExplicitOptions dem;                 // dem.stop.max_force_ratio is replaced by switch_ratio
  implicit::ImplicitOptions implicit;
  double switch_ratio = 1e-4;          // DEM until max|F_i + m g| / ⟨|F_c|⟩ ≤ this (or its step limit)
  void validate() const;               // throws InputError
};

struct HybridResult {
  RelaxResult dem;                     // the transient (its traces feed traces.csv)
  implicit::ImplicitResult implicit;   // the final state: route "hybrid", displacements from the input
  bool converged = false;
  bool dem_failed = false;             // the DEM diverged or was interrupted: no implicit stage ran
  std::string message;
  nlohmann::json summary_json() const; // implicit summary + "dem_transient"
};

HybridResult relax_hybrid(const Packing& packing, const Material& material, const HybridOptions& options,
                          ProgressSink* sink = nullptr);

}  // namespace packrelax::relax
