#include "relax/implicit/bed.hpp"

#include <cmath>
#include <limits>
#include <map>
#include <string>

namespace packrelax::implicit::detail {

Scales::Scales(const Packing& packing, const Material& material, const Vec3& gravity)
    : d(packing.nominal_diameter > 0 ? packing.nominal_diameter : material.bead_diameter),
      R(0.5 * d),
      mass(material.bead_mass(d)),
      mg(mass * gravity),
      pp(contact::pair_properties(material, R, R, mass, 0.0, contact::DampingOptions::none())),
      pp_trial(pp) {
  pp_trial.mu = std::numeric_limits<double>::infinity();
  F0 = mg.norm() > 0 ? mg.norm() : pp.kn * std::pow(d, 1.5) * 1e-9;
}

BedState::BedState(const Packing& packing_, const Material& material_, const ImplicitOptions& options,
                   const TangentialHistory* carry_over)
    : packing(packing_), material(material_), opt(options), scales(packing_, material_, options.gravity), n(packing_.size()) {
  fixed.resize(n);
  for (std::size_t i = 0; i < n; ++i) fixed[i] = packing.mobility[i] == Mobility::Fixed;
  for (const auto& x : packing.centres) centroid += x;
  if (n > 0) centroid /= static_cast<double>(n);
  centres.resize(n);
  for (std::size_t i = 0; i < n; ++i) centres[i] = packing.centres[i] - centroid;
  step_start = centres;
  rotations.assign(n, Vec3::Zero());
  if (carry_over) history = carry_over->springs;
  isolated.assign(n, false);
  frozen_few.assign(n, false);
}

NetworkChange network_change(const ForceEvaluation& before, const ForceEvaluation& after) {
  std::map<Key, const contact::ContactForce*> was;
  for (const auto& c : before.contacts) was[c.key] = &c.force;
  NetworkChange out;
  double dn = 0, dt = 0, fn = 0;
  for (const auto& c : after.contacts) {
    const auto it = was.find(c.key);
    if (it == was.end()) continue;
    ++out.common;
    dn += std::abs(c.force.normal_force_elastic - it->second->normal_force_elastic);
    dt += (c.force.tangential_force - it->second->tangential_force).norm();
    fn += it->second->normal_force_elastic;
  }
  out.mean_normal_change = fn > 0 ? dn / fn : 0;
  out.mean_tangential_change = fn > 0 ? dt / fn : 0;
  return out;
}

std::vector<bool> BedState::well_connected(const ForceEvaluation& f) const {
  std::vector<int> contacts(n, 0);
  for (const auto& c : f.contacts) ++contacts[c.key.first], ++contacts[c.key.second];
  std::vector<bool> out(n, false);
  for (std::size_t i = 0; i < n; ++i) out[i] = !inactive(i) && contacts[i] >= 3;
  return out;
}

std::int64_t BedState::id_of(std::size_t i) const {
  return packing.ids.size() == n ? packing.ids[i] : static_cast<std::int64_t>(i);
}

std::size_t BedState::frozen_count() const {
  std::size_t k = 0;
  for (std::size_t i = 0; i < n; ++i) k += frozen(i);
  return k;
}

void BedState::rebuild_pairs() {
  pairs.clear();
  const double d = scales.d;
  if (n >= 2) {
    for (const auto& p : find_pairs_within(centres, d + opt.skin * d))
      if (!(fixed[p.i] && fixed[p.j])) pairs.push_back(p);
  }
  ++neighbor_rebuilds;
  std::vector<int> partners(n, 0);
  for (const auto& p : pairs) {
    ++partners[p.i];
    ++partners[p.j];
  }
  for (std::size_t i = 0; i < n; ++i) {
    isolated[i] = !fixed[i] && partners[i] == 0;
    if (isolated[i] && opt.rattlers.policy == RattlerPolicy::Error)
      throw InputError("implicit: mobile sphere " + std::to_string(id_of(i)) + " has no neighbour within reach (rattler)");
  }
}

// The DEM kernel for one pair at the current geometry, with the history of the step start and the
// displacements since (a fraction of them for a pair that closed during the step, static_law.hpp).
contact::StaticPairInput BedState::pair_input(const NeighborPair& p) const {
  contact::StaticPairInput in;
  in.xi = centres[p.i];
  in.xj = centres[p.j];
  in.xi0 = step_start[p.i];
  in.xj0 = step_start[p.j];
  in.thi = rotations[p.i];
  in.thj = rotations[p.j];
  in.mobile_i = !fixed[p.i];
  in.mobile_j = !fixed[p.j];
  if (const auto it = history.find({p.i, p.j}); it != history.end()) {
    in.has_history = true;
    in.history = it->second;
  }
  return in;
}

ForceEvaluation BedState::forces(double lambda) const {
  const auto& pp = scales.pp;
  ForceEvaluation st;
  st.net_force.assign(n, Vec3::Zero());
  st.net_torque.assign(n, Vec3::Zero());
  for (std::size_t i = 0; i < n; ++i)
    if (!fixed[i]) st.net_force[i] = lambda * scales.mg;
  for (const auto& p : pairs) {
    Vec3 spring;
    const auto cf = contact::static_pair_force(pp, pair_input(p), spring);
    if (!cf.in_contact) continue;
    const bool sl = pp.mu > 0 && cf.tangential_force.norm() >= pp.mu * cf.normal_force_elastic * (1.0 - opt.sliding_tolerance);
    st.contacts.push_back({{p.i, p.j}, cf, sl, spring});
    st.net_force[p.i] += cf.force_on_i;
    st.net_force[p.j] -= cf.force_on_i;
    st.net_torque[p.i] += cf.torque_on_i;
    st.net_torque[p.j] += cf.torque_on_j;
    st.mean_contact_force += cf.force_on_i.norm();
  }
  st.mean_contact_force =
      st.contacts.empty() ? scales.F0 : st.mean_contact_force / static_cast<double>(st.contacts.size());
  std::size_t na = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (inactive(i)) continue;
    const double fr = st.net_force[i].norm() / st.mean_contact_force;
    st.max_force_ratio = std::max(st.max_force_ratio, fr);
    st.mean_force_ratio += fr;
    st.max_torque_ratio = std::max(st.max_torque_ratio, st.net_torque[i].norm() / (scales.R * st.mean_contact_force));
    ++na;
  }
  if (na) st.mean_force_ratio /= static_cast<double>(na);
  return st;
}

