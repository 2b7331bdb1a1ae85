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
    if (!span.allFinite()) throw InputError("neighbour search: the coordinates span more than a double can hold");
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
  // Cell edge ≈ the mean spacing, measured over the dimensions the cloud really spans (a coplanar
  // or collinear cloud has a zero extent, which would make a volume-based spacing vanish).
  Vec3 lo = points[0], hi = points[0];
  for (const auto& x : points) {
    lo = lo.cwiseMin(x);
    hi = hi.cwiseMax(x);
  }
  const Vec3 ext = hi - lo;
  const double big = ext.maxCoeff();
  double vol = 1.0;
  int dims = 0;
  for (int a = 0; a < 3; ++a)
    if (ext[a] > 1e-9 * big) {
      vol *= ext[a];
      ++dims;
    }
  double edge = dims == 0 ? 1.0 : std::pow(vol / static_cast<double>(n), 1.0 / dims);
  if (!(edge > 0) || !std::isfinite(edge)) edge = big > 0 ? big : 1.0;
  const Grid g(points, edge);
  // Per point, visit shells of cells at Chebyshev distance s = 0, 1, 2 ... from its own cell. Any
  // point beyond shell s is at least s·edge away, so the search stops once the best distance found
  // is within that bound. Unlike growing a global cut-off, one outlier costs only its own search.
  const std::int64_t smax = std::max({g.nx, g.ny, g.nz});
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3& x = points[i];
    const std::int64_t cx = g.coord(x.x(), g.lo.x(), g.nx), cy = g.coord(x.y(), g.lo.y(), g.ny),
                       cz = g.coord(x.z(), g.lo.z(), g.nz);
    double best2 = std::numeric_limits<double>::infinity();
    for (std::int64_t s = 0; s <= smax; ++s) {
      for (std::int64_t oz = std::max<std::int64_t>(cz - s, 0); oz <= std::min(cz + s, g.nz - 1); ++oz)
        for (std::int64_t oy = std::max<std::int64_t>(cy - s, 0); oy <= std::min(cy + s, g.ny - 1); ++oy)
          for (std::int64_t ox = std::max<std::int64_t>(cx - s, 0); ox <= std::min(cx + s, g.nx - 1); ++ox) {
            const std::int64_t cheb = std::max({std::abs(ox - cx), std::abs(oy - cy), std::abs(oz - cz)});
            if (cheb != s) continue;
            const std::int64_t o = (oz * g.ny + oy) * g.nx + ox;
            for (auto b = g.cell_start[o]; b < g.cell_start[o + 1]; ++b) {
              const Index j = g.order[b];
              if (static_cast<std::size_t>(j) == i) continue;
              best2 = std::min(best2, (x - points[j]).squaredNorm());
            }
          }
      const double reach = static_cast<double>(s) * g.edge;
      if (best2 <= reach * reach) break;
    }
    nn[i] = std::sqrt(best2);
  }
  return nn;
}

}  // namespace packrelax
