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

// Per axis, the interval [lo, hi] cut to the Tukey fences of the points (quartiles ∓ 1.5 × the
// interquartile range): the extent of the bulk, which a few far outliers cannot stretch.
void fence_bounds(const std::vector<Vec3>& p, Vec3& lo, Vec3& hi) {
  std::vector<double> v(p.size());
  const auto q1 = static_cast<std::ptrdiff_t>((p.size() - 1) / 4);
  const auto q3 = static_cast<std::ptrdiff_t>(3 * (p.size() - 1) / 4);
  for (int a = 0; a < 3; ++a) {
    for (std::size_t k = 0; k < p.size(); ++k) v[k] = p[k][a];
    std::nth_element(v.begin(), v.begin() + q3, v.end());
    const double x3 = v[q3];
    std::nth_element(v.begin(), v.begin() + q1, v.begin() + q3);
    const double x1 = v[q1];
    const double iqr = x3 - x1;
    lo[a] = std::max(lo[a], x1 - 1.5 * iqr);
    hi[a] = std::min(hi[a], x3 + 1.5 * iqr);
  }
}

// Cells a grid of edge `edge` needs over `span` (as a double: it may be astronomically large).
double cells_needed(const Vec3& span, double edge) { return ((span.array() / edge).floor() + 1.0).prod(); }

// Points binned into cubic cells; cells stored CSR-style (cell_start / order) so that the
// traversal touches memory in cell order.
//
// The grid spans the bounding box, with at most about 8 cells per point. When the bounding box
// would need more cells than that at the requested edge — a sparse cloud, or a dense bulk with a
// few far outliers — the grid spans only the Tukey fences of the points, and the edge grows until
// the cap holds. Points outside the grid are clamped into its boundary cells: clamping never moves
// two cells apart, so a pair within one edge still lies in the same or adjacent cells, and far
// outliers cost extra distance checks instead of a grid stretched by orders of magnitude.
struct Grid {
  Vec3 lo, hi;
  double edge = 0;
  std::int64_t nx = 1, ny = 1, nz = 1;
  std::vector<std::int64_t> cell_start;  // size ncell + 1
  std::vector<Index> order;              // point indices sorted by cell

