#include "friction/history_step.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <mutex>
#include <string>

#include <Eigen/Geometry>
#include <IpIpoptApplication.hpp>
#include <IpSolveStatistics.hpp>
#include <IpTNLP.hpp>

#include "contact/static_law.hpp"
#include "friction/contact_terms.hpp"
#include "friction/friction.hpp"
#include "friction/friction_nlp.hpp"
#include "friction/step_program.hpp"
#include "model/types.hpp"

namespace packrelax::friction {

const char* to_string(HistoryStepStatus s) {
  switch (s) {
    case HistoryStepStatus::Solved: return "solved";
    case HistoryStepStatus::Acceptable: return "acceptable";
    case HistoryStepStatus::Failed: return "failed";
  }
  return "?";
}

const char* to_string(HistoryStepMethod m) {
  switch (m) {
    case HistoryStepMethod::DualNewton: return "dual_newton";
    case HistoryStepMethod::Ipopt: return "ipopt";
  }
  return "?";
}

void HistoryStepProblem::validate() const {
  const std::size_t n = balanced.size();
  if (external_force.size() != n) throw InputError("history step: external_force must have one entry per sphere");
  if (!(std::isfinite(force_scale) && force_scale > 0)) throw InputError("history step: force_scale must be > 0");
  if (!(std::isfinite(torque_length) && torque_length > 0)) throw InputError("history step: torque_length must be > 0");
  if (max_displacement.size() != n) throw InputError("history step: max_displacement must have one entry per sphere");
  for (std::size_t s = 0; s < n; ++s)
    if (balanced[s] && !(std::isfinite(max_displacement[s]) && max_displacement[s] > 0))
      throw InputError("history step: max_displacement of a balanced sphere must be > 0");
  for (std::size_t c = 0; c < contacts.size(); ++c) {
    const HistoryStepContact& k = contacts[c];
    const std::string at = "history step: contact " + std::to_string(c) + ": ";
    if (k.i < 0 || k.j < 0 || static_cast<std::size_t>(k.i) >= n || static_cast<std::size_t>(k.j) >= n || k.i == k.j) throw InputError(at + "sphere index out of range or i == j");
    if (!balanced[k.i] && !balanced[k.j]) throw InputError(at + "neither sphere is balanced");
    if (!(std::abs(k.normal.norm() - 1.0) < 1e-9)) throw InputError(at + "normal is not a unit vector");
    if (!(k.distance > 0 && k.lever_i > 0 && k.lever_j > 0)) throw InputError(at + "distance and lever arms must be > 0");
    if (!(k.normal_force > 0 && k.normal_stiffness > 0)) throw InputError(at + "normal force and stiffness must be > 0");
    if (!(std::isfinite(k.friction) && k.friction > 0)) throw InputError(at + "friction must be > 0");
    if (!(k.tangential_force.allFinite() && k.target_force.allFinite())) throw InputError(at + "forces must be finite");
  }
}

void HistoryStepOptions::validate() const {
  if (!(std::isfinite(displacement_weight) && displacement_weight > 0))
    throw InputError("history step: displacement_weight must be > 0");
  if (!(std::isfinite(imbalance_penalty) && imbalance_penalty > 0))
    throw InputError("history step: imbalance_penalty must be > 0");
  if (!(std::isfinite(cone_smoothing) && cone_smoothing > 0)) throw InputError("history step: cone_smoothing must be > 0");
  if (!(constraint_tolerance > 0 && tolerance > 0)) throw InputError("history step: tolerances must be > 0");
  if (max_iterations < 1) throw InputError("history step: max_iterations must be >= 1");
  if (method != HistoryStepMethod::DualNewton && method != HistoryStepMethod::Ipopt)
    throw InputError("history step: unknown method");
  if (!(dual_relative_tolerance > 0 && dual_relative_tolerance < 1 && dual_absolute_tolerance > 0 &&
        dual_acceptable_fraction > 0 && dual_acceptable_fraction < 1))
    throw InputError("history step: the dual tolerances must be > 0 and the relative ones < 1");
  if (!(dual_divergence > 1)) throw InputError("history step: dual_divergence must be > 1");
  if (!(std::isfinite(max_seconds) && max_seconds >= 0)) throw InputError("history step: max_seconds must be >= 0");
}

namespace {

using detail::Entry;
using detail::StepProgram;

class StepNlp : public Ipopt::TNLP {
 public:
  explicit StepNlp(const StepProgram& p) : p_(p) {}
  std::vector<double> x_out;
  Ipopt::SolverReturn solver_return = Ipopt::INTERNAL_ERROR;

