#pragma once
// Two static states of the same spheres compared contact by contact: which contacts they share,
// how far the normal forces moved, which contacts left the slipping threshold, how far the spheres
// moved. Used by `packrelax compare` and by the route benchmark (benchmarks/bench_routes.cpp), so
// that a route's state can be checked against another route's, or against the DEM state a polish
// started from.
//
// Scope: the contacts of each state with at least one partner mobile in that state (a contact
// between two fixed spheres is the input's, not the relaxation's). A contact is keyed by its pair
// of sphere indices, so both states must hold the same spheres in the same order (checked by id).
//
//   common / union          contacts in both / contacts in either
//   bearing common / union  the same over the contacts with F_n ≥ bearing_fraction × their state's
//                           mean F_n (a contact far below the mean is, to the resolution of the input,
//                           as well open as closed: 1e-3 ⟨F_n⟩ is 1e-2 of the mean overlap, Hertz)
//   mean normal change      Σ |F_n^b − F_n^a| / Σ ½ (F_n^a + F_n^b) over the common contacts
//   max normal change       max |F_n^b − F_n^a| / the mean ½ (F_n^a + F_n^b) over them
//   threshold               of the common contacts at the slipping threshold in a (model/
//                           slip_threshold.hpp, ε = q_epsilon), how many are at it in b, and the
//                           median 1 − mobilisation in b of those that are not
//   q(ε)                    q of each state over `epsilons` (the analysis' definition)
//   displacement            |x_b − x_a| over the spheres mobile in either state, in units of a's d
//   same input              the spheres fixed in one state and mobile in the other, and the largest
//                           distance between the two states' initial positions
#include <cstdint>
#include <vector>

#include <nlohmann/json.hpp>

#include "model/static_state.hpp"

namespace packrelax::analysis {

struct CompareOptions {
  double bearing_fraction = 1e-3;
  double q_epsilon = 1e-6;  // the threshold of the analysis (kSlipThresholdEpsilon)
  std::vector<double> epsilons = {0.0, 1e-9, 1e-6, 1e-4, 1e-3, 1e-2};
  void validate() const;  // throws InputError
};

struct StateComparison {
  std::size_t contacts_a = 0, contacts_b = 0, common = 0;
  double common_of_a = 0, common_of_b = 0, common_over_union = 0;
  std::size_t bearing_a = 0, bearing_b = 0, bearing_common = 0;
  double bearing_common_over_union = 0;
  double mean_normal_force = 0;   // ½ (F_n^a + F_n^b) averaged over the common contacts [N]
  double mean_normal_change = 0, max_normal_change = 0;
  std::size_t threshold_a = 0;    // common contacts at the threshold in a
  std::size_t threshold_kept = 0; // ... and in b
  double threshold_left_median_gap = 0;  // median 1 − mobilisation in b of the others (0: none)
  std::vector<double> epsilons, q_a, q_b;
  std::size_t spheres_compared = 0;
  double mean_displacement = 0, max_displacement = 0;  // [d]
  std::int64_t max_displacement_id = -1;
  // Whether the states are two relaxations of one input: the spheres whose mobility differs, and
  // the largest distance between their initial positions [d] (0 for one input).
  std::size_t mobility_differs = 0;
  double max_start_difference = 0;
  nlohmann::json to_json() const;
};

// Throws InputError when the states do not hold the same spheres (count, ids in order), when either
// has no forces (a raw packing), or when the options are invalid.
StateComparison compare_states(const StaticState& a, const StaticState& b, const CompareOptions& options = {});

}  // namespace packrelax::analysis
