#include "newton/newton.hpp"

#include <Eigen/CholmodSupport>
#include <Eigen/SparseCholesky>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <sstream>

#include "model/types.hpp"

namespace packrelax::newton {

// ------------------------------------------------------------------------------------------------
void SparseAssembler::reset(Eigen::Index n) {
  n_ = n;
  keys_.clear();
  prev_keys_.clear();
  vals_.clear();
  slot_.clear();
  mat_ = SparseMatrix(n, n);
  changed_ = true;
}

void SparseAssembler::begin() {
  keys_.clear();
  vals_.clear();
  // The diagonal is always present: a diagonal shift never changes the pattern.
  for (Eigen::Index k = 0; k < n_; ++k) {
    keys_.push_back(k * n_ + k);
    vals_.push_back(0.0);
  }
}

void SparseAssembler::add(int row, int col, double v) {
  keys_.push_back(static_cast<std::int64_t>(row) * n_ + col);
  vals_.push_back(v);
}

const SparseMatrix& SparseAssembler::finish() {
  changed_ = keys_ != prev_keys_ || mat_.rows() != n_;
  if (changed_) {
    std::vector<Eigen::Triplet<double>> t;
    t.reserve(keys_.size());
    for (std::size_t k = 0; k < keys_.size(); ++k)
      t.emplace_back(static_cast<int>(keys_[k] / n_), static_cast<int>(keys_[k] % n_), vals_[k]);
    mat_ = SparseMatrix(n_, n_);
    mat_.setFromTriplets(t.begin(), t.end());
    mat_.makeCompressed();
    // Map every entry to its value slot (row indices are sorted inside each column).
    slot_.resize(keys_.size());
    const int* outer = mat_.outerIndexPtr();
    const int* inner = mat_.innerIndexPtr();
    for (std::size_t k = 0; k < keys_.size(); ++k) {
      const int r = static_cast<int>(keys_[k] / n_), c = static_cast<int>(keys_[k] % n_);
      const int* p = std::lower_bound(inner + outer[c], inner + outer[c + 1], r);
      slot_[k] = static_cast<int>(p - inner);
    }
    prev_keys_ = keys_;
  } else {
    double* v = mat_.valuePtr();
    std::fill(v, v + mat_.nonZeros(), 0.0);
    for (std::size_t k = 0; k < keys_.size(); ++k) v[slot_[k]] += vals_[k];
  }
  return mat_;
}

// ------------------------------------------------------------------------------------------------
void NewtonOptions::validate() const {
  auto fail = [](const std::string& m) { throw InputError("newton options: " + m); };
  if (!(residual_tolerance > 0 && std::isfinite(residual_tolerance))) fail("residual_tolerance must be > 0");
  if (max_iterations < 0) fail("max_iterations must be >= 0");
  if (!(base_shift >= 0 && base_shift < 1)) fail("base_shift must lie in [0, 1)");
  if (!(shift_growth > 1 && std::isfinite(shift_growth))) fail("shift_growth must be > 1");
  if (max_shift_attempts < 1) fail("max_shift_attempts must be >= 1");
  if (!(armijo_c1 > 0 && armijo_c1 < 0.5)) fail("armijo_c1 must lie in (0, 0.5)");
  if (!(curvature_c2 > armijo_c1 && curvature_c2 < 1)) fail("curvature_c2 must lie in (armijo_c1, 1)");
  if (!(backtrack > 0 && backtrack < 1)) fail("backtrack must lie in (0, 1)");
  if (max_backtracks < 1) fail("max_backtracks must be >= 1");
  if (!(roundoff_factor >= 1 && std::isfinite(roundoff_factor))) fail("roundoff_factor must be >= 1");
  if (stall_iterations < 1) fail("stall_iterations must be >= 1");
}

const char* to_string(Termination t) {
  switch (t) {
    case Termination::Converged: return "converged";
    case Termination::MaxIterations: return "max_iterations";
    case Termination::Stalled: return "stalled";
    case Termination::LineSearchFailed: return "line_search_failed";
    case Termination::FactorizationFailed: return "factorization_failed";
    case Termination::NonFinite: return "non_finite";
    case Termination::Interrupted: return "interrupted";
  }
  return "?";
}

namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

// Thin wrapper over the two factorisations with shift and pattern reuse.
class Factorization {
 public:
  explicit Factorization(LinearSolver s) : kind_(s) { chol_.cholmod().print = 0; }  // failures are handled, not printed
  void analyze(const SparseMatrix& a) {
    if (kind_ == LinearSolver::CholmodSupernodal) chol_.analyzePattern(a);
    else ldlt_.analyzePattern(a);
  }
  bool factorize(const SparseMatrix& a, double shift) {
    if (kind_ == LinearSolver::CholmodSupernodal) {
      chol_.setShift(shift);
      chol_.factorize(a);
      return chol_.info() == Eigen::Success;
    }
    ldlt_.setShift(shift);
    ldlt_.factorize(a);
    if (ldlt_.info() != Eigen::Success) return false;
    return (ldlt_.vectorD().array() > 0).all();  // LDLᵀ succeeds on indefinite matrices: insist on PD
  }
  Vector solve(const Vector& b) {
    return kind_ == LinearSolver::CholmodSupernodal ? Vector(chol_.solve(b)) : Vector(ldlt_.solve(b));
  }

