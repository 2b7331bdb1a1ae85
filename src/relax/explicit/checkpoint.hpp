#pragma once
// The explicit route's checkpoint file (checkpoint.bin): the driver's state — event counts, the
// trace rows so far, the start-of-run references of the divergence test and the trace, the stall
// window — followed by the DEM state (dem::DemSystem::save). Format tag "PRXREL02"; a file of an
// older format ("PRXREL" with another number) is refused by name, anything else as not a
// checkpoint. Values are raw machine representations (io/binary_io.hpp): a checkpoint resumes a run
// of the same build bit for bit, it is not an exchange format.
#include <cstdint>
#include <filesystem>
#include <limits>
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
};

// Writes the checkpoint atomically (io/atomic_file.hpp): a reader never sees half a file.
void save_checkpoint(const std::filesystem::path& path, const dem::DemSystem& sys, const DriverState& d);

// Reads a checkpoint into `sys` (built from the same packing, material and options; DemSystem::load
// checks sizes, dt and radii) and `d`. Throws InputError naming the file for a missing, foreign,
// older-format, truncated or mismatched checkpoint.
void load_checkpoint(const std::filesystem::path& path, dem::DemSystem& sys, DriverState& d);

}  // namespace packrelax::relax
