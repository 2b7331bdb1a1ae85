#include "analysis/compare.hpp"

#include <algorithm>
#include <cmath>
#include <string>
#include <unordered_map>

#include "analysis/contacts.hpp"
#include "model/slip_threshold.hpp"
#include "model/types.hpp"

namespace packrelax::analysis {

void CompareOptions::validate() const {
  if (!(std::isfinite(bearing_fraction) && bearing_fraction >= 0))
    throw InputError("compare: the bearing fraction must be finite and >= 0");
  auto bad_eps = [](double e) { return !(std::isfinite(e) && e >= 0 && e < 1); };
  if (bad_eps(q_epsilon)) throw InputError("compare: the q epsilon must be in [0, 1)");
  if (std::any_of(epsilons.begin(), epsilons.end(), bad_eps)) throw InputError("compare: every epsilon must be in [0, 1)");
}

namespace {

std::uint64_t pair_key(const ContactRecord& c) {
  const auto i = static_cast<std::uint64_t>(std::min(c.i, c.j)), j = static_cast<std::uint64_t>(std::max(c.i, c.j));
  return (i << 32) | j;
}

// The contacts in scope: at least one partner mobile in this state.
std::vector<char> in_scope(const StaticState& s) {
  std::vector<char> out(s.contacts.size(), 0);
  for (std::size_t k = 0; k < s.contacts.size(); ++k) {
    const ContactRecord& c = s.contacts[k];
    out[k] = s.mobility[c.i] == Mobility::Mobile || s.mobility[c.j] == Mobility::Mobile;
  }
  return out;
}

std::unordered_map<std::uint64_t, const ContactRecord*> contact_map(const StaticState& s, const std::vector<char>& scope) {
  std::unordered_map<std::uint64_t, const ContactRecord*> m;
  for (std::size_t k = 0; k < s.contacts.size(); ++k)
    if (scope[k]) m.emplace(pair_key(s.contacts[k]), &s.contacts[k]);
  return m;
}

double mean_normal_force(const std::unordered_map<std::uint64_t, const ContactRecord*>& m) {
  double sum = 0;
  for (const auto& kv : m) sum += kv.second->normal_force;
  return m.empty() ? 0.0 : sum / static_cast<double>(m.size());
}

void check_same_spheres(const StaticState& a, const StaticState& b) {
  if (a.size() != b.size())
    throw InputError("compare: the states hold " + std::to_string(a.size()) + " and " + std::to_string(b.size()) +
                     " spheres; they must be two states of the same packing");
  for (std::size_t i = 0; i < a.size(); ++i)
    if (a.ids[i] != b.ids[i])
      throw InputError("compare: sphere " + std::to_string(i) + " has id " + std::to_string(a.ids[i]) + " in the first state and " +
                       std::to_string(b.ids[i]) + " in the second; they must be two states of the same packing");
  if (!a.has_forces || !b.has_forces) throw InputError("compare: a raw packing has no contact forces to compare");
}

// Contacts: common, union, bearing, normal-force change, threshold kept.
void compare_contacts(const StaticState& a, const StaticState& b, const std::vector<char>& scope_a,
                      const std::vector<char>& scope_b, const CompareOptions& o, StateComparison& r) {
  const auto ma = contact_map(a, scope_a), mb = contact_map(b, scope_b);
  r.contacts_a = ma.size();
  r.contacts_b = mb.size();
  const double bear_a = o.bearing_fraction * mean_normal_force(ma), bear_b = o.bearing_fraction * mean_normal_force(mb);
  const double mu_a = a.material.friction, mu_b = b.material.friction;
  double sum_d = 0, sum_f = 0, max_d = 0;
  std::vector<double> gaps;
  for (const auto& [key, cb] : mb) {
    r.bearing_b += cb->normal_force >= bear_b;
    const auto it = ma.find(key);
    if (it == ma.end()) continue;
    const ContactRecord* ca = it->second;
    ++r.common;
    r.bearing_common += ca->normal_force >= bear_a && cb->normal_force >= bear_b;
    const double d = std::abs(cb->normal_force - ca->normal_force);
    sum_d += d;
    max_d = std::max(max_d, d);
    sum_f += 0.5 * (ca->normal_force + cb->normal_force);
    if (!at_slip_threshold(*ca, mu_a, o.q_epsilon)) continue;
    ++r.threshold_a;
    if (at_slip_threshold(*cb, mu_b, o.q_epsilon)) ++r.threshold_kept;
    else gaps.push_back(1.0 - contact_mobilisation(cb->tangential_force.norm(), cb->normal_force, mu_b));
  }
  for (const auto& kv : ma) r.bearing_a += kv.second->normal_force >= bear_a;
  auto share = [](std::size_t num, std::size_t den) { return den ? static_cast<double>(num) / static_cast<double>(den) : NAN; };
  r.common_of_a = share(r.common, r.contacts_a);
  r.common_of_b = share(r.common, r.contacts_b);
  r.common_over_union = share(r.common, r.contacts_a + r.contacts_b - r.common);
  r.bearing_common_over_union = share(r.bearing_common, r.bearing_a + r.bearing_b - r.bearing_common);
  if (r.common > 0 && sum_f > 0) {
    r.mean_normal_force = sum_f / static_cast<double>(r.common);
    r.mean_normal_change = sum_d / sum_f;
    r.max_normal_change = max_d / r.mean_normal_force;
  }
  if (!gaps.empty()) {
    const auto mid = gaps.begin() + static_cast<std::ptrdiff_t>(gaps.size() / 2);
    std::nth_element(gaps.begin(), mid, gaps.end());
    r.threshold_left_median_gap = *mid;
  }
}

void compare_displacements(const StaticState& a, const StaticState& b, StateComparison& r) {
  double sum = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    r.mobility_differs += a.mobility[i] != b.mobility[i];
    if (i < a.initial_positions.size() && i < b.initial_positions.size())
      r.max_start_difference = std::max(r.max_start_difference, (b.initial_positions[i] - a.initial_positions[i]).norm() / a.diameter);
    if (a.mobility[i] != Mobility::Mobile && b.mobility[i] != Mobility::Mobile) continue;
    const double d = (b.positions[i] - a.positions[i]).norm() / a.diameter;
    ++r.spheres_compared;
    sum += d;
    if (d > r.max_displacement || r.max_displacement_id < 0) {
      r.max_displacement = d;
      r.max_displacement_id = a.ids[i];
    }
  }
  if (r.spheres_compared) r.mean_displacement = sum / static_cast<double>(r.spheres_compared);
}

}  // namespace

