#pragma once
// The explicit route's checkpoint file (checkpoint.bin): the driver's state — event counts, the
// trace rows so far, the start-of-run references of the divergence test and the trace, the stall
// window — followed by the DEM state (dem::DemSystem::save). It opens with the identity of the run
// (CheckpointIdentity: the route and a fingerprint of the input), which a resume must match.
// Format tag "PRXREL03"; a file of an older format ("PRXREL" with another number) is refused by
// name, anything else as not a checkpoint. Values are raw machine representations (io/binary_io.hpp): a checkpoint resumes a run
// of the same build bit for bit, it is not an exchange format.
#include <cstdint>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

#include "explicit/dem.hpp"
#include "relax/explicit/explicit_relax.hpp"

namespace packrelax::relax {

// What the explicit driver carries across a checkpoint besides the DEM state.
struct DriverState {
  EventCounts events;
  std::vector<TraceRow> traces;
  double z0 = 0;       // barycentre height at the start [m]
  double e_avail = 0;  // energy budget for the runaway test [J]
  // Stall window (StopCriteria::stall_steps): the best worst-criterion ratio so far, and its step.
  double best_criteria_ratio = std::numeric_limits<double>::infinity();
  std::int64_t best_step = 0;
  // Settling (StopCriteria::settle_after_steps): the step since which the force criteria have held
  // at every check (-1: they do not hold at the last check).
  std::int64_t balanced_since = -1;
};

// Which run a checkpoint belongs to: the route that wrote it and a fingerprint of its input, taken
// from the DEM system in packing order (what a resume rebuilds from the packing it is given).
struct CheckpointIdentity {
  std::string route;                 // ExplicitOptions::checkpoint_route: "explicit" or "hybrid"
  std::uint64_t n_spheres = 0, n_mobile = 0;
  std::uint64_t input_hash = 0;      // FNV-1a (64 bit) of the ids, input positions and radii
  std::uint64_t mobility_hash = 0;   // FNV-1a (64 bit) of the fixed/mobile flags
  // What differs from `other` ("" when they match), in words, e.g. "route: explicit here, hybrid in the checkpoint".
  std::string differences(const CheckpointIdentity& in_checkpoint) const;
};
CheckpointIdentity checkpoint_identity(const dem::DemSystem& sys, const std::string& route);

// Writes the checkpoint atomically (io/atomic_file.hpp): a reader never sees half a file.
// `route` is recorded in it (CheckpointIdentity).
void save_checkpoint(const std::filesystem::path& path, const dem::DemSystem& sys, const DriverState& d,
                     const std::string& route = "explicit");

// Reads a checkpoint into `sys` (built from the same packing, material and options; DemSystem::load
// checks sizes, dt and radii) and `d`. Throws InputError naming the file for a missing, foreign,
// older-format, truncated or mismatched checkpoint, and for one of another route or another input
// than `route` and `sys` (naming what differs).
void load_checkpoint(const std::filesystem::path& path, dem::DemSystem& sys, DriverState& d,
                     const std::string& route = "explicit");

}  // namespace packrelax::relax
