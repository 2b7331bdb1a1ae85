#include "friction/step_program.hpp"

#include <algorithm>

#include "contact/static_law.hpp"
#include "friction/friction.hpp"

namespace packrelax::friction::detail {

StepProgram::StepProgram(const HistoryStepProblem& p, const HistoryStepOptions& o)
    : nc(p.contacts.size()),
      S(p.force_scale),
      L(p.torque_length),
      w(o.displacement_weight),
      delta(o.cone_smoothing),
      penalty(o.imbalance_penalty) {
  block_of.assign(p.balanced.size(), -1);
  for (std::size_t s = 0; s < p.balanced.size(); ++s)
    if (p.balanced[s]) block_of[s] = static_cast<int>(nb++);
  double kbar = 0;
  for (const auto& k : p.contacts) kbar += k.normal_stiffness;
  h = nc > 0 ? S / (kbar / static_cast<double>(nc)) : 1.0;
  for (std::size_t s = 0; s < p.balanced.size(); ++s)
    if (block_of[s] >= 0) trust.push_back(p.max_displacement[s] / h);
  rhs.assign(static_cast<std::size_t>(n_linear()), 0.0);
  for (std::size_t s = 0; s < p.balanced.size(); ++s)
    if (block_of[s] >= 0)
      for (int r = 0; r < 3; ++r) rhs[6 * block_of[s] + r] = -p.external_force[s][r] / S;
  std::vector<Entry> e;
  for (std::size_t c = 0; c < nc; ++c) {
    const HistoryStepContact& k = p.contacts[c];
    const auto [a, b] = tangent_frame(k.normal);
    t1.push_back(a);
    t2.push_back(b);
    mu.push_back(k.friction);
    start.emplace_back(k.normal_force / S, k.tangential_force.dot(a) / S, k.tangential_force.dot(b) / S);
    target.emplace_back(k.target_force.dot(k.normal) / S, k.target_force.dot(a) / S, k.target_force.dot(b) / S);
    rhs[6 * nb + c] = k.normal_force / S;
    add_contact(c, k, e);
  }
  for (int r = 0; r < static_cast<int>(6 * nb); ++r) {
    e.push_back({r, slack_col(r), 1.0});
    e.push_back({r, slack_col(r) + 1, -1.0});
  }
  std::sort(e.begin(), e.end(), [](const Entry& x, const Entry& y) { return x.row != y.row ? x.row < y.row : x.col < y.col; });
  for (const Entry& x : e) {
    if (!linear.empty() && linear.back().row == x.row && linear.back().col == x.col) linear.back().v += x.v;
    else linear.push_back(x);
  }
}

// The linear rows' entries of one contact (history_step.hpp's G, H and Hertz row, scaled).
void StepProgram::add_contact(std::size_t c, const HistoryStepContact& k, std::vector<Entry>& e) const {
  const Vec3& n = k.normal;
  const Mat3 P = Mat3::Identity() - n * n.transpose();
  const Mat3 G = (k.normal_force * Mat3::Identity() - n * k.tangential_force.transpose()) * P / k.distance;
  const Vec3 nxft = n.cross(k.tangential_force);
  const Mat3 Ft = contact::skew(k.tangential_force);
  const int fc = static_cast<int>(3 * c);
  const Index side[2] = {k.i, k.j};
  const double sign[2] = {1.0, -1.0}, lever[2] = {k.lever_i, k.lever_j};
  const Vec3 nt1 = n.cross(t1[c]), nt2 = n.cross(t2[c]);
  for (int s = 0; s < 2; ++s) {
    const int bs = block_of[side[s]];
    if (bs < 0) continue;
    const Mat3 H = -0.5 * nxft * n.transpose() + lever[s] * Ft * P / k.distance;
    for (int r = 0; r < 3; ++r) {
      const int fr = 6 * bs + r, tr = fr + 3;
      e.push_back({fr, fc, sign[s] * n[r]});
      e.push_back({fr, fc + 1, sign[s] * t1[c][r]});
      e.push_back({fr, fc + 2, sign[s] * t2[c][r]});
      e.push_back({tr, fc + 1, -lever[s] * nt1[r] / L});
      e.push_back({tr, fc + 2, -lever[s] * nt2[r] / L});
      for (int q = 0; q < 2; ++q) {
        const int bq = block_of[side[q]];
        if (bq < 0) continue;
        for (int m = 0; m < 3; ++m) {
          e.push_back({fr, u_col(bq) + m, sign[s] * sign[q] * G(r, m) * h / S});
          e.push_back({tr, u_col(bq) + m, sign[q] * H(r, m) * h / (S * L)});
        }
      }
    }
  }
  const int hr = static_cast<int>(6 * nb + c);
  e.push_back({hr, fc, 1.0});
  for (int q = 0; q < 2; ++q) {
    const int bq = block_of[side[q]];
    if (bq < 0) continue;
    for (int m = 0; m < 3; ++m) e.push_back({hr, u_col(bq) + m, sign[q] * k.normal_stiffness * n[m] * h / S});
  }
}

}  // namespace packrelax::friction::detail
