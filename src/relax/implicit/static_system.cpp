#include "relax/implicit/static_system.hpp"

namespace packrelax::implicit::detail {

namespace {

// Adds −∂(pair rows)/∂(pair columns) of one pair's 9 × 12 Jacobian J, scaled, to the triplets.
// Rows of J: (F on i, τ_i, τ_j); columns: (x_i, θ_i, x_j, θ_j).
void add_pair_jacobian(const contact::Mat9x12& J, int di, int dj, double d, double fs, double ts,
                       std::vector<Eigen::Triplet<double>>& trip) {
  const int cols[4] = {di, di >= 0 ? di + 3 : -1, dj, dj >= 0 ? dj + 3 : -1};
  const double cscale[4] = {d, 1.0, d, 1.0};
  struct RowBlock {
    int row;
    int src;
    double scale;
  };
  const RowBlock rows[4] = {{di, 0, fs}, {di >= 0 ? di + 3 : -1, 3, ts}, {dj, 0, -fs}, {dj >= 0 ? dj + 3 : -1, 6, ts}};
  for (const auto& rb : rows) {
    if (rb.row < 0) continue;
    for (int cb = 0; cb < 4; ++cb) {
      if (cols[cb] < 0) continue;
      for (int a = 0; a < 3; ++a)
        for (int c = 0; c < 3; ++c) {
          const double v = -rb.scale * cscale[cb] * J(rb.src + a, 3 * cb + c);
          if (v != 0.0) trip.emplace_back(rb.row + a, cols[cb] + c, v);
        }
    }
  }
}

}  // namespace

void assemble_static_system(const BedState& bed, double lambda, const ActiveDofs& active, newton::Vector& r,
                            std::vector<Eigen::Triplet<double>>* jacobian,
                            const std::vector<contact::SlipBranch>* branches) {
  const Scales& s = bed.scales;
  const double fs = 1.0 / s.F0, ts = 1.0 / (s.F0 * s.R);
  const Vec3 w = lambda * s.mg;
  r.setZero(active.size());
  for (std::size_t b = 0; b < active.blocks(); ++b) r.segment<3>(6 * b) = fs * w;
  contact::Mat9x12 J;
  for (std::size_t k = 0; k < bed.pairs.size(); ++k) {
    const auto& p = bed.pairs[k];
    const int di = active.dof[p.i], dj = active.dof[p.j];
    if (di < 0 && dj < 0) continue;
    const auto in = bed.pair_input(p);
    const contact::SlipBranch branch = branches ? (*branches)[k] : contact::SlipBranch::Kernel;
    contact::ContactForce cf;
    if (jacobian) {
      cf = contact::static_pair_jacobian(s.pp, in, J, nullptr, branch);
    } else {
      Vec3 spring;
      cf = contact::static_pair_force_on(s.pp, in, branch, spring);
    }
    if (!cf.in_contact) continue;
    if (di >= 0) {
      r.segment<3>(di) += fs * cf.force_on_i;
      r.segment<3>(di + 3) += ts * cf.torque_on_i;
    }
    if (dj >= 0) {
      r.segment<3>(dj) -= fs * cf.force_on_i;
      r.segment<3>(dj + 3) += ts * cf.torque_on_j;
    }
    if (jacobian) add_pair_jacobian(J, di, dj, s.d, fs, ts, *jacobian);
  }
}

}  // namespace packrelax::implicit::detail
