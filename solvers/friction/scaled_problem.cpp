#include "friction/scaled_problem.hpp"

#include <Eigen/Geometry>
#include <Eigen/SVD>

#include <algorithm>
#include <cmath>
#include <utility>

namespace packrelax::friction::detail {

namespace {

// The balance rows' numbering: each balanced sphere's first row (−1 for a fixed sphere) and its
// row count (6 for ForceAndTorque, 3 for ForceOnly), the rows of one sphere consecutive.
struct BalanceRows {
  std::vector<int> first_row_of, row_count_of;
  int n_rows = 0;
};

BalanceRows number_balance_rows(const FrictionProblem& problem) {
  const std::size_t n = problem.centres.size();
  BalanceRows rows;
  rows.first_row_of.assign(n, -1);
  rows.row_count_of.assign(n, 0);
  for (std::size_t i = 0; i < n; ++i) {
    if (problem.balance[i] == BalanceMode::Fixed) continue;
    rows.first_row_of[i] = rows.n_rows;
    rows.row_count_of[i] = problem.balance[i] == BalanceMode::ForceAndTorque ? 6 : 3;
    rows.n_rows += rows.row_count_of[i];
  }
  return rows;
}

// F0: the mean |external force| over the balanced spheres (1 when there is none); counts them.
double mean_external_force(const FrictionProblem& problem, std::size_t& n_balanced) {
  double f0 = 0;
  n_balanced = 0;
  for (std::size_t i = 0; i < problem.centres.size(); ++i)
    if (problem.balance[i] != BalanceMode::Fixed) {
      f0 += problem.external_force[i].norm();
      ++n_balanced;
    }
  return (n_balanced > 0 && f0 > 0) ? f0 / static_cast<double>(n_balanced) : 1.0;
}

// L0: FrictionProblem::length_scale, else 2 × the mean lever arm ≈ d (1 without contacts).
double torque_length_scale(const FrictionProblem& problem) {
  if (problem.length_scale != 0) return problem.length_scale;
  const std::size_t nc = problem.contacts.size();
  double s = 0;
  for (const auto& c : problem.contacts)
    s += (c.point - problem.centres[c.i]).norm() + (c.point - problem.centres[c.j]).norm();
  return nc > 0 && s > 0 ? s / static_cast<double>(nc) : 1.0;
}

// The balance rows' right-hand sides: −F_ext / F0 and −T_ext / (F0 L0).
void scale_balance_rhs(const FrictionProblem& problem, const BalanceRows& rows, double f0, double l0,
                       ScaledProgram& program) {
  program.n_balance_rows = static_cast<std::size_t>(rows.n_rows);
  program.balance_rhs.assign(program.n_balance_rows, 0.0);
  for (std::size_t i = 0; i < problem.centres.size(); ++i) {
    const int first = rows.first_row_of[i];
    if (first < 0) continue;
    for (int a = 0; a < 3; ++a) program.balance_rhs[first + a] = -problem.external_force[i][a] / f0;
    if (rows.row_count_of[i] == 6 && !problem.external_torque.empty())
      for (int a = 0; a < 3; ++a) program.balance_rhs[first + 3 + a] = -problem.external_torque[i][a] / (f0 * l0);
  }
}

// Each contact's frame, J_c's coefficients, its cone row (cone rows follow the balance rows) and
// its columns of the balance rows: the force on i along n, t1, t2 enters i's force rows with +1 and
// j's with −1, and each sphere's torque rows with its lever arm (p − x) / L0.
void add_contact_columns(const FrictionProblem& problem, const BalanceRows& rows, double f0, double l0,
                         ScaledProblem& scaled) {
  const std::size_t nc = problem.contacts.size();
  ScaledProgram& program = scaled.program;
  double kref = 0;  // k̄, the mean normal stiffness
  for (const auto& c : problem.contacts) kref += c.normal_stiffness;
  kref = nc > 0 ? kref / static_cast<double>(nc) : 1.0;
  const double xi0 = std::pow(f0 / kref, 2.0 / 3.0);  // the overlap carrying F0
  scaled.frames.resize(nc);
  program.friction.resize(nc);
  program.normal_coefficient.resize(nc);
  program.tangential_compliance.resize(nc);
  program.frictional.resize(nc);
  program.cone_row_of.assign(nc, -1);
  program.start.resize(nc);
  int cone_row = rows.n_rows;
  for (std::size_t c = 0; c < nc; ++c) {
    const auto& k = problem.contacts[c];
    auto [t1, t2] = tangent_frame(k.normal);
    auto& frame = scaled.frames[c];
    frame = {k.normal, t1, t2};
    const bool frictional = k.friction > 0 && k.tangential_stiffness > 0;
    program.friction[c] = k.friction;
    program.frictional[c] = frictional;
    program.normal_coefficient[c] = std::pow(kref / k.normal_stiffness, 2.0 / 3.0);
    program.tangential_compliance[c] = frictional ? f0 / (k.tangential_stiffness * xi0) : 0.0;
    if (frictional) program.cone_row_of[c] = cone_row++;
    const std::array<std::pair<Index, double>, 2> sides{{{k.i, 1.0}, {k.j, -1.0}}};
    for (auto [sphere, sign] : sides) {
      const int first = rows.first_row_of[sphere];
      if (first < 0) continue;
      const Vec3 lever = (k.point - problem.centres[sphere]) / l0;
      for (int q = 0; q < 3; ++q) {
        if (q > 0 && !frictional) continue;
        const Vec3 e = sign * frame[q];
        const Vec3 t = lever.cross(e);
        for (int a = 0; a < 3; ++a) {
          if (e[a] != 0.0) program.balance_entries.push_back({first + a, static_cast<int>(3 * c + q), e[a]});
          if (rows.row_count_of[sphere] == 6 && t[a] != 0.0)
            program.balance_entries.push_back({first + 3 + a, static_cast<int>(3 * c + q), t[a]});
        }
      }
    }
  }
  program.n_cone_rows = static_cast<std::size_t>(cone_row - rows.n_rows);
}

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
// order), so the rows are rebuilt only when a block is reduced.
// Returns the number of rows dropped and lists the reduced spheres; `rows` follows the new numbering.
std::size_t reduce_dependent_rows(ScaledProgram& program, BalanceRows& rows, double feasibility_threshold,
                                  std::vector<Index>& reduced_spheres) {
  std::vector<int>& row_of = rows.first_row_of;
  std::vector<int>& rows_of = rows.row_count_of;
  const std::size_t n = row_of.size();
  std::size_t dropped = 0;
  std::vector<std::vector<ScaledProgram::Entry>> block(n);
  std::vector<int> owner(program.n_balance_rows, -1);
  for (std::size_t i = 0; i < n; ++i)
    if (row_of[i] >= 0)
      for (int r = 0; r < rows_of[i]; ++r) owner[row_of[i] + r] = static_cast<int>(i);
  for (const auto& e : program.balance_entries) block[owner[e.row]].push_back(e);
  std::vector<ScaledProgram::Entry> entries;
  std::vector<double> rhs;
  entries.reserve(program.balance_entries.size());
  rhs.reserve(program.n_balance_rows);
  int next_row = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (row_of[i] < 0) continue;
    const int base = row_of[i], n_block_rows = rows_of[i];
    std::vector<int> cols;
    for (const auto& e : block[i]) cols.push_back(e.col);
    std::sort(cols.begin(), cols.end());
    cols.erase(std::unique(cols.begin(), cols.end()), cols.end());
    int rank = n_block_rows;
    Eigen::MatrixXd B, U;
    Eigen::VectorXd b(n_block_rows);
    for (int r = 0; r < n_block_rows; ++r) b[r] = program.balance_rhs[base + r];
    if (!cols.empty()) {
      B = Eigen::MatrixXd::Zero(n_block_rows, static_cast<Eigen::Index>(cols.size()));
      for (const auto& e : block[i])
        B(e.row - base, std::lower_bound(cols.begin(), cols.end(), e.col) - cols.begin()) += e.v;
      const Eigen::JacobiSVD<Eigen::MatrixXd> svd(B, Eigen::ComputeFullU);
      const auto& sv = svd.singularValues();
      rank = 0;
      for (Eigen::Index k = 0; k < sv.size(); ++k) rank += sv[k] > 1e-10 * sv[0];
      U = svd.matrixU();
    }
    const bool reduce = !cols.empty() && rank > 0 && rank < n_block_rows &&
                        (U.rightCols(n_block_rows - rank).transpose() * b).norm() <= 1e-2 * feasibility_threshold;
    if (reduce) {
      const Eigen::MatrixXd R = U.leftCols(rank).transpose() * B;  // rank × cols
      const Eigen::VectorXd rb = U.leftCols(rank).transpose() * b;
      for (int r = 0; r < rank; ++r) {
        for (std::size_t k = 0; k < cols.size(); ++k)
          if (R(r, static_cast<Eigen::Index>(k)) != 0.0)
            entries.push_back({next_row + r, cols[k], R(r, static_cast<Eigen::Index>(k))});
        rhs.push_back(rb[r]);
      }
      dropped += static_cast<std::size_t>(n_block_rows - rank);
      reduced_spheres.push_back(static_cast<Index>(i));
      rows_of[i] = rank;
    } else {
      for (auto e : block[i]) {
        e.row = next_row + (e.row - base);
        entries.push_back(e);
      }
      for (int r = 0; r < n_block_rows; ++r) rhs.push_back(program.balance_rhs[base + r]);
    }
    row_of[i] = next_row;
    next_row += rows_of[i];
  }
  if (!reduced_spheres.empty()) {  // else keep the entries in their order: MUMPS's path depends on it
    const int shift = next_row - static_cast<int>(program.n_balance_rows);
    for (auto& r : program.cone_row_of)
      if (r >= 0) r += shift;
    program.balance_entries = std::move(entries);
    program.balance_rhs = std::move(rhs);
    program.n_balance_rows = static_cast<std::size_t>(next_row);
  }
  rows.n_rows = next_row;
  return dropped;
}

}  // namespace

