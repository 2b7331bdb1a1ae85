#include "fcc_block.hpp"

#include <cmath>
#include <random>

namespace packrelax::testing {

Packing fcc_block(int nc, double diameter, double noise, unsigned seed, const std::string& source) {
  const double a = std::sqrt(2.0) * diameter;
  const Vec3 basis[4] = {{0, 0, 0}, {0.5, 0.5, 0}, {0.5, 0, 0.5}, {0, 0.5, 0.5}};
  Packing p;
  std::mt19937 rng(seed);
  std::normal_distribution<double> nd(0.0, noise * diameter);
  for (int i = 0; i < nc; ++i)
    for (int j = 0; j < nc; ++j)
      for (int k = 0; k < nc; ++k)
        for (const Vec3& b : basis) {
          Vec3 x = a * (Vec3(i, j, k) + b);
          const Vec3 c = x / a;
          const bool fixed = c.minCoeff() < 0.6 || c.maxCoeff() > nc - 1.0;
          if (!fixed) x += Vec3(nd(rng), nd(rng), nd(rng));
          p.centres.push_back(x);
          p.mobility.push_back(fixed ? Mobility::Fixed : Mobility::Mobile);
          p.ids.push_back(static_cast<std::int64_t>(p.ids.size() + 1));
        }
  p.nominal_diameter = diameter;
  p.source = source;
  return p;
}

}  // namespace packrelax::testing
