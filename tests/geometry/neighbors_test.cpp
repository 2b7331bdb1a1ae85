// Cell-list neighbour search against brute force.
#include <gtest/gtest.h>

#include <random>

#include "fixtures.hpp"
#include "geometry/neighbors.hpp"

namespace packrelax {
namespace {

std::vector<NeighborPair> brute_pairs(const std::vector<Vec3>& p, double cutoff) {
  std::vector<NeighborPair> out;
  for (std::size_t i = 0; i < p.size(); ++i)
    for (std::size_t j = i + 1; j < p.size(); ++j) {
      const double r2 = (p[i] - p[j]).squaredNorm();
      if (r2 < cutoff * cutoff) out.push_back({static_cast<Index>(i), static_cast<Index>(j), std::sqrt(r2)});
    }
  return out;
}

std::vector<double> brute_nn(const std::vector<Vec3>& p) {
  std::vector<double> nn(p.size(), std::numeric_limits<double>::infinity());
  for (std::size_t i = 0; i < p.size(); ++i)
    for (std::size_t j = 0; j < p.size(); ++j)
      if (i != j) nn[i] = std::min(nn[i], (p[i] - p[j]).norm());
  return nn;
}

void expect_same(const std::vector<Vec3>& p, double cutoff) {
  const auto got = find_pairs_within(p, cutoff);
  const auto want = brute_pairs(p, cutoff);
  ASSERT_EQ(got.size(), want.size()) << "n = " << p.size() << ", cutoff = " << cutoff;
  for (std::size_t k = 0; k < got.size(); ++k) {
    ASSERT_EQ(got[k].i, want[k].i) << k;
    ASSERT_EQ(got[k].j, want[k].j) << k;
    ASSERT_DOUBLE_EQ(got[k].distance, want[k].distance) << k;
  }
}

std::vector<Vec3> random_points(int n, const Vec3& extent, unsigned seed, const Vec3& origin = Vec3::Zero()) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<Vec3> p(n);
  for (auto& x : p) x = origin + Vec3(u(rng), u(rng), u(rng)).cwiseProduct(extent);
  return p;
}

TEST(Neighbors, EmptySingleAndTwoPoints) {
  EXPECT_TRUE(find_pairs_within({}, 1.0).empty());
  EXPECT_TRUE(find_pairs_within({Vec3(1, 2, 3)}, 1.0).empty());
  const auto two = find_pairs_within({Vec3(0, 0, 0), Vec3(0.3, 0.4, 0)}, 1.0);
  ASSERT_EQ(two.size(), 1u);
  EXPECT_EQ(two[0].i, 0);
  EXPECT_EQ(two[0].j, 1);
  EXPECT_DOUBLE_EQ(two[0].distance, 0.5);
  EXPECT_TRUE(find_pairs_within({Vec3(0, 0, 0), Vec3(0.3, 0.4, 0)}, 0.5).empty()) << "the cut-off is strict";
  EXPECT_TRUE(nearest_neighbor_distances({}).empty());
  EXPECT_TRUE(std::isinf(nearest_neighbor_distances({Vec3(1, 1, 1)})[0]));
  const auto nn2 = nearest_neighbor_distances({Vec3(0, 0, 0), Vec3(0, 0, 2)});
  EXPECT_DOUBLE_EQ(nn2[0], 2.0);
  EXPECT_DOUBLE_EQ(nn2[1], 2.0);
}

TEST(Neighbors, RandomCloudsSeveralDensitiesAndCutoffs) {
  // Sparse to dense, cut-offs from a fraction of the spacing to larger than the whole cloud.
  for (int n : {50, 400, 2000}) {
    const auto p = random_points(n, Vec3(10, 7, 5), 17u + static_cast<unsigned>(n), Vec3(-3, 2, 100));
    for (double cutoff : {0.05, 0.5, 1.0, 2.5, 50.0}) {
      if (n == 2000 && cutoff == 50.0) continue;  // 2 M pairs: brute force only slows the test
      expect_same(p, cutoff);
    }
  }
}

TEST(Neighbors, DegenerateClouds) {
  // Coplanar, collinear, a thin slab, coincident points, and an outlier far from a dense blob.
  auto plane = random_points(600, Vec3(10, 10, 0), 3u);
  expect_same(plane, 0.7);
  auto line = random_points(300, Vec3(0, 30, 0), 4u);
  expect_same(line, 0.3);
  auto slab = random_points(800, Vec3(40, 40, 1e-3), 5u);
  expect_same(slab, 1.5);
  std::vector<Vec3> same(20, Vec3(1, 1, 1));
  expect_same(same, 1e-6);
  auto blob = random_points(500, Vec3(1, 1, 1), 6u);
  blob.emplace_back(1e4, -2e4, 5e3);
  expect_same(blob, 0.2);

  for (const auto* cloud : {&plane, &line, &slab, &same, &blob}) {
    const auto got = nearest_neighbor_distances(*cloud);
    const auto want = brute_nn(*cloud);
    ASSERT_EQ(got.size(), want.size());
    for (std::size_t k = 0; k < got.size(); ++k) ASSERT_DOUBLE_EQ(got[k], want[k]) << k;
  }
}

TEST(Neighbors, NearestNeighbourDistancesMatchBruteForce) {
  const auto p = random_points(1500, Vec3(12, 3, 8), 11u, Vec3(5, 5, 5));
  const auto got = nearest_neighbor_distances(p);
  const auto want = brute_nn(p);
  for (std::size_t k = 0; k < p.size(); ++k) ASSERT_DOUBLE_EQ(got[k], want[k]) << k;
}

TEST(Neighbors, FccLatticeHasTwelveContactsPerInteriorSphere) {
  const double d = 1.59e-3;  // metres, as a Packing holds them
  const int n = 6;
  const auto p = packrelax::testing::fcc_lattice(n, d);
  const auto pairs = find_pairs_within(p, 1.0001 * d);
  std::vector<int> z(p.size(), 0);
  for (const auto& pr : pairs) {
    EXPECT_NEAR(pr.distance, d, 1e-12);
    ++z[pr.i];
    ++z[pr.j];
  }
  const double a = std::sqrt(2.0) * d, L = (n - 0.5) * a;
  int interior = 0;
  for (std::size_t k = 0; k < p.size(); ++k) {
    const Vec3& x = p[k];
    const bool inside = (x.array() > 0.75 * a).all() && (x.array() < L - 0.75 * a).all();
    if (inside) {
      ++interior;
      EXPECT_EQ(z[k], 12) << "site " << k;
    }
    EXPECT_LE(z[k], 12);
  }
  EXPECT_GT(interior, 100);
  EXPECT_EQ(pairs.size(), brute_pairs(p, 1.0001 * d).size());
  for (double nn : nearest_neighbor_distances(p)) EXPECT_NEAR(nn, d, 1e-12);
}

TEST(Neighbors, RejectsBadInput) {
  EXPECT_THROW(find_pairs_within({Vec3(0, 0, 0)}, 0.0), InputError);
  EXPECT_THROW(find_pairs_within({Vec3(0, 0, 0)}, -1.0), InputError);
  EXPECT_THROW(find_pairs_within({Vec3(0, 0, 0)}, std::nan("")), InputError);
  EXPECT_THROW(find_pairs_within({Vec3(0, 0, 0), Vec3(std::nan(""), 0, 0)}, 1.0), InputError);
  EXPECT_THROW(nearest_neighbor_distances({Vec3(0, 0, 0), Vec3(0, INFINITY, 0)}), InputError);
  EXPECT_THROW(find_pairs_within({Vec3(-1e308, 0, 0), Vec3(1e308, 0, 0)}, 1.0), InputError);
}

}  // namespace
}  // namespace packrelax