ScaledProblem scale_problem(const FrictionProblem& problem, const FrictionOptions& options, FrictionSummary& summary) {
  ScaledProblem scaled;
  scaled.force_scale = mean_external_force(problem, scaled.n_balanced_spheres);
  scaled.length_scale = torque_length_scale(problem);
  ScaledProgram& program = scaled.program;
  program.n_contacts = problem.contacts.size();
  program.normal_smoothing = options.normal_smoothing;
  program.cone_curvature = options.cone_curvature;
  program.cone_smoothing = options.cone_smoothing;
  BalanceRows rows = number_balance_rows(problem);
  scale_balance_rhs(problem, rows, scaled.force_scale, scaled.length_scale, program);
  add_contact_columns(problem, rows, scaled.force_scale, scaled.length_scale, scaled);
  summary.dependent_rows = reduce_dependent_rows(program, rows, options.feasibility_threshold, summary.reduced_spheres);
  summary.n_balanced_spheres = scaled.n_balanced_spheres;
  summary.force_scale = scaled.force_scale;
  summary.length_scale = scaled.length_scale;
  summary.n_rows = program.n_balance_rows + program.n_cone_rows;
  summary.n_variables = 3 * program.n_contacts;
  return scaled;
}

std::vector<Vec3> start_inside_cones(const ScaledProblem& scaled, const std::vector<Vec3>& forces) {
  const ScaledProgram& program = scaled.program;
  std::vector<Vec3> x(program.n_contacts);
  for (std::size_t c = 0; c < program.n_contacts; ++c) {
    const auto& frame = scaled.frames[c];
    const double mu = program.friction[c], delta = program.cone_smoothing;
    const Vec3 F = forces[c] / scaled.force_scale;
    const double fn = std::max(F.dot(frame[0]), std::max(1e-6, 10 * delta / std::max(mu, 1e-3)));
    double ft1 = program.frictional[c] ? F.dot(frame[1]) : 0.0;
    double ft2 = program.frictional[c] ? F.dot(frame[2]) : 0.0;
    // strictly inside the rounded cone μ² f_n² ≥ |f_t|² + δ² (contact_terms.hpp)
    const double cap = 0.999 * std::sqrt(std::max(mu * mu * fn * fn - delta * delta, 0.0));
    const double ft = std::hypot(ft1, ft2);
    if (ft > cap && ft > 0) {
      ft1 *= cap / ft;
      ft2 *= cap / ft;
    }
    x[c] = Vec3(fn, ft1, ft2);
  }
  return x;
}

