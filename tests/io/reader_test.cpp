// Text and LAMMPS-dump readers: every layout rule and every error path of io/reader.hpp.
#include "io/reader.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <sstream>

#include "io_test_util.hpp"

namespace packrelax {
namespace {

using io_test::expect_input_error;
using io_test::write_text;

class ReaderTest : public ::testing::Test {
 protected:
  std::filesystem::path dir = testing::scratch_dir(::testing::UnitTest::GetInstance()->current_test_info()->name());
  std::filesystem::path file(const std::string& content, const std::string& name = "p.txt") {
    return write_text(dir, name, content);
  }
};

TEST_F(ReaderTest, ThreeColumnsXYZ) {
  const auto p = read_packing(file("0 0 0\n1.5 0 0\n0 2 0\n"));
  ASSERT_EQ(p.size(), 3u);
  EXPECT_EQ(p.ids, (std::vector<std::int64_t>{1, 2, 3}));
  EXPECT_EQ(p.centres[2], Vec3(0, 2, 0));
  EXPECT_FALSE(p.has_radii());
  EXPECT_EQ(p.nominal_diameter, 0.0);
  EXPECT_EQ(p.source, (dir / "p.txt").string());
}

TEST_F(ReaderTest, FourColumnsIntegerFirstIsId) {
  const auto p = read_packing(file("27 0 0 0\n8 1 0 0\n"));
  EXPECT_EQ(p.ids, (std::vector<std::int64_t>{27, 8}));
  EXPECT_EQ(p.centres[1], Vec3(1, 0, 0));
}

TEST_F(ReaderTest, FiveColumnsIdXYZR) {
  const auto p = read_packing(file("1 0 0 0 0.5\n2 1 0 0 0.51\n"));
  ASSERT_TRUE(p.has_radii());
  EXPECT_DOUBLE_EQ(p.radii[1], 0.51);
}

TEST_F(ReaderTest, FourColumnsWithoutIdIsAmbiguous) {
  const auto f = file("1 0 0 0.5\n2.5 1 0 0.5\n");
  expect_input_error([&] { read_packing(f); }, {f.string() + ":2:", "not an integer", "--columns"});
}

TEST_F(ReaderTest, ExplicitColumnSpec) {
  const auto f = file("0 0 0 1.0\n1.5 0 0 1.2\n");
  ReadOptions o;
  o.columns = "x,y,z,d";
  const auto p = read_packing(f, o);
  EXPECT_DOUBLE_EQ(p.radii[1], 0.6);
  EXPECT_EQ(p.ids, (std::vector<std::int64_t>{1, 2}));
  o.columns = "x y z -";  // blanks also separate, '-' skips
  EXPECT_FALSE(read_packing(f, o).has_radii());
  o.columns = "id,x,y,z,r";
  expect_input_error([&] { read_packing(f, o); }, {f.string() + ":1:", "4 fields, expected 5"});
}

TEST_F(ReaderTest, BadColumnSpec) {
  const auto f = file("0 0 0\n");
  ReadOptions o;
  o.columns = "x,y,w";
  expect_input_error([&] { read_packing(f, o); }, {"--columns", "unknown column name 'w'"});
  o.columns = "x,y,z,r,d";
  expect_input_error([&] { read_packing(f, o); }, {"both a radius and a diameter"});
  o.columns = "x,x,y,z";
  expect_input_error([&] { read_packing(f, o); }, {"appears more than once"});
}

TEST_F(ReaderTest, SpecOverridesHeaderLine) {
  ReadOptions o;
  o.columns = "id,x,y,z,d";
  const auto p = read_packing(file("a,b,c,d,e\n5,0,0,0,2\n"), o);
  EXPECT_EQ(p.ids[0], 5);
  EXPECT_DOUBLE_EQ(p.radii[0], 1.0);
}

TEST_F(ReaderTest, NamedHeaderAnyOrderAndIgnoredColumns) {
  const auto p = read_packing(file("Radius, type, Z, X, Y, ID\n0.5, 1, 3, 1, 2, 10\n0.5, 1, 3, 2, 2, 11\n"));
  EXPECT_EQ(p.ids, (std::vector<std::int64_t>{10, 11}));
  EXPECT_EQ(p.centres[0], Vec3(1, 2, 3));
  EXPECT_DOUBLE_EQ(p.radii[0], 0.5);
}

TEST_F(ReaderTest, DiameterHeaderHalvesIntoRadii) {
  const auto p = read_packing(file("x y z diameter\n0 0 0 2\n3 0 0 2\n"));
  EXPECT_DOUBLE_EQ(p.radii[0], 1.0);
}

TEST_F(ReaderTest, HeaderWithoutCoordinatesIsAnError) {
  const auto f = file("# comment\nid,a,b,c\n1,0,0,0\n");
  expect_input_error([&] { read_packing(f); }, {f.string() + ":2:", "header", "no x column"});
}

TEST_F(ReaderTest, CommentsOfEveryKindAndBlankLines) {
  const auto p = read_packing(file("# hash\n% percent\n// slashes\n\n   \n1 0 0 0\n# middle\n2 1 0 0\r\n"));
  EXPECT_EQ(p.size(), 2u);
}

TEST_F(ReaderTest, CommentedColumnsHeader) {
  // The PackingGeneration form: remark after ';', d_file is a diameter.
  const auto p = read_packing(file("# converted from x\n# columns: x y z d_file ; true diameter = 1.0\n"
                                   "0 0 0 0.9\n1 0 0 0.9\n"));
  ASSERT_TRUE(p.has_radii());
  EXPECT_DOUBLE_EQ(p.radii[0], 0.45);
  // The Finney form: remark in parentheses.
  const auto q = read_packing(file("# columns: id x y z   (extracted verbatim)\n7 0 0 0\n9 1 0 0\n"));
  EXPECT_EQ(q.ids, (std::vector<std::int64_t>{7, 9}));
}

TEST_F(ReaderTest, CommentLineOfNamesIsAHeader) {
  const auto p = read_packing(file("# x y z r\n0 0 0 0.5\n1 0 0 0.5\n"));
  EXPECT_EQ(p.ids, (std::vector<std::int64_t>{1, 2}));
  EXPECT_TRUE(p.has_radii());
  // Prose in a comment is not a header: the 4-column rule applies.
  const auto q = read_packing(file("# some x y z values\n1 0 0 0\n2 1 0 0\n"));
  EXPECT_EQ(q.ids, (std::vector<std::int64_t>{1, 2}));
  EXPECT_FALSE(q.has_radii());
}

TEST_F(ReaderTest, CsvWithHeader) {
  const auto p = read_packing(file("id,x,y,z,r\n1,0,0,0,0.5\n2,1.0e0,+0,-0,5e-1\n", "p.csv"));
  EXPECT_EQ(p.centres[1], Vec3(1, 0, 0));
  EXPECT_DOUBLE_EQ(p.radii[1], 0.5);
}

TEST_F(ReaderTest, MissingFile) {
  expect_input_error([&] { read_packing(dir / "nope.txt"); }, {(dir / "nope.txt").string(), "no such file"});
  expect_input_error([&] { read_packing(dir); }, {"not a regular file"});
}

TEST_F(ReaderTest, EmptyFiles) {
  const auto empty = file("", "empty.txt");
  expect_input_error([&] { read_packing(empty); }, {empty.string(), "empty file"});
  const auto comments = file("# only\n# comments\n", "c.txt");
  expect_input_error([&] { read_packing(comments); }, {comments.string(), "empty file"});
  const auto header_only = file("x,y,z\n", "h.txt");
  expect_input_error([&] { read_packing(header_only); }, {header_only.string(), "no spheres"});
}

TEST_F(ReaderTest, ShortAndLongLines) {
  const auto f = file("1 0 0 0\n2 1 0\n");
  expect_input_error([&] { read_packing(f); }, {f.string() + ":2:", "3 fields, expected 4"});
  const auto g = file("x y z\n0 0 0\n1 0 0 7\n", "g.txt");
  expect_input_error([&] { read_packing(g); }, {g.string() + ":3:", "4 fields, expected 3"});
  const auto h = file("0 0\n", "h.txt");
  expect_input_error([&] { read_packing(h); }, {h.string() + ":1:", "2 fields and no header"});
}

TEST_F(ReaderTest, NonNumericAndEmptyFields) {
  const auto f = file("1 0 0 0\n2 1 0x 0\n");
  expect_input_error([&] { read_packing(f); }, {f.string() + ":2:", "field 3 (y)", "'0x' is not a number"});
  const auto g = file("id,x,y,z\n1,0,,0\n", "g.txt");
  expect_input_error([&] { read_packing(g); }, {g.string() + ":2:", "field 3 (y) is empty"});
  const auto h = file("id x y z\n1.5 0 0 0\n", "h.txt");
  expect_input_error([&] { read_packing(h); }, {h.string() + ":2:", "'1.5' is not an integer"});
}

TEST_F(ReaderTest, NonFiniteValues) {
  for (const char* bad : {"nan", "inf", "-inf", "NaN"}) {
    const auto f = file(std::string("1 0 0 0\n2 1 ") + bad + " 0\n");
    expect_input_error([&] { read_packing(f); }, {f.string() + ":2:", "not finite"});
  }
}

TEST_F(ReaderTest, NonPositiveRadius) {
  const auto f = file("1 0 0 0 0.5\n2 1 0 0 0\n");
  expect_input_error([&] { read_packing(f); }, {f.string() + ":2:", "must be > 0"});
  const auto g = file("x y z d\n0 0 0 -1\n", "g.txt");
  expect_input_error([&] { read_packing(g); }, {g.string() + ":2:", "(d)", "must be > 0"});
}

TEST_F(ReaderTest, DuplicateIds) {
  const auto f = file("# header comment\n3 0 0 0\n4 1 0 0\n3 2 0 0\n");
  expect_input_error([&] { read_packing(f); }, {f.string() + ":4:", "duplicate id 3", "first at line 2"});
}

TEST_F(ReaderTest, CoincidentCentres) {
  const auto f = file("1 0 0 0\n2 1 0 0\n3 2 0 0\n4 1.0000000000001 0 0\n");
  expect_input_error([&] { read_packing(f); }, {f.string() + ":4:", "coincides with the one at line 2"});
  // Close but distinct (1e-6 d apart) is fine.
  EXPECT_EQ(read_packing(file("1 0 0 0\n2 1e-6 0 0\n3 5 5 5\n", "ok.txt")).size(), 3u);
}

TEST_F(ReaderTest, CoincidenceSearchIsFastForManySpheres) {
  // 150 000 random spheres (an O(n^2) search would take minutes), then one duplicate at the end.
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> u(0, 50);
  std::ostringstream s;
  for (int k = 0; k < 150000; ++k) s << u(rng) << ' ' << u(rng) << ' ' << u(rng) << '\n';
  const auto ok = file(s.str(), "many.txt");
  EXPECT_EQ(read_packing(ok).size(), 150000u);
  s << "1 1 1\n1 1 1\n";
  const auto bad = file(s.str(), "many_bad.txt");
  expect_input_error([&] { read_packing(bad); }, {bad.string() + ":150002:", "line 150001"});
  std::filesystem::remove(ok);
  std::filesystem::remove(bad);
}

TEST_F(ReaderTest, MinimumSphereCount) {
  const auto f = file("0 0 0\n1 0 0\n");
  ReadOptions o;
  o.min_spheres = 3;
  expect_input_error([&] { read_packing(f, o); }, {f.string() + ":", "2 spheres, fewer than the 3 required"});
  o.min_spheres = 0;
  expect_input_error([&] { read_packing(f, o); }, {"min_spheres"});
}

TEST_F(ReaderTest, FormatNames) {
  EXPECT_EQ(parse_file_format("auto"), FileFormat::Auto);
  EXPECT_EQ(parse_file_format("text"), FileFormat::Text);
  EXPECT_EQ(parse_file_format("dump"), FileFormat::LammpsDump);
  expect_input_error([] { parse_file_format("xyz"); }, {"xyz", "auto, text, dump"});
}

// ---- LAMMPS / LIGGGHTS dumps -----------------------------------------------------------------

std::string dump_frame(long step, const std::string& atoms_header, const std::vector<std::string>& rows,
                       const std::string& bounds = "ITEM: BOX BOUNDS ff ff ff\n0 10\n0 10\n0 20\n") {
  std::string s = "ITEM: TIMESTEP\n" + std::to_string(step) + "\nITEM: NUMBER OF ATOMS\n" +
                  std::to_string(rows.size()) + "\n" + bounds + "ITEM: ATOMS " + atoms_header + "\n";
  for (const auto& r : rows) s += r + "\n";
  return s;
}

TEST_F(ReaderTest, DumpLastFrameByDefaultAndChosenFrame) {
  const auto f = file(dump_frame(0, "id type x y z radius vx", {"1 1 0 0 0 0.5 0", "2 1 1 0 0 0.5 0"}) +
                          dump_frame(1000, "id type x y z radius vx", {"1 1 0 0 -0.1 0.5 0", "2 1 1 0 -0.2 0.5 0"}),
                      "run.dump");
  EXPECT_EQ(detect_format(f), FileFormat::LammpsDump);
  const auto last = read_packing(f);
  EXPECT_EQ(last.centres[1], Vec3(1, 0, -0.2));
  ReadOptions o;
  o.frame = 0;
  EXPECT_EQ(read_packing(f, o).centres[1], Vec3(1, 0, 0));
  o.frame = -2;
  EXPECT_EQ(read_packing(f, o).centres[1], Vec3(1, 0, 0));
  o.frame = 2;
  expect_input_error([&] { read_packing(f, o); }, {f.string(), "frame 2 requested", "2 frame(s)"});
  o.frame = -3;
  expect_input_error([&] { read_packing(f, o); }, {"frame -3 requested"});
}

TEST_F(ReaderTest, DumpColumnsInAnyOrderWithExtraSections) {
  const std::string s = "ITEM: TIMESTEP\n5\nITEM: TIME\n0.001\nITEM: NUMBER OF ATOMS\n2\n"
                        "ITEM: BOX BOUNDS pp pp pp\n0 1\n0 1\n0 1\nITEM: ATOMS radius z y x type id\n"
                        "0.25 3 2 1 1 17\n0.25 3 2 2 1 4\n";
  const auto p = read_packing(file(s, "a.dump"));
  EXPECT_EQ(p.ids, (std::vector<std::int64_t>{17, 4}));
  EXPECT_EQ(p.centres[0], Vec3(1, 2, 3));
  EXPECT_DOUBLE_EQ(p.radii[1], 0.25);
}

TEST_F(ReaderTest, DumpScaledCoordinatesAndDiameter) {
  const auto p = read_packing(file(dump_frame(0, "id xs ys zs diameter", {"1 0.5 0.5 0.5 1", "2 0 0 0.25 1"}), "s.dump"));
  EXPECT_EQ(p.centres[0], Vec3(5, 5, 10));
  EXPECT_EQ(p.centres[1], Vec3(0, 0, 5));
  EXPECT_DOUBLE_EQ(p.radii[0], 0.5);
  const auto tri = file(dump_frame(0, "id xs ys zs", {"1 0.5 0.5 0.5"},
                                   "ITEM: BOX BOUNDS xy xz yz pp pp pp\n0 10 0\n0 10 0\n0 10 0\n"),
                        "tri.dump");
  expect_input_error([&] { read_packing(tri); }, {tri.string() + ":9:", "triclinic"});
}

TEST_F(ReaderTest, DumpErrors) {
  std::string two = dump_frame(0, "id x y z", {"1 0 0 0", "2 1 0 0"});
  const auto truncated = file(two.substr(0, two.size() - std::string("2 1 0 0\n").size()), "t.dump");
  expect_input_error([&] { read_packing(truncated); }, {truncated.string() + ":", "ends after 1 of 2 atoms"});
  const auto no_x = file(dump_frame(0, "id y z", {"1 0 0"}), "nox.dump");
  expect_input_error([&] { read_packing(no_x); }, {no_x.string() + ":9:", "no x"});
  const auto bad = file(dump_frame(0, "id x y z radius", {"1 0 0 0 0.5", "2 1 0 nan 0.5"}), "bad.dump");
  expect_input_error([&] { read_packing(bad); }, {bad.string() + ":11:", "field 4 (z)", "not finite"});
  const auto dup = file(dump_frame(0, "id x y z", {"1 0 0 0", "1 1 0 0"}), "dup.dump");
  expect_input_error([&] { read_packing(dup); }, {dup.string() + ":11:", "duplicate id 1"});
  const auto short_line = file(dump_frame(0, "id x y z", {"1 0 0 0", "2 1 0"}), "short.dump");
  expect_input_error([&] { read_packing(short_line); }, {short_line.string() + ":11:", "3 fields"});
  ReadOptions o;
  o.columns = "x,y,z";
  expect_input_error([&] { read_packing(dup, o); }, {"--columns applies to text files only"});
}

}  // namespace
}  // namespace packrelax
