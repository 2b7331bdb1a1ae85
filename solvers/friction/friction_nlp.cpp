#include "friction/friction_nlp.hpp"

#include <IpIpoptApplication.hpp>
#include <IpSolveStatistics.hpp>

#include <algorithm>
#include <cstdlib>
#include <dlfcn.h>
#include <mutex>
#include <ostream>
#include <sstream>

#include "model/heap_retention.hpp"

namespace packrelax::friction::detail {

const char* ipopt_status_name(Ipopt::ApplicationReturnStatus s) {
  using namespace Ipopt;
  switch (s) {
    case Solve_Succeeded: return "Solve_Succeeded";
    case Solved_To_Acceptable_Level: return "Solved_To_Acceptable_Level";
    case Infeasible_Problem_Detected: return "Infeasible_Problem_Detected";
    case Search_Direction_Becomes_Too_Small: return "Search_Direction_Becomes_Too_Small";
    case Diverging_Iterates: return "Diverging_Iterates";
    case User_Requested_Stop: return "User_Requested_Stop";
    case Feasible_Point_Found: return "Feasible_Point_Found";
    case Maximum_Iterations_Exceeded: return "Maximum_Iterations_Exceeded";
    case Restoration_Failed: return "Restoration_Failed";
    case Error_In_Step_Computation: return "Error_In_Step_Computation";
    case Maximum_CpuTime_Exceeded: return "Maximum_CpuTime_Exceeded";
    case Not_Enough_Degrees_Of_Freedom: return "Not_Enough_Degrees_Of_Freedom";
    case Invalid_Problem_Definition: return "Invalid_Problem_Definition";
    case Invalid_Option: return "Invalid_Option";
    case Invalid_Number_Detected: return "Invalid_Number_Detected";
    case Unrecoverable_Exception: return "Unrecoverable_Exception";
    case NonIpopt_Exception_Thrown: return "NonIpopt_Exception_Thrown";
    case Insufficient_Memory: return "Insufficient_Memory";
    case Internal_Error: return "Internal_Error";
  }
  return "unknown";
}

// ---- FrictionNlp ----------------------------------------------------------------------------------

FrictionNlp::FrictionNlp(const ScaledProgram& program, Mode mode)
    : program_(program), elastic_(mode != Mode::Forces), l1_(mode == Mode::ElasticL1), slacks_per_row_(l1_ ? 2 : 1) {}

int FrictionNlp::n_var() const {
  return static_cast<int>(3 * program_.n_contacts + (elastic_ ? slacks_per_row_ * program_.n_balance_rows : 0));
}
int FrictionNlp::n_con() const { return static_cast<int>(program_.n_balance_rows + program_.n_cone_rows); }

bool FrictionNlp::get_nlp_info(Ipopt::Index& n, Ipopt::Index& m, Ipopt::Index& nnz_jac, Ipopt::Index& nnz_h,
                               IndexStyleEnum& style) {
  const ScaledProgram& p = program_;
  n = n_var();
  m = n_con();
  nnz_jac = static_cast<int>(p.balance_entries.size() + 3 * p.n_cone_rows +
                             (elastic_ ? slacks_per_row_ * p.n_balance_rows : 0));
  // lower triangle of a 3×3 block per contact, then the ℓ2 slacks' diagonal
  nnz_h = static_cast<int>(6 * p.n_contacts + (elastic_ && !l1_ ? p.n_balance_rows : 0));
  style = C_STYLE;
  return true;
}

bool FrictionNlp::get_bounds_info(Ipopt::Index n, Ipopt::Number* xl, Ipopt::Number* xu, Ipopt::Index m,
                                  Ipopt::Number* gl, Ipopt::Number* gu) {
  const ScaledProgram& p = program_;
  constexpr double inf = 1e20;
  for (std::size_t c = 0; c < p.n_contacts; ++c) {
    xl[3 * c] = 0.0;
    xu[3 * c] = inf;
    for (int k = 1; k < 3; ++k) {
      xl[3 * c + k] = p.frictional[c] ? -inf : 0.0;
      xu[3 * c + k] = p.frictional[c] ? inf : 0.0;
    }
  }
  for (int k = 3 * static_cast<int>(p.n_contacts); k < n; ++k) {
    xl[k] = l1_ ? 0.0 : -inf;
    xu[k] = inf;
  }
  for (std::size_t r = 0; r < p.n_balance_rows; ++r) gl[r] = gu[r] = p.balance_rhs[r];
  for (std::size_t r = p.n_balance_rows; r < static_cast<std::size_t>(m); ++r) {
    gl[r] = 0.0;
    gu[r] = inf;
  }
  return true;
}

bool FrictionNlp::get_starting_point(Ipopt::Index n, bool init_x, Ipopt::Number* x, bool, Ipopt::Number*,
                                     Ipopt::Number*, Ipopt::Index, bool, Ipopt::Number*) {
  for (std::size_t c = 0; c < program_.n_contacts; ++c)
    for (int k = 0; k < 3; ++k) x[3 * c + k] = program_.start[c][k];
  for (int k = 3 * static_cast<int>(program_.n_contacts); k < n; ++k) x[k] = 0.0;
  return init_x;
}

bool FrictionNlp::eval_f(Ipopt::Index n, const Ipopt::Number* x, bool, Ipopt::Number& f) {
  const ScaledProgram& p = program_;
  double e = 0;
  for (std::size_t c = 0; c < p.n_contacts; ++c)
    e += complementary_energy(p.normal_coefficient[c], p.tangential_compliance[c], p.normal_smoothing, force_at(x, c)).value;
  if (elastic_) {
    double r = 0;
    for (std::size_t k = 3 * p.n_contacts; k < static_cast<std::size_t>(n); ++k) r += l1_ ? x[k] : 0.5 * x[k] * x[k];
    e = r + energy_weight() * e;
  }
  f = e;
  return true;
}

bool FrictionNlp::eval_grad_f(Ipopt::Index n, const Ipopt::Number* x, bool, Ipopt::Number* g) {
  const ScaledProgram& p = program_;
  const double w = elastic_ ? energy_weight() : 1.0;
  for (std::size_t c = 0; c < p.n_contacts; ++c) {
    const Vec3 gc =
        w * complementary_energy(p.normal_coefficient[c], p.tangential_compliance[c], p.normal_smoothing, force_at(x, c))
                .gradient;
    for (int k = 0; k < 3; ++k) g[3 * c + k] = gc[k];
  }
  for (std::size_t k = 3 * p.n_contacts; k < static_cast<std::size_t>(n); ++k) g[k] = l1_ ? 1.0 : x[k];
  return true;
}

bool FrictionNlp::eval_g(Ipopt::Index n, const Ipopt::Number* x, bool, Ipopt::Index m, Ipopt::Number* g) {
  const ScaledProgram& p = program_;
  std::fill(g, g + m, 0.0);
  for (const auto& e : p.balance_entries) g[e.row] += e.v * x[e.col];
  if (elastic_)
    for (std::size_t r = 0; r < p.n_balance_rows; ++r)
      g[r] += l1_ ? x[3 * p.n_contacts + 2 * r] - x[3 * p.n_contacts + 2 * r + 1] : x[3 * p.n_contacts + r];
  for (std::size_t c = 0; c < p.n_contacts; ++c) {
    if (p.cone_row_of[c] < 0) continue;
    g[p.cone_row_of[c]] = coulomb_cone(p.friction[c], p.cone_smoothing, force_at(x, c)).value;
  }
  return true;
}

bool FrictionNlp::eval_jac_g(Ipopt::Index, const Ipopt::Number* x, bool, Ipopt::Index, Ipopt::Index, Ipopt::Index* r,
                             Ipopt::Index* col, Ipopt::Number* v) {
  const ScaledProgram& p = program_;
  std::size_t k = 0;
  if (v == nullptr) {
    for (const auto& e : p.balance_entries) {
      r[k] = e.row;
      col[k] = e.col;
      ++k;
    }
    if (elastic_)
      for (std::size_t q = 0; q < p.n_balance_rows; ++q)
        for (int pn = 0; pn < slacks_per_row_; ++pn) {
          r[k] = static_cast<int>(q);
          col[k] = static_cast<int>(3 * p.n_contacts + slacks_per_row_ * q + pn);
          ++k;
        }
    for (std::size_t c = 0; c < p.n_contacts; ++c) {
      if (p.cone_row_of[c] < 0) continue;
      for (int q = 0; q < 3; ++q) {
        r[k] = p.cone_row_of[c];
        col[k] = static_cast<int>(3 * c + q);
        ++k;
      }
    }
    return true;
  }
  for (const auto& e : p.balance_entries) v[k++] = e.v;
  if (elastic_)
    for (std::size_t q = 0; q < p.n_balance_rows; ++q) {
      v[k++] = 1.0;
      if (l1_) v[k++] = -1.0;
    }
  for (std::size_t c = 0; c < p.n_contacts; ++c) {
    if (p.cone_row_of[c] < 0) continue;
    const Vec3 gc = coulomb_cone(p.friction[c], p.cone_smoothing, force_at(x, c)).gradient;
    for (int q = 0; q < 3; ++q) v[k++] = gc[q];
  }
  return true;
}

bool FrictionNlp::eval_h(Ipopt::Index, const Ipopt::Number* x, bool, Ipopt::Number sigma, Ipopt::Index,
                         const Ipopt::Number* lambda, bool, Ipopt::Index, Ipopt::Index* r, Ipopt::Index* col,
                         Ipopt::Number* v) {
  const ScaledProgram& p = program_;
  // Per contact the lower triangle (n,n) (t1,n) (t1,t1) (t2,n) (t2,t1) (t2,t2).
  if (v == nullptr) {
    int k = 0;
    for (int c = 0; c < static_cast<int>(p.n_contacts); ++c)
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b <= a; ++b) {
          r[k] = 3 * c + a;
          col[k] = 3 * c + b;
          ++k;
        }
    if (elastic_ && !l1_)
      for (int q = 0; q < static_cast<int>(p.n_balance_rows); ++q, ++k)
        r[k] = col[k] = 3 * static_cast<int>(p.n_contacts) + q;
    return true;
  }
  const double w = elastic_ ? energy_weight() : 1.0;
  if (elastic_ && !l1_)
    for (std::size_t q = 0; q < p.n_balance_rows; ++q) v[6 * p.n_contacts + q] = sigma;
  bool positive_multiplier = false;
  for (std::size_t c = 0; c < p.n_contacts; ++c) {
    const Vec3 f = force_at(x, c);
    Mat3 hc = sigma * w *
              complementary_energy(p.normal_coefficient[c], p.tangential_compliance[c], p.normal_smoothing, f).hessian;
    if (p.cone_row_of[c] >= 0) {
      const double lam = lambda[p.cone_row_of[c]];
      positive_multiplier = positive_multiplier || lam > 0;
      hc += cone_hessian_weight(lam, p.cone_curvature) * coulomb_cone(p.friction[c], p.cone_smoothing, f).hessian;
    }
    // The lower triangle (n,n) (t1,n) (t1,t1) (t2,n) (t2,t1) (t2,t2), in the structure's order.
    double* h = v + 6 * c;
    h[0] = hc(0, 0);
    h[1] = hc(1, 0);
    h[2] = hc(1, 1);
    h[3] = hc(2, 0);
    h[4] = hc(2, 1);
    h[5] = hc(2, 2);
  }
  hessian_evaluations += 1;
  positive_multiplier_hessians += positive_multiplier;
  return true;
}

