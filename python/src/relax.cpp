// packrelax.relax: the route layer (relax::relax) with the CLI's options, the GIL released, Ctrl-C
// ending the relaxation at its next check, and progress through an optional callback.
#include <csignal>
#include <filesystem>
#include <optional>
#include <sstream>

#include "bindings.hpp"
#include "output_dir.hpp"
#include "relax/stop_signal.hpp"
#include "route_runner.hpp"

namespace packrelax::python {

namespace {

// The stop record's value when the progress callback raised (a signal number is positive).
constexpr int kCallbackStop = -1;

// Progress of every stage to a Python callable, one dict per report; silent without one. An
// exception raised by the callable stops the relaxation at its next check and is re-raised when
// relax() returns.
class CallbackProgress : public relax::ProgressSink {
 public:
  explicit CallbackProgress(py::object callback) : callback_(std::move(callback)) {}
  ~CallbackProgress() override {
    py::gil_scoped_acquire gil;
    callback_ = py::object();
    error_.reset();
  }

  bool active() const { return !callback_.is_none(); }

  // Whether to call the callback now. Once it has raised, every later report renews the stop
  // request instead: a route clears the record when it installs its signal guard, which may come
  // after the report that raised.
  bool wanted() const {
    if (error_) relax::interrupt_flag().store(kCallbackStop);
    return active() && !error_;
  }

  void progress(const relax::ProgressLine& l) override {
    if (!wanted()) return;
    py::gil_scoped_acquire gil;
    py::dict d;
    d["stage"] = "explicit";
    d["step"] = l.step;
    d["simulated_time_s"] = l.simulated_time;
    d["max_force_ratio"] = l.max_force_ratio;
    d["target_force_ratio"] = l.target_force_ratio;
    d["max_torque_ratio"] = l.max_torque_ratio;
    d["kinetic_energy_ratio"] = l.kinetic_energy_ratio;
    d["unmet"] = l.unmet;
    d["steps_per_second"] = l.steps_per_second;
    d["eta_seconds"] = l.eta_seconds;
    d["at_target"] = l.at_target;
    call(d);
  }
  void event(const std::string& what, std::int64_t step) override {
    if (!wanted()) return;
    py::gil_scoped_acquire gil;
    call(py::dict(py::arg("stage") = "explicit", py::arg("event") = what, py::arg("step") = step));
  }
  void message(const std::string& text) override { line("explicit", text); }

  // One line of text of a stage that reports in text (the implicit stages and Ipopt).
  void line(const char* stage, const std::string& text) {
    if (!wanted()) return;
    py::gil_scoped_acquire gil;
    call(py::dict(py::arg("stage") = stage, py::arg("line") = text));
  }

  // Re-raises the callback's exception, if it raised.
  void rethrow() {
    if (error_) {
      py::error_already_set e = std::move(*error_);
      error_.reset();
      throw e;
    }
  }

 private:
  void call(const py::dict& d) {
    try {
      callback_(d);
    } catch (py::error_already_set& e) {
      error_.emplace(std::move(e));
      relax::interrupt_flag().store(kCallbackStop);
    }
  }

  py::object callback_;
  std::optional<py::error_already_set> error_;
};

// An ostream whose lines go to CallbackProgress::line.
class LineStream : private std::streambuf, public std::ostream {
 public:
  LineStream(CallbackProgress& sink, const char* stage) : std::ostream(this), sink_(sink), stage_(stage) {}

