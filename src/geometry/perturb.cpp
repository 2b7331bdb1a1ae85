#include "geometry/perturb.hpp"

#include <cmath>
#include <numbers>
#include <sstream>

#include "model/types.hpp"

namespace packrelax {
namespace {

// SplitMix64 step: decorrelates the two stream seeds derived from one user seed.
std::uint64_t splitmix64(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ULL;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ULL;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBULL;
  return x ^ (x >> 31);
}

std::string fmt(double v) {
  std::ostringstream os;
  os.precision(6);
  os << v;
  return os.str();
}

}  // namespace

double NormalSource::operator()() {
  if (has_spare_) {
    has_spare_ = false;
    return spare_;
  }
  // Uniforms on (0, 1]: u1 must not be 0 for the logarithm.
  constexpr double scale = 1.0 / 9007199254740992.0;  // 2^-53
  const double u1 = (static_cast<double>(engine_() >> 11) + 1.0) * scale;
  const double u2 = static_cast<double>(engine_() >> 11) * scale;
  const double r = std::sqrt(-2.0 * std::log(u1));
  const double t = 2.0 * std::numbers::pi * u2;
  spare_ = r * std::sin(t);
  has_spare_ = true;
  return r * std::cos(t);
}

void PerturbOptions::validate() const {
  if (!(std::isfinite(polydispersity) && polydispersity >= 0))
    throw InputError("perturb: the polydispersity S must be a finite number ≥ 0 (got " + fmt(polydispersity) + ")");
  if (!(std::isfinite(position_noise) && position_noise >= 0))
    throw InputError("perturb: the position noise E must be a finite number ≥ 0 (got " + fmt(position_noise) + ")");
  if (!(std::isfinite(truncation) && truncation >= 1))
    throw InputError("perturb: the radius truncation must be ≥ 1 standard deviation (got " + fmt(truncation) + ")");
  if (!(polydispersity * truncation < 1))
    throw InputError("perturb: polydispersity " + fmt(polydispersity) + " with truncation at " + fmt(truncation) +
                     " standard deviations allows radii ≤ 0; use S < " + fmt(1.0 / truncation));
}

std::string PerturbSummary::describe() const {
  std::ostringstream os;
  os.precision(4);
  os << "perturbed: mean radius " << mean_radius << " (packing length units), radius spread " << radius_spread
     << ", displacement mean " << mean_displacement << " d, rms " << rms_displacement << " d, max "
     << max_displacement << " d";
  return os.str();
}

Packing perturb(const Packing& ideal, const PerturbOptions& o, PerturbSummary* summary) {
  o.validate();
  const double d = ideal.nominal_diameter;
  if (!(std::isfinite(d) && d > 0))
    throw InputError("perturb: the packing's nominal diameter must be positive (got " + fmt(d) + ")");
  Packing out = ideal;
  const std::size_t n = ideal.size();
  NormalSource radius_noise(splitmix64(o.seed));
  NormalSource centre_noise(splitmix64(o.seed ^ 0xA5A5A5A5DEADBEEFULL));
  const double sigma = o.position_noise * d * (o.jitter == JitterModel::Isotropic ? 1.0 / std::sqrt(3.0) : 1.0);

  out.radii.resize(n);
  double rsum = 0, rsum2 = 0, dsum = 0, dsum2 = 0, dmax = 0;
  for (std::size_t k = 0; k < n; ++k) {
    double g = radius_noise();
    while (std::abs(g) > o.truncation) g = radius_noise();
    out.radii[k] = 0.5 * d * (1.0 + o.polydispersity * g);
    const Vec3 dx(sigma * centre_noise(), sigma * centre_noise(), sigma * centre_noise());
    out.centres[k] = ideal.centres[k] + dx;
    const double rr = out.radii[k] / (0.5 * d);
    rsum += rr;
    rsum2 += rr * rr;
    const double dl = dx.norm() / d;
    dsum += dl;
    dsum2 += dl * dl;
    dmax = std::max(dmax, dl);
  }
  if (summary != nullptr) {
    const double nn = static_cast<double>(n);
    *summary = PerturbSummary{};
    if (n > 0) {
      summary->mean_radius = 0.5 * d * rsum / nn;
      summary->radius_spread = n > 1 ? std::sqrt(std::max(0.0, (rsum2 - rsum * rsum / nn) / (nn - 1))) : 0.0;
      summary->mean_displacement = dsum / nn;
      summary->rms_displacement = std::sqrt(dsum2 / nn);
      summary->max_displacement = dmax;
    }
  }
  return out;
}

}  // namespace packrelax