 private:
  LinearSolver kind_;
  Eigen::CholmodSupernodalLLT<SparseMatrix, Eigen::Lower> chol_;
  Eigen::SimplicialLDLT<SparseMatrix, Eigen::Lower> ldlt_;
};

// The largest |H_ii| (1 when none is positive): the scale of the shifts and of the steepest-descent
// fallback. The diagonal is the first stored entry of each column of the lower triangle.
double max_diagonal(const SparseMatrix& H) {
  double maxdiag = 0;
  for (Eigen::Index k = 0; k < H.cols(); ++k) maxdiag = std::max(maxdiag, std::abs(H.valuePtr()[H.outerIndexPtr()[k]]));
  return maxdiag > 0 ? maxdiag : 1.0;
}

// Factorises H + shift·I with the always-on shift, growing it on failure (Tikhonov fallback);
// false when every attempt failed (`shift` is then the last one tried).
bool factorize_shifted(Factorization& fact, const SparseMatrix& H, double maxdiag, const NewtonOptions& o, NewtonSummary& s,
                       double& shift) {
  shift = o.base_shift * maxdiag;
  for (int a = 0; a < o.max_shift_attempts; ++a) {
    ++s.factorizations;
    if (fact.factorize(H, shift)) {
      if (a == 0) return true;
      // The first shift that succeeds may sit just above −λ_min (a near-zero pivot and an absurd
      // step): one more growth step guarantees λ_min + shift ≥ (1 − 1/growth) shift.
      shift *= o.shift_growth;
      ++s.factorizations;
      const bool ok = fact.factorize(H, shift);
      ++s.shifted_factorizations;
      return ok;
    }
    shift = std::max(shift * o.shift_growth, 1e-10 * maxdiag);
  }
  return false;
}

struct LineSearch {
  bool accepted = false, by_roundoff = false;
  double alpha = 0, ft = 0;  // the step length taken and the energy there
  Vector xt;                 // the point reached
};

// Backtracking Armijo on the energy from x along d (gd = gᵀd < 0); where the energy change is below
// its round-off (froundoff) the step is judged on the slope and the residual r instead. gt is scratch.
LineSearch line_search(Objective& prob, const Vector& x, const Vector& d, double f, double gd, double r, double froundoff,
                       const NewtonOptions& o, NewtonSummary& s, Vector& gt) {
  LineSearch ls;
  ls.ft = f;
  double alpha = std::min(1.0, prob.max_step(x, d));
  for (int k = 0; k < o.max_backtracks && alpha > 0; ++k, alpha *= o.backtrack) {
    ls.xt = x + alpha * d;
    ls.ft = prob.value(ls.xt);
    ++s.line_search_evaluations;
    if (!std::isfinite(ls.ft)) continue;
    if (ls.ft <= f + o.armijo_c1 * alpha * gd) {
      ls.accepted = true;
      break;
    }
    if (std::abs(ls.ft - f) <= froundoff) {  // the energy cannot tell: use the slope and the residual
      prob.evaluate(ls.xt, gt, nullptr);
      ++s.line_search_evaluations;
      // Strong-Wolfe curvature (the minimum along d is bracketed, not overshot, and the step is
      // not vanishingly short) or a real decrease of the residual.
      if (gt.allFinite() && (std::abs(gt.dot(d)) <= o.curvature_c2 * std::abs(gd) || prob.residual(ls.xt, gt) <= 0.5 * r)) {
        ls.accepted = ls.by_roundoff = true;
        break;
      }
    }
  }
  ls.alpha = alpha;
  return ls;
}

}  // namespace

struct Workspace::Impl {
  SparseAssembler asmb;
  std::unique_ptr<Factorization> fact;
  LinearSolver kind = LinearSolver::CholmodSupernodal;
  bool analyzed = false;
};
Workspace::Workspace() : impl_(new Impl) {}
Workspace::~Workspace() { delete impl_; }

