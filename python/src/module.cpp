// The Python module `packrelax`: thin bindings over the route layer, the readers and the analysis
// that the CLI uses, with numpy arrays in and out. Units are SI unless a name says otherwise
// (_d: units of the nominal diameter d).
#include "bindings.hpp"

namespace packrelax::python {

// A KeyboardInterrupt itself, not a subclass: uncaught, it ends the interpreter as Ctrl-C does
// (the interpreter re-raises SIGINT on exit for that exact type only).
void raise_interrupted(const std::string& message, py::object state) {
  py::object exc = py::reinterpret_borrow<py::object>(PyExc_KeyboardInterrupt)(message);
  exc.attr("state") = std::move(state);
  PyErr_SetObject(PyExc_KeyboardInterrupt, exc.ptr());
  throw py::error_already_set();
}

}  // namespace packrelax::python

PYBIND11_MODULE(packrelax, m) {
  namespace py = pybind11;
  using namespace packrelax::python;
  m.doc() = R"(packrelax: virtual packings from tomography data.

read_packing / Packing give a packing in SI units, select chooses the fixed shell, relax relaxes
the mobile spheres by the explicit, implicit or hybrid route, analyze computes the paper's
quantities, compare compares two states contact by contact, StaticState.write writes the CLI's
run directory. Options are the CLI's, with '_'
for '-'. Bad input raises InputError (a ValueError) with the CLI's message.)";
  m.attr("__version__") = PACKRELAX_VERSION;
  py::register_exception<packrelax::InputError>(m, "InputError", PyExc_ValueError);
  bind_packing(m);
  bind_state(m);
  bind_relax(m);
  bind_analyze(m);
  bind_compare(m);
}
