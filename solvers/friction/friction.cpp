#include "friction/friction.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <optional>
#include <sstream>

#include "contact/hertz_mindlin.hpp"
#include "friction/contact_terms.hpp"
#include "friction/friction_nlp.hpp"
#include "friction/scaled_problem.hpp"

namespace packrelax::friction {

std::mutex& ipopt_mutex() {
  static std::mutex m;
  return m;
}

const char* to_string(FrictionStatus s) {
  switch (s) {
    case FrictionStatus::Solved: return "solved";
    case FrictionStatus::Acceptable: return "acceptable";
    case FrictionStatus::Infeasible: return "infeasible";
    case FrictionStatus::Failed: return "failed";
    case FrictionStatus::Interrupted: return "interrupted";
  }
  return "?";
}

const char* to_string(KktOrdering o) {
  switch (o) {
    case KktOrdering::Automatic: return "automatic";
    case KktOrdering::Amd: return "amd";
    case KktOrdering::Amf: return "amf";
    case KktOrdering::Scotch: return "scotch";
    case KktOrdering::Pord: return "pord";
    case KktOrdering::Qamd: return "qamd";
  }
  return "?";
}

const char* to_string(ConeCurvature c) {
  switch (c) {
    case ConeCurvature::Convex: return "convex";
    case ConeCurvature::Exact: return "exact";
  }
  return "?";
}

const char* to_string(WarmStart w) {
  switch (w) {
    case WarmStart::None: return "none";
    case WarmStart::Primal: return "primal";
    case WarmStart::Auto: return "auto";
  }
  return "?";
}

std::pair<Vec3, Vec3> tangent_frame(const Vec3& n) {
  Eigen::Index k = 0;
  n.cwiseAbs().minCoeff(&k);
  Vec3 e = Vec3::Zero();
  e[k] = 1.0;
  Vec3 t1 = n.cross(e).normalized();
  Vec3 t2 = n.cross(t1);
  return {t1, t2};
}

namespace {
bool finite(const Vec3& v) { return v.allFinite(); }
}  // namespace

void FrictionProblem::validate() const {
  const std::size_t n = centres.size();
  auto fail = [](const std::string& m) { throw InputError("friction problem: " + m); };
  if (balance.size() != n) fail("balance has " + std::to_string(balance.size()) + " entries for " + std::to_string(n) + " spheres");
  if (external_force.size() != n) fail("external_force must have one entry per sphere");
  if (!external_torque.empty() && external_torque.size() != n) fail("external_torque must be empty or one per sphere");
  if (!initial_forces.empty() && initial_forces.size() != contacts.size())
    fail("initial_forces must be empty or one per contact");
  if (!(std::isfinite(length_scale) && length_scale >= 0)) fail("length_scale must be >= 0 and finite");
  for (std::size_t i = 0; i < n; ++i) {
    if (!finite(centres[i])) fail("centre " + std::to_string(i) + " is not finite");
    if (!finite(external_force[i])) fail("external force of sphere " + std::to_string(i) + " is not finite");
  }
  for (std::size_t c = 0; c < contacts.size(); ++c) {
    const auto& k = contacts[c];
    const std::string id = "contact " + std::to_string(c) + ": ";
    if (k.i < 0 || k.j < 0 || static_cast<std::size_t>(k.i) >= n || static_cast<std::size_t>(k.j) >= n || k.i == k.j)
      fail(id + "sphere indices out of range or equal");
    if (!finite(k.normal) || std::abs(k.normal.norm() - 1.0) > 1e-9) fail(id + "normal is not a unit vector");
    if (!finite(k.point)) fail(id + "contact point is not finite");
    if (!(std::isfinite(k.normal_stiffness) && k.normal_stiffness > 0)) fail(id + "normal stiffness must be > 0");
    if (!(std::isfinite(k.tangential_stiffness) && k.tangential_stiffness >= 0))
      fail(id + "tangential stiffness must be >= 0");
    if (!(std::isfinite(k.friction) && k.friction >= 0)) fail(id + "friction must be >= 0");
    if (!initial_forces.empty() && !finite(initial_forces[c])) fail(id + "initial force is not finite");
  }
}

void FrictionOptions::validate() const {
  auto fail = [](const std::string& m) { throw InputError("friction options: " + m); };
  auto pos = [&](double v, const char* name) {
    if (!(std::isfinite(v) && v > 0)) fail(std::string(name) + " must be > 0 and finite");
  };
  pos(tolerance, "tolerance");
  pos(constraint_tolerance, "constraint_tolerance");
  pos(feasibility_threshold, "feasibility_threshold");
  pos(normal_smoothing, "normal_smoothing");
  if (!(std::isfinite(max_seconds) && max_seconds >= 0)) fail("max_seconds must be >= 0 and finite");
  if (normal_smoothing > 1e-2) fail("normal_smoothing must be <= 1e-2 (it biases small normal forces)");
  pos(cone_smoothing, "cone_smoothing");
  if (cone_smoothing > 1e-2) fail("cone_smoothing must be <= 1e-2 (it biases small forces and the mobilisation)");
  if (constraint_tolerance > feasibility_threshold) fail("constraint_tolerance must not exceed feasibility_threshold");
  if (max_iterations < 1) fail("max_iterations must be >= 1");
  for (double t : mobilisation_tolerances)
    if (!(t > 0 && t < 1)) fail("mobilisation_tolerances must lie in (0, 1)");
  for (double t : slip_ratio_thresholds) pos(t, "slip_ratio_thresholds");
  if (!(mobilisation_tolerance > 0 && mobilisation_tolerance < 1)) fail("mobilisation_tolerance must lie in (0, 1)");
  pos(slip_ratio_threshold, "slip_ratio_threshold");
  if (print_level < 0 || print_level > 12) fail("print_level must lie in [0, 12]");
  pos(progress_every_seconds, "progress_every_seconds");
  if (progress_every_iterations < 0) fail("progress_every_iterations must be >= 0 (0 = off)");
  if (warm_start != WarmStart::None && warm_start != WarmStart::Primal && warm_start != WarmStart::Auto)
    fail("warm_start is not a WarmStart");
  pos(warm_start_max_scale, "warm_start_max_scale");
  if (cone_curvature != ConeCurvature::Convex && cone_curvature != ConeCurvature::Exact)
    fail("cone_curvature is not a ConeCurvature");
  switch (ordering) {
    case KktOrdering::Automatic: case KktOrdering::Amd: case KktOrdering::Amf:
    case KktOrdering::Scotch: case KktOrdering::Pord: case KktOrdering::Qamd: break;
    default: fail("ordering is not a KktOrdering");
  }
}

FrictionProblem build_friction_problem(const std::vector<Vec3>& centres, const std::vector<double>& radii,
                                       const std::vector<BalanceMode>& balance,
                                       const std::vector<std::pair<Index, Index>>& pairs,
                                       const Material& material, const Vec3& gravity) {
  material.validate();
  if (radii.size() != centres.size()) throw InputError("friction problem: radii must have one entry per sphere");
  FrictionProblem p;
  p.centres = centres;
  p.balance = balance;
  p.external_force.assign(centres.size(), Vec3::Zero());
  for (std::size_t i = 0; i < centres.size(); ++i) {
    const double m = material.bead_mass(2.0 * radii[i]);
    if (i < balance.size() && balance[i] != BalanceMode::Fixed) p.external_force[i] = m * gravity;
  }
  for (auto [i, j] : pairs) {
    const Vec3 dx = centres[i] - centres[j];
    const double r = dx.norm();
    const double xi = radii[i] + radii[j] - r;
    if (!(xi > 0) || r == 0) continue;
    FrictionContact c;
    c.i = i;
    c.j = j;
    c.normal = dx / r;
    c.point = contact::contact_point(centres[i], radii[i], xi, c.normal);
    // The one contact law (src/contact): k_n = (4/3) E* √R*, k_t = 8 G* √R*.
    const auto pp = contact::pair_properties(material, radii[i], radii[j], material.bead_mass(2.0 * radii[i]), 0.0,
                                             contact::DampingOptions::none());
    c.normal_stiffness = pp.kn;
    c.tangential_stiffness = pp.kt * std::sqrt(xi);
    c.friction = pp.mu;
    p.contacts.push_back(c);
  }
  return p;
}
// ---- solve_friction's steps ----------------------------------------------------------------------

namespace {

using detail::FrictionNlp;
using detail::IpoptRun;
using detail::ScaledProblem;
using detail::SolvePurpose;
using detail::ipopt_status_name;
using detail::physical_forces;
using detail::run_ipopt;

// Where a network fails to balance its spheres: the largest imbalance over the balanced spheres,
// in units of F0 / F0 L0 (ratio) and physical, and the sphere where the ratio is largest.
struct Imbalance {
  double ratio = 0;   // max(|ΔF| / F0, |ΔT| / (F0 L0))
  double force = 0;   // max |ΔF| [N]
  double torque = 0;  // max |ΔT| [N m]
  Index worst_sphere = -1;
  Vec3 worst_force = Vec3::Zero(), worst_torque = Vec3::Zero();
};

Imbalance imbalance_of(const FrictionProblem& problem, const ScaledProblem& scaled,
                       const std::vector<ContactForceResult>& forces) {
  const std::size_t n = problem.centres.size();
  const double f0 = scaled.force_scale, l0 = scaled.length_scale;
  std::vector<Vec3> F(n, Vec3::Zero()), T(n, Vec3::Zero());
  for (std::size_t i = 0; i < n; ++i) {
    F[i] = problem.external_force[i];
    if (!problem.external_torque.empty()) T[i] = problem.external_torque[i];
  }
  for (std::size_t c = 0; c < problem.contacts.size(); ++c) {
    const auto& k = problem.contacts[c];
    const Vec3 v = forces[c].normal * k.normal + forces[c].tangential;
    F[k.i] += v;
    F[k.j] -= v;
    T[k.i] += (k.point - problem.centres[k.i]).cross(v);
    T[k.j] += (k.point - problem.centres[k.j]).cross(-v);
  }
  Imbalance im;
  for (std::size_t i = 0; i < n; ++i) {
    if (problem.balance[i] == BalanceMode::Fixed) continue;
    const bool torque_balanced = problem.balance[i] == BalanceMode::ForceAndTorque;
    const double tf = torque_balanced ? T[i].norm() : 0.0;
    const double r = std::max(F[i].norm() / f0, tf / (f0 * l0));
    im.force = std::max(im.force, F[i].norm());
    im.torque = std::max(im.torque, tf);
    if (r > im.ratio || im.worst_sphere < 0) {
      im.ratio = std::max(r, im.ratio);
      im.worst_sphere = static_cast<Index>(i);
      im.worst_force = F[i];
      im.worst_torque = torque_balanced ? T[i] : Vec3::Zero();
    }
  }
  return im;
}

// J of a network [J]: the exact Hertz and Mindlin terms (no smoothing).
double complementary_energy_of(const FrictionProblem& problem, const ScaledProblem& scaled,
                               const std::vector<ContactForceResult>& forces) {
  double e = 0;
  for (std::size_t c = 0; c < problem.contacts.size(); ++c) {
    const auto& k = problem.contacts[c];
    const auto& f = forces[c];
    e += 0.6 * std::pow(k.normal_stiffness, -2.0 / 3.0) * std::pow(f.normal, 5.0 / 3.0);
    if (scaled.program.frictional[c]) e += (f.t1 * f.t1 + f.t2 * f.t2) / (2.0 * k.tangential_stiffness);
  }
  return e;
}

// A network of contact forces and how far it is from balance.
struct Network {
  std::vector<ContactForceResult> forces;
  Imbalance imbalance;
};

// Where the main solve starts (WarmStart): the initial forces when given and at the load's scale,
// else the cold start. The start not taken is the fallback when initial forces may be used at all.
struct StartChoice {
  bool initial_forces_usable = false;  // given, and WarmStart is not None
  bool warm_first = false;             // the first attempt starts from the initial forces
};

StartChoice decide_start(const FrictionProblem& problem, const FrictionOptions& options, double force_scale,
                         FrictionSummary& summary) {
  double initial_scale = 0;  // ⟨f_n⟩ / F0 of the initial forces
  for (std::size_t c = 0; c < problem.initial_forces.size(); ++c)
    initial_scale += std::max(problem.initial_forces[c].dot(problem.contacts[c].normal), 0.0);
  if (!problem.initial_forces.empty()) initial_scale /= static_cast<double>(problem.initial_forces.size()) * force_scale;
  summary.initial_force_scale = initial_scale;
  StartChoice choice;
  choice.initial_forces_usable = !problem.initial_forces.empty() && options.warm_start != WarmStart::None;
  choice.warm_first = choice.initial_forces_usable &&
                      (options.warm_start == WarmStart::Primal || initial_scale <= options.warm_start_max_scale);
  std::ostringstream why;
  if (problem.initial_forces.empty()) why << "cold start: no initial forces given";
  else if (options.warm_start == WarmStart::None) why << "cold start: warm start off";
  else if (options.warm_start == WarmStart::Primal) why << "warm start: requested";
  else if (choice.warm_first)
    why << "warm start: the initial forces are at the load's scale (mean f_n " << initial_scale << " F0 <= "
        << options.warm_start_max_scale << " F0)";
  else
    why << "cold start: the initial forces carry a self-stress (mean f_n " << initial_scale << " F0 > "
        << options.warm_start_max_scale << " F0; the solution carries only the load)";
  summary.start_choice = why.str();
  return choice;
}

// One call of solve_friction. Its steps, in order (solve_friction): choose the start, solve the
// main problem (the chosen start, then the other one as the fallback), judge the outcome, diagnose a
// failure (the ℓ1 feasibility problem: certify infeasibility with the ℓ2 least imbalance, or restart
// the main problem from the feasible ℓ1 network) and summarise. They share the scaled problem, the
// solve whose iterate is reported and the result being built.
class FrictionSolve {
 public:
  FrictionSolve(const FrictionProblem& problem, const FrictionOptions& options)
      : problem_(problem),
        options_(options),
        started_(std::chrono::steady_clock::now()),
        scaled_(detail::scale_problem(problem, options, result_.summary)) {
    result_.summary.n_contacts = problem.contacts.size();
  }

