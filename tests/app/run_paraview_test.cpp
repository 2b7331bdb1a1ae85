// End-to-end ParaView output of `packrelax run` (paper Figure 1): the sample's .pvd names files
// that exist, and analysis_relaxed/spheres.vtp + contacts.vtp agree with the run directory's
// spheres.csv / contacts.csv and with the analysis (count, mobility, contacts per sphere, forces,
// local φ, the quarter cut). Then the matplotlib Figure 1 is drawn from that spheres.vtp.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <regex>
#include <sstream>

#include "io/csv.hpp"
#include "io/json_io.hpp"
#include "run_cli.hpp"
#include "testing.hpp"

using packrelax::CsvReader;
using packrelax::read_json;
using packrelax::testing::run_cli;
using packrelax::testing::scratch_dir;
using packrelax::testing::source_dir;
namespace fs = std::filesystem;

namespace {

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

// The values of the DataArray named `name` (Float64 or Int64; "nan" reads as NaN). Empty if absent.
std::vector<double> array(const std::string& xml, const std::string& name) {
  const auto open = xml.find("Name=\"" + name + "\"");
  if (open == std::string::npos) return {};
  const auto start = xml.find('>', open) + 1;
  const auto end = xml.find("</DataArray>", start);
  std::istringstream in(xml.substr(start, end - start));
  std::vector<double> v;
  for (std::string t; in >> t;) v.push_back(std::stod(t));
  return v;
}

std::size_t attribute(const std::string& xml, const std::string& name) {
  std::smatch m;
  EXPECT_TRUE(std::regex_search(xml, m, std::regex(name + "=\"([0-9]+)\""))) << name;
  return m.empty() ? 0 : std::stoul(m[1].str());
}

// Every column of a run-directory CSV as numbers.
std::map<std::string, std::vector<double>> read_columns(const fs::path& path) {
  CsvReader csv(path);
  std::map<std::string, std::vector<double>> cols;
  while (csv.next())
    for (std::size_t c = 0; c < csv.columns().size(); ++c) cols[csv.columns()[c]].push_back(csv.number(c));
  for (const auto& name : csv.columns()) cols[name];  // header-only files still list their columns
  return cols;
}

// One run of the shipped cylinder, shared by the tests (relaxation ~2 s, no matplotlib figures).
const fs::path& run_output() {
  static const fs::path out = [] {
    const auto dir = scratch_dir("run_paraview");
    auto r = run_cli("run " + (source_dir() / "data/voropp_cylinder_tomo.csv").string() +
                     " --length-unit d --diameter 1 --mode explicit --figures off --progress-every 0 -o " + dir.string());
    EXPECT_EQ(r.exit_code, 0) << r.err;
    return dir / "voropp_cylinder_tomo";
  }();
  return out;
}

}  // namespace

TEST(CliRunParaView, PvdNamesTheSpheresAndContactsFilesByRelativePaths) {
  const fs::path pvd = run_output() / "voropp_cylinder_tomo.pvd";
  ASSERT_TRUE(fs::exists(pvd));
  const std::string xml = slurp(pvd);
  EXPECT_NE(xml.find("type=\"Collection\""), std::string::npos);
  std::map<std::string, std::string> files;
  const std::regex entry("<DataSet[^>]*name=\"([^\"]*)\"[^>]*file=\"([^\"]*)\"");
  for (auto it = std::sregex_iterator(xml.begin(), xml.end(), entry); it != std::sregex_iterator(); ++it)
    files[(*it)[1].str()] = (*it)[2].str();
  ASSERT_EQ(files.size(), 2u) << xml;
  EXPECT_EQ(files["spheres"], "analysis_relaxed/spheres.vtp");
  EXPECT_EQ(files["contacts"], "analysis_relaxed/contacts.vtp");
  for (const auto& [name, file] : files) {
    EXPECT_FALSE(fs::path(file).is_absolute()) << file;
    EXPECT_TRUE(fs::is_regular_file(pvd.parent_path() / file)) << file;
  }
  // Atomic writes leave no temporary file beside the outputs.
  for (const auto& e : fs::recursive_directory_iterator(run_output()))
    EXPECT_EQ(e.path().filename().string().find(".tmp"), std::string::npos) << e.path();
}

