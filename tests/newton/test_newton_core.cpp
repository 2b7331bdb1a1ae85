// The generic sparse Newton machinery on analytic problems, before any contact.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <cstdio>

#include "model/types.hpp"
#include "newton/linear.hpp"
#include "newton/newton.hpp"

using namespace packrelax;
using namespace packrelax::newton;

namespace {

// A chain of N nonlinear springs on a line: node 0 clamped at 0, unknowns x_1..x_N, spring energy
// φ(e) = k (e²/2 + e⁴/4) with e_i = x_i − x_{i−1} − L, a force P pulling the last node:
// Π = Σ φ(e_i) − P x_N. Every spring carries P at the minimum: k (e + e³) = P, i.e. the real root
// of the depressed cubic e³ + e − q = 0 (q = P/k), Cardano: e = ∛(q/2 + √(q²/4 + 1/27)) + ∛(q/2 − √(...)).
// An optional extra unknown with no energy at all (a free mode: zero Hessian row, zero gradient).
class Chain : public Objective {
 public:
  int N;
  double k, L, P;
  bool free_mode;
  Chain(int n, double k_, double L_, double P_, bool free_ = false) : N(n), k(k_), L(L_), P(P_), free_mode(free_) {}
  Eigen::Index size() const override { return N + (free_mode ? 1 : 0); }
  double e(const Vector& x, int i) const { return x[i] - (i > 0 ? x[i - 1] : 0.0) - L; }
  double value(const Vector& x) override {
    double f = -P * x[N - 1];
    for (int i = 0; i < N; ++i) {
      const double ei = e(x, i);
      f += k * (0.5 * ei * ei + 0.25 * ei * ei * ei * ei);
    }
    return f;
  }
  double evaluate(const Vector& x, Vector& g, SparseAssembler* h) override {
    g.setZero(size());
    g[N - 1] -= P;
    for (int i = 0; i < N; ++i) {
      const double ei = e(x, i);
      const double t = k * (ei + ei * ei * ei), c = k * (1 + 3 * ei * ei);
      g[i] += t;
      if (i > 0) g[i - 1] -= t;
      if (h) {
        if (i > 0) {
          int dofs[2] = {i - 1, i};
          Eigen::Matrix2d b;
          b << c, -c, -c, c;
          h->add_block(dofs, 2, b);
        } else {
          h->add(0, 0, c);
        }
      }
    }
    return value(x);
  }
  double residual(const Vector&, const Vector& g) override { return g.lpNorm<Eigen::Infinity>() / P; }
  double exact_e() const {
    const double q = P / k, s = std::sqrt(q * q / 4 + 1.0 / 27.0);
    return std::cbrt(q / 2 + s) + std::cbrt(q / 2 - s);
  }
};

Vector chain_start(const Chain& c) {
  Vector x = Vector::Zero(c.size());
  for (int i = 0; i < c.N; ++i) x[i] = (i + 1) * c.L;
  return x;
}

}  // namespace

TEST(NewtonCore, ChainOfNonlinearSpringsReachesTheClosedFormMinimum) {
  for (LinearSolver ls : {LinearSolver::CholmodSupernodal, LinearSolver::EigenSimplicialLDLT}) {
    Chain c(50, 2.0, 1.0, 6.0);  // q = 3: strongly nonlinear (e ≈ 1.21)
    Vector x = chain_start(c);
    NewtonOptions o;
    o.linear_solver = ls;
    o.residual_tolerance = 1e-13;
    const NewtonSummary s = minimize(c, x, o);
    ASSERT_TRUE(s.converged()) << s.message;
    const double e = c.exact_e();
    ASSERT_NEAR(e + e * e * e, 3.0, 1e-14);
    for (int i = 0; i < c.N; ++i) EXPECT_NEAR(x[i] / ((i + 1) * (c.L + e)), 1.0, 1e-13);
    EXPECT_LE(s.final_residual, 1e-13);
    EXPECT_EQ(s.symbolic_analyses, 1);  // the pattern never changed
    EXPECT_EQ(s.residual_history.size(), static_cast<std::size_t>(s.iterations + 1));
    // Quadratic convergence at the end: once the residual is below 0.1, every step squares it,
    // r_{k+1} ≤ C r_k² with C = 1 (measured: C ≈ 0.37 on the three such steps, 8.3e-2 → 2.3e-3 →
    // 2.0e-6 → 1.5e-12), until C r_k² reaches the round-off floor (~1e-14 relative).
    const auto& h = s.residual_history;
    ASSERT_GE(h.size(), 3u);
    int quadratic_steps = 0;
    for (std::size_t k = 0; k + 1 < h.size(); ++k) {
      if (h[k] >= 0.1 || h[k] * h[k] < 1e-13) continue;
      EXPECT_LE(h[k + 1], 1.0 * h[k] * h[k]) << "step " << k << ": " << h[k] << " -> " << h[k + 1];
      ++quadratic_steps;
    }
    EXPECT_GE(quadratic_steps, 2);
    EXPECT_GT(s.iterations, 2);
    EXPECT_LT(s.iterations, 40);
  }
}

