// `packrelax run`: the virtual laboratory end to end, for one or several samples —
//   virtual-packing protocol (nominal diameter, mobile/fixed selection), relaxation by the chosen
//   route, analysis of the relaxed state AND of the input geometry, a per-sample report comparing
//   them (paper §IV–V), one combined table with a row per sample (paper Tables I–III), the
//   effective configuration, and the figures when matplotlib is present.
//
// Layout of DIR:
//   run_info.json            program version, command line, effective options, per-sample outcome
//   config.ini               the effective configuration, re-usable with --config
//   tables.md, tables.csv    one row per sample
//   <sample>/relaxed/        the route's run directory (summary.json, spheres.csv, ...)
//   <sample>/analysis_relaxed/, <sample>/analysis_input/   analysis.json, curves, tables;
//                            analysis_relaxed/ also spheres.vtp + contacts.vtp (ParaView, with local φ)
//   <sample>/<sample>.pvd    ParaView collection of those two files (paper Figure 1; docs/output-format.md)
//   <sample>/report.md       input vs relaxed
//   <sample>/figures/        PNG + PDF (scripts/plot_figures.py)
// Every input is read and selected before the first relaxation (bad files: exit 2, nothing run); a
// sample that fails during the run is recorded and the others go on (exit 3).
// SIGINT/SIGTERM during a relaxation end the run after that sample (its state analysed as reached):
// the tables hold the samples done, run_info.json lists the others under samples_not_run, no
// figures are drawn, and the exit code is 3.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <numbers>
#include <sstream>

#include "analysis/analysis.hpp"
#include "cli_common.hpp"
#include "commands.hpp"
#include "explicit/dem.hpp"
#include "io/atomic_file.hpp"
#include "io/json_io.hpp"
#include "io/vtk.hpp"
#include "output_dir.hpp"
#include "relax/run_dir.hpp"
#include "route_runner.hpp"

