#include "cli_common.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstdio>
#include <iostream>
#include <limits>

#include "geometry/neighbors.hpp"

namespace packrelax::cli {

void add_packing_options(CLI::App& cmd, PackingInputOptions& o) {
  cmd.add_option("file", o.path, "Packing file: text (x y z | id x y z [r|d], CSV, named header) or LAMMPS dump")
      ->required();
  cmd.add_option("--format", o.format, "File format")->check(CLI::IsMember({"auto", "text", "dump"}))
      ->capture_default_str();
  cmd.add_option("--columns", o.columns, "Explicit column layout of a text file, e.g. id,x,y,z,r or x,y,z,d");
  cmd.add_option("--frame", o.frame, "Dump frame (0-based; negative counts from the end)")->capture_default_str();
  cmd.add_option("--length-unit", o.length_unit,
                 "Unit of the file's lengths: m, mm, um, or d (dimensionless; size from --bead-diameter)")
      ->check(CLI::IsMember({"m", "mm", "um", "d"}))
      ->capture_default_str();
  cmd.add_option("--diameter", o.diameter,
                 "Nominal diameter in the file's units (default: the --diameter-statistic of the measured "
                 "diameters, else the median nearest-neighbour distance)");
  cmd.add_option("--diameter-statistic", o.diameter_statistic,
                 "Default nominal diameter from the measured diameters: median (robust to mis-segmented "
                 "beads) or mean")
      ->check(CLI::IsMember({"median", "mean"}))
      ->capture_default_str();
  cmd.add_option("--bead-diameter", o.bead_diameter,
                 "Physical bead diameter [m] for --length-unit d (default: the material preset's)");
}

void add_material_options(CLI::App& cmd, MaterialCliOptions& o) {
  cmd.add_option("--material", o.preset, "Material preset")->check(CLI::IsMember({"acrylic", "glass"}))
      ->capture_default_str();
  cmd.add_option("--youngs-modulus", o.youngs_modulus, "Override Young's modulus E [Pa]");
  cmd.add_option("--poisson-ratio", o.poisson_ratio, "Override Poisson ratio");
  cmd.add_option("--density", o.density, "Override density [kg/m^3]");
  cmd.add_option("--friction", o.friction, "Override the Coulomb friction coefficient mu");
}

void add_region_options(CLI::App& cmd, RegionCliOptions& o) {
  cmd.add_option("--container", o.container, "Container model")
      ->check(CLI::IsMember({"auto", "cylinder", "box", "cluster"}))
      ->capture_default_str();
  cmd.add_option("--region", o.region, "How the mobile spheres are chosen")
      ->check(CLI::IsMember({"shell", "box", "cylinder", "sphere", "mobile-count"}))
      ->capture_default_str();
  cmd.add_option("--shell", o.shell, "Fixed shell thickness [d] (region shell)")->capture_default_str();
  cmd.add_option("--box", o.box, "Region box: xlo ylo zlo xhi yhi zhi [d]")->expected(6);
  cmd.add_option("--centre", o.centre, "Region centre x y z [d] (cylinder axis point, sphere centre)")->expected(3);
  cmd.add_option("--radius", o.radius, "Region radius [d] (cylinder, sphere)");
  cmd.add_option("--z-range", o.z_range, "Region cylinder height range: zlo zhi [d]")->expected(2);
  cmd.add_option("--mobile-count", o.mobile_count, "Number of mobile spheres nearest the container centre");
  cmd.add_flag("--about-container-centre", o.about_container_centre,
               "Explicit region coordinates are offsets from the fitted container centre");
}

void require_finite_numbers(CLI::App& app) {
  static const CLI::Validator finite(
      [](std::string& value) -> std::string {
        char* end = nullptr;
        const double v = std::strtod(value.c_str(), &end);
        if (end != value.c_str() && *end == '\0' && !std::isfinite(v)) return "must be a finite number, not " + value;
        return {};
      },
      "");
  for (CLI::Option* opt : app.get_options())
    if (opt->get_type_name().rfind("FLOAT", 0) == 0) opt->check(finite);
  for (CLI::App* sub : app.get_subcommands({})) require_finite_numbers(*sub);
}

Material make_material(const MaterialCliOptions& o) {
  Material m = Material::preset(o.preset);
  if (o.youngs_modulus) m.youngs_modulus = *o.youngs_modulus;
  if (o.poisson_ratio) m.poisson_ratio = *o.poisson_ratio;
  if (o.density) m.density = *o.density;
  if (o.friction) m.friction = *o.friction;
  m.validate();
  return m;
}

Stats stats_of(std::vector<double> v) {
  Stats s;
  s.n = v.size();
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  s.min = v.front();
  s.max = v.back();
  s.median = v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
  double sum = 0;
  for (double x : v) sum += x;
  s.mean = sum / static_cast<double>(v.size());
  double ss = 0;
  for (double x : v) ss += (x - s.mean) * (x - s.mean);
  s.stddev = v.size() > 1 ? std::sqrt(ss / static_cast<double>(v.size() - 1)) : 0.0;
  return s;
}

namespace {

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

UnitOptions unit_options(const PackingInputOptions& o) {
  UnitOptions u;
  u.unit = parse_length_unit(o.length_unit);
  u.diameter = o.diameter;
  u.bead_diameter = o.bead_diameter;
  u.statistic = parse_diameter_statistic(o.diameter_statistic);
  u.validate();
  return u;
}

constexpr const char* kFromNearestNeighbours = "median nearest-neighbour distance";

void warn(LoadedPacking& lp, std::string message, bool print) {
  if (print) std::cerr << "packrelax: warning: " << message << "\n";
  lp.warnings.push_back(std::move(message));
}

std::string metres(double v) {
  char buf[64];
  if (v >= 0.1) std::snprintf(buf, sizeof buf, "%.3g m", v);
  else if (v >= 1e-4) std::snprintf(buf, sizeof buf, "%.3g mm", v * 1e3);
  else std::snprintf(buf, sizeof buf, "%.3g um", v * 1e6);
  return buf;
}

// The unit sanity check of load_packing: a packing's nearest-neighbour spacing is about one bead
// diameter, so a spacing far from the bead diameter means the file's length unit is probably not
// the one given. Suggests the absolute unit that brings the spacing nearest the bead diameter.
void check_spacing_against_bead(LoadedPacking& lp, const PackingInputOptions& o, const Material& material,
                                bool print) {
  const Packing& p = lp.packing;
  if (p.size() < 2) return;
  const double bead = o.bead_diameter.value_or(material.bead_diameter);
  const double spacing = lp.diameter_source == kFromNearestNeighbours
                             ? p.nominal_diameter
                             : median(nearest_neighbor_distances(p.centres));
  const double ratio = spacing / bead;
  if (!(ratio > 0) || (ratio <= kImplausibleSpacingRatio && ratio >= 1.0 / kImplausibleSpacingRatio)) return;
  const double in_file_units = spacing / lp.metres_per_unit;
  std::string best = "m";
  double best_scale = 1.0, best_off = std::numeric_limits<double>::infinity();
  for (const auto& [name, scale] : {std::pair{"m", 1.0}, std::pair{"mm", 1e-3}, std::pair{"um", 1e-6}}) {
    const double off = std::abs(std::log(in_file_units * scale / bead));
    if (off < best_off) {
      best = name;
      best_scale = scale;
      best_off = off;
    }
  }
  char r[32];
  if (ratio >= 1) std::snprintf(r, sizeof r, "%.0fx", ratio);
  else std::snprintf(r, sizeof r, "1/%.0f of", 1 / ratio);
  std::string msg = o.path + ": the median nearest-neighbour spacing is " + metres(spacing) + " with --length-unit " +
                    o.length_unit + ", " + r + " the " + material.name + " bead diameter " + metres(bead) +
                    (o.bead_diameter ? " (--bead-diameter)" : "") + ": is the file in another unit? ";
  if (best != o.length_unit && std::exp(best_off) <= kImplausibleSpacingRatio) {
    msg += "--length-unit " + best + " gives " + metres(in_file_units * best_scale) + "; ";
  }
  msg += "--length-unit d reads it as dimensionless (bead size from --bead-diameter)";
  warn(lp, msg, print);
}

// The warning of LoadedPacking: mean and median measured diameters far apart, beyond the sampling
// error of a Gaussian spread, so that the statistic chosen changes the trapped overlap.
void check_diameter_statistics(LoadedPacking& lp, const PackingInputOptions& o, const UnitOptions& u,
                               bool print) {
  const std::vector<double>& r = lp.packing.radii;
  if (o.diameter || r.size() < 2) return;
  const Stats st = stats_of(r);
  const double mean = st.mean, med = st.median, gap = std::abs(mean - med) / med;
  const double standard_error = 0.756 * st.stddev / std::sqrt(static_cast<double>(st.n));
  if (gap <= kDiameterStatisticsSpread || std::abs(mean - med) <= 4 * standard_error) return;
  const auto far = std::count_if(r.begin(), r.end(), [&](double ri) { return std::abs(ri - med) > 0.1 * med; });
  char buf[320];
  std::snprintf(buf, sizeof buf,
                "%s: the mean measured diameter is %.5f of the median (%zu beads, %td of them more than 10 %% "
                "from it): a skewed spread or mis-segmented beads; the nominal diameter is the %s "
                "(--diameter-statistic median|mean, or --diameter)",
                o.path.c_str(), mean / med, r.size(), far, to_string(u.statistic).c_str());
  warn(lp, buf, print);
}

// The nominal diameter in file units: the --diameter option, else the median or mean measured
// diameter (--diameter-statistic), else the median nearest-neighbour distance.
void set_nominal_diameter(LoadedPacking& out, const PackingInputOptions& o, const UnitOptions& u, bool print) {
  out.unit = u.unit;
  if (auto d = nominal_diameter_in_file_units(out.packing, u)) {
    out.file_diameter = *d;
    out.diameter_source = o.diameter ? "option --diameter" : to_string(u.statistic) + " measured diameter";
    check_diameter_statistics(out, o, u, print);
  } else {
    if (out.packing.size() < 2) {
      throw InputError(o.path + ": a single sphere without a radius column: give --diameter");
    }
    out.file_diameter = median(nearest_neighbor_distances(out.packing.centres));
    out.diameter_source = kFromNearestNeighbours;
  }
  out.packing.nominal_diameter = out.file_diameter;
}

void to_si(LoadedPacking& out, const PackingInputOptions& o, const UnitOptions& u, const Material& material,
           bool print_warnings) {
  out.metres_per_unit = metres_per_file_unit(u, out.file_diameter, material);
  apply_units(out.packing, u, out.file_diameter, material);
  check_spacing_against_bead(out, o, material, print_warnings);
}

}  // namespace

void warn(LoadedPacking& lp, std::string message) { warn(lp, std::move(message), true); }

LoadedPacking load_packing_file_units(const PackingInputOptions& o, std::size_t min_spheres, bool print_warnings) {
  ReadOptions ro;
  ro.format = parse_file_format(o.format);
  ro.columns = o.columns;
  ro.frame = o.frame;
  ro.min_spheres = std::max<std::size_t>(1, min_spheres);
  ro.validate();
  const UnitOptions u = unit_options(o);

  LoadedPacking out;
  std::vector<std::string> reader_warnings;
  out.packing = read_packing(o.path, ro, &reader_warnings);
  for (auto& w : reader_warnings) warn(out, std::move(w), print_warnings);
  set_nominal_diameter(out, o, u, print_warnings);
  return out;
}

LoadedPacking load_packing(const PackingInputOptions& o, const Material& material, std::size_t min_spheres,
                           bool print_warnings) {
  LoadedPacking out = load_packing_file_units(o, min_spheres, print_warnings);
  to_si(out, o, unit_options(o), material, print_warnings);
  return out;
}

LoadedPacking load_packing_from_memory(Packing packing, const PackingInputOptions& o, const Material& material,
                                       bool print_warnings) {
  const UnitOptions u = unit_options(o);
  LoadedPacking out;
  out.packing = std::move(packing);
  set_nominal_diameter(out, o, u, print_warnings);
  to_si(out, o, u, material, print_warnings);
  return out;
}

ContainerOptions make_container_options(const RegionCliOptions& o) {
  ContainerOptions c;
  c.kind = parse_container_choice(o.container);
  c.validate();
  return c;
}

RegionOptions make_region_options(const RegionCliOptions& o) {
  RegionOptions r;
  r.kind = parse_region_kind(o.region);
  r.origin = o.about_container_centre ? RegionOrigin::ContainerCentre : RegionOrigin::Absolute;
  r.shell = o.shell;
  if (!o.box.empty()) {
    r.box_lo = Vec3(o.box[0], o.box[1], o.box[2]);
    r.box_hi = Vec3(o.box[3], o.box[4], o.box[5]);
  }
  if (!o.centre.empty()) r.centre = Vec3(o.centre[0], o.centre[1], o.centre[2]);
  r.radius = o.radius;
  if (!o.z_range.empty()) {
    r.z_lo = o.z_range[0];
    r.z_hi = o.z_range[1];
  }
  r.mobile_count = o.mobile_count;
  r.validate();
  return r;
}

nlohmann::json container_json(const ContainerFit& fit) {
  nlohmann::json c;
  c["kind"] = to_string(fit.kind);
  c["reason"] = fit.reason;
  c["centre_d"] = {fit.centre.x(), fit.centre.y(), fit.centre.z()};
  if (fit.kind == ContainerKind::Cylinder) {
    c["wall_radius_d"] = fit.wall_radius;
    c["outer_centre_radius_d"] = fit.outer_centre_radius;
  } else if (fit.kind == ContainerKind::Box) {
    c["box_lo_d"] = {fit.box_lo.x(), fit.box_lo.y(), fit.box_lo.z()};
    c["box_hi_d"] = {fit.box_hi.x(), fit.box_hi.y(), fit.box_hi.z()};
  } else {
    c["bounding_radius_d"] = fit.bounding_radius;
  }
  c["floor"] = {{"kind", to_string(fit.floor_kind)}, {"z_d", fit.floor_z}};
  c["top"] = {{"kind", to_string(fit.top_kind)}, {"z_d", fit.top_z}};
  return c;
}

nlohmann::json region_json(const RegionSummary& region) {
  return {{"kind", to_string(region.kind)},     {"description", region.region},
          {"mobile", region.mobile},            {"fixed", region.fixed},
          {"min_mobile_clearance_d", region.min_mobile_clearance},
          {"max_clearance_d", region.max_clearance}};
}

void add_analysis_options(CLI::App& cmd, AnalysisCliOptions& o) {
  cmd.add_option("--margin", o.margin, "Raw input without fixed spheres: analyse spheres this deep inside the hull [d]")
      ->capture_default_str();
  cmd.add_option("--mobile-margin", o.mobile_margin,
                 "Shrink the analysed mobile region by this distance from the fixed spheres [d]")
      ->capture_default_str();
  cmd.add_option("--q-epsilon", o.q_epsilon,
                 "q counts contacts with |Ft| >= mu Fn (1 - eps); the default is the definition of the routes' "
                 "sliding flag")
      ->capture_default_str();
}

analysis::AnalysisOptions make_analysis_options(const AnalysisCliOptions& o) {
  analysis::AnalysisOptions opt;
  opt.margin = o.margin;
  opt.mobile_margin = o.mobile_margin;
  opt.q_epsilon = o.q_epsilon;
  opt.validate();
  return opt;
}

}  // namespace packrelax::cli
