#pragma once
// `generate`: a poured packing in a vertical cylinder with a flat floor, by DEM (explicit/dem.hpp with
// the container walls of contact/hertz_mindlin.hpp: one law for sphere–sphere and sphere–wall).
//
// Protocol (reproducible for a seed, and independent of the thread count):
//   0. Diameters: D_i = d (monodisperse, polydispersity S = 0) or, for S > 0, D_i = d (1 + S g_i/c)
//      with g_i a standard normal redrawn until |g_i| ≤ t, where t solves t = 3 c(t) and c(t) is
//      the standard deviation of the standard normal truncated at ±t (t ≈ 2.954, c ≈ 0.9848): every
//      D_i lies within d (1 ± 3S), the distribution has mean d and sd/mean exactly S
//      (draw_diameters). They come from their own random stream of the seed, so the deposit's draws
//      do not depend on S. d is the material's bead diameter (the mean diameter).
//   1. Loose deposit: N centres by random sequential addition (uniform in the cylinder, rejected if
//      the surface gap to an earlier sphere is below gap · d) at packing fraction φ₀ (default 0.30,
//      below RSA jamming ≈ 0.38; counted with the volume of the mean diameter: ⟨D³⟩ = d³(1 + 3S²),
//      0.12 % more at S = 0.02) in a column above the floor. Spheres start at rest.
//   2. Pour: everything falls under gravity, each sphere with its own radius and mass
//      (dem::RadiusPolicy::Measured); Hertz–Mindlin with the material's μ (the "pour friction",
//      the main control of the final density: lower friction packs denser), damping as in the
//      relaxation (β_n = 1, β_t = 0.5), walls of the same material.
//   3. Settle: once the bed has formed (t > t_fall = √(2 H₀/g), the free-fall time of the column top,
//      and ⟨E_kin⟩ per sphere < settle_switch_kinetic · m g d) a background viscous drag with time
//      constant τ = drag_time · √(d/g) (DEM option drag_time) is switched on. Without it spheres on the
//      floor and the free surface keep rolling (pure rolling dissipates nothing) and set off small
//      avalanches for millions of steps (measured: 500 spheres still at 10⁻⁸–10⁻⁴ m g d after 2·10⁶
//      steps; a Cundall-type local damping ∝ |F| does not stop them: a rolling sphere has F = 0). The drag
//      vanishes at rest, so it never changes a static state.
//   4. Stop when at rest: ⟨E_kin⟩ per sphere ≤ settle_kinetic · m g d (default 10⁻⁶: mean speed
//      ≈ 1.4·10⁻³ √(g d)) and max_i |F_i| / ⟨|F_c|⟩ ≤ settle_force_ratio (default 0.1; net force with
//      gravity, walls included), checked every `check_every` steps; or at max_steps (then `settled` is
//      false and the caller must say so). These defaults mean "the bed no longer flows"; they are not a
//      static equilibrium. Spheres without rolling resistance keep creeping into more stable pockets
//      for a long time (measured, 500 spheres: ⟨E_kin⟩ ≤ 10⁻⁸ m g d with max ratio ≤ 2·10⁻² took ~10⁶
//      steps, ~4× the default criteria, whatever the drag); the relaxation of `relax`/`run` brings the
//      mobile region to a true static state with the real stiffness.
// Stiffness: the pour runs with Young's modulus × stiffness_scale (default 0.01). The time step scales
// as E^{-1/2}, so the pour needs 10× fewer steps; the overlaps under gravity scale as E^{-2/3} and stay
// ~10⁻⁴ d at the floor of a 20 d bed — an order of magnitude below the 10⁻³ d position noise of
// tomography (and of `perturb`). The packing that comes out is only geometry: any later relaxation uses
// the real material. The stiffness used is recorded in the summary.
// Output: centres in metres, axis at (0, 0), floor at z = 0 (so the file in units of d has the floor at
// 0 and the axis at the origin), each sphere's own radius D_i/2, ids 1..N in deposit order.
//
// A polydisperse pour read at the nominal (mean) diameter d — as the relaxation reads a tomography
// packing — has overlaps: touching spheres i, j sit at |x_i − x_j| ≈ (D_i + D_j)/2, so the overlap
// at d is d − (D_i + D_j)/2, normal with sd S d/√2; the half of the contacts where it is positive
// overlap by S d/√π ≈ 0.56 S d on average (≈ 0.011 d at S = 0.02), and never by more than 3 S d
// (the truncation) plus the elastic overlap.
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "contact/hertz_mindlin.hpp"
#include "model/material.hpp"
#include "model/packing.hpp"

