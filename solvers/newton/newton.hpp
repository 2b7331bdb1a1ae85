#pragma once
// Generic sparse Newton energy minimiser (stage 1 of the implicit route, but problem-agnostic).
//
//   * SparseAssembler: per-term dense blocks → lower triangle of an Eigen::SparseMatrix, with the
//     compressed pattern (and the triplet → value slot map) reused while the sequence of entries is
//     unchanged; the diagonal is always in the pattern so a diagonal shift never changes it.
//   * Factorisation: CHOLMOD supernodal LLᵀ (Eigen CholmodSupport). The symbolic analysis is
//     redone only when the pattern changed. A tiny relative diagonal shift
//     (base_shift × max diag) is always added so exactly singular modes (free spins, a sphere whose
//     contacts have not formed yet) get a finite step along the gradient and a zero step where the
//     gradient vanishes. When CHOLMOD reports a non-positive pivot the shift grows by
//     `shift_growth` (Tikhonov fallback, counted in the summary).
//   * Step limiter: the problem may clip parts of the direction (clip_step, e.g. per sphere) and
//     cap the step length (max_step).
//   * Line search: backtracking Armijo on the energy, f(x+αd) ≤ f(x) + c₁ α gᵀd. When the energy
//     change is below the round-off of the energy (|Δf| ≤ roundoff_factor · ε · energy_magnitude),
//     Armijo is meaningless and the step is accepted on the directional derivative instead
//     (|g(x+αd)ᵀd| ≤ c₂ |g(x)ᵀd|, strong Wolfe: the 1-D minimum is bracketed) or on a halving of
//     the residual. This is what lets the iteration reach the round-off floor of the forces.
//   * Convergence is declared only when the problem's residual is ≤ residual_tolerance; every other
//     ending has its own termination type and message.
#include <Eigen/Core>
#include <Eigen/Sparse>
#include <cstdint>
#include <string>
#include <vector>

namespace packrelax::newton {

using Vector = Eigen::VectorXd;
using SparseMatrix = Eigen::SparseMatrix<double>;  // column-major, lower triangle stored

class SparseAssembler {
 public:
  explicit SparseAssembler(Eigen::Index n = 0) { reset(n); }
  void reset(Eigen::Index n);  // new size; forgets the pattern
  Eigen::Index size() const { return n_; }

  void begin();  // start a new assembly (zero values, clear the entry sequence)
  // Adds h to rows/cols `dofs` (entries < 0 are skipped: fixed dof). Only row ≥ col is kept.
  template <typename Mat>
  void add_block(const int* dofs, int ndofs, const Mat& h) {
    for (int b = 0; b < ndofs; ++b) {
      if (dofs[b] < 0) continue;
      for (int a = 0; a < ndofs; ++a) {
        if (dofs[a] < 0 || dofs[a] < dofs[b]) continue;
        add(dofs[a], dofs[b], h(a, b));
      }
    }
  }
  void add(int row, int col, double v);  // row ≥ col
  // Builds (or refills) the matrix. pattern_changed() tells whether the sparsity pattern differs
  // from the previous finish().
  const SparseMatrix& finish();
  bool pattern_changed() const { return changed_; }
  const SparseMatrix& matrix() const { return mat_; }

