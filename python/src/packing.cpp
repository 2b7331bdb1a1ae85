// packrelax.Packing, read_packing, fit_container, select.
#include <cmath>
#include <limits>
#include <unordered_map>

#include "bindings.hpp"
#include "geometry/container.hpp"
#include "geometry/neighbors.hpp"
#include "geometry/region.hpp"

namespace packrelax::python {

namespace {

PyPacking from_loaded(LoadedPacking lp, const Material& material) {
  PyPacking p;
  p.packing = std::move(lp.packing);
  p.material = material;
  p.file_diameter = lp.file_diameter;
  p.diameter_source = lp.diameter_source;
  p.metres_per_unit = lp.metres_per_unit;
  p.warnings = std::move(lp.warnings);
  p.selected = !p.packing.mobility.empty();
  return p;
}

void emit_warnings(const PyPacking& p) {
  for (const auto& w : p.warnings)
    if (PyErr_WarnEx(PyExc_UserWarning, w.c_str(), 2) != 0) throw py::error_already_set();
}

PyPacking read(const std::string& path, const py::kwargs& kwargs) {
  CLI::App app;
  PackingInputOptions in;
  MaterialCliOptions mat;
  add_packing_options(app, in);
  add_material_options(app, mat);
  parse_kwargs(app, kwargs, "read_packing", {path});
  const Material material = make_material(mat);
  PyPacking p = from_loaded(load_packing(in, material, 1, false), material);
  emit_warnings(p);
  return p;
}

// Centres closer than 1e-9 of the typical spacing (the extent over the cube root of the count, the
// length the reader uses without radii): the reader refuses them in files, and no contact normal
// exists between them.
void check_coincident(const Packing& p, const std::string& name) {
  Vec3 lo = p.centres[0], hi = p.centres[0];
  for (const auto& c : p.centres) {
    lo = lo.cwiseMin(c);
    hi = hi.cwiseMax(c);
  }
  const double scale = (hi - lo).maxCoeff() / std::cbrt(static_cast<double>(p.size()));
  const double tol = scale > 0 ? 1e-9 * scale : std::numeric_limits<double>::min();
  for (const auto& pr : find_pairs_within(p.centres, tol))
    throw InputError(name + ": spheres " + std::to_string(pr.i) + " and " + std::to_string(pr.j) +
                     " have coincident centres");
}

PyPacking from_arrays(const py::object& centres, const py::object& radii, const py::object& ids,
                      const py::object& fixed, std::optional<double> diameter, const std::string& length_unit,
                      std::optional<double> bead_diameter, const std::string& diameter_statistic,
                      const std::string& material, const std::string& name) {
  Packing raw;
  raw.centres = to_vec3(centres, name + ": centres");
  const std::size_t n = raw.centres.size();
  if (n == 0) throw InputError(name + ": no spheres");
  if (!radii.is_none()) {
    raw.radii = to_doubles(radii, n, name + ": radii");
    for (std::size_t i = 0; i < n; ++i)
      if (!(raw.radii[i] > 0)) throw InputError(name + ": radius " + std::to_string(i) + " is not positive");
  }
  if (ids.is_none()) {
    for (std::size_t i = 0; i < n; ++i) raw.ids.push_back(static_cast<std::int64_t>(i + 1));
  } else {
    raw.ids = py::cast<std::vector<std::int64_t>>(ids);
    if (raw.ids.size() != n) throw InputError(name + ": ids: expected " + std::to_string(n) + " ids");
    std::unordered_map<std::int64_t, std::size_t> seen;
    for (std::size_t i = 0; i < n; ++i)
      if (!seen.emplace(raw.ids[i], i).second)
        throw InputError(name + ": duplicate id " + std::to_string(raw.ids[i]));
  }
  if (!fixed.is_none()) {
    const auto f = py::cast<std::vector<bool>>(fixed);
    if (f.size() != n) throw InputError(name + ": fixed: expected " + std::to_string(n) + " flags");
    for (const bool b : f) raw.mobility.push_back(b ? Mobility::Fixed : Mobility::Mobile);
  }
  raw.source = name;
  check_coincident(raw, name);
  PackingInputOptions in;
  in.path = name;
  in.length_unit = length_unit;
  in.diameter = diameter;
  in.bead_diameter = bead_diameter;
  in.diameter_statistic = diameter_statistic;
  MaterialCliOptions mat;
  mat.preset = material;
  const Material m = make_material(mat);
  PyPacking p = from_loaded(load_packing_from_memory(std::move(raw), in, m, false), m);
  emit_warnings(p);
  return p;
}

py::dict container_summary(const PyPacking& p, const std::string& container) {
  RegionCliOptions r;
  r.container = container;
  return to_python(container_json(fit_container(p.packing, make_container_options(r))));
}

py::dict select_kwargs(PyPacking& p, const py::kwargs& kwargs) {
  CLI::App app;
  RegionCliOptions region;
  add_region_options(app, region);
  parse_kwargs(app, kwargs, "select");
  return to_python(select_mobile(p, region));
}

const char* kPackingDoc = R"(A sphere packing in SI units.

Packing(centres, radii=None, *, ids=None, fixed=None, diameter=None, length_unit="m",
        bead_diameter=None, diameter_statistic="median", material="acrylic", name="<array>")

centres: N x 3 array of sphere centres, in `length_unit` (m, mm, um, or d: units of the bead
diameter, whose size is `bead_diameter` [m], default the material's). radii: N measured radii in
the same unit (optional; the protocol gives every sphere the nominal diameter). ids: N distinct
integers (default 1..N). fixed: N booleans, True for a fixed sphere (default: no selection yet;
select() or relax() choose the fixed shell). diameter: the nominal diameter d in `length_unit`
(default: the diameter_statistic, "median" or "mean", of the measured diameters, else the median
nearest-neighbour distance). Raises
InputError for arrays of the wrong shape, non-finite values, duplicate ids or coincident centres.

Attributes (numpy arrays are read-only views, no copy): centres (N x 3) [m], radii (N, or empty)
[m], ids (N), fixed (N booleans), nominal_diameter [m], diameter_source, metres_per_unit,
source, n_mobile, n_fixed, region (the last select()'s summary, or None), warnings.)";

void bind_packing_class(py::module_& m) {
  py::class_<PyPacking>(m, "Packing", kPackingDoc)
      .def(py::init(&from_arrays), py::arg("centres"), py::arg("radii") = py::none(), py::kw_only(),
           py::arg("ids") = py::none(), py::arg("fixed") = py::none(), py::arg("diameter") = py::none(),
           py::arg("length_unit") = "m", py::arg("bead_diameter") = py::none(),
           py::arg("diameter_statistic") = "median", py::arg("material") = "acrylic", py::arg("name") = "<array>")
      .def("__len__", [](const PyPacking& p) { return p.packing.size(); })
      .def("__repr__",
           [](const PyPacking& p) {
             return "<packrelax.Packing " + std::to_string(p.packing.size()) + " spheres, d = " +
                    py::repr(py::float_(p.packing.nominal_diameter)).cast<std::string>() + " m, " +
                    (p.selected ? std::to_string(p.packing.count_mobile()) + " mobile" : std::string("no selection")) +
                    ">";
           })
      .def_property_readonly("centres", [](py::object self) {
        return view_vec3(self.cast<const PyPacking&>().packing.centres, self);
      }, "N x 3 sphere centres [m] (read-only view)")
      .def_property_readonly("radii", [](py::object self) {
        return view_doubles(self.cast<const PyPacking&>().packing.radii, self);
      }, "N measured radii [m], empty when the input has none (read-only view)")
      .def_property_readonly("ids", [](py::object self) {
        return view_int64(self.cast<const PyPacking&>().packing.ids, self);
      }, "N sphere ids (read-only view)")
      .def_property(
          "fixed",
          [](py::object self) {
            const auto& p = self.cast<const PyPacking&>().packing;
            return mobility_array(p.mobility, p.size(), self);
          },
          [](PyPacking& p, const py::object& fixed) {
            const auto f = py::cast<std::vector<bool>>(fixed);
            if (f.size() != p.packing.size())
              throw InputError("fixed: expected " + std::to_string(p.packing.size()) + " flags");
            p.packing.mobility.clear();
            for (const bool b : f) p.packing.mobility.push_back(b ? Mobility::Fixed : Mobility::Mobile);
            p.selected = true;
            p.region = nullptr;
          },
          "N booleans, True for a fixed sphere (all False before a selection); assign to choose them")
      .def_property_readonly("nominal_diameter", [](const PyPacking& p) { return p.packing.nominal_diameter; },
                             "nominal diameter d [m] every sphere gets")
      .def_property_readonly("diameter_source", [](const PyPacking& p) { return p.diameter_source; })
      .def_property_readonly("metres_per_unit", [](const PyPacking& p) { return p.metres_per_unit; },
                             "metres per length unit of the input")
      .def_property_readonly("source", [](const PyPacking& p) { return p.packing.source; })
      .def_property_readonly("selected", [](const PyPacking& p) { return p.selected; },
                             "whether the mobile spheres are chosen")
      .def_property_readonly("n_mobile", [](const PyPacking& p) { return p.packing.count_mobile(); })
      .def_property_readonly("n_fixed", [](const PyPacking& p) { return p.packing.count_fixed(); })
      .def_property_readonly("region", [](const PyPacking& p) { return to_python(p.region); },
                             "the last select()'s summary (None before)")
      .def_property_readonly("warnings", [](const PyPacking& p) { return p.warnings; });
}

}  // namespace

void require_spheres(const PyPacking& p, std::size_t n) {
  if (p.packing.size() < n)
    throw InputError(p.packing.source + ": " + std::to_string(p.packing.size()) + " spheres, fewer than the " +
                     std::to_string(n) + " required");
}

nlohmann::json select_mobile(PyPacking& p, const RegionCliOptions& region) {
  const ContainerFit fit = fit_container(p.packing, make_container_options(region));
  const RegionSummary summary = select_region(p.packing, fit, make_region_options(region));
  p.selected = true;
  p.region = region_json(summary);
  p.region["container"] = container_json(fit);
  return p.region;
}

PyPacking packing_for_command(const PyPacking& p, const RegionCliOptions& region, bool region_given) {
  PyPacking out = p;
  if (region_given || !p.selected) select_mobile(out, region);
  return out;
}

void bind_packing(py::module_& m) {
  bind_packing_class(m);
  m.def("read_packing", &read, py::arg("path"),
        R"(Reads a packing file as the CLI does (`packrelax info FILE ...`).

path: a text file (x y z | id x y z [r|d], CSV, named header) or a LAMMPS dump. Keywords are the
CLI's input and material options: length_unit ("m", "mm", "um", "d"; default "m"), diameter
(nominal d in the file's units; default the diameter_statistic, "median" or "mean", of the
measured diameters, else the median nearest-neighbour distance), bead_diameter ([m], with length_unit="d"; default the material's),
format ("auto", "text", "dump"), columns (e.g. "id,x,y,z,r"), frame (dump frame, -1 the last),
material ("acrylic", "glass"; it sets the bead size of length_unit="d"), youngs_modulus [Pa],
poisson_ratio, density [kg/m^3], friction.

Returns a Packing in SI units (metres). Raises InputError with the CLI's "file:line: ..." message
for a bad file or option; the CLI's warnings (e.g. an implausible spacing for the unit) are
issued as UserWarning.)");
  m.def("fit_container", &container_summary, py::arg("packing"), py::arg("container") = "auto",
        R"(Fits the container model to the centres (`packrelax info`'s container).

container: "auto", "cylinder", "box" or "cluster". Returns a dict as `packrelax info --json`
writes it: kind, reason, centre_d, wall_radius_d / box_lo_d, box_hi_d / bounding_radius_d, floor
and top (kind, z_d); lengths in units of the nominal diameter d.)");
  m.def("select", &select_kwargs, py::arg("packing"),
        R"(Chooses the mobile spheres of `packing` in place, as `packrelax relax` does.

Keywords are the CLI's region options: container ("auto"), region ("shell", "box", "cylinder",
"sphere", "mobile-count"; default "shell"), shell (fixed shell thickness [d], default 4.0), box
(xlo ylo zlo xhi yhi zhi [d]), centre (x y z [d]), radius [d], z_range (zlo zhi [d]), mobile_count,
about_container_centre (bool). Returns the region summary (kind, description, mobile, fixed,
min_mobile_clearance_d, max_clearance_d, container: the fit, as fit_container returns it).)");
}

}  // namespace packrelax::python
