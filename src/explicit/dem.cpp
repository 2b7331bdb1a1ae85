#include "explicit/dem.hpp"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <istream>
#include <limits>
#include <numbers>
#include <numeric>
#include <ostream>

#include "geometry/neighbors.hpp"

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
  damping.validate();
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

std::uint32_t DemSystem::param_index(std::uint32_t i, std::uint32_t j) {
  const bool jfixed = j >= nm_;
  const auto key = std::make_tuple(rad_[i], rad_[j], jfixed);
  auto it = param_keys_.find(key);
  if (it != param_keys_.end()) return it->second;
  const double mref = material_.density * std::numbers::pi * diameter_ * diameter_ * diameter_ / 6.0;
  // Damping uses the (possibly scaled) inertial masses: the damping ratio is what the user asked.
  const double mi = mass_phys_[i] * opt_.mass_scaling;
  const double mj = jfixed ? std::numeric_limits<double>::infinity() : mass_phys_[j] * opt_.mass_scaling;
  contact::PairProperties pp = contact::pair_properties(material_, rad_[i], rad_[j], mi, mj, opt_.damping, mref);
  if (opt_.dashpot_stability > 0) {
    pp.max_normal_dashpot = opt_.dashpot_stability * pp.effective_mass / dt_;
    pp.gamma_t = std::min(pp.gamma_t, opt_.dashpot_stability * (2.0 / 7.0) * pp.effective_mass / dt_);
  }
  params_.push_back(pp);
  const auto idx = static_cast<std::uint32_t>(params_.size() - 1);
  param_keys_.emplace(key, idx);
  return idx;
}

void DemSystem::rebuild() {
  double rmax = 0;
  for (double r : rad_) rmax = std::max(rmax, r);
  const std::vector<NeighborPair> cand = find_pairs_within(x_, 2 * rmax + skin_);
  std::vector<std::uint32_t> ni, nj, np;
  std::vector<Vec3> ns;
  std::vector<std::uint8_t> nst;
  ni.reserve(cand.size());
  nj.reserve(cand.size());
  std::size_t old = 0;
  const std::size_t nold = pi_.size();
  for (const NeighborPair& c : cand) {
    const auto i = static_cast<std::uint32_t>(c.i), j = static_cast<std::uint32_t>(c.j);
    if (i >= nm_ && j >= nm_) continue;  // fixed–fixed: never listed
    if (c.distance >= rad_[i] + rad_[j] + skin_) continue;
    ni.push_back(i);
    nj.push_back(j);
    np.push_back(param_index(i, j));
    // Carry the history of a pair that was listed before (both lists sorted by (i, j)).
    while (old < nold && (pi_[old] < i || (pi_[old] == i && pj_[old] < j))) ++old;
    if (old < nold && pi_[old] == i && pj_[old] == j) {
      ns.push_back(spring_[old]);
      nst.push_back(state_[old]);
    } else {
      ns.push_back(Vec3::Zero());
      nst.push_back(0);
    }
  }
  // A contact that was listed but is no longer a candidate has opened (ξ ≤ 0 since it is beyond
  // R_i + R_j + skin): its history is dropped with it.
  pi_ = std::move(ni);
  pj_ = std::move(nj);
  pparam_ = std::move(np);
  spring_ = std::move(ns);
  state_ = std::move(nst);
  out_.assign(pi_.size(), PairOut{Vec3::Zero(), Vec3::Zero(), Vec3::Zero()});
  build_gather();
  xbuild_ = x_;
  ++rebuilds_;
}

void DemSystem::build_gather() {
  // Gather lists of the mobile spheres, in pair order.
  goff_.assign(nm_ + 1, 0);
  for (std::size_t p = 0; p < pi_.size(); ++p) {
    ++goff_[pi_[p] + 1];
    if (pj_[p] < nm_) ++goff_[pj_[p] + 1];
  }
  for (std::size_t k = 0; k < nm_; ++k) goff_[k + 1] += goff_[k];
  gent_.assign(goff_[nm_], 0);
  std::vector<std::uint32_t> fill(goff_.begin(), goff_.end() - 1);
  for (std::size_t p = 0; p < pi_.size(); ++p) {
    gent_[fill[pi_[p]]++] = static_cast<std::uint32_t>(2 * p);
    if (pj_[p] < nm_) gent_[fill[pj_[p]]++] = static_cast<std::uint32_t>(2 * p + 1);
  }
}

