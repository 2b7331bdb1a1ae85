// analysis_json: the content of analysis.json.
// write_analysis: analysis.json, one CSV per curve, tables.md and tables.csv (paper's Tables I–III).
// write_analysis_vtk: spheres.vtp + contacts.vtp with local φ for ParaView (paper Figure 1).
// Every file goes through io's write_file_atomically (temporary file + rename).
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <nlohmann/json.hpp>
#include <ostream>
#include <stdexcept>
#include <string>

#include "analysis/analysis.hpp"
#include "io/atomic_file.hpp"
#include "io/vtk.hpp"

namespace packrelax::analysis {
namespace {

using nlohmann::json;

json num(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

std::string fmt(double v, const char* f) {
  if (!std::isfinite(v)) return "";
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

const char* kind_name(CellKind k) {
  switch (k) {
    case CellKind::Auto: return "auto";
    case CellKind::Voronoi: return "voronoi";
    case CellKind::Power: return "power";
  }
  return "?";
}

json pz_json(const PzFit& f) {
  json j = {{"form", f.form}, {"status", to_string(f.status)}, {"chi2", num(f.chi2)}, {"dof", f.dof},
            {"z_star", num(f.z_star)}};
  if (f.form == "lambda") {
    j["lambda"] = num(f.lambda);
    j["lambda_se"] = num(f.lambda_se);
    j["z_star_fixed"] = true;
  } else {
    j["z_star_se"] = num(f.z_star_se);
  }
  if (!f.message.empty()) j["message"] = f.message;
  return j;
}

void write_csv(std::ostream& os, const Table& t) {
  for (std::size_t c = 0; c < t.columns.size(); ++c) os << (c ? "," : "") << t.columns[c];
  os << '\n';
  for (const auto& row : t.rows) {
    for (std::size_t c = 0; c < row.size(); ++c) os << (c ? "," : "") << fmt(row[c], "%.10g");
    os << '\n';
  }
}

std::string md(double v, const char* f) {
  const std::string s = fmt(v, f);
  return s.empty() ? "—" : s;
}

}  // namespace

json analysis_json(const AnalysisResult& r) {
  const auto& o = r.options;
  json j;
  j["n"] = r.n;
  j["n_total"] = r.n_total;
  j["n_mobile"] = r.n_mobile;
  j["n_fixed"] = r.n_fixed;
  j["route"] = r.route;
  j["has_forces"] = r.has_forces;
  j["diameter_m"] = num(r.diameter);
  j["units"] = "lengths in d, volumes in d^3, forces rescaled by <F_n>";
  j["selection"] = {{"rule", to_string(r.selection_used)}, {"margin_d", o.margin}, {"mobile_margin_d", o.mobile_margin}};
  j["phi"] = num(r.phi);
  j["voronoi"] = {{"cell_kind", kind_name(r.cell_kind_used)}, {"cells_bounded", r.n_cells_bounded},
                  {"mean_cell_volume_d3", num(r.mean_cell_volume)}};
  j["contact_source"] = to_string(r.contact_source_used);
  j["z_c"] = num(r.z_c);
  j["z_c_std"] = num(r.z_c_std);
  j["rattler_fraction"] = num(r.rattler_fraction);
  j["q"] = num(r.q);
  j["q_epsilon"] = o.q_epsilon;
  j["q_definition"] =
      "fraction of contacts touching analysed spheres with |F_t| >= mu F_n (1 - eps), F_n > 0 (from the forces; "
      "the routes' sliding flag uses the same definition at the default eps)";
  j["q_epsilon_default"] = kSlipThresholdEpsilon;
  json scan = json::array();
  for (const auto& [e, q] : r.q_scan) scan.push_back({{"epsilon", e}, {"q", num(q)}});
  j["q_scan"] = scan;
  j["q_sliding_flag"] = num(r.q_sliding_flag);
  j["z_iso"] = num(r.z_iso);
  j["l_star"] = num(r.l_star.value);
  j["l_star_status"] = to_string(r.l_star.status);
  j["alpha"] = {{"value", num(r.alpha.alpha)},
                {"ci_low", num(r.alpha.ci_low)},
                {"ci_high", num(r.alpha.ci_high)},
                {"confidence", o.power_law.confidence},
                {"z1", num(r.alpha.z1)},
                {"points", r.alpha.points},
                {"fit_range_r_minus_d", {o.power_law.x_min, o.power_law.x_max}},
                {"status", to_string(r.alpha.status)}};
  j["z_de"] = num(r.z_de());
  j["z_de_fit"] = {{"amplitude", num(r.erf.amplitude)},
                   {"amplitude_se", num(r.erf.amplitude_se)},
                   {"centre_d", num(r.erf.centre)},
                   {"width_d", num(r.erf.width)},
                   {"centre_mode", o.erf_centre == ErfCentre::Free ? "free" : "at_contact"},
                   {"fit_range_d", {o.erf_r_min, 1.0}},
                   {"geometry", "input (the state's initial positions)"},
                   {"references", r.z_de_references},
                   {"status", to_string(r.erf.status)}};
  if (!r.erf.message.empty()) j["z_de_fit"]["message"] = r.erf.message;
  j["gz_at_0004"] = num(r.gz.at_probe);
  j["gz_probe_x_d"] = o.gz_x_probe;
  j["gz_max"] = num(r.gz.max);
  j["gz_x_at_max_d"] = num(r.gz.x_at_max);
  j["zr_references"] = r.zr_n_ref;
  j["pz_fit"] = {{"grand_canonical", pz_json(r.pz_grand_canonical)}, {"lambda", pz_json(r.pz_lambda)},
                 {"method", "minimum Pearson chi^2 (Levenberg-Marquardt), c from normalisation"}};
  j["gr"] = {{"normalisation", o.gr_normalisation == GrNormalisation::LargeR ? "large_r" : "density"},
             {"norm_factor", num(r.gr.norm_factor)},
             {"density_per_d3", num(r.gr.density)},
             {"edge_correction", "reference contributes to bin only if its hull depth >= bin upper edge"}};
  j["mean_normal_force_N"] = num(r.mean_normal_force);
  json un = json::array();
  for (const auto& [q, why] : r.unavailable) un.push_back({{"quantity", q}, {"reason", why}});
  j["unavailable"] = un;
  j["warnings"] = r.warnings;
  json t = json::object();
  for (const auto& s : r.timings) t[s.stage] = s.seconds;
  j["timings_s"] = t;
  json files = json::array();
  for (const Table* tab : r.tables()) files.push_back({{"file", tab->name + ".csv"}, {"description", tab->description}});
  j["curves"] = files;
  return j;
}

void write_analysis(const std::string& dir, const AnalysisResult& r) {
  namespace fs = std::filesystem;
  const fs::path out(dir);
  std::error_code ec;
  fs::create_directories(out, ec);
  if (ec) throw InputError("write_analysis: cannot create " + dir + ": " + ec.message());
  const json j = analysis_json(r);
  write_file_atomically(out / "analysis.json", [&](std::ostream& os) { os << j.dump(2) << '\n'; });
  for (const Table* t : r.tables())
    write_file_atomically(out / (t->name + ".csv"), [&](std::ostream& os) { write_csv(os, *t); });

  const double lstar = r.l_star.value;
  write_file_atomically(out / "tables.md", [&](std::ostream& os) {
    os << "# Analysis tables (paper form)\n\n"
       << "Lengths in units of d. q at eps = " << r.options.q_epsilon << "; route: " << r.route
       << "; contacts: " << to_string(r.contact_source_used) << ".\n\n"
       << "| N | φ | z_c | q | z_iso | l* |\n|---|---|---|---|---|---|\n"
       << "| " << r.n << " | " << md(r.phi, "%.4f") << " | " << md(r.z_c, "%.2f") << " | " << md(r.q, "%.3f") << " | "
       << md(r.z_iso, "%.2f") << " | " << md(lstar, "%.1f") << " |\n\n"
       << "| z_DE | g_z(0.004d + d/2) | max g_z | z_c |\n|---|---|---|---|\n"
       << "| " << md(r.z_de(), "%.2f") << " | " << md(r.gz.at_probe, "%.2f") << " | " << md(r.gz.max, "%.2f")
       << " | " << md(r.z_c, "%.2f") << " |\n";
    if (!r.unavailable.empty()) {
      os << "\nUnavailable:\n";
      for (const auto& [q, why] : r.unavailable) os << "- " << q << ": " << why << "\n";
    }
  });
  write_file_atomically(out / "tables.csv", [&](std::ostream& os) {
    os << "N_mobile,phi,z_c,q,z_iso,l_star_d,z_DE,gz_at_0.004d,max_gz\n"
       << r.n << "," << fmt(r.phi, "%.6f") << "," << fmt(r.z_c, "%.6f") << "," << fmt(r.q, "%.6f") << ","
       << fmt(r.z_iso, "%.6f") << "," << fmt(lstar, "%.4f") << "," << fmt(r.z_de(), "%.6f") << ","
       << fmt(r.gz.at_probe, "%.6f") << "," << fmt(r.gz.max, "%.6f") << "\n";
  });
}

void write_analysis_vtk(const std::string& dir, const StaticState& state, const AnalysisResult& r,
                        const std::optional<Vec3>& cut_centre) {
  namespace fs = std::filesystem;
  const std::size_t n = state.size(), na = r.analysed.size();
  if (r.n_total != n || r.depth.size() != n || r.local_phi.size() != na || r.cell_volume.size() != na) {
    throw std::invalid_argument("write_analysis_vtk: the analysis result does not belong to this state (" +
                                std::to_string(r.n_total) + " spheres analysed, state has " + std::to_string(n) + ")");
  }
  const fs::path out(dir);
  std::error_code ec;
  fs::create_directories(out, ec);
  if (ec) throw InputError("write_analysis_vtk: cannot create " + dir + ": " + ec.message());

  // NaN marks "no cell" (ParaView 5.11 reads "nan" in ASCII arrays and leaves it out of ranges).
  const double none = std::numeric_limits<double>::quiet_NaN();
  std::vector<std::int64_t> analysed(n, 0);
  std::vector<double> phi(n, none), volume(n, none);
  for (std::size_t a = 0; a < na; ++a) {
    const auto i = static_cast<std::size_t>(r.analysed[a]);
    if (i >= n) throw std::invalid_argument("write_analysis_vtk: analysed sphere index out of range");
    analysed[i] = 1;
    if (std::isfinite(r.local_phi[a])) phi[i] = r.local_phi[a];
    if (std::isfinite(r.cell_volume[a])) volume[i] = r.cell_volume[a];
  }
  std::vector<VtkField> sphere_extra{{"analysed", analysed}, {"local_phi", phi}, {"cell_volume_d3", volume},
                                     {"depth_d", r.depth}};
  if (state.has_forces && std::isfinite(r.mean_normal_force) && r.mean_normal_force > 0) {
    std::vector<double> f = total_normal_force(state);
    for (double& v : f) v /= r.mean_normal_force;
    sphere_extra.push_back({"total_normal_force_rescaled", std::move(f)});
  }
  std::vector<std::int64_t> touches(state.contacts.size());
  for (std::size_t k = 0; k < touches.size(); ++k) {
    const ContactRecord& c = state.contacts[k];
    touches[k] = analysed[static_cast<std::size_t>(c.i)] || analysed[static_cast<std::size_t>(c.j)];
  }
  const Vec3 cut = cut_centre ? *cut_centre : default_cut_centre(state.positions);
  write_state_spheres_vtp(out / "spheres.vtp", state, cut, sphere_extra);
  write_state_contacts_vtp(out / "contacts.vtp", state, cut, {{"analysed_contact", std::move(touches)}});
}

}  // namespace packrelax::analysis
