#include "relax/implicit/implicit.hpp"

#include "relax/implicit/solver.hpp"

namespace packrelax::implicit {

ImplicitResult relax_implicit(const Packing& packing, const Material& material, const ImplicitOptions& options,
                              const TangentialHistory* carry_over) {
  options.validate();
  material.validate();
  if (packing.mobility.size() != packing.size()) throw InputError("implicit: the packing has no mobile/fixed selection");
  detail::ImplicitSolver solver(packing, material, options, carry_over);
  return solver.solve();
}

friction::FrictionProblem friction_problem_at(const StaticState& s) {
  Vec3 centroid = Vec3::Zero();
  for (const auto& x : s.positions) centroid += x;
  if (!s.positions.empty()) centroid /= static_cast<double>(s.positions.size());
  std::vector<Vec3> centres(s.positions);
  for (auto& x : centres) x -= centroid;
  std::vector<friction::BalanceMode> balance(s.size(), friction::BalanceMode::Fixed);
  for (std::size_t i = 0; i < s.size() && i < s.mobility.size(); ++i)
    if (s.mobility[i] == Mobility::Mobile) balance[i] = friction::BalanceMode::ForceAndTorque;
  std::vector<std::pair<Index, Index>> pairs;
  for (const auto& c : s.contacts) pairs.emplace_back(c.i, c.j);
  friction::FrictionProblem fp = friction::build_friction_problem(centres, s.radii, balance, pairs, s.material, s.gravity);
  if (fp.contacts.size() != s.contacts.size())
    throw InputError("stage 2 at a state: " + std::to_string(s.contacts.size() - fp.contacts.size()) + " of its " +
                     std::to_string(s.contacts.size()) + " contacts do not overlap at its geometry");
  fp.length_scale = s.diameter;
  for (std::size_t c = 0; c < fp.contacts.size(); ++c) {
    const auto& k = s.contacts[c];
    const double sign = fp.contacts[c].normal.dot(k.normal) > 0 ? 1.0 : -1.0;  // force on fp's sphere i
    fp.initial_forces.push_back(sign * (k.normal_force * k.normal + k.tangential_force));
  }
  return fp;
}

}  // namespace packrelax::implicit
