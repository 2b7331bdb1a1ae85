#include "relax/implicit/history_polish.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ostream>

namespace packrelax::implicit::detail {

// The state the polish started from (for the changes it reports): its forces and centres.
struct HistoryPolish::Origin {
  ForceEvaluation forces;
  std::vector<Vec3> centres;
};

double HistoryPolish::balanced_ratio(const ForceEvaluation& f, const std::vector<bool>& balanced) const {
  double r = 0;
  for (std::size_t i = 0; i < balanced.size(); ++i)
    if (balanced[i]) r = std::max(r, ctx_.bed.sphere_ratio(f, i));
  return r;
}

friction::HistoryStepProblem HistoryPolish::step_problem(const ForceEvaluation& f, const std::vector<bool>& balanced) const {
  const BedState& bed = ctx_.bed;
  friction::HistoryStepProblem p;
  p.balanced = balanced;
  p.external_force.assign(bed.n, bed.scales.mg);
  p.max_displacement.assign(bed.n, 0.0);
  p.force_scale = f.mean_contact_force;
  p.torque_length = bed.scales.R;
  for (const auto& c : f.contacts) {
    const auto [i, j] = c.key;
    if (!balanced[i] && !balanced[j]) continue;
    friction::HistoryStepContact k;
    k.i = i;
    k.j = j;
    k.normal = c.force.normal;
    k.distance = (bed.centres[i] - bed.centres[j]).norm();
    k.lever_i = k.lever_j = bed.scales.R - 0.5 * c.force.overlap;
    k.normal_force = c.force.normal_force_elastic;
    k.normal_stiffness = 1.5 * k.normal_force / c.force.overlap;
    k.tangential_force = c.force.tangential_force;
    k.friction = bed.scales.pp.mu;
    k.target_force = c.force.force_on_i;
    p.contacts.push_back(k);
    // The trust region: a fraction of the sphere's smallest overlap, so that the Hertz law of each
    // of its contacts stays close to its linearisation.
    for (const Index s : {i, j}) {
      const double bound = ctx_.opt.history_polish.overlap_fraction * c.force.overlap;
      double& m = p.max_displacement[s];
      m = m > 0 ? std::min(m, bound) : bound;
    }
  }
  return p;
}

// The step's displacements, and per contact the spring that gives its tangential force at the new
// geometry (projected on the new tangent plane with its length kept, as the law turns a spring).
// The step's contacts are those of `f` with a balanced sphere, in order (step_problem).
void HistoryPolish::apply(const ForceEvaluation& f, const std::vector<bool>& balanced,
                          const friction::HistoryStepResult& step) {
  BedState& bed = ctx_.bed;
  for (std::size_t i = 0; i < bed.n; ++i) bed.centres[i] += step.displacement[i];
  std::size_t k = 0;
  for (const auto& c : f.contacts) {
    const auto [i, j] = c.key;
    if (!balanced[i] && !balanced[j]) continue;
    const Vec3 d = bed.centres[i] - bed.centres[j];
    const double r = d.norm(), xi = 2.0 * bed.scales.R - r;
    const Vec3 ft = step.tangential_force[k++];
    if (!(xi > 0)) {
      bed.history.erase(c.key);
      continue;
    }
    const Vec3 n = d / r;
    Vec3 p = ft - n.dot(ft) * n;
    if (p.squaredNorm() > 0) p *= ft.norm() / p.norm();
    bed.history[c.key] = -p / (bed.scales.pp.kt * std::sqrt(xi));
  }
  bed.restart_step_here();
}

void HistoryPolish::record_changes(const ForceEvaluation& f, const Origin& origin) {
  HistoryPolishSummary& S = ctx_.summary.history_polish;
  const BedState& bed = ctx_.bed;
  S.contacts_out = f.contacts.size();
  const NetworkChange change = network_change(origin.forces, f);
  S.contacts_common = change.common;
  S.mean_normal_change = change.mean_normal_change;
  S.mean_tangential_change = change.mean_tangential_change;
  S.max_displacement = 0;
  for (std::size_t i = 0; i < bed.n; ++i)
    S.max_displacement = std::max(S.max_displacement, (bed.centres[i] - origin.centres[i]).norm() / bed.scales.d);
}

}  // namespace packrelax::implicit::detail

