// Region selection: exact counts on lattices, mobile-count, and the error paths.
#include <gtest/gtest.h>

#include <filesystem>
#include <iostream>

#include "fixtures.hpp"
#include "testing.hpp"
#include "geometry/region.hpp"

namespace packrelax {
namespace {

using packrelax::testing::cubic_lattice;
using packrelax::testing::make_packing;

constexpr double kD = 2.5e-4;  // glass beads [m]

struct Lattice {
  Packing pk;
  ContainerFit fit;
};

// n³ simple cubic lattice of spacing d from the origin: a box with flat floor and lid, so the
// clearance of site (i, j, k) is min(i, n−1−i, j, n−1−j, k, n−1−k) + 1/2 exactly.
Lattice lattice(int n) {
  Lattice l{make_packing(cubic_lattice(n, n, n), kD), {}};
  l.fit = fit_container(l.pk);
  return l;
}

int cube(int m) { return m <= 0 ? 0 : m * m * m; }

TEST(Region, ShellCountsOnALattice) {
  auto l = lattice(12);
  ASSERT_EQ(l.fit.kind, ContainerKind::Box) << l.fit.describe();
  ASSERT_EQ(l.fit.top_kind, SurfaceKind::Flat);
  // Mobile iff m + 1/2 ≥ shell with m the layer index from the nearest face: m ≥ ceil(shell − 1/2).
  for (double shell : {0.5, 1.0, 2.0, 3.7, 4.0, 5.2}) {
    RegionOptions o;
    o.shell = shell;
    const RegionSummary s = select_region(l.pk, l.fit, o);
    const int m = static_cast<int>(std::ceil(shell - 0.5));
    EXPECT_EQ(s.mobile, static_cast<std::size_t>(cube(12 - 2 * m))) << "shell " << shell;
    EXPECT_EQ(s.mobile + s.fixed, l.pk.size());
    EXPECT_EQ(l.pk.count_mobile(), s.mobile);
    EXPECT_GE(s.min_mobile_clearance, shell);
  }
  RegionOptions o;  // default shell 4 d: layers 4..7 → 4³
  EXPECT_EQ(select_region(l.pk, l.fit, o).mobile, 64u);
  EXPECT_FALSE(l.pk.is_fixed(static_cast<std::size_t>((5 * 12 + 5) * 12 + 5)));
  EXPECT_TRUE(l.pk.is_fixed(0));
}

TEST(Region, ExplicitRegionsOnALattice) {
  auto l = lattice(11);
  RegionOptions box;
  box.kind = RegionKind::Box;
  box.box_lo = Vec3(2.5, 2.5, 2.5);
  box.box_hi = Vec3(6.5, 6.5, 6.5);
  EXPECT_EQ(select_region(l.pk, l.fit, box).mobile, 64u);  // indices 3..6 on each axis

  RegionOptions sph;
  sph.kind = RegionKind::Sphere;
  sph.centre = Vec3(5, 5, 5);
  sph.radius = 2.0 + 1e-9;  // lattice points with i²+j²+k² ≤ 4: 1 + 6 + 12 + 8 + 6
  EXPECT_EQ(select_region(l.pk, l.fit, sph).mobile, 33u);

  RegionOptions cyl;
  cyl.kind = RegionKind::Cylinder;
  cyl.centre = Vec3(5, 5, 0);
  cyl.radius = 1.5;  // 9 columns (i²+j² ≤ 2.25) ...
  cyl.z_lo = 0.5;
  cyl.z_hi = 4.5;  // ... × 4 layers
  EXPECT_EQ(select_region(l.pk, l.fit, cyl).mobile, 36u);

  // Same sphere relative to the container centre (the middle of the lattice, (5, 5, 5)).
  ASSERT_NEAR((l.fit.centre - Vec3(5, 5, 5)).norm(), 0.0, 1e-9);
  sph.origin = RegionOrigin::ContainerCentre;
  sph.centre = Vec3::Zero();
  EXPECT_EQ(select_region(l.pk, l.fit, sph).mobile, 33u);
}

TEST(Region, MobileCountTakesTheNearestToTheCentre) {
  auto l = lattice(11);  // container centre is the lattice site (5, 5, 5)
  RegionOptions o;
  o.kind = RegionKind::MobileCount;
  o.mobile_count = 7;
  const RegionSummary s = select_region(l.pk, l.fit, o);
  EXPECT_EQ(s.mobile, 7u);
  auto site = [](int i, int j, int k) { return static_cast<std::size_t>((k * 11 + j) * 11 + i); };
  for (auto idx : {site(5, 5, 5), site(4, 5, 5), site(6, 5, 5), site(5, 4, 5), site(5, 6, 5), site(5, 5, 4),
                   site(5, 5, 6)})
    EXPECT_FALSE(l.pk.is_fixed(idx)) << idx;
  o.mobile_count = 33;  // the ball of radius 2
  EXPECT_EQ(select_region(l.pk, l.fit, o).mobile, 33u);
  EXPECT_NEAR(select_region(l.pk, l.fit, o).min_mobile_clearance, 3.5, 1e-9);
  o.mobile_count = l.pk.size();  // all of them: allowed, nothing fixed
  EXPECT_EQ(select_region(l.pk, l.fit, o).fixed, 0u);
}

TEST(Region, ShellInACylinderMatchesTheGeometry) {
  const double R = 8.0;
  auto pk = make_packing(packrelax::testing::cylinder_bed(R, 0.0, 0.0, 12.0, 4000, 9u), kD);
  const ContainerFit fit = fit_container(pk);
  ASSERT_EQ(fit.kind, ContainerKind::Cylinder);
  RegionOptions o;
  o.shell = 2.0;
  const RegionSummary s = select_region(pk, fit, o);
  std::size_t want = 0;
  for (std::size_t k = 0; k < pk.size(); ++k) {
    const Vec3 x = pk.centres[k] / kD;
    const double c = std::min({R - x.head<2>().norm(), x.z(), fit.top_map.at(x.x(), x.y()) - x.z()});
    want += c >= 2.0;
    EXPECT_EQ(pk.is_fixed(k), c < 2.0) << k;
  }
  EXPECT_EQ(s.mobile, want);
  EXPECT_GT(s.mobile, 500u);
}

TEST(Region, ErrorsSayWhatWouldWork) {
  auto l = lattice(8);  // deepest centre: layer 3 → clearance 3.5
  RegionOptions o;
  o.shell = 4.0;
  try {
    select_region(l.pk, l.fit, o);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("512"), std::string::npos) << m;
    EXPECT_NE(m.find("3.5"), std::string::npos) << m;
  }
  EXPECT_TRUE(l.pk.mobility.empty()) << "a failed selection leaves the packing untouched";