void BedState::commit(const ForceEvaluation& f) {
  history.clear();
  for (const auto& c : f.contacts) history[c.key] = c.spring;
  restart_step_here();
}

void BedState::restart_step_here() {
  step_start = centres;
  std::fill(rotations.begin(), rotations.end(), Vec3::Zero());
}

void BedState::return_to_step_start() {
  centres = step_start;
  std::fill(rotations.begin(), rotations.end(), Vec3::Zero());
}

ActiveDofs BedState::active_dofs() const {
  ActiveDofs a;
  a.dof.assign(n, -1);
  for (std::size_t i = 0; i < n; ++i) {
    if (inactive(i)) continue;
    a.dof[i] = 6 * static_cast<int>(a.sphere_of.size());
    a.sphere_of.push_back(static_cast<Index>(i));
  }
  return a;
}

double BedState::residual_norm(const ForceEvaluation& f) const {
  const double F0 = scales.F0, R = scales.R;
  double s2 = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (inactive(i)) continue;
    s2 += f.net_force[i].squaredNorm() / (F0 * F0) + f.net_torque[i].squaredNorm() / (F0 * F0 * R * R);
  }
  return std::sqrt(s2);
}

double BedState::sphere_residual(const ForceEvaluation& f, std::size_t i) const {
  const double F0 = scales.F0, R = scales.R;
  return std::sqrt(f.net_force[i].squaredNorm() / (F0 * F0) + f.net_torque[i].squaredNorm() / (F0 * F0 * R * R));
}

double BedState::sphere_ratio(const ForceEvaluation& f, std::size_t i) const {
  return std::max(f.net_force[i].norm(), f.net_torque[i].norm() / scales.R) / f.mean_contact_force;
}

std::size_t BedState::freeze_underconstrained(const ForceEvaluation& f, bool mechanisms) {
  std::vector<int> nc(n, 0), nsl(n, 0);
  for (const auto& c : f.contacts) {
    ++nc[c.key.first];
    ++nc[c.key.second];
    nsl[c.key.first] += c.sliding;
    nsl[c.key.second] += c.sliding;
  }
  std::size_t count = 0;
  for (std::size_t i = 0; i < n; ++i) {
    // ≤ 2 contacts, or 3 contacts that all slide (a mechanism: the tangential forces are fixed at
    // μN along the slip, the sphere keeps sliding until its contact set changes).
    if (inactive(i) || (nc[i] > 2 && !(mechanisms && nc[i] == 3 && nsl[i] == 3))) continue;
    if (sphere_ratio(f, i) <= opt.target_force_ratio) continue;
    frozen_few[i] = true;
    ++count;
  }
  return count;
}

}  // namespace packrelax::implicit::detail
