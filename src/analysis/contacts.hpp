#pragma once
// Contact statistics (paper §IX–X): slipping fraction q, isostatic number z_iso, critical cluster l*.
#include <cstdint>
#include <utility>
#include <vector>

#include "analysis/table.hpp"
#include "analysis/voronoi.hpp"
#include "model/static_state.hpp"

namespace packrelax::analysis {

// Isostatic contact number for frictional spheres in D = 3 with rotations (paper eq. ISO):
//   z_iso = D(D + 1)/(D − q) = 12/(3 − q),  4 ≤ z_iso ≤ 6.
double isostatic_z(double q);

// q = fraction of the contacts in scope (in_scope[c] != 0, F_n > 0) at the slipping threshold,
//   |F_t| ≥ μ F_n (1 − ε)   (model/slip_threshold.hpp: the definition the routes' `sliding` flag uses).
// ε is relative to the cap μ F_n. The route's own `sliding` flag is not read: q depends on the
// forces only. Contacts with F_n ≤ 0 carry no cone and are left out (counted in `skipped`).
struct SlipFraction {
  double q = 0;
  std::size_t contacts = 0, at_threshold = 0, skipped = 0;
};
SlipFraction slip_fraction(const std::vector<ContactRecord>& contacts, const std::vector<char>& in_scope,
                           double mu, double epsilon);

// q(ε) over `epsilons` (table "q_scan": epsilon, q, at_threshold, contacts), so that the reader
// sees how sharp the threshold is.
Table slip_fraction_scan(const std::vector<ContactRecord>& contacts, const std::vector<char>& in_scope, double mu,
                         const std::vector<double>& epsilons);

// The default ε grid of the scan: 0, then 10^(k/4) for 10⁻¹⁶ ≤ ε ≤ 10⁻¹, then 0.2 and 0.5.
std::vector<double> default_q_epsilon_scan();

// Critical cluster size. The analysed region (convex hull of the analysed centres) is covered by
// cubic grids of edge l; only cells lying entirely inside the region count (a cell cut by the
// boundary would look smaller than l). For one grid,
//   Z_int(l) = 2 Σ_cells C_cell / Σ_cells N_cell,
// N_cell = analysed spheres with centre in the cell, C_cell = contacts with both spheres in it.
// Z_int is averaged over `offsets` grid origins (quasi-random R₃ shifts in [0, l)³).
struct ClusterOptions {
  double l_min = 2.0, l_max = 20.0, l_step = 0.5;  // [d]
  int offsets = 8;
  void validate() const;
};
// positions in d; `pairs` are contacts between analysed spheres (indices into positions).
Table internal_contact_curve(const std::vector<Vec3>& positions, const std::vector<char>& analysed,
                             const std::vector<std::pair<Index, Index>>& pairs, const ClusterOptions& opt);

enum class LStarStatus : std::uint8_t {
  Found,       // Z_int crosses z_iso inside the grid: l* interpolated linearly between grid points
  AtMinimum,   // Z_int ≥ z_iso already at l_min: l* ≤ l_min (value = l_min)
  NotReached,  // Z_int < z_iso over the whole grid (region too small, or hypostatic): value NaN
  Unavailable, // no z_iso (no forces) or no curve
};
const char* to_string(LStarStatus s);
struct LStar {
  double value = 0;
  LStarStatus status = LStarStatus::Unavailable;
};
// l* = smallest l with Z_int(l) ≥ z_iso.
LStar critical_cluster_size(const Table& curve, double z_iso);

}  // namespace packrelax::analysis
