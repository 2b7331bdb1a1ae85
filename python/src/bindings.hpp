#pragma once
// Shared pieces of the Python module: the Python-side types (a Packing with its selection, a
// relaxed or raw StaticState), the keyword-argument parser that reads Python keywords through the
// CLI's own option definitions (so that names, defaults, checks and messages are the CLI's), and
// numpy/JSON conversions.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "cli_common.hpp"
#include "model/packing.hpp"
#include "model/static_state.hpp"
#include "relax/route.hpp"

namespace packrelax::python {

namespace py = pybind11;
// The CLI's option structs and their mapping (src/app/cli_common.hpp) are the module's too.
using namespace packrelax::cli;

// A packing in SI units, with how it was read and whether its mobile spheres are chosen.
struct PyPacking {
  Packing packing;
  Material material;             // the material the lengths were converted with (--length-unit d)
  double file_diameter = 0;      // nominal d in the input's units
  std::string diameter_source;
  double metres_per_unit = 1;
  std::vector<std::string> warnings;
  bool selected = false;         // mobility chosen (select(), fixed=, or the setter)
  nlohmann::json region;         // the last select()'s summary (null before)
};

// A StaticState with the relaxation outcome that produced it (route "raw": none).
struct PyState {
  relax::Outcome outcome;  // outcome.state is the state
  bool relaxed = false;    // false: raw_state of a packing (no summary, no traces)
};

// Parses the keyword arguments `kwargs` as the command line `--name value ...` of the options
// registered on `app` (name: the keyword with '_' → '-'), then the positional `positional`.
// An unknown keyword raises TypeError naming `function`; None leaves the option at its default;
// True/False set a flag or give true/false; a list, tuple or array gives one value per element.
// The CLI's checks apply (require_finite_numbers included); a failed one raises InputError with
// CLI11's message, as `packrelax` prints it. Returns the keywords that were given (not None).
std::set<std::string> parse_kwargs(CLI::App& app, const py::dict& kwargs, const std::string& function,
                                   const std::vector<std::string>& positional = {});

// The keyword names of the options registered by `add` (e.g. add_region_options).
template <class Options, class Add>
std::set<std::string> keyword_names(Add add) {
  CLI::App app;
  Options o;
  add(app, o);
  std::set<std::string> names;
  for (const CLI::Option* opt : app.get_options()) {
    for (std::string n : opt->get_lnames()) {
      for (char& c : n)
        if (c == '-') c = '_';
      names.insert(n);
    }
  }
  return names;
}

// Whether any of `given` is in `names`.
bool any_of(const std::set<std::string>& given, const std::set<std::string>& names);

// nlohmann::json → the Python object json.loads gives for its dump.
py::object to_python(const nlohmann::json& j);

// Numpy arrays over C++ storage owned by `base` (read-only views, no copy) and copies.
py::array view_vec3(const std::vector<Vec3>& v, py::handle base);
py::array view_doubles(const std::vector<double>& v, py::handle base);
py::array view_int64(const std::vector<std::int64_t>& v, py::handle base);
py::array mobility_array(const std::vector<Mobility>& m, std::size_t n, py::handle base);
std::vector<Vec3> to_vec3(const py::handle& a, const std::string& what);
std::vector<double> to_doubles(const py::handle& a, std::size_t n, const std::string& what);

// The region options given to select()/relax()/analyze(): fit the container and choose the mobile
// spheres of `p` as the CLI does; returns the summary select() returns.
nlohmann::json select_mobile(PyPacking& p, const RegionCliOptions& region);

// The packing a command works on: `p` as it is when it has a selection and no region keyword is
// given, else a copy with the mobile spheres chosen by `region` (the CLI's defaults when none).
PyPacking packing_for_command(const PyPacking& p, const RegionCliOptions& region, bool region_given);

// InputError unless `p` has at least `n` spheres, as the reader words it for a file (the CLI's
// relax and analyze read their file with that minimum).
void require_spheres(const PyPacking& p, std::size_t n);

void bind_packing(py::module_& m);
void bind_state(py::module_& m);
void bind_relax(py::module_& m);
void bind_analyze(py::module_& m);
void bind_compare(py::module_& m);

// Raises KeyboardInterrupt(message) with the attribute .state = `state`.
[[noreturn]] void raise_interrupted(const std::string& message, py::object state);

}  // namespace packrelax::python