TEST(NewtonCore, FreeModeIsHandledByTheDiagonalShift) {
  Chain c(10, 1.0, 1.0, 0.5, /*free mode*/ true);
  Vector x = chain_start(c);
  x[c.N] = 0.123;
  const NewtonSummary s = minimize(c, x);
  ASSERT_TRUE(s.converged()) << s.message;
  EXPECT_EQ(x[c.N], 0.123);  // zero gradient along the free mode: it does not move
  EXPECT_NEAR(x[c.N - 1] / (c.N * (c.L + c.exact_e())), 1.0, 1e-12);
}

// f(x) = x⁴/4 − x²/2 starting at x = 0.45 where f'' < 0: the factorisation fails, the Tikhonov
// fallback shifts the diagonal, and the iteration still reaches the minimum x = 1.
class DoubleWell : public Objective {
 public:
  Eigen::Index size() const override { return 1; }
  double value(const Vector& x) override { return 0.25 * std::pow(x[0], 4) - 0.5 * x[0] * x[0]; }
  double evaluate(const Vector& x, Vector& g, SparseAssembler* h) override {
    g.resize(1);
    g[0] = x[0] * x[0] * x[0] - x[0];
    if (h) h->add(0, 0, 3 * x[0] * x[0] - 1);
    return value(x);
  }
};

TEST(NewtonCore, IndefiniteHessianFallsBackToAShiftedFactorisation) {
  DoubleWell f;
  Vector x(1);
  x[0] = 0.45;
  const NewtonSummary s = minimize(f, x);
  ASSERT_TRUE(s.converged()) << s.message;
  EXPECT_GT(s.shifted_factorizations, 0);
  EXPECT_NEAR(x[0], 1.0, 1e-12);
}

TEST(NewtonCore, NeverClaimsConvergenceItDidNotReach) {
  Chain c(50, 2.0, 1.0, 6.0);
  Vector x = chain_start(c);
  NewtonOptions o;
  o.max_iterations = 2;
  NewtonSummary s = minimize(c, x, o);
  EXPECT_EQ(s.termination, Termination::MaxIterations);
  EXPECT_FALSE(s.converged());
  EXPECT_GT(s.final_residual, o.residual_tolerance);

  x = chain_start(c);
  o = {};
  o.residual_tolerance = 1e-30;  // below the round-off floor
  s = minimize(c, x, o);
  EXPECT_FALSE(s.converged()) << s.message;
  EXPECT_TRUE(s.termination == Termination::Stalled || s.termination == Termination::LineSearchFailed ||
              s.termination == Termination::MaxIterations)
      << to_string(s.termination);
  EXPECT_GT(s.final_residual, 1e-30);
  EXPECT_LT(s.final_residual, 1e-12);  // but it did get to the floor
}

TEST(NewtonCore, AssemblerSumsBlocksKeepsTheLowerTriangleAndReusesThePattern) {
  SparseAssembler a(4);
  Eigen::Matrix3d b;
  b << 4, 1, 2, 1, 5, 3, 2, 3, 6;
  int dofs[3] = {3, -1, 1};  // the fixed dof is skipped
  Eigen::Matrix4d dense = Eigen::Matrix4d::Zero();
  for (int round = 0; round < 2; ++round) {
    a.begin();
    a.add_block(dofs, 3, b);
    a.add_block(dofs, 3, b);
    const SparseMatrix& m = a.finish();
    EXPECT_EQ(a.pattern_changed(), round == 0);
    dense = Eigen::Matrix4d(m);
    EXPECT_DOUBLE_EQ(dense(3, 3), 8.0);
    EXPECT_DOUBLE_EQ(dense(1, 1), 12.0);
    EXPECT_DOUBLE_EQ(dense(3, 1), 4.0);
    EXPECT_DOUBLE_EQ(dense(1, 3), 0.0);  // upper triangle not stored
    EXPECT_DOUBLE_EQ(dense(0, 0), 0.0);  // diagonal present in the pattern, zero
  }
  a.begin();
  a.add(2, 0, 1.0);
  a.finish();
  EXPECT_TRUE(a.pattern_changed());
}