bool FrictionNlp::intermediate_callback(Ipopt::AlgorithmMode mode, Ipopt::Index iter, Ipopt::Number obj_value,
                                        Ipopt::Number inf_pr, Ipopt::Number inf_du, Ipopt::Number mu, Ipopt::Number,
                                        Ipopt::Number, Ipopt::Number, Ipopt::Number, Ipopt::Index,
                                        const Ipopt::IpoptData*, Ipopt::IpoptCalculatedQuantities*) {
  if (progress.os) report(mode, iter, inf_pr, inf_du, mu);
  if (stop_requested && stop_requested()) {
    interrupted = true;
    return false;
  }
  if (l1_ && stop_below > 0 && mode == Ipopt::RegularMode && obj_value <= stop_below && inf_pr <= stop_below) {
    stopped_feasible = true;
    return false;
  }
  return true;
}

void FrictionNlp::finalize_solution(Ipopt::SolverReturn status, Ipopt::Index n, const Ipopt::Number* x,
                                    const Ipopt::Number*, const Ipopt::Number*, Ipopt::Index m, const Ipopt::Number*,
                                    const Ipopt::Number* lambda, Ipopt::Number obj, const Ipopt::IpoptData*,
                                    Ipopt::IpoptCalculatedQuantities*) {
  solver_return = status;
  x_out.assign(x, x + n);
  lambda_out.assign(lambda, lambda + m);
  objective = obj;
}

