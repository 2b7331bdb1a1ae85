// Neighbour search and container fit with a few centres far from the rest (tomography artefacts):
// they must stay exact and take time proportional to the packing, not to its bounding box.
#include <gtest/gtest.h>

#include <chrono>
#include <random>

#include "fixtures.hpp"
#include "geometry/container.hpp"
#include "geometry/neighbors.hpp"

namespace packrelax {
namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// A 20x20x20 lattice (spacing 1) with `far` appended.
std::vector<Vec3> lattice_with(const std::vector<Vec3>& far) {
  auto p = testing::cubic_lattice(20, 20, 20);
  p.insert(p.end(), far.begin(), far.end());
  return p;
}

TEST(NeighborsOutliers, NearestNeighbourDistancesWithFarPointsOnEachAxis) {
  for (const Vec3& far : {Vec3(1e9, 3, 3), Vec3(2, -1e9, 5), Vec3(4, 4, 1e12), Vec3(1e300, 0, 0)}) {
    const auto p = lattice_with({far, Vec3(7.5, 7.5, 7.5)});
    const auto t0 = std::chrono::steady_clock::now();
    const auto nn = nearest_neighbor_distances(p);
    EXPECT_LT(seconds_since(t0), 5.0) << far.transpose();
    for (std::size_t k = 0; k < 8000; ++k) {
      const bool near_mid = (p[k] - Vec3(7.5, 7.5, 7.5)).cwiseAbs().maxCoeff() < 1;
      ASSERT_DOUBLE_EQ(nn[k], near_mid ? std::sqrt(0.75) : 1.0) << k;
    }
    double want = std::numeric_limits<double>::infinity();
    for (std::size_t k = 0; k < 8000; ++k) want = std::min(want, (p[k] - far).norm());
    EXPECT_DOUBLE_EQ(nn[8000], want) << far.transpose();
    EXPECT_DOUBLE_EQ(nn[8001], std::sqrt(0.75));
  }
}

TEST(NeighborsOutliers, PairsWithFarPointsMatchTheLattice) {
  // A sphere pair and a single point far away, on top of the lattice's 3·19·400 unit bonds.
  const auto p = lattice_with({Vec3(1e9, 0, 0), Vec3(1e9 + 0.5, 0, 0), Vec3(-3e8, 2e8, 0)});
  const auto t0 = std::chrono::steady_clock::now();
  const auto pairs = find_pairs_within(p, 1.01);
  EXPECT_LT(seconds_since(t0), 5.0);
  ASSERT_EQ(pairs.size(), 3u * 19u * 400u + 1u);
  EXPECT_EQ(pairs.back().i, 8000);
  EXPECT_EQ(pairs.back().j, 8001);
  EXPECT_DOUBLE_EQ(pairs.back().distance, 0.5);
  // Exact against brute force on a small cloud with outliers on every side.
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(0, 6);
  std::vector<Vec3> q;
  for (int k = 0; k < 400; ++k) q.emplace_back(u(rng), u(rng), u(rng));
  for (const Vec3& far : {Vec3(1e7, 0, 0), Vec3(1e7 + 0.3, 0.1, 0), Vec3(0, -5e6, 0), Vec3(1, 1, 4e8)}) q.push_back(far);
  const auto got = find_pairs_within(q, 0.8);
  std::size_t want = 0;
  for (std::size_t i = 0; i < q.size(); ++i)
    for (std::size_t j = i + 1; j < q.size(); ++j) want += (q[i] - q[j]).norm() < 0.8;
  EXPECT_EQ(got.size(), want);
}

TEST(ContainerOutliers, FitWithAFarCentreEndsAndStaysBounded) {
  const auto bed = testing::cylinder_bed(8.0, 0.0, 0.0, 14.0, 2500, 3u);
  for (const Vec3& far : {Vec3(1e9, 0, 5), Vec3(0, 0, 1e9), Vec3(-1e300, 1e300, 0)}) {
    auto centres = bed;
    centres.push_back(far);
    const Packing p = testing::make_packing(centres, 1.0);
    for (auto kind : {ContainerChoice::Auto, ContainerChoice::Cylinder, ContainerChoice::Box, ContainerChoice::Cluster}) {
      ContainerOptions o;
      o.kind = kind;
      const auto t0 = std::chrono::steady_clock::now();
      try {
        const ContainerFit f = fit_container(p, o);
        EXPECT_LE(f.floor_map.z.size(), std::size_t{1} << 20);
        EXPECT_LE(f.top_map.z.size(), std::size_t{1} << 20);
        EXPECT_LE(f.surface.radius.size(), std::size_t{1} << 20);
        (void)boundary_clearance(p, f);
      } catch (const InputError& e) {
        // Only a forced cylinder may be refused, saying why.
        EXPECT_EQ(kind, ContainerChoice::Cylinder) << far.transpose() << ": " << e.what();
        EXPECT_NE(std::string(e.what()).find("stray centre"), std::string::npos) << e.what();
      }
      EXPECT_LT(seconds_since(t0), 5.0) << far.transpose() << " " << to_string(kind);
    }
  }
  // Centres whose span overflows a double: an input error, not a grid of infinite size.
  auto centres = bed;
  centres.push_back(Vec3(1.5e308, 0, 0));
  centres.push_back(Vec3(-1.5e308, 0, 0));
  EXPECT_THROW(fit_container(testing::make_packing(centres, 1.0)), InputError);
}

}  // namespace
}  // namespace packrelax
