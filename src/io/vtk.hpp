#pragma once
// VTK XML output that ParaView and VisIt open directly: PolyData (.vtp, ASCII, VTKFile version
// 0.1) and ParaView Data collections (.pvd).
//
// write_points_vtp: one point per sphere with a vertex cell each (so the points render without a
//   filter; use ParaView's "Point Gaussian" or a Glyph on `radius` to draw spheres), point data
//   `radius` (Float64, when radii are given), `fixed` (Int64 0/1, when mobility is given) and any
//   number of named fields.
// write_lines_vtp: a network — points (sphere centres) joined by one line cell per edge (contact),
//   with named cell data per edge and optional point data.
// Both take optional field data: arrays that belong to the whole data set (the nominal diameter,
//   the centre of the quarter cut), written as <FieldData> with NumberOfTuples = the array size.
// write_state_spheres_vtp / write_state_contacts_vtp: the spheres and the contact network of a
//   StaticState with the fields of the paper's Figure 1 (below); used by the relax run directory
//   (state.vtp, contacts.vtp) and by the analysis (spheres.vtp, contacts.vtp, with local φ added).
// write_pvd: a .pvd collection naming .vtp files by paths relative to the .pvd, so a directory
//   can be moved or copied and still opens with one click.
// Doubles are written with "%.17g". Field names are XML-escaped. Every file is written atomically.
//
// Figure 1 fields (SI units unless the name ends in _d, which is in units of the nominal d):
//   spheres (point data): radius [m], fixed (0/1), mobile (0/1), id (the input's), contacts (the
//     state's recorded contacts involving the sphere, as in spheres.csv), displacement_d
//     (|x − x0|/d), displacement_vector_d, quarter_cut (below); with forces also total_force =
//     Σ_c |F_c| over the sphere's contacts, |F_c| = √(F_n² + |F_t|²) [N] — the paper's "total force
//     on a sphere", the sum of the magnitudes of its contact forces —, total_normal_force = Σ_c F_n
//     [N] (what the analysis' force figures bin, rescaled there by ⟨F_n⟩), net_force and net_torque.
//   contacts (cell data, one line per contact): normal_force F_n [N], tangential_force |F_t| [N],
//     tangential_force_vector F_t [N], force |F_c| [N], normal (unit, from j to i), overlap_d,
//     mobilisation |F_t|/(μF_n), sliding (0/1), with_fixed (0/1), quarter_cut (of the midpoint).
//   field data: diameter_m, quarter_cut_centre [m].
//   quarter_cut = 1 for x > c_x and y > c_y, with c the cut centre (the container axis when the
//     caller knows it, else default_cut_centre): ParaView's Threshold on quarter_cut ∈ [0, 0]
//     removes that quarter of the cylinder and shows the interior (paper Figure 1, right).
#include <array>
#include <cstdint>
#include <filesystem>
#include <string>
#include <variant>
#include <vector>

#include "model/packing.hpp"
#include "model/static_state.hpp"
#include "model/types.hpp"

namespace packrelax {

// A named per-point or per-cell array: scalars, 3-vectors, or integers.
struct VtkField {
  std::string name;
  std::variant<std::vector<double>, std::vector<Vec3>, std::vector<std::int64_t>> values;

  std::size_t size() const;
};

// Sizes must match (radii/mobility empty = omitted; every field one value per point): else
// std::invalid_argument naming the field — a caller's bug, not the user's.
void write_points_vtp(const std::filesystem::path& path, const std::vector<Vec3>& centres,
                      const std::vector<double>& radii, const std::vector<Mobility>& mobility,
                      const std::vector<VtkField>& point_fields = {},
                      const std::vector<VtkField>& field_data = {});

// Edges index `points`; std::invalid_argument for an index out of range or a size mismatch.
void write_lines_vtp(const std::filesystem::path& path, const std::vector<Vec3>& points,
                     const std::vector<std::array<Index, 2>>& edges,
                     const std::vector<VtkField>& cell_fields = {},
                     const std::vector<VtkField>& point_fields = {},
                     const std::vector<VtkField>& field_data = {});

// --- the Figure 1 fields of a StaticState (see the header comment) --------------------------------

// Midpoint of the bounding box of the centres (zero when empty): the axis of a cylinder or the
// middle of a box to within the scatter of the outermost centres, for callers without a container fit.
Vec3 default_cut_centre(const std::vector<Vec3>& centres);

// 1 where x > c_x and y > c_y.
std::vector<std::int64_t> quarter_cut_flags(const std::vector<Vec3>& points, const Vec3& cut_centre);

// Per sphere: Σ_c |F_c| and Σ_c F_n over the state's contacts [N] (zero for a sphere without contacts).
std::vector<double> total_contact_force(const StaticState& state);
std::vector<double> total_normal_force(const StaticState& state);

// The sphere / contact fields above, without radius and fixed (write_points_vtp adds those).
std::vector<VtkField> state_sphere_fields(const StaticState& state, const Vec3& cut_centre);
std::vector<VtkField> state_contact_fields(const StaticState& state, const Vec3& cut_centre);

// Sphere and contact files of `state` with the fields above plus `extra` (per sphere / per contact;
// a name that repeats one of the standard fields is an std::invalid_argument).
void write_state_spheres_vtp(const std::filesystem::path& path, const StaticState& state, const Vec3& cut_centre,
                             const std::vector<VtkField>& extra = {});
void write_state_contacts_vtp(const std::filesystem::path& path, const StaticState& state, const Vec3& cut_centre,
                              const std::vector<VtkField>& extra = {});

// --- ParaView Data collection ---------------------------------------------------------------------

// One data set of a collection. `file` is relative to the .pvd's directory (written with '/').
// Entries with the same timestep and different parts open in ParaView as one multiblock data set
// whose blocks carry `name`.
struct PvdEntry {
  std::filesystem::path file;
  std::string name;
  int part = 0;
  double timestep = 0;
};

// std::invalid_argument (a caller's bug) for no entry, an absolute or empty path, or a file that
// does not exist relative to the .pvd's directory: the collection is written after its members,
// so it never names a file that is not there.
void write_pvd(const std::filesystem::path& path, const std::vector<PvdEntry>& entries);

}  // namespace packrelax