NewtonSummary minimize(Objective& prob, Vector& x, const NewtonOptions& o, Workspace* workspace) {
  o.validate();
  if (x.size() != prob.size()) throw InputError("newton: start vector has the wrong size");
  const auto t_start = Clock::now();
  NewtonSummary s;
  const Eigen::Index n = prob.size();
  Workspace local;
  Workspace::Impl& ws = (workspace ? workspace : &local)->impl();
  if (!ws.fact || ws.kind != o.linear_solver || ws.asmb.size() != n) {
    ws.asmb.reset(n);
    ws.fact = std::make_unique<Factorization>(o.linear_solver);
    ws.kind = o.linear_solver;
    ws.analyzed = false;
  }
  SparseAssembler& asmb = ws.asmb;
  Factorization& fact = *ws.fact;
  Vector g(n), gt(n);
  bool& analyzed = ws.analyzed;
  double best_residual = std::numeric_limits<double>::infinity();
  int stall = 0;
  constexpr double eps = std::numeric_limits<double>::epsilon();
  std::ostringstream msg;

  for (int it = 0;; ++it) {
    auto t0 = Clock::now();
    asmb.begin();
    const double f = prob.evaluate(x, g, &asmb);
    const SparseMatrix& H = asmb.finish();
    s.seconds_evaluate += since(t0);
    const double r = prob.residual(x, g);
    s.residual_history.push_back(r);
    s.energy_history.push_back(f);
    s.final_residual = r;
    s.iterations = it;
    if (!std::isfinite(f) || !g.allFinite() || !std::isfinite(r)) {
      s.termination = Termination::NonFinite;
      msg << "non-finite energy or gradient at iteration " << it;
      break;
    }
    if (r <= o.residual_tolerance) {
      s.termination = Termination::Converged;
      msg << "residual " << r << " <= tolerance " << o.residual_tolerance << " after " << it << " iterations";
      break;
    }
    if (it >= o.max_iterations) {
      s.termination = Termination::MaxIterations;
      msg << "reached max_iterations = " << o.max_iterations << " with residual " << r;
      break;
    }
    if (n == 0) {  // nothing to move but the residual is not zero: cannot happen for a sane problem
      s.termination = Termination::Stalled;
      msg << "no unknowns but residual " << r;
      break;
    }
    // --- factorise with the always-on shift, growing it on failure (Tikhonov fallback) ---
    t0 = Clock::now();
    if (!analyzed || asmb.pattern_changed()) {
      fact.analyze(H);
      analyzed = true;
      ++s.symbolic_analyses;
    }
    const double maxdiag = max_diagonal(H);
    double shift = 0;
    const bool ok = factorize_shifted(fact, H, maxdiag, o, s, shift);
    s.seconds_factorize += since(t0);
    if (!ok) {
      s.termination = Termination::FactorizationFailed;
      msg << "factorisation failed even with a diagonal shift of " << shift << " at iteration " << it;
      break;
    }
    t0 = Clock::now();
    Vector d = fact.solve(-g);
    s.seconds_solve += since(t0);
    if (d.allFinite()) {
      Vector dc = d;
      prob.clip_step(x, dc);
      if (dc.allFinite() && g.dot(dc) < 0) d.swap(dc);
      else ++s.clip_rejections;
    }
    double gd = g.dot(d);
    if (!d.allFinite() || !(gd < 0)) {  // not a descent direction: scaled steepest descent
      d = -g / maxdiag;
      gd = g.dot(d);
    }
    t0 = Clock::now();
    const double froundoff = o.roundoff_factor * eps * std::max(prob.energy_magnitude(x, f), std::abs(f));
    LineSearch ls = line_search(prob, x, d, f, gd, r, froundoff, o, s, gt);
    s.seconds_line_search += since(t0);
    if (!ls.accepted) {
      s.termination = Termination::LineSearchFailed;
      msg << "line search found no acceptable step at iteration " << it << " (residual " << r << ")";
      break;
    }
    s.roundoff_acceptances += ls.by_roundoff;
    s.step_history.push_back(ls.alpha);
    x = ls.xt;
    const double ft = ls.ft;
    // Stall: in the round-off regime with no new best residual for stall_iterations.
    if (r < best_residual) {
      best_residual = r;
      stall = 0;
    } else if (std::abs(ft - f) <= froundoff) {
      if (++stall >= o.stall_iterations) {
        s.termination = Termination::Stalled;
        asmb.begin();
        s.final_residual = prob.residual(x, (prob.evaluate(x, g, nullptr), g));
        s.residual_history.push_back(s.final_residual);
        s.iterations = it + 1;
        msg << "residual stalled at the round-off floor (" << best_residual << ", tolerance "
            << o.residual_tolerance << ")";
        break;
      }
    }
    if (prob.interrupt(x)) {
      s.termination = Termination::Interrupted;
      s.iterations = it + 1;
      msg << "interrupted by the problem after " << it + 1 << " iterations";
      break;
    }
  }
  s.message = msg.str();
  s.seconds_total = since(t_start);
  return s;
}

}  // namespace packrelax::newton
