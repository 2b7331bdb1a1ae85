#pragma once
// DEM integrator of the explicit route: velocity Verlet for the translations and rotations of the
// mobile spheres, contact forces from contact/hertz_mindlin.hpp (the only place the law is written).
//
// Scheme (per step of length dt; F, T are the net force and torque, gravity included):
//   v ← v + (dt/2) F/m,  ω ← ω + (dt/2) T/I,  x ← x + dt v          (mobile spheres only)
//   rebuild the Verlet list if the largest displacement since the last build exceeds skin/2
//   F, T ← Σ_pairs hertz_mindlin_step(…, dt) + m g   (dashpots and history see the half-step v, ω)
//   v ← v + (dt/2) F/m,  ω ← ω + (dt/2) T/I
// Fixed spheres never move (v = ω = 0) but push on the mobile ones; fixed–fixed pairs are never
// listed. Container walls (IntegratorOptions::walls: planes, vertical cylinders; contact/hertz_mindlin.hpp)
// act on the mobile spheres through the same law, with one history per (sphere, wall); they are used by
// `generate` to pour packings, while the relaxation of a tomography packing holds its outer spheres instead. Orientation is not tracked (spheres): only ω enters, through the contact-point velocity.
//
// Verlet list: every pair (i, j), not both fixed, with |x_i − x_j| < R_i + R_j + skin at the build.
// Valid while no sphere has moved by more than skin/2. Contact histories are keyed by the pair and
// carried across rebuilds (sorted-merge of the old and new lists); the kernel drops a history when
// the contact opens.
//
// Time step: dt = dt_fraction · T_R with the Rayleigh time T_R = πR√(ρ/G)/(0.1631ν + 0.8766) of the
// smallest sphere (default fraction 0.15, as commonly used for Hertz–Mindlin DEM), unless dt is
// given explicitly. Mass scaling (off by default): every mass and moment of inertia is multiplied by
// `mass_scaling`; it slows the dynamics without changing the static equilibrium (forces are
// unchanged; gravity forces m g are computed with the *unscaled* mass so that the static loads
// are the physical ones). It is reported in the summary when ≠ 1.
//
// Data layout (chosen for the force loop, which is nearly all of the cost):
//   - the Verlet list is a half list in CSR rows: row i (a mobile sphere; fixed–fixed pairs are never
//     listed and mobile spheres come first in the internal order, so the first index of a pair is
//     always mobile) holds its partners j > i in increasing order, mobile partners first. Each pair
//     record is 32 bytes: the tangential spring ξ_t, j, and (parameter index << 2 | Coulomb state),
//     i.e. the history lives inline in the list;
//   - pair parameters are computed once per type (monodisperse beds: one mobile–mobile and one
//     mobile–fixed PairProperties), never per pair;
//   - spheres are numbered along a cell order (cells of one diameter), so that the partners of
//     consecutive rows are close in memory.
// Parallelism and reproducibility: one OpenMP parallel region spans all the steps of a step(n)
// call. The force loop is split into contiguous row blocks of equal pair counts; each row sums the
// forces on its sphere i in registers, in row order, and stores the force on j and torque on j in a
// per-pair array; after a barrier every mobile sphere adds the pairs where it is j, in pair order,
// and is then kicked and drifted (the end-of-step half-kick and the next step's half-kick + drift
// are fused in that pass). Two barriers per step is the least this split allows: the force loop
// reads the partners' new positions (barrier after the drift) and the gather reads the other rows'
// pair forces (barrier after the force loop); the Verlet-list check rides on the first one. The
// per-pair outputs are stored in pair order (each thread writes one contiguous block) and gathered
// through a per-sphere list of its pairs as j. The barriers are util::StepBarrier's (an adaptive
// bounded spin, then a futex sleep). No floating-point sum depends on the thread schedule or count
// (no atomics, no per-thread force arrays), so results are bit-for-bit identical for any number of
// threads — which lets each step() call run on the team or on one thread, whichever its measured
// time per step favours (IntegratorOptions::adapt_threads; a busy machine can make the team slower
// than one thread). Systems with fewer than `min_parallel_pairs` listed pairs run serially (a
// parallel region costs more than the work there, and much more on an oversubscribed machine).
#include <cstdint>
#include <iosfwd>
#include <map>
#include <tuple>
#include <string>
#include <vector>

