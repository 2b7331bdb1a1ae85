#pragma once
// Length units of a packing file, and the conversion of a packing read in file units to SI.
//
// Why two steps: the default nominal diameter without measured radii is the typical (median)
// nearest-neighbour distance, which needs the project's one neighbour search (geometry/), and
// io comes before geometry in the dependency order. So io says what it knows
// (nominal_diameter_in_file_units: the --diameter option, else the median or mean measured diameter) and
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

// Which statistic of the measured diameters is the default nominal diameter. Median (default): a
// few mis-segmented beads cannot move it — two merged beads read as one of 2^{1/3} d, and 1 % of
// them raises the mean by 0.26 % d, a quarter of the ~1 % d overlap the relaxation releases; on a
// clean Gaussian spread the two agree to the sampling error (shipped sample: mean 0.99993 median).
// Mean: the manufacturer's nominal size, as the paper quotes its beads.
enum class DiameterStatistic : std::uint8_t { Median, Mean };
// "median" | "mean"; InputError listing them otherwise.
DiameterStatistic parse_diameter_statistic(std::string_view name);
std::string to_string(DiameterStatistic statistic);

struct UnitOptions {
  LengthUnit unit = LengthUnit::Metre;
  std::optional<double> diameter;       // nominal d in the file's units; default: see above
  std::optional<double> bead_diameter;  // [m], unit = Diameter only; default: the material's
  DiameterStatistic statistic = DiameterStatistic::Median;  // of the measured diameters, without `diameter`

  // InputError if a value is not finite and > 0, or bead_diameter is given with another unit.
  void validate() const;
};

// The nominal diameter in file units when it is known without a neighbour search: the diameter
// option, else the median (the mean of the two middle ones for even n) or the mean of the measured
// diameters, as options.statistic says, else nullopt.
std::optional<double> nominal_diameter_in_file_units(const Packing& packing, const UnitOptions& options);

// Metres per file length unit, given the nominal diameter in file units.
double metres_per_file_unit(const UnitOptions& options, double file_diameter, const Material& material);

// Scales centres and radii of a packing read in file units to metres and sets nominal_diameter
// [m]. InputError if file_diameter is not finite and > 0, or the options are invalid.
void apply_units(Packing& packing, const UnitOptions& options, double file_diameter, const Material& material);

}  // namespace packrelax