TEST(NewtonCore, OptionsAreValidated) {
  NewtonOptions o;
  EXPECT_NO_THROW(o.validate());
  o.armijo_c1 = 0.7;
  EXPECT_THROW(o.validate(), InputError);
  o = {};
  o.residual_tolerance = 0;
  EXPECT_THROW(o.validate(), InputError);
  o = {};
  o.backtrack = 1.0;
  EXPECT_THROW(o.validate(), InputError);
}

namespace {

// A non-symmetric sparse matrix with the block structure of a contact network: n nodes of 3 dofs on
// a ring, each coupled to its two neighbours by a non-symmetric 3×3 block, plus `diag` on the diagonal.
StaleLuGmres::Matrix ring_matrix(int nodes, double diag, double skew) {
  std::vector<Eigen::Triplet<double>> t;
  const int n = 3 * nodes;
  for (int a = 0; a < nodes; ++a) {
    const int b = (a + 1) % nodes;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) {
        const double k = (i == j ? 1.0 : 0.2) + skew * (i - j);  // non-symmetric coupling
        t.emplace_back(3 * a + i, 3 * a + j, k);
        t.emplace_back(3 * b + i, 3 * b + j, k);
        t.emplace_back(3 * a + i, 3 * b + j, -k);
        t.emplace_back(3 * b + i, 3 * a + j, -k);
      }
  }
  for (int q = 0; q < n; ++q) t.emplace_back(q, q, diag * (1.0 + 0.01 * q));
  StaleLuGmres::Matrix m(n, n);
  m.setFromTriplets(t.begin(), t.end());
  m.makeCompressed();
  return m;
}

}  // namespace

// The pseudo-transient solver: the first solve factorises; a slightly different matrix is solved by
// GMRES on the stale LU to the requested tolerance without a factorisation; a very different one
// (or one of another size) is refactorised and solved directly. Every answer is checked on the true
// residual of its own matrix.
TEST(NewtonCore, StaleLuGmresReusesTheFactorisationWhileTheMatrixDriftsSlowly) {
  const int nodes = 60;
  const Eigen::VectorXd b = Eigen::VectorXd::LinSpaced(3 * nodes, -1.0, 2.0);
  StaleLuGmres s;
  Eigen::VectorXd x;
  const auto A = ring_matrix(nodes, 0.5, 0.1);
  ASSERT_TRUE(s.solve(A, b, x, 1e-10, 20));
  EXPECT_EQ(s.stats.factorizations, 1);
  EXPECT_EQ(s.stats.krylov_solves, 0);
  EXPECT_LT((A * x - b).norm(), 1e-12 * b.norm());
  const auto A2 = ring_matrix(nodes, 0.52, 0.11);  // a few per cent away
  ASSERT_TRUE(s.solve(A2, b, x, 1e-10, 20));
  EXPECT_EQ(s.stats.factorizations, 1);
  EXPECT_EQ(s.stats.krylov_solves, 1);
  EXPECT_GT(s.stats.krylov_iterations, 0);
  EXPECT_LE((A2 * x - b).norm(), 1e-10 * b.norm());
  const auto A3 = ring_matrix(nodes, 50.0, -0.3);  // far away: two iterations are not enough
  ASSERT_TRUE(s.solve(A3, b, x, 1e-10, 2));
  EXPECT_EQ(s.stats.factorizations, 2);
  EXPECT_LT((A3 * x - b).norm(), 1e-12 * b.norm());
  const auto A4 = ring_matrix(nodes + 1, 0.5, 0.1);  // another size: factorised
  const Eigen::VectorXd b4 = Eigen::VectorXd::Ones(3 * (nodes + 1));
  ASSERT_TRUE(s.solve(A4, b4, x, 1e-10, 20));
  EXPECT_EQ(s.stats.factorizations, 3);
  EXPECT_LT((A4 * x - b4).norm(), 1e-12 * b4.norm());
  ASSERT_TRUE(s.solve(A4, Eigen::VectorXd::Zero(3 * (nodes + 1)), x));  // zero right-hand side
  EXPECT_EQ(x.norm(), 0.0);
}

