#include "model/material.hpp"

#include <cmath>
#include <numbers>

namespace packrelax {

double Material::bead_mass(double diameter) const {
  return density * std::numbers::pi * diameter * diameter * diameter / 6.0;
}

void Material::validate() const {
  auto bad = [&](const char* what, double v) {
    throw InputError("material '" + name + "': " + what + " = " + std::to_string(v) + " is not valid");
  };
  if (!(std::isfinite(youngs_modulus) && youngs_modulus > 0)) bad("Young's modulus E (must be > 0 Pa)", youngs_modulus);
  if (!(std::isfinite(poisson_ratio) && poisson_ratio > -1.0 && poisson_ratio < 0.5))
    bad("Poisson ratio (must lie in (-1, 0.5))", poisson_ratio);
  if (!(std::isfinite(density) && density > 0)) bad("density (must be > 0 kg/m^3)", density);
  if (!(std::isfinite(friction) && friction >= 0)) bad("friction coefficient (must be >= 0)", friction);
  if (!(std::isfinite(bead_diameter) && bead_diameter > 0)) bad("bead diameter (must be > 0 m)", bead_diameter);
}

Material Material::preset(std::string_view name) {
  Material m;
  if (name == "acrylic") {
    return m;  // the defaults above are the acrylic preset
  }
  if (name == "glass") {
    m.name = "glass";
    m.youngs_modulus = 70e9;
    m.poisson_ratio = 0.2;
    m.density = 2500.0;
    m.friction = 0.9;
    m.bead_diameter = 0.25e-3;
    return m;
  }
  throw InputError("unknown material '" + std::string(name) + "' (presets: acrylic, glass)");
}

std::vector<std::string> Material::preset_names() { return {"acrylic", "glass"}; }

}  // namespace packrelax
