// Robustness of the frictional implicit route from the input: the static-equilibrium suite's
// construction (frictional_beds.hpp, perturbed_cylinder_packing) at other perturbation seeds and
// friction coefficients, each converged with every mobile sphere balanced (recomputed by the
// balance oracle). A separate binary, test_relax_long, whose tests carry the ctest label `long`
// (ctest -LE long leaves them out).
#include <gtest/gtest.h>

#include <cstdint>
#include <cstdio>
#include <ostream>

#include "bed_expectations.hpp"
#include "frictional_beds.hpp"

using namespace packrelax;

namespace {

struct Case {
  double mu;
  std::uint64_t seed;
};
// GoogleTest prints the case by its values in test listings.
void PrintTo(const Case& c, std::ostream* os) { *os << "mu " << c.mu << ", seed " << c.seed; }

class SuiteConstruction : public ::testing::TestWithParam<Case> {};

}  // namespace

TEST_P(SuiteConstruction, ImplicitFromTheInputConvergesOnEveryMobileSphere) {
  Material m = Material::preset("acrylic");
  m.friction = GetParam().mu;
  const Packing p = beds::perturbed_cylinder_packing(GetParam().seed);
  char what[64];
  std::snprintf(what, sizeof what, "suite construction, seed %llu, mu %.2f", static_cast<unsigned long long>(GetParam().seed),
                GetParam().mu);
  const auto r = beds::run_implicit(what, p, m);
  beds::expect_converged(r);
  beds::expect_every_mobile_sphere_balanced(r.state);
}

// μ = 0.28 (acrylic) at seven seeds; μ = 0.1, 0.5, 1.0 at the suite's seed.
INSTANTIATE_TEST_SUITE_P(SeedsAndFrictions, SuiteConstruction,
                         ::testing::Values(Case{0.28, 1}, Case{0.28, 2}, Case{0.28, 3}, Case{0.28, 4}, Case{0.28, 5},
                                           Case{0.28, 6}, Case{0.28, 2024}, Case{0.1, 2024}, Case{0.5, 2024},
                                           Case{1.0, 2024}),
                         [](const ::testing::TestParamInfo<Case>& i) {
                           return "mu" + std::to_string(static_cast<int>(i.param.mu * 100 + 0.5)) + "_seed" +
                                  std::to_string(i.param.seed);
                         });
