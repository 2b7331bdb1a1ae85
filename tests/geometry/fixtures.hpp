#pragma once
// Synthetic packings with known geometry for the geometry tests, and a tiny `id x y z` reader
// (the io module is written separately; these tests must not depend on it).
#include <cmath>
#include <fstream>
#include <numbers>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "model/packing.hpp"

namespace packrelax::testing {

inline Packing make_packing(std::vector<Vec3> centres_in_d, double d) {
  Packing p;
  for (auto& c : centres_in_d) p.centres.push_back(c * d);
  p.ids.resize(p.centres.size());
  for (std::size_t k = 0; k < p.ids.size(); ++k) p.ids[k] = static_cast<std::int64_t>(k + 1);
  p.nominal_diameter = d;
  return p;
}

// Simple cubic lattice, spacing 1, indices 0..n-1 on each axis (i fastest), in units of d.
inline std::vector<Vec3> cubic_lattice(int nx, int ny, int nz, const Vec3& origin = Vec3::Zero()) {
  std::vector<Vec3> p;
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) p.push_back(origin + Vec3(i, j, k));
  return p;
}

// FCC lattice with nearest-neighbour distance `nn`: n³ cubic cells of edge √2·nn, 4 sites each.
inline std::vector<Vec3> fcc_lattice(int n, double nn) {
  const double a = std::sqrt(2.0) * nn;
  const Vec3 basis[4] = {{0, 0, 0}, {0.5, 0.5, 0}, {0.5, 0, 0.5}, {0, 0.5, 0.5}};
  std::vector<Vec3> p;
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i)
        for (const auto& b : basis) p.push_back(a * (Vec3(i, j, k) + b));
  return p;
}

// A bed in a vertical cylinder of wall radius R about (cx, cy), floor at z = 0, in units of d:
// rings of wall-touching centres at r = R − 1/2 every 0.9 d in height, a floor layer at z = 1/2,
// and random interior centres up to a rough top z_top(x, y) = H + 1.2 sin(x/2) cos(y/3).
// Overlaps are not avoided: only the envelope matters to the container fit.
inline std::vector<Vec3> cylinder_bed(double R, double cx, double cy, double H, int interior, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double rho = R - 0.5;
  auto top = [&](double x, double y) { return H + 1.2 * std::sin(x / 2.0) * std::cos(y / 3.0); };
  std::vector<Vec3> p;
  const int per_ring = static_cast<int>(2 * std::numbers::pi * rho);  // ≈ 1 d apart
  for (double z = 0.5; z < H - 1.5; z += 0.9) {
    const double phase = 2 * std::numbers::pi * u(rng);
    for (int k = 0; k < per_ring; ++k) {
      const double t = phase + 2 * std::numbers::pi * k / per_ring;
      p.emplace_back(cx + rho * std::cos(t), cy + rho * std::sin(t), z);
    }
  }
  for (double x = -rho + 1; x <= rho - 1; x += 1.0)
    for (double y = -rho + 1; y <= rho - 1; y += 1.0)
      if (x * x + y * y <= (rho - 1) * (rho - 1)) p.emplace_back(cx + x, cy + y, 0.5);
  for (int k = 0; k < interior; ++k) {
    const double r = (rho - 0.6) * std::sqrt(u(rng)), t = 2 * std::numbers::pi * u(rng);
    const double x = r * std::cos(t), y = r * std::sin(t);
    p.emplace_back(cx + x, cy + y, 1.3 + (top(x, y) - 1.3) * u(rng));
  }
  return p;
}

// Uniform random centres in a ball of radius Rc about c (units of d).
inline std::vector<Vec3> ball_cluster(double Rc, const Vec3& c, int n, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<Vec3> p;
  while (static_cast<int>(p.size()) < n) {
    const Vec3 v(u(rng), u(rng), u(rng));
    if (v.squaredNorm() <= 1.0) p.push_back(c + Rc * v);
  }
  return p;
}

// `id x y z` lines (comments '#' and blank lines skipped); returns the centres only.
inline std::vector<Vec3> read_xyz(const std::string& path) {
  std::ifstream in(path);
  std::vector<Vec3> p;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ls(line);
    double id, x, y, z;
    if (ls >> id >> x >> y >> z) p.emplace_back(x, y, z);
  }
  return p;
}

}  // namespace packrelax::testing
