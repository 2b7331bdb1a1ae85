#pragma once
// A small perturbed FCC block, the explicit-route tests' bed: nc×nc×nc cubic cells of side √2 d
// (nearest-neighbour distance d), the spheres within ~half a cell of the block's faces fixed, the
// others moved by Gaussian noise of σ = noise·d. Ids 1..n in generation order.
#include <string>

#include "model/packing.hpp"

namespace packrelax::testing {

Packing fcc_block(int nc, double diameter, double noise, unsigned seed, const std::string& source = "fcc_block");

}  // namespace packrelax::testing
