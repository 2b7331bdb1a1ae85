#pragma once
// Process-wide stop request by SIGINT/SIGTERM, for every route: a StopSignals guard installs the
// handlers for its lifetime, and the long loops poll stop_requested() at their checkpoints, so a
// run ends where it is (and writes what it reached) instead of the process dying mid-solve.
#include <atomic>

namespace packrelax::relax {

// Installs the SIGINT/SIGTERM handler that records the signal (the record is cleared on entry) for
// its lifetime, and restores the previous handlers. Nested guards are fine (the inner one restores
// the outer one's handler). An inactive guard (active = false) changes nothing.
class StopSignals {
 public:
  explicit StopSignals(bool active);
  ~StopSignals();
  StopSignals(const StopSignals&) = delete;
  StopSignals& operator=(const StopSignals&) = delete;

 private:
  bool active_;
  void (*old_int_)(int) = nullptr;
  void (*old_term_)(int) = nullptr;
};

// Whether a SIGINT/SIGTERM arrived since the innermost active guard was installed.
bool stop_requested();
// The signal that arrived (SIGINT or SIGTERM; the last one if several), 0 if none.
int stop_signal();

// The record itself, set by the handler (exposed for tests).
std::atomic<int>& interrupt_flag();

}  // namespace packrelax::relax
