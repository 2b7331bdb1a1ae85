// Readers on hostile or damaged input: byte-order marks, old line endings, huge tokens and lines,
// absurd coordinates and stray spheres far from the packing.
#include <gtest/gtest.h>

#include <functional>
#include <sstream>

#include "io/csv.hpp"
#include "io/reader.hpp"
#include "io_test_util.hpp"

namespace packrelax {
namespace {

using io_test::expect_input_error;
using io_test::write_text;

class ReaderRobustness : public ::testing::Test {
 protected:
  std::filesystem::path dir = testing::scratch_dir(::testing::UnitTest::GetInstance()->current_test_info()->name());
  std::filesystem::path file(const std::string& content, const std::string& name = "p.txt") {
    return write_text(dir, name, content);
  }
};

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  ADD_FAILURE() << "no InputError thrown";
  return {};
}

// n spheres on a cubic lattice of spacing 1 (ids 1..n, line k+2 after the header), one line
// replaced by `replaced_row` when it is not empty.
std::string lattice_csv(int side, int replace_index = -1, const std::string& replaced_row = {}) {
  std::ostringstream s;
  s << "id,x,y,z\n";
  int k = 0;
  for (int i = 0; i < side; ++i)
    for (int j = 0; j < side; ++j)
      for (int l = 0; l < side; ++l, ++k) {
        if (k == replace_index) s << replaced_row << "\n";
        else s << k + 1 << "," << i << "," << j << "," << l << "\n";
      }
  return s.str();
}

TEST_F(ReaderRobustness, Utf8ByteOrderMarkIsSkipped) {
  std::vector<std::string> warnings;
  const auto p = read_packing(file("\xEF\xBB\xBFid,x,y,z,r\n27,0,0,0,0.5\n8,1,0,0,0.5\n", "bom.csv"), {}, &warnings);
  EXPECT_EQ(p.ids, (std::vector<std::int64_t>{27, 8}));
  EXPECT_TRUE(warnings.empty()) << warnings.front();
  // Before a commented header too, and in the run-directory CSV reader.
  const auto q = read_packing(file("\xEF\xBB\xBF# columns: id x y z\n4 0 0 0\n9 1 0 0\n", "bom.txt"));
  EXPECT_EQ(q.ids, (std::vector<std::int64_t>{4, 9}));
  CsvReader csv(file("\xEF\xBB\xBFi,value\n0,1.5\n", "table.csv"));
  EXPECT_EQ(csv.columns().front(), "i");
}

TEST_F(ReaderRobustness, Utf16IsNamed) {
  const auto f = file(std::string("\xFF\xFEi\0d\0", 6), "utf16.csv");
  expect_input_error([&] { read_packing(f); }, {f.string() + ":1:", "UTF-16"});
}

TEST_F(ReaderRobustness, UnknownHeaderColumnsAreNamedInAWarning) {
  std::vector<std::string> warnings;
  const auto f = file("id,x,y,z,r,colour,phase\n1,0,0,0,0.5,red,2\n2,1,0,0,0.5,blue,2\n", "extra.csv");
  const auto p = read_packing(f, {}, &warnings);
  EXPECT_EQ(p.ids, (std::vector<std::int64_t>{1, 2}));
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find(f.string() + ":1:"), std::string::npos) << warnings[0];
  EXPECT_NE(warnings[0].find("'colour', 'phase'"), std::string::npos) << warnings[0];
  EXPECT_NE(warnings[0].find("ignored"), std::string::npos) << warnings[0];
  // A "# columns:" header with an unknown name warns too; known names only do not.
  warnings.clear();
  read_packing(file("# columns: x y z grey\n0 0 0 1\n1 0 0 2\n", "c.txt"), {}, &warnings);
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("'grey'"), std::string::npos) << warnings[0];
  warnings.clear();
  read_packing(file("x,y,z,d\n0,0,0,1\n1,0,0,1\n", "ok.csv"), {}, &warnings);
  EXPECT_TRUE(warnings.empty());
}

TEST_F(ReaderRobustness, CarriageReturnOnlyLineEndings) {
  const auto p = read_packing(file("# old Mac file\rid x y z\r5 0 0 0\r6 1 0 0\r", "mac.txt"));
  EXPECT_EQ(p.ids, (std::vector<std::int64_t>{5, 6}));
  // Line numbers count CR-terminated lines, and CR LF / LF still work in the same file.
  const auto f = file("id x y z\r1 0 0 0\r\n2 1 0 0\n3 2 0 x\r", "mixed.txt");
  expect_input_error([&] { read_packing(f); }, {f.string() + ":4:", "'x' is not a number"});
  CsvReader csv(file("a,b\r1,2\r3,4\r", "mac.csv"));
  ASSERT_TRUE(csv.next());
  ASSERT_TRUE(csv.next());
  EXPECT_EQ(csv.number(1), 4.0);
  EXPECT_FALSE(csv.next());
}

TEST_F(ReaderRobustness, EchoedInputIsCapped) {
  const std::string huge(100000, '7');
  for (const std::string& bad : {huge + "x", "0x" + huge}) {
    const auto f = file("id x y z\n1 0 0 0\n2 1 0 " + bad + "\n", "long.txt");
    const std::string what = error_of([&] { read_packing(f); });
    EXPECT_LT(what.size(), f.string().size() + 200) << what.substr(0, 300);
    EXPECT_NE(what.find(f.string() + ":3: field 4 (z): '"), std::string::npos) << what.substr(0, 300);
    EXPECT_NE(what.find("...' is not a number"), std::string::npos) << what.substr(0, 300);
  }
  // The dump and CSV readers cap too; control characters are shown as '?'.
  const auto d = file("ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n1\nITEM: ATOMS id x y z\n1 0 0 \x01" + huge + "\n",
                      "long.dump");
  const std::string what = error_of([&] { read_packing(d); });
  EXPECT_LT(what.size(), d.string().size() + 200) << what.substr(0, 300);
  EXPECT_NE(what.find("?"), std::string::npos);
  CsvReader csv(file("a\n" + huge + "z\n", "long.csv"));
  ASSERT_TRUE(csv.next());
  EXPECT_LT(error_of([&] { csv.number(0); }).size(), 300u);
}

