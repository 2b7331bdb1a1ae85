// Stage 2's per-contact terms (friction/contact_terms.hpp): gradients and Hessians against central
// finite differences, the convexified cone curvature, and the projection onto the cone.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <vector>

#include <Eigen/Eigenvalues>

#include "friction/contact_terms.hpp"

using namespace packrelax;
using namespace packrelax::friction;

namespace {

// Scaled force points (f_n, f_t1, f_t2) with f_n > 0: well inside the cone, on it (μ = 0.28),
// outside it, near the smoothing scale of the normal term, large, and nearly tangential.
const std::vector<Vec3>& points() {
  static const std::vector<Vec3> p{{1.0, 0.1, -0.05}, {2.0, 0.28 * 2.0 * 0.6, 0.28 * 2.0 * 0.8}, {0.5, 0.9, 0.3},
                                   {3e-8, 1e-9, 0.0},  {1e3, -40.0, 25.0},                     {1e-3, 0.5, -0.2}};
  return p;
}

// Central differences of value → gradient and of gradient → Hessian, the step 1e-6 of the term's
// length scale at f (|f|, or the normal term's smoothing ε where that is larger).
void expect_derivatives(const std::function<ContactTerm(const Vec3&)>& term, const Vec3& f, double rel_tol,
                        double scale_floor = 1e-8) {
  const ContactTerm t = term(f);
  const double h = 1e-6 * std::max(f.norm(), scale_floor);
  for (int k = 0; k < 3; ++k) {
    Vec3 fp = f, fm = f;
    fp[k] += h;
    fm[k] -= h;
    const ContactTerm tp = term(fp), tm = term(fm);
    const double g_fd = (tp.value - tm.value) / (2 * h);
    const double g_scale = std::max(t.gradient.norm(), 1e-12);
    EXPECT_NEAR(t.gradient[k], g_fd, rel_tol * g_scale) << "gradient " << k << " at " << f.transpose();
    const Vec3 h_fd = (tp.gradient - tm.gradient) / (2 * h);
    const double h_scale = std::max(t.hessian.norm(), 1e-12);
    for (int j = 0; j < 3; ++j)
      EXPECT_NEAR(t.hessian(j, k), h_fd[j], rel_tol * h_scale) << "Hessian (" << j << "," << k << ") at " << f.transpose();
  }
  EXPECT_LT((t.hessian - t.hessian.transpose()).norm(), 1e-14 * std::max(t.hessian.norm(), 1.0));
}

double min_eigenvalue(const Mat3& m) { return Eigen::SelfAdjointEigenSolver<Mat3>(m).eigenvalues().minCoeff(); }

}  // namespace

TEST(FrictionTerms, ComplementaryEnergyDerivativesMatchFiniteDifferences) {
  for (const double eps : {1e-8, 1e-3})
    for (const Vec3& f : points())
      expect_derivatives([&](const Vec3& v) { return complementary_energy(2.5, 0.7, eps, v); }, f, 1e-6, eps);
}

TEST(FrictionTerms, ComplementaryEnergyIsTheHertzAndMindlinCompliance) {
  // Well above ε the normal term is (3/5) a f^{5/3}, whose derivative a f^{2/3} is the overlap.
  const Vec3 f(2.0, 0.3, -0.4);
  const ContactTerm t = complementary_energy(1.5, 0.8, 1e-8, f);
  EXPECT_NEAR(t.value, 0.6 * 1.5 * std::pow(2.0, 5.0 / 3.0) + 0.5 * 0.8 * 0.25, 1e-12);
  EXPECT_NEAR(t.gradient[0], 1.5 * std::pow(2.0, 2.0 / 3.0), 1e-12);
  EXPECT_NEAR(t.gradient[1], 0.8 * 0.3, 1e-15);
  EXPECT_GT(min_eigenvalue(t.hessian), 0.0);
}

TEST(FrictionTerms, CoulombConeDerivativesMatchFiniteDifferences) {
  for (const double mu : {0.1, 0.28, 1.0})
    for (const double delta : {0.0, 1e-8, 1e-3})
      for (const Vec3& f : points())
        expect_derivatives([&](const Vec3& v) { return coulomb_cone(mu, delta, v); }, f, 1e-6, std::max(delta, 1e-8));
}

// The rounded apex: smooth at F = 0 (finite gradient and curvature 1/δ), its vertex at f_n = δ/μ,
// inside the true cone everywhere and within δ of it.
TEST(FrictionTerms, RoundedConeApexIsSmoothAndInsideTheCone) {
  const double mu = 0.28, delta = 1e-8;
  const ContactTerm apex = coulomb_cone(mu, delta, Vec3::Zero());
  EXPECT_NEAR(apex.value, -delta, 1e-24);
  EXPECT_TRUE(apex.gradient.allFinite());
  EXPECT_NEAR(apex.hessian.norm(), std::sqrt(3.0) / delta, 1e-6 / delta);
  EXPECT_NEAR(coulomb_cone(mu, delta, Vec3(delta / mu, 0, 0)).value, 0.0, 1e-22);
  expect_derivatives([&](const Vec3& v) { return coulomb_cone(mu, delta, v); }, Vec3(1e-9, 2e-10, 0), 1e-5, delta);
  for (const Vec3& f : points()) {
    const double rounded = coulomb_cone(mu, delta, f).value, sharp = coulomb_cone(mu, 0.0, f).value;
    EXPECT_LE(rounded, sharp);  // equal in double precision once |f| ≫ δ
    EXPECT_LE(sharp - rounded, delta);
  }
}