void DemSystem::compute_forces(double dt_history) {
  const std::int64_t np = static_cast<std::int64_t>(pi_.size());
  std::int64_t made = 0, lost = 0, to_slip = 0, to_stick = 0;
  double max_ov = 0;
  const int nthreads = opt_.threads > 0 ? opt_.threads : omp_get_max_threads();
  const bool parallel = nthreads > 1 && pi_.size() >= opt_.min_parallel_pairs;
  const std::uint32_t* pi = pi_.data();
  const std::uint32_t* pj = pj_.data();
  const std::uint32_t* pp = pparam_.data();
  const Vec3* x = x_.data();
  const Vec3* v = v_.data();
  const Vec3* w = w_.data();
  Vec3* spring = spring_.data();
  std::uint8_t* state = state_.data();
  PairOut* out = out_.data();
  const PairProperties* params = params_.data();
#pragma omp parallel for schedule(static) num_threads(nthreads) if (parallel) \
    reduction(+ : made, lost, to_slip, to_stick) reduction(max : max_ov)
  for (std::int64_t p = 0; p < np; ++p) {
    const std::uint32_t i = pi[p], j = pj[p];
    ContactHistory h{spring[p], state[p] == 2};
    const ContactForce c = contact::hertz_mindlin_step(params[pp[p]], x[i], x[j], v[i], v[j], w[i], w[j], dt_history, h);
    const std::uint8_t before = state[p];
    if (c.in_contact) {
      spring[p] = h.spring;
      const std::uint8_t now = h.sliding ? 2 : 1;
      state[p] = now;
      made += before == 0;
      to_slip += before == 1 && now == 2;
      to_stick += before == 2 && now == 1;
      out[p].f = c.force_on_i;
      out[p].ti = c.torque_on_i;
      out[p].tj = c.torque_on_j;
      max_ov = std::max(max_ov, c.overlap);
    } else if (before != 0) {
      spring[p].setZero();
      state[p] = 0;
      ++lost;
      out[p].f.setZero();
      out[p].ti.setZero();
      out[p].tj.setZero();
    }
  }
  events_.contacts_made += made;
  events_.contacts_lost += lost;
  events_.stick_to_slip += to_slip;
  events_.slip_to_stick += to_stick;
  max_overlap_ = max_ov;
  // Per-sphere sums in pair order (independent of the thread schedule).
  const std::int64_t nm = static_cast<std::int64_t>(nm_);
  const std::uint32_t* goff = goff_.data();
  const std::uint32_t* gent = gent_.data();
  Vec3* f = f_.data();
  Vec3* t = t_.data();
  const double* mphys = mass_phys_.data();
  const Vec3 g = opt_.gravity;
#pragma omp parallel for schedule(static) num_threads(nthreads) if (parallel)
  for (std::int64_t k = 0; k < nm; ++k) {
    Vec3 fk = mphys[k] * g, tk = Vec3::Zero();
    for (std::uint32_t e = goff[k]; e < goff[k + 1]; ++e) {
      const std::uint32_t code = gent[e];
      const PairOut& o = out[code >> 1];
      if (code & 1u) {
        fk -= o.f;
        tk += o.tj;
      } else {
        fk += o.f;
        tk += o.ti;
      }
    }
    f[k] = fk;
    t[k] = tk;
  }
}

void DemSystem::step(std::int64_t nsteps) {
  events_ = StepEvents{};
  const double h = 0.5 * dt_;
  const double limit2 = 0.25 * skin_ * skin_;
  const bool rotate = opt_.rotations == RotationMode::Free;
  for (std::int64_t s = 0; s < nsteps; ++s) {
    double maxd2 = 0;
    for (std::size_t k = 0; k < nm_; ++k) {
      v_[k] += (h * inv_m_[k]) * f_[k];
      if (rotate) w_[k] += (h * inv_i_[k]) * t_[k];
      x_[k] += dt_ * v_[k];
      maxd2 = std::max(maxd2, (x_[k] - xbuild_[k]).squaredNorm());
    }
    if (maxd2 > limit2) rebuild();
    compute_forces(dt_);
    for (std::size_t k = 0; k < nm_; ++k) {
      v_[k] += (h * inv_m_[k]) * f_[k];
      if (rotate) w_[k] += (h * inv_i_[k]) * t_[k];
    }
    ++steps_;
    time_ = static_cast<double>(steps_) * dt_;
  }
}