TEST(CliRunParaView, SpheresVtpAgreesWithSpheresCsvAndTheAnalysis) {
  const fs::path sample = run_output();
  const std::string xml = slurp(sample / "analysis_relaxed" / "spheres.vtp");
  const auto csv = read_columns(sample / "relaxed" / "spheres.csv");
  const auto contacts = read_columns(sample / "relaxed" / "contacts.csv");
  const auto analysis = read_json(sample / "analysis_relaxed" / "analysis.json");
  const std::size_t n = csv.at("id").size();
  ASSERT_GT(n, 100u);
  EXPECT_EQ(attribute(xml, "NumberOfPoints"), n);

  const auto id = array(xml, "id"), mobile = array(xml, "mobile"), fixed = array(xml, "fixed"),
             z = array(xml, "contacts"), disp = array(xml, "displacement_d"), radius = array(xml, "radius"),
             analysed = array(xml, "analysed"), phi = array(xml, "local_phi"), cut = array(xml, "quarter_cut"),
             ftot = array(xml, "total_force"), fn_tot = array(xml, "total_normal_force"),
             fn_rescaled = array(xml, "total_normal_force_rescaled"), points = array(xml, "Points"),
             d_field = array(xml, "diameter_m"), centre = array(xml, "quarter_cut_centre");
  for (const auto* v : {&id, &mobile, &fixed, &z, &disp, &radius, &analysed, &phi, &cut, &ftot, &fn_tot, &fn_rescaled})
    ASSERT_EQ(v->size(), n);
  ASSERT_EQ(points.size(), 3 * n);
  ASSERT_EQ(d_field.size(), 1u);
  ASSERT_EQ(centre.size(), 3u);
  const double d = d_field[0];
  EXPECT_NEAR(d, 1.59e-3, 1e-12);  // --length-unit d with the acrylic preset's bead diameter

  std::size_t n_mobile = 0, n_analysed = 0, n_cut = 0, n_phi = 0;
  for (std::size_t i = 0; i < n; ++i) {
    EXPECT_EQ(id[i], csv.at("id")[i]) << i;
    EXPECT_EQ(fixed[i], csv.at("fixed")[i]) << i;
    EXPECT_EQ(mobile[i], 1.0 - csv.at("fixed")[i]) << i;
    EXPECT_EQ(z[i], csv.at("contacts")[i]) << i;
    EXPECT_NEAR(disp[i] * d, csv.at("displacement")[i], 1e-12 * d) << i;
    EXPECT_EQ(radius[i], csv.at("r")[i]) << i;
    EXPECT_EQ(points[3 * i], csv.at("x")[i]) << i;
    EXPECT_EQ(points[3 * i + 2], csv.at("z")[i]) << i;
    // Σ|F_c| ≥ Σ F_n, equal only without friction.
    EXPECT_GE(ftot[i], fn_tot[i] * (1 - 1e-12)) << i;
    EXPECT_EQ(cut[i], (points[3 * i] > centre[0] && points[3 * i + 1] > centre[1]) ? 1.0 : 0.0) << i;
    n_mobile += mobile[i] == 1.0;
    n_analysed += analysed[i] == 1.0;
    n_cut += cut[i] == 1.0;
    if (analysed[i] == 1.0) {
      EXPECT_EQ(mobile[i], 1.0) << "only mobile spheres are analysed here";
      if (std::isfinite(phi[i])) {
        ++n_phi;
        EXPECT_GT(phi[i], 0.3) << i;
        EXPECT_LT(phi[i], 0.9) << i;
      }
    } else {
      EXPECT_TRUE(std::isnan(phi[i])) << "sphere " << i << " is not analysed but has local_phi " << phi[i];
    }
  }
  EXPECT_EQ(n_mobile, analysis["n_mobile"].get<std::size_t>());
  EXPECT_EQ(n_analysed, analysis["n"].get<std::size_t>());
  EXPECT_EQ(n_phi, analysis["voronoi"]["cells_bounded"].get<std::size_t>());
  // A quarter of a cylinder about its fitted axis: roughly a quarter of the spheres.
  EXPECT_GT(n_cut, n / 5);
  EXPECT_LT(n_cut, n / 3);

  // Force sums: every contact adds F_n to both its spheres; the rescaled field divides by <F_n>.
  double sum_fn = 0, sum_tot = 0;
  for (double f : contacts.at("fn")) sum_fn += f;
  for (double f : fn_tot) sum_tot += f;
  EXPECT_NEAR(sum_tot, 2 * sum_fn, 1e-9 * sum_tot);
  const double mean_fn = analysis["mean_normal_force_N"].get<double>();
  for (std::size_t i = 0; i < n; ++i) EXPECT_NEAR(fn_rescaled[i] * mean_fn, fn_tot[i], 1e-9 * (1 + fn_tot[i])) << i;
}

