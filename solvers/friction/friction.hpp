#pragma once
// Stage 2 of the implicit route: friction-constrained static contact forces (Ipopt).
//
// At a *given* geometry (sphere centres, contact normals and contact points: typically the
// stage-1 Newton geometry) find contact forces (f_n, f_t1, f_t2) per contact such that
//
//   * every balanced sphere is in static equilibrium: Σ_c F_c + F_ext = 0 (3 rows) and, for
//     BalanceMode::ForceAndTorque, Σ_c (p_c − x_i) × F_c + T_ext = 0 (3 more rows);
//   * Coulomb:  √(1 + μ²) f_n − |F| ≥ 0 with |F| = √(f_n² + f_t1² + f_t2²), and f_n ≥ 0 (f_t ≡ 0
//     when μ = 0 or K_t = 0): |f_t| ≤ μ f_n written as "the force lies in the cone of half-angle
//     atan μ", a concave function (linear minus a norm), so that the whole program is convex; its
//     apex is rounded off, |F| → √(|F|² + δ²), so that the row is smooth where contacts open
//     (friction/contact_terms.hpp: the feasible set is inside the cone, by δ = 1e-8 F0 at the apex);
//
// minimising the complementary elastic energy of the contacts
//
//   J(f) = Σ_c  (3/5) k_c^{-2/3} f_n^{5/3}  +  |f_t|² / (2 K_t,c)
//
// (Hertz normal compliance for F_n = k ξ^{3/2}, whose derivative is the overlap ξ = (f_n/k)^{2/3};
// Mindlin tangential compliance with the secant tangential stiffness K_t = k_t ξ^{1/2} at this
// geometry). f_n is a free unknown (never fixed to the stage-1 value): with f_n fixed, any
// minimum-norm objective returns f_t = 0 on a frictionless-balanced state (DESIGN.md trap).
//
// The minimiser is the history-free ("stiff-elastic") network: its stationarity conditions say
// that the elastic displacements (ξ_c, s_c) are those of a rigid-body motion of each sphere, plus a
// plastic slip along f_t at contacts where the cone is active. The plastic slip, relative to the
// elastic tangential displacement, is |λ_c| / (|F̂_c| b_c) (λ_c the cone multiplier in the scaled
// problem, b_c the scaled tangential compliance): this is the multiplier-based sliding
// classification. The mobilisation |f_t| / (μ f_n) gives the complementarity-based one.
//
// Smooth-safe normal term: f^{5/3} is replaced by (f² + ε²)^{5/6} − ε^{5/3} in the scaled
// variables (ε = FrictionOptions::normal_smoothing).
//
// Scales: forces in units of F0 = the mean external force on the balanced spheres (the weight), the
// scale of the solution; torques in units of F0 L0.
// It is convex and C², its curvature is bounded by (5/3)ε^{-1/3}, and the relative change of the
// gradient is ≈ ε²/(6 f²) (1e-10 at f = 1e-3 of the mean load with the default ε = 1e-8).
//
// Infeasibility: when Ipopt does not succeed, an "elastic" problem is solved (same constraints
// with one free slack per balance row, minimising the squared slacks). Its optimum is the least
// possible imbalance; when it exceeds the feasibility threshold the problem is *certified*
// infeasible and the report names the worst sphere and its unavoidable unbalanced force.
//
// Ipopt 3.11 (+MUMPS) is not thread-safe: every solve holds ipopt_mutex().
#include <cstdint>
#include <functional>
#include <iosfwd>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

#include "friction/contact_terms.hpp"
#include "model/material.hpp"
#include "model/packing.hpp"
#include "model/types.hpp"

