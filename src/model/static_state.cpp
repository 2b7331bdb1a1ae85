#include "model/static_state.hpp"

namespace packrelax {

StaticState raw_state(const Packing& packing, const Material& material) {
  StaticState s;
  s.ids = packing.ids;
  s.positions = packing.centres;
  s.initial_positions = packing.centres;
  s.radii.assign(packing.size(), 0.5 * packing.nominal_diameter);
  s.mobility = packing.mobility.empty() ? std::vector<Mobility>(packing.size(), Mobility::Mobile) : packing.mobility;
  s.diameter = packing.nominal_diameter;
  s.material = material;
  s.route = "raw";
  s.has_forces = false;
  return s;
}

}  // namespace packrelax
