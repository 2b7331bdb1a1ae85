#pragma once
// Internal to the friction module (not part of its API): stage 2's scaled program as Ipopt sees it,
// its TNLP adapter, and one configured Ipopt solve of it.
//
// The program (friction.hpp's header comment has the physics): per contact c the scaled force
// f = (f_n, f_t1, f_t2) in its contact frame, three unknowns at 3c, 3c+1, 3c+2; the balance rows
// B f = rhs (constant, linear); one cone row g_c(f) ≥ 0 per frictional contact (friction/contact_terms.hpp);
// the objective Σ_c J_c(f). The elastic problems of the infeasibility diagnosis add slack unknowns
// after the forces (FrictionNlp::Mode).
#include <chrono>
#include <cmath>
#include <cstdint>
#include <ctime>
#include <functional>
#include <iosfwd>
#include <string>
#include <vector>

#include <IpTNLP.hpp>

#include "friction/contact_terms.hpp"
#include "friction/friction.hpp"
#include "model/types.hpp"

namespace packrelax::friction::detail {

// The scaled program shared by the main and the elastic (diagnosis) solves.
struct ScaledProgram {
  std::size_t n_contacts = 0;
  std::size_t n_balance_rows = 0;
  std::size_t n_cone_rows = 0;
  std::vector<int> cone_row_of;  // per contact: its cone row (−1 if frictionless)
  // Per contact: μ, the Hertz coefficient a and the Mindlin compliance b of J_c (contact_terms.hpp).
  std::vector<double> friction, normal_coefficient, tangential_compliance;
  std::vector<bool> frictional;     // μ > 0 and K_t > 0; else f_t ≡ 0 and no cone row
  std::vector<double> balance_rhs;  // balance-row right-hand sides (= −external load, scaled)
  struct Entry { int row, col; double v; };
  std::vector<Entry> balance_entries;  // the balance rows' constant Jacobian (force unknowns)
  std::vector<Vec3> start;             // where the next solve starts: (f̂_n, f̂_t1, f̂_t2) per contact
  double normal_smoothing = 1e-8;      // ε of J_c (FrictionOptions::normal_smoothing)
  double cone_smoothing = 1e-8;        // δ of g_c (FrictionOptions::cone_smoothing)
  ConeCurvature cone_curvature = ConeCurvature::Convex;
};

// |f| of one contact's three scaled components, and contact c's components of a solution vector.
inline double force_norm(const double* f) { return std::sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2]); }
inline Vec3 force_at(const double* x, std::size_t c) { return Vec3(x[3 * c], x[3 * c + 1], x[3 * c + 2]); }

class FrictionNlp : public Ipopt::TNLP {
 public:
  // Forces: the main problem. The elastic problems of the diagnosis:
  //   ElasticL1: per balance row two slacks p, n ≥ 0 (B f + p − n = rhs), objective Σ (p + n) + w J(f),
  //              an exact ℓ1 penalty: it decides feasibility.
  //   ElasticL2: one free slack per row, ½ Σ s² + w J(f): the least Euclidean imbalance, solved once
  //              infeasibility is established. (The squared form alone is degenerate at a feasible
  //              optimum, where the barrier leaves slacks of ~√μ, too large to tell feasible from not.)
  enum class Mode : std::uint8_t { Forces, ElasticL1, ElasticL2 };
  FrictionNlp(const ScaledProgram& program, Mode mode);

  // The solution Ipopt returned (finalize_solution): unknowns, constraint multipliers, objective.
  std::vector<double> x_out, lambda_out;
  Ipopt::SolverReturn solver_return = Ipopt::INTERNAL_ERROR;
  double objective = 0;
  // Hessian evaluations, and those at which some cone multiplier estimate had the sign of an
  // infeasible cone (λ_c > 0; ConeCurvature, contact_terms.hpp).
  int hessian_evaluations = 0, positive_multiplier_hessians = 0;

  // ElasticL1: a feasible network needs no optimality to be a certificate of feasibility, so the
  // solve stops as soon as the slacks (bounded by the objective, whose energy term is ≥ 0) and the
  // constraint violation are below stop_below (polishing the tiny energy term to `tol` can take the
  // whole CPU budget).
  double stop_below = -1;
  bool stopped_feasible = false;
  // FrictionOptions::stop_requested (set by run_ipopt); `interrupted` records that it ended the solve.
  std::function<bool()> stop_requested;
  bool interrupted = false;

  // Progress lines (FrictionOptions::progress); set by run_ipopt for each solve.
  struct Progress {
    std::ostream* os = nullptr;
    double every = 10, cpu_cap = 0;
    int every_iterations = 0;  // > 0: a line at every N-th iteration instead of every `every` seconds
    int max_iter = 0;
    std::string label;
    std::chrono::steady_clock::time_point t0, last;
    std::clock_t c0 = 0;
  } progress;