namespace packrelax::friction {

// What must be balanced on a sphere.
enum class BalanceMode : std::uint8_t {
  Fixed = 0,           // not balanced (a wall/fixed sphere: reacts whatever it must)
  ForceAndTorque = 1,  // a free sphere: 6 rows
  ForceOnly = 2,       // rotation held externally (e.g. a clamped or non-rotating body): 3 rows
};

struct FrictionContact {
  Index i = 0, j = 0;          // the force F = f_n n + f_t is exerted on i; −F on j
  Vec3 normal = Vec3::Zero();  // unit vector from j to i
  Vec3 point = Vec3::Zero();   // contact point [m] (lever arms p − x_i, p − x_j)
  double normal_stiffness = 0;      // k in F_n = k ξ^{3/2} [N m^-3/2], > 0
  double tangential_stiffness = 0;  // secant K_t = k_t ξ^{1/2} [N/m], ≥ 0 (0 ⇒ f_t ≡ 0)
  double friction = 0;              // μ ≥ 0 (0 ⇒ f_t ≡ 0)
};

struct FrictionProblem {
  std::vector<Vec3> centres;            // [m]
  std::vector<BalanceMode> balance;     // one per sphere
  std::vector<Vec3> external_force;     // per sphere [N], e.g. m g; must be given for balanced spheres
  std::vector<Vec3> external_torque;    // per sphere [N m]; empty means zero
  std::vector<FrictionContact> contacts;
  // Optional warm start: force on i per contact (world frame) [N], e.g. from stage 1. Empty = none.
  std::vector<Vec3> initial_forces;
  double length_scale = 0;  // torque scaling length [m]; 0 ⇒ 2 × mean lever arm

