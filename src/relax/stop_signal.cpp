#include "relax/stop_signal.hpp"

#include <csignal>

namespace packrelax::relax {

namespace {
std::atomic<int> g_interrupt{0};
extern "C" void on_signal(int sig) { g_interrupt.store(sig); }
}  // namespace

std::atomic<int>& interrupt_flag() { return g_interrupt; }

bool stop_requested() { return g_interrupt.load() != 0; }

int stop_signal() { return g_interrupt.load(); }

StopSignals::StopSignals(bool active) : active_(active) {
  if (!active_) return;
  g_interrupt.store(0);
  old_int_ = std::signal(SIGINT, on_signal);
  old_term_ = std::signal(SIGTERM, on_signal);
}

StopSignals::~StopSignals() {
  if (!active_) return;
  std::signal(SIGINT, old_int_);
  std::signal(SIGTERM, old_term_);
}

}  // namespace packrelax::relax
