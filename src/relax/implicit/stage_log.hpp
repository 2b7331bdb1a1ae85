#pragma once
// Internal to the implicit route: the record of the stages a solve runs through (ImplicitSummary::
// stages). A stage's residual_out is where the next one began (or the final residual).
#include <cmath>
#include <limits>
#include <vector>

#include "relax/implicit/bed.hpp"
#include "relax/implicit/summary.hpp"

namespace packrelax::implicit::detail {

class StageLog {
 public:
  explicit StageLog(std::vector<StageRecord>& records) : records_(records) {}

  // Opens a record for `stage` at residual r unless that stage is the open one; it starts with the
  // event of the last hand-over.
  void enter(Stage stage, double r) {
    if (open_ && records_.back().stage == stage) return;
    begin(stage, r);
    open_ = true;
    opened_ = Clock::now();
  }
  void count(int iterations) {
    if (open_) records_.back().iterations += iterations;
  }
  // Ends the open record (if any) with `why`; the next record starts with it.
  void hand_over(StageEvent why) {
    if (open_) {
      records_.back().ended = why;
      records_.back().seconds = since(opened_);
      open_ = false;
    }
    last_ = why;
  }
  // A finished stretch (a patch round, a transient pass); r_out NaN = where the next record begins.
  void add(Stage stage, double r_in, double r_out, int iterations, double seconds, StageEvent ended) {
    hand_over(last_);
    begin(stage, r_in);
    StageRecord& rec = records_.back();
    rec.residual_out = r_out;
    rec.iterations = iterations;
    rec.seconds = seconds;
    rec.ended = ended;
    last_ = ended;
  }
  // The solve ends at residual r.
  void finish(StageEvent why, double r) {
    hand_over(why);
    if (!records_.empty() && std::isnan(records_.back().residual_out)) records_.back().residual_out = r;
  }

 private:
  void begin(Stage stage, double r) {
    if (!records_.empty() && std::isnan(records_.back().residual_out)) records_.back().residual_out = r;
    StageRecord rec;
    rec.stage = stage;
    rec.started = last_;
    rec.residual_in = r;
    rec.residual_out = std::numeric_limits<double>::quiet_NaN();
    records_.push_back(rec);
  }

  std::vector<StageRecord>& records_;
  bool open_ = false;
  Clock::time_point opened_;
  StageEvent last_ = StageEvent::Start;
};

}  // namespace packrelax::implicit::detail
