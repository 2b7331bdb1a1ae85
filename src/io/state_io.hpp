#pragma once
// Run-directory state: what a relaxation writes and what `analyze` reads back.
//
// DIR/spheres.csv, one row per sphere (lengths m, forces N, torques N m):
//   id,x,y,z,r,fixed,displacement,contacts[,fx,fy,fz,tx,ty,tz],x0,y0,z0
//   displacement = |x − x0|, contacts = number of contacts involving the sphere (both derived;
//   ignored on reading). The force/torque columns are present iff StaticState::has_forces.
//   x0,y0,z0 are the initial positions, so displacements can be recomputed.
// DIR/contacts.csv, one row per contact (i, j are 0-based row indices into spheres.csv):
//   i,j,id_i,id_j,overlap,nx,ny,nz,fn,ftx,fty,ftz,mobilisation,sliding,with_fixed
// DIR/summary.json is written by the relax driver; the fields the state needs are added by
//   write_state_summary_fields (route, material {name, youngs_modulus, poisson_ratio, density,
//   friction, bead_diameter}, diameter_m, gravity [gx, gy, gz]) and read back by read_state.
// Every file is written atomically (io/atomic_file.hpp).
#include <filesystem>

#include <nlohmann/json.hpp>

#include "model/static_state.hpp"

namespace packrelax {

// Creates `dir` if needed and writes spheres.csv and contacts.csv (not summary.json).
// std::invalid_argument if the state's arrays have inconsistent sizes (a caller's bug).
void write_state(const std::filesystem::path& dir, const StaticState& state);

// Adds route, material, diameter_m and gravity to `summary` (other keys are left alone).
void write_state_summary_fields(nlohmann::json& summary, const StaticState& state);

// Reads spheres.csv, contacts.csv and summary.json; InputError naming file, line and column for
// missing files or columns, malformed values, contact indices out of range or ids that do not
// match spheres.csv.
StaticState read_state(const std::filesystem::path& dir);

}  // namespace packrelax