StateComparison compare_states(const StaticState& a, const StaticState& b, const CompareOptions& options) {
  options.validate();
  check_same_spheres(a, b);
  StateComparison r;
  const auto sa = in_scope(a), sb = in_scope(b);
  compare_contacts(a, b, sa, sb, options, r);
  compare_displacements(a, b, r);
  r.epsilons = options.epsilons;
  for (const double e : options.epsilons) {
    r.q_a.push_back(slip_fraction(a.contacts, sa, a.material.friction, e).q);
    r.q_b.push_back(slip_fraction(b.contacts, sb, b.material.friction, e).q);
  }
  return r;
}

nlohmann::json StateComparison::to_json() const {
  auto num = [](double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); };
  nlohmann::json j;
  j["contacts"] = {{"a", contacts_a}, {"b", contacts_b}, {"common", common}, {"common_of_a", num(common_of_a)},
                   {"common_of_b", num(common_of_b)}, {"common_over_union", num(common_over_union)}};
  j["bearing"] = {{"a", bearing_a}, {"b", bearing_b}, {"common", bearing_common},
                  {"common_over_union", num(bearing_common_over_union)}};
  j["normal_force"] = {{"mean_n", num(mean_normal_force)}, {"mean_change", num(mean_normal_change)},
                       {"max_change", num(max_normal_change)}};
  j["threshold"] = {{"at_threshold_in_a", threshold_a}, {"kept_in_b", threshold_kept},
                    {"left_median_gap", num(threshold_left_median_gap)}};
  nlohmann::json scan = nlohmann::json::array();
  for (std::size_t k = 0; k < epsilons.size(); ++k) scan.push_back({{"epsilon", epsilons[k]}, {"q_a", num(q_a[k])}, {"q_b", num(q_b[k])}});
  j["q_scan"] = scan;
  j["displacement_d"] = {{"spheres", spheres_compared}, {"mean", num(mean_displacement)}, {"max", num(max_displacement)},
                         {"max_id", max_displacement_id}};
  j["same_input"] = {{"mobility_differs", mobility_differs}, {"max_start_difference_d", max_start_difference}};
  return j;
}

}  // namespace packrelax::analysis