#include "contact/hertz_mindlin.hpp"
#include "model/material.hpp"
#include "model/packing.hpp"
#include "model/static_state.hpp"
#include "model/types.hpp"

namespace packrelax::dem {

enum class RotationMode : std::uint8_t { Free = 0, Frozen = 1 };  // Frozen: ω ≡ 0 (spheres cannot roll)
enum class RadiusPolicy : std::uint8_t { Nominal = 0, Measured = 1 };

struct IntegratorOptions {
  double dt = 0.0;                // [s]; 0 → dt_fraction · T_R
  double dt_fraction = 0.15;      // fraction of the Rayleigh time when dt = 0
  double skin = 0.05;             // Verlet skin, in units of the nominal diameter d
  Vec3 gravity = Vec3(0, 0, -9.81);  // [m/s²]
  contact::DampingOptions damping;   // relative to critical damping (contact/hertz_mindlin.hpp)
  contact::LawOptions law;           // variants of the law (default: the paper's; contact/hertz_mindlin.hpp)
  double mass_scaling = 1.0;      // 1 = off
  RotationMode rotations = RotationMode::Free;
  RadiusPolicy radii = RadiusPolicy::Nominal;  // Nominal: every sphere gets d/2 (paper §IV)
  // Dashpot stability limiter κ: per contact, the normal dashpot coefficient γ_n ξ^{1/2} is capped at
  // κ m*/dt and the tangential γ_t at κ (2/7) m*/dt ((2/7) m* is the tangential effective mass of two
  // solid spheres with their rotations). An explicit scheme is unstable once Σ_contacts c dt/m_eff ≳ 2;
  // with up to ~12 contacts per sphere κ = 0.15 keeps the sum below 2. It binds above the overlap
  // where γ_n ξ^{1/2} reaches κ m*/dt: at the default dt, for acrylic, contacts above ~70 bead
  // weights — on a lightly loaded pour only the deepest contacts, but on tomography input relaxed in
  // a fixed shell, whose trapped overlaps leave ⟨F_c⟩ at ~2·10⁴ bead weights, nearly every contact
  // (dashpot_limiter_share(), in the summary). There the run's dissipation is set by κ/dt and not by
  // β_n. It changes the transient, never the static state (the dashpots vanish at rest). 0 = no limiter.
  double dashpot_stability = 0.15;
  // Background viscous drag, off by default: the kicks use F − m v/τ and T − I ω/τ (τ = drag_time
  // [s], 0 = off). It vanishes at rest, so it never changes a static state; it removes the motions the
  // contacts cannot dissipate — pure rolling on a free surface, and the slow creep that sets off small
  // avalanches (local damping of the Cundall type, ∝ |F|, does not: a rolling sphere has F = 0).
  // Used by `generate` once the poured bed has formed; residuals always report the net force without it.
  double drag_time = 0.0;
  // The same drag on the rotations only (T − I ω/τ_spin, τ_spin = spin_drag_time [s], 0 = off); with
  // drag_time also on, both act on ω.
  double spin_drag_time = 0.0;
  std::vector<contact::Wall> walls;  // container walls acting on the mobile spheres (none by default)
  int threads = 1;                // OpenMP threads for the force loop; 0 = OpenMP default (omp_get_max_threads)
  std::size_t min_parallel_pairs = 4096;  // below this many listed pairs the loops run serially
  // With threads > 1, each step() call runs on the team or on one thread, whichever its measured wall
  // time per step favours (DemSystem::ModeChooser): on a machine whose cores other processes keep
  // busy the team can be several times slower than one thread. Results do not depend on the thread
  // count, so this changes only the speed. false: always the team.
  bool adapt_threads = true;
  // Throws InputError naming the bad field.
  void validate() const;
};

// Per-step event counts (summed over pairs) and contact statistics.
struct StepEvents {
  std::int64_t contacts_made = 0;
  std::int64_t contacts_lost = 0;
  std::int64_t stick_to_slip = 0;
  std::int64_t slip_to_stick = 0;
  StepEvents& operator+=(const StepEvents& o) {
    contacts_made += o.contacts_made;
    contacts_lost += o.contacts_lost;
    stick_to_slip += o.stick_to_slip;
    slip_to_stick += o.slip_to_stick;
    return *this;
  }
};

enum class ResidualForces : std::uint8_t { Dynamic = 0, Static = 1 };

// One mobile sphere's imbalance (DemSystem::worst_spheres): ratios as in Residuals, static law.
struct SphereResidual {
  Index index = 0;              // packing index
  std::int64_t id = 0;
  double force_ratio = 0, torque_ratio = 0;  // static law
  double dynamic_force_ratio = 0;            // with the dashpots (the integrator's net force), over
                                             // the same static-law ⟨|F_c|⟩
  int contacts = 0, sliding = 0;
  double speed = 0, spin = 0;   // |v| [m/s], |ω| [rad/s]: a sphere creeping on its dashpots moves
  // It creeps: it slides, and its dashpots carry over 90 % of its static-law imbalance.
  bool creeps() const { return sliding > 0 && dynamic_force_ratio < 0.1 * force_ratio; }
};

// Equilibrium measures of the current state (mobile spheres only).
struct Residuals {
  double max_force_ratio = 0;   // max_i |F_i + m_i g| / ⟨|F_c|⟩
  double mean_force_ratio = 0;  // ⟨|F_i + m_i g|⟩ / ⟨|F_c|⟩
  double max_torque_ratio = 0;  // max_i |T_i| / (⟨|F_c|⟩ R_i)
  double mean_contact_force = 0;  // ⟨|F_c|⟩ over contacts touching a mobile sphere [N]
  std::int64_t n_contacts = 0;  // contacts with at least one mobile partner
  std::int64_t n_with_fixed = 0;  // of which with a fixed partner
  // Contacts at the slipping threshold of the static law's forces (model/slip_threshold.hpp, the
  // `sliding` flag of contacts()), whichever forces the ratios use.
  std::int64_t n_sliding = 0;
  std::int64_t n_wall_contacts = 0;  // (sphere, wall) contacts; not in n_contacts, z_mean or the mean force
  // Mean contacts per mobile sphere (contacts with fixed spheres included): (2 n_mm + n_mf) / n_mobile.
  double z_mean = 0;
};

class DemSystem {
 public:
  // The packing must have its mobility selected (empty mobility = every sphere mobile).
  // Throws InputError for an empty packing, no mobile sphere, non-finite data, missing radii for
  // RadiusPolicy::Measured, or a non-positive diameter.
  DemSystem(const Packing& packing, const Material& material, const IntegratorOptions& options);

