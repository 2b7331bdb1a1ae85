#include "frictional_beds.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "geometry/container.hpp"
#include "geometry/perturb.hpp"
#include "geometry/region.hpp"
#include "io/reader.hpp"
#include "io/units.hpp"

namespace packrelax::beds {

namespace {

std::ifstream open_data(const char* name) {
  const std::filesystem::path file = std::filesystem::path(PACKRELAX_SOURCE_DIR) / "data" / name;
  std::ifstream in(file);
  if (!in.good()) throw InputError(file.string() + " not found");
  return in;
}

double seconds_since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

}  // namespace

Packing shipped_cylinder(const Material& m) {
  std::ifstream in = open_data("voropp_pack_cylinder.txt");
  Packing ideal;
  long long id;
  double x, y, z;
  const double d = m.bead_diameter;
  while (in >> id >> x >> y >> z) {
    ideal.ids.push_back(id);
    ideal.centres.emplace_back(x * d, y * d, z * d);
  }
  ideal.nominal_diameter = d;
  PerturbOptions po;
  po.polydispersity = 0.02;
  po.position_noise = 0.001;
  po.seed = 1;
  Packing p = perturb(ideal, po);
  select_region(p, fit_container(p), RegionOptions{});
  return p;
}

Packing polydisperse_crop(const Material& m, double shell) {
  Packing p = read_packing(std::filesystem::path(PACKRELAX_SOURCE_DIR) / "data" / "poured_cylinder_10k_poly2.csv");
  UnitOptions u;
  u.unit = LengthUnit::Diameter;
  apply_units(p, u, *nominal_diameter_in_file_units(p, u), m);
  RegionOptions r;
  r.shell = shell;
  select_region(p, fit_container(p), r);
  return p;
}

Packing shipped_tomography_bed(const Material& m) {
  std::ifstream in = open_data("voropp_cylinder_tomo.csv");
  std::string line;
  std::getline(in, line);  // id,x,y,z,r
  Packing p;
  const double d = m.bead_diameter;
  while (std::getline(in, line)) {
    std::replace(line.begin(), line.end(), ',', ' ');
    std::istringstream ls(line);
    long long id;
    double x, y, z;
    if (!(ls >> id >> x >> y >> z)) continue;
    p.ids.push_back(id);
    p.centres.emplace_back(x * d, y * d, z * d);
  }
  p.nominal_diameter = d;
  select_region(p, fit_container(p), RegionOptions{});
  return p;
}

Packing perturbed_cylinder_packing(std::uint64_t seed) {
  const double d = Material::preset("acrylic").bead_diameter;
  std::ifstream in = open_data("voropp_pack_cylinder.txt");
  Packing ideal;
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream ls(line);
    std::int64_t id;
    double x, y, z;
    if (!(ls >> id >> x >> y >> z)) continue;
    if (z >= 8.5) continue;
    ideal.ids.push_back(id);
    ideal.centres.emplace_back(x * d, y * d, z * d);
    const double r = std::hypot(x, y);
    ideal.mobility.push_back(r <= 4.0 && z >= 1.5 && z <= 7.0 ? Mobility::Mobile : Mobility::Fixed);
  }
  ideal.nominal_diameter = d;
  ideal.source = "data/voropp_pack_cylinder.txt (z < 8.5 d)";
  PerturbOptions po;
  po.polydispersity = 0.02;
  po.position_noise = 0.001;
  po.seed = seed;
  return perturb(ideal, po);
}

std::size_t count_mobile(const Packing& p) {
  return static_cast<std::size_t>(std::count(p.mobility.begin(), p.mobility.end(), Mobility::Mobile));
}

implicit::ImplicitOptions bed_options() {
  implicit::ImplicitOptions o;
  o.target_force_ratio = 1e-10;
  o.friction_stage = implicit::FrictionStage::Off;
  return o;
}

void print_summary(const char* what, const implicit::ImplicitSummary& s, double wall, bool histories) {
  std::printf("%s: %s (%s) | %.2f s, outer %d, newton %d (polish passes %d, steps %d, failed %d) | force %.3e torque %.3e | "
              "%zu contacts, %zu sliding, frozen %zu+%zu\n",
              what, implicit::to_string(s.stop_reason), s.message.c_str(), wall, s.outer_iterations, s.newton_iterations,
              s.polish_passes, s.polish_iterations, s.failed_polish_passes, s.max_force_ratio, s.max_torque_ratio,
              s.n_contacts, s.n_sliding, s.frozen_rattlers.size(), s.frozen_few_contacts.size());
  if (s.patch_rounds > 0) std::printf("  local patches: %d rounds, %d spheres in all, %.2f s\n", s.patch_rounds, s.patch_spheres, s.seconds_patches);
  if (histories) {
    std::printf("  residual history:");
    for (const auto& r : s.residual_history) std::printf(" %.2e", r.ratio);
    std::printf("\n  polish terminations:");
    for (const auto& t : s.outer_steps)
      if (t.stage == implicit::Stage::Polish) std::printf(" %s", implicit::to_string(t.polish));
    std::printf("\n  polish residuals:");
    for (const auto& t : s.outer_steps)
      if (t.stage == implicit::Stage::Polish)
        for (double r : t.residuals) std::printf(" %.2e", r);
    std::printf("\n");
  }
  std::fflush(stdout);
}

implicit::ImplicitResult run_implicit(const char* what, const Packing& p, const Material& m,
                                      const implicit::ImplicitOptions& o, bool histories) {
  const auto t0 = std::chrono::steady_clock::now();
  auto r = implicit::relax_implicit(p, m, o);
  print_summary(what, r.summary, seconds_since(t0), histories);
  return r;
}

relax::HybridResult run_hybrid(const char* what, const Packing& p, const Material& m, double switch_ratio,
                               const implicit::ImplicitOptions& o, double patch_fraction, bool histories) {
  relax::HybridOptions ho;
  ho.patch_fraction = patch_fraction;
  ho.dem.stop.max_steps = 2'000'000;
  ho.dem.progress_every_seconds = 0;
  ho.dem.handle_signals = false;
  ho.implicit = o;
  ho.switch_ratio = switch_ratio;
  const auto t0 = std::chrono::steady_clock::now();
  auto r = relax::relax_hybrid(p, m, ho, nullptr);
  const double wall = seconds_since(t0);
  std::printf("  (DEM transient + implicit: %.2f s total, implicit stage %.2f s)\n", wall, r.implicit.summary.seconds_stage1);
  print_summary(what, r.implicit.summary, r.implicit.summary.seconds_stage1, histories);
  return r;
}

}  // namespace packrelax::beds
