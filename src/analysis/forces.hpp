#pragma once
// Force statistics of the analysed region (paper §XI–XII). Only meaningful with has_forces.
//
// Scope: the contacts touching at least one analysed sphere. ⟨F_n⟩ is their mean normal force;
// ⟨F_n⟩_layer the mean over those whose midpoint lies in a depth layer. Layers: `depth_layers`
// slabs of equal thickness along −g spanning the analysed centres; depth is measured down from the
// highest analysed centre, in d.
//   F_tot,i = Σ_{contacts of i} F_n                (total normal force on sphere i)
//   P_i     = F_tot,i / A_i × d² / ⟨F⟩             (A_i Voronoi surface area; "pressure")
// Every force is reported rescaled twice: by the global ⟨F_n⟩ ("global") and by ⟨F_n⟩ of the
// sphere's (or contact's) layer ("layer").
#include <vector>

#include "analysis/table.hpp"
#include "model/static_state.hpp"

namespace packrelax::analysis {

struct ForceInput {
  const std::vector<Vec3>* positions = nullptr;         // [d], all spheres
  const std::vector<char>* analysed = nullptr;          // per sphere
  const std::vector<Index>* analysed_list = nullptr;    // analysed sphere indices (order of the per-analysed arrays)
  const std::vector<ContactRecord>* contacts = nullptr;
  const std::vector<char>* in_scope = nullptr;          // per contact
  Vec3 gravity = Vec3(0, 0, -1);
  const std::vector<double>* cell_volume = nullptr;     // per analysed sphere [d³] (NaN: no cell)
  const std::vector<double>* cell_area = nullptr;       // per analysed sphere [d²]
  const std::vector<double>* local_phi = nullptr;       // per analysed sphere
  const std::vector<int>* z = nullptr;                  // per analysed sphere
};
struct ForceOptions {
  int depth_layers = 10;
  int force_bins = 60;
  double force_max = 6.0;
  int volume_bins = 24;
};
struct ForceTables {
  double mean_normal_force = 0;  // ⟨F_n⟩ [N]
  Table distribution, depth_profile, force_vs_z, force_vs_phi, pressure_vs_volume;
};
ForceTables force_tables(const ForceInput& in, const ForceOptions& opt);

// Equal-width bins of `key` between its finite min and max, with the mean/std of `val` per
// non-empty bin (pairs with a non-finite key or value are skipped).
struct BinStats {
  std::vector<double> key_mean, val_mean, val_std, count;
};
BinStats bin_by(const std::vector<double>& key, const std::vector<double>& val, int bins);

}  // namespace packrelax::analysis