TEST(CliRunParaView, ContactsVtpCarriesTheForcesOfContactsCsv) {
  const fs::path sample = run_output();
  const std::string xml = slurp(sample / "analysis_relaxed" / "contacts.vtp");
  const auto csv = read_columns(sample / "relaxed" / "contacts.csv");
  const std::size_t m = csv.at("i").size();
  ASSERT_GT(m, 100u);
  EXPECT_EQ(attribute(xml, "NumberOfLines"), m);
  const auto conn = array(xml, "connectivity"), fn = array(xml, "normal_force"), ft = array(xml, "tangential_force"),
             ftv = array(xml, "tangential_force_vector"), f = array(xml, "force"), sliding = array(xml, "sliding"),
             with_fixed = array(xml, "with_fixed"), cut = array(xml, "quarter_cut");
  ASSERT_EQ(conn.size(), 2 * m);
  for (const auto* v : {&fn, &ft, &f, &sliding, &with_fixed, &cut}) ASSERT_EQ(v->size(), m);
  ASSERT_EQ(ftv.size(), 3 * m);
  std::size_t n_sliding = 0;
  for (std::size_t k = 0; k < m; ++k) {
    EXPECT_EQ(conn[2 * k], csv.at("i")[k]) << k;
    EXPECT_EQ(conn[2 * k + 1], csv.at("j")[k]) << k;
    EXPECT_EQ(fn[k], csv.at("fn")[k]) << k;
    EXPECT_EQ(ftv[3 * k], csv.at("ftx")[k]) << k;
    const double ftn = std::hypot(csv.at("ftx")[k], csv.at("fty")[k], csv.at("ftz")[k]);
    EXPECT_NEAR(ft[k], ftn, 1e-12 * (1 + ftn)) << k;
    EXPECT_NEAR(f[k], std::hypot(fn[k], ft[k]), 1e-12 * (1 + f[k])) << k;
    EXPECT_EQ(sliding[k], csv.at("sliding")[k]) << k;
    EXPECT_EQ(with_fixed[k], csv.at("with_fixed")[k]) << k;
    n_sliding += sliding[k] == 1.0;
  }
  // The relax run directory's own contacts.vtp has the same network.
  const std::string relaxed = slurp(sample / "relaxed" / "contacts.vtp");
  EXPECT_EQ(attribute(relaxed, "NumberOfLines"), m);
  EXPECT_EQ(array(relaxed, "sliding").size(), m);
  EXPECT_EQ(array(relaxed, "tangential_force").size(), m);
  // ... and its state.vtp the Figure 1 fields without the analysis ones.
  const std::string state = slurp(sample / "relaxed" / "state.vtp");
  for (const char* field : {"mobile", "total_force", "quarter_cut", "displacement_d", "contacts"})
    EXPECT_FALSE(array(state, field).empty()) << field;
  EXPECT_TRUE(array(state, "local_phi").empty());
}

TEST(CliRunParaView, MatplotlibFigure1IsDrawnFromTheSpheresFile) {
  const std::string python = std::system("/usr/bin/python3 -c 'import matplotlib' >/dev/null 2>&1") == 0 ? "/usr/bin/python3"
                             : std::system("python3 -c 'import matplotlib' >/dev/null 2>&1") == 0      ? "python3"
                                                                                                      : "";
  if (python.empty()) PACKRELAX_SKIP_OR_FAIL_ON_CI("no python3 with matplotlib");
  const fs::path out = scratch_dir("run_paraview_fig00");
  const std::string cmd = python + " '" + (source_dir() / "scripts/plot_figures.py").string() + "' --dpi 60 --spheres '" +
                          (run_output() / "analysis_relaxed" / "spheres.vtp").string() + "' -o '" + out.string() +
                          "' >/dev/null";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  for (const char* ext : {".png", ".pdf"}) {
    const fs::path f = out / (std::string("fig00_packing_cutaway") + ext);
    ASSERT_TRUE(fs::exists(f)) << f;
    EXPECT_GT(fs::file_size(f), 5000u) << f;
  }
  EXPECT_EQ(slurp(out / "fig00_packing_cutaway.pdf").substr(0, 5), "%PDF-");
}
