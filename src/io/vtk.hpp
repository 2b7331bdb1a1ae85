#pragma once
// VTK XML PolyData (.vtp, ASCII, VTKFile version 0.1) that ParaView and VisIt open directly.
//
// write_points_vtp: one point per sphere with a vertex cell each (so the points render without a
//   filter; use ParaView's "Point Gaussian" or a Glyph on `radius` to draw spheres), point data
//   `radius` (Float64, when radii are given), `fixed` (Int64 0/1, when mobility is given) and any
//   number of named fields.
// write_lines_vtp: a network — points (sphere centres) joined by one line cell per edge (contact),
//   with named cell data per edge and optional point data.
// Doubles are written with "%.17g". Field names are XML-escaped.
#include <array>
#include <cstdint>
#include <filesystem>
#include <string>
#include <variant>
#include <vector>

#include "model/packing.hpp"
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
                      const std::vector<VtkField>& point_fields = {});

// Edges index `points`; std::invalid_argument for an index out of range or a size mismatch.
void write_lines_vtp(const std::filesystem::path& path, const std::vector<Vec3>& points,
                     const std::vector<std::array<Index, 2>>& edges,
                     const std::vector<VtkField>& cell_fields = {},
                     const std::vector<VtkField>& point_fields = {});

}  // namespace packrelax
