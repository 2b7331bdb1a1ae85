#pragma once
// Length units of a packing file, and the conversion of a packing read in file units to SI.
//
// Why two steps: the default nominal diameter without measured radii is the typical (median)
// nearest-neighbour distance, which needs the project's one neighbour search (geometry/), and
// io comes before geometry in the dependency order. So io says what it knows
// (nominal_diameter_in_file_units: the --diameter option, else the median measured diameter) and
// the caller fills the gap before calling apply_units:
//
//   Packing p = read_packing(path, read_options);
//   double d = nominal_diameter_in_file_units(p, units)
//                  .value_or(median(nearest_neighbor_distances(p.centres)));   // geometry/
//   apply_units(p, units, d, material);
//
// Units: m, mm, um are absolute (the file says 1.59 or 1590 and means mm or um). d means the file
// is dimensionless, lengths measured in units of the nominal diameter (d = 1 in the shipped
// samples; Finney's data are in units of the radius, so --diameter 2); the physical size then
// comes from the bead diameter (--bead-diameter, default the material preset's value).
#include <optional>
#include <string>
#include <string_view>

#include "model/material.hpp"
#include "model/packing.hpp"

namespace packrelax {

enum class LengthUnit : std::uint8_t { Metre, Millimetre, Micrometre, Diameter };

// "m" | "mm" | "um" | "d" (the CLI spellings); InputError listing them otherwise.
LengthUnit parse_length_unit(std::string_view name);
std::string to_string(LengthUnit unit);

struct UnitOptions {
  LengthUnit unit = LengthUnit::Metre;
  std::optional<double> diameter;       // nominal d in the file's units; default: see above
  std::optional<double> bead_diameter;  // [m], unit = Diameter only; default: the material's

  // InputError if a value is not finite and > 0, or bead_diameter is given with another unit.
  void validate() const;
};

// The nominal diameter in file units when it is known without a neighbour search: the diameter
// option, else the median measured diameter (the mean of the two middle ones for even n), else
// nullopt.
std::optional<double> nominal_diameter_in_file_units(const Packing& packing, const UnitOptions& options);

// Metres per file length unit, given the nominal diameter in file units.
double metres_per_file_unit(const UnitOptions& options, double file_diameter, const Material& material);

// Scales centres and radii of a packing read in file units to metres and sets nominal_diameter
// [m]. InputError if file_diameter is not finite and > 0, or the options are invalid.
void apply_units(Packing& packing, const UnitOptions& options, double file_diameter, const Material& material);

}  // namespace packrelax