  // Advance n steps.
  void step(std::int64_t n = 1);

  // ---- state, in the packing's indexing --------------------------------------------------------------
  std::size_t size() const { return n_; }
  std::size_t n_mobile() const { return nm_; }
  std::size_t n_fixed() const { return n_ - nm_; }
  std::int64_t id(std::size_t i) const { return ids_[internal_of_[i]]; }
  int contact_count(std::size_t i) const;  // contacts (pairs and walls) of sphere i at the last step
  bool is_fixed(std::size_t i) const { return internal_of_[i] >= nm_; }
  Vec3 position(std::size_t i) const { return x_[internal_of_[i]]; }
  Vec3 initial_position(std::size_t i) const { return x0_[internal_of_[i]]; }
  Vec3 velocity(std::size_t i) const { return v_[internal_of_[i]]; }
  Vec3 spin(std::size_t i) const { return w_[internal_of_[i]]; }
  Vec3 net_force(std::size_t i) const { return f_[internal_of_[i]]; }   // contacts + m g (mobile)
  Vec3 net_torque(std::size_t i) const { return t_[internal_of_[i]]; }
  double radius(std::size_t i) const { return rad_[internal_of_[i]]; }
  double mass(std::size_t i) const;  // physical mass (unscaled)
  // Velocities may be set (mobile spheres only) before or between steps; call before the first
  // step or accept that the next half-kick uses the stored forces.
  void set_velocity(std::size_t i, const Vec3& v);
  void set_spin(std::size_t i, const Vec3& w);
  // Switch the background drag on (τ > 0) or off (0) between steps (IntegratorOptions::drag_time).
  void set_drag_time(double tau);
  void set_spin_drag_time(double tau);  // IntegratorOptions::spin_drag_time
  // A drag on mobile sphere i alone, on its translation and rotation (F − m v/τ, T − I ω/τ; τ [s],
  // 0 = off), on top of the background drag. Like it, it vanishes at rest and is not a contact force.
  void set_sphere_drag_time(std::size_t i, double tau);