namespace packrelax::generate {

struct PourOptions {
  std::size_t n_spheres = 10000;
  double polydispersity = 0.0;           // S: sd/mean of the diameters, in [0, 1/3) (0 = monodisperse)
  double container_diameter = 22.0;      // inner diameter of the cylinder, in d
  Material material = Material::preset("acrylic");  // material.friction is the pour friction μ
  double stiffness_scale = 0.01;         // E during the pour = stiffness_scale · material E
  double initial_packing_fraction = 0.30;  // φ₀ of the loose deposit
  double deposit_gap = 0.02;             // minimum surface gap of the deposit, in d
  std::uint64_t seed = 1;
  contact::DampingOptions damping;       // defaults as in the relaxation
  double dt_fraction = 0.15;             // of the Rayleigh time (at the pour stiffness)
  double skin = 0.25;                    // Verlet skin in d (falling spheres: fewer rebuilds)
  double drag_time = 0.5;                // τ of the settling phase's drag, in units of √(d/g)
  double settle_switch_kinetic = 1e-5;   // ⟨E_kin⟩ per sphere / (m g d) that starts the settling phase
  double settle_kinetic = 1e-6;          // ⟨E_kin⟩ per sphere / (m g d)
  double settle_force_ratio = 0.1;       // max_i |F_i| / ⟨|F_c|⟩
  std::int64_t check_every = 500;        // steps between checks
  std::int64_t max_steps = 2'000'000;
  int threads = 1;
  std::size_t min_parallel_pairs = 4096;  // below this many listed pairs the DEM runs serially (as dem's default)
  // Throws InputError naming the bad field (N < 1, S ∉ [0, 1/3), diameter too small for the largest
  // sphere, φ₀ ∉ (0, 0.36], …).
  void validate() const;
};

// Diameters of a packing's spheres (from its radii), in units of its nominal diameter.
struct DiameterStats {
  double mean = 0, sd_over_mean = 0, min = 0, max = 0;  // sd: sample standard deviation (n − 1)
  nlohmann::json to_json() const;
};
DiameterStats diameter_stats(const Packing& packing);

// The N diameters of step 0 of the protocol, in units of the mean diameter d (all exactly 1 for S = 0).
// Throws InputError for S ∉ [0, 1/3).
std::vector<double> draw_diameters(std::size_t n, double polydispersity, std::uint64_t seed);
// t and c of step 0: g is redrawn beyond ±t, and D = d (1 + S g / c).
struct DiameterTruncation {
  double t = 0, c = 0;
};
DiameterTruncation diameter_truncation();

enum class PourStop : std::uint8_t { Settled, StepLimit, Diverged };
std::string to_string(PourStop s);

struct PourSummary {
  PourStop stop = PourStop::StepLimit;
  bool settled() const { return stop == PourStop::Settled; }
  std::string message;
  std::int64_t steps = 0;
  double simulated_time = 0;      // [s]
  std::int64_t settle_phase_step = -1;  // step at which the drag was switched on (-1: never)
  double dt = 0;                  // [s]
  double wall_seconds = 0;
  double deposit_height = 0;      // height of the loose column [d]
  double bed_height = 0;          // highest sphere top after the pour [d]
  double kinetic_per_sphere = 0;  // ⟨E_kin⟩ / (m g d) at the end
  double max_force_ratio = 0;     // at the end
  double max_overlap = 0;         // largest sphere–sphere overlap at the end [d]
  std::int64_t n_contacts = 0, n_wall_contacts = 0;
  double z_mean = 0;              // contacts per sphere (sphere–sphere only)
  DiameterStats diameters;        // of the spheres written
  double pour_youngs_modulus = 0; // [Pa]
  nlohmann::json to_json(const PourOptions& options) const;
};

struct PourProgress {
  std::int64_t step = 0;
  double simulated_time = 0, kinetic_per_sphere = 0, max_force_ratio = 0, steps_per_second = 0;
  double eta_seconds = -1;  // < 0: unknown (settling phase)
};
using PourProgressFn = std::function<void(const PourProgress&)>;

struct PourResult {
  Packing packing;
  PourSummary summary;
};

// Throws InputError for invalid options.
PourResult pour_cylinder(const PourOptions& options, const PourProgressFn& progress = {},
                         double progress_interval_seconds = 2.0);

}  // namespace packrelax::generate
