// The history step's dual Newton solver (history_step.hpp, HistoryStepMethod::DualNewton).
//
// Without its slacks and trust region the step is the quadratic program
//   minimise ½ Σ_c |f_c − f̂_c|² + ½ w |u|²  subject to  A_f f + A_u u = b,  f_c ∈ K_c,
// K_c the exact Coulomb cone of contact c. Its Lagrangian dual is smooth: for multipliers λ of the
// linear rows the minimising primal is f_c = P_c(f̂_c + A_cᵀ λ) (P_c the projection onto K_c,
// contact_terms.hpp) and u = A_uᵀ λ / w, and λ minimises the convex
//   φ(λ) = ½ Σ_c (|P_c(v_c)|² − |f̂_c|²) + |A_uᵀ λ|² / (2w) − λᵀ b,   v_c = f̂_c + A_cᵀ λ,
// whose gradient is the primal's row violation A_f f + A_u u − b and whose (generalised) Hessian is
// J = Σ_c A_c D_c A_cᵀ + A_u A_uᵀ / w, D_c = ∂P_c/∂v (one sparse SPD matrix, as many rows as the
// program has linear rows). newton::minimize solves it with CHOLMOD and its Armijo line search on
// φ: a semismooth Newton iteration that is globally convergent on a convex function and converges
// fast once the set of contacts on their cones settles. Per step it costs a few sparse Cholesky
// factorisations, where the interior point (history_step.cpp) factorises a KKT system twice the size
// on every one of its tens of iterations.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Sparse>

#include "friction/contact_terms.hpp"
#include "friction/history_step.hpp"
#include "friction/step_program.hpp"
#include "newton/newton.hpp"

namespace packrelax::friction::detail {
namespace {

using newton::Vector;

// The rows of the program touched by one block of three columns, and their dense entries.
struct ColumnBlock {
  std::vector<int> rows;
  Eigen::MatrixXd entries;  // rows.size() × 3
  Vec3 times(const Vector& lam) const {
    Vec3 v = Vec3::Zero();
    for (std::size_t r = 0; r < rows.size(); ++r) v += entries.row(static_cast<Eigen::Index>(r)).transpose() * lam[rows[r]];
    return v;
  }
  void scatter(const Vec3& v, Vector& out) const {
    for (std::size_t r = 0; r < rows.size(); ++r) out[rows[r]] += entries.row(static_cast<Eigen::Index>(r)).dot(v);
  }
};

class StepDual : public newton::Objective {
 public:
  StepDual(const StepProgram& p, double max_seconds, double lambda_cap)
      : p_(p), max_seconds_(max_seconds), lambda_cap_(lambda_cap) {
    const int n_col = p.u_end();
    std::vector<std::vector<std::pair<int, double>>> col(static_cast<std::size_t>(n_col));
    for (const Entry& e : p.linear)
      if (e.col < n_col) col[static_cast<std::size_t>(e.col)].emplace_back(e.row, e.v);
    for (int first = 0; first < n_col; first += 3) blocks_.push_back(block(col, first));
    g0_ = -Eigen::Map<const Vector>(p.rhs.data(), size());
    for (std::size_t c = 0; c < p.nc; ++c) blocks_[c].scatter(p.target[c], g0_);
  }
  Eigen::Index size() const override { return p_.n_linear(); }
  double value(const Vector& lam) override { return assemble(lam, nullptr, nullptr); }
  double evaluate(const Vector& lam, Vector& g, newton::SparseAssembler* hess) override {
    return assemble(lam, &g, hess);
  }
  double energy_magnitude(const Vector&, double) override { return magnitude_; }
  bool interrupt(const Vector& lam) override {
    diverged_ = lambda_cap_ > 0 && lam.lpNorm<Eigen::Infinity>() > lambda_cap_;
    return diverged_ || (max_seconds_ > 0 && seconds() > max_seconds_);
  }
  bool diverged() const { return diverged_; }

  // The primal of λ: scaled forces in the contact frame, and scaled displacements.
  void primal(const Vector& lam, std::vector<Vec3>& f, std::vector<Vec3>& u) const {
    f.clear();
    u.clear();
    for (std::size_t c = 0; c < p_.nc; ++c) f.push_back(project_on_cone(p_.mu[c], p_.target[c] + blocks_[c].times(lam)).point);
    for (std::size_t b = 0; b < p_.nb; ++b) u.push_back(blocks_[p_.nc + b].times(lam) / p_.w);
  }
  double seconds() const { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_).count(); }