  bool get_nlp_info(Ipopt::Index& n, Ipopt::Index& m, Ipopt::Index& nnz_jac, Ipopt::Index& nnz_h,
                    IndexStyleEnum& style) override {
    n = p_.n_var();
    m = p_.n_con();
    nnz_jac = static_cast<Ipopt::Index>(p_.linear.size() + 3 * p_.nc);
    nnz_h = static_cast<Ipopt::Index>(6 * p_.nc + 3 * p_.nb);
    style = C_STYLE;
    return true;
  }
  bool get_bounds_info(Ipopt::Index n, Ipopt::Number* xl, Ipopt::Number* xu, Ipopt::Index m, Ipopt::Number* gl,
                       Ipopt::Number* gu) override {
    std::fill(xl, xl + n, -2e19);
    std::fill(xu, xu + n, 2e19);
    for (std::size_t b = 0; b < p_.nb; ++b)
      for (int k = 0; k < 3; ++k) {
        xl[p_.u_col(static_cast<int>(b)) + k] = -p_.trust[b];
        xu[p_.u_col(static_cast<int>(b)) + k] = p_.trust[b];
      }
    std::fill(xl + p_.u_end(), xl + n, 0.0);
    const int nl = p_.n_linear();
    for (int r = 0; r < nl; ++r) gl[r] = gu[r] = p_.rhs[r];
    std::fill(gl + nl, gl + m, 0.0);
    std::fill(gu + nl, gu + m, 2e19);
    return true;
  }
  bool get_starting_point(Ipopt::Index n, bool, Ipopt::Number* x, bool, Ipopt::Number*, Ipopt::Number*, Ipopt::Index,
                          bool, Ipopt::Number*) override {
    const std::vector<double> x0 = p_.start_point();
    std::copy(x0.begin(), x0.begin() + n, x);
    // The slacks take up the imbalance of the start.
    const std::vector<double> g = p_.linear_rows(x0.data());
    for (int r = 0; r < static_cast<int>(6 * p_.nb); ++r) {
      const double d = p_.rhs[r] - g[r];
      x[p_.slack_col(r)] = std::max(d, 0.0);
      x[p_.slack_col(r) + 1] = std::max(-d, 0.0);
    }
    return true;
  }
  bool eval_f(Ipopt::Index n, const Ipopt::Number* x, bool, Ipopt::Number& f) override {
    f = 0;
    for (std::size_t c = 0; c < p_.nc; ++c) f += 0.5 * (force(x, c) - p_.target[c]).squaredNorm();
    for (int k = static_cast<int>(3 * p_.nc); k < p_.u_end(); ++k) f += 0.5 * p_.w * x[k] * x[k];
    for (int k = p_.u_end(); k < n; ++k) f += p_.penalty * x[k];
    return true;
  }
  bool eval_grad_f(Ipopt::Index n, const Ipopt::Number* x, bool, Ipopt::Number* g) override {
    for (std::size_t c = 0; c < p_.nc; ++c)
      for (int k = 0; k < 3; ++k) g[3 * c + k] = x[3 * c + k] - p_.target[c][k];
    for (int k = static_cast<int>(3 * p_.nc); k < p_.u_end(); ++k) g[k] = p_.w * x[k];
    for (int k = p_.u_end(); k < n; ++k) g[k] = p_.penalty;
    return true;
  }
  bool eval_g(Ipopt::Index, const Ipopt::Number* x, bool, Ipopt::Index m, Ipopt::Number* g) override {
    const std::vector<double> lin = p_.linear_rows(x);
    std::copy(lin.begin(), lin.end(), g);
    std::fill(g + lin.size(), g + m, 0.0);
    for (std::size_t c = 0; c < p_.nc; ++c) g[p_.cone_row(c)] = coulomb_cone(p_.mu[c], p_.delta, force(x, c)).value;
    return true;
  }
  bool eval_jac_g(Ipopt::Index, const Ipopt::Number* x, bool, Ipopt::Index, Ipopt::Index, Ipopt::Index* r,
                  Ipopt::Index* col, Ipopt::Number* v) override {
    std::size_t k = 0;
    for (const Entry& e : p_.linear) {
      if (v) v[k] = e.v;
      else r[k] = e.row, col[k] = e.col;
      ++k;
    }
    for (std::size_t c = 0; c < p_.nc; ++c) {
      const Vec3 grad = x && v ? coulomb_cone(p_.mu[c], p_.delta, force(x, c)).gradient : Vec3::Zero();
      for (int m = 0; m < 3; ++m, ++k) {
        if (v) v[k] = grad[m];
        else r[k] = p_.cone_row(c), col[k] = static_cast<int>(3 * c + m);
      }
    }
    return true;
  }
  bool eval_h(Ipopt::Index, const Ipopt::Number* x, bool, Ipopt::Number sigma, Ipopt::Index, const Ipopt::Number* lambda,
              bool, Ipopt::Index, Ipopt::Index* r, Ipopt::Index* col, Ipopt::Number* v) override {
    std::size_t k = 0;
    for (std::size_t c = 0; c < p_.nc; ++c) {
      Mat3 Hc = Mat3::Zero();
      if (v) {
        Hc = sigma * Mat3::Identity() + cone_hessian_weight(lambda[p_.cone_row(c)], ConeCurvature::Convex) *
                                            coulomb_cone(p_.mu[c], p_.delta, force(x, c)).hessian;
      }
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b <= a; ++b, ++k) {
          if (v) v[k] = Hc(a, b);
          else r[k] = static_cast<int>(3 * c + a), col[k] = static_cast<int>(3 * c + b);
        }
    }
    for (int m = static_cast<int>(3 * p_.nc); m < p_.u_end(); ++m, ++k) {
      if (v) v[k] = sigma * p_.w;
      else r[k] = col[k] = m;
    }
    return true;
  }
  void finalize_solution(Ipopt::SolverReturn status, Ipopt::Index n, const Ipopt::Number* x, const Ipopt::Number*,
                         const Ipopt::Number*, Ipopt::Index, const Ipopt::Number*, const Ipopt::Number*, Ipopt::Number,
                         const Ipopt::IpoptData*, Ipopt::IpoptCalculatedQuantities*) override {
    solver_return = status;
    x_out.assign(x, x + n);
  }

