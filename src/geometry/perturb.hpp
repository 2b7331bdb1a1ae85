#pragma once
// Perturbation: turns an ideal packing into a tomography-like input (paper §II–IV: ~2 %
// polydispersity, ~0.1 % d position noise) so tests and benchmarks start from realistic states.
//
//   radii     r_i = (d/2)(1 + S g_i),  g_i ~ N(0, 1) truncated to |g_i| ≤ `truncation` by redrawing,
//             so r_i > 0 is guaranteed by validate() (S·truncation < 1). With the default
//             truncation 4 the spread of r/(d/2) is S·0.99893 (the truncated-normal factor
//             √(1 − 2tφ(t)/(2Φ(t) − 1)) at t = 4) and the mean stays d/2.
//   centres   PerCoordinate (default): x_i += E d (g_x, g_y, g_z), each g ~ N(0, 1) untruncated —
//             the usual model of a tomography error per axis; the displacement length then has
//             rms √3 E d. Isotropic: the same Gaussian scaled by 1/√3, so the displacement length
//             has rms E d.
//
// Reproducibility: two std::mt19937_64 streams, one for radii and one for centres, seeded from
// `seed` by SplitMix64, so changing S does not change the jitter (and vice versa). Normals are
// made by our own Box–Muller transform on 53-bit uniforms rather than std::normal_distribution,
// whose algorithm the standard leaves to the library: the output is the same on every platform.
#include <cstdint>
#include <random>
#include <string>

#include "model/packing.hpp"

namespace packrelax {

enum class JitterModel : std::uint8_t { PerCoordinate, Isotropic };

struct PerturbOptions {
  double polydispersity = 0.0;   // S: relative standard deviation of the radius (≥ 0)
  double position_noise = 0.0;   // E: standard deviation of the jitter in units of d (≥ 0)
  JitterModel jitter = JitterModel::PerCoordinate;
  double truncation = 4.0;       // radius normals are redrawn beyond ±truncation (≥ 1)
  std::uint64_t seed = 1;

  // Throws InputError: S or E negative or not finite, truncation < 1, or S·truncation ≥ 1
  // (a radius could reach zero).
  void validate() const;
};

struct PerturbSummary {
  double mean_radius = 0;        // [m]
  double radius_spread = 0;      // sample standard deviation of r / (d/2)
  double mean_displacement = 0;  // mean |Δx| / d
  double rms_displacement = 0;   // √⟨|Δx|²⟩ / d
  double max_displacement = 0;   // max |Δx| / d
  std::string describe() const;
};

// A copy of `ideal` with perturbed centres and radii (`radii` is always filled; ids, mobility,
// nominal_diameter and source are kept). Throws InputError when nominal_diameter ≤ 0 or the
// options are invalid.
Packing perturb(const Packing& ideal, const PerturbOptions& options, PerturbSummary* summary = nullptr);

// The Gaussian generator used above, exposed for tests and for other reproducible noise.
class NormalSource {
 public:
  explicit NormalSource(std::uint64_t seed) : engine_(seed) {}
  double operator()();  // one N(0, 1) sample
 private:
  std::mt19937_64 engine_;
  double spare_ = 0;
  bool has_spare_ = false;
};

}  // namespace packrelax
