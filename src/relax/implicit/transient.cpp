#include "relax/implicit/transient.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ostream>

#include "relax/implicit/static_system.hpp"

namespace packrelax::implicit::detail {

struct TransientPath::Pass {
  double switch_ratio = 0;
  TransientPass out;
  std::vector<Vec3> centres_at_rebuild;  // the centres where the pair list was last built
  ForceEvaluation cur;                   // the kernel's forces at the current (committed) state
  double rn = 0;                         // its scaled ‖R‖₂
  double best = 0;                       // best ratio of the pass
  int since_best = 0;                    // steps since it fell by 10 %
  int rejected_in_row = 0;
};

namespace {

TransientEnd end_of(StopReason stop) {
  return stop == StopReason::Interrupted ? TransientEnd::Interrupted : TransientEnd::WallTimeLimit;
}

}  // namespace

TransientPath::TransientPath(SolveContext& ctx) : ctx_(ctx), drag_(ctx.bed.n, ctx.opt.transient.initial_drag) {}

void TransientPath::reset_drag() { std::fill(drag_.begin(), drag_.end(), ctx_.opt.transient.initial_drag); }

TransientPass TransientPath::run(double switch_ratio, int max_steps, bool record_start) {
  BedState& bed = ctx_.bed;
  ImplicitSummary& S = ctx_.summary;
  const TransientOptions& to = ctx_.opt.transient;
  const auto t_pass = Clock::now();
  const int facts0 = solver_.stats.factorizations;
  const int kry0 = solver_.stats.krylov_iterations;
  bed.rebuild_pairs();
  Pass p;
  p.switch_ratio = switch_ratio;
  p.centres_at_rebuild = bed.centres;
  p.cur = bed.forces(1.0);
  p.rn = bed.residual_norm(p.cur);
  p.out.residual_in = p.out.residual_out = p.cur.ratio();
  p.best = p.out.residual_out;
  p.out.end = TransientEnd::MaxSteps;
  newton::Vector r, delta;
  report(p, record_start, true);
  for (int attempt = 0;; ++attempt) {
    if (p.cur.ratio() <= switch_ratio) {
      p.out.end = TransientEnd::Switch;
      break;
    }
    if (attempt >= max_steps) break;
    if (p.since_best >= to.stall_steps) {
      p.out.end = TransientEnd::Stalled;
      break;
    }
    if (ctx_.out_of_time()) {
      p.out.end = end_of(*ctx_.stop);
      break;
    }
    const ActiveDofs active = bed.active_dofs();
    if (active.size() == 0) {
      p.out.end = TransientEnd::NoActiveSpheres;
      break;
    }
    auto t0 = Clock::now();
    newton::SparseMatrix A;
    assemble(p, active, r, A);
    S.seconds_residual += since(t0);
    t0 = Clock::now();
    const bool solved = solver_.solve(A, r, delta, to.krylov_tolerance, to.krylov_iterations) && delta.allFinite();
    S.seconds_factorize += since(t0);
    if (!solved) {
      reject(p, active, true, nullptr);
      continue;
    }
    take_step(p, active, delta);
    t0 = Clock::now();
    const ForceEvaluation trial = bed.forces(1.0);
    S.seconds_residual += since(t0);
    const double rn_t = bed.residual_norm(trial);
    if (!std::isfinite(rn_t) || rn_t > to.reject_growth * p.rn || ctx_.above_ceiling(trial.ratio())) {
      reject(p, active, !std::isfinite(rn_t), &trial);
      continue;
    }
    accept(p, active, trial);
    report(p, true, false);
  }
  report(p, false, true);
  p.out.residual_out = p.cur.ratio();
  S.transient_factorizations += solver_.stats.factorizations - facts0;
  S.factorizations += solver_.stats.factorizations - facts0;
  S.transient_krylov_iterations += solver_.stats.krylov_iterations - kry0;
  S.seconds_transient += since(t_pass);
  S.transient_passes.push_back(p.out);
  return p.out;
}

// One residual_history entry and progress report per reference (the final line only prints).
void TransientPath::report(Pass& p, bool record, bool force_line) {
  const ImplicitOptions& opt = ctx_.opt;
  const ImplicitSummary& S = ctx_.summary;
  if (record) ctx_.record_reference(p.cur.ratio());
  if (!(opt.progress || opt.on_progress)) return;
  ImplicitProgress pr = ctx_.progress_at(p.cur);
  pr.transient_step = S.transient_steps;
  if (record) rate_.add(pr.elapsed_seconds, S.transient_steps, p.cur.ratio());
  const ProgressEstimate est = rate_.estimate(p.switch_ratio);
  pr.rate_per_second = est.rate_per_second;
  pr.eta_seconds = est.eta_seconds;
  pr.at_target = est.at_target;
  if (opt.on_progress && record) opt.on_progress(pr);
  if (opt.progress && (force_line || S.transient_steps % 10 == 0)) {
    std::size_t nsl = 0;
    for (const auto& c : p.cur.contacts) nsl += c.sliding;
    char line[256];
    std::snprintf(line, sizeof line,
                  "implicit: transient %5d (rejected %4d) | force %.3e torque %.3e mean %.3e (switch %.1e) | "
                  "contacts %zu sliding %zu frozen %zu | %.2f steps/s, switch ETA %s | %.2f s\n",
                  S.transient_steps, S.transient_rejections, pr.max_force_ratio, pr.max_torque_ratio, pr.mean_force_ratio,
                  p.switch_ratio, pr.n_contacts, nsl, pr.n_frozen, pr.rate_per_second, format_eta(est).c_str(),
                  pr.elapsed_seconds);
    *opt.progress << line << std::flush;
  }
}

void TransientPath::assemble(Pass& p, const ActiveDofs& active, newton::Vector& r, newton::SparseMatrix& A) {
  const Eigen::Index N = active.size();
  std::vector<Eigen::Triplet<double>> trip;
  assemble_static_system(ctx_.bed, 1.0, active, r, &trip);
  A.resize(N, N);
  A.setFromTriplets(trip.begin(), trip.end());
  if (k_ref_ == 0) set_drag_scale(p, active, A);
  std::vector<Eigen::Triplet<double>> diag;
  diag.reserve(N);
  for (Eigen::Index q = 0; q < N; ++q) diag.emplace_back(q, q, (drag_[active.sphere_of[q / 6]] + 1e-12) * k_ref_);
  newton::SparseMatrix D(N, N);
  D.setFromTriplets(diag.begin(), diag.end());
  A += D;
  A.makeCompressed();
}

// The drag scale: the median translational stiffness at the input, at least the Hertz stiffness
// (3/2) k_n ξ^{1/2} of a contact carrying max(⟨|F_c|⟩, m g) (a start without any overlap has no
// stiffness at all, and a step that reaches 2 overlaps at once overshoots).
void TransientPath::set_drag_scale(const Pass& p, const ActiveDofs& active, const newton::SparseMatrix& K) {
  const Scales& s = ctx_.bed.scales;
  const double f_typ = std::max(p.cur.contacts.empty() ? 0.0 : p.cur.mean_contact_force, s.F0) / s.F0;
  const double kn_s = s.pp.kn * std::pow(s.d, 1.5) / s.F0;
  k_ref_ = 1.5 * kn_s * std::pow(f_typ / kn_s, 1.0 / 3.0);
  std::vector<double> dg;
  for (std::size_t b = 0; b < active.blocks(); ++b)
    for (int a = 0; a < 3; ++a) {
      const double v = K.coeff(6 * b + a, 6 * b + a);
      if (v > 0) dg.push_back(v);
    }
  if (!dg.empty()) {
    std::nth_element(dg.begin(), dg.begin() + dg.size() / 2, dg.end());
    k_ref_ = std::max(k_ref_, dg[dg.size() / 2]);
  }
}

// Per-sphere limits, then the continuous-collision filter for the pairs open at the step start (a
// sphere crossing a gap may close it by at most gap + twice a typical overlap).
void TransientPath::take_step(const Pass& p, const ActiveDofs& active, newton::Vector& delta) {
  BedState& bed = ctx_.bed;
  const Scales& s = bed.scales;
  const double d = s.d;
  std::vector<double> c(active.blocks(), 1.0);
  const double max_u = std::min(ctx_.opt.transient.max_step, 0.25 * ctx_.opt.skin), max_t = ctx_.opt.max_rotation;
  for (std::size_t b = 0; b < active.blocks(); ++b) {
    const double du = delta.segment<3>(6 * b).norm(), dt = delta.segment<3>(6 * b + 3).norm();
    if (du > max_u) c[b] = max_u / du;
    if (dt > max_t) delta.segment<3>(6 * b + 3) *= max_t / dt;
  }
  const double allowed_overlap = 2.0 * std::pow(p.cur.mean_contact_force / (s.pp.kn * std::pow(d, 1.5)), 2.0 / 3.0);
  for (const auto& pr : bed.pairs) {
    const Vec3 dv = (bed.centres[pr.i] - bed.centres[pr.j]) / d;
    const double dist = dv.norm(), gap = dist - 1.0;
    if (!(gap >= 0)) continue;
    const int di = active.dof[pr.i], dj = active.dof[pr.j];
    const Vec3 ui = di >= 0 ? Vec3(c[di / 6] * delta.segment<3>(di)) : Vec3::Zero();
    const Vec3 uj = dj >= 0 ? Vec3(c[dj / 6] * delta.segment<3>(dj)) : Vec3::Zero();
    const double approach = -(ui - uj).dot(dv / dist), allowed = gap + allowed_overlap;
    if (approach > allowed) {
      const double f = allowed / approach;
      if (di >= 0) c[di / 6] *= f;
      if (dj >= 0) c[dj / 6] *= f;
    }
  }
  for (std::size_t b = 0; b < active.blocks(); ++b) {
    const Index i = active.sphere_of[b];
    bed.centres[i] = bed.step_start[i] + d * c[b] * Vec3(delta.segment<3>(6 * b));
    bed.rotations[i] = Vec3(delta.segment<3>(6 * b + 3));
  }
}

// A discarded step leaves no trace; the drag rises where the step made things worse (everywhere
// after three rejections in a row, or when the trial was not even evaluated).
void TransientPath::reject(Pass& p, const ActiveDofs& active, bool everybody, const ForceEvaluation* trial) {
  BedState& bed = ctx_.bed;
  bed.return_to_step_start();
  ++p.out.rejections;
  ++ctx_.summary.transient_rejections;
  ++p.since_best;
  if (everybody || ++p.rejected_in_row >= 3 || !trial) {
    for (const Index i : active.sphere_of) drag_[i] *= 4.0;
    p.rejected_in_row = 0;
  } else {
    for (const Index i : active.sphere_of)
      if (bed.sphere_residual(*trial, i) > bed.sphere_residual(p.cur, i)) drag_[i] *= 4.0;
  }
  for (const Index i : active.sphere_of) drag_[i] = std::min(drag_[i], 1e12);
}

// The step is committed: drag adapted per sphere, the trial's springs become the history.
void TransientPath::accept(Pass& p, const ActiveDofs& active, const ForceEvaluation& trial) {
  BedState& bed = ctx_.bed;
  ImplicitSummary& S = ctx_.summary;
  p.rejected_in_row = 0;
  for (const Index i : active.sphere_of) {
    const double r0 = bed.sphere_residual(p.cur, i), r1 = bed.sphere_residual(trial, i);
    double f = r0 > 0 ? std::clamp(r1 / r0, 0.1, 4.0) : 1.0;
    if (r1 > 0.9 * r0 && r1 <= 2.0 * r0) f = std::min(f, ctx_.opt.transient.creep_factor);
    drag_[i] = std::clamp(drag_[i] * f, 1e-14, 1e12);
  }
  bed.commit(trial);
  ++p.out.steps;
  ++S.transient_steps;
  ++S.newton_iterations;
  bool moved = false;
  for (const Index i : active.sphere_of)
    moved = moved || (bed.centres[i] - p.centres_at_rebuild[i]).norm() > 0.25 * ctx_.opt.skin * bed.scales.d;
  auto t0 = Clock::now();
  if (moved) {
    bed.rebuild_pairs();
    p.centres_at_rebuild = bed.centres;
    S.seconds_neighbors += since(t0);
  }
  t0 = Clock::now();
  p.cur = bed.forces(1.0);
  S.seconds_residual += since(t0);
  p.rn = bed.residual_norm(p.cur);
  if (p.cur.ratio() < 0.9 * p.best) {
    p.best = p.cur.ratio();
    p.since_best = 0;
  } else {
    ++p.since_best;
  }
}

}  // namespace packrelax::implicit::detail
