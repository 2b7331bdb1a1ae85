#include "friction/friction.hpp"
#include "friction/contact_terms.hpp"
#include "friction/friction_nlp.hpp"

#include "contact/hertz_mindlin.hpp"
#include "model/heap_retention.hpp"

#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <IpIpoptApplication.hpp>
#include <IpSolveStatistics.hpp>
#include <IpTNLP.hpp>

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdlib>
#include <dlfcn.h>
#include <cmath>
#include <ctime>
#include <limits>
#include <numbers>
#include <ostream>
#include <sstream>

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

using detail::FrictionNlp;
using detail::IpoptRun;
using detail::ipopt_status_name;
using detail::run_ipopt;
using Scaled = detail::ScaledProgram;
using Purpose = detail::SolvePurpose;
using detail::force_norm;

// Dependent balance rows. A sphere's six rows involve only its own contacts' variables, so a
// combination y of them with yᵀ B_i = 0 on those columns is a dependency of the whole Jacobian.
// A sphere on two contacts always has one: its torque about the line of the two normals' cross
// product can only come from tangential forces in the normals' plane, its force along that line
// only from tangential forces across it, and those make a torque in the plane that nothing else
// balances (6 rows of rank 5; without friction, rank 2). Dependent equality rows violate Ipopt's
// constraint qualification, and on a small problem leave it fewer unknowns than rows
// (FrictionGroove tests). So each rank-deficient block is replaced by an orthonormal basis of its
// row space (rows Uᵣᵀ B_i, right-hand sides Uᵣᵀ b_i, from the SVD of B_i), provided the dropped
// combinations are consistent (|U⊥ᵀ b_i| ≤ 1e-2 × feasibility_threshold): an inconsistent one is
// a real imbalance (for a sphere on two contacts: the load out of the plane of its normals) and
// is left for Ipopt and the infeasibility diagnosis to report. The imbalance check after the
// solve is on the physical forces, all rows. The program's feasible set is unchanged, so is its
// solution; the barrier path is not (and neither is it when the same entries come in another
// order: the rows are rebuilt only when a block is reduced; none of the shipped beds' states in
// FrictionalBed.DISABLED_FrictionStageStarts has a dependent row). The 6 980-mobile state has one
// (a sphere on two contacts, index 2742). Its stage 2 failed with and without the reduction, and
// solved once with that sphere held fixed; that sphere was not the cause: its own forces have a wide
// admissible interval (bench_friction --describe), the held run's first 40 iterations were those
// of the failing one, and the failures were the cone rows' curvature (contact_terms.hpp: Hessian
// perturbations up to 1e6 from multiplier estimates of the wrong sign). With the convex curvature
// and the rounded apex it solves with the reduction in 83 iterations (82 in the route).
// Returns the number of rows dropped and lists the reduced spheres; row_of / rows_of (each balanced
// sphere's first row and row count) follow the new numbering.
std::size_t reduce_dependent_rows(Scaled& s, std::vector<int>& row_of, std::vector<int>& rows_of,
                                  double feasibility_threshold, std::vector<Index>& reduced_spheres) {
  const std::size_t n = row_of.size();
  std::size_t dropped = 0;
  std::vector<std::vector<Scaled::Entry>> block(n);
  std::vector<int> owner(s.n_balance_rows, -1);
  for (std::size_t i = 0; i < n; ++i)
    if (row_of[i] >= 0)
      for (int r = 0; r < rows_of[i]; ++r) owner[row_of[i] + r] = static_cast<int>(i);
  for (const auto& e : s.balance_entries) block[owner[e.row]].push_back(e);
  std::vector<Scaled::Entry> entries;
  std::vector<double> rhs;
  entries.reserve(s.balance_entries.size());
  rhs.reserve(s.n_balance_rows);
  int next_row = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (row_of[i] < 0) continue;
    const int base = row_of[i], rows = rows_of[i];
    std::vector<int> cols;
    for (const auto& e : block[i]) cols.push_back(e.col);
    std::sort(cols.begin(), cols.end());
    cols.erase(std::unique(cols.begin(), cols.end()), cols.end());
    int rank = rows;
    Eigen::MatrixXd B, U;
    Eigen::VectorXd b(rows);
    for (int r = 0; r < rows; ++r) b[r] = s.balance_rhs[base + r];
    if (!cols.empty()) {
      B = Eigen::MatrixXd::Zero(rows, static_cast<Eigen::Index>(cols.size()));
      for (const auto& e : block[i])
        B(e.row - base, std::lower_bound(cols.begin(), cols.end(), e.col) - cols.begin()) += e.v;
      const Eigen::JacobiSVD<Eigen::MatrixXd> svd(B, Eigen::ComputeFullU);
      const auto& sv = svd.singularValues();
      rank = 0;
      for (Eigen::Index k = 0; k < sv.size(); ++k) rank += sv[k] > 1e-10 * sv[0];
      U = svd.matrixU();
    }
    const bool reduce = !cols.empty() && rank > 0 && rank < rows &&
                        (U.rightCols(rows - rank).transpose() * b).norm() <= 1e-2 * feasibility_threshold;
    if (reduce) {
      const Eigen::MatrixXd R = U.leftCols(rank).transpose() * B;  // rank × cols
      const Eigen::VectorXd rb = U.leftCols(rank).transpose() * b;
      for (int r = 0; r < rank; ++r) {
        for (std::size_t k = 0; k < cols.size(); ++k)
          if (R(r, static_cast<Eigen::Index>(k)) != 0.0) entries.push_back({next_row + r, cols[k], R(r, static_cast<Eigen::Index>(k))});
        rhs.push_back(rb[r]);
      }
      dropped += static_cast<std::size_t>(rows - rank);
      reduced_spheres.push_back(static_cast<Index>(i));
      rows_of[i] = rank;
    } else {
      for (auto e : block[i]) {
        e.row = next_row + (e.row - base);
        entries.push_back(e);
      }
      for (int r = 0; r < rows; ++r) rhs.push_back(s.balance_rhs[base + r]);
    }
    row_of[i] = next_row;
    next_row += rows_of[i];
  }
  if (!reduced_spheres.empty()) {  // else keep the entries in their order: MUMPS's path depends on it
    const int shift = next_row - static_cast<int>(s.n_balance_rows);
    for (auto& r : s.cone_row_of)
      if (r >= 0) r += shift;
    s.balance_entries = std::move(entries);
    s.balance_rhs = std::move(rhs);
    s.n_balance_rows = static_cast<std::size_t>(next_row);
  }
  return dropped;
}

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
    const double r = radii[i];
    const double m = material.density * (4.0 / 3.0) * std::numbers::pi * r * r * r;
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
    c.point = centres[i] - (radii[i] - 0.5 * xi) * c.normal;
    // The one contact law (src/contact): k_n = (4/3) E* √R*, k_t = 8 G* √R*.
    const double mi = material.density * (4.0 / 3.0) * std::numbers::pi * radii[i] * radii[i] * radii[i];
    const auto pp = contact::pair_properties(material, radii[i], radii[j], mi, 0.0, contact::DampingOptions::none());
    c.normal_stiffness = pp.kn;
    c.tangential_stiffness = pp.kt * std::sqrt(xi);
    c.friction = pp.mu;
    p.contacts.push_back(c);
  }
  return p;
}