namespace packrelax::cli {
namespace {

struct RunArgs {
  std::vector<std::string> files;
  PackingInputOptions input;  // path unused: one per file
  MaterialCliOptions material;
  RegionCliOptions region;
  RouteCliOptions route;
  double q_epsilon = 1e-6;
  std::string figures = "auto";  // auto | on | off
  std::string out;
  bool overwrite = false;
};

struct SampleRow {
  std::string name;
  bool converged = false;
  analysis::AnalysisResult input, relaxed;
  double mean_disp = 0, max_disp = 0, height_change_percent = 0;
  std::string failure;  // non-empty: the sample could not be relaxed (why); no analysis
};

std::string f(double v, const char* fmt) {
  if (!std::isfinite(v)) return "—";
  char buf[64];
  std::snprintf(buf, sizeof buf, fmt, v);
  return buf;
}

double lstar_value(const analysis::AnalysisResult& r) {
  return r.l_star.status == analysis::LStarStatus::Found || r.l_star.status == analysis::LStarStatus::AtMinimum ? r.l_star.value : std::nan("");
}

// Barycentre height of the mobile spheres above the lowest sphere bottom, in d.
double barycentre_height(const std::vector<Vec3>& x, const StaticState& s) {
  double floor = 1e300, sum = 0;
  std::size_t n = 0;
  for (const auto& p : s.initial_positions) floor = std::min(floor, p.z() - 0.5 * s.diameter);
  for (std::size_t i = 0; i < x.size(); ++i)
    if (s.mobility[i] == Mobility::Mobile) {
      sum += x[i].z() - floor;
      ++n;
    }
  return n ? sum / static_cast<double>(n) / s.diameter : 0.0;
}

// The nominal diameter every bead is given, where it comes from, and the measured diameters it
// replaces (paper Sec. IV: ideal monodisperse spheres at the measured centres).
std::string nominal_diameter_sentence(const LoadedPacking& lp) {
  const Packing& p = lp.packing;
  const double d = p.nominal_diameter;
  std::string s = "Nominal diameter d = " + f(d * 1e3, "%.5g") + " mm (" + lp.diameter_source + ")";
  if (p.has_radii()) {
    const Stats r = stats_of(p.radii);  // of the radii: mean/d and sd/mean are those of the diameters
    s += "; the file's measured diameters: mean " + f(2 * r.mean / d, "%.5f") + " d, sd/mean " +
         f(r.stddev / r.mean, "%.4f") +
         " (every bead is relaxed as an ideal sphere of diameter d)";
  }
  return s + ".\n\n";
}

// The balance of the relaxed state in bead weights: the route's tolerance is relative to the mean
// contact force, which trapped stress can make 10^4 bead weights, so a sphere that passes it can
// still carry a net force of the order of its own weight. Empty without forces or gravity.
std::string balance_sentence(const StaticState& st) {
  const double g = st.gravity.norm();
  if (!st.has_forces || st.net_force.size() != st.size() || !(g > 0)) return {};
  double worst = -1;
  std::size_t at = 0, above = 0, mobile = 0;
  for (std::size_t i = 0; i < st.size(); ++i) {
    if (st.mobility[i] != Mobility::Mobile) continue;
    const double r = st.radii[i];
    const double weight = st.material.density * (4.0 / 3.0) * std::numbers::pi * r * r * r * g;
    const double w = st.net_force[i].norm() / weight;
    ++mobile;
    above += w > 0.1;
    if (w > worst) worst = w, at = i;
  }
  if (mobile == 0) return {};
  return "Largest net force on a mobile sphere: " + f(worst, "%.3g") + " bead weights (id " +
         std::to_string(st.ids[at]) + "); " + std::to_string(above) + " of " + std::to_string(mobile) +
         " mobile spheres above 0.1 bead weight (a tighter --max-force-ratio lowers it).\n";
}

// The DEM's dissipation when the dashpot limiter capped most final contacts (summary.json
// damping.limiter_binds, explicit and hybrid): the path, and with it q, then depends on the time
// step. Empty otherwise (implicit route, or the limiter binding few contacts).
std::string dissipation_sentence(const nlohmann::json& route_summary) {
  // The DEM's summary: the route's own (explicit; hybrid returning the DEM's state) or the hybrid's
  // dem_transient.
  const nlohmann::json& summary = route_summary.contains("damping") || !route_summary.contains("dem_transient")
                                      ? route_summary
                                      : route_summary["dem_transient"];
  if (!summary.contains("damping") || !summary["damping"].contains("limiter_binds")) return {};
  const nlohmann::json& b = summary["damping"]["limiter_binds"];
  const double share = b.value("normal_fraction", 0.0);
  if (!(share > 0.5)) return {};
  return "Dissipation: the DEM's dashpot limiter (kappa = " + f(summary["damping"].value("dashpot_stability_kappa", 0.0), "%.3g") +
         ") capped the normal dashpot of " + f(100 * share, "%.0f") +
         " % of the final contacts, so the relaxation's damping was set by the time step (dt = " +
         f(summary.value("dt_over_rayleigh", 0.0), "%.3g") +
         " T_R), not by beta_n; q depends on it (docs/routes.md, \"Damping and the time step\").\n";
}

// The DEM state's most unbalanced sphere when it still creeps: it slides and its dashpots carry
// over 90 % of its static-law imbalance (summary.json worst_spheres of the explicit route, or of a
// hybrid that returned the DEM's state); d is the nominal diameter [m]. Such a state is static only
// to the force tolerance. Empty otherwise.
std::string creeper_sentence(const nlohmann::json& summary, double d) {
  if (!summary.contains("worst_spheres") || !summary["worst_spheres"].is_array() || summary["worst_spheres"].empty())
    return {};
  const nlohmann::json& j = summary["worst_spheres"].front();
  if (!j.contains("dynamic_force_ratio") || !j.contains("speed_m_per_s")) return {};
  dem::SphereResidual w;
  w.id = j.value("id", std::int64_t{0});
  w.force_ratio = j.value("force_ratio", 0.0);
  w.dynamic_force_ratio = j.value("dynamic_force_ratio", 0.0);
  w.contacts = j.value("contacts", 0);
  w.sliding = j.value("sliding", 0);
  w.speed = j.value("speed_m_per_s", 0.0);
  if (!(w.creeps() && d > 0)) return {};
  return "The most unbalanced mobile sphere (id " + std::to_string(w.id) + ", " + std::to_string(w.contacts) +
         " contacts, " + std::to_string(w.sliding) + " sliding) still moves at " + f(w.speed / d, "%.2g") +
         " d/s, held by its dashpots (force ratio " + f(w.force_ratio, "%.2e") + " in the static law, " +
         f(w.dynamic_force_ratio, "%.2e") +
         " with the dashpots): it creeps, and the state is static to the force tolerance only "
         "(docs/routes.md, known limitations).\n";
}

void write_report(const std::filesystem::path& path, const SampleRow& row, const StaticState& st,
                  const relax::Outcome& r, const LoadedPacking& lp) {
  write_file_atomically(path, [&](std::ostream& os) {
    os << "# " << row.name << ": input geometry vs relaxed virtual packing\n\n"
       << nominal_diameter_sentence(lp)
       << "Route: " << st.route << "; " << (row.converged ? "converged" : "NOT converged") << " (" << r.message
       << ").\n\n"
       << "| quantity | input | relaxed |\n|---|---|---|\n"
       << "| analysed spheres N | " << row.input.n << " | " << row.relaxed.n << " |\n"
       << "| Φ (Voronoi) | " << f(row.input.phi, "%.4f") << " | " << f(row.relaxed.phi, "%.4f") << " |\n"
       << "| z_c | " << f(row.input.z_c, "%.2f") << " (geometric, centre distance < d) | "
       << f(row.relaxed.z_c, "%.2f") << " |\n"
       << "| q | — | " << f(row.relaxed.q, "%.3f") << " |\n"
       << "| z_iso = 12/(3−q) | — | " << f(row.relaxed.z_iso, "%.2f") << " |\n"
       << "| l* [d] | — | " << f(lstar_value(row.relaxed), "%.1f") << " |\n"
       << "| α (dz/dr ∝ (r−d)^(α−1)) | " << f(row.input.alpha.alpha, "%.3f") << " | "
       << f(row.relaxed.alpha.alpha, "%.3f") << " |\n"
       << "| z_DE (erf deconvolution) | " << f(row.input.z_de(), "%.2f") << " | " << f(row.relaxed.z_de(), "%.2f")
       << " |\n"
       << "| g_z(0.004d + d/2) | " << f(row.input.gz.at_probe, "%.2f") << " | " << f(row.relaxed.gz.at_probe, "%.2f")
       << " |\n"
       << "| max g_z | " << f(row.input.gz.max, "%.2f") << " | " << f(row.relaxed.gz.max, "%.2f") << " |\n\n"
       << "Displacement of the mobile centres during the relaxation: mean " << f(row.mean_disp, "%.4f")
       << " d, max " << f(row.max_disp, "%.4f") << " d (paper: mean < 0.05 d).\n"
       << "Barycentre height of the mobile spheres: change " << f(row.height_change_percent, "%+.4f")
       << " % (paper: within 0.1–0.2 %).\n"
       << balance_sentence(st) << creeper_sentence(r.summary, st.diameter) << dissipation_sentence(r.summary) << "\n"
       << "Curves: analysis_input/ and analysis_relaxed/ (gr.csv, zr.csv, gz.csv, ...); relaxation trace: "
          "relaxed/traces.csv.\n";
  });
}

std::filesystem::path plot_script() {
  // Installed next to the sources; PACKRELAX_SCRIPTS_DIR is set at build time.
  return std::filesystem::path(PACKRELAX_SCRIPTS_DIR) / "plot_figures.py";
}

// The first python3 on PATH may be a private interpreter without Debian's matplotlib (pyenv);
// Debian's own /usr/bin/python3 is the fallback. Empty when neither can import matplotlib.
std::string python_with_matplotlib() {
  for (const char* py : {"python3", "/usr/bin/python3"}) {
    const std::string cmd = std::string(py) + " -c 'import matplotlib' >/dev/null 2>&1";
    if (std::system(cmd.c_str()) == 0) return py;
  }
  return {};
}

void draw_figures(const std::string& figures, const std::string& out_dir, const std::vector<std::string>& names) {
  if (figures == "off") return;
  const auto script = plot_script();
  const std::string python = python_with_matplotlib();
  const bool ok = std::filesystem::exists(script) && !python.empty();
  if (!ok) {
    const std::string why = std::filesystem::exists(script) ? "python3-matplotlib is not installed"
                                                            : "scripts/plot_figures.py was not found";
    if (figures == "on") throw InputError("figures requested but " + why);
    std::cerr << "run: no figures: " << why << " (install with: apt-get install python3-matplotlib; then "
              << "packrelax report " << out_dir << ")\n";
    return;
  }
  for (const auto& name : names) {
    const std::filesystem::path dir = std::filesystem::path(out_dir) / name;
    const std::string cmd = python + " '" + script.string() + "' --run '" + (dir / "relaxed").string() +
                            "' --relaxed '" + (dir / "analysis_relaxed").string() + "' --input '" +
                            (dir / "analysis_input").string() + "' --out '" + (dir / "figures").string() + "'";
    if (std::system(cmd.c_str()) != 0) std::cerr << "run: figure script failed for " << name << "\n";
  }
  if (names.size() > 1) {
    std::string cmd = python + " '" + script.string() + "' --out '" + (std::filesystem::path(out_dir) / "figures").string() + "'";
    for (const auto& name : names)
      cmd += " --sample '" + name + "=" + (std::filesystem::path(out_dir) / name / "analysis_relaxed").string() + "'";
    if (std::system(cmd.c_str()) != 0) std::cerr << "run: cross-sample figure script failed\n";
  }
}

void write_tables(const std::filesystem::path& out, const std::vector<SampleRow>& rows) {
  write_file_atomically(out / "tables.csv", [&](std::ostream& os) {
    os << "sample,N,phi,z_c,q,z_iso,l_star,z_DE_input,gz_0004_relaxed,max_gz_relaxed,alpha_relaxed,"
          "mean_displacement_d,max_displacement_d,height_change_percent,converged\n";
    for (const auto& r : rows) {
      if (!r.failure.empty()) {
        os << r.name << ",,,,,,,,,,,,,,0\n";
        continue;
      }
      os << r.name << "," << r.relaxed.n << "," << f(r.relaxed.phi, "%.6f") << "," << f(r.relaxed.z_c, "%.6f") << ","
         << f(r.relaxed.q, "%.6f") << "," << f(r.relaxed.z_iso, "%.6f") << "," << f(lstar_value(r.relaxed), "%.4f")
         << "," << f(r.input.z_de(), "%.4f") << "," << f(r.relaxed.gz.at_probe, "%.4f") << ","
         << f(r.relaxed.gz.max, "%.4f") << "," << f(r.relaxed.alpha.alpha, "%.4f") << "," << f(r.mean_disp, "%.6f")
         << "," << f(r.max_disp, "%.6f") << "," << f(r.height_change_percent, "%.6f") << ","
         << (r.converged ? 1 : 0) << "\n";
    }
  });
  write_file_atomically(out / "tables.md", [&](std::ostream& os) {
    os << "# Virtual packings (paper Tables I–II form)\n\n"
       << "| Sample | N | φ | z_c | q | z_iso | l* |\n|---|---|---|---|---|---|---|\n";
    for (const auto& r : rows) {
      if (!r.failure.empty()) {
        os << "| " << r.name << " (failed: see run_info.json) | — | — | — | — | — | — |\n";
        continue;
      }
      os << "| " << r.name << (r.converged ? "" : " (not converged)") << " | " << r.relaxed.n << " | "
         << f(r.relaxed.phi, "%.4f") << " | " << f(r.relaxed.z_c, "%.2f") << " | " << f(r.relaxed.q, "%.3f") << " | "
         << f(r.relaxed.z_iso, "%.2f") << " | " << f(lstar_value(r.relaxed), "%.1f") << " |\n";
    }
    os << "\n# Near neighbours (paper Table III form)\n\n"
       << "| Sample | z_DE (input) | g_z(0.004d + d/2) | max g_z | z_c |\n|---|---|---|---|---|\n";
    for (const auto& r : rows)
      if (r.failure.empty())
        os << "| " << r.name << " | " << f(r.input.z_de(), "%.2f") << " | " << f(r.relaxed.gz.at_probe, "%.2f")
         << " | " << f(r.relaxed.gz.max, "%.2f") << " | " << f(r.relaxed.z_c, "%.2f") << " |\n";
    os << "\nz_DE is the error-function deconvolution of the input geometry's z(r < d) (Aste et al. 2005); "
          "g_z and z_c are of the relaxed state. A dash: not available (see the sample's analysis.json).\n";
  });
}

// Names must be unique: the file stem, suffixed when two inputs share one.
std::vector<std::string> sample_names(const std::vector<std::string>& files) {
  std::vector<std::string> names;
  for (const auto& file : files) {
    std::string n = std::filesystem::path(file).stem().string();
    std::string u = n;
    for (int k = 2; std::find(names.begin(), names.end(), u) != names.end(); ++k) u = n + "_" + std::to_string(k);
    names.push_back(u);
  }
  return names;
}

// One input, read and selected (virtual-packing protocol steps 1–2).
struct PreparedSample {
  std::string file, name;
  LoadedPacking loaded;
  ContainerFit fit;
  RegionSummary region;
};

// Every input is read and its region selected before the first relaxation, so that a bad file
// stops the run (exit 2) before any work is spent on the others. All bad files are named at once.
std::vector<PreparedSample> prepare_samples(const RunArgs& a, const Material& material) {
  const std::vector<std::string> names = sample_names(a.files);
  std::vector<PreparedSample> samples;
  std::string errors;
  for (std::size_t s = 0; s < a.files.size(); ++s) {
    try {
      PackingInputOptions in = a.input;
      in.path = a.files[s];
      PreparedSample ps{a.files[s], names[s], load_packing(in, material, 2), {}, {}};
      ps.fit = fit_container(ps.loaded.packing, make_container_options(a.region));
      ps.region = select_region(ps.loaded.packing, ps.fit, make_region_options(a.region));
      samples.push_back(std::move(ps));
    } catch (const InputError& e) {
      errors += std::string("\n  ") + e.what();
    }
  }
  if (!errors.empty()) throw InputError("run: no sample was relaxed, these inputs are invalid:" + errors);
  return samples;
}

// Mean and max displacement of the mobile centres [d] and the barycentre height change [%].
void fill_displacements(SampleRow& row, const StaticState& st) {
  std::size_t nm = 0;
  for (std::size_t i = 0; i < st.size(); ++i)
    if (st.mobility[i] == Mobility::Mobile) {
      const double dd = (st.positions[i] - st.initial_positions[i]).norm() / st.diameter;
      row.mean_disp += dd;
      row.max_disp = std::max(row.max_disp, dd);
      ++nm;
    }
  if (nm) row.mean_disp /= static_cast<double>(nm);
  const double h0 = barycentre_height(st.initial_positions, st), h1 = barycentre_height(st.positions, st);
  row.height_change_percent = h0 > 0 ? 100.0 * (h1 - h0) / h0 : 0.0;
}

// One sample: input analysis, relaxation, relaxed analysis, ParaView collection, report. Returns
// its run_info.json entry; the row is filled as far as the sample got.
nlohmann::json run_sample(const RunArgs& a, const PreparedSample& ps, const Material& material,
                          const analysis::AnalysisOptions& aopt, SampleRow& row) {
  using clock = std::chrono::steady_clock;
  auto seconds_since = [](clock::time_point t0) { return std::chrono::duration<double>(clock::now() - t0).count(); };
  const std::filesystem::path dir = std::filesystem::path(a.out) / ps.name;
  nlohmann::json timing;
  auto t0 = clock::now();
  std::cerr << "run: analysing the input geometry\n";
  row.input = analysis::analyze(raw_state(ps.loaded.packing, material), aopt);
  analysis::write_analysis((dir / "analysis_input").string(), row.input);
  timing["analysis_input_s"] = seconds_since(t0);

  std::cerr << "run: relaxing (" << a.route.mode << ")\n";
  t0 = clock::now();
  const std::filesystem::path run_dir = dir / "relaxed";
  const relax::RouteOptions options = route_options(a.route, run_dir);
  prepare_run_directory(run_dir, true, options.dem.resume_from, "--out");
  relax::ProgressSink sink;
  const relax::Outcome r = relax::relax(ps.loaded.packing, material, options, &sink);
  relax::write_outcome(run_dir, r);
  timing["relax_s"] = seconds_since(t0);
  row.converged = r.converged();
  std::cerr << "run: " << r.message << "\nrun: analysing the relaxed state\n";
  t0 = clock::now();
  row.relaxed = analysis::analyze(r.state, aopt);
  analysis::write_analysis((dir / "analysis_relaxed").string(), row.relaxed);
  // The quarter of Figure 1 is cut about the fitted container axis (fit lengths are in d).
  analysis::write_analysis_vtk((dir / "analysis_relaxed").string(), r.state, row.relaxed,
                               Vec3(ps.fit.centre * ps.fit.diameter));
  write_pvd(dir / (ps.name + ".pvd"), {{"analysis_relaxed/spheres.vtp", "spheres", 0, 0.0},
                                       {"analysis_relaxed/contacts.vtp", "contacts", 1, 0.0}});
  timing["analysis_relaxed_s"] = seconds_since(t0);
  std::cerr << "run: stage times: input analysis " << timing["analysis_input_s"].get<double>() << " s, relaxation "
            << timing["relax_s"].get<double>() << " s, relaxed analysis " << timing["analysis_relaxed_s"].get<double>()
            << " s\n";
  fill_displacements(row, r.state);
  write_report(dir / "report.md", row, r.state, r, ps.loaded);
  return {{"name", ps.name},         {"file", ps.file},
          {"converged", r.converged()}, {"status", relax::to_string(r.status)},
          {"message", r.message},       {"n_mobile", ps.region.mobile},
          {"n_fixed", ps.region.fixed}, {"seconds", timing}};
}

int run_run(RunArgs& a, const std::string& config_text, const std::string& command_line) {
  relax::parse_route(a.route.mode);
  const Material material = make_material(a.material);
  const std::filesystem::path out = a.out;
  prepare_output_directory(out, "--out");
  analysis::AnalysisOptions aopt;
  aopt.q_epsilon = a.q_epsilon;
  aopt.validate();
  const std::vector<PreparedSample> prepared = prepare_samples(a, material);
  prepare_batch_directory(out, a.overwrite, "--out");

  std::vector<SampleRow> rows;
  std::vector<std::string> names;
  nlohmann::json samples = nlohmann::json::array();
  std::vector<std::string> not_run;
  bool interrupted = false;
  for (std::size_t s = 0; s < prepared.size(); ++s) {
    const PreparedSample& ps = prepared[s];
    std::cerr << "run: [" << (s + 1) << "/" << prepared.size() << "] " << ps.file << "\nrun: " << ps.region.describe()
              << "\n";
    SampleRow row;
    row.name = ps.name;
    // A sample that cannot be relaxed (an input error found only by the relaxation) is recorded
    // and the run goes on with the others: a batch is not lost to one sample.
    try {
      samples.push_back(run_sample(a, ps, material, aopt, row));
      names.push_back(ps.name);
      rows.push_back(std::move(row));
    } catch (const InputError& e) {
      std::cerr << "run: sample " << ps.name << " failed: " << e.what() << "\n";
      row.failure = e.what();
      rows.push_back(std::move(row));
      samples.push_back({{"name", ps.name}, {"file", ps.file}, {"converged", false}, {"failed", true},
                         {"message", e.what()}, {"n_mobile", ps.region.mobile}, {"n_fixed", ps.region.fixed}});
    }
    // Ctrl-C stops the run, not just this sample's relaxation (the next one's guard would clear the
    // flag): the samples done are tabulated, the rest listed as not run, no figures, exit 3.
    if (const int sig = relax::interrupt_flag().load(); sig != 0) {
      for (std::size_t k = s + 1; k < prepared.size(); ++k) not_run.push_back(prepared[k].file);
      std::cerr << "run: interrupted by signal " << sig << ": " << not_run.size() << " remaining sample(s) not run\n";
      interrupted = true;
      break;
    }
  }

  write_tables(out, rows);
  write_file_atomically(out / "config.ini", [&](std::ostream& os) { os << config_text; });
  write_json(out / "run_info.json", {{"program", "packrelax"},
                                     {"version", PACKRELAX_VERSION},
                                     {"reproduce_with", command_line},
                                     {"mode", a.route.mode},
                                     {"samples", samples},
                                     {"interrupted", interrupted},
                                     {"samples_not_run", not_run}});
  const auto tf = std::chrono::steady_clock::now();
  if (!interrupted) draw_figures(a.figures, a.out, names);
  std::cerr << "run: figures " << std::chrono::duration<double>(std::chrono::steady_clock::now() - tf).count()
            << " s\n";
  std::cerr << "run: wrote " << (out / "tables.md").string() << "\n";
  bool all = !interrupted;
  for (const auto& r : rows) all = all && r.converged;
  return all ? 0 : 3;
}

}  // namespace

Command add_report_command(CLI::App& app) {
  auto dir = std::make_shared<std::string>();
  CLI::App* cmd = app.add_subcommand("report", "Redraw the figures of an existing `run` output directory");
  cmd->add_option("dir", *dir, "Output directory of packrelax run")->required();
  return [dir] {
    const auto info_path = std::filesystem::path(*dir) / "run_info.json";
    if (!std::filesystem::exists(info_path)) throw InputError(*dir + ": no run_info.json: not a `packrelax run` directory");
    const nlohmann::json info = read_json(info_path);
    std::vector<std::string> names;
    for (const auto& s : info.at("samples"))
      if (!s.value("failed", false)) names.push_back(s.at("name").get<std::string>());
    for (const auto& name : names) relax::require_complete_run_directory(std::filesystem::path(*dir) / name / "relaxed");
    draw_figures("on", *dir, names);
    return 0;
  };
}

Command add_run_command(CLI::App& app) {
  auto args = std::make_shared<RunArgs>();
  CLI::App* cmd = app.add_subcommand(
      "run", "The virtual laboratory: relax each sample, analyse input and relaxed state, tables, report, figures");
  cmd->add_option("files", args->files, "Packing files (one sample each)")->required();
  // The packing options of add_packing_options, without its positional file.
  cmd->add_option("--format", args->input.format, "File format")->check(CLI::IsMember({"auto", "text", "dump"}))
      ->capture_default_str();
  cmd->add_option("--columns", args->input.columns, "Explicit column layout of a text file");
  cmd->add_option("--frame", args->input.frame, "Dump frame (0-based; negative counts from the end)")
      ->capture_default_str();
  cmd->add_option("--length-unit", args->input.length_unit, "Unit of the files' lengths: m, mm, um, or d")
      ->check(CLI::IsMember({"m", "mm", "um", "d"}))
      ->capture_default_str();
  cmd->add_option("--diameter", args->input.diameter, "Nominal diameter in the files' units");
  cmd->add_option("--bead-diameter", args->input.bead_diameter, "Physical bead diameter [m] for --length-unit d");
  add_material_options(*cmd, args->material);
  add_region_options(*cmd, args->region);
  add_route_options(*cmd, args->route);
  cmd->add_option("--q-epsilon", args->q_epsilon, "q counts contacts with |Ft| >= mu Fn (1 - eps)")
      ->capture_default_str();
  cmd->add_option("--figures", args->figures, "Draw figures (auto: when matplotlib is installed)")
      ->check(CLI::IsMember({"auto", "on", "off"}))
      ->capture_default_str();
  cmd->add_option("-o,--out", args->out, "Output directory")->required();
  add_overwrite_option(*cmd, args->overwrite);
  return [args, cmd] {
    // The effective configuration, re-readable by the global --config: CLI11 files options of a
    // subcommand under its section, and an unset optional value (written as "") would not parse
    // back (a 6-number --box given ""), so those lines are left out: unset stays unset.
    std::istringstream all(cmd->config_to_str(true, false));
    std::string config = "[run]\n", cl;
    while (std::getline(all, cl))
      if (cl.size() < 3 || cl.compare(cl.size() - 3, 3, "=\"\"") != 0) config += cl + "\n";
    // Not the literal argv: the command that reproduces the run from that configuration.
    return run_run(*args, config, "packrelax --config " + args->out + "/config.ini run --out " + args->out);
  };
}

}  // namespace packrelax::cli