 private:
  Eigen::Index n_ = 0;
  std::vector<std::int64_t> keys_, prev_keys_;  // row * n + col, in insertion order
  std::vector<double> vals_;
  std::vector<int> slot_;  // value slot of each entry of prev_keys_ in mat_
  SparseMatrix mat_;
  bool changed_ = true;
};

// A problem for the minimiser. x is whatever the problem chose (scaled unknowns).
class Objective {
 public:
  virtual ~Objective() = default;
  virtual Eigen::Index size() const = 0;
  // Energy only (line search).
  virtual double value(const Vector& x) = 0;
  // Energy, gradient and (if hess != nullptr) the Hessian, assembled between hess->begin() and
  // hess->finish() by the caller: the problem only calls add/add_block.
  virtual double evaluate(const Vector& x, Vector& grad, SparseAssembler* hess) = 0;
  // Dimensionless convergence measure at x with gradient g. Default ‖g‖∞.
  virtual double residual(const Vector& x, const Vector& g) { return g.lpNorm<Eigen::Infinity>(); }
  // Magnitude of the round-off of the energy, in units of ε (default |f|). A problem whose energy is
  // computed through cancellations (Hertz: ξ = R_i + R_j − r) must include their condition number.
  virtual double energy_magnitude(const Vector& x, double f) { return std::abs(f); }
  // May shorten parts of the Newton direction in place before the line search (e.g. clip each
  // sphere's displacement to a trust radius, so that one nearly free body does not shrink every
  // other body's step). Default: no change. The minimiser re-checks descent afterwards (falls back
  // to the unclipped direction, then to scaled steepest descent).
  virtual void clip_step(const Vector& x, Vector& dx) {}
  // Largest α ∈ (0, 1] allowed for the step x + α dx (default 1).
  virtual double max_step(const Vector& x, const Vector& dx) { return 1.0; }
  // Return true to end the iteration after an accepted step (e.g. the reference must be rebuilt).
  virtual bool interrupt(const Vector& x) { return false; }
};

enum class LinearSolver : std::uint8_t {
  CholmodSupernodal = 0,  // CHOLMOD supernodal LLᵀ (default)
  EigenSimplicialLDLT = 1,  // Eigen's own LDLᵀ (reference / fallback, no CHOLMOD)
};

struct NewtonOptions {
  double residual_tolerance = 1e-12;  // converged iff problem.residual ≤ this
  int max_iterations = 200;
  LinearSolver linear_solver = LinearSolver::CholmodSupernodal;
  double base_shift = 1e-13;       // always-on diagonal shift, relative to max |H_ii|
  double shift_growth = 10.0;      // Tikhonov fallback: shift × growth per failed factorisation
                                   // (then once more after the first success, see newton.cpp)
  int max_shift_attempts = 20;
  double armijo_c1 = 1e-4;         // sufficient decrease
  double curvature_c2 = 0.9;       // directional-derivative acceptance in the round-off regime
  double backtrack = 0.5;          // α ← backtrack · α
  int max_backtracks = 40;
  double roundoff_factor = 10.0;   // energy changes below factor · ε · energy_magnitude count as round-off
  int stall_iterations = 5;        // consecutive iterations without residual decrease ⇒ stalled

  void validate() const;  // throws InputError
};

enum class Termination : std::uint8_t {
  Converged = 0,          // residual ≤ residual_tolerance
  MaxIterations = 1,
  Stalled = 2,            // no residual decrease for stall_iterations (round-off floor above tolerance)
  LineSearchFailed = 3,
  FactorizationFailed = 4,
  NonFinite = 5,          // NaN/Inf in energy, gradient or step
  Interrupted = 6,        // the problem asked to stop (not a convergence claim)
};
const char* to_string(Termination t);

struct NewtonSummary {
  Termination termination = Termination::MaxIterations;
  std::string message;
  int iterations = 0;
  int factorizations = 0;
  int symbolic_analyses = 0;
  int shifted_factorizations = 0;  // needed the Tikhonov fallback
  int line_search_evaluations = 0;
  int roundoff_acceptances = 0;    // steps accepted by the round-off rule rather than Armijo
  int clip_rejections = 0;         // clipped directions that were not descent (unclipped one used)
  double seconds_evaluate = 0, seconds_factorize = 0, seconds_solve = 0, seconds_line_search = 0, seconds_total = 0;
  std::vector<double> residual_history;  // residual at every iterate (including the last)
  std::vector<double> energy_history;
  std::vector<double> step_history;      // accepted α per iteration
  double final_residual = 0;
  bool converged() const { return termination == Termination::Converged; }
};

// Persistent state across calls of minimize() on problems of the same structure (the outer
// iterations of the implicit route): the assembler's pattern and the factorisation's symbolic
// analysis are reused while the size and the sparsity pattern are unchanged. Not thread-safe.
class Workspace {
 public:
  Workspace();
  ~Workspace();
  Workspace(const Workspace&) = delete;
  Workspace& operator=(const Workspace&) = delete;
  struct Impl;
  Impl& impl() { return *impl_; }

 private:
  Impl* impl_;
};

// Minimises from x (updated in place). Reuses the assembler's pattern and the factorisation's
// symbolic analysis across iterations (and across calls when `workspace` is given). Throws
// InputError for invalid options or size mismatch.
NewtonSummary minimize(Objective& problem, Vector& x, const NewtonOptions& options = {}, Workspace* workspace = nullptr);

}  // namespace packrelax::newton
