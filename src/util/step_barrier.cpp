#include "util/step_barrier.hpp"

#include <linux/futex.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <algorithm>
#include <climits>

namespace packrelax::util {

namespace {
inline void cpu_pause() {
#if defined(__x86_64__) || defined(__i386__)
  __builtin_ia32_pause();
#endif
}
}  // namespace

void StepBarrier::init(std::uint32_t n, std::uint32_t spin_budget) {
  n_ = n;
  spin_budget_.store(std::clamp(spin_budget, kMinSpins, kMaxSpins), std::memory_order_relaxed);
  count_.store(0, std::memory_order_relaxed);
  sleeps_.store(0, std::memory_order_relaxed);
}

void StepBarrier::wait() {
  if (n_ <= 1) return;
  const std::uint32_t g = gen_.load(std::memory_order_acquire);
  if (count_.fetch_add(1, std::memory_order_acq_rel) + 1 == n_) {
    count_.store(0, std::memory_order_relaxed);
    gen_.fetch_add(1, std::memory_order_seq_cst);
    if (waiters_.load(std::memory_order_seq_cst) > 0) futex_wake_all();
    return;
  }
  const std::uint32_t budget = spin_budget_.load(std::memory_order_relaxed);
  for (std::uint32_t k = 0; k < budget; ++k) {
    if (gen_.load(std::memory_order_acquire) != g) {
      // Arrived while spinning: the budget was enough; let it grow back towards the maximum.
      if (budget < kMaxSpins) spin_budget_.store(std::min(kMaxSpins, budget + budget / 8 + 1), std::memory_order_relaxed);
      return;
    }
    cpu_pause();
  }
  spin_budget_.store(std::max(kMinSpins, budget / 2), std::memory_order_relaxed);
  sleeps_.fetch_add(1, std::memory_order_relaxed);
  waiters_.fetch_add(1, std::memory_order_seq_cst);
  while (gen_.load(std::memory_order_seq_cst) == g) futex_wait(g);
  waiters_.fetch_sub(1, std::memory_order_seq_cst);
}

void StepBarrier::futex_wait(std::uint32_t expected) {
  static_assert(sizeof(std::atomic<std::uint32_t>) == sizeof(std::uint32_t));
  syscall(SYS_futex, reinterpret_cast<std::uint32_t*>(&gen_), FUTEX_WAIT_PRIVATE, expected, nullptr, nullptr, 0);
}

void StepBarrier::futex_wake_all() {
  syscall(SYS_futex, reinterpret_cast<std::uint32_t*>(&gen_), FUTEX_WAKE_PRIVATE, INT_MAX, nullptr, nullptr, 0);
}

}  // namespace packrelax::util