namespace {
// A 3-D simple-cubic "contact network" of n³ nodes with 6 unknowns each: every bond couples its two
// nodes by a non-symmetric 6×6 block both ways (the structure of the implicit route's Jacobians).
StaleLuGmres::Matrix lattice_jacobian(int n) {
  std::vector<Eigen::Triplet<double>> t;
  const auto id = [n](int i, int j, int k) { return 6 * ((i * n + j) * n + k); };
  const auto bond = [&](int a, int b) {
    for (int p = 0; p < 6; ++p)
      for (int q = 0; q < 6; ++q) {
        const double v = (p == q ? 1.0 : 0.1) + 0.05 * (p - q);
        t.emplace_back(a + p, a + q, v);
        t.emplace_back(b + p, b + q, v);
        t.emplace_back(a + p, b + q, -v);
        t.emplace_back(b + p, a + q, -0.9 * v);
      }
  };
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      for (int k = 0; k < n; ++k) {
        if (i + 1 < n) bond(id(i, j, k), id(i + 1, j, k));
        if (j + 1 < n) bond(id(i, j, k), id(i, j + 1, k));
        if (k + 1 < n) bond(id(i, j, k), id(i, j, k + 1));
      }
  const int N = 6 * n * n * n;
  for (int q = 0; q < N; ++q) t.emplace_back(q, q, 0.5);
  StaleLuGmres::Matrix m(N, N);
  m.setFromTriplets(t.begin(), t.end());
  m.makeCompressed();
  return m;
}
}  // namespace

// The LU's column ordering (newton/ordering.hpp): a permutation, CHOLMOD's nested dissection on this
// machine's SuiteSparse, an exact solve, and less fill than COLAMD on a 3-D network's pattern
// (the reason it replaced COLAMD; the measured times are in the header).
TEST(NewtonCore, SymmetricFillOrderingIsAPermutationAndFillsLessThanColamd) {
  const auto A = lattice_jacobian(12);  // 10 368 unknowns
  Eigen::VectorXi p;
  const FillOrdering used = symmetric_fill_ordering(A, p);
  EXPECT_EQ(used, FillOrdering::NestedDissection);
  ASSERT_EQ(p.size(), A.rows());
  std::vector<int> seen(p.size(), 0);
  for (Eigen::Index k = 0; k < p.size(); ++k) {
    ASSERT_GE(p[k], 0);
    ASSERT_LT(p[k], p.size());
    ++seen[p[k]];
  }
  for (int s : seen) ASSERT_EQ(s, 1);
  Eigen::SparseLU<StaleLuGmres::Matrix, SymmetricFillOrdering<int>> lu;
  lu.compute(A);
  ASSERT_EQ(lu.info(), Eigen::Success);
  Eigen::SparseLU<StaleLuGmres::Matrix, Eigen::COLAMDOrdering<int>> ref;
  ref.compute(A);
  ASSERT_EQ(ref.info(), Eigen::Success);
  const Eigen::VectorXd b = Eigen::VectorXd::LinSpaced(A.rows(), -1.0, 1.0);
  const Eigen::VectorXd x = lu.solve(b);
  EXPECT_LT((A * x - b).norm(), 1e-10 * b.norm());
  EXPECT_LT((x - Eigen::VectorXd(ref.solve(b))).norm(), 1e-8 * x.norm());
  const double fill = static_cast<double>(lu.nnzL() + lu.nnzU()), fill_colamd = static_cast<double>(ref.nnzL() + ref.nnzU());
  std::printf("nnz(L+U): symmetric fill ordering %.0f, COLAMD %.0f (%.2fx)\n", fill, fill_colamd, fill_colamd / fill);
  EXPECT_LT(fill, fill_colamd);
  // Degenerate input: an empty matrix falls back to COLAMD without touching CHOLMOD.
  EXPECT_EQ(symmetric_fill_ordering(StaleLuGmres::Matrix(0, 0), p), FillOrdering::Colamd);
}