  // Throws InputError naming the first inconsistency (sizes, indices, non-unit normals, ...).
  void validate() const;
};

// Builds the problem from a geometry with the Hertz–Mindlin stiffnesses of `material`
// taken from src/contact (k_n = (4/3) E* √R*, K_t = k_t √ξ with k_t = 8 G* √R*, contact point
// contact::contact_point, x_i − (R_i − ξ/2) n). `pairs` lists candidate pairs; pairs with ξ ≤ 0 are
// skipped. External force = m_i g for balanced spheres, m_i = Material::bead_mass(2 R_i).
FrictionProblem build_friction_problem(const std::vector<Vec3>& centres, const std::vector<double>& radii,
                                       const std::vector<BalanceMode>& balance,
                                       const std::vector<std::pair<Index, Index>>& pairs,
                                       const Material& material, const Vec3& gravity);

// Where the main solve starts. The solution is the history-free network: it carries the load and no
// self-stress, so its forces are of the order of F0 (the mean external force on the balanced
// spheres). Stage-1 forces on a tomography bed held by its fixed shell carry a trapped self-stress of
// ~10³ F0 per contact (10 000-sphere sample: stage 1 ⟨f_n⟩ = 1 378 F0, stage 2 5.9 F0); started
// there, the barrier path first has to unload every contact by that factor, which can take many
// more iterations than the cold start needs for the same network. Auto therefore starts from the
// stage-1 forces only when they are at the scale of the load, and the other start is the fallback
// either way.
enum class WarmStart : std::uint8_t {
  None = 0,    // the cold start (f_n = 0.5 F0, f_t = 0)
  Primal = 1,  // start from FrictionProblem::initial_forces (projected strictly inside the cone)
  Auto = 2,    // Primal when the initial forces' mean normal force is ≤ warm_start_max_scale F0, else None
};
const char* to_string(WarmStart w);

// Fill-reducing ordering of Ipopt's KKT factorisation (MUMPS ICNTL(7), Ipopt `mumps_pivot_order`).
// Debian's MUMPS is built with SCOTCH and PORD, not METIS. Scotch is the default: of the orderings
// it costs the least per iteration on the 10 000-sphere bed's stage 2 (7 748 contacts, a 48 000-row
// KKT system; set-up included), and about a third of Amd's on that bed's 18 607-contact shell state
// (bench_friction and FrictionalBed.DISABLED_FrictionStageStarts run both). SCOTCH orders on several
// threads and draws on a process-wide pseudo-random generator, so left alone its orderings vary from
// one solve to the next within a process; the solves set SCOTCH_PTHREAD_NUMBER=1 (unless the
// environment sets it) and reset the generator before every solve (Scotch and Automatic), which
// makes them repeat (FrictionalBed.FrictionStageIsReproducibleWithinAProcess, both orderings).
// The iteration count moves with round-off under either ordering (the path of the barrier method,
// not its end: the networks are the same). Amd remains selectable (--friction-ordering amd):
// deterministic without any reset.
enum class KktOrdering : std::uint8_t {
  Automatic = 7,  // MUMPS's own choice
  Amd = 0,
  Amf = 2,
  Scotch = 3,     // nested dissection (default; reproducible: see above)
  Pord = 4,
  Qamd = 6,
};
const char* to_string(KktOrdering o);

struct FrictionOptions {
  // Ipopt `tol` on the scaled problem (forces in units of F0, see the header comment).
  double tolerance = 1e-9;
  // Ipopt `constr_viol_tol`, scaled balance rows (units of F0 / F0 L0).
  double constraint_tolerance = 1e-12;
  // A solution whose scaled balance violation is below this is accepted as feasible; the elastic
  // (diagnosis) problem's least imbalance above it certifies infeasibility.
  double feasibility_threshold = 1e-7;
  int max_iterations = 1000;
  double max_seconds = 120;  // Ipopt max_cpu_time per solve (main, retry, each diagnosis); 0 = none
  // ε of the smooth-safe normal term, in units of F0 (see header comment).
  double normal_smoothing = 1e-8;
  // δ of the rounded cone apex μ² f_n² ≥ |f_t|² + δ², in units of F0 (friction/contact_terms.hpp).
  double cone_smoothing = 1e-8;
  WarmStart warm_start = WarmStart::Auto;  // initial_forces are used only when given
  double warm_start_max_scale = 100.0;     // Auto: largest ⟨f_n⟩ / F0 of initial_forces used as a start
  // Sliding classifications reported (counts per threshold):
  std::vector<double> mobilisation_tolerances{1e-2, 1e-4, 1e-6};  // |f_t| ≥ μ f_n (1 − ε)
  std::vector<double> slip_ratio_thresholds{1e-2, 1e-4, 1e-6};    // |λ|/(|F̂| b) > τ
  // Thresholds used for the per-contact `sliding` flag.
  double mobilisation_tolerance = 1e-4;
  double slip_ratio_threshold = 1e-4;
  bool diagnose_infeasibility = true;  // run the elastic problem when the main solve fails
  int print_level = 0;                 // Ipopt print_level (0 = silent)
  KktOrdering ordering = KktOrdering::Scotch;
  // The cone rows' curvature in the Hessian of the Lagrangian (contact_terms.hpp): Convex keeps it
  // positive semi-definite at every iterate and is exact at a solution.
  ConeCurvature cone_curvature = ConeCurvature::Convex;
  // Progress: a line on *progress at most every progress_every_seconds of wall time while Ipopt
  // iterates (each solve: main, cold retry, diagnosis), with its rate and the CPU cap still left.
  // progress_every_iterations > 0 replaces the wall-time interval: a line at every N-th Ipopt
  // iteration of each solve, whatever the wall time (0 = off). The stream is not serialised;
  // null = silent.
  std::ostream* progress = nullptr;
  double progress_every_seconds = 10.0;
  int progress_every_iterations = 0;
  // Polled once per Ipopt iteration (a signal handler's flag, a GUI): true ends the solve in
  // progress (status Interrupted; no retry, no diagnosis). Not serialised; empty = never.
  std::function<bool()> stop_requested;

