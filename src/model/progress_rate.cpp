#include "model/progress_rate.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace packrelax {

ProgressRate::ProgressRate(double window_seconds, int min_samples)
    : window_(window_seconds > 0 ? window_seconds : 30.0), min_samples_(std::max(2, min_samples)) {}

void ProgressRate::add(double wall_seconds, std::int64_t counter, double ratio) {
  samples_.push_back({wall_seconds, counter, ratio});
  // Drop samples older than the window, but keep min_samples_ of them (a slow solve that reports
  // once a minute still gets a fit).
  while (static_cast<int>(samples_.size()) > min_samples_ && samples_.front().t < wall_seconds - window_)
    samples_.pop_front();
}

ProgressEstimate ProgressRate::estimate(double target_ratio) const {
  ProgressEstimate e;
  if (samples_.empty()) return e;
  const Sample& last = samples_.back();
  if (samples_.size() >= 2) {
    const double span = last.t - samples_.front().t;
    if (span > 0) e.rate_per_second = static_cast<double>(last.n - samples_.front().n) / span;
  }
  if (std::isfinite(last.r) && last.r > 0 && last.r <= target_ratio) {
    e.at_target = true;
    e.eta_seconds = 0;
    return e;
  }
  // Least squares of ln r on t over the usable samples (centred sums, for round-off).
  double st = 0, sl = 0;
  int m = 0;
  for (const Sample& s : samples_)
    if (std::isfinite(s.r) && s.r > 0) {
      st += s.t;
      sl += std::log(s.r);
      ++m;
    }
  if (m < min_samples_ || !(std::isfinite(last.r) && last.r > 0) || !(target_ratio > 0)) return e;
  const double tm = st / m, lm = sl / m;
  double stt = 0, stl = 0;
  for (const Sample& s : samples_)
    if (std::isfinite(s.r) && s.r > 0) {
      stt += (s.t - tm) * (s.t - tm);
      stl += (s.t - tm) * (std::log(s.r) - lm);
    }
  if (!(stt > 0)) return e;
  const double slope = stl / stt;
  if (!(slope < 0)) return e;
  // From the fitted line at t_last, not from the last sample: an oscillating residual would make the
  // ETA jump by the oscillation's amplitude from one line to the next.
  const double ln_fit = lm + slope * (last.t - tm);
  e.eta_seconds = std::max(0.0, (ln_fit - std::log(target_ratio)) / -slope);
  return e;
}

std::string format_eta(const ProgressEstimate& e) {
  if (e.at_target) return "at target";
  if (!(e.eta_seconds >= 0) || !std::isfinite(e.eta_seconds)) return "?";
  char buf[32];
  if (e.eta_seconds < 10)
    std::snprintf(buf, sizeof buf, "%.1fs", e.eta_seconds);
  else if (e.eta_seconds < 120)
    std::snprintf(buf, sizeof buf, "%.0fs", e.eta_seconds);
  else if (e.eta_seconds < 7200)
    std::snprintf(buf, sizeof buf, "%.1fmin", e.eta_seconds / 60);
  else
    std::snprintf(buf, sizeof buf, "%.1fh", e.eta_seconds / 3600);
  return buf;
}

}  // namespace packrelax