FrictionResult solve_friction(const FrictionProblem& prob, const FrictionOptions& opt) {
  prob.validate();
  opt.validate();
  const auto t0 = std::chrono::steady_clock::now();
  const std::size_t n = prob.centres.size();
  const std::size_t nc = prob.contacts.size();

  FrictionResult res;
  FrictionSummary& sum = res.summary;
  sum.n_contacts = nc;

  // --- scales ---
  double f0 = 0;
  std::size_t nb = 0;
  for (std::size_t i = 0; i < n; ++i)
    if (prob.balance[i] != BalanceMode::Fixed) {
      f0 += prob.external_force[i].norm();
      ++nb;
    }
  sum.n_balanced_spheres = nb;
  f0 = (nb > 0 && f0 > 0) ? f0 / static_cast<double>(nb) : 1.0;
  // The scale of the solution: the history-free network carries the load and no self-stress, so its
  // forces are of the order of the weights even where the stage-1 network (and so the warm start)
  // holds ~10³ times more, trapped by the noise behind the fixed boundary. (Scaling by the warm start's
  // ⟨|F_c|⟩ instead made the warm start fail on 2 of 4 beds.)
  double l0 = prob.length_scale;
  if (l0 == 0) {
    double s = 0;
    for (const auto& c : prob.contacts) s += (c.point - prob.centres[c.i]).norm() + (c.point - prob.centres[c.j]).norm();
    l0 = nc > 0 && s > 0 ? s / static_cast<double>(nc) : 1.0;  // 2 × mean lever arm ≈ d
  }
  sum.force_scale = f0;
  sum.length_scale = l0;
  double kref = 0;
  for (const auto& c : prob.contacts) kref += c.normal_stiffness;
  kref = nc > 0 ? kref / static_cast<double>(nc) : 1.0;
  const double xi0 = std::pow(f0 / kref, 2.0 / 3.0);  // overlap carrying F0
  const double e0 = f0 * xi0;                         // energy unit

  // --- scaled program ---
  Scaled s;
  s.n_contacts = nc;
  s.normal_smoothing = opt.normal_smoothing;
  s.cone_curvature = opt.cone_curvature;
  s.cone_smoothing = opt.cone_smoothing;
  std::vector<int> row_of(n, -1);
  std::vector<int> rows_of(n, 0);
  int nrow = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (prob.balance[i] == BalanceMode::Fixed) continue;
    row_of[i] = nrow;
    rows_of[i] = prob.balance[i] == BalanceMode::ForceAndTorque ? 6 : 3;
    nrow += rows_of[i];
  }
  s.n_balance_rows = static_cast<std::size_t>(nrow);
  s.balance_rhs.assign(s.n_balance_rows, 0.0);
  for (std::size_t i = 0; i < n; ++i) {
    if (row_of[i] < 0) continue;
    for (int a = 0; a < 3; ++a) s.balance_rhs[row_of[i] + a] = -prob.external_force[i][a] / f0;
    if (rows_of[i] == 6 && !prob.external_torque.empty())
      for (int a = 0; a < 3; ++a) s.balance_rhs[row_of[i] + 3 + a] = -prob.external_torque[i][a] / (f0 * l0);
  }
  std::vector<std::array<Vec3, 3>> frame(nc);
  s.friction.resize(nc);
  s.normal_coefficient.resize(nc);
  s.tangential_compliance.resize(nc);
  s.frictional.resize(nc);
  s.cone_row_of.assign(nc, -1);
  s.start.resize(nc);
  int cone_row = nrow;
  for (std::size_t c = 0; c < nc; ++c) {
    const auto& k = prob.contacts[c];
    auto [t1, t2] = tangent_frame(k.normal);
    frame[c] = {k.normal, t1, t2};
    s.friction[c] = k.friction;
    s.frictional[c] = k.friction > 0 && k.tangential_stiffness > 0;
    s.normal_coefficient[c] = std::pow(kref / k.normal_stiffness, 2.0 / 3.0);
    s.tangential_compliance[c] = s.frictional[c] ? f0 / (k.tangential_stiffness * xi0) : 0.0;
    if (s.frictional[c]) s.cone_row_of[c] = cone_row++;
    const std::array<std::pair<Index, double>, 2> sides{{{k.i, 1.0}, {k.j, -1.0}}};
    for (auto [sph, sign] : sides) {
      if (row_of[sph] < 0) continue;
      const Vec3 lever = (k.point - prob.centres[sph]) / l0;
      for (int q = 0; q < 3; ++q) {
        if (q > 0 && !s.frictional[c]) continue;
        const Vec3 e = sign * frame[c][q];
        const Vec3 t = lever.cross(e);
        for (int a = 0; a < 3; ++a) {
          if (e[a] != 0.0) s.balance_entries.push_back({row_of[sph] + a, static_cast<int>(3 * c + q), e[a]});
          if (rows_of[sph] == 6 && t[a] != 0.0)
            s.balance_entries.push_back({row_of[sph] + 3 + a, static_cast<int>(3 * c + q), t[a]});
        }
      }
    }
  }
  s.n_cone_rows = static_cast<std::size_t>(cone_row - nrow);
  sum.dependent_rows = reduce_dependent_rows(s, row_of, rows_of, opt.feasibility_threshold, sum.reduced_spheres);
  sum.n_rows = s.n_balance_rows + s.n_cone_rows;
  sum.n_variables = 3 * nc;

  // The start (WarmStart): the stage-1 forces, when given and at the load's scale, else the cold one.
  double initial_scale = 0;
  for (std::size_t c = 0; c < prob.initial_forces.size(); ++c)
    initial_scale += std::max(prob.initial_forces[c].dot(prob.contacts[c].normal), 0.0);
  if (!prob.initial_forces.empty()) initial_scale /= static_cast<double>(prob.initial_forces.size()) * f0;
  sum.initial_force_scale = initial_scale;
  const bool can_warm = !prob.initial_forces.empty() && opt.warm_start != WarmStart::None;
  const bool have_warm = can_warm && (opt.warm_start == WarmStart::Primal || initial_scale <= opt.warm_start_max_scale);
  {
    std::ostringstream why;
    if (prob.initial_forces.empty()) why << "cold start: no initial forces given";
    else if (opt.warm_start == WarmStart::None) why << "cold start: warm start off";
    else if (opt.warm_start == WarmStart::Primal) why << "warm start: requested";
    else if (have_warm)
      why << "warm start: the initial forces are at the load's scale (mean f_n " << initial_scale << " F0 <= "
          << opt.warm_start_max_scale << " F0)";
    else
      why << "cold start: the initial forces carry a self-stress (mean f_n " << initial_scale << " F0 > "
          << opt.warm_start_max_scale << " F0; the solution carries only the load)";
    sum.start_choice = why.str();
  }
  // A start strictly inside every cone from forces on i [N] (world frame), scaled, contact frames.
  auto start_from = [&](const std::vector<Vec3>& forces) {
    std::vector<Vec3> x(nc);
    for (std::size_t c = 0; c < nc; ++c) {
      const Vec3 F = forces[c] / f0;
      const double fn = std::max(F.dot(frame[c][0]), std::max(1e-6, 10 * s.cone_smoothing / std::max(s.friction[c], 1e-3)));
      double ft1 = s.frictional[c] ? F.dot(frame[c][1]) : 0.0;
      double ft2 = s.frictional[c] ? F.dot(frame[c][2]) : 0.0;
      // strictly inside the rounded cone μ² f_n² ≥ |f_t|² + δ² (contact_terms.hpp)
      const double cap = 0.999 * std::sqrt(std::max(s.friction[c] * s.friction[c] * fn * fn - s.cone_smoothing * s.cone_smoothing, 0.0));
      const double ft = std::hypot(ft1, ft2);
      if (ft > cap && ft > 0) {
        ft1 *= cap / ft;
        ft2 *= cap / ft;
      }
      x[c] = Vec3(fn, ft1, ft2);
    }
    return x;
  };
  const std::vector<Vec3> cold_start(nc, Vec3(0.5, 0.0, 0.0));
  s.start = have_warm ? start_from(prob.initial_forces) : cold_start;

  // Physical forces and per-sphere imbalance from a scaled solution vector.
  auto extract = [&](const std::vector<double>& x, const std::vector<double>& lambda, std::vector<ContactForceResult>& out) {
    out.assign(nc, {});
    for (std::size_t c = 0; c < nc; ++c) {
      auto& r = out[c];
      r.normal = std::max(0.0, x[3 * c]) * f0;
      r.t1 = s.frictional[c] ? x[3 * c + 1] * f0 : 0.0;
      r.t2 = s.frictional[c] ? x[3 * c + 2] * f0 : 0.0;
      r.tangential = r.t1 * frame[c][1] + r.t2 * frame[c][2];
      const double cap = s.friction[c] * r.normal;
      r.mobilisation = cap > 0 ? std::hypot(r.t1, r.t2) / cap : 0.0;
      if (s.cone_row_of[c] >= 0 && !lambda.empty()) {
        r.cone_multiplier = std::abs(lambda[s.cone_row_of[c]]);
        // Stationarity in f_t: b f_t + λ ∂g/∂f_t = (b + |λ|/|F|) f_t = 0 → the plastic part of the
        // tangential displacement is |λ|/|F| f_t against the elastic b f_t.
        const double fr = force_norm(&x[3 * c]);
        r.slip_ratio = fr > 0 ? r.cone_multiplier / (fr * s.tangential_compliance[c]) : 0.0;
      }
      r.sliding = s.frictional[c] && r.mobilisation >= 1.0 - opt.mobilisation_tolerance &&
                  r.slip_ratio > opt.slip_ratio_threshold;
    }
  };
  struct Imbalance { double ratio = 0, force = 0, torque = 0; Index worst = -1; Vec3 wf = Vec3::Zero(), wt = Vec3::Zero(); };
  auto imbalance = [&](const std::vector<ContactForceResult>& f) {
    std::vector<Vec3> F(n, Vec3::Zero()), T(n, Vec3::Zero());
    for (std::size_t i = 0; i < n; ++i) {
      F[i] = prob.external_force[i];
      if (!prob.external_torque.empty()) T[i] = prob.external_torque[i];
    }
    for (std::size_t c = 0; c < nc; ++c) {
      const auto& k = prob.contacts[c];
      const Vec3 v = f[c].normal * k.normal + f[c].tangential;
      F[k.i] += v;
      F[k.j] -= v;
      T[k.i] += (k.point - prob.centres[k.i]).cross(v);
      T[k.j] += (k.point - prob.centres[k.j]).cross(-v);
    }
    Imbalance im;
    for (std::size_t i = 0; i < n; ++i) {
      if (prob.balance[i] == BalanceMode::Fixed) continue;
      const double tf = prob.balance[i] == BalanceMode::ForceAndTorque ? T[i].norm() : 0.0;
      const double r = std::max(F[i].norm() / f0, tf / (f0 * l0));
      im.force = std::max(im.force, F[i].norm());
      im.torque = std::max(im.torque, tf);
      if (r > im.ratio || im.worst < 0) {
        im.ratio = std::max(r, im.ratio);
        im.worst = static_cast<Index>(i);
        im.wf = F[i];
        im.wt = prob.balance[i] == BalanceMode::ForceAndTorque ? T[i] : Vec3::Zero();
      }
    }
    return im;
  };
  auto energy = [&](const std::vector<ContactForceResult>& f) {
    double e = 0;
    for (std::size_t c = 0; c < nc; ++c) {
      const auto& k = prob.contacts[c];
      e += 0.6 * std::pow(k.normal_stiffness, -2.0 / 3.0) * std::pow(f[c].normal, 5.0 / 3.0);
      if (s.frictional[c]) e += (f[c].t1 * f[c].t1 + f[c].t2 * f[c].t2) / (2.0 * k.tangential_stiffness);
    }
    return e;
  };

  // --- main solve ---
  IpoptRun run;
  Ipopt::SmartPtr<FrictionNlp> nlp = new FrictionNlp(s, FrictionNlp::Mode::Forces);
  bool stopped = false;  // a solve was ended by FrictionOptions::stop_requested
  auto log_attempt = [&](const char* start, const IpoptRun& r) {
    stopped = stopped || r.interrupted;
    sum.attempt_log.push_back({start, ipopt_status_name(r.status), r.iterations, r.seconds, r.hessian_evaluations,
                               r.positive_multiplier_hessians});
    sum.attempts = static_cast<int>(sum.attempt_log.size());
  };
  if (nb == 0 && nc == 0) {
    run.status = Ipopt::Solve_Succeeded;  // nothing to balance, nothing to solve
  } else if (static_cast<std::size_t>(3 * nc) == 0) {
    run.status = Ipopt::Not_Enough_Degrees_Of_Freedom;  // balanced spheres but no contact at all
  } else {
    run = run_ipopt(nlp, opt, have_warm, Purpose::Forces, have_warm ? "main solve, warm start" : "main solve, cold start");
    log_attempt(have_warm ? "warm start" : "cold start", run);
    sum.warm_started = have_warm;
    if (can_warm && !run.succeeded() && !stopped) {
      // Either start can fail where the other solves (FrictionalBed.DISABLED_FrictionStageStarts):
      // the barrier path from a warm start near the cone boundary can stall (iterates pinned near
      // the apex of cones whose contacts the optimum opens), and one from the cold start can end in
      // restoration. The other start is tried; both are reported; if both fail, the first
      // attempt's last iterate is kept.
      const bool other_warm = !have_warm;
      s.start = other_warm ? start_from(prob.initial_forces) : cold_start;
      Ipopt::SmartPtr<FrictionNlp> other = new FrictionNlp(s, FrictionNlp::Mode::Forces);
      const IpoptRun rc = run_ipopt(other, opt, other_warm, Purpose::Forces,
                                    other_warm ? "main solve, warm start" : "main solve, cold start");
      log_attempt(other_warm ? "warm start" : "cold start", rc);
      if (rc.succeeded() || rc.interrupted || nlp->x_out.empty()) {
        nlp = other;
        run = rc;
        sum.warm_started = other_warm;
      }
    }
    if (sum.attempts > 1) {
      sum.first_attempt_status = sum.attempt_log.front().ipopt_status;
      sum.first_attempt_iterations = sum.attempt_log.front().iterations;
    }
  }
  sum.ipopt_status = static_cast<int>(run.status);
  sum.ipopt_status_name = ipopt_status_name(run.status);
  sum.iterations = run.iterations;
  const bool have_x = !nlp->x_out.empty();
  if (have_x) {
    extract(nlp->x_out, nlp->lambda_out, res.forces);
  } else {
    res.forces.assign(nc, {});
  }
  Imbalance im = imbalance(res.forces);
  const bool ipopt_ok = run.succeeded();
  std::ostringstream msg;
  if (stopped) {
    // Asked to stop: the last iterate is returned as it is, with its imbalance, and nothing more is
    // tried (no cold retry, no diagnosis): the caller wants the process back, not another solve.
    sum.status = FrictionStatus::Interrupted;
    msg << "interrupted (stop requested) after " << run.iterations << " Ipopt iterations; the last iterate, "
        << "max imbalance " << im.ratio << " F0, is not an admissible network";
  } else if (ipopt_ok && im.ratio <= opt.feasibility_threshold) {
    sum.status = run.status == Ipopt::Solve_Succeeded ? FrictionStatus::Solved : FrictionStatus::Acceptable;
    msg << "admissible static force network found (" << sum.ipopt_status_name << ", " << run.iterations
        << " iterations from the " << (sum.warm_started ? "warm" : "cold") << " start, max imbalance " << im.ratio
        << " F0, F0 = " << f0 << " N)";
  } else {
    sum.status = FrictionStatus::Failed;
    msg << "Ipopt ended with " << sum.ipopt_status_name;
    if (ipopt_ok) msg << " but the balance residual " << im.ratio << " exceeds " << opt.feasibility_threshold;
    // Every start stopped by the CPU cap says nothing about feasibility, and the diagnosis solves a
    // program of the same size under the same cap (the 6 980-mobile bed: ~9 s per iteration against
    // 120 s): it is not run, and the message says what would help.
    bool all_capped = !sum.attempt_log.empty();
    int capped_iterations = 0;
    for (const auto& at : sum.attempt_log) {
      all_capped = all_capped && at.ipopt_status == ipopt_status_name(Ipopt::Maximum_CpuTime_Exceeded);
      capped_iterations += at.iterations;
    }
    if (all_capped) {
      msg << ": every start (" << sum.attempts << ") reached the CPU cap of " << opt.max_seconds
          << " s per solve, after " << capped_iterations
          << " iterations in all; this bed needs a larger cap (FrictionOptions::max_seconds, --friction-seconds) or "
             "no stage 2 (--friction-stage off); no infeasibility diagnosis was run (it would meet the same cap)";
    } else if (opt.diagnose_infeasibility && nb > 0) {
      s.start = cold_start;
      Ipopt::SmartPtr<FrictionNlp> el = new FrictionNlp(s, FrictionNlp::Mode::ElasticL1);
      el->stop_below = 1e-2 * opt.feasibility_threshold;
      IpoptRun er = run_ipopt(el, opt, false, Purpose::LeastImbalance, "feasibility diagnosis, l1");
      sum.diagnosed = true;
      stopped = er.interrupted;
      if (stopped) {
        sum.status = FrictionStatus::Interrupted;
        msg << "; interrupted (stop requested) during the infeasibility diagnosis";
      } else if (!el->x_out.empty() && (er.status == Ipopt::Solve_Succeeded || el->stopped_feasible)) {
        std::vector<ContactForceResult> ef;
        extract(el->x_out, {}, ef);
        Imbalance eim = imbalance(ef);
        if (eim.ratio > opt.feasibility_threshold) {
          // Infeasible: the least Euclidean imbalance (a distance, the physically meaningful one) is
          // reported from the ℓ2 problem, far from its degenerate feasible case here.
          Ipopt::SmartPtr<FrictionNlp> e2 = new FrictionNlp(s, FrictionNlp::Mode::ElasticL2);
          const IpoptRun r2 = run_ipopt(e2, opt, false, Purpose::LeastImbalance, "least imbalance, l2");
          if (!e2->x_out.empty() && r2.succeeded()) {
            extract(e2->x_out, {}, ef);
            const Imbalance e2im = imbalance(ef);
            if (e2im.ratio > opt.feasibility_threshold) eim = e2im;
            else extract(el->x_out, {}, ef);  // keep the ℓ1 network if the ℓ2 solve is not conclusive
          } else {
            extract(el->x_out, {}, ef);
          }
        }
        sum.least_imbalance_ratio = eim.ratio;
        if (eim.ratio > opt.feasibility_threshold) {
          sum.status = FrictionStatus::Infeasible;
          res.forces = ef;  // the least-imbalance network
          im = eim;
          sum.worst_sphere = eim.worst;
          sum.worst_unbalanced_force = eim.wf;
          sum.worst_unbalanced_torque = eim.wt;
          msg.str("");
          msg << "infeasible: no admissible static force network exists within the Coulomb cones; the least "
                 "possible imbalance is "
              << eim.ratio << " F0 (F0 = " << f0 << " N), worst on sphere " << eim.worst << " (unbalanced force "
              << eim.wf.norm() << " N, torque " << eim.wt.norm() << " N m)";
        } else {
          // A feasible network exists (the ℓ1 one): start the main problem from it, strictly inside
          // the cones — a phase-1 / phase-2 start, which the barrier path from the default start lacks.
          std::vector<Vec3> feasible(nc);
          for (std::size_t c = 0; c < nc; ++c) feasible[c] = ef[c].normal * frame[c][0] + ef[c].tangential;
          s.start = start_from(feasible);
          Ipopt::SmartPtr<FrictionNlp> p2 = new FrictionNlp(s, FrictionNlp::Mode::Forces);
          const IpoptRun r2 = run_ipopt(p2, opt, true, Purpose::Forces, "restart from the l1 feasible network");
          log_attempt("l1 feasible network", r2);
          std::vector<ContactForceResult> f2;
          const bool ok2 = !p2->x_out.empty() && r2.succeeded();
          if (ok2) extract(p2->x_out, p2->lambda_out, f2);
          const Imbalance im2 = ok2 ? imbalance(f2) : Imbalance{};
          if (ok2 && im2.ratio <= opt.feasibility_threshold) {
            sum.first_attempt_status = sum.ipopt_status_name;
            sum.first_attempt_iterations = sum.iterations;
            sum.ipopt_status = static_cast<int>(r2.status);
            sum.ipopt_status_name = ipopt_status_name(r2.status);
            sum.iterations = r2.iterations;
            sum.warm_started = false;
            sum.status = r2.status == Ipopt::Solve_Succeeded ? FrictionStatus::Solved : FrictionStatus::Acceptable;
            res.forces = std::move(f2);
            im = im2;
            msg.str("");
            msg << "admissible static force network found (" << sum.ipopt_status_name << ", " << r2.iterations
                << " iterations from the l1 feasible network after " << sum.first_attempt_status
                << ", max imbalance " << im.ratio << " F0, F0 = " << f0 << " N)";
          } else {
            msg << "; the least-imbalance problem finds an imbalance of only " << eim.ratio
                << " (not certified infeasible: numerical failure; restarting from that network ended with "
                << ipopt_status_name(r2.status) << ")";
          }
        }
      } else {
        msg << "; the infeasibility diagnosis also failed (" << ipopt_status_name(er.status) << ")";
      }
    }
  }
  if (stopped && sum.status == FrictionStatus::Failed) {  // the restart from the ℓ1 network was stopped
    sum.status = FrictionStatus::Interrupted;
    msg << "; interrupted (stop requested)";
  }
  sum.max_force_imbalance = im.force;
  sum.max_torque_imbalance = im.torque;
  sum.max_imbalance_ratio = im.ratio;
  sum.complementary_energy = energy(res.forces);
  (void)e0;
  for (double t : opt.mobilisation_tolerances) {
    std::size_t k = 0;
    for (std::size_t c = 0; c < nc; ++c) k += s.frictional[c] && res.forces[c].mobilisation >= 1.0 - t;
    sum.sliding_by_mobilisation.push_back({t, k});
  }
  for (double t : opt.slip_ratio_thresholds) {
    std::size_t k = 0;
    for (std::size_t c = 0; c < nc; ++c) k += res.forces[c].slip_ratio > t;
    sum.sliding_by_slip_ratio.push_back({t, k});
  }
  for (const auto& f : res.forces) sum.n_sliding += f.sliding;
  sum.message = msg.str();
  sum.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return res;
}

}  // namespace packrelax::friction