  o = {};
  o.kind = RegionKind::MobileCount;
  o.mobile_count = 513;
  try {
    select_region(l.pk, l.fit, o);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("512"), std::string::npos) << e.what();
  }
  o.mobile_count = 0;
  EXPECT_THROW(select_region(l.pk, l.fit, o), InputError);

  o = {};
  o.kind = RegionKind::Box;
  o.box_lo = Vec3(20, 20, 20);
  o.box_hi = Vec3(30, 30, 30);
  try {
    select_region(l.pk, l.fit, o);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("span"), std::string::npos) << e.what();
  }
  o.box_hi = Vec3(30, 10, 30);  // hi.y < lo.y
  EXPECT_THROW(select_region(l.pk, l.fit, o), InputError);

  o = {};
  o.kind = RegionKind::Sphere;
  o.radius = -1;
  EXPECT_THROW(select_region(l.pk, l.fit, o), InputError);
  o = {};
  o.shell = 0;
  EXPECT_THROW(select_region(l.pk, l.fit, o), InputError);
  o = {};
  o.kind = RegionKind::Cylinder;
  o.radius = 2;
  o.z_lo = 5;
  o.z_hi = 1;
  EXPECT_THROW(select_region(l.pk, l.fit, o), InputError);

  // A fit made for another diameter is refused.
  Packing other = l.pk;
  other.nominal_diameter *= 2;
  EXPECT_THROW(select_region(other, l.fit, RegionOptions{}), InputError);
  EXPECT_THROW(parse_region_kind("cube"), InputError);
  EXPECT_EQ(parse_region_kind("mobile-count"), RegionKind::MobileCount);
}

}  // namespace
}  // namespace packrelax

namespace packrelax {
namespace {

TEST(Region, SamplesGiveSensibleShells) {
  const auto cyl = packrelax::testing::shared_dir() / "data/external/voropp_pack_cylinder/pack_cylinder";
  const auto fin = packrelax::testing::shared_dir() / "data/external/finney1970/finney_4021_centres.txt";
  if (!std::filesystem::exists(cyl) || !std::filesystem::exists(fin)) PACKRELAX_SKIP_OR_FAIL_ON_CI("external samples missing");
  {
    auto pk = make_packing(packrelax::testing::read_xyz(cyl.string()), kD);
    const ContainerFit fit = fit_container(pk);
    const RegionSummary s = select_region(pk, fit, RegionOptions{});
    std::cout << s.describe() << "\n";
    // Wall radius 6, shell 4: mobile centres within r ≤ 2 of the axis and at least 4 d off the floor.
    for (std::size_t k = 0; k < pk.size(); ++k) {
      if (pk.is_fixed(k)) continue;
      const Vec3 x = pk.centres[k] / kD;
      EXPECT_LE(x.head<2>().norm(), 2.0 + 0.01);
      EXPECT_GE(x.z(), 4.0 - 0.01);
    }
    EXPECT_GT(s.mobile, 50u);
    EXPECT_LT(s.mobile, 300u);
  }
  {
    auto pk = make_packing(packrelax::testing::read_xyz(fin.string()), 1.0);
    pk.nominal_diameter = 2.0;
    const ContainerFit fit = fit_container(pk);
    const RegionSummary s = select_region(pk, fit, RegionOptions{});
    std::cout << s.describe() << "\n";
    // A ball of radius ≈ 9.8 d less a 4 d shell: radius ≈ 5.5–5.8 d, ~0.64·(5.7/9.8)³ of 4021.
    EXPECT_GT(s.mobile, 500u);
    EXPECT_LT(s.mobile, 1100u);
  }
}

}  // namespace
}  // namespace packrelax
