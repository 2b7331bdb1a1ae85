#include "cli_common.hpp"

#include <algorithm>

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
                 "Nominal diameter in the file's units (default: median measured diameter, else median "
                 "nearest-neighbour distance)");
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

Material make_material(const MaterialCliOptions& o) {
  Material m = Material::preset(o.preset);
  if (o.youngs_modulus) m.youngs_modulus = *o.youngs_modulus;
  if (o.poisson_ratio) m.poisson_ratio = *o.poisson_ratio;
  if (o.density) m.density = *o.density;
  if (o.friction) m.friction = *o.friction;
  m.validate();
  return m;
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
  u.validate();
  return u;
}

}  // namespace

LoadedPacking load_packing_file_units(const PackingInputOptions& o, std::size_t min_spheres) {
  ReadOptions ro;
  ro.format = parse_file_format(o.format);
  ro.columns = o.columns;
  ro.frame = o.frame;
  ro.min_spheres = std::max<std::size_t>(1, min_spheres);
  ro.validate();
  const UnitOptions u = unit_options(o);

  LoadedPacking out;
  out.packing = read_packing(o.path, ro);
  out.unit = u.unit;
  if (auto d = nominal_diameter_in_file_units(out.packing, u)) {
    out.file_diameter = *d;
    out.diameter_source = o.diameter ? "option --diameter" : "median measured diameter";
  } else {
    if (out.packing.size() < 2) {
      throw InputError(o.path + ": a single sphere without a radius column: give --diameter");
    }
    out.file_diameter = median(nearest_neighbor_distances(out.packing.centres));
    out.diameter_source = "median nearest-neighbour distance";
  }
  out.packing.nominal_diameter = out.file_diameter;
  return out;
}

LoadedPacking load_packing(const PackingInputOptions& o, const Material& material, std::size_t min_spheres) {
  LoadedPacking out = load_packing_file_units(o, min_spheres);
  const UnitOptions u = unit_options(o);
  out.metres_per_unit = metres_per_file_unit(u, out.file_diameter, material);
  apply_units(out.packing, u, out.file_diameter, material);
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

}  // namespace packrelax::cli
