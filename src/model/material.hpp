#pragma once
// Material of the (monodisperse) virtual beads.
//
// Presets are the paper's values (§IV): acrylic E = 3.2 GPa, ν = 0.3, ρ = 1150 kg/m³, μ = 0.28,
// bead diameter 1.59 mm (samples B, D–F); glass E = 70 GPa, ν = 0.2, ρ = 2500 kg/m³, μ = 0.9,
// bead diameter 0.25 mm (fluidised-bed samples). Any value can be overridden after the preset.
#include <string>
#include <string_view>
#include <vector>

#include "model/types.hpp"

namespace packrelax {

struct Material {
  std::string name = "acrylic";
  double youngs_modulus = 3.2e9;  // E [Pa]
  double poisson_ratio = 0.3;     // ν [-]
  double density = 1150.0;        // ρ [kg/m³]
  double friction = 0.28;         // μ, inter-particle Coulomb coefficient [-]
  double bead_diameter = 1.59e-3; // d [m]; physical size when a file is dimensionless

  // G = E / (2(1+ν)).
  double shear_modulus() const { return youngs_modulus / (2.0 * (1.0 + poisson_ratio)); }
  // Mass of one bead of diameter d: ρ π d³ / 6.
  double bead_mass(double diameter) const;

  // Throws InputError naming the offending field (E ≤ 0, ν ∉ (−1, 0.5), ρ ≤ 0, μ < 0, d ≤ 0, NaN).
  void validate() const;

  // "acrylic" or "glass"; throws InputError for any other name, listing the presets.
  static Material preset(std::string_view name);
  static std::vector<std::string> preset_names();
};

}  // namespace packrelax
