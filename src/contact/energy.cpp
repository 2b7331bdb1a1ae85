#include "contact/energy.hpp"

#include <cassert>
#include <cmath>

namespace packrelax::contact {

namespace {
Mat3 cross_matrix(const Vec3& a) {
  Mat3 m;
  m << 0, -a.z(), a.y(), a.z(), 0, -a.x(), -a.y(), a.x(), 0;
  return m;
}
}  // namespace

double hertz_energy(double kn, double radius_sum, const Vec3& xi, const Vec3& xj) {
  const double xi_n = radius_sum - (xi - xj).norm();
  if (xi_n <= 0) return 0.0;
  return 0.4 * kn * xi_n * xi_n * std::sqrt(xi_n);
}

Mat3 hertz_hessian_block(double kn, double radius_sum, const Vec3& xi, const Vec3& xj, bool project) {
  const Vec3 d = xi - xj;
  const double r = d.norm();
  const double xi_n = radius_sum - r;
  if (xi_n <= 0) return Mat3::Zero();
  const Vec3 n = d / r;
  const double sq = std::sqrt(xi_n);
  const Mat3 nn = n * n.transpose();
  Mat3 h = 1.5 * kn * sq * nn;
  if (!project) h -= (kn * xi_n * sq / r) * (Mat3::Identity() - nn);
  return h;
}

EnergyTerm<6> hertz_energy_derivatives(double kn, double radius_sum, const Vec3& xi, const Vec3& xj, bool project) {
  EnergyTerm<6> t;
  const Vec3 d = xi - xj;
  const double r = d.norm();
  const double xi_n = radius_sum - r;
  if (xi_n <= 0) return t;
  const Vec3 n = d / r;
  const double sq = std::sqrt(xi_n);
  const double fn = kn * xi_n * sq;
  t.value = 0.4 * fn * xi_n;
  t.gradient.head<3>() = -fn * n;
  t.gradient.tail<3>() = fn * n;
  const Mat3 h = hertz_hessian_block(kn, radius_sum, xi, xj, project);
  t.hessian.topLeftCorner<3, 3>() = h;
  t.hessian.bottomRightCorner<3, 3>() = h;
  t.hessian.topRightCorner<3, 3>() = -h;
  t.hessian.bottomLeftCorner<3, 3>() = -h;
  return t;
}

TangentialLag lag_from_contact(const PairProperties& p, const Vec3& xi, const Vec3& xj, const Vec3& spring) {
  const Vec3 d = xi - xj;
  const double r = d.norm();
  const double xi_n = p.radius_i + p.radius_j - r;
  assert(xi_n > 0 && "lag_from_contact needs overlapping spheres");
  TangentialLag lag;
  lag.normal = d / r;
  lag.lever_i = p.radius_i - 0.5 * xi_n;
  lag.lever_j = p.radius_j - 0.5 * xi_n;
  const double sq = std::sqrt(std::max(xi_n, 0.0));
  lag.stiffness = p.kt * sq;
  lag.normal_force = p.kn * std::max(xi_n, 0.0) * sq;
  lag.mu = p.mu;
  lag.spring0 = spring;
  return lag;
}

Mat3x12 tangential_jacobian(const TangentialLag& lag) {
  const Vec3& n = lag.normal;
  const Mat3 P = Mat3::Identity() - n * n.transpose();
  const Mat3 nx = cross_matrix(n);
  Mat3x12 J;
  J.block<3, 3>(0, 0) = P;
  J.block<3, 3>(0, 3) = lag.lever_i * nx;
  J.block<3, 3>(0, 6) = -P;
  J.block<3, 3>(0, 9) = lag.lever_j * nx;
  return J;
}

Vec3 tangential_displacement(const TangentialLag& lag, const Vec12& q) {
  const Vec3& n = lag.normal;
  const Vec3 s0 = lag.spring0 - n.dot(lag.spring0) * n;
  return s0 + tangential_jacobian(lag) * q;
}

double huber_value(const TangentialLag& lag, const Vec3& s) {
  const double k = lag.stiffness, c = lag.mu * lag.normal_force;
  if (k <= 0 || c <= 0) return 0.0;
  const double a = s.norm();
  if (a <= c / k) return 0.5 * k * a * a;
  return c * a - 0.5 * c * c / k;
}

Vec3 huber_gradient(const TangentialLag& lag, const Vec3& s) {
  const double k = lag.stiffness, c = lag.mu * lag.normal_force;
  if (k <= 0 || c <= 0) return Vec3::Zero();
  const double a = s.norm();
  if (a <= c / k) return k * s;
  return (c / a) * s;
}

Mat3 huber_hessian(const TangentialLag& lag, const Vec3& s) {
  const double k = lag.stiffness, c = lag.mu * lag.normal_force;
  if (k <= 0 || c <= 0) return Mat3::Zero();
  const double a = s.norm();
  if (a <= c / k) return k * Mat3::Identity();
  const Vec3 e = s / a;
  return (c / a) * (Mat3::Identity() - e * e.transpose());
}

EnergyTerm<12> tangential_energy(const TangentialLag& lag, const Vec12& q, bool* sliding) {
  EnergyTerm<12> t;
  const Mat3x12 J = tangential_jacobian(lag);
  const Vec3& n = lag.normal;
  const Vec3 s = (lag.spring0 - n.dot(lag.spring0) * n) + J * q;
  t.value = huber_value(lag, s);
  t.gradient = J.transpose() * huber_gradient(lag, s);
  t.hessian = J.transpose() * huber_hessian(lag, s) * J;
  if (sliding) *sliding = lag.stiffness > 0 && s.norm() > lag.threshold();
  return t;
}

}  // namespace packrelax::contact
