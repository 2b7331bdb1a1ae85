#include "model/packing.hpp"

#include <algorithm>

namespace packrelax {

std::size_t Packing::count_mobile() const {
  if (mobility.empty()) return size();
  return static_cast<std::size_t>(std::count(mobility.begin(), mobility.end(), Mobility::Mobile));
}

}  // namespace packrelax
