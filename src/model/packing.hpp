#pragma once
// A sphere packing as read from a file, in SI units (metres) once units have been applied.
//
// `radii` holds the *measured* radii when the file had them (empty otherwise). The virtual-packing
// protocol ignores them for the physics: every sphere gets `nominal_diameter` (paper §IV).
#include <cstdint>
#include <string>
#include <vector>

#include "model/types.hpp"

namespace packrelax {

enum class Mobility : std::uint8_t { Mobile = 0, Fixed = 1 };

struct Packing {
  std::vector<std::int64_t> ids;  // ids from the file (or 1..n when the file has none)
  std::vector<Vec3> centres;      // [m]
  std::vector<double> radii;      // measured radii [m]; empty when the file has none
  std::vector<Mobility> mobility; // empty means "not yet selected"; else one per sphere
  double nominal_diameter = 0.0;  // d [m] given to every sphere by the protocol
  std::string source;             // file it came from (for messages and provenance)

  std::size_t size() const { return centres.size(); }
  bool has_radii() const { return !radii.empty(); }
  bool is_fixed(std::size_t i) const { return !mobility.empty() && mobility[i] == Mobility::Fixed; }
  std::size_t count_mobile() const;
  std::size_t count_fixed() const { return mobility.empty() ? 0 : size() - count_mobile(); }
};

}  // namespace packrelax
