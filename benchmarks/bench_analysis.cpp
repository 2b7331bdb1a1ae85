// Full analysis of a ~150 000-sphere packing (the paper's largest samples), time per stage.
//
//   build-*/benchmarks/bench_analysis [cells_per_side=33] [out_dir]
//
// The packing is synthetic and fast to build: an FCC lattice (4 × 33³ = 143 748 spheres, nearest
// neighbour 1.003 d) with Gaussian jitter 0.01 d, an outer shell of 4 d fixed, geometric contacts
// (centre distance < d) carrying exponential normal forces and random tangential forces with 15 %
// at the Coulomb cap — so every stage, the force ones included, does real work.
#include <Eigen/Geometry>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>

#include "analysis/analysis.hpp"
#include "geometry/neighbors.hpp"

using namespace packrelax;

int main(int argc, char** argv) {
  const int cells = argc > 1 ? std::atoi(argv[1]) : 33;
  const std::string out = argc > 2 ? argv[2] : "";
  const double d = 1.59e-3, a = std::sqrt(2.0) * 1.003 * d;
  const auto t0 = std::chrono::steady_clock::now();
  StaticState s;
  std::mt19937_64 rng(42);
  std::normal_distribution<double> jit(0.0, 0.01 * d);
  const Vec3 basis[4] = {Vec3(0, 0, 0), Vec3(0.5, 0.5, 0), Vec3(0.5, 0, 0.5), Vec3(0, 0.5, 0.5)};
  for (int i = 0; i < cells; ++i)
    for (int j = 0; j < cells; ++j)
      for (int k = 0; k < cells; ++k)
        for (const auto& b : basis) s.positions.push_back(a * (Vec3(i, j, k) + b) + Vec3(jit(rng), jit(rng), jit(rng)));
  const std::size_t n = s.positions.size();
  s.initial_positions = s.positions;
  s.radii.assign(n, 0.5 * d);
  s.diameter = d;
  s.material = Material::preset("acrylic");
  s.route = "synthetic";
  s.has_forces = true;
  const double side = a * (cells - 1);
  for (const auto& p : s.positions) {
    const double depth = std::min(p.minCoeff(), side - p.maxCoeff()) / d;
    s.mobility.push_back(depth < 4.0 ? Mobility::Fixed : Mobility::Mobile);
  }
  std::exponential_distribution<double> ex(1.0);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (const auto& pr : find_pairs_within(s.positions, d)) {
    ContactRecord c;
    c.i = pr.i;
    c.j = pr.j;
    c.overlap = d - pr.distance;
    c.normal = (s.positions[pr.i] - s.positions[pr.j]) / pr.distance;
    c.normal_force = 1e-3 * ex(rng);
    const double m = u(rng) < 0.15 ? 1.0 : 0.9 * u(rng);
    c.mobilisation = m;
    c.sliding = m == 1.0;
    // any unit vector ⟂ n
    Vec3 t = c.normal.unitOrthogonal();
    c.tangential_force = m * s.material.friction * c.normal_force * t;
    c.with_fixed = s.mobility[pr.i] == Mobility::Fixed || s.mobility[pr.j] == Mobility::Fixed;
    s.contacts.push_back(c);
  }
  const double t_build = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("synthetic packing: %zu spheres, %zu contacts, built in %.2f s\n", n, s.contacts.size(), t_build);

  const auto t1 = std::chrono::steady_clock::now();
  const analysis::AnalysisResult r = analysis::analyze(s, analysis::AnalysisOptions{});
  const double t_an = std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
  for (const auto& st : r.timings) std::printf("  %-20s %8.3f s\n", st.stage.c_str(), st.seconds);
  std::printf("analysis total       %8.3f s  (target < 30 s)\n", t_an);
  std::printf("n = %zu analysed, phi = %.4f, z_c = %.3f, q = %.3f, z_iso = %.3f, l* = %.2f (%s)\n", r.n, r.phi, r.z_c,
              r.q, r.z_iso, r.l_star.value, analysis::to_string(r.l_star.status));
  if (!out.empty()) {
    const auto t2 = std::chrono::steady_clock::now();
    analysis::write_analysis(out, r);
    std::printf("write_analysis       %8.3f s -> %s\n",
                std::chrono::duration<double>(std::chrono::steady_clock::now() - t2).count(), out.c_str());
  }
  return 0;
}