namespace packrelax::implicit::detail {

void HistoryPolish::run() {
  BedState& bed = ctx_.bed;
  HistoryPolishSummary& S = ctx_.summary.history_polish;
  const HistoryPolishOptions& o = ctx_.opt.history_polish;
  const auto t0 = Clock::now();
  // A second run (after a DEM settling, solver.cpp) describes itself; steps, solver iterations and
  // seconds add up over the runs.
  const HistoryPolishSummary before = S;
  S = HistoryPolishSummary{};
  S.ran = true;
  S.runs = before.runs + 1;
  S.steps = before.steps;
  S.solver_iterations = before.solver_iterations;
  S.step_status = before.step_status;
  bed.rebuild_pairs();
  ForceEvaluation f = bed.forces(1.0);
  Origin origin;
  origin.centres = bed.centres;
  origin.forces = f;
  const std::vector<bool> balanced = bed.well_connected(f);
  for (std::size_t i = 0; i < bed.n; ++i)
    if (!bed.inactive(i)) ++(balanced[i] ? S.polished : S.held);
  double r = balanced_ratio(f, balanced);
  S.contacts_in = f.contacts.size();
  S.ratio_in = r;
  S.end = HistoryPolishEnd::MaxSteps;
  const bool too_large = S.polished > static_cast<std::size_t>(o.max_spheres);
  if (too_large || !(r <= o.max_start_ratio)) {
    S.end = too_large ? HistoryPolishEnd::TooLarge : HistoryPolishEnd::FarFromBalance;
    S.ratio_out = r;
    record_changes(f, origin);
    S.seconds = before.seconds + since(t0);
    return;
  }
  for (int step = 0; step < o.max_steps; ++step) {
    if (r <= ctx_.opt.target_force_ratio) break;
    friction::HistoryStepOptions so = o.step;
    if (!cap_step_time(so)) {
      S.end = HistoryPolishEnd::Stopped;
      break;
    }
    const friction::HistoryStepResult res = friction::solve_history_step(step_problem(f, balanced), so);
    S.solver_iterations += res.iterations;
    S.step_status.push_back(res.solver_status);
    if (!res.ok()) {
      S.end = HistoryPolishEnd::StepFailed;
      break;
    }
    const BedSnapshot before = bed.snapshot();
    apply(f, balanced, res);
    bed.rebuild_pairs();
    ForceEvaluation g = bed.forces(1.0);
    const double r_new = balanced_ratio(g, balanced);
    report(step + 1, r, r_new, res);
    if (!(r_new < r)) {
      bed.restore(before);
      bed.rebuild_pairs();
      S.end = HistoryPolishEnd::NoGain;
      break;
    }
    ++S.steps;
    r = r_new;
    f = std::move(g);
    bed.commit(f);
  }
  if (r <= ctx_.opt.target_force_ratio) S.end = HistoryPolishEnd::Target;
  S.ratio_out = r;
  record_changes(f, origin);
  S.seconds = before.seconds + since(t0);
}

// The step's CPU cap: what is left of half the solve's wall-time limit (the other half is the
// other stages'), if there is one. False when nothing is left or a stop is due.
bool HistoryPolish::cap_step_time(friction::HistoryStepOptions& so) const {
  if (ctx_.out_of_time()) return false;
  const double limit = ctx_.opt.max_wall_seconds;
  if (!(limit > 0)) return true;
  const double left = ctx_.opt.history_polish.wall_fraction * limit - ctx_.elapsed();
  if (!(left > 0)) return false;
  so.max_seconds = so.max_seconds > 0 ? std::min(so.max_seconds, left) : left;
  return true;
}

void HistoryPolish::report(int step, double r_in, double r_out, const friction::HistoryStepResult& res) const {
  if (!ctx_.opt.progress) return;
  char line[256];
  std::snprintf(line, sizeof line,
                "implicit: history polish step %d: max ratio over %zu spheres %.3e -> %.3e (%s %s, %d iterations, "
                "%.2f s) | %.2f s\n",
                step, ctx_.summary.history_polish.polished, r_in, r_out, friction::to_string(ctx_.opt.history_polish.step.method),
                res.solver_status.c_str(), res.iterations,
                res.seconds, ctx_.elapsed());
  *ctx_.opt.progress << line << std::flush;
}

}  // namespace packrelax::implicit::detail
