#pragma once
// Barrier for the threads of one parallel region that meet many times per second (the DEM
// integrator's step loop: two meetings per step). A thread that arrives early spins briefly, then
// yields, then sleeps on a futex. OpenMP's own barrier spins much longer before it sleeps; on an
// oversubscribed machine (other processes on the cores) a thread spinning while its partner is
// descheduled on the same core turns each barrier into a scheduler time slice.
// Generation counter + arrival count; init() before the first wait(), by one thread, while no
// thread waits.
#include <atomic>
#include <cstdint>

namespace packrelax::util {

class StepBarrier {
 public:
  void init(std::uint32_t n);
  // Returns once all n threads have called wait() for this generation. n ≤ 1: returns at once.
  void wait();

 private:
  static constexpr int kSpins = 200;   // ~ a µs of pause
  static constexpr int kYields = 200;  // then up to ~ a few hundred µs of sched_yield
  void futex_wait(std::uint32_t expected);
  void futex_wake_all();
  std::uint32_t n_ = 1;
  alignas(64) std::atomic<std::uint32_t> count_{0};
  alignas(64) std::atomic<std::uint32_t> gen_{0};
  alignas(64) std::atomic<std::uint32_t> waiters_{0};
};

}  // namespace packrelax::util
