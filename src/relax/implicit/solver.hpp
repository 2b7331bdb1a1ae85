#pragma once
// Internal to the implicit route: the solver of stage 1 and its driver, ImplicitSolver::run_stage1,
// which lists the stages and the fallback chain in one place (relax/implicit/implicit.hpp describes
// the method).
#include <limits>
#include <optional>
#include <sstream>

#include "model/progress_rate.hpp"
#include "relax/implicit/context.hpp"
#include "relax/implicit/dem_settle.hpp"
#include "relax/implicit/lagged_newton.hpp"
#include "relax/implicit/patches.hpp"
#include "relax/implicit/polish.hpp"
#include "relax/implicit/stage_log.hpp"
#include "relax/implicit/transient.hpp"

namespace packrelax::implicit::detail {

// Whether the outer loop is still improving: a 0.1 % gain of the best true residual (the stall
// test), and a 10 % gain (the freeze test near balance: a residual wiggling by 0.1 % around a sphere
// that cannot be balanced is not progress).
struct StallTracker {
  double best = std::numeric_limits<double>::infinity();
  int no_improve = 0;
  double best_progress = std::numeric_limits<double>::infinity();
  int no_progress = 0;
  void update(double r);
  void reset() { *this = StallTracker{}; }
};

// When the outer loop polishes instead of taking lagged steps.
struct PolishSchedule {
  bool polishing = false;
  int slow_count = 0;  // successive outer iterations that contracted by less than polish.contraction
  int cooldown = 0;    // lagged iterations left before the polish may start again
  double prev_r = 0;   // the previous outer iteration's true residual
  void reset() { *this = PolishSchedule{}; }
};

class ImplicitSolver {
 public:
  // The options must be validated and the packing must have its mobility selected.
  ImplicitSolver(const Packing& packing, const Material& material, const ImplicitOptions& options,
                 const TangentialHistory* carry_over);
  ImplicitResult solve();

 private:
  void run_stage1();
  // The stages and the hand-overs between them.
  bool try_patch_round(StageEvent why);
  void run_history_polish();
  void return_to_polished_state();
  void run_settle();
  DemSettleEnd settle_passes(double goal);
  void record_settle_pass(double ratio_in, const DemSettleOutcome& o);
  struct SettleCheck {
    std::vector<bool> moved;   // the active spheres on ≥ 3 contacts
    double ratio = 0;          // their max ratio
    std::size_t squeezed = 0;  // active spheres on ≤ 2 contacts above the tightened ceiling
    bool balanced = false;
    double mean_force = 0;     // the bed's ⟨|F_c|⟩, the unit of the passes' ratios
  };
  SettleCheck settle_check(double goal);
  void freeze_settled();
  bool try_settle_tail();
  void tighten_ceiling();
  void run_transient(double switch_ratio, bool record_start);
  void restart_transient();
  bool freeze(bool near_balance);
  bool polish_due(double r);
  void polish_pass(double lambda, double r);
  bool lagged_iteration(double lambda, double r);
  // ImplicitOptions::max_ratio_growth: the ceiling from the starting ratio, and undoing a stage above it.
  void set_ceiling();
  bool revert_above_ceiling(const BedSnapshot& before, double lambda);
  // The outer loop's bookkeeping.
  double evaluate_reference(double lambda);
  void report_outer(double r);
  void next_load_step();
  void finish(StopReason why);

  const ImplicitOptions& opt_;
  ImplicitResult res_;
  BedState bed_;
  SolveContext ctx_;
  StageLog log_;
  TransientPath transient_;
  LaggedNewton lagged_;
  PolishStage polish_;
  PatchStage patches_;
  const int load_steps_;
  bool use_transient_ = false;
  bool history_polish_ = false;  // HistoryPolishMode::Auto with friction and a carried-over history
  double start_ratio_ = 0;  // the true ratio the solve started from (set_ceiling, or the history polish)
  std::optional<BedSnapshot> polished_;  // the history polish's state, when it balanced its spheres
  std::vector<bool> polished_frozen_;     // ... and the spheres frozen then
  bool tail_pending_ = false;  // the settling stopped at SettleOptions::polish_ratio, above the target
  int restarts_left_ = 0;
  bool lagged_blocked_ = false;  // a lagged iteration went above the ceiling: not used again
  ForceEvaluation reference_;  // the kernel's forces at the current reference
  double r_ref_ = 0;           // its true ratio
  int step_ = 1, outer_ = 0, outer_in_step_ = 0;
  StallTracker stall_;
  PolishSchedule schedule_;
  ProgressRate outer_rate_{30.0};  // rate and ETA of the outer iterations' progress lines
  newton::NewtonSummary newton_failure_;
  std::ostringstream msg_;
};

}  // namespace packrelax::implicit::detail