 private:
  int overflow(int c) override {
    if (c == '\n') {
      sink_.line(stage_, buffer_);
      buffer_.clear();
    } else if (c != EOF) {
      buffer_.push_back(static_cast<char>(c));
    }
    return c == EOF ? 0 : c;
  }
  CallbackProgress& sink_;
  const char* stage_;
  std::string buffer_;
};

bool on_main_thread() {
  const py::module_ threading = py::module_::import("threading");
  return threading.attr("current_thread")().is(threading.attr("main_thread")());
}

// Signals only on the main thread (Python delivers them there, and two relaxations in threads must
// not swap each other's handlers); otherwise the relaxation runs to its own end.
void set_signal_handling(relax::RouteOptions& o, bool on) {
  o.handle_signals = on;
  o.dem.handle_signals = on;
  o.hybrid.dem.handle_signals = on;
}

// The implicit stages report to std::cerr in the CLI: here to the callback, or nowhere.
void route_text_progress(relax::RouteOptions& o, std::ostream* stream) {
  for (implicit::ImplicitOptions* i : {&o.implicit, &o.hybrid.implicit}) {
    if (i->progress) i->progress = stream;
    if (i->friction.progress) i->friction.progress = stream;
  }
}

// Without a run directory no checkpoint is written (the CLI writes them into its -o directory).
void no_checkpoints(relax::RouteOptions& o, const cli::RouteCliOptions& route) {
  if (route.checkpoint_every > 0)
    throw InputError("checkpoint_every needs out= (the run directory the checkpoints are written to)");
  o.dem.checkpoint_path.clear();
  o.hybrid.dem.checkpoint_path.clear();
}

// What follows a relaxation a signal ended: SIGINT raises KeyboardInterrupt with the state;
// SIGTERM goes to the interpreter's own handler (by default it ends the process).
void after_signal(py::object state, const std::string& message) {
  const int sig = relax::stop_signal();
  if (sig == SIGINT) raise_interrupted(message, std::move(state));
  if (sig == SIGTERM) {
    std::raise(SIGTERM);
    if (PyErr_CheckSignals() != 0) throw py::error_already_set();
  }
}

py::object relax_py(const PyPacking& p, const std::string& mode, const std::string& material,
                    const py::object& progress, const py::object& out, bool overwrite, py::kwargs kwargs) {
  CLI::App app;
  MaterialCliOptions mat;
  RegionCliOptions region;
  cli::RouteCliOptions route;
  add_material_options(app, mat);
  add_region_options(app, region);
  cli::add_route_options(app, route);
  kwargs["mode"] = mode;
  kwargs["material"] = material;
  const std::set<std::string> given = parse_kwargs(app, kwargs, "relax");
  const bool region_given = any_of(given, keyword_names<RegionCliOptions>(add_region_options));

  const std::filesystem::path run_dir = out.is_none() ? std::filesystem::path() : std::filesystem::path(out.cast<std::string>());
  relax::RouteOptions options = cli::route_options(route, run_dir);
  if (run_dir.empty()) no_checkpoints(options, route);
  const Material m = make_material(mat);
  if (!run_dir.empty()) cli::prepare_output_directory(run_dir);
  require_spheres(p, 2);
  const PyPacking work = packing_for_command(p, region, region_given);
  if (!run_dir.empty()) cli::prepare_run_directory(run_dir, overwrite, options.dem.resume_from);

  CallbackProgress sink(progress);
  LineStream implicit_lines(sink, "implicit");
  route_text_progress(options, sink.active() ? &implicit_lines : nullptr);
  const bool signals = on_main_thread();
  set_signal_handling(options, signals);

  PyState result;
  result.relaxed = true;
  {
    py::gil_scoped_release release;
    result.outcome = relax::relax(work.packing, m, options, &sink);
    if (!run_dir.empty()) relax::write_outcome(run_dir, result.outcome);
  }
  sink.rethrow();
  const std::string message = result.outcome.message;
  const bool interrupted = result.outcome.status == relax::Status::Interrupted;
  py::object state = py::cast(std::move(result));
  if (signals && interrupted) after_signal(state, message);
  return state;
}

}  // namespace

void bind_relax(py::module_& m) {
  m.def("relax", &relax_py, py::arg("packing"), py::arg("mode") = "hybrid", py::arg("material") = "acrylic",
        py::kw_only(), py::arg("progress") = py::none(), py::arg("out") = py::none(), py::arg("overwrite") = false,
        R"(Relaxes the mobile spheres of `packing` to a static state (`packrelax relax`), by the route layer.

mode: "explicit" (Hertz-Mindlin DEM), "implicit" (Newton + Ipopt) or "hybrid" (DEM, then Newton and
Ipopt; the default here, the route for forces; the CLI's --mode default is explicit). material:
"acrylic" or "glass". Other keywords are the CLI's options of `relax` with '_' for '-', the same
defaults and checks: material overrides (youngs_modulus [Pa], poisson_ratio, density [kg/m^3],
friction), region (container, region, shell [d], box, centre, radius, z_range [d], mobile_count,
about_container_centre; given, they choose the mobile spheres anew; none given, the packing's own
selection is used, or the CLI's default 4 d shell when it has none), and route options
(max_force_ratio, max_steps, stall_steps, settle_drag_steps, settle_after_steps, dt [s],
dt_fraction, mass_scaling, gravity [m/s^2], threads, progress_every [s], progress_every_checks,
law, tangential_dashpot, cap_normal_force, damping_model, restitution, limit_normal_force,
checkpoint_every, resume, friction_stage, friction_start, friction_ordering, friction_curvature,
friction_seconds [s CPU], hybrid_switch_ratio, hybrid_switch_hold, hybrid_patch_fraction,
hybrid_transient_restarts, hybrid_max_growth, hybrid_implicit_budget).

progress: None (silent) or a callable that receives one dict per report: {"stage": "explicit",
"step", "simulated_time_s", "max_force_ratio", "target_force_ratio", "max_torque_ratio",
"kinetic_energy_ratio", "unmet", "steps_per_second", "eta_seconds", "at_target"} at the DEM's
progress interval (progress_every seconds, or every progress_every_checks checks), {"stage",
"event", "step"} for DEM events, {"stage", "line"} for the text lines of the implicit stages. An
exception the callable raises ends the relaxation at its next check and propagates.

out: a run directory; given, it is prepared as `relax -o` prepares it (one that holds files is
refused unless overwrite=True), the DEM writes its checkpoints there, and the outcome is written
there as the CLI writes it. Without it no file is written (state.write writes the directory).

The GIL is released while relaxing. Ctrl-C (SIGINT) on the main thread ends the relaxation at its
next check and raises KeyboardInterrupt, whose attribute .state is the state reached (status
"interrupted"; with out=, the run directory is written first). SIGTERM ends it too
and is then handed to the interpreter's handler.

Returns a StaticState; a relaxation that did not converge is returned too (see .status and
.message). Raises InputError with the CLI's message for a bad option or input.)");
}

}  // namespace packrelax::python
