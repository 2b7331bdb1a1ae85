#include "generate/pour.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numbers>
#include <unordered_map>

#include "explicit/dem.hpp"

namespace packrelax::generate {

namespace {

// Uniform double in [0, 1) from the top 53 bits: the same sequence on every platform for a seed
// (std::uniform_real_distribution is not specified bit for bit across standard libraries).
struct Uniform {
  explicit Uniform(std::uint64_t seed) : s(seed ^ 0x9E3779B97F4A7C15ull) {}
  double operator()() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }
  std::uint64_t next() {  // SplitMix64
    std::uint64_t z = (s += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  std::uint64_t s;
};

// Random sequential addition in the cylinder ρ ≤ rho_max, z ∈ [z_lo, z_hi]: sphere s (radius
// radii[s]) is rejected when its surface gap to an earlier one is below `gap`. Hash grid of cells of
// the largest pair distance 2 r_max + gap.
std::vector<Vec3> deposit(const std::vector<double>& radii, double rho_max, double z_lo, double z_hi, double gap,
                          Uniform& u) {
  const std::size_t n = radii.size();
  std::vector<Vec3> c;
  c.reserve(n);
  auto key = [&](std::int64_t i, std::int64_t j, std::int64_t k) {
    return (static_cast<std::uint64_t>(k) << 42) ^ (static_cast<std::uint64_t>(j + (1 << 20)) << 21) ^
           static_cast<std::uint64_t>(i + (1 << 20));
  };
  std::unordered_map<std::uint64_t, std::vector<std::uint32_t>> grid;
  const double cs = 2 * *std::max_element(radii.begin(), radii.end()) + gap;
  auto cell = [&](double q) { return static_cast<std::int64_t>(std::floor(q / cs)); };
  const std::int64_t max_tries = 200000;
  for (std::size_t s = 0; s < n; ++s) {
    bool placed = false;
    for (std::int64_t t = 0; t < max_tries && !placed; ++t) {
      // Uniform in the disc by rejection from the square (keeps the draw count per try fixed at 3).
      const double x = (2 * u() - 1) * rho_max, y = (2 * u() - 1) * rho_max, z = z_lo + u() * (z_hi - z_lo);
      if (x * x + y * y > rho_max * rho_max) continue;
      const Vec3 p(x, y, z);
      const std::int64_t ci = cell(x), cj = cell(y), ck = cell(z);
      bool free = true;
      for (std::int64_t a = ci - 1; a <= ci + 1 && free; ++a)
        for (std::int64_t b = cj - 1; b <= cj + 1 && free; ++b)
          for (std::int64_t k = ck - 1; k <= ck + 1 && free; ++k) {
            auto it = grid.find(key(a, b, k));
            if (it == grid.end()) continue;
            for (std::uint32_t q : it->second) {
              const double lim = radii[s] + radii[q] + gap;
              if ((c[q] - p).squaredNorm() < lim * lim) {
                free = false;
                break;
              }
            }
          }
      if (!free) continue;
      grid[key(ci, cj, ck)].push_back(static_cast<std::uint32_t>(c.size()));
      c.push_back(p);
      placed = true;
    }
    if (!placed)
      throw InputError("generate: the loose deposit could not place sphere " + std::to_string(s + 1) + " of " +
                       std::to_string(n) + " (lower --initial-packing-fraction)");
  }
  return c;
}

// Standard deviation of the standard normal truncated to [−t, t].
double truncated_normal_sd(double t) {
  const double phi = std::exp(-0.5 * t * t) / std::sqrt(2 * std::numbers::pi);
  return std::sqrt(1.0 - 2.0 * t * phi / std::erf(t / std::numbers::sqrt2));
}

}  // namespace

DiameterTruncation diameter_truncation() {
  // Fixed point of t = 3 c(t): c varies slowly (|dc/dt| < 0.03 near t = 3), so it converges fast.
  DiameterTruncation tr{3.0, truncated_normal_sd(3.0)};
  for (int k = 0; k < 100; ++k) {
    const double t = 3.0 * tr.c;
    if (t == tr.t) break;
    tr.t = t;
    tr.c = truncated_normal_sd(t);
  }
  return tr;
}

std::vector<double> draw_diameters(std::size_t n, double s, std::uint64_t seed) {
  if (!(std::isfinite(s) && s >= 0 && s < 1.0 / 3.0))
    throw InputError("generate: polydispersity must lie in [0, 1/3) (diameters d (1 ± 3S) > 0), got " +
                     std::to_string(s));
  std::vector<double> dia(n, 1.0);
  if (s == 0) return dia;
  const DiameterTruncation tr = diameter_truncation();
  Uniform u(seed ^ 0xD1B54A32D192ED03ull);  // a stream of its own: the deposit's draws do not depend on S
  // Box–Muller on the 53-bit uniforms (std::normal_distribution is not specified bit for bit); one
  // pair of uniforms per normal.
  auto normal = [&] {
    const double u1 = 1.0 - u(), u2 = u();  // u1 ∈ (0, 1]
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2 * std::numbers::pi * u2);
  };
  for (double& x : dia) {
    double g = normal();
    while (std::abs(g) > tr.t) g = normal();
    x = 1.0 + s * g / tr.c;
  }
  return dia;
}

nlohmann::json DiameterStats::to_json() const {
  return {{"mean_d", mean}, {"sd_over_mean", sd_over_mean}, {"min_d", min}, {"max_d", max}};
}

DiameterStats diameter_stats(const Packing& p) {
  DiameterStats st;
  if (p.radii.empty() || !(p.nominal_diameter > 0)) return st;
  const double n = static_cast<double>(p.radii.size());
  st.min = st.max = 2 * p.radii.front() / p.nominal_diameter;
  double sum = 0;
  for (double r : p.radii) {
    const double x = 2 * r / p.nominal_diameter;
    sum += x;
    st.min = std::min(st.min, x);
    st.max = std::max(st.max, x);
  }
  st.mean = sum / n;
  double ss = 0;
  for (double r : p.radii) ss += (2 * r / p.nominal_diameter - st.mean) * (2 * r / p.nominal_diameter - st.mean);
  st.sd_over_mean = p.radii.size() > 1 ? std::sqrt(ss / (n - 1)) / st.mean : 0.0;
  return st;
}

void PourOptions::validate() const {
  auto bad = [](const std::string& what) { throw InputError("generate: " + what); };
  if (n_spheres < 1) bad("need at least one sphere (N >= 1)");
  if (!(std::isfinite(polydispersity) && polydispersity >= 0 && polydispersity < 1.0 / 3.0))
    bad("polydispersity must lie in [0, 1/3) (diameters d (1 ± 3S) > 0), got " + std::to_string(polydispersity));
  if (!(std::isfinite(container_diameter) && container_diameter > 1.0 + 3 * polydispersity + 2 * deposit_gap))
    bad("container diameter must exceed the largest sphere diameter, (1 + 3 polydispersity) d, got " +
        std::to_string(container_diameter));
  material.validate();
  if (!(std::isfinite(stiffness_scale) && stiffness_scale > 0 && stiffness_scale <= 1))
    bad("stiffness scale must lie in (0, 1], got " + std::to_string(stiffness_scale));
  if (!(std::isfinite(initial_packing_fraction) && initial_packing_fraction > 0 && initial_packing_fraction <= 0.36))
    bad("initial packing fraction must lie in (0, 0.36] (random sequential addition jams near 0.38), got " +
        std::to_string(initial_packing_fraction));
  if (!(std::isfinite(deposit_gap) && deposit_gap >= 0 && deposit_gap < 1)) bad("deposit gap must lie in [0, 1) d");
  damping.validate();
  if (!(std::isfinite(dt_fraction) && dt_fraction > 0 && dt_fraction <= 0.5)) bad("dt fraction must lie in (0, 0.5]");
  if (!(std::isfinite(skin) && skin > 0 && skin < 1)) bad("skin must lie in (0, 1) d");
  if (!(std::isfinite(settle_kinetic) && settle_kinetic > 0)) bad("settle kinetic threshold must be > 0");
  if (!(std::isfinite(settle_switch_kinetic) && settle_switch_kinetic > 0)) bad("settle switch threshold must be > 0");
  if (!(std::isfinite(drag_time) && drag_time > 0)) bad("drag time must be > 0 (units of sqrt(d/g))");
  if (!(std::isfinite(settle_force_ratio) && settle_force_ratio > 0)) bad("settle force ratio must be > 0");
  if (check_every < 1) bad("check interval must be >= 1 step");
  if (max_steps < 1) bad("max steps must be >= 1");
  if (threads < 0) bad("threads must be >= 0");
}

std::string to_string(PourStop s) {
  switch (s) {
    case PourStop::Settled: return "settled";
    case PourStop::StepLimit: return "step_limit";
    case PourStop::Diverged: return "diverged";
  }
  return "?";
}

nlohmann::json PourSummary::to_json(const PourOptions& o) const {
  nlohmann::json j;
  j["settled"] = settled();
  j["stop_reason"] = to_string(stop);
  j["message"] = message;
  j["n_spheres"] = o.n_spheres;
  j["polydispersity"] = o.polydispersity;
  j["diameter_distribution"] =
      o.polydispersity > 0 ? "normal, mean 1 d, sd/mean = polydispersity, truncated (redrawn) at mean +- 3 sd"
                           : "monodisperse";
  j["diameters_written"] = diameters.to_json();
  j["seed"] = o.seed;
  j["container_diameter_d"] = o.container_diameter;
  j["bead_diameter_m"] = o.material.bead_diameter;
  j["pour_friction"] = o.material.friction;
  j["material"] = o.material.name;
  j["youngs_modulus_material_Pa"] = o.material.youngs_modulus;
  j["stiffness_scale"] = o.stiffness_scale;
  j["youngs_modulus_pour_Pa"] = pour_youngs_modulus;
  j["initial_packing_fraction"] = o.initial_packing_fraction;
  j["damping"] = {{"beta_n", o.damping.normal_ratio}, {"beta_t", o.damping.tangential_ratio},
                  {"reference_load_bead_weights", o.damping.reference_load}};
  j["drag_time_sqrt_d_over_g"] = o.drag_time;
  j["settle_phase_step"] = settle_phase_step;
  j["settle_criteria"] = {{"kinetic_per_sphere_over_mgd", o.settle_kinetic}, {"max_force_ratio", o.settle_force_ratio}};
  j["steps"] = steps;
  j["dt_s"] = dt;
  j["simulated_time_s"] = simulated_time;
  j["wall_seconds"] = wall_seconds;
  j["deposit_height_d"] = deposit_height;
  j["bed_height_d"] = bed_height;
  j["kinetic_per_sphere_over_mgd"] = kinetic_per_sphere;
  j["max_force_ratio"] = max_force_ratio;
  j["max_overlap_d"] = max_overlap;
  j["n_contacts"] = n_contacts;
  j["n_wall_contacts"] = n_wall_contacts;
  j["z_mean_sphere_sphere"] = z_mean;
  return j;
}

PourResult pour_cylinder(const PourOptions& opt, const PourProgressFn& progress, double progress_interval) {
  opt.validate();
  using clock = std::chrono::steady_clock;
  const auto t0 = clock::now();
  const double d = opt.material.bead_diameter;
  const double rc = 0.5 * opt.container_diameter * d;
  const double gap = opt.deposit_gap * d;
  std::vector<double> radii = draw_diameters(opt.n_spheres, opt.polydispersity, opt.seed);
  for (double& x : radii) x *= 0.5 * d;
  const double rmax = *std::max_element(radii.begin(), radii.end());
  // Column height for φ₀ over the container's cross-section (spheres of the mean diameter).
  const double v_sphere = std::numbers::pi * d * d * d / 6.0;
  const double h_col = static_cast<double>(opt.n_spheres) * v_sphere / (opt.initial_packing_fraction * std::numbers::pi * rc * rc);
  Uniform u(opt.seed);
  const double z_lo = rmax + gap;
  std::vector<Vec3> centres = deposit(radii, rc - rmax - gap, z_lo, z_lo + std::max(h_col, d), gap, u);

  Packing p;
  p.centres = centres;
  p.radii = radii;
  p.nominal_diameter = d;
  p.source = "generate";
  for (std::size_t i = 0; i < centres.size(); ++i) p.ids.push_back(static_cast<std::int64_t>(i + 1));
  p.mobility.assign(centres.size(), Mobility::Mobile);

  Material soft = opt.material;
  soft.youngs_modulus *= opt.stiffness_scale;
  dem::IntegratorOptions io;
  io.dt_fraction = opt.dt_fraction;
  io.skin = opt.skin;
  io.damping = opt.damping;
  io.threads = opt.threads;
  io.min_parallel_pairs = opt.min_parallel_pairs;
  io.radii = dem::RadiusPolicy::Measured;
  io.walls = {contact::Wall::floor(0.0), contact::Wall::cylinder(0.0, 0.0, rc)};
  dem::DemSystem s(p, soft, io);

  PourSummary sum;
  sum.dt = s.dt();
  sum.pour_youngs_modulus = soft.youngs_modulus;
  sum.deposit_height = (z_lo + h_col + rmax) / d;
  const double mgd = opt.material.bead_mass(d) * 9.81 * d;
  const double n = static_cast<double>(opt.n_spheres);
  const double t_fall = std::sqrt(2.0 * h_col / 9.81);
  auto last_report = t0;
  std::int64_t steps_at_report = 0;
  while (true) {
    const std::int64_t chunk = std::min(opt.check_every, opt.max_steps - s.steps());
    s.step(chunk);
    const double ke = s.kinetic_energy() / n / mgd;
    const dem::Residuals res = s.residuals();
    if (!std::isfinite(ke)) {
      sum.stop = PourStop::Diverged;
      sum.message = "the pour diverged (non-finite kinetic energy at step " + std::to_string(s.steps()) + ")";
      break;
    }
    sum.kinetic_per_sphere = ke;
    sum.max_force_ratio = res.max_force_ratio;
    if (sum.settle_phase_step < 0 && s.time() > t_fall && ke < opt.settle_switch_kinetic) {
      s.set_drag_time(opt.drag_time * std::sqrt(d / 9.81));
      sum.settle_phase_step = s.steps();
    }
    if (sum.settle_phase_step >= 0 && ke <= opt.settle_kinetic && res.max_force_ratio <= opt.settle_force_ratio) {
      sum.stop = PourStop::Settled;
      sum.message = "settled: <E_kin> = " + std::to_string(ke) + " m g d per sphere, max |F|/<Fc> = " +
                    std::to_string(res.max_force_ratio);
      break;
    }
    if (s.steps() >= opt.max_steps) {
      sum.stop = PourStop::StepLimit;
      sum.message = "not settled after " + std::to_string(s.steps()) + " steps: <E_kin> = " + std::to_string(ke) +
                    " m g d per sphere, max |F|/<Fc> = " + std::to_string(res.max_force_ratio);
      break;
    }
    const auto now = clock::now();
    const double since = std::chrono::duration<double>(now - last_report).count();
    if (progress && since >= progress_interval) {
      PourProgress pr;
      pr.step = s.steps();
      pr.simulated_time = s.time();
      pr.kinetic_per_sphere = ke;
      pr.max_force_ratio = res.max_force_ratio;
      pr.steps_per_second = static_cast<double>(s.steps() - steps_at_report) / since;
      // While the column is still falling the remaining time is estimated from the free-fall time of
      // its top (1.5 t_fall, measured to cover the impact transient); afterwards it is unknown.
      if (s.time() < 1.5 * t_fall && pr.steps_per_second > 0)
        pr.eta_seconds = (1.5 * t_fall - s.time()) / s.dt() / pr.steps_per_second;
      progress(pr);
      last_report = now;
      steps_at_report = s.steps();
    }
  }
  sum.steps = s.steps();
  sum.simulated_time = s.time();
  const dem::Residuals res = s.residuals();
  sum.n_contacts = res.n_contacts;
  sum.n_wall_contacts = res.n_wall_contacts;
  sum.z_mean = res.z_mean;
  sum.max_overlap = s.last_max_overlap() / d;

  PourResult out;
  out.packing = p;
  double top = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    out.packing.centres[i] = s.position(i);
    top = std::max(top, s.position(i).z() + radii[i]);
  }
  out.packing.mobility.clear();
  sum.bed_height = top / d;
  sum.diameters = diameter_stats(out.packing);
  sum.wall_seconds = std::chrono::duration<double>(clock::now() - t0).count();
  out.summary = sum;
  return out;
}

}  // namespace packrelax::generate