  // Throws InputError naming the bad option.
  void validate() const;
};

enum class FrictionStatus : std::uint8_t {
  Solved = 0,       // Ipopt converged to `tolerance`
  Acceptable = 1,   // Ipopt stopped at its acceptable level; balance still within threshold
  Infeasible = 2,   // certified: the least possible imbalance exceeds feasibility_threshold
  Failed = 3,       // Ipopt failed and infeasibility could not be certified
  Interrupted = 4,  // stop_requested: the last iterate is reported, certified of nothing
};
const char* to_string(FrictionStatus s);

struct ContactForceResult {
  double normal = 0;               // f_n ≥ 0 [N]
  Vec3 tangential = Vec3::Zero();  // f_t on i, world frame [N]
  double t1 = 0, t2 = 0;           // f_t in the contact frame (tangent_frame(normal))
  double mobilisation = 0;         // |f_t| / (μ f_n), 0 when μ f_n = 0
  double cone_multiplier = 0;      // |λ_c| in the scaled problem
  double slip_ratio = 0;           // plastic / elastic tangential displacement = |λ_c| / (|F̂_c| b_c)
  bool sliding = false;            // mobilisation ≥ 1 − tol  AND  slip_ratio > threshold
};

struct ThresholdCount {
  double threshold;
  std::size_t count;
};

struct FrictionSummary {
  FrictionStatus status = FrictionStatus::Failed;
  int ipopt_status = 0;          // Ipopt::ApplicationReturnStatus of the main solve
  std::string ipopt_status_name;
  int iterations = 0;
  double seconds = 0;            // wall time including the diagnosis
  bool warm_started = false;     // the reported solution started from initial_forces
  std::string start_choice;      // why the main solve started where it did (WarmStart::Auto's reason)
  double initial_force_scale = 0;  // ⟨f_n⟩ / F0 of initial_forces (0 when none were given)
  int attempts = 0;              // Ipopt solves of the main problem (warm, cold, from the ℓ1 network)
  std::string first_attempt_status;  // Ipopt status of the failed first attempt (attempts ≥ 2)
  int first_attempt_iterations = 0;
  struct Attempt {
    std::string start;           // "warm start", "cold start", "l1 feasible network"
    std::string ipopt_status;
    int iterations = 0;
    double seconds = 0;
    // Hessian evaluations, and those at which some cone multiplier estimate was > 0 (with
    // ConeCurvature::Convex those rows' curvature was left out of that Hessian).
    int hessian_evaluations = 0;
    int positive_multiplier_hessians = 0;
  };
  std::vector<Attempt> attempt_log;  // every solve of the main problem, in order
  std::size_t n_contacts = 0, n_balanced_spheres = 0, n_rows = 0, n_variables = 0;
  // Balance rows dropped as linear combinations of the others (a sphere on two contacts has one;
  // solve_friction), and the spheres whose rows were replaced by a basis of their row space.
  std::size_t dependent_rows = 0;
  std::vector<Index> reduced_spheres;
  double force_scale = 0;        // F0 [N]
  double length_scale = 0;       // L0 [m]
  double complementary_energy = 0;  // J at the solution [J]
  double max_force_imbalance = 0;   // max_i |Σ F + F_ext| [N] over balanced spheres
  double max_torque_imbalance = 0;  // [N m]
  double max_imbalance_ratio = 0;   // max(|ΔF|/F0, |ΔT|/(F0 L0))
  std::vector<ThresholdCount> sliding_by_mobilisation;
  std::vector<ThresholdCount> sliding_by_slip_ratio;
  std::size_t n_sliding = 0;     // with the per-contact flag thresholds
  // Infeasibility report (status Infeasible / Failed after diagnosis):
  bool diagnosed = false;
  double least_imbalance_ratio = 0;   // least achievable max imbalance (scaled)
  Index worst_sphere = -1;            // sphere with the largest unavoidable imbalance
  Vec3 worst_unbalanced_force = Vec3::Zero();   // [N]
  Vec3 worst_unbalanced_torque = Vec3::Zero();  // [N m]
  std::string message;           // one human-readable sentence on how it ended and why
};

struct FrictionResult {
  FrictionSummary summary;
  std::vector<ContactForceResult> forces;  // one per contact, same order as the problem's
  bool ok() const { return summary.status == FrictionStatus::Solved || summary.status == FrictionStatus::Acceptable; }
};

// Deterministic orthonormal tangent frame (t1, t2) of a unit normal: t1 ⊥ n built from the axis
// least aligned with n, t2 = n × t1.
std::pair<Vec3, Vec3> tangent_frame(const Vec3& n);

// Solves the program. Throws InputError for an invalid problem or options; every solver outcome
// (including infeasibility) is reported in the summary, never thrown.
FrictionResult solve_friction(const FrictionProblem& problem, const FrictionOptions& options = {});

// The process-wide lock every Ipopt solve of this project must hold.
std::mutex& ipopt_mutex();

}  // namespace packrelax::friction