  std::int64_t steps() const { return steps_; }
  double time() const { return time_; }
  double dt() const { return dt_; }
  double rayleigh_time() const { return rayleigh_; }
  double nominal_diameter() const { return diameter_; }
  const IntegratorOptions& options() const { return opt_; }
  const Material& material() const { return material_; }
  // The properties of the first listed pair type (mobile–mobile on a bed whose first mobile sphere
  // has a mobile neighbour), or of a mobile sphere with its like when no pair was ever listed.
  const contact::PairProperties& mobile_pair_properties() const {
    return params_.empty() ? lone_pair_ : params_.front();
  }
  std::int64_t rebuilds() const { return rebuilds_; }
  std::size_t n_listed_pairs() const { return pairs_.size(); }

  // Events of the last step() call (summed over its steps).
  const StepEvents& last_events() const { return events_; }
  double last_max_overlap() const { return max_overlap_; }  // over the last step's pairs [m]

  // ---- measures -----------------------------------------------------------------------------------------
  double kinetic_energy() const;        // Σ ½ m v² + ½ I ω² over mobile spheres (scaled masses) [J]
  // Sphere i's share of it: {½ m v², ½ I ω²} (scaled masses) [J]; zero for a fixed sphere.
  std::pair<double, double> kinetic_energy_of(std::size_t i) const;
  double elastic_energy() const;        // Σ (2/5) k_n ξ^{5/2} + ½ k_t ξ^{1/2} |ξ_t|² over listed pairs [J]
  double gravitational_energy() const;  // −Σ m g·x over mobile spheres (unscaled mass) [J]
  // Dynamic: the net forces the integrator moves the spheres with (dashpots included). Static: those
  // of the static law at the same positions and springs (no dashpot) — what "balanced" means for
  // the final state, and what the implicit route balances. They differ by the dashpot forces, e.g. on
  // a sphere creeping at constant speed on sliding contacts, whose excess load its tangential
  // dashpots carry: Dynamic sees it balanced. Static costs one more pass over the pairs.
  Residuals residuals(ResidualForces which = ResidualForces::Dynamic) const;
  // The `count` mobile spheres with the largest static-law imbalance (force or torque ratio), worst first.
  std::vector<SphereResidual> worst_spheres(std::size_t count = 5) const;
  // Packing indices, i < j. Static (default): the static law's forces at the current positions and
  // springs (no dashpot) — the forces of the state as a static state; Dynamic: with the velocities.
  std::vector<ContactRecord> contacts(ResidualForces which = ResidualForces::Static) const;
  // Tangential histories of the open-or-closed contacts (for the hybrid route's hand-over): spring
  // ξ_t in the convention of the pair (i, j) given (n from j to i; packing indices, i < j).
  struct HistoryRecord {
    Index i = 0, j = 0;
    Vec3 spring = Vec3::Zero();
    bool sliding = false;
  };
  std::vector<HistoryRecord> contact_histories() const;
  // The inverse, before the first step: each record's spring (same convention) becomes the history of
  // its listed pair, and the forces are evaluated again at rest (the implicit route's settling of
  // held spheres starts the DEM from its own state). Records of two fixed spheres are skipped; a
  // record of a pair that is not listed (farther apart than R_i + R_j + skin) throws InputError.
  void set_springs(const std::vector<HistoryRecord>& springs);
  // The contacts (pairs in contact, at least one partner mobile; walls excluded) whose dashpots the
  // stability limiter (IntegratorOptions::dashpot_stability) binds at the current overlaps. Where it
  // binds, the dissipation is κ m*/dt, set by the time step, and not the law's β_n, β_t.
  // With them, the dashpots' load on the explicit scheme, max over the mobile spheres of
  // dt Σ_contacts c (1 + [partner mobile]) / m_k: for the normal dashpots the (block) Gershgorin
  // bound of dt λ_max(M⁻¹C), C their matrix and M the (scaled) masses; the tangential one likewise
  // with the contact point's mobility 7/(2m) (translation and rotation), the effective mass the
  // limiter uses. The dashpots alone are stable while it is below 2; with every contact capped it
  // is κ times the contacts of the most connected sphere (IntegratorOptions::dashpot_stability).
  struct DashpotLimiterShare {
    std::int64_t contacts = 0, normal_capped = 0, tangential_capped = 0;
    double normal_load = 0, tangential_load = 0;  // the bounds, max over the mobile spheres
    std::int64_t normal_load_id = -1;             // the sphere of the normal bound (-1: no contact)
  };
  DashpotLimiterShare dashpot_limiter_share() const;
  // The current state as a StaticState (route "explicit"); net forces of fixed spheres included.
  StaticState static_state() const;

