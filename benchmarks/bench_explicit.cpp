// Explicit-route throughput: mobile-sphere steps per second of dem::DemSystem on the shipped
// PackingGeneration sample (data/pg_10000_periodic.txt, 10 000 spheres, treated as a box) with a
// 4 d fixed shell, acrylic (E = 3.2 GPa), d = 1.59 mm, dt = 0.15 T_R, near-static start (the sample
// has no overlaps; gravity on). Usage: bench_explicit [FILE] [STEPS] [THREADS...]
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "explicit/dem.hpp"

using namespace packrelax;

int main(int argc, char** argv) {
  const std::string file = argc > 1 ? argv[1] : (std::filesystem::path(__FILE__).parent_path().parent_path() / "data" / "pg_10000_periodic.txt").string();
  const long steps = argc > 2 ? std::atol(argv[2]) : 5000;
  std::vector<int> threads;
  for (int a = 3; a < argc; ++a) threads.push_back(std::atoi(argv[a]));
  if (threads.empty()) threads = {1, 2};
  const double d = 1.59e-3, shell = 4.0;
  std::ifstream in(file);
  if (!in) {
    std::fprintf(stderr, "cannot open %s\n", file.c_str());
    return 2;
  }
  Packing p;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ls(line);
    double x, y, z;
    if (!(ls >> x >> y >> z)) continue;
    p.centres.emplace_back(x * d, y * d, z * d);
  }
  Vec3 lo = p.centres[0], hi = p.centres[0];
  for (const Vec3& c : p.centres) lo = lo.cwiseMin(c), hi = hi.cwiseMax(c);
  for (std::size_t i = 0; i < p.size(); ++i) {
    const Vec3& c = p.centres[i];
    const double inner = std::min((c - lo).minCoeff(), (hi - c).minCoeff());
    p.mobility.push_back(inner >= shell * d ? Mobility::Mobile : Mobility::Fixed);
    p.ids.push_back(static_cast<std::int64_t>(i + 1));
  }
  p.nominal_diameter = d;
  p.source = file;
  const Material m = Material::preset("acrylic");
  std::printf("packing %s: %zu spheres, %zu mobile, %zu fixed (4 d shell); %ld steps per run\n", file.c_str(), p.size(),
              p.count_mobile(), p.count_fixed(), steps);
  double rate1 = 0;
  for (int t : threads) {
    dem::IntegratorOptions o;
    o.threads = t;
    dem::DemSystem s(p, m, o);
    s.step(200);  // warm-up
    const auto t0 = std::chrono::steady_clock::now();
    s.step(steps);
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const double rate = static_cast<double>(steps) * static_cast<double>(s.n_mobile()) / wall;
    if (t == 1) rate1 = rate;
    const auto r = s.residuals();
    std::printf("threads %d: dt = %.3e s = %.3f T_R, %zu listed pairs, %lld contacts, %.3f s wall, %.3e mobile-sphere steps/s, "
                "%.1f ns per listed pair per step%s\n",
                t, s.dt(), s.dt() / s.rayleigh_time(), s.n_listed_pairs(), static_cast<long long>(r.n_contacts), wall, rate,
                1e9 * wall / (static_cast<double>(steps) * static_cast<double>(s.n_listed_pairs())),
                (t != 1 && rate1 > 0) ? (", speed-up " + std::to_string(rate / rate1)).c_str() : "");
  }
  std::printf("reference: LIGGGHTS 3.8 ~4.5e6 mobile-sphere steps/s on one thread (DEPENDENCIES.md, poured cylinder bed)\n");
  return 0;
}
