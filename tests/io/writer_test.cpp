// Writers: atomic output, CSV, JSON, VTK PolyData.
#include <gtest/gtest.h>

#include <fstream>
#include <regex>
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

}  // namespace
}  // namespace packrelax
