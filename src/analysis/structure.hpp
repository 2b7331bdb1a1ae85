#pragma once
// Radial structure (paper §V–VI). All lengths in units of d; points already divided by d.
//
//   z(r)   = ⟨number of centres at distance ≤ r from a reference centre⟩
//   g(r)   : z(r₁) − z(r₀) = ∫_{r₀}^{r₁} ρ g(r) 4πr² dr  (paper eq. zg), normalised → 1 at large r
//   g_z(r) = d²/(4r²) [z(r + d/2) − z(r − d/2)]          (paper eq. Macse_gzr, r ≥ d/2)
//
// Edge correction ("minus sampling"): a reference sphere i contributes to the g(r) bin [r_b, r_b+1)
// only if its depth inside the convex hull of all centres is ≥ r_b+1, so every shell that is counted
// lies entirely inside the sample; each bin is normalised by its own number of contributing
// references. Neighbours are taken among *all* spheres (fixed, non-analysed), references are the
// analysed spheres. z(r) uses the references whose depth is ≥ its r_max (usually all of them).
#include <cstdint>
#include <vector>

#include "analysis/table.hpp"
#include "model/types.hpp"

namespace packrelax::analysis {

enum class GrNormalisation : std::uint8_t {
  LargeR,   // divide by the mean of g over [norm_r_min, r_max] (paper: g̃ → 1 as r → ∞) (default)
  Density,  // use the density ρ given by the caller (Voronoi: N/ΣV) without rescaling
};

struct PairCorrelation {
  std::vector<double> r_lo, r_hi, g;  // per bin
  std::vector<double> n_ref;          // contributing references per bin
  double density = 0;                 // ρ used [1/d³]
  double norm_factor = 1;             // the LargeR rescaling applied (1 for Density)
};

// Streams every (reference, neighbour) pair below r_max through a cell list into the histogram
// (no pair list is stored: 150 000 spheres × several hundred neighbours within 5 d would not fit).
PairCorrelation pair_correlation(const std::vector<Vec3>& points, const std::vector<char>& is_ref,
                                 const std::vector<double>& depth, double r_max, double bin, double density,
                                 GrNormalisation norm, double norm_r_min);

// Sorted neighbour distances of the references (within r_max), for exact z(r) at any r.
struct NeighbourDistances {
  std::vector<double> sorted;
  double n_ref = 0;
  double r_max = 0;
  double z_at(double r) const;  // (# distances ≤ r) / n_ref
};
NeighbourDistances neighbour_distances(const std::vector<Vec3>& points, const std::vector<char>& is_ref,
                                       const std::vector<double>& depth, double r_max);

// g_z at x = r − d/2 = x_probe, its maximum over x ∈ [0, x_window] (exact: the maximum of this step
// function sits at a jump of z(r + d/2)), and the curve on x ∈ [0, curve_x_max] with step curve_step.
struct GzResult {
  double at_probe = 0, max = 0, x_at_max = 0;
  Table curve;
};
GzResult gz_analysis(const NeighbourDistances& nd, double x_probe, double x_window, double curve_x_max,
                     double curve_step);

}  // namespace packrelax::analysis
