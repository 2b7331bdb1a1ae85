#pragma once
// Cell-list neighbour search: all pairs of points closer than a cut-off.
//
// Points are binned in cubic cells of edge ≥ cutoff, so a pair within the cut-off lies in the same
// or an adjacent cell (27-cell stencil, each cell pair visited once). Cost O(n) for bounded density.
// This is the one neighbour search of the project: the explicit route (Verlet lists), the implicit
// route (contact candidates) and the analysis (g(r), z(r), contacts) all use it.
#include <utility>
#include <vector>

#include "model/types.hpp"

namespace packrelax {

struct NeighborPair {
  Index i, j;       // i < j
  double distance;  // |x_i − x_j|
};

// All pairs (i < j) with |x_i − x_j| < cutoff, sorted by (i, j). Throws InputError if cutoff ≤ 0
// or not finite, or if a point is not finite.
std::vector<NeighborPair> find_pairs_within(const std::vector<Vec3>& points, double cutoff);

// Per point, the distance to its nearest other point (+inf for a single point).
std::vector<double> nearest_neighbor_distances(const std::vector<Vec3>& points);

}  // namespace packrelax