  void choose_start() { start_ = decide_start(problem_, options_, scaled_.force_scale, summary()); }
  void solve_main_problem();
  void judge_main_solve();
  void diagnose_failure();
  FrictionResult summarise();

 private:
  struct MainSolve {
    Ipopt::SmartPtr<FrictionNlp> nlp;
    IpoptRun run;
  };

  FrictionSummary& summary() { return result_.summary; }
  std::size_t n_contacts() const { return problem_.contacts.size(); }
  bool feasible(const Imbalance& im) const { return im.ratio <= options_.feasibility_threshold; }

  MainSolve attempt_main_problem(bool from_initial_forces);
  void log_attempt(const char* start, const IpoptRun& run);
  bool every_start_reached_the_cpu_cap();
  std::optional<Network> solve_l1_feasibility();
  Network least_imbalance_network(Network l1_network);
  void report_infeasible(const Network& least);
  void restart_from_feasible_network(const Network& l1_network);

  const FrictionProblem& problem_;
  const FrictionOptions& options_;
  const std::chrono::steady_clock::time_point started_;
  FrictionResult result_;  // before scaled_: scale_problem fills its summary
  ScaledProblem scaled_;
  StartChoice start_;
  MainSolve main_;          // the main problem's solve whose iterate is reported
  Imbalance imbalance_;     // of result_.forces
  bool stop_seen_ = false;  // a solve was ended by FrictionOptions::stop_requested
  std::ostringstream message_;
};

// One Ipopt solve of the main problem, from the initial forces (projected inside the cones) or
// from the cold start, logged in the summary.
FrictionSolve::MainSolve FrictionSolve::attempt_main_problem(bool from_initial_forces) {
  scaled_.program.start = from_initial_forces ? detail::start_inside_cones(scaled_, problem_.initial_forces)
                                              : detail::cold_start(scaled_);
  MainSolve solve{new FrictionNlp(scaled_.program, FrictionNlp::Mode::Forces), {}};
  solve.run = run_ipopt(solve.nlp, options_, from_initial_forces, SolvePurpose::Forces,
                        from_initial_forces ? "main solve, warm start" : "main solve, cold start");
  log_attempt(from_initial_forces ? "warm start" : "cold start", solve.run);
  return solve;
}

void FrictionSolve::log_attempt(const char* start, const IpoptRun& run) {
  stop_seen_ = stop_seen_ || run.interrupted;
  summary().attempt_log.push_back({start, ipopt_status_name(run.status), run.iterations, run.seconds,
                                   run.hessian_evaluations, run.positive_multiplier_hessians});
  summary().attempts = static_cast<int>(summary().attempt_log.size());
}

// Attempt 1 from the chosen start; attempt 2, the fallback, from the other start. Either start can
// fail where the other solves: the barrier path from a warm start near the cone boundary can stall
// (iterates pinned near the apex of cones whose contacts the optimum opens), and one from the cold
// start can end in restoration. Both are reported; if both fail, the first attempt's last iterate
// is kept (unless it has none).
void FrictionSolve::solve_main_problem() {
  main_.nlp = new FrictionNlp(scaled_.program, FrictionNlp::Mode::Forces);  // no iterate yet
  if (scaled_.n_balanced_spheres == 0 && n_contacts() == 0) {
    main_.run.status = Ipopt::Solve_Succeeded;  // nothing to balance, nothing to solve
    return;
  }
  if (n_contacts() == 0) {
    main_.run.status = Ipopt::Not_Enough_Degrees_Of_Freedom;  // balanced spheres but no contact at all
    return;
  }
  main_ = attempt_main_problem(start_.warm_first);
  summary().warm_started = start_.warm_first;
  if (start_.initial_forces_usable && !main_.run.succeeded() && !stop_seen_) {
    const bool other_warm = !start_.warm_first;
    MainSolve other = attempt_main_problem(other_warm);
    if (other.run.succeeded() || other.run.interrupted || main_.nlp->x_out.empty()) {
      main_ = other;
      summary().warm_started = other_warm;
    }
  }
  if (summary().attempts > 1) {
    summary().first_attempt_status = summary().attempt_log.front().ipopt_status;
    summary().first_attempt_iterations = summary().attempt_log.front().iterations;
  }
}

// The reported iterate's forces and imbalance, and the status they earn: Interrupted, Solved /
// Acceptable (Ipopt succeeded and the balance holds), or Failed (left to diagnose_failure).
void FrictionSolve::judge_main_solve() {
  FrictionSummary& sum = summary();
  const IpoptRun& run = main_.run;
  sum.ipopt_status = static_cast<int>(run.status);
  sum.ipopt_status_name = ipopt_status_name(run.status);
  sum.iterations = run.iterations;
  if (!main_.nlp->x_out.empty()) {
    result_.forces = physical_forces(scaled_, options_, main_.nlp->x_out, main_.nlp->lambda_out);
  } else {
    result_.forces.assign(n_contacts(), {});
  }
  imbalance_ = imbalance_of(problem_, scaled_, result_.forces);
  if (stop_seen_) {
    // Asked to stop: the last iterate is returned as it is, with its imbalance, and nothing more is
    // tried (no other start, no diagnosis): the caller wants the process back, not another solve.
    sum.status = FrictionStatus::Interrupted;
    message_ << "interrupted (stop requested) after " << run.iterations << " Ipopt iterations; the last iterate, "
             << "max imbalance " << imbalance_.ratio << " F0, is not an admissible network";
  } else if (run.succeeded() && feasible(imbalance_)) {
    sum.status = run.status == Ipopt::Solve_Succeeded ? FrictionStatus::Solved : FrictionStatus::Acceptable;
    message_ << "admissible static force network found (" << sum.ipopt_status_name << ", " << run.iterations
             << " iterations from the " << (sum.warm_started ? "warm" : "cold") << " start, max imbalance "
             << imbalance_.ratio << " F0, F0 = " << scaled_.force_scale << " N)";
  } else {
    sum.status = FrictionStatus::Failed;
    message_ << "Ipopt ended with " << sum.ipopt_status_name;
    if (run.succeeded())
      message_ << " but the balance residual " << imbalance_.ratio << " exceeds " << options_.feasibility_threshold;
  }
}

// A failed main solve: is any admissible network there at all? Skipped when every start reached
// the CPU cap (the diagnosis would meet the same cap) or when nothing is balanced.
void FrictionSolve::diagnose_failure() {
  if (summary().status != FrictionStatus::Failed) return;
  if (every_start_reached_the_cpu_cap()) return;
  if (!options_.diagnose_infeasibility || scaled_.n_balanced_spheres == 0) return;
  const std::optional<Network> l1_network = solve_l1_feasibility();
  if (!l1_network) return;
  const Network least = least_imbalance_network(*l1_network);
  summary().least_imbalance_ratio = least.imbalance.ratio;
  if (!feasible(least.imbalance)) report_infeasible(least);
  else restart_from_feasible_network(least);
}

// Every start stopped by the CPU cap says nothing about feasibility, and the diagnosis solves a
// program of the same size under the same cap: it is not run, and the message says what would help.
bool FrictionSolve::every_start_reached_the_cpu_cap() {
  const FrictionSummary& sum = summary();
  bool all_capped = !sum.attempt_log.empty();
  int capped_iterations = 0;
  for (const auto& at : sum.attempt_log) {
    all_capped = all_capped && at.ipopt_status == ipopt_status_name(Ipopt::Maximum_CpuTime_Exceeded);
    capped_iterations += at.iterations;
  }
  if (!all_capped) return false;
  message_ << ": every start (" << sum.attempts << ") reached the CPU cap of " << options_.max_seconds
           << " s per solve, after " << capped_iterations
           << " iterations in all; this bed needs a larger cap (FrictionOptions::max_seconds, --friction-seconds) or "
              "no stage 2 (--friction-stage off); no infeasibility diagnosis was run (it would meet the same cap)";
  return true;
}

// The ℓ1 elastic problem from the cold start (FrictionNlp::Mode::ElasticL1): its network, or none
// when it was interrupted or failed (both reported in the message).
std::optional<Network> FrictionSolve::solve_l1_feasibility() {
  scaled_.program.start = detail::cold_start(scaled_);
  Ipopt::SmartPtr<FrictionNlp> l1 = new FrictionNlp(scaled_.program, FrictionNlp::Mode::ElasticL1);
  l1->stop_below = 1e-2 * options_.feasibility_threshold;
  const IpoptRun run = run_ipopt(l1, options_, false, SolvePurpose::LeastImbalance, "feasibility diagnosis, l1");
  summary().diagnosed = true;
  stop_seen_ = run.interrupted;
  if (stop_seen_) {
    summary().status = FrictionStatus::Interrupted;
    message_ << "; interrupted (stop requested) during the infeasibility diagnosis";
    return std::nullopt;
  }
  if (l1->x_out.empty() || !(run.status == Ipopt::Solve_Succeeded || l1->stopped_feasible)) {
    message_ << "; the infeasibility diagnosis also failed (" << ipopt_status_name(run.status) << ")";
    return std::nullopt;
  }
  Network network{physical_forces(scaled_, options_, l1->x_out, {}), {}};
  network.imbalance = imbalance_of(problem_, scaled_, network.forces);
  return network;
}

// When the ℓ1 network is infeasible, the least Euclidean imbalance (a distance, the physically
// meaningful one) comes from the ℓ2 problem, far from its degenerate feasible case here. The ℓ1
// network is kept when it is feasible or when the ℓ2 solve is not conclusive.
Network FrictionSolve::least_imbalance_network(Network l1_network) {
  if (feasible(l1_network.imbalance)) return l1_network;
  Ipopt::SmartPtr<FrictionNlp> l2 = new FrictionNlp(scaled_.program, FrictionNlp::Mode::ElasticL2);
  const IpoptRun run = run_ipopt(l2, options_, false, SolvePurpose::LeastImbalance, "least imbalance, l2");
  if (!l2->x_out.empty() && run.succeeded()) {
    Network l2_network{physical_forces(scaled_, options_, l2->x_out, {}), {}};
    l2_network.imbalance = imbalance_of(problem_, scaled_, l2_network.forces);
    if (!feasible(l2_network.imbalance)) return l2_network;
  }
  return l1_network;
}

// Certified infeasible: the least-imbalance network is the reported one.
void FrictionSolve::report_infeasible(const Network& least) {
  const Imbalance& im = least.imbalance;
  FrictionSummary& sum = summary();
  sum.status = FrictionStatus::Infeasible;
  result_.forces = least.forces;
  imbalance_ = im;
  sum.worst_sphere = im.worst_sphere;
  sum.worst_unbalanced_force = im.worst_force;
  sum.worst_unbalanced_torque = im.worst_torque;
  message_.str("");
  message_ << "infeasible: no admissible static force network exists within the Coulomb cones; the least "
              "possible imbalance is "
           << im.ratio << " F0 (F0 = " << scaled_.force_scale << " N), worst on sphere " << im.worst_sphere
           << " (unbalanced force " << im.worst_force.norm() << " N, torque " << im.worst_torque.norm() << " N m)";
}

// Attempt 3, the last fallback: a feasible network exists (the ℓ1 one), so the main problem starts
// from it, strictly inside the cones: a phase-1 / phase-2 start, which the barrier path from the
// default start lacks.
void FrictionSolve::restart_from_feasible_network(const Network& l1_network) {
  std::vector<Vec3> feasible_forces(n_contacts());
  for (std::size_t c = 0; c < n_contacts(); ++c)
    feasible_forces[c] = l1_network.forces[c].normal * scaled_.frames[c][0] + l1_network.forces[c].tangential;
  scaled_.program.start = detail::start_inside_cones(scaled_, feasible_forces);
  Ipopt::SmartPtr<FrictionNlp> nlp = new FrictionNlp(scaled_.program, FrictionNlp::Mode::Forces);
  const IpoptRun run = run_ipopt(nlp, options_, true, SolvePurpose::Forces, "restart from the l1 feasible network");
  log_attempt("l1 feasible network", run);
  Network restarted;
  const bool solved = !nlp->x_out.empty() && run.succeeded();
  if (solved) {
    restarted.forces = physical_forces(scaled_, options_, nlp->x_out, nlp->lambda_out);
    restarted.imbalance = imbalance_of(problem_, scaled_, restarted.forces);
  }
  if (!(solved && feasible(restarted.imbalance))) {
    message_ << "; the least-imbalance problem finds an imbalance of only " << l1_network.imbalance.ratio
             << " (not certified infeasible: numerical failure; restarting from that network ended with "
             << ipopt_status_name(run.status) << ")";
    return;
  }
  FrictionSummary& sum = summary();
  sum.first_attempt_status = sum.ipopt_status_name;
  sum.first_attempt_iterations = sum.iterations;
  sum.ipopt_status = static_cast<int>(run.status);
  sum.ipopt_status_name = ipopt_status_name(run.status);
  sum.iterations = run.iterations;
  sum.warm_started = false;
  sum.status = run.status == Ipopt::Solve_Succeeded ? FrictionStatus::Solved : FrictionStatus::Acceptable;
  result_.forces = std::move(restarted.forces);
  imbalance_ = restarted.imbalance;
  message_.str("");
  message_ << "admissible static force network found (" << sum.ipopt_status_name << ", " << run.iterations
           << " iterations from the l1 feasible network after " << sum.first_attempt_status << ", max imbalance "
           << imbalance_.ratio << " F0, F0 = " << scaled_.force_scale << " N)";
}

// The summary's balance, energy and sliding counts of the reported network, the message and the time.
FrictionResult FrictionSolve::summarise() {
  FrictionSummary& sum = summary();
  if (stop_seen_ && sum.status == FrictionStatus::Failed) {  // the restart from the ℓ1 network was stopped
    sum.status = FrictionStatus::Interrupted;
    message_ << "; interrupted (stop requested)";
  }
  sum.max_force_imbalance = imbalance_.force;
  sum.max_torque_imbalance = imbalance_.torque;
  sum.max_imbalance_ratio = imbalance_.ratio;
  sum.complementary_energy = complementary_energy_of(problem_, scaled_, result_.forces);
  const std::size_t nc = n_contacts();
  for (double t : options_.mobilisation_tolerances) {
    std::size_t k = 0;
    for (std::size_t c = 0; c < nc; ++c) k += scaled_.program.frictional[c] && result_.forces[c].mobilisation >= 1.0 - t;
    sum.sliding_by_mobilisation.push_back({t, k});
  }
  for (double t : options_.slip_ratio_thresholds) {
    std::size_t k = 0;
    for (std::size_t c = 0; c < nc; ++c) k += result_.forces[c].slip_ratio > t;
    sum.sliding_by_slip_ratio.push_back({t, k});
  }
  for (const auto& f : result_.forces) sum.n_sliding += f.sliding;
  sum.message = message_.str();
  sum.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started_).count();
  return std::move(result_);
}

}  // namespace

FrictionResult solve_friction(const FrictionProblem& problem, const FrictionOptions& options) {
  problem.validate();
  options.validate();
  FrictionSolve solve(problem, options);  // scale the problem
  solve.choose_start();                   // warm or cold (WarmStart::Auto: by the initial forces' scale)
  solve.solve_main_problem();             // attempt 1: the chosen start; attempt 2: the other start
  solve.judge_main_solve();               // Solved / Acceptable, Interrupted, or Failed
  solve.diagnose_failure();               // Failed: ℓ1 feasibility → Infeasible (ℓ2 least imbalance) or attempt 3
  return solve.summarise();
}

}  // namespace packrelax::friction
