// Writers: atomic output, CSV, JSON, VTK PolyData.
#include <gtest/gtest.h>

#include <fstream>
#include <cmath>
#include <regex>
#include <set>
#include <sstream>
#include <stdexcept>

#include "io/atomic_file.hpp"
#include "io/csv.hpp"
#include "io/json_io.hpp"
#include "io/packing_writer.hpp"
#include "io/reader.hpp"
#include "io/vtk.hpp"
#include "io_test_util.hpp"

namespace packrelax {
namespace {

using io_test::expect_input_error;

std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

std::vector<std::string> entries(const std::filesystem::path& dir) {
  std::vector<std::string> names;
  for (const auto& e : std::filesystem::directory_iterator(dir)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

TEST(AtomicFile, WritesAndReplaces) {
  const auto dir = testing::scratch_dir("atomic_ok");
  const auto f = dir / "out.txt";
  write_file_atomically(f, [](std::ostream& o) { o << "first\n"; });
  write_file_atomically(f, [](std::ostream& o) { o << "second\n"; });
  EXPECT_EQ(slurp(f), "second\n");
  EXPECT_EQ(entries(dir), std::vector<std::string>{"out.txt"});
}

TEST(AtomicFile, ThrowingWriterLeavesOldFileAndNoTemporary) {
  const auto dir = testing::scratch_dir("atomic_throw");
  const auto f = dir / "out.csv";
  write_file_atomically(f, [](std::ostream& o) { o << "good\n"; });
  EXPECT_THROW(write_file_atomically(f,
                                     [](std::ostream& o) {
                                       for (int k = 0; k < 100000; ++k) o << "half-written line " << k << '\n';
                                       throw std::runtime_error("boom");
                                     }),
               std::runtime_error);
  EXPECT_EQ(slurp(f), "good\n");
  EXPECT_EQ(entries(dir), std::vector<std::string>{"out.csv"});
  // The same through a CSV writer whose row is short (a logic error): still nothing replaced.
  EXPECT_THROW(write_file_atomically(f,
                                     [](std::ostream& o) {
                                       CsvWriter csv(o, {"a", "b"});
                                       csv << 1.0;
                                       csv.end_row();
                                     }),
               std::logic_error);
  EXPECT_EQ(slurp(f), "good\n");
  EXPECT_EQ(entries(dir), std::vector<std::string>{"out.csv"});
}

TEST(AtomicFile, ThrowingWriterWithoutPreviousFileLeavesNothing) {
  const auto dir = testing::scratch_dir("atomic_new");
  EXPECT_THROW(write_file_atomically(dir / "new.txt", [](std::ostream&) { throw std::runtime_error("x"); }),
               std::runtime_error);
  EXPECT_TRUE(entries(dir).empty());
}

TEST(AtomicFile, MissingDirectoryIsAnInputError) {
  const auto dir = testing::scratch_dir("atomic_nodir");
  expect_input_error([&] { write_file_atomically(dir / "no" / "f.txt", [](std::ostream& o) { o << 1; }); },
                     {(dir / "no" / "f.txt").string(), "cannot write"});
}

TEST(Csv, WriteAndReadBackAtFullPrecision) {
  const auto dir = testing::scratch_dir("csv");
  const double third = 1.0 / 3.0, tiny = 4.9406564584124654e-320, big = -1.7976931348623157e308;
  write_file_atomically(dir / "t.csv", [&](std::ostream& o) {
    CsvWriter csv(o, {"name", "a", "n", "flag"});
    csv << "plain" << third << std::int64_t{-42} << true;
    csv.end_row();
    csv << "with, comma" << tiny << 7 << false;
    csv.end_row();
    csv << "x" << big << std::size_t{9007199254740993ULL} << false;
    csv.end_row();
  });
  EXPECT_NE(slurp(dir / "t.csv").find("\"with, comma\""), std::string::npos);
  // A numeric reader of the columns that are numbers.
  write_file_atomically(dir / "n.csv", [&](std::ostream& o) {
    CsvWriter csv(o, {"a", "n", "flag"});
    for (double v : {third, tiny, big}) {
      csv << v << std::int64_t{9007199254740993LL} << true;
      csv.end_row();
    }
  });
  CsvReader r(dir / "n.csv");
  EXPECT_EQ(r.columns(), (std::vector<std::string>{"a", "n", "flag"}));
  std::vector<double> back;
  while (r.next()) {
    back.push_back(r.number(r.require("a")));
    EXPECT_EQ(r.integer(1), 9007199254740993LL);  // beyond 2^53: integers are not routed through double
    EXPECT_TRUE(r.flag(2));
  }
  EXPECT_EQ(back, (std::vector<double>{third, tiny, big}));  // bit-exact
  expect_input_error([&] { r.require("zzz"); }, {(dir / "n.csv").string(), "missing column 'zzz'"});
}

TEST(Csv, ReaderErrorsNameFileLineAndColumn) {
  const auto dir = testing::scratch_dir("csv_err");
  const auto f = io_test::write_text(dir, "e.csv", "a,b\n1,2\n3\n");
  CsvReader r(f);
  ASSERT_TRUE(r.next());
  expect_input_error([&] { r.next(); }, {f.string() + ":3:", "1 fields, the header has 2"});
  const auto g = io_test::write_text(dir, "g.csv", "a,b\n1,x\n");
  CsvReader s(g);
  ASSERT_TRUE(s.next());
  expect_input_error([&] { s.number(1); }, {g.string() + ":2:", "column 'b'", "'x' is not a number"});
  expect_input_error([&] { s.flag(1); }, {g.string() + ":2:", "'x' is not 0 or 1"});
  EXPECT_TRUE(s.flag(0));
}

TEST(Json, WriteReadRoundTrip) {
  const auto dir = testing::scratch_dir("json");
  nlohmann::json j = {{"route", "explicit"}, {"x", 1.0 / 3.0}, {"list", {1, 2, 3}}};
  write_json(dir / "s.json", j);
  EXPECT_EQ(read_json(dir / "s.json"), j);
  const auto bad = io_test::write_text(dir, "bad.json", "{\"a\": 1,\n}");
  expect_input_error([&] { read_json(bad); }, {bad.string(), "invalid JSON", "line 2"});
  expect_input_error([&] { read_json(dir / "none.json"); }, {"no such file"});
}

TEST(PackingCsv, RoundTripThroughTheReader) {
  const auto dir = testing::scratch_dir("packing_csv");
  Packing p;
  p.ids = {5, 3, 9};
  p.centres = {Vec3(0.1, 0.2, 0.3), Vec3(1.0 / 3.0, -2e-3, 7), Vec3(-1, 2, 1e-17)};
  p.radii = {0.5, 0.51, 0.49};
  p.mobility = {Mobility::Fixed, Mobility::Mobile, Mobility::Fixed};
  write_packing_csv(dir / "p.csv", p);
  const Packing q = read_packing(dir / "p.csv");
  EXPECT_EQ(q.ids, p.ids);
  EXPECT_EQ(q.centres, p.centres);
  EXPECT_EQ(q.radii, p.radii);
}

// ---- VTK --------------------------------------------------------------------------------------

// A small well-formedness check: every tag closed in order, one root, attribute quotes balanced.
// Returns the root tag name, or "" when malformed.
std::string check_xml(const std::string& xml) {
  std::vector<std::string> stack;
  std::string root;
  std::size_t pos = 0;
  const std::regex tag(R"(^<(/?)([A-Za-z_][\w.-]*)((?:\s+[\w.-]+="[^"<>]*")*)\s*(/?)>)");
  while ((pos = xml.find('<', pos)) != std::string::npos) {
    if (xml.compare(pos, 5, "<?xml") == 0) {
      pos = xml.find("?>", pos);
      if (pos == std::string::npos) return "";
      continue;
    }
    std::smatch m;
    const std::string rest = xml.substr(pos, std::min<std::size_t>(400, xml.size() - pos));
    if (!std::regex_search(rest, m, tag)) return "";
    const std::string name = m[2];
    if (m[1] == "/") {
      if (stack.empty() || stack.back() != name) return "";
      stack.pop_back();
    } else if (m[4] != "/") {
      if (stack.empty() && !root.empty()) return "";  // a second root
      if (stack.empty()) root = name;
      stack.push_back(name);
    }
    pos += static_cast<std::size_t>(m.length(0));
  }
  return stack.empty() ? root : "";
}

// The whitespace-separated values of the DataArray named `name`.
std::vector<std::string> array_values(const std::string& xml, const std::string& name) {
  const auto open = xml.find("Name=\"" + name + "\"");
  if (open == std::string::npos) return {};
  const auto start = xml.find('>', open) + 1;
  const auto end = xml.find("</DataArray>", start);
  std::istringstream in(xml.substr(start, end - start));
  std::vector<std::string> v;
  for (std::string t; in >> t;) v.push_back(t);
  return v;
}

TEST(Vtp, SpheresWithFields) {
  const auto dir = testing::scratch_dir("vtp_points");
  const std::vector<Vec3> c{Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1.0 / 3.0, 0)};
  write_points_vtp(dir / "s.vtp", c, {0.5, 0.5, 0.25}, {Mobility::Mobile, Mobility::Fixed, Mobility::Mobile},
                   {{"pressure<&>", std::vector<double>{1, 2, 3}},
                    {"force", std::vector<Vec3>{Vec3(1, 2, 3), Vec3::Zero(), Vec3(0, 0, -1)}},
                    {"contacts", std::vector<std::int64_t>{4, 5, 6}}});
  const std::string xml = slurp(dir / "s.vtp");
  EXPECT_EQ(check_xml(xml), "VTKFile");
  EXPECT_NE(xml.find("type=\"PolyData\""), std::string::npos);
  EXPECT_NE(xml.find("NumberOfPoints=\"3\""), std::string::npos);
  EXPECT_NE(xml.find("NumberOfVerts=\"3\""), std::string::npos);
  EXPECT_EQ(array_values(xml, "Points").size(), 9u);
  EXPECT_EQ(array_values(xml, "Points")[7], format_double(1.0 / 3.0));
  EXPECT_EQ(array_values(xml, "radius"), (std::vector<std::string>{"0.5", "0.5", "0.25"}));
  EXPECT_EQ(array_values(xml, "fixed"), (std::vector<std::string>{"0", "1", "0"}));
  EXPECT_EQ(array_values(xml, "pressure&lt;&amp;&gt;").size(), 3u);
  EXPECT_EQ(array_values(xml, "force").size(), 9u);
  EXPECT_EQ(array_values(xml, "contacts").size(), 3u);
  EXPECT_EQ(array_values(xml, "offsets"), (std::vector<std::string>{"1", "2", "3"}));
}

TEST(Vtp, ManyPointsWrapLines) {
  const auto dir = testing::scratch_dir("vtp_many");
  std::vector<Vec3> c;
  for (int k = 0; k < 1000; ++k) c.emplace_back(k, 0, 0);
  Packing p;
  p.centres = c;
  p.ids.resize(c.size(), 0);
  for (std::size_t k = 0; k < c.size(); ++k) p.ids[k] = static_cast<std::int64_t>(k + 1);
  p.nominal_diameter = 1.0;
  write_packing_vtp(dir / "p.vtp", p);
  const std::string xml = slurp(dir / "p.vtp");
  EXPECT_EQ(check_xml(xml), "VTKFile");
  EXPECT_EQ(array_values(xml, "Points").size(), 3000u);
  EXPECT_EQ(array_values(xml, "radius").size(), 1000u);  // nominal d/2 when no measured radii
  EXPECT_EQ(array_values(xml, "id").back(), "1000");
  EXPECT_EQ(xml.find("Name=\"fixed\""), std::string::npos);  // mobility not selected
}

TEST(Vtp, ContactNetwork) {
  const auto dir = testing::scratch_dir("vtp_lines");
  const std::vector<Vec3> c{Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0)};
  write_lines_vtp(dir / "c.vtp", c, {{0, 1}, {1, 2}},
                  {{"fn", std::vector<double>{1.5, 2.5}}, {"sliding", std::vector<std::int64_t>{0, 1}}},
                  {{"radius", std::vector<double>{0.5, 0.5, 0.5}}});
  const std::string xml = slurp(dir / "c.vtp");
  EXPECT_EQ(check_xml(xml), "VTKFile");
  EXPECT_NE(xml.find("NumberOfLines=\"2\""), std::string::npos);
  EXPECT_NE(xml.find("<CellData>"), std::string::npos);
  EXPECT_EQ(array_values(xml, "connectivity"), (std::vector<std::string>{"0", "1", "1", "2"}));
  EXPECT_EQ(array_values(xml, "offsets"), (std::vector<std::string>{"2", "4"}));
  EXPECT_EQ(array_values(xml, "fn").size(), 2u);
}

TEST(Vtp, CallerErrorsLeaveNoFile) {
  const auto dir = testing::scratch_dir("vtp_bad");
  const std::vector<Vec3> c{Vec3(0, 0, 0), Vec3(1, 0, 0)};
  EXPECT_THROW(write_points_vtp(dir / "a.vtp", c, {0.5}, {}), std::invalid_argument);
  EXPECT_THROW(write_points_vtp(dir / "a.vtp", c, {}, {}, {{"radius", std::vector<double>{1, 2}}, {"radius", std::vector<double>{1, 2}}}),
               std::invalid_argument);
  EXPECT_THROW(write_lines_vtp(dir / "b.vtp", c, {{0, 2}}), std::invalid_argument);
  EXPECT_THROW(write_lines_vtp(dir / "b.vtp", c, {{0, 1}}, {{"fn", std::vector<double>{}}}), std::invalid_argument);
  EXPECT_TRUE(entries(dir).empty());
}

TEST(Vtp, FieldDataStatesItsTuples) {
  const auto dir = testing::scratch_dir("vtp_field_data");
  write_points_vtp(dir / "f.vtp", {Vec3(0, 0, 0)}, {0.5}, {}, {},
                   {{"diameter_m", std::vector<double>{0.003}}, {"centre", std::vector<Vec3>{Vec3(1, 2, 3)}}});
  const std::string xml = slurp(dir / "f.vtp");
  EXPECT_EQ(check_xml(xml), "VTKFile");
  // <FieldData> belongs to the data set (inside PolyData, before the Piece).
  const auto fd = xml.find("<FieldData>");
  ASSERT_NE(fd, std::string::npos);
  EXPECT_LT(xml.find("<PolyData>"), fd);
  EXPECT_LT(fd, xml.find("<Piece"));
  EXPECT_NE(xml.find("Name=\"diameter_m\" NumberOfTuples=\"1\""), std::string::npos) << xml;
  EXPECT_NE(xml.find("Name=\"centre\" NumberOfComponents=\"3\" NumberOfTuples=\"1\""), std::string::npos);
  EXPECT_EQ(array_values(xml, "centre"), (std::vector<std::string>{"1", "2", "3"}));
  EXPECT_THROW(write_points_vtp(dir / "g.vtp", {Vec3::Zero()}, {}, {}, {}, {{"e", std::vector<double>{}}}),
               std::invalid_argument);
  EXPECT_FALSE(std::filesystem::exists(dir / "g.vtp"));
}

// Four spheres (two fixed), three contacts; centres about (0, 0): one sphere in the quarter x, y > 0.
StaticState figure1_state() {
  StaticState st;
  st.ids = {10, 11, 12, 13};
  st.positions = {Vec3(1, 1, 0), Vec3(-1, 1, 0), Vec3(-1, -1, 0), Vec3(1, -1, 2)};
  st.initial_positions = {Vec3(1, 1, 0), Vec3(-1, 1.5, 0), Vec3(-1, -1, 0), Vec3(1, -1, 0)};
  st.radii.assign(4, 0.5);
  st.mobility = {Mobility::Mobile, Mobility::Mobile, Mobility::Fixed, Mobility::Fixed};
  st.diameter = 0.5;  // lengths in d are twice those in m
  st.has_forces = true;
  ContactRecord a;
  a.i = 0, a.j = 1, a.normal_force = 3, a.tangential_force = Vec3(0, 4, 0), a.sliding = true;  // |F_c| = 5
  ContactRecord b;
  b.i = 1, b.j = 2, b.normal_force = 2, b.overlap = 0.01, b.normal = Vec3(0, 1, 0), b.with_fixed = true;
  ContactRecord c;
  c.i = 0, c.j = 3, c.normal_force = 1, c.tangential_force = Vec3(0, 0, 1), c.with_fixed = true;
  st.contacts = {a, b, c};
  st.net_force.assign(4, Vec3::Zero());
  st.net_torque.assign(4, Vec3::Zero());
  return st;
}

TEST(Vtp, StateSpheresCarryTheFigure1Fields) {
  const auto dir = testing::scratch_dir("vtp_state_spheres");
  const StaticState st = figure1_state();
  write_state_spheres_vtp(dir / "s.vtp", st, Vec3::Zero(), {{"extra", std::vector<double>{1, 2, 3, 4}}});
  const std::string xml = slurp(dir / "s.vtp");
  EXPECT_EQ(check_xml(xml), "VTKFile");
  EXPECT_EQ(array_values(xml, "id"), (std::vector<std::string>{"10", "11", "12", "13"}));
  EXPECT_EQ(array_values(xml, "mobile"), (std::vector<std::string>{"1", "1", "0", "0"}));
  EXPECT_EQ(array_values(xml, "fixed"), (std::vector<std::string>{"0", "0", "1", "1"}));
  EXPECT_EQ(array_values(xml, "contacts"), (std::vector<std::string>{"2", "2", "1", "1"}));
  EXPECT_EQ(array_values(xml, "quarter_cut"), (std::vector<std::string>{"1", "0", "0", "0"}));
  // Σ|F_c| per sphere: 0 → 5 + √2, 1 → 5 + 2, 2 → 2, 3 → √2; Σ F_n: 4, 5, 2, 1.
  EXPECT_EQ(array_values(xml, "total_force"),
            (std::vector<std::string>{format_double(5 + std::sqrt(2.0)), "7", "2", format_double(std::sqrt(2.0))}));
  EXPECT_EQ(array_values(xml, "total_normal_force"), (std::vector<std::string>{"4", "5", "2", "1"}));
  // |x − x0| / d: 0, 0.5/0.5, 0, 2/0.5.
  EXPECT_EQ(array_values(xml, "displacement_d"), (std::vector<std::string>{"0", "1", "0", "4"}));
  EXPECT_EQ(array_values(xml, "displacement_vector_d").size(), 12u);
  EXPECT_EQ(array_values(xml, "net_force").size(), 12u);
  EXPECT_EQ(array_values(xml, "extra").size(), 4u);
  EXPECT_EQ(array_values(xml, "diameter_m"), (std::vector<std::string>{"0.5"}));
  EXPECT_EQ(array_values(xml, "quarter_cut_centre"), (std::vector<std::string>{"0", "0", "0"}));
  // The cut follows the centre it is given.
  write_state_spheres_vtp(dir / "t.vtp", st, Vec3(-2, -2, 0));
  EXPECT_EQ(array_values(slurp(dir / "t.vtp"), "quarter_cut"), (std::vector<std::string>{"1", "1", "1", "1"}));
  // A repeated standard name is a caller's bug, and nothing is written.
  EXPECT_THROW(write_state_spheres_vtp(dir / "u.vtp", st, Vec3::Zero(), {{"mobile", std::vector<double>(4, 0.0)}}),
               std::invalid_argument);
  EXPECT_FALSE(std::filesystem::exists(dir / "u.vtp"));
}

TEST(Vtp, RawStateHasNoForceFieldsAndTheDefaultCutIsTheBoxMiddle) {
  StaticState st = figure1_state();
  st.has_forces = false;
  st.contacts.clear();
  st.net_force.clear();
  st.net_torque.clear();
  std::set<std::string> names;
  for (const auto& f : state_sphere_fields(st, Vec3::Zero())) names.insert(f.name);
  EXPECT_TRUE(names.count("mobile") && names.count("quarter_cut") && names.count("contacts"));
  EXPECT_FALSE(names.count("total_force") || names.count("net_force"));
  EXPECT_TRUE(default_cut_centre(st.positions).isApprox(Vec3(0, 0, 1)));
  EXPECT_TRUE(default_cut_centre({}).isZero());
}

TEST(Vtp, StateContactsCarryForcesSlidingAndTheCut) {
  const auto dir = testing::scratch_dir("vtp_state_contacts");
  const StaticState st = figure1_state();
  write_state_contacts_vtp(dir / "c.vtp", st, Vec3::Zero());
  const std::string xml = slurp(dir / "c.vtp");
  EXPECT_EQ(check_xml(xml), "VTKFile");
  EXPECT_NE(xml.find("NumberOfLines=\"3\""), std::string::npos);
  EXPECT_EQ(array_values(xml, "connectivity"), (std::vector<std::string>{"0", "1", "1", "2", "0", "3"}));
  EXPECT_EQ(array_values(xml, "normal_force"), (std::vector<std::string>{"3", "2", "1"}));
  EXPECT_EQ(array_values(xml, "tangential_force"), (std::vector<std::string>{"4", "0", "1"}));
  EXPECT_EQ(array_values(xml, "tangential_force_vector").size(), 9u);
  EXPECT_EQ(array_values(xml, "force"), (std::vector<std::string>{"5", "2", format_double(std::sqrt(2.0))}));
  EXPECT_EQ(array_values(xml, "sliding"), (std::vector<std::string>{"1", "0", "0"}));
  EXPECT_EQ(array_values(xml, "with_fixed"), (std::vector<std::string>{"0", "1", "1"}));
  EXPECT_EQ(array_values(xml, "overlap_d"), (std::vector<std::string>{"0", "0.02", "0"}));
  // Midpoints (0, 1), (-1, 0), (1, 0): none strictly inside x, y > 0; about (-0.5, -0.5) the first and last.
  EXPECT_EQ(array_values(xml, "quarter_cut"), (std::vector<std::string>{"0", "0", "0"}));
  write_state_contacts_vtp(dir / "d.vtp", st, Vec3(-0.5, -0.5, 0));
  EXPECT_EQ(array_values(slurp(dir / "d.vtp"), "quarter_cut"), (std::vector<std::string>{"1", "0", "1"}));
  // A contact index outside the state is a caller's bug.
  StaticState bad = st;
  bad.contacts[1].j = 9;
  EXPECT_THROW(write_state_contacts_vtp(dir / "e.vtp", bad, Vec3::Zero()), std::invalid_argument);
  EXPECT_FALSE(std::filesystem::exists(dir / "e.vtp"));
}

TEST(Pvd, CollectionNamesExistingFilesByRelativePaths) {
  const auto dir = testing::scratch_dir("pvd_ok");
  std::filesystem::create_directories(dir / "a b");
  write_points_vtp(dir / "a b" / "s&.vtp", {Vec3::Zero()}, {0.5}, {});
  write_lines_vtp(dir / "c.vtp", {Vec3::Zero(), Vec3(1, 0, 0)}, {{0, 1}});
  write_pvd(dir / "x.pvd", {{std::filesystem::path("a b") / "s&.vtp", "spheres", 0, 0.0}, {"c.vtp", "contacts", 1, 0.0}});
  const std::string xml = slurp(dir / "x.pvd");
  EXPECT_EQ(check_xml(xml), "VTKFile");
  EXPECT_NE(xml.find("type=\"Collection\""), std::string::npos);
  EXPECT_NE(xml.find("part=\"0\" name=\"spheres\" file=\"a b/s&amp;.vtp\""), std::string::npos) << xml;
  EXPECT_NE(xml.find("part=\"1\" name=\"contacts\" file=\"c.vtp\""), std::string::npos) << xml;
  EXPECT_EQ(entries(dir), (std::vector<std::string>{"a b", "c.vtp", "x.pvd"}));
}

TEST(Pvd, AbsoluteMissingOrNoFilesAreCallerErrors) {
  const auto dir = testing::scratch_dir("pvd_bad");
  write_lines_vtp(dir / "c.vtp", {Vec3::Zero(), Vec3(1, 0, 0)}, {{0, 1}});
  EXPECT_THROW(write_pvd(dir / "x.pvd", {}), std::invalid_argument);
  EXPECT_THROW(write_pvd(dir / "x.pvd", {{dir / "c.vtp", "contacts"}}), std::invalid_argument);
  EXPECT_THROW(write_pvd(dir / "x.pvd", {{"c.vtp", "contacts"}, {"missing.vtp", "spheres"}}), std::invalid_argument);
  EXPECT_THROW(write_pvd(dir / "x.pvd", {{"", "empty"}}), std::invalid_argument);
  EXPECT_EQ(entries(dir), std::vector<std::string>{"c.vtp"});
}

}  // namespace
}  // namespace packrelax
