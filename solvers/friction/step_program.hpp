#pragma once
// The scaled program of one history step (history_step.hpp), shared by its two solvers: Ipopt
// (history_step.cpp) and the dual Newton iteration (history_step_dual.cpp).
#include <algorithm>
#include <cmath>
#include <vector>

#include "friction/history_step.hpp"
#include "model/types.hpp"

namespace packrelax::friction::detail {

struct Entry {
  int row, col;
  double v;
};

// The scaled program of one step (history_step.hpp): unknowns f_c (3 per contact), then u_b
// (3 per balanced sphere); rows: 6 balance rows per balanced sphere, one Hertz row per contact
// (both linear, `linear`), then one cone row per contact.
struct StepProgram {
  StepProgram(const HistoryStepProblem& p, const HistoryStepOptions& o);
  std::size_t nc = 0, nb = 0;
  std::vector<int> block_of;  // per sphere: its displacement block, −1 if held
  std::vector<Vec3> t1, t2;   // contact frames
  std::vector<double> mu;
  std::vector<Entry> linear;  // merged (row, col) entries of the linear rows
  std::vector<double> rhs;    // of the linear rows (equalities)
  std::vector<Vec3> start, target;
  double S = 1, L = 1, h = 1, w = 1, delta = 1e-12, penalty = 1;
  std::vector<double> trust;  // per balanced sphere: the bound on each scaled displacement component
  int u_end() const { return static_cast<int>(3 * nc + 3 * nb); }
  int n_var() const { return u_end() + 2 * static_cast<int>(6 * nb); }  // + the slacks p, n of each balance row
  int slack_col(int row) const { return u_end() + 2 * row; }
  int n_linear() const { return static_cast<int>(6 * nb + nc); }
  int n_con() const { return n_linear() + static_cast<int>(nc); }
  int cone_row(std::size_t c) const { return n_linear() + static_cast<int>(c); }
  int u_col(int block) const { return static_cast<int>(3 * nc) + 3 * block; }
  // The linear rows' values at the unknowns x (n_linear of them).
  std::vector<double> linear_rows(const double* x) const {
    std::vector<double> g(rhs.size(), 0.0);
    for (const Entry& e : linear) g[e.row] += e.v * x[e.col];
    return g;
  }
  // The start: the current forces, no displacement, no slack.
  std::vector<double> start_point() const {
    std::vector<double> x(static_cast<std::size_t>(n_var()), 0.0);
    for (std::size_t c = 0; c < nc; ++c)
      for (int k = 0; k < 3; ++k) x[3 * c + k] = start[c][k];
    return x;
  }
  // max |row − rhs| of the linear rows at the start (the scaled imbalance the step removes).
  double initial_violation() const {
    const std::vector<double> g = linear_rows(start_point().data());
    double m = 0;
    for (std::size_t r = 0; r < g.size(); ++r) m = std::max(m, std::abs(g[r] - rhs[r]));
    return m;
  }

 private:
  void add_contact(std::size_t c, const HistoryStepContact& k, std::vector<Entry>& e) const;
};

// The step solved through its dual by newton::minimize (history_step_dual.cpp): the program's
// slacks and trust region are not used. Fills every field of the result.
HistoryStepResult solve_history_step_dual(const StepProgram& program, const HistoryStepOptions& options);

}  // namespace packrelax::friction::detail