  // ---- checkpoint -------------------------------------------------------------------------------------
  // Binary dump of the dynamic state (positions, velocities, spins, forces, Verlet list, histories,
  // counters). load() requires a DemSystem built from the same packing, material and options
  // (checked: sizes, dt, radii) and then continues bit-for-bit. Throws InputError on mismatch.
  void save(std::ostream& out) const;
  void load(std::istream& in);

 private:
  // Contact state of a listed pair, as of the last force evaluation (the values are those stored in
  // the low two bits of PairRec::tag and in checkpoints).
  enum class PairState : std::uint8_t {
    Open = 0,   // not in contact (no history)
    Stick = 1,  // in contact, tangential spring inside the Coulomb cone
    Slip = 2,   // in contact, sliding (spring on the cone)
  };
  // Pair record of the Verlet list (32 bytes): history inline, compact indices.
  struct PairRec {
    Vec3 spring;             // ξ_t
    std::uint32_t j;         // partner (internal index, > the row's sphere)
    std::uint32_t tag;       // parameter index << 2 | PairState
    std::uint32_t param() const { return tag >> 2; }
    PairState state() const { return static_cast<PairState>(tag & 3u); }
    void set_state(PairState s) { tag = (tag & ~3u) | static_cast<std::uint32_t>(s); }
  };
  // The static law's net force and torque of every sphere (internal order; weight on the mobile ones,
  // received contact forces on the fixed ones), and |F_c| of every pair (0 when open).
  struct StaticForces {
    std::vector<Vec3> force, torque;
    std::vector<double> pair_force;
    std::vector<char> at_threshold;  // per pair: at the slipping threshold (model/slip_threshold.hpp)
  };
  StaticForces static_forces() const;
  struct PairOut {
    Vec3 f;   // force on i (force on j is −f)
    Vec3 tj;  // torque on j
  };
  struct ThreadAcc {
    std::int64_t made = 0, lost = 0, to_slip = 0, to_stick = 0;
    double max_ov = 0;
  };

