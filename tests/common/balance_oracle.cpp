#include "balance_oracle.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <stdexcept>

#include <Eigen/Geometry>

namespace packrelax::testing {

namespace {

std::string vec(const Vec3& v) {
  char b[96];
  std::snprintf(b, sizeof b, "(%.6e, %.6e, %.6e)", v.x(), v.y(), v.z());
  return b;
}

std::int64_t id_of(const StaticState& s, Index i) {
  return s.ids.size() == s.size() ? s.ids[static_cast<std::size_t>(i)] : static_cast<std::int64_t>(i);
}

void check_sizes(const StaticState& s) {
  const std::size_t n = s.size();
  if (s.radii.size() != n || s.mobility.size() != n)
    throw std::invalid_argument("balance oracle: positions, radii and mobility differ in size");
  for (const ContactRecord& c : s.contacts)
    if (c.i < 0 || c.j < 0 || static_cast<std::size_t>(c.i) >= n || static_cast<std::size_t>(c.j) >= n || c.i == c.j)
      throw std::invalid_argument("balance oracle: contact (" + std::to_string(c.i) + ", " + std::to_string(c.j) +
                                  ") does not name two spheres of the state");
}

// The per-contact admissibility checks; records the first violation.
void check_contact(const StaticState& s, std::size_t k, const BalanceOptions& o, BalanceReport& r) {
  const ContactRecord& c = s.contacts[k];
  const double mu = s.material.friction, fn = c.normal_force, ft = c.tangential_force.norm();
  std::string why;
  if (fn < 0) {
    ++r.negative_normal;
    why = "F_n < 0";
  }
  if (ft > mu * std::max(fn, 0.0) * (1 + o.cone_tolerance) + o.cone_slack * r.mean_contact_force) {
    ++r.cone_violations;
    why += why.empty() ? "outside the Coulomb cone" : ", outside the Coulomb cone";
  }
  if (mu > 0 && fn > 0 && ft / (mu * fn) > r.max_mobilisation) {
    r.max_mobilisation = ft / (mu * fn);
    r.worst_cone_contact = static_cast<Index>(k);
  }
  const double off = std::abs(c.tangential_force.dot(c.normal)) / (std::abs(fn) + ft > 0 ? std::abs(fn) + ft : 1.0);
  r.max_off_plane = std::max(r.max_off_plane, off);
  if (off > o.plane_tolerance) {
    ++r.off_plane;
    why += why.empty() ? "F_t off the tangent plane" : ", F_t off the tangent plane";
  }
  if (!why.empty() && r.first_violation.empty()) {
    char b[256];
    std::snprintf(b, sizeof b, "contact %zu (ids %lld, %lld): %s: F_n = %.6e N, |F_t| = %.6e N, mu F_n = %.6e N, |F_t.n| = %.3e N",
                  k, static_cast<long long>(id_of(s, c.i)), static_cast<long long>(id_of(s, c.j)), why.c_str(), fn, ft,
                  mu * fn, std::abs(c.tangential_force.dot(c.normal)));
    r.first_violation = b;
  }
}

bool is_excused(const BalanceOptions& o, std::size_t i) {
  return std::find(o.excused.begin(), o.excused.end(), static_cast<Index>(i)) != o.excused.end();
}

}  // namespace

BalanceReport recompute_balance(const StaticState& s, const BalanceOptions& o) {
  check_sizes(s);
  const std::size_t n = s.size();
  BalanceReport r;
  r.contacts = s.contacts.size();
  r.net_force.assign(n, Vec3::Zero());
  r.net_torque.assign(n, Vec3::Zero());
  for (const ContactRecord& c : s.contacts) r.mean_contact_force += (c.normal_force * c.normal + c.tangential_force).norm();
  if (!s.contacts.empty()) r.mean_contact_force /= static_cast<double>(s.contacts.size());
  const Vec3 weight = s.material.bead_mass(s.diameter) * s.gravity;
  for (std::size_t i = 0; i < n; ++i)
    if (s.mobility[i] == Mobility::Mobile) r.net_force[i] = weight;
  for (std::size_t k = 0; k < s.contacts.size(); ++k) {
    const ContactRecord& c = s.contacts[k];
    const auto i = static_cast<std::size_t>(c.i), j = static_cast<std::size_t>(c.j);
    const Vec3 f = c.normal_force * c.normal + c.tangential_force;
    const Vec3 nxft = c.normal.cross(c.tangential_force);
    r.net_force[i] += f;
    r.net_force[j] -= f;
    r.net_torque[i] -= (s.radii[i] - 0.5 * c.overlap) * nxft;
    r.net_torque[j] -= (s.radii[j] - 0.5 * c.overlap) * nxft;
    check_contact(s, k, o, r);
  }
  const double fc = r.mean_contact_force > 0 ? r.mean_contact_force : 1.0;
  for (std::size_t i = 0; i < n; ++i) {
    if (s.mobility[i] != Mobility::Mobile || is_excused(o, i)) continue;
    ++r.mobile;
    const double fr = r.net_force[i].norm() / fc, tr = r.net_torque[i].norm() / (s.radii[i] * fc);
    if (r.worst_force_sphere < 0 || fr > r.max_force_ratio) {
      r.max_force_ratio = fr;
      r.worst_force_sphere = static_cast<Index>(i);
      r.worst_force_id = id_of(s, r.worst_force_sphere);
    }
    if (r.worst_torque_sphere < 0 || tr > r.max_torque_ratio) {
      r.max_torque_ratio = tr;
      r.worst_torque_sphere = static_cast<Index>(i);
      r.worst_torque_id = id_of(s, r.worst_torque_sphere);
    }
  }
  return r;
}

std::string BalanceReport::describe() const {
  char b[320];
  std::snprintf(b, sizeof b,
                "%zu mobile, %zu contacts, <|F_c|> %.6e N, max force ratio %.3e (sphere id %lld), max torque ratio %.3e "
                "(sphere id %lld), max mobilisation %.6f, max |F_t.n|/(F_n+|F_t|) %.1e",
                mobile, contacts, mean_contact_force, max_force_ratio, static_cast<long long>(worst_force_id),
                max_torque_ratio, static_cast<long long>(worst_torque_id), max_mobilisation, max_off_plane);
  return b;
}

::testing::AssertionResult forces_balanced(const BalanceReport& r, double tolerance) {
  if (r.max_force_ratio <= tolerance && r.max_torque_ratio <= tolerance) return ::testing::AssertionSuccess();
  auto failure = ::testing::AssertionFailure();
  failure << "recomputed balance above " << tolerance << ": " << r.describe();
  if (r.max_force_ratio > tolerance) {
    const auto i = static_cast<std::size_t>(r.worst_force_sphere);
    failure << "; sphere " << r.worst_force_sphere << " (id " << r.worst_force_id << "): net force "
            << vec(r.net_force[i]) << " N";
  }
  if (r.max_torque_ratio > tolerance) {
    const auto i = static_cast<std::size_t>(r.worst_torque_sphere);
    failure << "; sphere " << r.worst_torque_sphere << " (id " << r.worst_torque_id << "): net torque "
            << vec(r.net_torque[i]) << " N m";
  }
  return failure;
}

::testing::AssertionResult contacts_admissible(const BalanceReport& r) {
  if (r.negative_normal == 0 && r.cone_violations == 0 && r.off_plane == 0) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << r.negative_normal << " contacts with F_n < 0, " << r.cone_violations
                                       << " outside the Coulomb cone, " << r.off_plane
                                       << " with F_t off the tangent plane; first: " << r.first_violation;
}

BalanceReport expect_balanced(const StaticState& state, double tolerance, const BalanceOptions& options) {
  const BalanceReport r = recompute_balance(state, options);
  EXPECT_GT(r.mobile, 0u) << "no mobile sphere to balance";
  EXPECT_TRUE(forces_balanced(r, tolerance));
  EXPECT_TRUE(contacts_admissible(r));
  return r;
}

}  // namespace packrelax::testing
