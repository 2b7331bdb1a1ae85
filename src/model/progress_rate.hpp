#pragma once
// Rate and remaining-time estimate of a long solve, for its progress lines (explicit DEM steps,
// implicit pseudo-transient steps and outer iterations alike).
//
// A solve reports samples (wall time t_k [s], work counter n_k, residual ratio r_k > 0). Over the
// samples of the trailing window (t ≥ t_last − window_seconds, at least the last min_samples):
//   rate   = (n_last − n_first) / (t_last − t_first)                       [counter units / s]
//   slope  = least-squares slope b of ln r_k against t_k                    [1/s]
//   ETA    = (a + b t_last − ln target) / (−b)  when b < 0 and r_last > target  [s]
// with ln r ≈ a + b t the fitted line (its value at t_last, not the last sample: an oscillating
// residual would make the ETA jump by its amplitude from one line to the next).
// A residual that is not falling over the window (b ≥ 0) has no estimate; one already at or below
// the target has ETA 0 (the solve is waiting for its other criteria, or for its hold count).
// Why a fit over a window rather than the last two samples: the DEM residual oscillates by factors
// of 2–10 between checks, so a two-point rate swings between "?" and "0 s" from line to line.
#include <cstdint>
#include <deque>
#include <string>

namespace packrelax {

struct ProgressEstimate {
  double rate_per_second = 0;  // counter units per wall second over the window (0: unknown)
  double eta_seconds = -1;     // < 0: unknown (residual not falling); 0: at or below the target
  bool at_target = false;
};

class ProgressRate {
 public:
  explicit ProgressRate(double window_seconds = 30.0, int min_samples = 3);
  // Records a sample; non-finite or non-positive ratios are kept out of the fit (the counter
  // still counts towards the rate).
  void add(double wall_seconds, std::int64_t counter, double ratio);
  ProgressEstimate estimate(double target_ratio) const;
  void clear() { samples_.clear(); }

 private:
  struct Sample {
    double t;
    std::int64_t n;
    double r;
  };
  double window_;
  int min_samples_;
  std::deque<Sample> samples_;
};

// "0.4s", "12s", "3.4min", "2.1h", "at target" or "?" — the ETA column of a progress line.
std::string format_eta(const ProgressEstimate& e);

}  // namespace packrelax
