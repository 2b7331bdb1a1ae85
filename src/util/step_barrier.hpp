#pragma once
// Barrier for the threads of one parallel region that meet many times per second (the DEM
// integrator's step loop: two meetings per step). A thread that arrives early spins for a bounded
// time, then sleeps on a futex until the last one arrives.
//
// Why not OpenMP's barrier: it spins far longer before it sleeps. On a machine whose cores are
// shared with other processes, a thread that spins while its partner waits for a core takes that
// core from the partner (or from the other process, which the scheduler then repays to it), and
// each barrier costs a scheduler time slice. Yielding (sched_yield) has the same cost: the core goes
// to the other process for its whole slice.
//
// The spin budget adapts, as in glibc's adaptive mutexes: a wait that ends while spinning keeps or
// grows it (the partners are on cores, spinning beats the futex's wake-up latency), a wait that has
// to sleep halves it (a partner is off its core: spinning only burns the core it needs). On an idle
// machine the waits end within the budget and nobody sleeps; on a busy one the budget falls to a
// few microseconds and the waiting thread gives its core up almost at once.
//
// Generation counter + arrival count. init() before the first wait(), by one thread, while no
// thread waits; a barrier re-made for every parallel region (the integrator's step() calls) carries
// the budget over through spin_budget() and init().
#include <atomic>
#include <cstdint>

namespace packrelax::util {

class StepBarrier {
 public:
  // Spin budget bounds, in pause instructions (one pause is ~10-40 ns, processor dependent).
  static constexpr std::uint32_t kMinSpins = 64;
  static constexpr std::uint32_t kMaxSpins = 1u << 14;

  // n threads; the spin budget to start from (clamped to [kMinSpins, kMaxSpins]).
  void init(std::uint32_t n, std::uint32_t spin_budget = kMaxSpins / 4);
  // Returns once all n threads have called wait() for this generation. n ≤ 1: returns at once.
  void wait();

  // The current spin budget, and the waits that had to sleep since init() (tests, benchmarks).
  std::uint32_t spin_budget() const { return spin_budget_.load(std::memory_order_relaxed); }
  std::uint64_t sleeps() const { return sleeps_.load(std::memory_order_relaxed); }

 private:
  void futex_wait(std::uint32_t expected);
  void futex_wake_all();
  std::uint32_t n_ = 1;
  alignas(64) std::atomic<std::uint32_t> count_{0};
  alignas(64) std::atomic<std::uint32_t> gen_{0};
  alignas(64) std::atomic<std::uint32_t> waiters_{0};
  alignas(64) std::atomic<std::uint32_t> spin_budget_{kMaxSpins / 4};
  std::atomic<std::uint64_t> sleeps_{0};
};

}  // namespace packrelax::util
