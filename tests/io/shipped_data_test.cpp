// The samples shipped in data/ read as documented in data/README.md.
#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <set>
#include <sstream>
#include <string>

#include "io/reader.hpp"
#include "io/units.hpp"
#include "io_test_util.hpp"

namespace packrelax {
namespace {

const auto data_dir = testing::source_dir() / "data";

TEST(ShippedData, VoroppCylinder) {
  const Packing p = read_packing(data_dir / "voropp_pack_cylinder.txt");
  ASSERT_EQ(p.size(), 2300u);
  EXPECT_FALSE(p.has_radii());
  EXPECT_EQ(*std::min_element(p.ids.begin(), p.ids.end()), 1);
  EXPECT_EQ(*std::max_element(p.ids.begin(), p.ids.end()), 2300);
  EXPECT_EQ(p.ids[0], 27);  // ids are not in file order
  double rmax = 0, zmin = 1e9;
  for (const auto& c : p.centres) {
    rmax = std::max(rmax, std::hypot(c.x(), c.y()));
    zmin = std::min(zmin, c.z());
  }
  EXPECT_NEAR(rmax, 5.501, 1e-3);
  EXPECT_NEAR(zmin, 0.498, 1e-3);
}

TEST(ShippedData, PackingGenerationPeriodic) {
  Packing p = read_packing(data_dir / "pg_10000_periodic.txt");
  ASSERT_EQ(p.size(), 10000u);
  ASSERT_TRUE(p.has_radii());
  EXPECT_EQ(p.ids.front(), 1);
  EXPECT_EQ(p.ids.back(), 10000);
  UnitOptions u;
  u.unit = LengthUnit::Diameter;
  const double d = *nominal_diameter_in_file_units(p, u);
  EXPECT_NEAR(d, 0.99919, 1e-5);
  // Every row of the file stores the same diameter d_file (data/README.md), so the median is that
  // value: read here from the file's fourth column, independently of the reader.
  std::ifstream in(data_dir / "pg_10000_periodic.txt");
  std::set<double> stored;
  for (std::string line; std::getline(in, line);) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ls(line);
    double x, y, z, dfile;
    if (ls >> x >> y >> z >> dfile) stored.insert(dfile);
  }
  ASSERT_EQ(stored.size(), 1u) << "the file stores more than one diameter";
  EXPECT_DOUBLE_EQ(d, *stored.begin());
  apply_units(p, u, d, Material::preset("acrylic"));
  EXPECT_DOUBLE_EQ(p.nominal_diameter, 1.59e-3);
  EXPECT_NEAR(p.radii[0], 0.5 * 1.59e-3, 1e-15);
}

TEST(ShippedData, SyntheticFcc) {
  const Packing p = read_packing(data_dir / "fcc_small.txt");
  ASSERT_EQ(p.size(), 500u);
  EXPECT_EQ(p.ids.back(), 500);
  EXPECT_DOUBLE_EQ((p.centres[1] - p.centres[0]).norm(), 1.0);  // nearest neighbours touch
}

}  // namespace
}  // namespace packrelax