TEST_F(ReaderRobustness, LinesWithTooManyFieldsFailAtTheirLine) {
  std::string wide;
  for (int k = 0; k < 200000; ++k) wide += "0 ";
  const auto f = file("1 0 0 0\n" + wide + "\n", "wide.txt");
  expect_input_error([&] { read_packing(f); }, {f.string() + ":2:", "more than 1024 fields"});
  std::string wide_csv = "0";
  for (int k = 0; k < 200000; ++k) wide_csv += ",0";
  const auto g = file("x,y,z\n" + wide_csv + "\n", "wide.csv");
  expect_input_error([&] { read_packing(g); }, {g.string() + ":2:", "more than 1024 fields"});
  const auto h = file(wide_csv + "\n", "wide_header.csv");
  expect_input_error([&] { CsvReader csv(h); }, {h.string() + ":1:", "more than 1024 fields"});
  // A field count at the limit is read (and rejected for its layout, not its size).
  std::string at_limit = "0";
  for (int k = 1; k < 1024; ++k) at_limit += " 0";
  const auto ok = file(at_limit + "\n", "limit.txt");
  expect_input_error([&] { read_packing(ok); }, {ok.string() + ":1:", "1024 fields and no header"});
}

TEST_F(ReaderRobustness, OverlongLinesFailWithoutReadingThemWhole) {
  const auto f = file("1 0 0 0\n2 1 0 " + std::string(kMaxLineLength + 10, '0') + "\n", "longline.txt");
  expect_input_error([&] { read_packing(f); }, {f.string() + ":2:", "longer than 1048576 characters"});
}

TEST_F(ReaderRobustness, LargeCoordinatesInASmallFile) {
  // Few spheres (no outlier test), one far away: read as given; no false coincidence from a
  // length scale inflated by the far sphere.
  for (const char* far : {"1e12", "1e20", "1e300"}) {
    const auto p = read_packing(file(std::string("1 0 0 0\n2 2.89 0 0\n3 ") + far + " 0 0\n4 0 3 0\n"));
    EXPECT_EQ(p.size(), 4u) << far;
  }
  const auto f = file("1 -1e308 0 0\n2 1e308 0 0\n3 0 0 0\n", "span.txt");
  expect_input_error([&] { read_packing(f); }, {f.string() + ":", "x spans", "beyond the range of a double"});
}

TEST_F(ReaderRobustness, FarOutlierIsNamedWithIdAndLine) {
  // 27 lattice spheres; sphere 7 (line 8) moved far away.
  for (const char* far : {"1e9", "1e20", "1e300", "-1e300"}) {
    const auto f = file(lattice_csv(3, 6, std::string("7,") + far + ",0,0"), "outlier.csv");
    const std::string what = error_of([&] { read_packing(f); });
    EXPECT_NE(what.find(f.string() + ":8:"), std::string::npos) << what;
    EXPECT_NE(what.find("1 of 27 sphere centres lies far outside the bulk"), std::string::npos) << what;
    EXPECT_NE(what.find("id 7 at line 8"), std::string::npos) << what;
    EXPECT_EQ(what.find("coincides"), std::string::npos) << what;
  }
  // Several are all listed, by id and line.
  std::string two = lattice_csv(4, 3, "4,0,5e6,0");
  two += "65,0,0,-3e7\n";
  const auto g = file(two, "two.csv");
  const std::string what = error_of([&] { read_packing(g); });
  EXPECT_NE(what.find("2 of 65"), std::string::npos) << what;
  EXPECT_NE(what.find("id 4 at line 5"), std::string::npos) << what;
  EXPECT_NE(what.find("id 65 at line 66"), std::string::npos) << what;
}

TEST_F(ReaderRobustness, NearbyStraysAndSeparatedShapesAreNotOutliers) {
  // A sphere 20 spacings off a 5x5x5 block (a bead that rolled away) is data, not an outlier.
  std::string s = lattice_csv(5);
  s += "126,24,2,0\n";
  EXPECT_EQ(read_packing(file(s, "stray.csv")).size(), 126u);
  // Two equal blocks far apart: the bulk spans both.
  std::ostringstream t;
  t << "x,y,z\n";
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j)
      for (int l = 0; l < 4; ++l) t << i << "," << j << "," << l << "\n" << i + 1000 << "," << j << "," << l << "\n";
  EXPECT_EQ(read_packing(file(t.str(), "two_blocks.csv")).size(), 128u);
}

TEST_F(ReaderRobustness, DumpOutlierIsNamed) {
  std::ostringstream s;
  s << "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n30\nITEM: BOX BOUNDS ff ff ff\n0 10\n0 10\n0 10\n"
       "ITEM: ATOMS id x y z radius\n";
  for (int k = 0; k < 30; ++k) s << k + 100 << " " << (k == 12 ? 1e9 : k % 3) << " " << (k / 3) % 5 << " " << k / 15 << " 0.5\n";
  const auto f = file(s.str(), "outlier.dump");
  expect_input_error([&] { read_packing(f); }, {f.string() + ":22:", "id 112 at line 22"});
}

}  // namespace
}  // namespace packrelax
