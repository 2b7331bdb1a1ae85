#include "explicit/dem.hpp"

#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numbers>
#include <numeric>
#include <string>

#include "geometry/neighbors.hpp"
#include "model/slip_threshold.hpp"
#include "util/step_barrier.hpp"

namespace packrelax::dem {

using contact::ContactForce;
using contact::ContactHistory;
using contact::PairProperties;

void IntegratorOptions::validate() const {
  auto bad = [](const std::string& what) { throw InputError("explicit integrator: " + what); };
  if (!(std::isfinite(dt) && dt >= 0)) bad("dt must be >= 0 s (0 = a fraction of the Rayleigh time)");
  if (!(std::isfinite(dt_fraction) && dt_fraction > 0 && dt_fraction <= 1))
    bad("dt_fraction must lie in (0, 1] of the Rayleigh time, got " + std::to_string(dt_fraction));
  if (!(std::isfinite(skin) && skin > 0 && skin < 1)) bad("skin must lie in (0, 1) diameters, got " + std::to_string(skin));
  if (!gravity.allFinite()) bad("gravity must be finite");
  if (!(std::isfinite(mass_scaling) && mass_scaling > 0)) bad("mass_scaling must be > 0 (1 = off)");
  if (threads < 0) bad("threads must be >= 0 (0 = OpenMP default)");
  if (!(std::isfinite(dashpot_stability) && dashpot_stability >= 0 && dashpot_stability <= 1))
    bad("dashpot_stability must lie in [0, 1] (0 = no limiter)");
  if (!(std::isfinite(drag_time) && drag_time >= 0)) bad("drag_time must be >= 0 s (0 = off)");
  if (!(std::isfinite(spin_drag_time) && spin_drag_time >= 0)) bad("spin_drag_time must be >= 0 s (0 = off)");
  damping.validate();
  law.validate();
  for (const contact::Wall& w : walls) w.validate();
}

DemSystem::DemSystem(const Packing& packing, const Material& material, const IntegratorOptions& options)
    : opt_(options), material_(material) {
  opt_.validate();
  material_.validate();
  n_ = packing.size();
  if (n_ == 0) throw InputError("explicit route: the packing is empty");
  if (!packing.mobility.empty() && packing.mobility.size() != n_)
    throw InputError("explicit route: mobility has " + std::to_string(packing.mobility.size()) + " entries for " +
                     std::to_string(n_) + " spheres");
  diameter_ = packing.nominal_diameter > 0 ? packing.nominal_diameter : material_.bead_diameter;
  if (!(diameter_ > 0 && std::isfinite(diameter_))) throw InputError("explicit route: nominal diameter must be > 0");
  if (opt_.radii == RadiusPolicy::Measured && !packing.has_radii())
    throw InputError("explicit route: measured radii requested but '" + packing.source + "' has none");
  for (const Vec3& c : packing.centres)
    if (!c.allFinite()) throw InputError("explicit route: a sphere centre is not finite in '" + packing.source + "'");

  // Internal order: mobile spheres first, then fixed; each group sorted along a coarse cell order
  // (cells of one diameter, z-major) so that neighbours are close in memory.
  Vec3 lo = packing.centres.front();
  for (const Vec3& c : packing.centres) lo = lo.cwiseMin(c);
  auto cell_key = [&](std::size_t i) {
    const Vec3 c = (packing.centres[i] - lo) / diameter_;
    const auto ix = static_cast<std::uint64_t>(c.x()), iy = static_cast<std::uint64_t>(c.y()),
               iz = static_cast<std::uint64_t>(c.z());
    return (iz << 42) | (iy << 21) | ix;
  };
  std::vector<std::uint32_t> order(n_);
  std::iota(order.begin(), order.end(), 0u);
  std::vector<std::uint64_t> keys(n_);
  for (std::size_t i = 0; i < n_; ++i) keys[i] = cell_key(i);
  std::stable_sort(order.begin(), order.end(), [&](std::uint32_t a, std::uint32_t b) {
    const bool fa = packing.is_fixed(a), fb = packing.is_fixed(b);
    if (fa != fb) return !fa;
    return keys[a] < keys[b];
  });
  nm_ = packing.count_mobile();
  if (nm_ == 0) throw InputError("explicit route: no mobile sphere to relax");
  packing_of_ = order;
  internal_of_.assign(n_, 0);
  for (std::size_t k = 0; k < n_; ++k) internal_of_[order[k]] = static_cast<std::uint32_t>(k);

  x_.resize(n_);
  rad_.resize(n_);
  ids_.resize(n_);
  inv_m_.assign(n_, 0.0);
  inv_i_.assign(n_, 0.0);
  mass_phys_.assign(n_, 0.0);
  double rmin = std::numeric_limits<double>::infinity();
  for (std::size_t k = 0; k < n_; ++k) {
    const std::size_t i = order[k];
    x_[k] = packing.centres[i];
    ids_[k] = packing.ids.size() == n_ ? packing.ids[i] : static_cast<std::int64_t>(i + 1);
    const double r = opt_.radii == RadiusPolicy::Nominal ? 0.5 * diameter_ : packing.radii[i];
    if (!(r > 0 && std::isfinite(r))) throw InputError("explicit route: radius of sphere " + std::to_string(ids_[k]) + " is not > 0");
    rad_[k] = r;
    rmin = std::min(rmin, r);
    const double m = material_.density * 4.0 / 3.0 * std::numbers::pi * r * r * r;
    mass_phys_[k] = m;
    if (k < nm_) {
      inv_m_[k] = 1.0 / (m * opt_.mass_scaling);
      inv_i_[k] = opt_.rotations == RotationMode::Free ? 1.0 / (0.4 * m * opt_.mass_scaling * r * r) : 0.0;
    }
  }
  x0_ = x_;
  v_.assign(n_, Vec3::Zero());
  w_.assign(n_, Vec3::Zero());
  f_.assign(n_, Vec3::Zero());
  t_.assign(n_, Vec3::Zero());
  rayleigh_ = contact::rayleigh_time(material_, rmin);
  dt_ = opt_.dt > 0 ? opt_.dt : opt_.dt_fraction * rayleigh_;
  skin_ = opt_.skin * diameter_;
  if (!opt_.walls.empty()) {
    const double mref = material_.density * std::numbers::pi * diameter_ * diameter_ * diameter_ / 6.0;
    std::map<double, std::uint32_t> by_radius;
    wall_param_.resize(nm_);
    for (std::size_t k = 0; k < nm_; ++k) {
      auto [it, fresh] = by_radius.try_emplace(rad_[k], static_cast<std::uint32_t>(wall_params_.size()));
      if (fresh) {
        contact::PairProperties pp =
            contact::wall_properties(material_, rad_[k], mass_phys_[k] * opt_.mass_scaling, opt_.damping, mref, opt_.law);
        apply_dashpot_limiter(pp);  // same limiter as the sphere pairs (m* = m_i here)
        wall_params_.push_back(pp);
      }
      wall_param_[k] = it->second;
    }
    wall_hist_.assign(nm_ * opt_.walls.size(), ContactHistory{});
  }
  lone_pair_ = pair_properties_of(0, nm_ > 1 ? 1 : 0);
  rebuild();
  compute_forces(0.0);  // forces of the initial configuration; histories start at zero
  events_ = StepEvents{};
}

double DemSystem::mass(std::size_t i) const { return mass_phys_[internal_of_[i]]; }

void DemSystem::set_velocity(std::size_t i, const Vec3& v) {
  const auto k = internal_of_[i];
  if (k >= nm_) throw InputError("explicit route: cannot set the velocity of a fixed sphere");
  v_[k] = v;
}

void DemSystem::set_spin(std::size_t i, const Vec3& w) {
  const auto k = internal_of_[i];
  if (k >= nm_) throw InputError("explicit route: cannot set the spin of a fixed sphere");
  if (opt_.rotations == RotationMode::Frozen) return;
  w_[k] = w;
}

void DemSystem::set_spin_drag_time(double tau) {
  if (!(std::isfinite(tau) && tau >= 0)) throw InputError("explicit integrator: spin_drag_time must be >= 0 s (0 = off)");
  if (tau > 0 && !(0.5 * dt_ < tau))
    throw InputError("explicit integrator: spin_drag_time must exceed dt/2 (explicit drag is unstable)");
  opt_.spin_drag_time = tau;
}

void DemSystem::set_drag_time(double tau) {
  if (!(std::isfinite(tau) && tau >= 0)) throw InputError("explicit integrator: drag_time must be >= 0 s (0 = off)");
  if (tau > 0 && !(0.5 * dt_ < tau)) throw InputError("explicit integrator: drag_time must exceed dt/2 (explicit drag is unstable)");
  opt_.drag_time = tau;
}

void DemSystem::set_sphere_drag_time(std::size_t i, double tau) {
  if (i >= n_) throw InputError("explicit integrator: sphere index out of range for a drag");
  const auto k = internal_of_[i];
  if (k >= nm_) throw InputError("explicit integrator: cannot put a drag on a fixed sphere");
  if (!(std::isfinite(tau) && tau >= 0)) throw InputError("explicit integrator: a sphere's drag time must be >= 0 s (0 = off)");
  if (tau > 0 && !(0.5 * dt_ < tau)) throw InputError("explicit integrator: a sphere's drag time must exceed dt/2 (explicit drag is unstable)");
  if (sphere_drag_rate_.empty()) sphere_drag_rate_.assign(nm_, 0.0);
  sphere_drag_rate_[k] = tau > 0 ? 1.0 / tau : 0.0;
}

std::uint32_t DemSystem::param_index(std::uint32_t i, std::uint32_t j) {
  const bool jfixed = j >= nm_;
  const auto key = std::make_tuple(rad_[i], rad_[j], jfixed);
  auto it = param_keys_.find(key);
  if (it != param_keys_.end()) return it->second;
  params_.push_back(pair_properties_of(i, j));
  const auto idx = static_cast<std::uint32_t>(params_.size() - 1);
  param_keys_.emplace(key, idx);
  return idx;
}

contact::PairProperties DemSystem::pair_properties_of(std::uint32_t i, std::uint32_t j) const {
  const bool jfixed = j >= nm_;
  const double mref = material_.density * std::numbers::pi * diameter_ * diameter_ * diameter_ / 6.0;
  // Damping uses the (possibly scaled) inertial masses: the damping ratio is what the user asked.
  const double mi = mass_phys_[i] * opt_.mass_scaling;
  const double mj = jfixed ? std::numeric_limits<double>::infinity() : mass_phys_[j] * opt_.mass_scaling;
  contact::PairProperties pp = contact::pair_properties(material_, rad_[i], rad_[j], mi, mj, opt_.damping, mref, opt_.law);
  apply_dashpot_limiter(pp);
  return pp;
}

// IntegratorOptions::dashpot_stability: caps the normal and the tangential dashpot coefficients. The
// critical-ratio model's γ_t is a constant and is capped here once (the summary reports the capped
// value); the restitution model's grows as ξ^{1/4} and the kernel caps it per contact.
void DemSystem::apply_dashpot_limiter(contact::PairProperties& pp) const {
  if (!(opt_.dashpot_stability > 0)) return;
  pp.max_normal_dashpot = opt_.dashpot_stability * pp.effective_mass / dt_;
  pp.max_tangential_dashpot = opt_.dashpot_stability * (2.0 / 7.0) * pp.effective_mass / dt_;
  if (pp.damping_model == contact::DampingModel::CriticalRatio) pp.gamma_t = std::min(pp.gamma_t, pp.max_tangential_dashpot);
}

int DemSystem::contact_count(std::size_t i) const {
  const std::uint32_t k = internal_of_[i];
  int n = 0;
  for (std::size_t p = 0; p < pairs_.size(); ++p)
    n += pairs_[p].state() != PairState::Open && (pi_[p] == k || pairs_[p].j == k);
  const std::size_t nw = opt_.walls.size();
  for (std::size_t wi = 0; wi < nw && k < nm_; ++wi) {
    Vec3 n_out;
    n += wall_params_[wall_param_[k]].radius_i - opt_.walls[wi].gap(x_[k], n_out) > 0;
  }
  return n;
}

void DemSystem::rebuild() {
  // Cell list over every sphere (cells ≥ the largest pair cut-off), then for each mobile sphere i
  // its partners j > i within R_i + R_j + skin: rows come out sorted by (i, j) directly and
  // fixed–fixed pairs are never even looked at.
  double rmax = 0;
  for (double r : rad_) rmax = std::max(rmax, r);
  const double cut = 2 * rmax + skin_;
  // Grid over the initial bounding box grown by a few cut-offs. A sphere outside it (a runaway or a
  // non-finite one, before the driver reports the divergence) is clamped into the border cells:
  // clamping is 1-Lipschitz per axis, so pairs within the cut-off still land in adjacent cells.
  Vec3 lo = x0_.front(), hi = x0_.front();
  for (const Vec3& c : x0_) lo = lo.cwiseMin(c), hi = hi.cwiseMax(c);
  lo.array() -= 4 * cut;
  hi.array() += 4 * cut;
  double cs = cut;
  auto dims = [&](double h, int k) { return static_cast<std::int64_t>((hi[k] - lo[k]) / h) + 1; };
  while (dims(cs, 0) * dims(cs, 1) * dims(cs, 2) > static_cast<std::int64_t>(8 * n_ + 64)) cs *= 1.25;
  const std::int64_t nx = dims(cs, 0), ny = dims(cs, 1), nz = dims(cs, 2);
  auto coord = [&](double q, std::int64_t nmax) -> std::int64_t {
    if (!(q >= 0)) return 0;  // also NaN
    return q < static_cast<double>(nmax) ? static_cast<std::int64_t>(q) : nmax - 1;
  };
  std::vector<std::uint32_t> cell_of(n_);
  std::vector<std::uint32_t> cstart(static_cast<std::size_t>(nx * ny * nz) + 1, 0);
  for (std::size_t k = 0; k < n_; ++k) {
    const Vec3 q = (x_[k] - lo) / cs;
    const std::int64_t c = (coord(q.z(), nz) * ny + coord(q.y(), ny)) * nx + coord(q.x(), nx);
    cell_of[k] = static_cast<std::uint32_t>(c);
    ++cstart[static_cast<std::size_t>(c) + 1];
  }
  for (std::size_t c = 1; c < cstart.size(); ++c) cstart[c] += cstart[c - 1];
  std::vector<std::uint32_t> citems(n_), fill(cstart.begin(), cstart.end() - 1);
  for (std::size_t k = 0; k < n_; ++k) citems[fill[cell_of[k]]++] = static_cast<std::uint32_t>(k);

  std::vector<std::uint32_t> nrow(nm_ + 1, 0);
  std::vector<PairRec> npairs;
  npairs.reserve(pairs_.size() + pairs_.size() / 8 + 16);
  std::vector<std::uint32_t> cand;
  const bool had_list = row_.size() == nm_ + 1;
  for (std::size_t i = 0; i < nm_; ++i) {
    cand.clear();
    const Vec3 xi = x_[i];
    const std::int64_t c = cell_of[i];
    const std::int64_t cx = c % nx, cy = (c / nx) % ny, cz = c / (nx * ny);
    for (std::int64_t z = std::max<std::int64_t>(cz - 1, 0); z <= std::min(cz + 1, nz - 1); ++z)
      for (std::int64_t y = std::max<std::int64_t>(cy - 1, 0); y <= std::min(cy + 1, ny - 1); ++y)
        for (std::int64_t xx = std::max<std::int64_t>(cx - 1, 0); xx <= std::min(cx + 1, nx - 1); ++xx) {
          const std::size_t cc = static_cast<std::size_t>((z * ny + y) * nx + xx);
          for (std::uint32_t e = cstart[cc]; e < cstart[cc + 1]; ++e) {
            const std::uint32_t j = citems[e];
            if (j <= i) continue;
            const double lim = rad_[i] + rad_[j] + skin_;
            if ((xi - x_[j]).squaredNorm() < lim * lim) cand.push_back(j);
          }
        }
    std::sort(cand.begin(), cand.end());
    // Carry the history of a pair that was listed before (old row i is sorted by j too).
    std::uint32_t old = had_list ? row_[i] : 0;
    const std::uint32_t oend = had_list ? row_[i + 1] : 0;
    for (std::uint32_t j : cand) {
      PairRec r{Vec3::Zero(), j, param_index(static_cast<std::uint32_t>(i), j) << 2};
      while (old < oend && pairs_[old].j < j) ++old;
      if (old < oend && pairs_[old].j == j) {
        r.spring = pairs_[old].spring;
        r.set_state(pairs_[old].state());
      }
      npairs.push_back(r);
    }
    nrow[i + 1] = static_cast<std::uint32_t>(npairs.size());
  }
  // A contact that was listed but is no longer a candidate has opened (ξ ≤ 0 since it is beyond
  // R_i + R_j + skin): its history is dropped with it.
  row_ = std::move(nrow);
  pairs_ = std::move(npairs);
  out_.assign(pairs_.size(), PairOut{Vec3::Zero(), Vec3::Zero()});
  build_derived();
  xbuild_ = x_;
  ++rebuilds_;
}

void DemSystem::build_derived() {
  pi_.resize(pairs_.size());
  for (std::size_t i = 0; i < nm_; ++i)
    for (std::uint32_t p = row_[i]; p < row_[i + 1]; ++p) pi_[p] = static_cast<std::uint32_t>(i);
  // Work per row for the thread split: a pair in contact costs the whole contact law, a listed
  // pair that is open only its distance test (weights 4 : 1, measured on the pg_10000 bed). The
  // contact states of the last step stand in for the next steps until the next rebuild.
  wrow_.assign(nm_ + 1, 0);
  for (std::size_t i = 0; i < nm_; ++i) {
    std::uint64_t w = 0;
    for (std::uint32_t p = row_[i]; p < row_[i + 1]; ++p) w += pairs_[p].state() != PairState::Open ? 4 : 1;
    wrow_[i + 1] = wrow_[i] + w;
  }
  // Gather lists: for every mobile sphere k, the pairs whose partner j is k, in pair order.
  // Outputs stay in pair order (out_[p]) so that each thread writes a contiguous block of its own
  // rows (grouped by j, the threads' writes would interleave in the same cache lines).
  jgoff_.assign(nm_ + 1, 0);
  for (const PairRec& r : pairs_)
    if (r.j < nm_) ++jgoff_[r.j + 1];
  for (std::size_t k = 0; k < nm_; ++k) jgoff_[k + 1] += jgoff_[k];
  jidx_.resize(jgoff_[nm_]);
  std::vector<std::uint32_t> fill(jgoff_.begin(), jgoff_.end() - 1);
  for (std::size_t p = 0; p < pairs_.size(); ++p)
    if (pairs_[p].j < nm_) jidx_[fill[pairs_[p].j]++] = static_cast<std::uint32_t>(p);
}

// Rows [ra, rb): pair forces, history update, sums on i in row order; force and torque on j stored.
// `flatten` inlines the contact law into the loop (GCC would otherwise call it out of line and
// return the whole ContactForce through memory).
[[gnu::flatten]] void DemSystem::force_rows(std::size_t ra, std::size_t rb, double dt_history, ThreadAcc& acc) {
  const std::uint32_t nm = static_cast<std::uint32_t>(nm_);
  const std::uint32_t* row = row_.data();
  PairRec* pairs = pairs_.data();
  PairOut* out = out_.data();
  const Vec3* x = x_.data();
  const Vec3* v = v_.data();
  const Vec3* w = w_.data();
  Vec3* f = f_.data();
  Vec3* t = t_.data();
  const double* mphys = mass_phys_.data();
  const PairProperties* params = params_.data();
  const Vec3 g = opt_.gravity;
  const Vec3 zero = Vec3::Zero();
  std::int64_t made = 0, lost = 0, to_slip = 0, to_stick = 0;
  double max_ov = acc.max_ov;
  for (std::size_t i = ra; i < rb; ++i) {
    const Vec3 xi = x[i], vi = v[i], wi = w[i];
    Vec3 fi = mphys[i] * g, ti = Vec3::Zero();
    for (std::uint32_t p = row[i]; p < row[i + 1]; ++p) {
      PairRec& pr = pairs[p];
      const std::uint32_t j = pr.j;
      const PairState before = pr.state();
      ContactHistory h{pr.spring, before == PairState::Slip};
      const PairProperties& pp = params[pr.param()];
      // Fixed partners never move: their velocity and spin are zero (not even loaded).
      const ContactForce c = j < nm ? contact::hertz_mindlin_step(pp, xi, x[j], vi, v[j], wi, w[j], dt_history, h)
                                    : contact::hertz_mindlin_step(pp, xi, x[j], vi, zero, wi, zero, dt_history, h);
      if (c.in_contact) {
        pr.spring = h.spring;
        const PairState now = h.sliding ? PairState::Slip : PairState::Stick;
        pr.set_state(now);
        made += before == PairState::Open;
        to_slip += before == PairState::Stick && now == PairState::Slip;
        to_stick += before == PairState::Slip && now == PairState::Stick;
        fi += c.force_on_i;
        ti += c.torque_on_i;
        PairOut& o = out[p];
        o.f = c.force_on_i;
        o.tj = c.torque_on_j;
        max_ov = std::max(max_ov, c.overlap);
      } else if (before != PairState::Open) {
        pr.spring.setZero();
        pr.set_state(PairState::Open);
        ++lost;
        out[p].f.setZero();
        out[p].tj.setZero();
      }
    }
    f[i] = fi;
    t[i] = ti;
  }
  acc.made += made;
  acc.lost += lost;
  acc.to_slip += to_slip;
  acc.to_stick += to_stick;
  acc.max_ov = max_ov;
}

// Adds to f_[k], t_[k] the pairs where k is the partner j, in pair order, then the walls (each
// sphere owns its wall histories, so this stays per sphere and thread-count independent).
inline void DemSystem::gather_j(std::size_t k, double dt_history) {
  Vec3 fk = f_[k], tk = t_[k];
  for (std::uint32_t e = jgoff_[k]; e < jgoff_[k + 1]; ++e) {
    const PairOut& o = out_[jidx_[e]];
    fk -= o.f;
    tk += o.tj;
  }
  const std::size_t nw = opt_.walls.size();
  for (std::size_t wi = 0; wi < nw; ++wi) {
    ContactHistory& h = wall_hist_[k * nw + wi];
    const ContactForce c = contact::hertz_mindlin_wall_step(wall_params_[wall_param_[k]], opt_.walls[wi], x_[k], v_[k],
                                                            w_[k], dt_history, h);
    if (c.in_contact) {
      fk += c.force_on_i;
      tk += c.torque_on_i;
    }
  }
  f_[k] = fk;
  t_[k] = tk;
}

void DemSystem::compute_forces(double dt_history) {
  ThreadAcc acc;
  force_rows(0, nm_, dt_history, acc);
  for (std::size_t k = 0; k < nm_; ++k) gather_j(k, dt_history);
  events_.contacts_made += acc.made;
  events_.contacts_lost += acc.lost;
  events_.stick_to_slip += acc.to_slip;
  events_.slip_to_stick += acc.to_stick;
  max_overlap_ = acc.max_ov;
}

void DemSystem::step(std::int64_t nsteps) {
  events_ = StepEvents{};
  if (nsteps <= 0) return;
  const double dt = dt_, h = 0.5 * dt_;
  const double limit2 = 0.25 * skin_ * skin_;
  const bool rotate = opt_.rotations == RotationMode::Free;
  const int nthreads = opt_.threads > 0 ? opt_.threads : omp_get_max_threads();
  const bool team = nthreads > 1 && pairs_.size() >= opt_.min_parallel_pairs;
  const bool parallel = team && (!opt_.adapt_threads || mode_.choose_parallel());
  const auto t_call = std::chrono::steady_clock::now();
  const std::size_t nm = nm_;
  // Per-thread slots (padded to a cache line each): largest squared displacement, accumulators.
  struct alignas(64) Slot {
    double maxd2 = 0;
    ThreadAcc acc;
  };
  std::vector<Slot> slots(static_cast<std::size_t>(std::max(nthreads, 1)));
  util::StepBarrier bar;

#pragma omp parallel num_threads(nthreads) if (parallel)
  {
    const std::size_t T = static_cast<std::size_t>(omp_get_num_threads());
    const std::size_t tid = static_cast<std::size_t>(omp_get_thread_num());
#pragma omp single
    bar.init(static_cast<std::uint32_t>(T), barrier_spins_);
    // (implicit barrier of single: the team size is known to every thread from here on)
    // Spheres [ka, kb) for the integration and the j-gathers; rows [ra, rb) (equal pair counts).
    const std::size_t ka = nm * tid / T, kb = nm * (tid + 1) / T;
    std::size_t ra = 0, rb = 0;
    auto split_rows = [&]() {
      auto at = [&](std::size_t q) -> std::size_t {
        if (q == 0) return 0;
        if (q == T) return nm;
        const std::uint64_t target = wrow_.back() * q / T;
        return static_cast<std::size_t>(std::lower_bound(wrow_.begin(), wrow_.end() - 1, target) - wrow_.begin());
      };
      ra = at(tid);
      rb = at(tid + 1);
    };
    split_rows();
    Slot& my = slots[tid];
    Vec3* x = x_.data();
    Vec3* v = v_.data();
    Vec3* w = w_.data();
    const Vec3* f = f_.data();
    const Vec3* t = t_.data();
    const Vec3* xb = xbuild_.data();
    const double* im = inv_m_.data();
    const double* ii = inv_i_.data();
    // Half-kick of sphere k with its stored force and torque, minus the background drag when on
    // (evaluated with the velocity before the kick: explicit, stable for dt/2 < τ).
    const double drag = opt_.drag_time > 0 ? h / opt_.drag_time : 0.0;
    const double spin_drag = drag + (opt_.spin_drag_time > 0 ? h / opt_.spin_drag_time : 0.0);
    const double* sd = sphere_drag_rate_.empty() ? nullptr : sphere_drag_rate_.data();
    auto kick = [&](std::size_t k) {
      const double own = sd ? h * sd[k] : 0.0;
      v[k] += (h * im[k]) * f[k] - (drag + own) * v[k];
      if (rotate) w[k] += (h * ii[k]) * t[k] - (spin_drag + own) * w[k];
    };
    // First half-kick and drift with the stored forces.
    double maxd2 = 0;
    for (std::size_t k = ka; k < kb; ++k) {
      kick(k);
      x[k] += dt * v[k];
      maxd2 = std::max(maxd2, (x[k] - xb[k]).squaredNorm());
    }
    my.maxd2 = maxd2;
    for (std::int64_t s = 0; s < nsteps; ++s) {
      bar.wait();
      double m2 = 0;
      for (std::size_t q = 0; q < T; ++q) m2 = std::max(m2, slots[q].maxd2);
      if (m2 > limit2) {  // every thread sees the same m2, so all of them enter
        if (tid == 0) rebuild();
        bar.wait();
        split_rows();
        xb = xbuild_.data();
      }
      my.acc.max_ov = 0;  // max overlap of this step only
      force_rows(ra, rb, dt, my.acc);
      bar.wait();
      const bool last = s + 1 == nsteps;
      maxd2 = 0;
      for (std::size_t k = ka; k < kb; ++k) {
        gather_j(k, dt);
        kick(k);
        if (!last) {  // next step's first half-kick and drift
          kick(k);
          x[k] += dt * v[k];
          maxd2 = std::max(maxd2, (x[k] - xb[k]).squaredNorm());
        }
      }
      my.maxd2 = maxd2;
    }
  }
  double max_ov = 0;
  for (const Slot& sl : slots) {
    events_.contacts_made += sl.acc.made;
    events_.contacts_lost += sl.acc.lost;
    events_.stick_to_slip += sl.acc.to_slip;
    events_.slip_to_stick += sl.acc.to_stick;
    max_ov = std::max(max_ov, sl.acc.max_ov);
  }
  max_overlap_ = max_ov;
  steps_ += nsteps;
  time_ = static_cast<double>(steps_) * dt_;
  if (parallel) barrier_spins_ = bar.spin_budget();
  if (team && opt_.adapt_threads)
    mode_.record(parallel, std::chrono::duration<double>(std::chrono::steady_clock::now() - t_call).count(), nsteps);
}

bool DemSystem::ModeChooser::choose_parallel() {
  if (per_step[1] == 0) return true;  // measure the team first
  const bool preferred = per_step[0] == 0 || per_step[1] <= per_step[0];
  probing = ++calls_since_probe >= probe_interval;
  if (probing) calls_since_probe = 0;
  return probing ? !preferred : preferred;
}

void DemSystem::ModeChooser::record(bool parallel, double seconds, std::int64_t steps) {
  const double c = seconds / static_cast<double>(steps);
  double& est = per_step[parallel ? 1 : 0];
  est = est == 0 ? c : 0.5 * (est + c);
  if (!probing) return;
  // A probe that confirms the preferred mode doubles the interval to the next one (up to kMaxProbe
  // calls); one that overturns it brings the probes back to every kMinProbe calls.
  const double other = per_step[parallel ? 0 : 1];
  probe_interval = other > 0 && est < other ? kMinProbe : std::min(kMaxProbe, 2 * probe_interval);
  probing = false;
}

double DemSystem::kinetic_energy() const {
  double e = 0;
  for (std::size_t k = 0; k < nm_; ++k) {
    e += 0.5 * v_[k].squaredNorm() / inv_m_[k];
    if (inv_i_[k] > 0) e += 0.5 * w_[k].squaredNorm() / inv_i_[k];
  }
  return e;
}

std::pair<double, double> DemSystem::kinetic_energy_of(std::size_t i) const {
  const std::size_t k = internal_of_[i];
  if (k >= nm_) return {0.0, 0.0};
  return {0.5 * v_[k].squaredNorm() / inv_m_[k], inv_i_[k] > 0 ? 0.5 * w_[k].squaredNorm() / inv_i_[k] : 0.0};
}

double DemSystem::elastic_energy() const {
  double e = 0;
  for (std::size_t p = 0; p < pairs_.size(); ++p) {
    const PairProperties& pr = params_[pairs_[p].param()];
    const double xi = pr.radius_i + pr.radius_j - (x_[pi_[p]] - x_[pairs_[p].j]).norm();
    if (xi <= 0) continue;
    const double sq = std::sqrt(xi);
    e += 0.4 * pr.kn * xi * xi * sq + 0.5 * pr.kt * sq * pairs_[p].spring.squaredNorm();
  }
  const std::size_t nw = opt_.walls.size();
  for (std::size_t k = 0; k < nm_ && nw > 0; ++k)
    for (std::size_t wi = 0; wi < nw; ++wi) {
      const PairProperties& pr = wall_params_[wall_param_[k]];
      Vec3 n;
      const double xi = pr.radius_i - opt_.walls[wi].gap(x_[k], n);
      if (xi <= 0) continue;
      const double sq = std::sqrt(xi);
      e += 0.4 * pr.kn * xi * xi * sq + 0.5 * pr.kt * sq * wall_hist_[k * nw + wi].spring.squaredNorm();
    }
  return e;
}

double DemSystem::gravitational_energy() const {
  double e = 0;
  for (std::size_t k = 0; k < nm_; ++k) e -= mass_phys_[k] * opt_.gravity.dot(x_[k]);
  return e;
}

DemSystem::StaticForces DemSystem::static_forces() const {
  // The kernel again at the current positions and springs with every velocity zero and dt = 0 — no
  // dashpot acts, no spring advances — plus the weight of the mobile spheres and the walls, likewise.
  StaticForces sf;
  sf.force.assign(n_, Vec3::Zero());
  sf.torque.assign(n_, Vec3::Zero());
  sf.pair_force.assign(pairs_.size(), 0.0);
  sf.at_threshold.assign(pairs_.size(), 0);
  for (std::size_t k = 0; k < nm_; ++k) sf.force[k] = mass_phys_[k] * opt_.gravity;
  const Vec3 zero = Vec3::Zero();
  for (std::size_t p = 0; p < pairs_.size(); ++p) {
    const PairState st = pairs_[p].state();
    if (st == PairState::Open) continue;
    ContactHistory h{pairs_[p].spring, st == PairState::Slip};
    const std::uint32_t a = pi_[p], b = pairs_[p].j;
    const ContactForce c =
        contact::hertz_mindlin_step(params_[pairs_[p].param()], x_[a], x_[b], zero, zero, zero, zero, 0.0, h);
    if (!c.in_contact) continue;
    sf.pair_force[p] = c.force_on_i.norm();
    sf.at_threshold[p] = at_slip_threshold(c.tangential_force.norm(), c.normal_force, params_[pairs_[p].param()].mu);
    sf.force[a] += c.force_on_i;
    sf.torque[a] += c.torque_on_i;
    sf.force[b] -= c.force_on_i;
    sf.torque[b] += c.torque_on_j;
  }
  const std::size_t nw = opt_.walls.size();
  for (std::size_t k = 0; k < nm_ && nw > 0; ++k)
    for (std::size_t wi = 0; wi < nw; ++wi) {
      ContactHistory h = wall_hist_[k * nw + wi];
      const ContactForce c =
          contact::hertz_mindlin_wall_step(wall_params_[wall_param_[k]], opt_.walls[wi], x_[k], zero, zero, 0.0, h);
      if (c.in_contact) {
        sf.force[k] += c.force_on_i;
        sf.torque[k] += c.torque_on_i;
      }
    }
  return sf;
}

Residuals DemSystem::residuals(ResidualForces which) const {
  Residuals r;
  double sum_fc = 0;
  const bool stat = which == ResidualForces::Static;
  // The static law's forces give the sliding count in both modes (the flag of contacts()).
  const StaticForces sf = static_forces();
  for (std::size_t p = 0; p < pairs_.size(); ++p) {
    const PairState st = pairs_[p].state();
    if (st == PairState::Open) continue;
    ++r.n_contacts;
    r.n_with_fixed += pairs_[p].j >= nm_;
    r.n_sliding += sf.at_threshold[p];
    sum_fc += stat ? sf.pair_force[p] : out_[p].f.norm();
  }
  const std::size_t nw = opt_.walls.size();
  for (std::size_t k = 0; k < nm_ && nw > 0; ++k)
    for (std::size_t wi = 0; wi < nw; ++wi) {
      Vec3 n;
      r.n_wall_contacts += wall_params_[wall_param_[k]].radius_i - opt_.walls[wi].gap(x_[k], n) > 0;
    }
  r.z_mean = static_cast<double>(2 * (r.n_contacts - r.n_with_fixed) + r.n_with_fixed) / static_cast<double>(nm_);
  r.mean_contact_force = r.n_contacts > 0 ? sum_fc / static_cast<double>(r.n_contacts) : 0.0;
  double maxf = 0, sumf = 0, maxt = 0;
  for (std::size_t k = 0; k < nm_; ++k) {
    const double fk = (stat ? sf.force[k] : f_[k]).norm();
    maxf = std::max(maxf, fk);
    sumf += fk;
    maxt = std::max(maxt, (stat ? sf.torque[k] : t_[k]).norm() / rad_[k]);
  }
  const double ref = r.mean_contact_force > 0 ? r.mean_contact_force : std::numeric_limits<double>::quiet_NaN();
  if (r.n_contacts == 0) {
    // No contact at all: the ratio is undefined; report +inf so that it can never pass a threshold.
    r.max_force_ratio = r.mean_force_ratio = r.max_torque_ratio = std::numeric_limits<double>::infinity();
    return r;
  }
  r.max_force_ratio = maxf / ref;
  r.mean_force_ratio = sumf / static_cast<double>(nm_) / ref;
  r.max_torque_ratio = maxt / ref;
  return r;
}

std::vector<SphereResidual> DemSystem::worst_spheres(std::size_t count) const {
  const StaticForces sf = static_forces();
  std::vector<int> contacts(nm_, 0), sliding(nm_, 0);
  double sum_fc = 0;
  std::int64_t n_fc = 0;
  for (std::size_t p = 0; p < pairs_.size(); ++p) {
    const PairState st = pairs_[p].state();
    if (st == PairState::Open) continue;
    sum_fc += sf.pair_force[p];
    ++n_fc;
    for (const std::uint32_t k : {pi_[p], pairs_[p].j})
      if (k < nm_) {
        ++contacts[k];
        sliding[k] += st == PairState::Slip;
      }
  }
  std::vector<SphereResidual> all;
  if (n_fc == 0) return all;
  const double ref = sum_fc / static_cast<double>(n_fc);
  all.reserve(nm_);
  for (std::size_t k = 0; k < nm_; ++k) {
    SphereResidual w;
    w.index = static_cast<Index>(packing_of_[k]);
    w.id = ids_[k];
    w.force_ratio = sf.force[k].norm() / ref;
    w.torque_ratio = sf.torque[k].norm() / (ref * rad_[k]);
    w.dynamic_force_ratio = f_[k].norm() / ref;
    w.contacts = contacts[k];
    w.sliding = sliding[k];
    w.speed = v_[k].norm();
    w.spin = w_[k].norm();
    all.push_back(w);
  }
  const auto worse = [](const SphereResidual& a, const SphereResidual& b) {
    return std::max(a.force_ratio, a.torque_ratio) > std::max(b.force_ratio, b.torque_ratio);
  };
  const std::size_t m = std::min(count, all.size());
  std::partial_sort(all.begin(), all.begin() + static_cast<std::ptrdiff_t>(m), all.end(), worse);
  all.resize(m);
  return all;
}

std::vector<ContactRecord> DemSystem::contacts(ResidualForces which) const {
  const bool stat = which == ResidualForces::Static;
  const Vec3 zero = Vec3::Zero();
  std::vector<ContactRecord> out;
  for (std::size_t p = 0; p < pairs_.size(); ++p) {
    const PairState st = pairs_[p].state();
    if (st == PairState::Open) continue;
    const PairProperties& pr = params_[pairs_[p].param()];
    // Re-evaluate the law at the current state without advancing the history (dt = 0).
    ContactHistory h{pairs_[p].spring, st == PairState::Slip};
    const std::uint32_t a = pi_[p], b = pairs_[p].j;
    const ContactForce c = stat ? contact::hertz_mindlin_step(pr, x_[a], x_[b], zero, zero, zero, zero, 0.0, h)
                                : contact::hertz_mindlin_step(pr, x_[a], x_[b], v_[a], v_[b], w_[a], w_[b], 0.0, h);
    if (!c.in_contact) continue;
    ContactRecord rec;
    std::uint32_t ia = packing_of_[a], ib = packing_of_[b];
    double sign = 1.0;
    rec.normal = c.normal;
    if (ia > ib) {  // records use packing indices with i < j; flip the frame so that n is from j to i
      std::swap(ia, ib);
      sign = -1.0;
      rec.normal = -c.normal;
    }
    rec.i = static_cast<Index>(ia);
    rec.j = static_cast<Index>(ib);
    rec.overlap = c.overlap;
    rec.normal_force = c.normal_force;
    rec.tangential_force = sign * c.tangential_force;
    const double cap = pr.mu * c.normal_force_elastic;
    rec.mobilisation = cap > 0 ? std::min(1.0, c.spring_force.norm() / cap) : (c.spring_force.norm() > 0 ? 1.0 : 0.0);
    rec.sliding = at_slip_threshold(rec, pr.mu);  // from the forces, not the integrator's slip state
    rec.with_fixed = a >= nm_ || b >= nm_;
    out.push_back(rec);
  }
  std::sort(out.begin(), out.end(), [](const ContactRecord& l, const ContactRecord& r) {
    return l.i != r.i ? l.i < r.i : l.j < r.j;
  });
  return out;
}

std::vector<DemSystem::HistoryRecord> DemSystem::contact_histories() const {
  std::vector<HistoryRecord> out;
  for (std::size_t p = 0; p < pairs_.size(); ++p) {
    const PairState st = pairs_[p].state();
    if (st == PairState::Open) continue;
    HistoryRecord h;
    std::uint32_t a = packing_of_[pi_[p]], b = packing_of_[pairs_[p].j];
    h.spring = pairs_[p].spring;
    if (a > b) {  // swapping i and j flips n and the relative displacement: ξ_t changes sign
      std::swap(a, b);
      h.spring = -h.spring;
    }
    h.i = static_cast<Index>(a);
    h.j = static_cast<Index>(b);
    h.sliding = st == PairState::Slip;
    out.push_back(h);
  }
  std::sort(out.begin(), out.end(), [](const HistoryRecord& l, const HistoryRecord& r) {
    return l.i != r.i ? l.i < r.i : l.j < r.j;
  });
  return out;
}

void DemSystem::set_springs(const std::vector<HistoryRecord>& springs) {
  for (const HistoryRecord& h : springs) {
    const bool in_range = h.i >= 0 && h.j >= 0 && static_cast<std::size_t>(h.i) < n_ && static_cast<std::size_t>(h.j) < n_;
    if (!in_range || h.i == h.j) throw InputError("explicit integrator: set_springs: bad sphere index");
    std::uint32_t a = internal_of_[h.i], b = internal_of_[h.j];
    Vec3 spring = h.spring;
    if (a > b) {  // the list's pair is (b, a): ξ_t changes sign with the order
      std::swap(a, b);
      spring = -spring;
    }
    if (a >= nm_) continue;  // two fixed spheres: never listed
    const auto first = pairs_.begin() + row_[a], last = pairs_.begin() + row_[a + 1];
    const auto it = std::lower_bound(first, last, b, [](const PairRec& r, std::uint32_t j) { return r.j < j; });
    if (it == last || it->j != b)
      throw InputError("explicit integrator: set_springs: spheres " + std::to_string(ids_[a]) + " and " +
                       std::to_string(ids_[b]) + " are not a listed pair");
    it->spring = spring;
    it->set_state(PairState::Stick);  // the kernel sets the state at the next evaluation
  }
  build_derived();  // the thread split weighs pairs in contact
  compute_forces(0.0);
  events_ = StepEvents{};
}

DemSystem::DashpotLimiterShare DemSystem::dashpot_limiter_share() const {
  DashpotLimiterShare share;
  std::vector<double> normal(nm_, 0.0), tangential(nm_, 0.0);  // the rows' sums of c (1 + [partner mobile])
  for (std::size_t p = 0; p < pairs_.size(); ++p) {
    if (pairs_[p].state() == PairState::Open) continue;
    const std::uint32_t i = pi_[p], j = pairs_[p].j;
    const double overlap = rad_[i] + rad_[j] - (x_[i] - x_[j]).norm();
    if (!(overlap > 0)) continue;
    const contact::DashpotCoefficients c = contact::dashpot_coefficients(params_[pairs_[p].param()], std::sqrt(overlap));
    ++share.contacts;
    share.normal_capped += c.normal_capped;
    share.tangential_capped += c.tangential_capped;
    const double both = j < nm_ ? 2.0 : 1.0;
    normal[i] += both * c.normal;
    tangential[i] += both * c.tangential;
    if (j < nm_) normal[j] += both * c.normal, tangential[j] += both * c.tangential;
  }
  for (std::size_t k = 0; k < nm_; ++k) {
    const double nk = dt_ * inv_m_[k] * normal[k];
    if (nk > share.normal_load) share.normal_load = nk, share.normal_load_id = ids_[k];
    share.tangential_load = std::max(share.tangential_load, 3.5 * dt_ * inv_m_[k] * tangential[k]);
  }
  return share;
}

StaticState DemSystem::static_state() const {
  StaticState s;
  s.ids.resize(n_);
  s.positions.resize(n_);
  s.initial_positions.resize(n_);
  s.radii.resize(n_);
  s.mobility.resize(n_);
  s.net_force.assign(n_, Vec3::Zero());
  s.net_torque.assign(n_, Vec3::Zero());
  for (std::size_t i = 0; i < n_; ++i) {
    const auto k = internal_of_[i];
    s.ids[i] = ids_[k];
    s.positions[i] = x_[k];
    s.initial_positions[i] = x0_[k];
    s.radii[i] = rad_[k];
    s.mobility[i] = k < nm_ ? Mobility::Mobile : Mobility::Fixed;
  }
  // Net forces of the static law (as contacts() reports them): the weight of each mobile sphere, the
  // contact forces, the walls; fixed spheres get the contact forces they receive (no gravity: they
  // are held).
  const StaticForces sf = static_forces();
  for (std::size_t k = 0; k < n_; ++k) {
    s.net_force[packing_of_[k]] = sf.force[k];
    s.net_torque[packing_of_[k]] = sf.torque[k];
  }
  s.contacts = contacts(ResidualForces::Static);
  s.diameter = diameter_;
  s.material = material_;
  s.gravity = opt_.gravity;
  s.route = "explicit";
  s.has_forces = true;
  return s;
}

}  // namespace packrelax::dem
