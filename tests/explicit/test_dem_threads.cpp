// The integrator's threading: the step barrier (util/step_barrier.hpp) under more threads than
// cores, the team-or-one-thread choice of step() (IntegratorOptions::adapt_threads), and the pair
// properties reported for a system whose Verlet list never held a pair.
#include <gtest/gtest.h>

#include <omp.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <vector>

#include "explicit/dem.hpp"
#include "fcc_block.hpp"
#include "util/step_barrier.hpp"

using namespace packrelax;
using namespace packrelax::dem;

namespace {

constexpr double kD = 1.59e-3;

// A perturbed FCC block (nc³ cells) with a fixed outer layer.
Packing block(int nc, unsigned seed) { return packrelax::testing::fcc_block(nc, kD, 0.003, seed, "block"); }

}  // namespace

// Every thread sees every other thread's write of a round after the barrier, round after round, with
// more threads than this machine has cores (the waits then end in the futex sleep, not the spin).
TEST(StepBarrier, OrdersTheRoundsOfOversubscribedThreads) {
  constexpr int kThreads = 5, kRounds = 4000;
  util::StepBarrier bar;
  std::vector<std::atomic<int>> slot(kThreads);
  std::atomic<int> wrong{0};
  const auto t0 = std::chrono::steady_clock::now();
#pragma omp parallel num_threads(kThreads)
  {
#pragma omp single
    bar.init(static_cast<std::uint32_t>(omp_get_num_threads()));
    const int tid = omp_get_thread_num(), n = omp_get_num_threads();
    for (int r = 1; r <= kRounds; ++r) {
      slot[tid].store(r, std::memory_order_relaxed);
      bar.wait();
      for (int q = 0; q < n; ++q)
        if (slot[q].load(std::memory_order_relaxed) != r) wrong.fetch_add(1);
      bar.wait();  // nobody writes round r + 1 before everyone has read round r
    }
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(wrong.load(), 0);
  EXPECT_GE(bar.spin_budget(), util::StepBarrier::kMinSpins);
  EXPECT_LE(bar.spin_budget(), util::StepBarrier::kMaxSpins);
  // 8 000 barriers of 5 threads on (at most) 2 cores: a barrier that burnt a scheduler time slice
  // (~4 ms) per wait would take over 30 s.
  EXPECT_LT(seconds, 20.0) << bar.sleeps() << " sleeps";
  std::printf("%d rounds x 2 barriers, %d threads: %.3f s, %llu sleeps, final spin budget %u\n", kRounds, kThreads, seconds,
              static_cast<unsigned long long>(bar.sleeps()), bar.spin_budget());
}

// step() may run a call on the team or on one thread (adapt_threads); either way the trajectory is
// the one of one thread, bit for bit, over many calls (each call is one measurement of the choice).
TEST(DemThreads, AdaptiveTeamOrOneThreadKeepsTheTrajectory) {
  const Packing p = block(4, 21);
  const Material m = Material::preset("acrylic");
  auto run = [&](int threads, bool adapt) {
    IntegratorOptions o;
    o.threads = threads;
    o.min_parallel_pairs = 0;
    o.adapt_threads = adapt;
    DemSystem s(p, m, o);
    for (int c = 0; c < 60; ++c) s.step(50);
    std::vector<double> out;
    for (std::size_t i = 0; i < p.size(); ++i)
      for (int k = 0; k < 3; ++k) out.push_back(s.position(i)[k]), out.push_back(s.velocity(i)[k]), out.push_back(s.spin(i)[k]);
    return out;
  };
  const auto one = run(1, true);
  EXPECT_EQ(run(2, false), one);
  EXPECT_EQ(run(2, true), one);
  EXPECT_EQ(run(3, true), one);
}

// A system whose spheres are all far apart lists no pair: the reported pair properties are those of
// two mobile spheres of its radius (finite, positive), not a read past an empty table.
TEST(DemThreads, PairPropertiesWithoutAnyListedPair) {
  Packing p;
  p.centres = {Vec3(0, 0, 0), Vec3(10 * kD, 0, 0), Vec3(0, 10 * kD, 0)};
  p.mobility = {Mobility::Mobile, Mobility::Mobile, Mobility::Fixed};
  p.nominal_diameter = kD;
  const Material m = Material::preset("acrylic");
  DemSystem s(p, m, IntegratorOptions{});
  ASSERT_EQ(s.n_listed_pairs(), 0u);
  const contact::PairProperties& pp = s.mobile_pair_properties();
  EXPECT_GT(pp.kn, 0);
  EXPECT_TRUE(std::isfinite(pp.kn));
  EXPECT_DOUBLE_EQ(pp.radius_i, 0.5 * kD);
  EXPECT_DOUBLE_EQ(pp.radius_j, 0.5 * kD);
  EXPECT_EQ(s.contact_count(0), 0);
  EXPECT_EQ(s.id(1), 2);
}