  Grid(const std::vector<Vec3>& p, double cell_edge) {
    hi = p[0];
    lo = p[0];
    for (const auto& x : p) {
      lo = lo.cwiseMin(x);
      hi = hi.cwiseMax(x);
    }
    if (!(hi - lo).allFinite()) throw InputError("neighbour search: the coordinates span more than a double can hold");
    edge = cell_edge;
    const double max_cells = 8.0 * static_cast<double>(p.size()) + 64.0;
    if (!(cells_needed(hi - lo, edge) <= max_cells)) fence_bounds(p, lo, hi);
    const Vec3 span = hi - lo;
    while (cells_needed(span, edge) > max_cells) edge *= 1.25;
    nx = static_cast<std::int64_t>(span.x() / edge) + 1;
    ny = static_cast<std::int64_t>(span.y() / edge) + 1;
    nz = static_cast<std::int64_t>(span.z() / edge) + 1;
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

  // Clamped in double precision first: a far outlier's cell number need not fit an integer.
  std::int64_t coord(double v, double l, std::int64_t n) const {
    const double c = std::floor((v - l) / edge);
    if (!(c > 0)) return 0;
    return c >= static_cast<double>(n - 1) ? n - 1 : static_cast<std::int64_t>(c);
  }
  std::int64_t cell_index(const Vec3& x) const {
    return (coord(x.z(), lo.z(), nz) * ny + coord(x.y(), lo.y(), ny)) * nx + coord(x.x(), lo.x(), nx);
  }
  std::int64_t cell_at(std::int64_t ox, std::int64_t oy, std::int64_t oz) const { return (oz * ny + oy) * nx + ox; }
};

// Calls visit(cell) for every cell of `g` at Chebyshev distance exactly s from (cx, cy, cz): the
// two z faces of the shell, then the two y faces between them, then the two x faces between
// those. Faces outside the grid are skipped whole, so the work is proportional to the cells
// visited (plus a constant), however elongated the grid.
template <class Visit>
void for_each_shell_cell(const Grid& g, std::int64_t cx, std::int64_t cy, std::int64_t cz, std::int64_t s,
                         Visit&& visit) {
  const std::int64_t x0 = std::max<std::int64_t>(cx - s, 0), x1 = std::min(cx + s, g.nx - 1);
  const std::int64_t y0 = std::max<std::int64_t>(cy - s, 0), y1 = std::min(cy + s, g.ny - 1);
  const std::int64_t iz0 = std::max<std::int64_t>(cz - s + 1, 0), iz1 = std::min(cz + s - 1, g.nz - 1);
  const std::int64_t iy0 = std::max<std::int64_t>(cy - s + 1, 0), iy1 = std::min(cy + s - 1, g.ny - 1);
  auto row = [&](std::int64_t oy, std::int64_t oz) {
    for (std::int64_t ox = x0; ox <= x1; ++ox) visit(g.cell_at(ox, oy, oz));
  };
  for (std::int64_t oz : {cz - s, cz + s}) {
    if (oz >= 0 && oz < g.nz)
      for (std::int64_t oy = y0; oy <= y1; ++oy) row(oy, oz);
    if (s == 0) return;  // the shell is the one cell
  }
  for (std::int64_t oy : {cy - s, cy + s}) {
    if (oy >= 0 && oy < g.ny)
      for (std::int64_t oz = iz0; oz <= iz1; ++oz) row(oy, oz);
  }
  for (std::int64_t ox : {cx - s, cx + s}) {
    if (ox >= 0 && ox < g.nx)
      for (std::int64_t oz = iz0; oz <= iz1; ++oz)
        for (std::int64_t oy = iy0; oy <= iy1; ++oy) visit(g.cell_at(ox, oy, oz));
  }
}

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
  // Cell edge ≈ the mean spacing of the bulk (within the Tukey fences, so that far outliers do not
  // inflate it), measured over the dimensions the bulk really spans (a coplanar or collinear cloud
  // has a zero extent, which would make a volume-based spacing vanish).
  Vec3 lo = points[0], hi = points[0];
  for (const auto& x : points) {
    lo = lo.cwiseMin(x);
    hi = hi.cwiseMax(x);
  }
  fence_bounds(points, lo, hi);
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
  if (!(edge > 0) || !std::isfinite(edge)) edge = big > 0 && std::isfinite(big) ? big : 1.0;
  const Grid g(points, edge);
  // Per point, visit shells of cells at Chebyshev distance s = 0, 1, 2 ... from its own cell. Any
  // point beyond shell s is at least s·edge away (clamping into boundary cells only understates
  // distances in cells), so the search stops once the best distance found is within that bound,
  // or when every cell has been visited. One outlier costs only its own search.
  const std::int64_t smax = std::max({g.nx, g.ny, g.nz});
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3& x = points[i];
    const std::int64_t cx = g.coord(x.x(), g.lo.x(), g.nx), cy = g.coord(x.y(), g.lo.y(), g.ny),
                       cz = g.coord(x.z(), g.lo.z(), g.nz);
    double best2 = std::numeric_limits<double>::infinity();
    for (std::int64_t s = 0; s <= smax; ++s) {
      for_each_shell_cell(g, cx, cy, cz, s, [&](std::int64_t o) {
        for (auto b = g.cell_start[o]; b < g.cell_start[o + 1]; ++b) {
          const Index j = g.order[b];
          if (static_cast<std::size_t>(j) == i) continue;
          best2 = std::min(best2, (x - points[j]).squaredNorm());
        }
      });
      const double reach = static_cast<double>(s) * g.edge;
      if (best2 <= reach * reach) break;
    }
    nn[i] = std::sqrt(best2);
  }
  return nn;
}

}  // namespace packrelax