double DemSystem::kinetic_energy() const {
  double e = 0;
  for (std::size_t k = 0; k < nm_; ++k) {
    e += 0.5 * v_[k].squaredNorm() / inv_m_[k];
    if (inv_i_[k] > 0) e += 0.5 * w_[k].squaredNorm() / inv_i_[k];
  }
  return e;
}

double DemSystem::elastic_energy() const {
  double e = 0;
  for (std::size_t p = 0; p < pi_.size(); ++p) {
    const PairProperties& pr = params_[pparam_[p]];
    const double xi = pr.radius_i + pr.radius_j - (x_[pi_[p]] - x_[pj_[p]]).norm();
    if (xi <= 0) continue;
    const double sq = std::sqrt(xi);
    e += 0.4 * pr.kn * xi * xi * sq + 0.5 * pr.kt * sq * spring_[p].squaredNorm();
  }
  return e;
}

double DemSystem::gravitational_energy() const {
  double e = 0;
  for (std::size_t k = 0; k < nm_; ++k) e -= mass_phys_[k] * opt_.gravity.dot(x_[k]);
  return e;
}

Residuals DemSystem::residuals() const {
  Residuals r;
  double sum_fc = 0;
  for (std::size_t p = 0; p < pi_.size(); ++p) {
    if (state_[p] == 0) continue;
    ++r.n_contacts;
    r.n_with_fixed += pj_[p] >= nm_;
    r.n_sliding += state_[p] == 2;
    sum_fc += out_[p].f.norm();
  }
  r.z_mean = static_cast<double>(2 * (r.n_contacts - r.n_with_fixed) + r.n_with_fixed) / static_cast<double>(nm_);
  r.mean_contact_force = r.n_contacts > 0 ? sum_fc / static_cast<double>(r.n_contacts) : 0.0;
  double maxf = 0, sumf = 0, maxt = 0;
  for (std::size_t k = 0; k < nm_; ++k) {
    const double fk = f_[k].norm();
    maxf = std::max(maxf, fk);
    sumf += fk;
    maxt = std::max(maxt, t_[k].norm() / rad_[k]);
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

std::vector<ContactRecord> DemSystem::contacts() const {
  std::vector<ContactRecord> out;
  for (std::size_t p = 0; p < pi_.size(); ++p) {
    if (state_[p] == 0) continue;
    const PairProperties& pr = params_[pparam_[p]];
    // Re-evaluate the law at the current state without advancing the history (dt = 0).
    ContactHistory h{spring_[p], state_[p] == 2};
    const std::uint32_t a = pi_[p], b = pj_[p];
    const ContactForce c = contact::hertz_mindlin_step(pr, x_[a], x_[b], v_[a], v_[b], w_[a], w_[b], 0.0, h);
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
    rec.sliding = state_[p] == 2;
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
  for (std::size_t p = 0; p < pi_.size(); ++p) {
    if (state_[p] == 0) continue;
    HistoryRecord h;
    std::uint32_t a = packing_of_[pi_[p]], b = packing_of_[pj_[p]];
    h.spring = spring_[p];
    if (a > b) {  // swapping i and j flips n and the relative displacement: ξ_t changes sign
      std::swap(a, b);
      h.spring = -h.spring;
    }
    h.i = static_cast<Index>(a);
    h.j = static_cast<Index>(b);
    h.sliding = state_[p] == 2;
    out.push_back(h);
  }
  std::sort(out.begin(), out.end(), [](const HistoryRecord& l, const HistoryRecord& r) {
    return l.i != r.i ? l.i < r.i : l.j < r.j;
  });
  return out;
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
    if (k < nm_) {
      s.net_force[i] = f_[k];
      s.net_torque[i] = t_[k];
    }
  }
  // Fixed spheres: the contact forces they receive (no gravity: they are held).
  for (std::size_t p = 0; p < pi_.size(); ++p) {
    if (state_[p] == 0) continue;
    if (pj_[p] >= nm_) {
      s.net_force[packing_of_[pj_[p]]] -= out_[p].f;
      s.net_torque[packing_of_[pj_[p]]] += out_[p].tj;
    }
  }
  s.contacts = contacts();
  s.diameter = diameter_;
  s.material = material_;
  s.gravity = opt_.gravity;
  s.route = "explicit";
  s.has_forces = true;
  return s;
}

// ---- checkpoint -------------------------------------------------------------------------------------------
namespace {
constexpr char kMagic[8] = {'P', 'R', 'X', 'D', 'E', 'M', '0', '1'};

template <class T>
void put(std::ostream& o, const T& v) {
  o.write(reinterpret_cast<const char*>(&v), sizeof(T));
}
template <class T>
void get(std::istream& in, T& v) {
  in.read(reinterpret_cast<char*>(&v), sizeof(T));
  if (!in) throw InputError("checkpoint: truncated file");
}
template <class T>
void put_vec(std::ostream& o, const std::vector<T>& v) {
  const std::uint64_t n = v.size();
  put(o, n);
  o.write(reinterpret_cast<const char*>(v.data()), static_cast<std::streamsize>(n * sizeof(T)));
}
template <class T>
void get_vec(std::istream& in, std::vector<T>& v, std::uint64_t max_n) {
  std::uint64_t n = 0;
  get(in, n);
  if (n > max_n) throw InputError("checkpoint: corrupt array length");
  v.resize(n);
  in.read(reinterpret_cast<char*>(v.data()), static_cast<std::streamsize>(n * sizeof(T)));
  if (!in) throw InputError("checkpoint: truncated file");
}
}  // namespace

void DemSystem::save(std::ostream& o) const {
  o.write(kMagic, sizeof kMagic);
  put(o, static_cast<std::uint64_t>(n_));
  put(o, static_cast<std::uint64_t>(nm_));
  put(o, dt_);
  put(o, steps_);
  put(o, rebuilds_);
  put_vec(o, rad_);
  put_vec(o, x_);
  put_vec(o, x0_);
  put_vec(o, xbuild_);
  put_vec(o, v_);
  put_vec(o, w_);
  put_vec(o, f_);
  put_vec(o, t_);
  put_vec(o, pi_);
  put_vec(o, pj_);
  put_vec(o, spring_);
  put_vec(o, state_);
  put_vec(o, out_);
  if (!o) throw InputError("checkpoint: write failed");
}

void DemSystem::load(std::istream& in) {
  char magic[8];
  in.read(magic, sizeof magic);
  if (!in || std::memcmp(magic, kMagic, sizeof magic) != 0) throw InputError("checkpoint: not a packrelax DEM checkpoint");
  std::uint64_t n = 0, nm = 0;
  get(in, n);
  get(in, nm);
  if (n != n_ || nm != nm_)
    throw InputError("checkpoint: it holds " + std::to_string(n) + " spheres (" + std::to_string(nm) + " mobile), this run has " +
                     std::to_string(n_) + " (" + std::to_string(nm_) + ")");
  double dt = 0;
  get(in, dt);
  if (dt != dt_) throw InputError("checkpoint: time step " + std::to_string(dt) + " s differs from this run's " + std::to_string(dt_));
  get(in, steps_);
  get(in, rebuilds_);
  std::vector<double> rad;
  get_vec(in, rad, n_);
  if (rad != rad_) throw InputError("checkpoint: sphere radii differ from this run's");
  const std::uint64_t big = std::uint64_t(1) << 40;
  get_vec(in, x_, n_);
  get_vec(in, x0_, n_);
  get_vec(in, xbuild_, n_);
  get_vec(in, v_, n_);
  get_vec(in, w_, n_);
  get_vec(in, f_, n_);
  get_vec(in, t_, n_);
  get_vec(in, pi_, big);
  get_vec(in, pj_, big);
  get_vec(in, spring_, big);
  get_vec(in, state_, big);
  get_vec(in, out_, big);
  if (x_.size() != n_ || pj_.size() != pi_.size() || spring_.size() != pi_.size() || state_.size() != pi_.size() ||
      out_.size() != pi_.size())
    throw InputError("checkpoint: inconsistent arrays");
  for (std::size_t p = 0; p < pi_.size(); ++p)
    if (pi_[p] >= n_ || pj_[p] >= n_ || pi_[p] >= pj_[p]) throw InputError("checkpoint: corrupt pair list");
  // Rebuild the derived arrays (parameter indices, gather lists) for the loaded list.
  pparam_.resize(pi_.size());
  for (std::size_t p = 0; p < pi_.size(); ++p) pparam_[p] = param_index(pi_[p], pj_[p]);
  build_gather();
  time_ = static_cast<double>(steps_) * dt_;
  events_ = StepEvents{};
}

}  // namespace packrelax::dem
