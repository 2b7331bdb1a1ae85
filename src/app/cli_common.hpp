#pragma once
// Options shared by every command that reads a packing (file format, length unit, nominal
// diameter, material) or selects the mobile region, and the one function that turns them into a
// Packing in SI units with its container fit and mobility.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "analysis/analysis.hpp"
#include "geometry/container.hpp"
#include "geometry/region.hpp"
#include "io/reader.hpp"
#include "io/units.hpp"
#include "model/material.hpp"
#include "model/packing.hpp"

namespace packrelax::cli {

struct PackingInputOptions {
  std::string path;
  std::string format = "auto";     // auto | text | dump
  std::string columns;             // explicit text layout, e.g. "id,x,y,z,r"
  int frame = -1;                  // dump frame, negative from the end
  std::string length_unit = "m";   // m | mm | um | d
  std::optional<double> diameter;  // nominal d in file units
  std::string diameter_statistic = "median";  // median | mean of the measured diameters, without diameter
  std::optional<double> bead_diameter;  // [m], with --length-unit d
};

struct MaterialCliOptions {
  std::string preset = "acrylic";
  std::optional<double> youngs_modulus, poisson_ratio, density, friction;
};

struct RegionCliOptions {
  std::string container = "auto";  // auto | cylinder | box | cluster
  std::string region = "shell";    // shell | box | cylinder | sphere | mobile-count
  double shell = 4.0;
  std::vector<double> box;          // xlo ylo zlo xhi yhi zhi [d]
  std::vector<double> centre;       // x y z [d]
  double radius = 0.0;              // [d]
  std::vector<double> z_range;      // zlo zhi [d]
  std::size_t mobile_count = 0;
  bool about_container_centre = false;
};

void add_packing_options(CLI::App& cmd, PackingInputOptions& o);
void add_material_options(CLI::App& cmd, MaterialCliOptions& o);
void add_region_options(CLI::App& cmd, RegionCliOptions& o);

// Every floating-point option of `app` and of its subcommands rejects NaN and ±inf ("nan", "inf",
// "1e999"): CLI11's range checks let NaN through, and a NaN tolerance or interval silently changes
// what a run does.
void require_finite_numbers(CLI::App& app);

Material make_material(const MaterialCliOptions& o);

// Summary statistics of a sample (info's columns, the outlier test of the measured diameters, the
// report's sentence on them); stddev is the sample standard deviation (n − 1), 0 for n < 2.
struct Stats {
  std::size_t n = 0;
  double min = 0, max = 0, mean = 0, stddev = 0, median = 0;
};
Stats stats_of(std::vector<double> v);

// The packing in file units with its nominal diameter (file units) set: the --diameter option,
// else the median (or with --diameter-statistic mean, the mean) measured diameter, else the median
// nearest-neighbour distance. Warns when the mean and the median measured diameters differ by more
// than kDiameterStatisticsSpread d and by more than 4 standard errors of their difference on a
// Gaussian spread (0.756 sd/√n): a skewed distribution or outliers, which make the choice matter.
struct LoadedPacking {
  std::vector<std::string> warnings;  // printed to stderr as found; info --json repeats them
  Packing packing;          // SI once `apply_units` ran; see load_packing
  double file_diameter = 0; // nominal d in the file's units
  std::string diameter_source;  // "option --diameter", "median measured diameter", "mean measured
                                //  diameter", "median nearest-neighbour distance"
  LengthUnit unit = LengthUnit::Metre;
  double metres_per_unit = 1.0;
};

// Reads, validates and converts to SI (nominal_diameter set). `min_spheres` is the smallest
// count the calling command can work with. Warns when the median nearest-neighbour spacing in
// metres is implausible for the bead diameter (the material's, or --bead-diameter): more than
// kImplausibleSpacingRatio times larger or smaller, as when a file in mm is read as metres.
inline constexpr double kImplausibleSpacingRatio = 20.0;
inline constexpr double kDiameterStatisticsSpread = 0.002;  // a fifth of the ~1 % d overlap tomography gives
LoadedPacking load_packing(const PackingInputOptions& o, const Material& material, std::size_t min_spheres = 1,
                           bool print_warnings = true);

// Reads and validates, keeping the file's units (nominal_diameter in file units). Both loaders
// print each warning (an ignored header column, an implausible spacing) to stderr as found unless
// `print_warnings` is false; LoadedPacking::warnings lists them in every case.
LoadedPacking load_packing_file_units(const PackingInputOptions& o, std::size_t min_spheres = 1,
                                      bool print_warnings = true);

// A packing given in memory (centres and measured radii in the units of `o.length_unit`, ids,
// mobility) converted as load_packing converts a file: the nominal diameter from o.diameter, else
// o.diameter_statistic of the measured diameters, else the median nearest-neighbour distance; then
// SI units and the spacing check. o.path names the packing in messages.
LoadedPacking load_packing_from_memory(Packing packing, const PackingInputOptions& o, const Material& material,
                                       bool print_warnings = true);

// Prints "packrelax: warning: MESSAGE" to stderr and keeps it in lp.warnings (info --json lists them).
void warn(LoadedPacking& lp, std::string message);

ContainerOptions make_container_options(const RegionCliOptions& o);
RegionOptions make_region_options(const RegionCliOptions& o);

// The container fit and the region summary as `info --json` writes them (lengths in d).
nlohmann::json container_json(const ContainerFit& fit);
nlohmann::json region_json(const RegionSummary& region);

// The analysis options of `analyze`.
struct AnalysisCliOptions {
  double margin = 4.0;
  double mobile_margin = 0.0;
  double q_epsilon = kSlipThresholdEpsilon;  // the routes' `sliding` flag uses the same
};
void add_analysis_options(CLI::App& cmd, AnalysisCliOptions& o);
// Validated (InputError naming the field).
analysis::AnalysisOptions make_analysis_options(const AnalysisCliOptions& o);

}  // namespace packrelax::cli
