// packrelax.compare: two relaxed states of one packing compared contact by contact
// (`packrelax compare`, analysis/compare.hpp).
#include "analysis/compare.hpp"
#include "bindings.hpp"

namespace packrelax::python {

namespace {

py::dict compare_py(const PyState& a, const PyState& b, double bearing, double q_epsilon) {
  analysis::CompareOptions options;
  options.bearing_fraction = bearing;
  options.q_epsilon = q_epsilon;
  analysis::StateComparison r;
  {
    py::gil_scoped_release release;
    r = analysis::compare_states(a.outcome.state, b.outcome.state, options);
  }
  return to_python(r.to_json());
}

}  // namespace

void bind_compare(py::module_& m) {
  const analysis::CompareOptions defaults;
  m.def("compare", &compare_py, py::arg("a"), py::arg("b"), py::kw_only(), py::arg("bearing") = defaults.bearing_fraction,
        py::arg("q_epsilon") = defaults.q_epsilon,
        R"(Two relaxed states of one packing compared contact by contact (`packrelax compare A B`).

a, b: StaticStates of the same spheres (checked by id), e.g. the same sample by two routes.
bearing: load-bearing contacts carry at least this fraction of their state's mean F_n (1e-3).
q_epsilon: the slipping threshold |F_t| >= mu F_n (1 - eps) of the threshold counts (1e-6).

Returns what `packrelax compare -o FILE` writes without its "a", "b" and "options": contacts
(a, b, common, common_of_a, common_of_b, common_over_union), bearing, normal_force (mean_n [N],
mean_change, max_change), threshold (at_threshold_in_a, kept_in_b, left_median_gap), q_scan,
displacement_d and same_input. Raises InputError for states of two packings or a raw state.)");
}

}  // namespace packrelax::python
