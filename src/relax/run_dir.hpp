#pragma once
// The run directory every relaxation route writes, whatever the route (the analysis and the
// `analyze` command read it back with io/state_io.hpp):
//   summary.json   route summary + route, status + the StaticState fields (route, material,
//                  diameter_m, gravity); written LAST: a run directory is complete iff it has one
//   spheres.csv    per sphere (io/state_io.hpp)
//   contacts.csv   per contact (io/state_io.hpp)
//   state.vtp      spheres for ParaView: radius, fixed, mobile, id, contacts, displacement_d,
//                  total force Σ|F_c|, total normal force, net force/torque, quarter_cut
//   contacts.vtp   the contact network: a line per contact with normal force, |F_t| and F_t,
//                  |F_c|, normal, overlap, mobilisation, sliding flag, fixed partner, quarter_cut
//                  (fields: io/vtk.hpp; the quarter cut is about the middle of the bounding box)
//   traces.csv     the route's trace (relax/route.hpp)
//   checkpoint.bin the explicit driver's checkpoint (explicit and hybrid routes, when enabled)
// Every file is written atomically (io/atomic_file.hpp).
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "model/static_state.hpp"

namespace packrelax::relax {

// spheres.csv, contacts.csv, state.vtp and contacts.vtp of `state`. Creates `dir` if needed.
void write_state_files(const std::filesystem::path& dir, const StaticState& state);
// summary.json: `summary` with the StaticState fields added (io/state_io.hpp).
void write_summary(const std::filesystem::path& dir, const StaticState& state, nlohmann::json summary);
// The state files, then summary.json.
void write_run_directory(const std::filesystem::path& dir, const StaticState& state, nlohmann::json summary);

// The names of the files packrelax writes into a run directory (the list above).
const std::vector<std::string>& run_directory_files();

// Removes the files of run_directory_files() from `dir`, and the temporary files of interrupted
// atomic writes of them (".NAME.tmp.*"), except `keep` (a file name of the list, or empty). Other
// files and every directory stay.
void remove_run_directory_files(const std::filesystem::path& dir, const std::string& keep = "");

// Whether `dir` holds summary.json, i.e. the run that wrote it finished writing it.
bool run_directory_complete(const std::filesystem::path& dir);
// Throws InputError when `dir` has no summary.json: the run directory is incomplete.
void require_complete_run_directory(const std::filesystem::path& dir);

}  // namespace packrelax::relax
