#pragma once
// Internal to the implicit route: the residual of the static law and its Jacobian over the active
// spheres, for the consistent Newton steps of the pseudo-transient path and of the polish.
#include <vector>

#include <Eigen/Sparse>

#include "contact/static_law.hpp"
#include "newton/newton.hpp"
#include "relax/implicit/bed.hpp"

namespace packrelax::implicit::detail {

// The static law's residual R = Σ_c kernel force/torque + λ m g, scaled (force/F0, torque/(F0 R)) per
// active sphere block in the block order of `active`, at the bed's current geometry with the history
// of the step start; and, when `jacobian` is given, the triplets of K = −∂R/∂z (unknowns u/d, θ).
// `branches` (one per pair of bed.pairs) imposes each pair's stick/slip branch; null = the kernel's.
void assemble_static_system(const BedState& bed, double lambda, const ActiveDofs& active, newton::Vector& r,
                            std::vector<Eigen::Triplet<double>>* jacobian,
                            const std::vector<contact::SlipBranch>* branches = nullptr);

}  // namespace packrelax::implicit::detail
