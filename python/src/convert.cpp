// Keyword arguments through the CLI's option definitions; numpy and JSON conversions.
#include <algorithm>
#include <cmath>

#include "bindings.hpp"
#include "model/types.hpp"

namespace packrelax::python {

namespace {

std::string option_name(const std::string& keyword) {
  std::string n = keyword;
  std::replace(n.begin(), n.end(), '_', '-');
  return "--" + n;
}

// One value as the command line spells it: floats by repr (round-trip exact), booleans as
// true/false, everything else by str().
std::string token(const py::handle& v) {
  if (py::isinstance<py::bool_>(v)) return v.cast<bool>() ? "true" : "false";
  if (py::isinstance<py::float_>(v)) return py::repr(v).cast<std::string>();
  if (py::isinstance<py::str>(v)) return v.cast<std::string>();
  // numpy scalars and other numbers: their Python float or int
  if (py::hasattr(v, "dtype")) {
    const py::object item = v.attr("item")();
    return token(item);
  }
  return py::str(v).cast<std::string>();
}

bool is_sequence(const py::handle& v) {
  return py::isinstance<py::list>(v) || py::isinstance<py::tuple>(v) ||
         (py::isinstance<py::array>(v) && py::reinterpret_borrow<py::array>(v).ndim() > 0);
}

}  // namespace

std::set<std::string> parse_kwargs(CLI::App& app, const py::dict& kwargs, const std::string& function,
                                   const std::vector<std::string>& positional) {
  std::vector<std::string> args;
  std::set<std::string> given;
  for (const auto& [k, v] : kwargs) {
    const std::string key = k.cast<std::string>();
    const std::string name = option_name(key);
    const CLI::Option* opt = app.get_option_no_throw(name);
    if (!opt || key.find('-') != std::string::npos)
      throw py::type_error(function + "() got an unexpected keyword argument '" + key + "'");
    if (v.is_none()) continue;
    given.insert(key);
    if (opt->get_type_size_max() == 0) {  // a flag
      if (!py::isinstance<py::bool_>(v)) throw py::type_error(function + "(): " + key + " must be True or False");
      if (v.cast<bool>()) args.push_back(name);
      continue;
    }
    if (is_sequence(v)) {
      args.push_back(name);
      for (const py::handle e : py::iter(v)) args.push_back(token(e));
    } else {
      args.push_back(name + "=" + token(v));
    }
  }
  if (!positional.empty()) {
    args.emplace_back("--");
    args.insert(args.end(), positional.begin(), positional.end());
  }
  std::reverse(args.begin(), args.end());  // CLI11 takes the arguments last first
  require_finite_numbers(app);
  try {
    app.parse(args);
  } catch (const CLI::ParseError& e) {
    throw InputError(e.what());
  }
  return given;
}

bool any_of(const std::set<std::string>& given, const std::set<std::string>& names) {
  return std::any_of(given.begin(), given.end(), [&](const std::string& g) { return names.count(g) > 0; });
}

py::object to_python(const nlohmann::json& j) {
  return py::module_::import("json").attr("loads")(j.dump());
}

namespace {

py::array read_only(py::array a) {
  a.attr("setflags")(py::arg("write") = false);
  return a;
}

}  // namespace

py::array view_vec3(const std::vector<Vec3>& v, py::handle base) {
  static_assert(sizeof(Vec3) == 3 * sizeof(double), "Vec3 is three packed doubles");
  const auto n = static_cast<py::ssize_t>(v.size());
  if (n == 0) return py::array_t<double>(std::vector<py::ssize_t>{0, 3});
  return read_only(py::array_t<double>({n, py::ssize_t{3}}, {py::ssize_t{sizeof(Vec3)}, py::ssize_t{sizeof(double)}},
                                       v.front().data(), base));
}

py::array view_doubles(const std::vector<double>& v, py::handle base) {
  if (v.empty()) return py::array_t<double>(0);
  return read_only(py::array_t<double>({static_cast<py::ssize_t>(v.size())}, v.data(), base));
}

py::array view_int64(const std::vector<std::int64_t>& v, py::handle base) {
  if (v.empty()) return py::array_t<std::int64_t>(0);
  return read_only(py::array_t<std::int64_t>({static_cast<py::ssize_t>(v.size())}, v.data(), base));
}

// Mobility is one byte per sphere, 0 mobile and 1 fixed: numpy's bool has the same layout.
py::array mobility_array(const std::vector<Mobility>& m, std::size_t n, py::handle base) {
  static_assert(sizeof(Mobility) == 1 && static_cast<int>(Mobility::Fixed) == 1 && static_cast<int>(Mobility::Mobile) == 0);
  const py::dtype boolean("bool");
  if (m.empty()) return py::module_::import("numpy").attr("zeros")(n, boolean);
  return read_only(py::array(boolean, {static_cast<py::ssize_t>(m.size())}, {}, m.data(), base));
}

std::vector<Vec3> to_vec3(const py::handle& obj, const std::string& what) {
  const auto a = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(obj);
  if (!a || a.ndim() != 2 || a.shape(1) != 3)
    throw InputError(what + ": expected an N x 3 array of numbers, got shape " +
                     py::str(py::array::ensure(obj) ? py::array::ensure(obj).attr("shape") : py::str("?"))
                         .cast<std::string>());
  std::vector<Vec3> out(static_cast<std::size_t>(a.shape(0)));
  const auto r = a.unchecked<2>();
  for (py::ssize_t i = 0; i < a.shape(0); ++i) {
    out[static_cast<std::size_t>(i)] = Vec3(r(i, 0), r(i, 1), r(i, 2));
    if (!out[static_cast<std::size_t>(i)].allFinite())
      throw InputError(what + ": row " + std::to_string(i) + " is not finite");
  }
  return out;
}

std::vector<double> to_doubles(const py::handle& obj, std::size_t n, const std::string& what) {
  const auto a = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(obj);
  if (!a || a.ndim() != 1 || static_cast<std::size_t>(a.shape(0)) != n)
    throw InputError(what + ": expected a 1-d array of " + std::to_string(n) + " numbers");
  std::vector<double> out(a.data(), a.data() + n);
  for (std::size_t i = 0; i < n; ++i)
    if (!std::isfinite(out[i])) throw InputError(what + ": element " + std::to_string(i) + " is not finite");
  return out;
}

}  // namespace packrelax::python
