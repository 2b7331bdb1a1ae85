// packrelax.analyze: the analysis of a relaxed state or of a raw packing (`packrelax analyze`).
#include "analysis/analysis.hpp"
#include "bindings.hpp"
#include "output_dir.hpp"

namespace packrelax::python {

namespace {

// One curve's columns as numpy arrays (NaN where the CSV has an empty cell).
py::dict curve_columns(const analysis::Table& t) {
  py::dict d;
  for (std::size_t c = 0; c < t.columns.size(); ++c) {
    py::array_t<double> a(static_cast<py::ssize_t>(t.rows.size()));
    for (std::size_t r = 0; r < t.rows.size(); ++r) a.mutable_at(static_cast<py::ssize_t>(r)) = t.rows[r][c];
    d[py::str(t.columns[c])] = a;
  }
  return d;
}

// The raw state of a packing, its mobile spheres chosen as `analyze FILE` chooses them.
PyState raw_of(const PyPacking& p, const MaterialCliOptions& mat, const RegionCliOptions& region, bool region_given) {
  const Material m = make_material(mat);
  require_spheres(p, 2);
  const PyPacking work = packing_for_command(p, region, region_given);
  PyState s;
  s.outcome.state = raw_state(work.packing, m);
  return s;
}

py::dict analyze_py(const py::object& subject, const py::object& out, py::kwargs kwargs) {
  CLI::App app;
  MaterialCliOptions mat;
  RegionCliOptions region;
  cli::AnalysisCliOptions aopt;
  add_analysis_options(app, aopt);
  const bool is_packing = py::isinstance<PyPacking>(subject);
  if (is_packing) {
    add_material_options(app, mat);
    add_region_options(app, region);
  } else if (!py::isinstance<PyState>(subject)) {
    throw py::type_error("analyze(): expected a packrelax.StaticState or a packrelax.Packing");
  }
  const std::set<std::string> given = parse_kwargs(app, kwargs, "analyze");
  if (!out.is_none()) cli::prepare_output_directory(out.cast<std::string>());
  PyState raw;
  if (is_packing)
    raw = raw_of(subject.cast<const PyPacking&>(), mat, region,
                 any_of(given, keyword_names<RegionCliOptions>(add_region_options)));
  const StaticState& state = is_packing ? raw.outcome.state : subject.cast<const PyState&>().outcome.state;
  const analysis::AnalysisOptions options = make_analysis_options(aopt);

  analysis::AnalysisResult result;
  {
    py::gil_scoped_release release;
    result = analysis::analyze(state, options);
    if (!out.is_none()) {
      analysis::write_analysis(out.cast<std::string>(), result);
      analysis::write_analysis_vtk(out.cast<std::string>(), state, result);
    }
  }
  py::dict d = to_python(analysis::analysis_json(result));
  d["curve_files"] = d["curves"];
  py::dict curves;
  for (const analysis::Table* t : result.tables()) curves[py::str(t->name)] = curve_columns(*t);
  d["curves"] = curves;
  return d;
}

}  // namespace

void bind_analyze(py::module_& m) {
  m.def("analyze", &analyze_py, py::arg("state_or_packing"), py::kw_only(), py::arg("out") = py::none(),
        R"(Every structural (and, with forces, force) quantity of the paper (`packrelax analyze`).

state_or_packing: a StaticState from relax() (its mobile spheres are analysed), or a Packing
(geometry only: no q, z_iso, l* or force quantities; its mobile spheres are chosen as for relax(),
with the region and material keywords). Keywords: margin [d] (4.0: spheres this deep inside the hull
when there is no fixed sphere), mobile_margin [d] (0.0), q_epsilon (1e-6: q counts contacts with
|F_t| >= mu F_n (1 - eps)); with a Packing also the material and region keywords of relax().
out: a directory to write what `packrelax analyze -o out` writes (analysis.json, the curves'
CSVs, tables.md, tables.csv, spheres.vtp, contacts.vtp).

Returns analysis.json's content as a dict (lengths in d, volumes in d^3, forces rescaled by
<F_n>; NaN values as None): n, phi, z_c, q, z_iso, l_star (Table I), z_de, gz_at_0004, gz_max
(Table II), ..., with "curves" a dict of curve name -> {column: numpy array} (gr, zr, gz, q_scan,
force_distribution, ...; NaN where unavailable) and "curve_files" the list analysis.json has.)");
}

}  // namespace packrelax::python
