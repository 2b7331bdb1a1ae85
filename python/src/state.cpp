// packrelax.StaticState: the state a relaxation reached (or a raw packing's), as numpy arrays, its
// summary and traces, and the run directory the CLI writes.
#include "bindings.hpp"
#include "io/state_io.hpp"
#include "output_dir.hpp"

namespace packrelax::python {

namespace {

const StaticState& state_of(const py::object& self) { return self.cast<const PyState&>().outcome.state; }

// Per-contact values as numpy arrays (copies: the contacts are stored as records).
template <class F>
py::array_t<double> contact_doubles(const StaticState& s, F value) {
  py::array_t<double> a(static_cast<py::ssize_t>(s.contacts.size()));
  auto w = a.mutable_unchecked<1>();
  for (std::size_t k = 0; k < s.contacts.size(); ++k) w(static_cast<py::ssize_t>(k)) = value(s.contacts[k]);
  return a;
}

template <class F>
py::array_t<double> contact_vectors(const StaticState& s, F value) {
  py::array_t<double> a({static_cast<py::ssize_t>(s.contacts.size()), py::ssize_t{3}});
  auto w = a.mutable_unchecked<2>();
  for (std::size_t k = 0; k < s.contacts.size(); ++k) {
    const Vec3 v = value(s.contacts[k]);
    for (py::ssize_t c = 0; c < 3; ++c) w(static_cast<py::ssize_t>(k), c) = v[c];
  }
  return a;
}

template <class F>
py::array_t<bool> contact_flags(const StaticState& s, F value) {
  py::array_t<bool> a(static_cast<py::ssize_t>(s.contacts.size()));
  auto w = a.mutable_unchecked<1>();
  for (std::size_t k = 0; k < s.contacts.size(); ++k) w(static_cast<py::ssize_t>(k)) = value(s.contacts[k]);
  return a;
}

py::array_t<std::int64_t> contact_pairs(const StaticState& s) {
  py::array_t<std::int64_t> a({static_cast<py::ssize_t>(s.contacts.size()), py::ssize_t{2}});
  auto w = a.mutable_unchecked<2>();
  for (std::size_t k = 0; k < s.contacts.size(); ++k) {
    w(static_cast<py::ssize_t>(k), 0) = static_cast<std::int64_t>(s.contacts[k].i);
    w(static_cast<py::ssize_t>(k), 1) = static_cast<std::int64_t>(s.contacts[k].j);
  }
  return a;
}

// summary.json's content: the route's summary with the StaticState fields (relax/run_dir.hpp).
py::object summary_of(const PyState& s) {
  if (!s.relaxed) return py::none();
  nlohmann::json j = s.outcome.summary;
  write_state_summary_fields(j, s.outcome.state);
  return to_python(j);
}

// traces.csv's columns as numpy arrays.
py::dict traces_of(const PyState& s) {
  py::dict d;
  if (!s.relaxed) return d;
  if (s.outcome.route == relax::Route::Implicit) {
    const auto& h = s.outcome.residual_history;
    py::array_t<std::int64_t> k(static_cast<py::ssize_t>(h.size()));
    for (std::size_t i = 0; i < h.size(); ++i) k.mutable_at(static_cast<py::ssize_t>(i)) = static_cast<std::int64_t>(i);
    d["outer_iteration"] = k;
    d["max_force_or_torque_ratio"] = py::array_t<double>(static_cast<py::ssize_t>(h.size()), h.data());
    return d;
  }
  const auto& rows = s.outcome.dem_traces;
  const auto column = [&](auto field) {
    py::array_t<double> a(static_cast<py::ssize_t>(rows.size()));
    for (std::size_t i = 0; i < rows.size(); ++i) a.mutable_at(static_cast<py::ssize_t>(i)) = field(rows[i]);
    return a;
  };
  py::array_t<std::int64_t> step(static_cast<py::ssize_t>(rows.size()));
  for (std::size_t i = 0; i < rows.size(); ++i) step.mutable_at(static_cast<py::ssize_t>(i)) = rows[i].step;
  d["step"] = step;
  d["time_s"] = column([](const relax::TraceRow& t) { return t.time; });
  d["barycentre_height_d"] = column([](const relax::TraceRow& t) { return t.barycentre_height; });
  d["barycentre_change_d"] = column([](const relax::TraceRow& t) { return t.barycentre_change; });
  d["mean_displacement_d"] = column([](const relax::TraceRow& t) { return t.mean_displacement; });
  d["max_displacement_d"] = column([](const relax::TraceRow& t) { return t.max_displacement; });
  d["mean_contacts"] = column([](const relax::TraceRow& t) { return t.mean_contacts; });
  d["kinetic_energy_J"] = column([](const relax::TraceRow& t) { return t.kinetic_energy; });
  d["max_force_ratio"] = column([](const relax::TraceRow& t) { return t.max_force_ratio; });
  d["mean_force_ratio"] = column([](const relax::TraceRow& t) { return t.mean_force_ratio; });
  d["sliding_fraction"] = column([](const relax::TraceRow& t) { return t.sliding_fraction; });
  d["static_max_force_ratio"] = column([](const relax::TraceRow& t) { return t.static_max_force_ratio; });
  d["static_max_torque_ratio"] = column([](const relax::TraceRow& t) { return t.static_max_torque_ratio; });
  return d;
}

// The run directory of `packrelax relax -o DIR`, prepared as the CLI prepares it.
void write_run(const PyState& s, const std::string& dir, bool overwrite) {
  if (!s.relaxed) throw InputError(dir + ": a raw packing's state has no run directory (relax it first)");
  cli::prepare_output_directory(dir);
  cli::prepare_run_directory(dir, overwrite, {});
  relax::write_outcome(dir, s.outcome);
}

const char* kStateDoc = R"(The static state a relaxation reached (relax()), or a raw packing's (route "raw").

Per sphere (N; numpy views, no copy, read-only): positions, initial_positions (N x 3) [m],
radii [m], ids, fixed (booleans), net_force (N x 3) [N]: the sum of the contact forces and m g,
net_torque (N x 3) [N m]; both empty for a raw state.
Per contact (M; copies): pairs (M x 2 sphere indices i < j), overlap [m], normal (M x 3, unit,
from j to i), F_n [N] (>= 0, repulsive), F_t (M x 3) [N] (on i, in the tangent plane),
mobilisation |F_t| / (mu F_n), sliding (at the Coulomb threshold), with_fixed (booleans).
diameter [m], route, has_forces, status ("converged", "limit_reached", "stalled", "diverged",
"interrupted", "failed"), converged, message, summary (summary.json's content as a dict; None for
a raw state), traces (traces.csv's columns as numpy arrays).)";

}  // namespace

void bind_state(py::module_& m) {
  py::class_<PyState>(m, "StaticState", kStateDoc)
      .def("__repr__",
           [](const PyState& s) {
             return "<packrelax.StaticState route " + s.outcome.state.route + ", " +
                    (s.relaxed ? std::string(relax::to_string(s.outcome.status)) + ", " : std::string()) +
                    std::to_string(s.outcome.state.size()) + " spheres, " +
                    std::to_string(s.outcome.state.contacts.size()) + " contacts>";
           })
      .def("__len__", [](const PyState& s) { return s.outcome.state.size(); })
      .def_property_readonly("positions", [](py::object self) { return view_vec3(state_of(self).positions, self); },
                             "N x 3 final centres [m]")
      .def_property_readonly("initial_positions",
                             [](py::object self) { return view_vec3(state_of(self).initial_positions, self); },
                             "N x 3 centres before the relaxation [m]")
      .def_property_readonly("radii", [](py::object self) { return view_doubles(state_of(self).radii, self); },
                             "N radii used [m] (d/2)")
      .def_property_readonly("ids", [](py::object self) { return view_int64(state_of(self).ids, self); })
      .def_property_readonly("fixed", [](py::object self) {
        const StaticState& s = state_of(self);
        return mobility_array(s.mobility, s.size(), self);
      }, "N booleans, True for a fixed sphere")
      .def_property_readonly("net_force", [](py::object self) { return view_vec3(state_of(self).net_force, self); },
                             "N x 3 net force: contact forces + m g [N]")
      .def_property_readonly("net_torque", [](py::object self) { return view_vec3(state_of(self).net_torque, self); },
                             "N x 3 net contact torque [N m]")
      .def_property_readonly("pairs", [](py::object self) { return contact_pairs(state_of(self)); },
                             "M x 2 sphere indices (i < j) of the contacts")
      .def_property_readonly("overlap", [](py::object self) {
        return contact_doubles(state_of(self), [](const ContactRecord& c) { return c.overlap; });
      }, "M overlaps [m]")
      .def_property_readonly("normal", [](py::object self) {
        return contact_vectors(state_of(self), [](const ContactRecord& c) { return c.normal; });
      }, "M x 3 unit normals, from sphere j to sphere i")
      .def_property_readonly("F_n", [](py::object self) {
        return contact_doubles(state_of(self), [](const ContactRecord& c) { return c.normal_force; });
      }, "M normal forces [N] (>= 0)")
      .def_property_readonly("F_t", [](py::object self) {
        return contact_vectors(state_of(self), [](const ContactRecord& c) { return c.tangential_force; });
      }, "M x 3 tangential forces on sphere i [N]")
      .def_property_readonly("mobilisation", [](py::object self) {
        return contact_doubles(state_of(self), [](const ContactRecord& c) { return c.mobilisation; });
      }, "M values of |F_t| / (mu F_n) in [0, 1]")
      .def_property_readonly("sliding", [](py::object self) {
        return contact_flags(state_of(self), [](const ContactRecord& c) { return c.sliding; });
      }, "M booleans: at the Coulomb threshold")
      .def_property_readonly("with_fixed", [](py::object self) {
        return contact_flags(state_of(self), [](const ContactRecord& c) { return c.with_fixed; });
      }, "M booleans: one partner is fixed")
      .def_property_readonly("diameter", [](const PyState& s) { return s.outcome.state.diameter; }, "d [m]")
      .def_property_readonly("route", [](const PyState& s) { return s.outcome.state.route; })
      .def_property_readonly("has_forces", [](const PyState& s) { return s.outcome.state.has_forces; })
      .def_property_readonly("status", [](const PyState& s) -> py::object {
        if (!s.relaxed) return py::none();
        return py::str(relax::to_string(s.outcome.status));
      }, "how the relaxation ended (None for a raw state)")
      .def_property_readonly("converged", [](const PyState& s) { return s.relaxed && s.outcome.converged(); })
      .def_property_readonly("message", [](const PyState& s) { return s.outcome.message; })
      .def_property_readonly("summary", &summary_of, "summary.json's content (dict)")
      .def_property_readonly("traces", &traces_of, "traces.csv's columns (dict of numpy arrays)")
      .def("write", &write_run, py::arg("run_dir"), py::arg("overwrite") = false,
           R"(Writes the run directory `packrelax relax -o run_dir` writes: spheres.csv, contacts.csv,
state.vtp, contacts.vtp, traces.csv, then summary.json. A directory that holds files is refused
(InputError) unless overwrite=True, which removes the files packrelax writes there first.
checkpoint.bin is written only by relax(..., out=run_dir).)");
}

}  // namespace packrelax::python