// An interior-point solve has no reliable iteration count ahead, so the remaining time is given as
// the bound that does hold: the CPU cap left, or the iterations left at the current rate.
void FrictionNlp::report(Ipopt::AlgorithmMode mode, int iter, double inf_pr, double inf_du, double mu) {
  const auto now = std::chrono::steady_clock::now();
  if (iter == 0) return;
  if (progress.every_iterations > 0 ? iter % progress.every_iterations != 0
                                    : std::chrono::duration<double>(now - progress.last).count() < progress.every)
    return;
  progress.last = now;
  const double wall = std::chrono::duration<double>(now - progress.t0).count();
  const double cpu = static_cast<double>(std::clock() - progress.c0) / CLOCKS_PER_SEC;
  const double rate = wall / iter;
  double left = rate * std::max(0, progress.max_iter - iter);
  if (progress.cpu_cap > 0) left = std::min(left, std::max(0.0, progress.cpu_cap - cpu));
  std::ostringstream line;
  line.precision(3);
  line << "stage 2 (Ipopt, " << progress.label << (mode == Ipopt::RestorationPhaseMode ? ", restoration" : "")
       << "): iteration " << iter << ", primal infeasibility " << inf_pr << ", dual infeasibility " << inf_du
       << ", barrier mu " << mu << "; " << wall << " s, " << rate << " s/iteration; at most " << left << " s left";
  if (progress.cpu_cap > 0) line << " (CPU cap " << progress.cpu_cap << " s)";
  line << "\n";
  *progress.os << line.str() << std::flush;
}

