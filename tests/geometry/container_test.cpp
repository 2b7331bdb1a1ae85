// Container fit on synthetic beds with known walls, and on the shipped external samples.
#include <gtest/gtest.h>

#include <filesystem>

#include "fixtures.hpp"
#include "geometry/container.hpp"
#include "geometry/perturb.hpp"
#include "testing.hpp"

namespace packrelax {
namespace {

using packrelax::testing::make_packing;

constexpr double kD = 1.59e-3;  // a realistic d [m]: the fit must work in d units internally

TEST(Container, SyntheticCylinderWithOffsetAxis) {
  const double R = 9.0, cx = 3.25, cy = -1.75, H = 14.0;
  auto pk = make_packing(packrelax::testing::cylinder_bed(R, cx, cy, H, 6000, 7u), kD);
  const ContainerFit f = fit_container(pk);
  EXPECT_EQ(f.kind, ContainerKind::Cylinder) << f.describe();
  EXPECT_NEAR(f.wall_radius, R, 1e-6) << f.describe();
  EXPECT_NEAR(f.outer_centre_radius, R - 0.5, 1e-6);
  EXPECT_NEAR(f.centre.x(), cx, 1e-6);
  EXPECT_NEAR(f.centre.y(), cy, 1e-6);
  EXPECT_LT(f.circle_rms, 1e-6);
  EXPECT_GT(f.rectangle_rms, 1.0);
  EXPECT_EQ(f.floor_kind, SurfaceKind::Flat) << f.describe();
  EXPECT_NEAR(f.floor_z, 0.0, 1e-9);
  EXPECT_EQ(f.top_kind, SurfaceKind::Rough) << f.describe();
  // The top surface follows the imposed undulation: within ~1 d of H + 1.2 sin(x/2)cos(y/3) + 1/2.
  for (double x : {-4.0, 0.0, 4.0})
    for (double y : {-4.0, 0.0, 4.0}) {
      const double want = H + 1.2 * std::sin(x / 2) * std::cos(y / 3) + 0.5;
      EXPECT_NEAR(f.top_map.at(cx + x, cy + y), want, 1.0) << x << " " << y;
    }
  // Clearance: a wall-ring centre sits 1/2 from the wall; the axis at mid-height is R from it.
  EXPECT_NEAR(f.clearance(Vec3(cx + R - 0.5, cy, 5.0)), 0.5, 1e-6);
  EXPECT_NEAR(f.clearance(Vec3(cx, cy, 6.0)), std::min(R, 6.0), 1e-6);
  EXPECT_FALSE(f.describe().empty());
}

TEST(Container, ForcedCylinderOnAFewPointsAndRejectedLine) {
  // 3 points on a circle of radius 2: the circle through them, wall at 2.5.
  auto pk = make_packing({Vec3(2, 0, 0.5), Vec3(-2, 0, 0.5), Vec3(0, 2, 0.5)}, kD);
  ContainerOptions o;
  o.kind = ContainerChoice::Cylinder;
  const ContainerFit f = fit_container(pk, o);
  EXPECT_EQ(f.kind, ContainerKind::Cylinder);
  EXPECT_NEAR(f.wall_radius, 2.5, 1e-9);
  auto line = make_packing({Vec3(0, 0, 0), Vec3(1, 1, 0), Vec3(2, 2, 0), Vec3(3, 3, 0)}, kD);
  EXPECT_THROW(fit_container(line, o), InputError);
  // Auto on the line falls back to a box, with the reason said.
  const ContainerFit b = fit_container(line);
  EXPECT_EQ(b.kind, ContainerKind::Box);
}

TEST(Container, LatticeInABoxHasWallsFloorAndLid) {
  const Vec3 origin(-4.0, 10.0, 0.5);
  auto pk = make_packing(packrelax::testing::cubic_lattice(14, 9, 11, origin), kD);
  const ContainerFit f = fit_container(pk);
  EXPECT_EQ(f.kind, ContainerKind::Box) << f.describe();
  EXPECT_NEAR(f.box_lo.x(), -4.5, 1e-9);
  EXPECT_NEAR(f.box_hi.x(), -4.0 + 13 + 0.5, 1e-9);
  EXPECT_NEAR(f.box_lo.y(), 9.5, 1e-9);
  EXPECT_NEAR(f.box_hi.y(), 10.0 + 8 + 0.5, 1e-9);
  EXPECT_EQ(f.floor_kind, SurfaceKind::Flat);
  EXPECT_NEAR(f.floor_z, 0.0, 1e-9);
  EXPECT_EQ(f.top_kind, SurfaceKind::Flat) << "a full top layer is a lid";
  EXPECT_NEAR(f.top_z, 0.5 + 10 + 0.5, 1e-9);
  EXPECT_NEAR(f.centre.x(), -4.0 + 6.5, 1e-9);
  EXPECT_NEAR(f.centre.z(), 5.5, 1e-9);
}

TEST(Container, RandomBedInABoxWithRoughTop) {
  // Wall layers on the four sides and the floor, random interior, rough top.
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<Vec3> p;
  const double X = 16, Y = 12;  // walls at x = 0, X and y = 0, Y
  for (double z = 0.5; z < 10; z += 0.9)
    for (double s = 0.5; s < X - 0.5; s += 1.0) {
      p.emplace_back(s, 0.5, z);
      p.emplace_back(s + 0.3, Y - 0.5, z);
    }
  for (double z = 0.5; z < 10; z += 0.9)
    for (double s = 0.5; s < Y - 0.5; s += 1.0) {
      p.emplace_back(0.5, s, z);
      p.emplace_back(X - 0.5, s + 0.3, z);
    }
  for (double x = 1.5; x < X - 1; x += 1.0)
    for (double y = 1.5; y < Y - 1; y += 1.0) p.emplace_back(x, y, 0.5);
  for (int k = 0; k < 5000; ++k) {
    const double x = 1 + (X - 2) * u(rng), y = 1 + (Y - 2) * u(rng);
    p.emplace_back(x, y, 1.3 + (10 + 1.5 * std::sin(x / 2.5) - 1.3) * u(rng));
  }
  auto pk = make_packing(p, kD);
  const ContainerFit f = fit_container(pk);
  EXPECT_EQ(f.kind, ContainerKind::Box) << f.describe();
  EXPECT_NEAR(f.box_lo.x(), 0.0, 1e-9);
  EXPECT_NEAR(f.box_hi.x(), X, 1e-9);
  EXPECT_NEAR(f.box_lo.y(), 0.0, 1e-9);
  EXPECT_NEAR(f.box_hi.y(), Y, 1e-9);
  EXPECT_EQ(f.floor_kind, SurfaceKind::Flat);
  EXPECT_NEAR(f.floor_z, 0.0, 1e-9);
  EXPECT_EQ(f.top_kind, SurfaceKind::Rough) << f.describe();
}

TEST(Container, BallIsAFreeCluster) {
  const Vec3 c(2, -3, 40);
  auto pk = make_packing(packrelax::testing::ball_cluster(10.0, c, 8000, 5u), kD);
  const ContainerFit f = fit_container(pk);
  EXPECT_EQ(f.kind, ContainerKind::Cluster) << f.describe();
  EXPECT_NEAR((f.centre - c).norm(), 0.0, 0.2);
  EXPECT_NEAR(f.bounding_radius, 10.5, 0.25);  // the centroid misses c by ~0.1
  EXPECT_EQ(f.floor_kind, SurfaceKind::None);
  EXPECT_EQ(f.top_kind, SurfaceKind::None);
  // The radial surface follows the ball (a uniform cloud, sparser at its edge than a packing).
  std::vector<double> r = f.surface.radius;
  std::sort(r.begin(), r.end());
  EXPECT_NEAR(r[r.size() / 2], 10.4, 0.2);
  EXPECT_GT(r.front(), 8.8);
  EXPECT_LT(r.back(), 10.75);
  std::cout << f.describe() << "\n";
  EXPECT_NEAR(f.clearance(c), 10.5, 0.5);
  EXPECT_NEAR(f.clearance(c + Vec3(0, 0, 9.0)), 1.5, 0.5);
  // Forcing a cylinder on it still works (and says it was forced).
  ContainerOptions o;
  o.kind = ContainerChoice::Cylinder;
  EXPECT_EQ(fit_container(pk, o).kind, ContainerKind::Cylinder);
}

TEST(Container, VoroppCylinderSample) {
  const auto path = packrelax::testing::shared_dir() / "data/external/voropp_pack_cylinder/pack_cylinder";
  if (!std::filesystem::exists(path)) PACKRELAX_SKIP_OR_FAIL_ON_CI("missing " << path);
  const auto x = packrelax::testing::read_xyz(path.string());
  ASSERT_EQ(x.size(), 2300u);
  auto pk = make_packing(x, kD);  // the file is in d = 1 units
  const ContainerFit f = fit_container(pk);
  EXPECT_EQ(f.kind, ContainerKind::Cylinder) << f.describe();
  EXPECT_NEAR(f.wall_radius, 6.0, 0.06) << f.describe();  // within 1 %
  EXPECT_NEAR(f.centre.x(), 0.0, 0.06);
  EXPECT_NEAR(f.centre.y(), 0.0, 0.06);
  EXPECT_EQ(f.floor_kind, SurfaceKind::Flat) << f.describe();
  EXPECT_NEAR(f.floor_z, 0.0, 0.02);
  EXPECT_EQ(f.top_kind, SurfaceKind::Rough) << f.describe();
  std::cout << f.describe() << "\n";
}

TEST(Container, VoroppCylinderSurvivesTomographyNoise) {
  const auto path = packrelax::testing::shared_dir() / "data/external/voropp_pack_cylinder/pack_cylinder";
  if (!std::filesystem::exists(path)) PACKRELAX_SKIP_OR_FAIL_ON_CI("missing " << path);
  const auto ideal = make_packing(packrelax::testing::read_xyz(path.string()), kD);
  for (double noise : {1e-3, 1e-2}) {
    PerturbOptions o;
    o.polydispersity = 0.02;
    o.position_noise = noise;
    o.seed = 11;
    const ContainerFit f = fit_container(perturb(ideal, o));
    EXPECT_EQ(f.kind, ContainerKind::Cylinder) << f.describe();
    EXPECT_NEAR(f.wall_radius, 6.0, 0.06) << "noise " << noise << "\n" << f.describe();
    EXPECT_EQ(f.floor_kind, SurfaceKind::Flat) << f.describe();
    EXPECT_EQ(f.top_kind, SurfaceKind::Rough) << f.describe();
  }
}

TEST(Container, VoroppBoxSample) {
  const auto path = packrelax::testing::shared_dir() / "data/external/voropp_pack_cylinder/pack_ten_cube";
  if (!std::filesystem::exists(path)) PACKRELAX_SKIP_OR_FAIL_ON_CI("missing " << path);
  auto pk = make_packing(packrelax::testing::read_xyz(path.string()), kD);
  const ContainerFit f = fit_container(pk);
  EXPECT_EQ(f.kind, ContainerKind::Box) << f.describe();
  EXPECT_NEAR(f.box_lo.x(), -5.0, 0.02);
  EXPECT_NEAR(f.box_hi.x(), 5.0, 0.02);
  EXPECT_NEAR(f.box_lo.y(), -5.0, 0.02);
  EXPECT_NEAR(f.box_hi.y(), 5.0, 0.02);
  EXPECT_EQ(f.floor_kind, SurfaceKind::Flat) << f.describe();
  EXPECT_NEAR(f.floor_z, 0.0, 0.02);
  std::cout << f.describe() << "\n";
}

TEST(Container, FinneyClusterSample) {
  const auto path = packrelax::testing::shared_dir() / "data/external/finney1970/finney_4021_centres.txt";
  if (!std::filesystem::exists(path)) PACKRELAX_SKIP_OR_FAIL_ON_CI("missing " << path);
  const auto x = packrelax::testing::read_xyz(path.string());
  ASSERT_EQ(x.size(), 4021u);
  auto pk = make_packing(x, 1.0);  // centres as in the file
  pk.nominal_diameter = 2.0;        // radius-1 units
  const ContainerFit f = fit_container(pk);
  EXPECT_EQ(f.kind, ContainerKind::Cluster) << f.describe();
  EXPECT_NEAR(f.centre.norm(), 0.0, 0.1);  // in d
  EXPECT_NEAR(f.bounding_radius, 18.5 / 2 + 0.5, 0.1);
  std::cout << f.describe() << "\n";
}

TEST(Container, RejectsBadInput) {
  Packing empty;
  empty.nominal_diameter = kD;
  EXPECT_THROW(fit_container(empty), InputError);
  auto pk = make_packing(packrelax::testing::cubic_lattice(3, 3, 3), kD);
  pk.nominal_diameter = 0;
  EXPECT_THROW(fit_container(pk), InputError);
  pk.nominal_diameter = kD;
  ContainerOptions o;
  o.sectors = 2;
  EXPECT_THROW(fit_container(pk, o), InputError);
  o = {};
  o.flat_fraction = 1.5;
  EXPECT_THROW(o.validate(), InputError);
  o = {};
  o.column_width = -1;
  EXPECT_THROW(o.validate(), InputError);
  EXPECT_THROW(parse_container_choice("sphere"), InputError);
  EXPECT_EQ(parse_container_choice("cluster"), ContainerChoice::Cluster);
  pk.centres[4].x() = std::nan("");
  EXPECT_THROW(fit_container(pk), InputError);
}

}  // namespace
}  // namespace packrelax