 private:
  static Vec3 force(const Ipopt::Number* x, std::size_t c) { return Vec3(x[3 * c], x[3 * c + 1], x[3 * c + 2]); }
  const StepProgram& p_;
};

void set_step_options(Ipopt::OptionsList& opts, const HistoryStepOptions& o) {
  opts.SetIntegerValue("print_level", o.print_level);
  opts.SetStringValue("sb", "yes");
  opts.SetNumericValue("tol", o.tolerance);
  opts.SetNumericValue("constr_viol_tol", o.constraint_tolerance);
  opts.SetNumericValue("acceptable_tol", std::max(1e3 * o.tolerance, 1e-8));
  opts.SetNumericValue("acceptable_constr_viol_tol", 10 * o.constraint_tolerance);
  opts.SetIntegerValue("max_iter", o.max_iterations);
  if (o.max_seconds > 0) opts.SetNumericValue("max_cpu_time", o.max_seconds);
  opts.SetStringValue("hessian_approximation", "exact");
  opts.SetStringValue("jac_c_constant", "no");
  opts.SetStringValue("nlp_scaling_method", "none");  // scaled by construction
  opts.SetStringValue("mu_strategy", "adaptive");
  opts.SetIntegerValue("mumps_pivot_order", static_cast<int>(KktOrdering::Scotch));
  opts.SetNumericValue("bound_relax_factor", 0.0);
}

}  // namespace