// ---- one Ipopt solve --------------------------------------------------------------------------------

namespace {

// SCOTCH (MUMPS's nested dissection) orders on several threads and draws on one pseudo-random
// generator per process, so without care its orderings, and with them Ipopt's iterates, differ from
// one solve to the next; both causes must be removed for the solves to repeat. run_ipopt sets
// SCOTCH_PTHREAD_NUMBER=1 unless the environment sets it, and resets the generator before every
// solve. The symbol is looked up in the process (it comes with MUMPS) rather than linked, so a MUMPS
// built without SCOTCH still links (MUMPS then orders with something else anyway).
using ScotchReset = void (*)();
ScotchReset scotch_random_reset() {
  static const ScotchReset f = reinterpret_cast<ScotchReset>(dlsym(RTLD_DEFAULT, "SCOTCH_randomReset"));
  return f;
}

void set_ipopt_options(Ipopt::OptionsList& opts, const FrictionOptions& o, bool warm, SolvePurpose purpose) {
  opts.SetIntegerValue("print_level", o.print_level);
  opts.SetStringValue("sb", "yes");
  opts.SetNumericValue("constr_viol_tol", o.constraint_tolerance);
  if (purpose == SolvePurpose::Forces) {
    opts.SetNumericValue("tol", o.tolerance);
    opts.SetNumericValue("acceptable_tol", std::max(1e3 * o.tolerance, 1e-8));
    opts.SetNumericValue("acceptable_constr_viol_tol", o.feasibility_threshold);
  } else {
    // The least imbalance is a certificate only if it is accurate well below the threshold it is
    // compared with: the slacks' error is ~ the dual tolerance (the slack term has unit curvature),
    // and an "acceptable" stop at 1e3 tol is too coarse for it.
    opts.SetNumericValue("tol", std::min(o.tolerance, 1e-2 * o.feasibility_threshold));
    opts.SetIntegerValue("acceptable_iter", 0);  // no acceptable-level stop
  }
  opts.SetIntegerValue("max_iter", o.max_iterations);
  if (o.max_seconds > 0) opts.SetNumericValue("max_cpu_time", o.max_seconds);
  opts.SetStringValue("hessian_approximation", "exact");
  opts.SetStringValue("jac_c_constant", "no");          // the cone rows are nonlinear
  opts.SetStringValue("nlp_scaling_method", "none");    // the program is scaled by construction
  opts.SetStringValue("mu_strategy", "adaptive");
  opts.SetIntegerValue("mumps_pivot_order", static_cast<int>(o.ordering));
  // Ipopt relaxes every bound by 1e-8 by default: that alone lets |f_t| exceed μ f_n by ~1e-6.
  opts.SetNumericValue("bound_relax_factor", 0.0);
  // A warm start is kept where it is. There is no warm barrier parameter: Ipopt reads mu_init only
  // with mu_strategy monotone.
  if (warm) {
    opts.SetNumericValue("bound_push", 1e-8);
    opts.SetNumericValue("bound_frac", 1e-8);
  }
}

}  // namespace