  void rebuild();
  void build_derived();  // pi_ and the j-gather lists from row_/pairs_
  void compute_forces(double dt_history);  // serial, all rows + gathers (construction, load)
  void force_rows(std::size_t ra, std::size_t rb, double dt_history, ThreadAcc& acc);
  void gather_j(std::size_t k, double dt_history);  // + the wall forces on k
  std::uint32_t param_index(std::uint32_t i, std::uint32_t j);
  contact::PairProperties pair_properties_of(std::uint32_t i, std::uint32_t j) const;
  void apply_dashpot_limiter(contact::PairProperties& pp) const;

  // Team or one thread for the next step() call (IntegratorOptions::adapt_threads): the mode with the
  // smaller measured wall time per step (a running mean of the calls that used it), with a probe of
  // the other mode every probe_interval calls — kMinProbe after a probe that changed the choice,
  // doubling up to kMaxProbe while probes confirm it. Never measured: the team first, then one probe.
  struct ModeChooser {
    static constexpr std::int64_t kMinProbe = 8, kMaxProbe = 256;
    double per_step[2] = {0, 0};  // [one thread, team] seconds per step; 0 = not measured
    std::int64_t calls_since_probe = 0, probe_interval = kMinProbe;
    bool probing = false;
    bool choose_parallel();
    void record(bool parallel, double seconds, std::int64_t steps);
  };

  IntegratorOptions opt_;
  Material material_;
  std::size_t n_ = 0, nm_ = 0;   // internal order: mobile spheres 0..nm-1, then fixed
  std::vector<std::uint32_t> internal_of_, packing_of_;
  std::vector<std::int64_t> ids_;
  std::vector<Vec3> x_, x0_, xbuild_, v_, w_, f_, t_;
  std::vector<double> rad_, inv_m_, inv_i_, mass_phys_;
  std::vector<double> sphere_drag_rate_;  // 1/τ per mobile sphere (set_sphere_drag_time); empty = none
  double diameter_ = 0, dt_ = 0, rayleigh_ = 0, skin_ = 0, time_ = 0;
  std::int64_t steps_ = 0, rebuilds_ = 0;
  // Verlet list: CSR rows over the mobile spheres, pairs sorted by (i, j); pi_ is the row of each
  // pair (derived, for the cold paths).
  std::vector<std::uint32_t> row_;
  std::vector<PairRec> pairs_;
  std::vector<std::uint32_t> pi_;
  // Per-pair outputs in pair order (each thread's force loop writes one contiguous block); sphere k
  // gathers the pairs whose partner j is k through jidx_[jgoff_[k] .. jgoff_[k+1]), in pair order.
  std::vector<PairOut> out_;
  std::vector<std::uint32_t> jidx_, jgoff_;
  std::vector<std::uint64_t> wrow_;  // cumulative work per row (thread split), see build_derived
  std::vector<contact::PairProperties> params_;
  // Walls: properties per distinct radius (wall_param_ per mobile sphere), history per (sphere, wall)
  // at wall_hist_[k * walls + w].
  std::vector<contact::PairProperties> wall_params_;
  std::vector<std::uint32_t> wall_param_;
  std::vector<contact::ContactHistory> wall_hist_;
  std::map<std::tuple<double, double, bool>, std::uint32_t> param_keys_;
  StepEvents events_;
  double max_overlap_ = 0;
  contact::PairProperties lone_pair_;  // see mobile_pair_properties()
  ModeChooser mode_;
  std::uint32_t barrier_spins_ = 1u << 12;  // the step barrier's spin budget, kept across step() calls
};

}  // namespace packrelax::dem