 private:
  static ColumnBlock block(const std::vector<std::vector<std::pair<int, double>>>& col, int first) {
    ColumnBlock b;
    for (int k = 0; k < 3; ++k)
      for (const auto& [row, v] : col[static_cast<std::size_t>(first + k)]) b.rows.push_back(row);
    std::sort(b.rows.begin(), b.rows.end());
    b.rows.erase(std::unique(b.rows.begin(), b.rows.end()), b.rows.end());
    b.entries = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(b.rows.size()), 3);
    for (int k = 0; k < 3; ++k)
      for (const auto& [row, v] : col[static_cast<std::size_t>(first + k)]) {
        const auto at = std::lower_bound(b.rows.begin(), b.rows.end(), row) - b.rows.begin();
        b.entries(at, k) += v;
      }
    return b;
  }
  // φ and its gradient written so that nothing O(1) cancels (the imbalance r0 the step removes is
  // ~1e-5 of the forces, and φ changes by ~r0²): with w_c = A_cᵀλ (so v_c = f̂_c + w_c),
  //   φ = λᵀ g0 + Σ_c ½ (|w_c|² − |v_c − P_c|²) + |A_uᵀλ|² / (2w),   g0 = A_f f̂ − b,
  //   ∇φ = g0 + Σ_c A_c (w_c − (v_c − P_c)) + A_u A_uᵀλ / w,
  // the same function as above (|v|² − |P|² = |v − P|², P being a projection onto a cone), with the
  // one O(1) cancellation, g0, computed once.
  double assemble(const Vector& lam, Vector* g, newton::SparseAssembler* hess) {
    if (g) *g = g0_;
    double phi = lam.dot(g0_);
    magnitude_ = std::abs(phi);
    for (std::size_t c = 0; c < p_.nc; ++c) {
      const ColumnBlock& b = blocks_[c];
      const Vec3 w = b.times(lam), v = p_.target[c] + w;
      const ConeProjection pr = project_on_cone(p_.mu[c], v);
      const Vec3 outside = v - pr.point;
      const double t = 0.5 * (w.squaredNorm() - outside.squaredNorm());
      phi += t;
      magnitude_ += std::abs(t);
      if (g) b.scatter(w - outside, *g);
      if (hess) {
        const Eigen::MatrixXd h = b.entries * pr.jacobian * b.entries.transpose();
        hess->add_block(b.rows.data(), static_cast<int>(b.rows.size()), h);
      }
    }
    for (std::size_t k = p_.nc; k < blocks_.size(); ++k) {
      const ColumnBlock& b = blocks_[k];
      const Vec3 au = b.times(lam);
      phi += 0.5 * au.squaredNorm() / p_.w;
      magnitude_ += 0.5 * au.squaredNorm() / p_.w;
      if (g) b.scatter(au / p_.w, *g);
      if (hess) {
        const Eigen::MatrixXd h = b.entries * b.entries.transpose() / p_.w;
        hess->add_block(b.rows.data(), static_cast<int>(b.rows.size()), h);
      }
    }
    return phi;
  }

  const StepProgram& p_;
  double max_seconds_ = 0, lambda_cap_ = 0;
  bool diverged_ = false;
  std::vector<ColumnBlock> blocks_;  // per contact (its f_c), then per balanced sphere (its u_b)
  Vector g0_;                        // A_f f̂ − b
  double magnitude_ = 0;
  std::chrono::steady_clock::time_point t0_ = std::chrono::steady_clock::now();
};

// One dual solve of a program from λ = 0. It is ended early when |λ|∞ passes divergence · r0: the
// multipliers of a sphere that no force inside the cones can balance grow without bound, and the
// iteration would spend its time limit on them.
struct DualRun {
  newton::NewtonSummary summary;
  Vector lambda;
  std::vector<Vec3> force, displacement;  // the primal of lambda (scaled)
  double r0 = 0;                          // the program's starting row violation
  bool diverged = false;
  double seconds = 0;
};
DualRun run_dual(const StepProgram& program, const HistoryStepOptions& options, double seconds_left) {
  const double r0 = program.initial_violation();
  StepDual dual(program, seconds_left, options.dual_divergence * std::max(r0, 1e-300));
  newton::NewtonOptions no;
  no.max_iterations = options.max_iterations;
  no.residual_tolerance = std::max(options.dual_relative_tolerance * r0, options.dual_absolute_tolerance);
  DualRun run;
  run.r0 = r0;
  run.lambda = Vector::Zero(dual.size());
  run.summary = newton::minimize(dual, run.lambda, no);
  run.diverged = dual.diverged();
  dual.primal(run.lambda, run.force, run.displacement);
  run.seconds = dual.seconds();
  return run;
}

// The result of a run: the primal of its λ.
HistoryStepResult primal_result(const StepProgram& program, const DualRun& run, const HistoryStepOptions& options) {
  HistoryStepResult res;
  res.solver_status = run.diverged ? "diverged" : newton::to_string(run.summary.termination);
  const std::vector<Vec3>& f = run.force;
  const std::vector<Vec3>& u = run.displacement;
  std::vector<double> x = program.start_point();
  for (std::size_t c = 0; c < program.nc; ++c)
    for (int k = 0; k < 3; ++k) x[3 * c + k] = f[c][k];
  for (std::size_t b = 0; b < program.nb; ++b)
    for (int k = 0; k < 3; ++k) x[program.u_col(static_cast<int>(b)) + k] = u[b][k];
  const std::vector<double> rows = program.linear_rows(x.data());
  for (std::size_t r = 0; r < rows.size(); ++r) res.residual = std::max(res.residual, std::abs(rows[r] - program.rhs[r]));
  res.status = run.summary.converged() ? HistoryStepStatus::Solved
               : !run.diverged && res.residual < options.dual_acceptable_fraction * run.r0 ? HistoryStepStatus::Acceptable
                                                                                       : HistoryStepStatus::Failed;
  if (!res.ok()) return res;
  res.displacement.assign(program.block_of.size(), Vec3::Zero());
  for (std::size_t s = 0; s < program.block_of.size(); ++s)
    if (const int b = program.block_of[s]; b >= 0) res.displacement[s] = program.h * u[static_cast<std::size_t>(b)];
  for (std::size_t c = 0; c < program.nc; ++c) {
    res.normal_force.push_back(program.S * f[c][0]);
    res.tangential_force.push_back(program.S * (f[c][1] * program.t1[c] + f[c][2] * program.t2[c]));
  }
  return res;
}

}  // namespace

HistoryStepResult solve_history_step_dual(const StepProgram& program, const HistoryStepOptions& options) {
  const DualRun run = run_dual(program, options, options.max_seconds);
  HistoryStepResult res = primal_result(program, run, options);
  res.iterations = run.summary.iterations;
  res.factorizations = run.summary.factorizations;
  res.seconds = run.seconds;
  return res;
}

}  // namespace packrelax::friction::detail