void prepare_scotch_ordering() {
  setenv("SCOTCH_PTHREAD_NUMBER", "1", 0);
  if (const ScotchReset reset = scotch_random_reset()) reset();
}

IpoptRun run_ipopt(Ipopt::SmartPtr<FrictionNlp> nlp, const FrictionOptions& o, bool warm, SolvePurpose purpose,
                   const std::string& label) {
  std::lock_guard<std::mutex> lock(ipopt_mutex());
  nlp->progress.os = o.progress;
  nlp->progress.every = o.progress_every_seconds;
  nlp->progress.every_iterations = o.progress_every_iterations;
  nlp->progress.cpu_cap = o.max_seconds;
  nlp->progress.max_iter = o.max_iterations;
  nlp->progress.label = label;
  nlp->progress.t0 = nlp->progress.last = std::chrono::steady_clock::now();
  nlp->progress.c0 = std::clock();
  nlp->stop_requested = o.stop_requested;
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app = IpoptApplicationFactory();
  set_ipopt_options(*app->Options(), o, warm, purpose);
  IpoptRun run;
  if (app->Initialize("") != Ipopt::Solve_Succeeded) {  // "" : never read a stray ./ipopt.opt
    run.status = Ipopt::Invalid_Option;
    return run;
  }
  if (o.ordering == KktOrdering::Scotch || o.ordering == KktOrdering::Automatic) prepare_scotch_ordering();
  const auto t0 = std::chrono::steady_clock::now();
  const HeapRetention keep_workspaces;  // MUMPS reallocates its factors every iteration (model/heap_retention.hpp)
  run.status = app->OptimizeTNLP(Ipopt::SmartPtr<Ipopt::TNLP>(GetRawPtr(nlp)));
  run.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (Ipopt::IsValid(app->Statistics())) run.iterations = app->Statistics()->IterationCount();
  run.interrupted = nlp->interrupted;
  run.hessian_evaluations = nlp->hessian_evaluations;
  run.positive_multiplier_hessians = nlp->positive_multiplier_hessians;
  return run;
}

}  // namespace packrelax::friction::detail
