// Length units and the nominal diameter (io/units.hpp).
#include "io/units.hpp"

#include <gtest/gtest.h>

#include "io/reader.hpp"
#include "io_test_util.hpp"

namespace packrelax {
namespace {

using io_test::expect_input_error;

Packing two_spheres(bool radii) {
  Packing p;
  p.ids = {1, 2};
  p.centres = {Vec3(0, 0, 0), Vec3(2, 0, 0)};
  if (radii) p.radii = {1.0, 1.2};
  return p;
}

TEST(Units, Names) {
  EXPECT_EQ(parse_length_unit("m"), LengthUnit::Metre);
  EXPECT_EQ(parse_length_unit("mm"), LengthUnit::Millimetre);
  EXPECT_EQ(parse_length_unit("um"), LengthUnit::Micrometre);
  EXPECT_EQ(parse_length_unit("d"), LengthUnit::Diameter);
  for (auto u : {LengthUnit::Metre, LengthUnit::Millimetre, LengthUnit::Micrometre, LengthUnit::Diameter}) {
    EXPECT_EQ(parse_length_unit(to_string(u)), u);
  }
  expect_input_error([] { parse_length_unit("cm"); }, {"'cm'", "m, mm, um, d"});
}

TEST(Units, NominalDiameterInFileUnits) {
  UnitOptions u;
  EXPECT_FALSE(nominal_diameter_in_file_units(two_spheres(false), u).has_value());  // the caller's job
  EXPECT_DOUBLE_EQ(*nominal_diameter_in_file_units(two_spheres(true), u), 2.2);    // median of 2 and 2.4
  u.diameter = 3.0;
  EXPECT_DOUBLE_EQ(*nominal_diameter_in_file_units(two_spheres(true), u), 3.0);
  Packing odd = two_spheres(true);
  odd.ids.push_back(3);
  odd.centres.push_back(Vec3(5, 0, 0));
  odd.radii.push_back(5.0);
  EXPECT_DOUBLE_EQ(*nominal_diameter_in_file_units(odd, UnitOptions{}), 2.4);
  UnitOptions mean;
  mean.statistic = DiameterStatistic::Mean;  // radii 1, 1.2, 5: the outlier moves the mean only
  EXPECT_DOUBLE_EQ(*nominal_diameter_in_file_units(odd, mean), 2.0 * (1.0 + 1.2 + 5.0) / 3.0);
  mean.diameter = 3.0;  // the option wins over either statistic
  EXPECT_DOUBLE_EQ(*nominal_diameter_in_file_units(odd, mean), 3.0);
}

TEST(Units, ParseDiameterStatistic) {
  for (auto s : {DiameterStatistic::Median, DiameterStatistic::Mean})
    EXPECT_EQ(parse_diameter_statistic(to_string(s)), s);
  expect_input_error([] { parse_diameter_statistic("mode"); }, {"'mode'", "median, mean"});
}

TEST(Units, AbsoluteUnits) {
  const Material m = Material::preset("acrylic");
  struct Case { LengthUnit unit; double scale; };
  for (auto [unit, scale] : {Case{LengthUnit::Metre, 1.0}, Case{LengthUnit::Millimetre, 1e-3},
                             Case{LengthUnit::Micrometre, 1e-6}}) {
    Packing p = two_spheres(true);
    UnitOptions u;
    u.unit = unit;
    apply_units(p, u, 2.0, m);
    EXPECT_DOUBLE_EQ(p.centres[1].x(), 2.0 * scale);
    EXPECT_DOUBLE_EQ(p.radii[1], 1.2 * scale);
    EXPECT_DOUBLE_EQ(p.nominal_diameter, 2.0 * scale);
  }
}

TEST(Units, DimensionlessUsesBeadDiameter) {
  // Finney-style file in units of the radius: --length-unit d --diameter 2.
  UnitOptions u;
  u.unit = LengthUnit::Diameter;
  u.diameter = 2.0;
  Packing p = two_spheres(false);
  const Material glass = Material::preset("glass");
  apply_units(p, u, *nominal_diameter_in_file_units(p, u), glass);
  EXPECT_DOUBLE_EQ(p.nominal_diameter, 0.25e-3);
  EXPECT_DOUBLE_EQ(p.centres[1].x(), 0.25e-3);  // 2 radii apart = one diameter
  u.bead_diameter = 1e-3;
  Packing q = two_spheres(false);
  apply_units(q, u, 2.0, glass);
  EXPECT_DOUBLE_EQ(q.nominal_diameter, 1e-3);
  EXPECT_DOUBLE_EQ(q.centres[1].x(), 1e-3);
}

TEST(Units, InvalidOptions) {
  const Material m;
  Packing p = two_spheres(false);
  UnitOptions u;
  u.diameter = -1;
  expect_input_error([&] { u.validate(); }, {"--diameter", "must be > 0"});
  u = {};
  u.bead_diameter = 1e-3;  // only meaningful for unit d
  expect_input_error([&] { u.validate(); }, {"--bead-diameter applies only with --length-unit d"});
  u = {};
  expect_input_error([&] { apply_units(p, u, 0.0, m); }, {"nominal diameter", "must be > 0"});
  expect_input_error([&] { apply_units(p, u, std::nan(""), m); }, {"nominal diameter"});
}

TEST(Units, ReadThenApplyMillimetreFile) {
  const auto dir = testing::scratch_dir("units_mm");
  const auto f = io_test::write_text(dir, "mm.txt", "id x y z r\n1 0 0 0 0.795\n2 1.59 0 0 0.795\n");
  Packing p = read_packing(f);
  UnitOptions u;
  u.unit = LengthUnit::Millimetre;
  apply_units(p, u, *nominal_diameter_in_file_units(p, u), Material{});
  EXPECT_DOUBLE_EQ(p.nominal_diameter, 1.59e-3);
  EXPECT_DOUBLE_EQ(p.centres[1].x(), 1.59e-3);
}

}  // namespace
}  // namespace packrelax
