#include "relax/implicit/result.hpp"

#include <algorithm>
#include <functional>
#include <stdexcept>

#include "model/slip_threshold.hpp"

namespace packrelax::implicit::detail {

namespace {

// The active mobile spheres with the largest imbalance (≤ 5).
void find_worst_spheres(const BedState& bed, const ForceEvaluation& last, const std::vector<int>& ncont,
                        ImplicitSummary& S) {
  const std::size_t n = bed.n;
  const double R = bed.scales.R;
  std::vector<int> nsl(n, 0);
  for (const auto& c : last.contacts) {
    nsl[c.key.first] += c.sliding;
    nsl[c.key.second] += c.sliding;
  }
  std::vector<std::pair<double, std::size_t>> worst;
  for (std::size_t i = 0; i < n; ++i)
    if (!bed.inactive(i) && i < last.net_force.size())
      worst.push_back({std::max(last.net_force[i].norm(), last.net_torque[i].norm() / R), i});
  const std::size_t nw = std::min<std::size_t>(5, worst.size());
  std::partial_sort(worst.begin(), worst.begin() + nw, worst.end(), std::greater<>());
  for (std::size_t q = 0; q < nw; ++q) {
    const std::size_t i = worst[q].second;
    ImplicitSummary::ResidualSphere w;
    w.index = static_cast<Index>(i);
    w.id = bed.id_of(i);
    w.force_ratio = last.net_force[i].norm() / last.mean_contact_force;
    w.torque_ratio = last.net_torque[i].norm() / (R * last.mean_contact_force);
    w.contacts = ncont[i];
    w.sliding = nsl[i];
    S.worst_spheres.push_back(w);
  }
}

}  // namespace

void build_stage1_result(const BedState& bed, const ForceEvaluation& last, ImplicitResult& res) {
  ImplicitSummary& S = res.summary;
  const Packing& packing = bed.packing;
  const std::size_t n = bed.n;
  S.max_force_ratio = last.max_force_ratio;
  S.mean_force_ratio = last.mean_force_ratio;
  S.max_torque_ratio = last.max_torque_ratio;
  S.neighbor_rebuilds = bed.neighbor_rebuilds;
  StaticState& out = res.state;
  out.ids = packing.ids;
  if (out.ids.empty())
    for (std::size_t i = 0; i < n; ++i) out.ids.push_back(static_cast<std::int64_t>(i + 1));
  out.positions.resize(n);
  for (std::size_t i = 0; i < n; ++i)  // fixed: bit-exact
    out.positions[i] = bed.fixed[i] ? packing.centres[i] : Vec3(bed.centres[i] + bed.centroid);
  out.initial_positions = packing.centres;
  out.radii.assign(n, bed.scales.R);
  out.mobility = packing.mobility;
  out.net_force = last.net_force;
  out.net_torque = last.net_torque;
  out.diameter = bed.scales.d;
  out.material = bed.material;
  out.gravity = bed.opt.gravity;
  out.route = "implicit";
  out.has_forces = true;
  std::vector<int> ncont(n, 0);
  for (const auto& c : last.contacts) {
    ContactRecord rec;
    rec.i = c.key.first;
    rec.j = c.key.second;
    rec.overlap = c.force.overlap;
    rec.normal = c.force.normal;
    rec.normal_force = c.force.normal_force;
    rec.tangential_force = c.force.tangential_force;
    const double cap = bed.scales.pp.mu * c.force.normal_force_elastic;
    rec.mobilisation = cap > 0 ? std::min(1.0, c.force.tangential_force.norm() / cap) : 0.0;
    rec.sliding = at_slip_threshold(rec, bed.scales.pp.mu);  // from the forces (model/slip_threshold.hpp)
    rec.with_fixed = bed.fixed[rec.i] || bed.fixed[rec.j];
    out.contacts.push_back(rec);
    ++ncont[rec.i];
    ++ncont[rec.j];
    S.n_sliding += rec.sliding;
  }
  S.n_contacts = out.contacts.size();
  S.sliding_fraction = S.n_contacts ? static_cast<double>(S.n_sliding) / static_cast<double>(S.n_contacts) : 0.0;
  double zsum = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (bed.fixed[i]) continue;
    zsum += ncont[i];
    if (bed.isolated[i]) S.frozen_rattlers.push_back(static_cast<Index>(i));
    else if (bed.frozen_few[i]) S.frozen_few_contacts.push_back(static_cast<Index>(i));
    else if (ncont[i] < 2) S.underconstrained.push_back(static_cast<Index>(i));
  }
  S.z_mean = S.n_mobile ? zsum / static_cast<double>(S.n_mobile) : 0.0;
  find_worst_spheres(bed, last, ncont, S);
  for (const auto& c : last.contacts) res.history.springs[c.key] = c.spring;
}

void run_friction_stage(const BedState& bed, const ForceEvaluation& last, const ImplicitOptions& opt, ImplicitResult& res) {
  ImplicitSummary& S = res.summary;
  S.friction_stage = opt.friction_stage == FrictionStage::Off ? FrictionStageStatus::Off : FrictionStageStatus::Run;
  if (opt.friction_stage == FrictionStage::On && !S.converged) S.friction_stage = FrictionStageStatus::SkippedNotConverged;
  if (opt.friction_stage != FrictionStage::Off && S.stop_reason == StopReason::Interrupted)
    S.friction_stage = FrictionStageStatus::SkippedInterrupted;
  if (S.friction_stage != FrictionStageStatus::Run) return;
  const auto t2 = Clock::now();
  const std::size_t n = bed.n;
  // The program friction_problem_at builds for a finished state, here at the route's own
  // centroid-relative geometry, with the frozen spheres held like the fixed ones.
  std::vector<friction::BalanceMode> balance(n, friction::BalanceMode::Fixed);
  for (std::size_t i = 0; i < n; ++i)
    if (!bed.inactive(i)) balance[i] = friction::BalanceMode::ForceAndTorque;
  std::vector<std::pair<Index, Index>> contact_pairs;
  for (const auto& c : last.contacts) contact_pairs.push_back(c.key);
  friction::FrictionProblem fp = friction::build_friction_problem(bed.centres, std::vector<double>(n, bed.scales.R), balance,
                                                                  contact_pairs, bed.material, opt.gravity);
  if (fp.contacts.size() != last.contacts.size())
    throw std::logic_error("implicit: a stage-1 contact does not overlap at the stage-1 geometry");
  fp.length_scale = bed.scales.d;
  for (const auto& c : last.contacts) fp.initial_forces.push_back(c.force.force_on_i);
  friction::FrictionOptions fo = opt.friction;
  if (!fo.stop_requested) fo.stop_requested = opt.stop_requested;
  res.friction = friction::solve_friction(fp, fo);
  S.seconds_stage2 = since(t2);
}

}  // namespace packrelax::implicit::detail