  int n_var() const;
  int n_con() const;

  bool get_nlp_info(Ipopt::Index& n, Ipopt::Index& m, Ipopt::Index& nnz_jac, Ipopt::Index& nnz_h,
                    IndexStyleEnum& style) override;
  bool get_bounds_info(Ipopt::Index n, Ipopt::Number* xl, Ipopt::Number* xu, Ipopt::Index m, Ipopt::Number* gl,
                       Ipopt::Number* gu) override;
  bool get_starting_point(Ipopt::Index n, bool init_x, Ipopt::Number* x, bool, Ipopt::Number*, Ipopt::Number*,
                          Ipopt::Index, bool, Ipopt::Number*) override;
  bool eval_f(Ipopt::Index n, const Ipopt::Number* x, bool, Ipopt::Number& f) override;
  bool eval_grad_f(Ipopt::Index n, const Ipopt::Number* x, bool, Ipopt::Number* g) override;
  bool eval_g(Ipopt::Index n, const Ipopt::Number* x, bool, Ipopt::Index m, Ipopt::Number* g) override;
  bool eval_jac_g(Ipopt::Index, const Ipopt::Number* x, bool, Ipopt::Index, Ipopt::Index, Ipopt::Index* r,
                  Ipopt::Index* col, Ipopt::Number* v) override;
  bool eval_h(Ipopt::Index, const Ipopt::Number* x, bool, Ipopt::Number sigma, Ipopt::Index,
              const Ipopt::Number* lambda, bool, Ipopt::Index, Ipopt::Index* r, Ipopt::Index* col,
              Ipopt::Number* v) override;
  bool intermediate_callback(Ipopt::AlgorithmMode mode, Ipopt::Index iter, Ipopt::Number obj_value, Ipopt::Number inf_pr,
                             Ipopt::Number inf_du, Ipopt::Number mu, Ipopt::Number, Ipopt::Number, Ipopt::Number,
                             Ipopt::Number, Ipopt::Index, const Ipopt::IpoptData*,
                             Ipopt::IpoptCalculatedQuantities*) override;
  void finalize_solution(Ipopt::SolverReturn status, Ipopt::Index n, const Ipopt::Number* x, const Ipopt::Number*,
                         const Ipopt::Number*, Ipopt::Index m, const Ipopt::Number*, const Ipopt::Number* lambda,
                         Ipopt::Number obj, const Ipopt::IpoptData*, Ipopt::IpoptCalculatedQuantities*) override;

  // The energy term only makes the elastic problems strictly convex. In ℓ1 it must also stay below the
  // feasibility stop (the objective bounds the slacks only up to it): the ℓ1 feasible networks of a
  // failed solve can carry 10⁴ scaled energy units.
  double energy_weight() const { return l1_ ? 1e-16 : 1e-10; }

 private:
  void report(Ipopt::AlgorithmMode mode, int iter, double inf_pr, double inf_du, double mu);

  const ScaledProgram& program_;
  bool elastic_, l1_;
  int slacks_per_row_;  // ElasticL1: p and n; ElasticL2: s
};

// One Ipopt solve's outcome.
struct IpoptRun {
  Ipopt::ApplicationReturnStatus status = Ipopt::Internal_Error;
  int iterations = 0;
  double seconds = 0;
  bool interrupted = false;  // FrictionOptions::stop_requested ended it (User_Requested_Stop)
  int hessian_evaluations = 0, positive_multiplier_hessians = 0;  // FrictionNlp's counters
  bool succeeded() const { return status == Ipopt::Solve_Succeeded || status == Ipopt::Solved_To_Acceptable_Level; }
};

// Forces: the main problem to FrictionOptions::tolerance; LeastImbalance: an elastic problem, whose
// least imbalance must be accurate well below the feasibility threshold it is compared with.
enum class SolvePurpose : std::uint8_t { Forces, LeastImbalance };

// Solves `nlp` under ipopt_mutex() with the options of `purpose`. `warm`: the start is kept where it
// is (bounds pushed no further than 1e-8). `label` names the solve in the progress lines.
IpoptRun run_ipopt(Ipopt::SmartPtr<FrictionNlp> nlp, const FrictionOptions& options, bool warm, SolvePurpose purpose,
                   const std::string& label);

// Before a solve ordered by SCOTCH (KktOrdering::Scotch, Automatic): one SCOTCH thread unless the
// environment sets SCOTCH_PTHREAD_NUMBER, and its generator reset, so that the ordering repeats
// (friction.hpp, KktOrdering). Call under ipopt_mutex().
void prepare_scotch_ordering();

// The name of an Ipopt::ApplicationReturnStatus ("Solve_Succeeded", ...).
const char* ipopt_status_name(Ipopt::ApplicationReturnStatus s);

}  // namespace packrelax::friction::detail