HistoryStepModel evaluate_history_step_model(const HistoryStepProblem& problem, const std::vector<double>& normal_force,
                                             const std::vector<Vec3>& tangential_force,
                                             const std::vector<Vec3>& displacement) {
  problem.validate();
  const std::size_t n = problem.balanced.size(), nc = problem.contacts.size();
  if (normal_force.size() != nc || tangential_force.size() != nc || displacement.size() != n)
    throw InputError("history step model: one force per contact and one displacement per sphere are needed");
  const StepProgram p(problem, HistoryStepOptions{});
  std::vector<double> x(static_cast<std::size_t>(p.n_var()), 0.0);
  for (std::size_t c = 0; c < nc; ++c) {
    x[3 * c] = normal_force[c] / p.S;
    x[3 * c + 1] = tangential_force[c].dot(p.t1[c]) / p.S;
    x[3 * c + 2] = tangential_force[c].dot(p.t2[c]) / p.S;
  }
  for (std::size_t s = 0; s < n; ++s)
    if (const int b = p.block_of[s]; b >= 0)
      for (int k = 0; k < 3; ++k) x[p.u_col(b) + k] = displacement[s][k] / p.h;
  const std::vector<double> g = p.linear_rows(x.data());
  HistoryStepModel m;
  m.force.assign(n, Vec3::Zero());
  m.torque.assign(n, Vec3::Zero());
  for (std::size_t s = 0; s < n; ++s)
    if (const int b = p.block_of[s]; b >= 0)
      for (int k = 0; k < 3; ++k) {
        m.force[s][k] = (g[6 * b + k] - p.rhs[6 * b + k]) * p.S;
        m.torque[s][k] = g[6 * b + 3 + k] * p.S * p.L;
      }
  for (std::size_t c = 0; c < nc; ++c) m.hertz_residual.push_back((g[6 * p.nb + c] - p.rhs[6 * p.nb + c]) * p.S);
  return m;
}

HistoryStepResult solve_history_step(const HistoryStepProblem& problem, const HistoryStepOptions& options) {
  problem.validate();
  options.validate();
  const StepProgram program(problem, options);
  HistoryStepResult res;
  res.displacement.assign(problem.balanced.size(), Vec3::Zero());
  if (program.nc == 0) {
    res.status = HistoryStepStatus::Solved;
    return res;
  }
  if (options.method == HistoryStepMethod::DualNewton) return detail::solve_history_step_dual(program, options);
  // Ipopt stops with each cone's slack times its multiplier below ~tol: a force on its cone stays
  // inside it by ~tol / λ_c, and the multipliers are of the size of the force changes, i.e. of the
  // imbalance r0 the step removes. Scaled by 1/r0, the objective makes them O(1), so that the
  // offset (and the displacements that compensate it, whose second-order error the next step
  // sees) does not grow as the imbalance shrinks.
  const double r0 = std::max(program.initial_violation(), 1e-14);
  std::lock_guard<std::mutex> lock(ipopt_mutex());
  Ipopt::SmartPtr<StepNlp> nlp = new StepNlp(program);
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app = IpoptApplicationFactory();
  set_step_options(*app->Options(), options);
  app->Options()->SetNumericValue("obj_scaling_factor", 1.0 / r0);
  if (app->Initialize("") != Ipopt::Solve_Succeeded) {  // "": never read a stray ./ipopt.opt
    res.solver_status = "Invalid_Option";
    return res;
  }
  detail::prepare_scotch_ordering();
  const auto t0 = std::chrono::steady_clock::now();
  const Ipopt::ApplicationReturnStatus st = app->OptimizeTNLP(Ipopt::SmartPtr<Ipopt::TNLP>(GetRawPtr(nlp)));
  res.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (Ipopt::IsValid(app->Statistics())) res.iterations = app->Statistics()->IterationCount();
  res.solver_status = detail::ipopt_status_name(st);
  res.status = st == Ipopt::Solve_Succeeded           ? HistoryStepStatus::Solved
               : st == Ipopt::Solved_To_Acceptable_Level ? HistoryStepStatus::Acceptable
                                                          : HistoryStepStatus::Failed;
  if (!res.ok() || nlp->x_out.size() != static_cast<std::size_t>(program.n_var())) {
    res.status = HistoryStepStatus::Failed;
    return res;
  }
  const std::vector<double>& x = nlp->x_out;
  for (std::size_t s = 0; s < problem.balanced.size(); ++s)
    if (const int b = program.block_of[s]; b >= 0)
      res.displacement[s] = program.h * Vec3(x[program.u_col(b)], x[program.u_col(b) + 1], x[program.u_col(b) + 2]);
  for (std::size_t c = 0; c < program.nc; ++c) {
    res.normal_force.push_back(program.S * x[3 * c]);
    res.tangential_force.push_back(program.S * (x[3 * c + 1] * program.t1[c] + x[3 * c + 2] * program.t2[c]));
  }
  return res;
}

}  // namespace packrelax::friction
