#include "analysis/structure.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numbers>

#include "geometry/neighbors.hpp"

namespace packrelax::analysis {

PairCorrelation pair_correlation(const std::vector<Vec3>& points, const std::vector<char>& is_ref,
                                 const std::vector<double>& depth, double r_max, double bin, double density,
                                 GrNormalisation norm, double norm_r_min) {
  if (!(bin > 0 && r_max > bin)) throw InputError("g(r): need 0 < bin < r_max");
  if (!(density > 0 && std::isfinite(density))) throw InputError("g(r): density must be positive");
  const int nb = static_cast<int>(std::ceil(r_max / bin - 1e-9));
  const double rmax = nb * bin, r2max = rmax * rmax;
  PairCorrelation out;
  out.density = density;
  std::vector<double> count(nb, 0.0);
  const std::size_t n = points.size();
  if (n >= 2) {
    // Cell list of edge ≥ r_max (27-cell stencil), CSR layout.
    Vec3 lo = points[0], hi = points[0];
    for (const auto& p : points) {
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
    double edge = rmax;
    const Vec3 span = hi - lo;
    while (((span.array() / edge).floor() + 1.0).prod() > 8.0 * double(n) + 64.0) edge *= 1.25;
    const std::int64_t nx = std::int64_t(span.x() / edge) + 1, ny = std::int64_t(span.y() / edge) + 1,
                       nz = std::int64_t(span.z() / edge) + 1;
    auto coord = [&](double v, double l, std::int64_t m) {
      return std::clamp<std::int64_t>(std::int64_t((v - l) / edge), 0, m - 1);
    };
    std::vector<std::int64_t> cell(n), start(nx * ny * nz + 1, 0);
    for (std::size_t k = 0; k < n; ++k) {
      cell[k] = (coord(points[k].z(), lo.z(), nz) * ny + coord(points[k].y(), lo.y(), ny)) * nx +
                coord(points[k].x(), lo.x(), nx);
      ++start[cell[k] + 1];
    }
    for (std::size_t c = 0; c + 1 < start.size(); ++c) start[c + 1] += start[c];
    std::vector<Index> order(n);
    {
      std::vector<std::int64_t> fill(start.begin(), start.end() - 1);
      for (std::size_t k = 0; k < n; ++k) order[fill[cell[k]]++] = static_cast<Index>(k);
    }
    for (std::size_t i = 0; i < n; ++i) {
      if (!is_ref[i] || depth[i] < bin) continue;
      const std::int64_t cx = cell[i] % nx, cy = (cell[i] / nx) % ny, cz = cell[i] / (nx * ny);
      const Vec3 xi = points[i];
      for (std::int64_t z = std::max<std::int64_t>(cz - 1, 0); z <= std::min(cz + 1, nz - 1); ++z)
        for (std::int64_t y = std::max<std::int64_t>(cy - 1, 0); y <= std::min(cy + 1, ny - 1); ++y)
          for (std::int64_t x = std::max<std::int64_t>(cx - 1, 0); x <= std::min(cx + 1, nx - 1); ++x) {
            const std::int64_t c = (z * ny + y) * nx + x;
            for (std::int64_t s = start[c]; s < start[c + 1]; ++s) {
              const Index j = order[s];
              if (std::size_t(j) == i) continue;
              const double r2 = (points[j] - xi).squaredNorm();
              if (r2 >= r2max) continue;
              const int b = std::min(nb - 1, static_cast<int>(std::sqrt(r2) / bin));
              if (depth[i] >= (b + 1) * bin) count[b] += 1.0;
            }
          }
    }
  }
  std::vector<double> ref_depth;
  for (std::size_t i = 0; i < n; ++i)
    if (is_ref[i]) ref_depth.push_back(depth[i]);
  std::sort(ref_depth.begin(), ref_depth.end());
  double sum_norm = 0;
  int n_norm = 0;
  for (int b = 0; b < nb; ++b) {
    const double a = b * bin, c = (b + 1) * bin;
    const double refs = double(ref_depth.end() - std::lower_bound(ref_depth.begin(), ref_depth.end(), c));
    const double shell = 4.0 / 3.0 * std::numbers::pi * (c * c * c - a * a * a);
    const double g = refs > 0 ? count[b] / (refs * density * shell) : std::nan("");
    out.r_lo.push_back(a);
    out.r_hi.push_back(c);
    out.g.push_back(g);
    out.n_ref.push_back(refs);
    if (a >= norm_r_min && refs > 0) {
      sum_norm += g;
      ++n_norm;
    }
  }
  if (norm == GrNormalisation::LargeR && n_norm > 0 && sum_norm > 0) {
    out.norm_factor = sum_norm / n_norm;
    for (double& g : out.g) g /= out.norm_factor;
  }
  return out;
}

double NeighbourDistances::z_at(double r) const {
  if (n_ref <= 0) return std::nan("");
  return double(std::upper_bound(sorted.begin(), sorted.end(), r) - sorted.begin()) / n_ref;
}

NeighbourDistances neighbour_distances(const std::vector<Vec3>& points, const std::vector<char>& is_ref,
                                       const std::vector<double>& depth, double r_max) {
  NeighbourDistances nd;
  nd.r_max = r_max;
  std::vector<char> use(points.size(), 0);
  for (std::size_t i = 0; i < points.size(); ++i) {
    use[i] = is_ref[i] && depth[i] >= r_max;
    nd.n_ref += use[i];
  }
  if (points.size() < 2) return nd;
  const auto pairs = find_pairs_within(points, r_max);
  for (const auto& p : pairs) {
    if (use[p.i]) nd.sorted.push_back(p.distance);
    if (use[p.j]) nd.sorted.push_back(p.distance);
  }
  std::sort(nd.sorted.begin(), nd.sorted.end());
  return nd;
}

GzResult gz_analysis(const NeighbourDistances& nd, double x_probe, double x_window, double curve_x_max,
                     double curve_step) {
  GzResult out;
  // d = 1: r = x + 1/2, g_z = [z(x + 1) − z(x)] / (4 r²).
  const auto gz = [&](double x) { return (nd.z_at(x + 1.0) - nd.z_at(x)) / (4.0 * (x + 0.5) * (x + 0.5)); };
  out.at_probe = gz(x_probe);
  out.max = gz(0.0);
  out.x_at_max = 0.0;
  auto it = std::upper_bound(nd.sorted.begin(), nd.sorted.end(), 1.0);
  for (; it != nd.sorted.end() && *it <= 1.0 + x_window; ++it) {
    const double x = *it - 1.0;
    const double v = gz(x);
    if (v > out.max) {
      out.max = v;
      out.x_at_max = x;
    }
  }
  out.curve.name = "gz";
  out.curve.description = "g_z(r) = d^2/(4r^2)[z(r+d/2) - z(r-d/2)]; x = r - d/2 [d]";
  out.curve.columns = {"x", "r", "gz"};
  const int m = static_cast<int>(std::floor(curve_x_max / curve_step + 1e-9));
  for (int k = 0; k <= m; ++k) {
    const double x = k * curve_step;
    out.curve.rows.push_back({x, x + 0.5, gz(x)});
  }
  return out;
}

}  // namespace packrelax::analysis
