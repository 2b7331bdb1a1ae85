#include "io/units.hpp"

#include <algorithm>
#include <cmath>

#include "io/csv.hpp"
#include "io/reader_detail.hpp"

namespace packrelax {
namespace {

void require_positive(const char* what, double v) {
  if (!(std::isfinite(v) && v > 0)) throw InputError(std::string(what) + " = " + format_double(v) + " must be > 0");
}

}  // namespace

LengthUnit parse_length_unit(std::string_view name) {
  if (name == "m") return LengthUnit::Metre;
  if (name == "mm") return LengthUnit::Millimetre;
  if (name == "um") return LengthUnit::Micrometre;
  if (name == "d") return LengthUnit::Diameter;
  throw InputError("unknown length unit '" + std::string(name) + "' (choices: m, mm, um, d)");
}

std::string to_string(LengthUnit unit) {
  switch (unit) {
    case LengthUnit::Metre: return "m";
    case LengthUnit::Millimetre: return "mm";
    case LengthUnit::Micrometre: return "um";
    case LengthUnit::Diameter: return "d";
  }
  return "?";
}

DiameterStatistic parse_diameter_statistic(std::string_view name) {
  if (name == "median") return DiameterStatistic::Median;
  if (name == "mean") return DiameterStatistic::Mean;
  throw InputError("unknown diameter statistic '" + std::string(name) + "' (choices: median, mean)");
}

std::string to_string(DiameterStatistic statistic) {
  return statistic == DiameterStatistic::Mean ? "mean" : "median";
}

void UnitOptions::validate() const {
  if (diameter) require_positive("--diameter", *diameter);
  if (bead_diameter) {
    require_positive("--bead-diameter", *bead_diameter);
    if (unit != LengthUnit::Diameter) {
      throw InputError("--bead-diameter applies only with --length-unit d (the file is in " + to_string(unit) + ")");
    }
  }
}

std::optional<double> nominal_diameter_in_file_units(const Packing& packing, const UnitOptions& options) {
  if (options.diameter) return options.diameter;
  if (!packing.has_radii()) return std::nullopt;
  if (options.statistic == DiameterStatistic::Median) return 2.0 * detail::median(packing.radii);
  double sum = 0;
  for (const double r : packing.radii) sum += r;
  return 2.0 * sum / static_cast<double>(packing.radii.size());
}

double metres_per_file_unit(const UnitOptions& options, double file_diameter, const Material& material) {
  options.validate();
  require_positive("nominal diameter (file units)", file_diameter);
  switch (options.unit) {
    case LengthUnit::Metre: return 1.0;
    case LengthUnit::Millimetre: return 1e-3;
    case LengthUnit::Micrometre: return 1e-6;
    case LengthUnit::Diameter: {
      const double bead = options.bead_diameter.value_or(material.bead_diameter);
      require_positive("bead diameter [m]", bead);
      return bead / file_diameter;
    }
  }
  return 1.0;
}

void apply_units(Packing& packing, const UnitOptions& options, double file_diameter, const Material& material) {
  const double s = metres_per_file_unit(options, file_diameter, material);
  for (auto& c : packing.centres) c *= s;
  for (auto& r : packing.radii) r *= s;
  packing.nominal_diameter = file_diameter * s;
}

}  // namespace packrelax