TEST(FrictionTerms, SharpCoulombConeIsZeroOnTheConeAndConcave) {
  const double mu = 0.28;
  const Vec3 on(2.0, mu * 2.0 * 0.6, mu * 2.0 * 0.8);  // |f_t| = μ f_n
  EXPECT_NEAR(coulomb_cone(mu, 0.0, on).value, 0.0, 1e-14);
  EXPECT_GT(coulomb_cone(mu, 0.0, Vec3(1.0, 0.1, 0.0)).value, 0.0);
  EXPECT_LT(coulomb_cone(mu, 0.0, Vec3(1.0, 0.5, 0.0)).value, 0.0);
  for (const Vec3& f : points()) {
    const Mat3 h = coulomb_cone(mu, 0.0, f).hessian;
    EXPECT_LT(Eigen::SelfAdjointEigenSolver<Mat3>(h).eigenvalues().maxCoeff(), 1e-12 / f.norm()) << f.transpose();
    // Zero curvature along the force itself (the cone is a cone), −1/|f| across it.
    EXPECT_NEAR((h * f).norm(), 0.0, 1e-12);
    EXPECT_NEAR(min_eigenvalue(h) * f.norm(), -1.0, 1e-12);
  }
}

// The Lagrangian block σ∇²J + w(λ) ∇²g: exact for λ ≤ 0 with either curvature; for λ > 0 (an
// estimate of the wrong sign) the exact block can be indefinite, the convex one never is.
TEST(FrictionTerms, ConvexConeCurvatureKeepsTheLagrangianBlockPositiveDefinite) {
  const double mu = 0.28, a = 1.0, b = 0.5, eps = 1e-8;
  bool exact_was_indefinite = false;
  for (const Vec3& f : points())
    for (const double lambda : {-50.0, -1.0, 0.0, 1.0, 50.0}) {
      const Mat3 hj = complementary_energy(a, b, eps, f).hessian, hg = coulomb_cone(mu, 1e-8, f).hessian;
      const Mat3 exact = hj + cone_hessian_weight(lambda, ConeCurvature::Exact) * hg;
      const Mat3 convex = hj + cone_hessian_weight(lambda, ConeCurvature::Convex) * hg;
      EXPECT_EQ(cone_hessian_weight(lambda, ConeCurvature::Exact), lambda);
      if (lambda <= 0) {
        EXPECT_EQ((convex - exact).norm(), 0.0);
      } else {
        EXPECT_LT((convex - (hj - lambda * hg)).norm(), 1e-12 * convex.norm());  // the wrong sign's |λ|
      }
      EXPECT_GT(min_eigenvalue(convex), 0.0) << "λ " << lambda << " at " << f.transpose();
      exact_was_indefinite = exact_was_indefinite || min_eigenvalue(exact) < 0;
    }
  EXPECT_TRUE(exact_was_indefinite);  // else this test would not distinguish the two
}

// The projection onto the exact cone (μ = 0.28) at points inside it, in its polar cone and in
// between (both half-spaces of f_n): a point of the cone, idempotent, the residual v − P normal to
// P (Moreau), no point of the cone nearer, and its Jacobian against central differences (every
// point is away from the two boundaries, where P is smooth).
TEST(FrictionTerms, ConeProjectionIsTheNearestPointOfTheConeWithItsJacobian) {
  const double mu = 0.28;
  const std::vector<Vec3> pts{{1.0, 0.1, -0.05}, {1.0, 0.6, 0.8},  {-0.1, 0.9, 0.3},
                              {-2.0, 0.1, 0.2},  {0.2, -3.0, 1.0}, {1e-3, 0.5, -0.2}};
  for (const Vec3& v : pts) {
    const ConeProjection p = project_on_cone(mu, v);
    const double s = std::hypot(p.point[1], p.point[2]);
    EXPECT_LE(s, mu * p.point[0] * (1 + 1e-14) + 1e-300);
    EXPECT_LT((project_on_cone(mu, p.point).point - p.point).norm(), 1e-14 * (1 + v.norm()));
    EXPECT_NEAR((v - p.point).dot(p.point), 0.0, 1e-14 * v.squaredNorm());
    // No point of the cone (sampled along rays around the circle) is nearer.
    for (int k = 0; k < 64; ++k)
      for (const double len : {0.01, 0.1, 0.5, 1.0, 2.0, 4.0}) {
        const double a = 2 * M_PI * k / 64;
        const Vec3 q = len * Vec3(1.0, mu * std::cos(a), mu * std::sin(a));
        EXPECT_GE((v - q).norm(), (v - p.point).norm() - 1e-12);
      }
    const double h = 1e-6 * v.norm();
    for (int m = 0; m < 3; ++m) {
      Vec3 e = Vec3::Zero();
      e[m] = h;
      const Vec3 fd = (project_on_cone(mu, v + e).point - project_on_cone(mu, v - e).point) / (2 * h);
      EXPECT_LT((fd - p.jacobian.col(m)).norm(), 1e-7) << "column " << m << " at " << v.transpose();
    }
    EXPECT_LT((p.jacobian - p.jacobian.transpose()).norm(), 1e-15);
    const Eigen::SelfAdjointEigenSolver<Mat3> eig(p.jacobian);
    EXPECT_GE(eig.eigenvalues().minCoeff(), -1e-14);
    EXPECT_LE(eig.eigenvalues().maxCoeff(), 1 + 1e-14);
  }
  // The three regions are all present in the sample.
  EXPECT_EQ(project_on_cone(mu, pts[0]).point, pts[0]);
  EXPECT_EQ(project_on_cone(mu, pts[3]).point, Vec3::Zero());
  EXPECT_GT(project_on_cone(mu, pts[2]).point[0], 0.0);
}

TEST(FrictionTerms, ConeCurvatureNames) {
  EXPECT_STREQ(to_string(ConeCurvature::Convex), "convex");
  EXPECT_STREQ(to_string(ConeCurvature::Exact), "exact");
}
