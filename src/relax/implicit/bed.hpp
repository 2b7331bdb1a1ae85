#pragma once
// Internal to the implicit route: the state every stage works on — the geometry (centroid-relative
// centres, rotations since the load-step start), the contact candidates, the committed tangential
// history, which spheres are fixed or frozen — and the DEM force law evaluated on it.
#include <algorithm>
#include <chrono>
#include <cstdint>
#include <map>
#include <utility>
#include <vector>

#include "contact/hertz_mindlin.hpp"
#include "contact/static_law.hpp"
#include "geometry/neighbors.hpp"
#include "model/material.hpp"
#include "model/packing.hpp"
#include "relax/implicit/options.hpp"
#include "relax/implicit/summary.hpp"

namespace packrelax::implicit::detail {

using Clock = std::chrono::steady_clock;
inline double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }
using Key = std::pair<Index, Index>;

// The scales of the problem: one nominal diameter d for every sphere, F0 = m g (the unit of the
// scaled residuals), and the pair law (undamped; pp_trial without the Coulomb cap, whose kernel
// returns the trial spring).
struct Scales {
  Scales(const Packing& packing, const Material& material, const Vec3& gravity);
  double d = 0, R = 0, mass = 0;
  Vec3 mg = Vec3::Zero();
  contact::PairProperties pp, pp_trial;
  double F0 = 0;
};

// The DEM force law at a configuration with the committed springs (the springs returned projected on
// the tangent plane and capped, exactly as the explicit route stores them).
struct ForceEvaluation {
  struct Pair {
    Key key;
    contact::ContactForce force;
    bool sliding = false;
    Vec3 spring = Vec3::Zero();  // capped spring at this state (the history if committed)
  };
  std::vector<Pair> contacts;
  std::vector<Vec3> net_force, net_torque;
  double mean_contact_force = 0;
  double max_force_ratio = 0, mean_force_ratio = 0, max_torque_ratio = 0;
  double ratio() const { return std::max(max_force_ratio, max_torque_ratio); }
};

// The unknowns of a Newton system: 6 per active sphere (mobile, not frozen), in index order.
// dof[i] is the first unknown of sphere i (-1 if inactive); sphere_of[b] the sphere of block b.
struct ActiveDofs {
  std::vector<int> dof;
  std::vector<Index> sphere_of;
  Eigen::Index size() const { return 6 * static_cast<Eigen::Index>(sphere_of.size()); }
  std::size_t blocks() const { return sphere_of.size(); }
};

// The bed's mutable geometry and history, to undo a stage (ImplicitOptions::max_ratio_growth).
struct BedSnapshot {
  std::vector<Vec3> centres, step_start, rotations;
  std::map<Key, Vec3> history;
};

// How a stage changed the contact network, over the contacts of both evaluations: how many, and
// Σ|ΔF_n| / Σ F_n and Σ|ΔF_t| / Σ F_n (F_n of `before`).
struct NetworkChange {
  std::size_t common = 0;
  double mean_normal_change = 0, mean_tangential_change = 0;
};
NetworkChange network_change(const ForceEvaluation& before, const ForceEvaluation& after);

class BedState {
 public:
  BedState(const Packing& packing, const Material& material, const ImplicitOptions& options,
           const TangentialHistory* carry_over);

  const Packing& packing;
  const Material& material;
  const ImplicitOptions& opt;
  const Scales scales;
  const std::size_t n;
  Vec3 centroid = Vec3::Zero();      // positions are handled relative to it (round-off, implicit.hpp)
  std::vector<bool> fixed;
  std::vector<bool> isolated;        // mobile without a partner within reach (frozen while so)
  std::vector<bool> frozen_few;      // frozen by the rattler policy
  std::vector<Vec3> centres;         // current, centroid-relative [m]
  std::vector<Vec3> step_start;      // the centres at the load-step start
  std::vector<Vec3> rotations;       // rotation vectors since the load-step start
  std::map<Key, Vec3> history;       // tangential springs committed at the load-step start
  std::vector<NeighborPair> pairs;   // contact candidates: within d + skin, fixed–fixed excluded
  int neighbor_rebuilds = 0;

  bool frozen(std::size_t i) const { return isolated[i] || frozen_few[i]; }
  bool inactive(std::size_t i) const { return fixed[i] || frozen(i); }
  std::int64_t id_of(std::size_t i) const;
  std::size_t frozen_count() const;

  // Contact candidates and isolated rattlers at the current centres (RattlerPolicy::Error throws
  // InputError for an isolated mobile sphere).
  void rebuild_pairs();
  // The static law's input for one pair: the current geometry, the step start and its history.
  contact::StaticPairInput pair_input(const NeighborPair& p) const;
  // The kernel's forces at the current geometry, gravity scaled by the load factor lambda.
  ForceEvaluation forces(double lambda) const;
  // The kernel's capped springs of `f` become the history; the load step starts here.
  void commit(const ForceEvaluation& f);
  // The load step starts at the current centres (history unchanged).
  void restart_step_here();
  // Back to the load-step start (a discarded step).
  void return_to_step_start();
  BedSnapshot snapshot() const { return {centres, step_start, rotations, history}; }
  void restore(const BedSnapshot& s) {
    centres = s.centres;
    step_start = s.step_start;
    rotations = s.rotations;
    history = s.history;
  }
  ActiveDofs active_dofs() const;

  // Scaled residual norms: ‖(F/F0, τ/(F0 R))‖₂ over the active spheres, and of one sphere.
  double residual_norm(const ForceEvaluation& f) const;
  double sphere_residual(const ForceEvaluation& f, std::size_t i) const;
  // max(|F_i|, |τ_i|/R) / ⟨|F_c|⟩ of sphere i.
  double sphere_ratio(const ForceEvaluation& f, std::size_t i) const;
  // The active spheres on ≥ 3 contacts of `f` (those the history polish and the DEM settling balance).
  std::vector<bool> well_connected(const ForceEvaluation& f) const;
  // RattlerPolicy::FreezeUnderconstrained: freezes the active spheres above target on ≤ 2 contacts
  // (and, with `mechanisms`, on 3 contacts that all slide); returns how many.
  std::size_t freeze_underconstrained(const ForceEvaluation& f, bool mechanisms);
};

}  // namespace packrelax::implicit::detail
