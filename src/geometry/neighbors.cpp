#include "geometry/neighbors.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

namespace packrelax {
namespace {

void check_points(const std::vector<Vec3>& points) {
  for (std::size_t k = 0; k < points.size(); ++k) {
    if (!points[k].allFinite()) {
      throw InputError("neighbour search: point " + std::to_string(k) + " is not finite");
    }
  }
}

// Points binned into cubic cells; cells stored CSR-style (cell_start / order) so that the
// traversal touches memory in cell order.
struct Grid {
  Vec3 lo;
  double edge = 0;
  std::int64_t nx = 1, ny = 1, nz = 1;
  std::vector<std::int64_t> cell_start;  // size ncell + 1
  std::vector<Index> order;              // point indices sorted by cell

  Grid(const std::vector<Vec3>& p, double cell_edge) {
    Vec3 hi = p[0];
    lo = p[0];
    for (const auto& x : p) {
      lo = lo.cwiseMin(x);
      hi = hi.cwiseMax(x);
    }
    // Cap the cell count near 8 cells per point: a sparse cloud with a tiny cut-off would
    // otherwise allocate a huge, almost empty grid. Larger cells only cost extra distance checks.
    edge = cell_edge;
    const Vec3 span = hi - lo;
    const double max_cells = 8.0 * static_cast<double>(p.size()) + 64.0;
    while (((span.array() / edge).floor() + 1.0).prod() > max_cells) edge *= 1.25;
    nx = static_cast<std::int64_t>((hi.x() - lo.x()) / edge) + 1;
    ny = static_cast<std::int64_t>((hi.y() - lo.y()) / edge) + 1;
    nz = static_cast<std::int64_t>((hi.z() - lo.z()) / edge) + 1;
    const std::int64_t ncell = nx * ny * nz;
    std::vector<std::int64_t> cell_of(p.size());
    cell_start.assign(ncell + 1, 0);
    for (std::size_t k = 0; k < p.size(); ++k) {
      cell_of[k] = cell_index(p[k]);
      ++cell_start[cell_of[k] + 1];
    }
    for (std::int64_t c = 0; c < ncell; ++c) cell_start[c + 1] += cell_start[c];
    order.resize(p.size());
    std::vector<std::int64_t> fill(cell_start.begin(), cell_start.end() - 1);
    for (std::size_t k = 0; k < p.size(); ++k) order[fill[cell_of[k]]++] = static_cast<Index>(k);
  }

  std::int64_t coord(double v, double l, std::int64_t n) const {
    auto c = static_cast<std::int64_t>((v - l) / edge);
    return std::clamp<std::int64_t>(c, 0, n - 1);
  }
  std::int64_t cell_index(const Vec3& x) const {
    return (coord(x.z(), lo.z(), nz) * ny + coord(x.y(), lo.y(), ny)) * nx + coord(x.x(), lo.x(), nx);
  }
};

}  // namespace

std::vector<NeighborPair> find_pairs_within(const std::vector<Vec3>& points, double cutoff) {
  if (!(std::isfinite(cutoff) && cutoff > 0)) {
    throw InputError("neighbour search: cut-off must be a positive finite length");
  }
  check_points(points);
  std::vector<NeighborPair> out;
  if (points.size() < 2) return out;
  const Grid g(points, cutoff);
  const double c2 = cutoff * cutoff;
  for (std::int64_t cz = 0; cz < g.nz; ++cz)
    for (std::int64_t cy = 0; cy < g.ny; ++cy)
      for (std::int64_t cx = 0; cx < g.nx; ++cx) {
        const std::int64_t c = (cz * g.ny + cy) * g.nx + cx;
        // Half stencil: this cell and the 13 "forward" neighbours, so each cell pair is seen once.
        for (int dz = 0; dz <= 1; ++dz)
          for (int dy = (dz == 0 ? 0 : -1); dy <= 1; ++dy)
            for (int dx = (dz == 0 && dy == 0 ? 0 : -1); dx <= 1; ++dx) {
              const std::int64_t ox = cx + dx, oy = cy + dy, oz = cz + dz;
              if (ox < 0 || oy < 0 || ox >= g.nx || oy >= g.ny || oz >= g.nz) continue;
              const std::int64_t o = (oz * g.ny + oy) * g.nx + ox;
              const bool same = (o == c);
              for (auto a = g.cell_start[c]; a < g.cell_start[c + 1]; ++a) {
                const Index i = g.order[a];
                for (auto b = same ? a + 1 : g.cell_start[o]; b < g.cell_start[o + 1]; ++b) {
                  const Index j = g.order[b];
                  const double r2 = (points[i] - points[j]).squaredNorm();
                  if (r2 < c2) out.push_back({std::min(i, j), std::max(i, j), std::sqrt(r2)});
                }
              }
            }
      }
  std::sort(out.begin(), out.end(),
            [](const NeighborPair& a, const NeighborPair& b) { return a.i != b.i ? a.i < b.i : a.j < b.j; });
  return out;
}

std::vector<double> nearest_neighbor_distances(const std::vector<Vec3>& points) {
  check_points(points);
  const std::size_t n = points.size();
  std::vector<double> nn(n, std::numeric_limits<double>::infinity());
  if (n < 2) return nn;
  // Start from a cut-off set by the mean spacing and double it until every point has a neighbour.
  Vec3 lo = points[0], hi = points[0];
  for (const auto& x : points) {
    lo = lo.cwiseMin(x);
    hi = hi.cwiseMax(x);
  }
  const Vec3 ext = (hi - lo).cwiseMax(1e-300);
  double cutoff = std::cbrt(ext.prod() / static_cast<double>(n));
  if (!(cutoff > 0) || !std::isfinite(cutoff)) cutoff = ext.maxCoeff() / static_cast<double>(n);
  if (!(cutoff > 0)) cutoff = 1.0;
  for (int attempt = 0; attempt < 64; ++attempt) {
    std::fill(nn.begin(), nn.end(), std::numeric_limits<double>::infinity());
    for (const auto& p : find_pairs_within(points, cutoff)) {
      nn[p.i] = std::min(nn[p.i], p.distance);
      nn[p.j] = std::min(nn[p.j], p.distance);
    }
    if (std::all_of(nn.begin(), nn.end(), [](double d) { return std::isfinite(d); })) return nn;
    cutoff *= 2.0;
  }
  return nn;
}

}  // namespace packrelax