std::vector<Vec3> cold_start(const ScaledProblem& scaled) {
  return std::vector<Vec3>(scaled.program.n_contacts, Vec3(0.5, 0.0, 0.0));
}

std::vector<ContactForceResult> physical_forces(const ScaledProblem& scaled, const FrictionOptions& options,
                                                const std::vector<double>& x, const std::vector<double>& lambda) {
  const ScaledProgram& program = scaled.program;
  const double f0 = scaled.force_scale;
  std::vector<ContactForceResult> out(program.n_contacts);
  for (std::size_t c = 0; c < program.n_contacts; ++c) {
    auto& r = out[c];
    const auto& frame = scaled.frames[c];
    const bool frictional = program.frictional[c];
    r.normal = std::max(0.0, x[3 * c]) * f0;
    r.t1 = frictional ? x[3 * c + 1] * f0 : 0.0;
    r.t2 = frictional ? x[3 * c + 2] * f0 : 0.0;
    r.tangential = r.t1 * frame[1] + r.t2 * frame[2];
    const double cap = program.friction[c] * r.normal;
    r.mobilisation = cap > 0 ? std::hypot(r.t1, r.t2) / cap : 0.0;
    if (program.cone_row_of[c] >= 0 && !lambda.empty()) {
      r.cone_multiplier = std::abs(lambda[program.cone_row_of[c]]);
      // Stationarity in f_t: b f_t + λ ∂g/∂f_t = (b + |λ|/|F|) f_t = 0 → the plastic part of the
      // tangential displacement is |λ|/|F| f_t against the elastic b f_t.
      const double fr = force_norm(&x[3 * c]);
      r.slip_ratio = fr > 0 ? r.cone_multiplier / (fr * program.tangential_compliance[c]) : 0.0;
    }
    r.sliding = frictional && r.mobilisation >= 1.0 - options.mobilisation_tolerance &&
                r.slip_ratio > options.slip_ratio_threshold;
  }
  return out;
}

}  // namespace packrelax::friction::detail
