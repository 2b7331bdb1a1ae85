#pragma once
// The run directory every relaxation route writes, whatever the route (the analysis and the
// `analyze` command read it back with io/state_io.hpp):
//   summary.json   route summary + the StaticState fields (route, material, diameter_m, gravity)
//   spheres.csv    per sphere (io/state_io.hpp)
//   contacts.csv   per contact (io/state_io.hpp)
//   state.vtp      spheres for ParaView: radius, fixed, mobile, id, contacts, displacement_d,
//                  total force Σ|F_c|, total normal force, net force/torque, quarter_cut
//   contacts.vtp   the contact network: a line per contact with normal force, |F_t| and F_t,
//                  |F_c|, normal, overlap, mobilisation, sliding flag, fixed partner, quarter_cut
//                  (fields: io/vtk.hpp; the quarter cut is about the middle of the bounding box)
// Every file is written atomically (io/atomic_file.hpp).
#include <filesystem>
#include <nlohmann/json.hpp>

#include "model/static_state.hpp"

namespace packrelax::relax {

void write_run_directory(const std::filesystem::path& dir, const StaticState& state, nlohmann::json summary);

}  // namespace packrelax::relax
