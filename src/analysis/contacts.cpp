#include "analysis/contacts.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>

#include "model/slip_threshold.hpp"

namespace packrelax::analysis {

double isostatic_z(double q) { return 12.0 / (3.0 - q); }

SlipFraction slip_fraction(const std::vector<ContactRecord>& contacts, const std::vector<char>& in_scope,
                           double mu, double epsilon) {
  SlipFraction s;
  for (std::size_t c = 0; c < contacts.size(); ++c) {
    if (!in_scope[c]) continue;
    const auto& k = contacts[c];
    if (!(k.normal_force > 0)) {
      ++s.skipped;
      continue;
    }
    ++s.contacts;
    s.at_threshold += at_slip_threshold(k, mu, epsilon);
  }
  s.q = s.contacts ? double(s.at_threshold) / double(s.contacts) : std::nan("");
  return s;
}

Table slip_fraction_scan(const std::vector<ContactRecord>& contacts, const std::vector<char>& in_scope, double mu,
                         const std::vector<double>& epsilons) {
  Table t;
  t.name = "q_scan";
  t.description = "q(eps): fraction of contacts in scope with |F_t| >= mu F_n (1 - eps), F_n > 0";
  t.columns = {"epsilon", "q", "at_threshold", "contacts"};
  for (double e : epsilons) {
    const SlipFraction s = slip_fraction(contacts, in_scope, mu, e);
    t.rows.push_back({e, s.q, double(s.at_threshold), double(s.contacts)});
  }
  return t;
}

std::vector<double> default_q_epsilon_scan() {
  std::vector<double> e{0.0};
  for (int k = -64; k <= -4; ++k) e.push_back(std::pow(10.0, k / 4.0));
  e.push_back(0.2);
  e.push_back(0.5);
  return e;
}

void ClusterOptions::validate() const {
  if (!(l_min > 0 && l_max >= l_min && l_step > 0 && std::isfinite(l_max)))
    throw InputError("l* grid: need 0 < l_min ≤ l_max and l_step > 0 (in d)");
  if ((l_max - l_min) / l_step > 10000) throw InputError("l* grid: more than 10000 edge lengths");
  if (offsets < 1 || offsets > 1000) throw InputError("l* grid: offsets must be in 1..1000");
}

Table internal_contact_curve(const std::vector<Vec3>& positions, const std::vector<char>& analysed,
                             const std::vector<std::pair<Index, Index>>& pairs, const ClusterOptions& opt) {
  opt.validate();
  Table t;
  t.name = "lstar_curve";
  t.description = "mean internal-internal contacts per sphere in cubic cells of edge l, averaged over grid offsets";
  t.columns = {"l", "z_internal", "z_internal_std", "cells", "spheres_per_cell"};
  std::vector<Vec3> pts;
  std::vector<Index> local(positions.size(), -1);
  for (std::size_t i = 0; i < positions.size(); ++i)
    if (analysed[i]) {
      local[i] = static_cast<Index>(pts.size());
      pts.push_back(positions[i]);
    }
  if (pts.size() < 5) return t;
  HullPlanes region;
  try {
    region = convex_hull_planes(pts);
  } catch (const InputError&) {
    return t;  // flat region: no cube fits
  }
  Vec3 lo = pts[0], hi = pts[0];
  for (const auto& p : pts) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  std::vector<std::pair<Index, Index>> lp;
  for (const auto& [i, j] : pairs)
    if (local[i] >= 0 && local[j] >= 0) lp.emplace_back(local[i], local[j]);
  const double tol = 1e-9 * std::max(1.0, (hi - lo).norm());
  // R₃ low-discrepancy offsets (Roberts): α = (1/g, 1/g², 1/g³), g⁴ = g + 1.
  const double g = 1.22074408460575947536;
  const Vec3 a(1.0 / g, 1.0 / (g * g), 1.0 / (g * g * g));
  const int nl = static_cast<int>(std::floor((opt.l_max - opt.l_min) / opt.l_step + 1e-9)) + 1;
  std::vector<std::int64_t> cell(pts.size());
  for (int il = 0; il < nl; ++il) {
    const double l = opt.l_min + il * opt.l_step;
    std::vector<double> zs;
    double cells_sum = 0, spheres_sum = 0;
    for (int k = 0; k < opt.offsets; ++k) {
      Vec3 frac = double(k + 1) * a;  // (k+1)α mod 1: irrational, never on a lattice plane
      for (int c = 0; c < 3; ++c) frac[c] -= std::floor(frac[c]);
      const Vec3 origin = lo - Vec3::Constant(l) + frac * l;
      std::array<std::int64_t, 3> dim{};
      for (int c = 0; c < 3; ++c) dim[c] = static_cast<std::int64_t>(std::floor((hi[c] - origin[c]) / l)) + 1;
      const std::int64_t ncell = dim[0] * dim[1] * dim[2];
      std::vector<double> n_in(ncell, 0.0), c_in(ncell, 0.0);
      for (std::size_t p = 0; p < pts.size(); ++p) {
        std::array<std::int64_t, 3> ix{};
        for (int c = 0; c < 3; ++c)
          ix[c] = std::clamp<std::int64_t>(static_cast<std::int64_t>(std::floor((pts[p][c] - origin[c]) / l)), 0,
                                           dim[c] - 1);
        cell[p] = (ix[2] * dim[1] + ix[1]) * dim[0] + ix[0];
        n_in[cell[p]] += 1.0;
      }
      for (const auto& [i, j] : lp)
        if (cell[i] == cell[j]) c_in[cell[i]] += 1.0;
      double sn = 0, sc = 0, cells = 0;
      for (std::int64_t c = 0; c < ncell; ++c) {
        if (n_in[c] == 0) continue;
        const std::int64_t ix = c % dim[0], iy = (c / dim[0]) % dim[1], iz = c / (dim[0] * dim[1]);
        const Vec3 c0 = origin + l * Vec3(double(ix), double(iy), double(iz));
        bool inside = true;
        for (int m = 0; m < 8 && inside; ++m) {
          const Vec3 corner = c0 + l * Vec3(m & 1, (m >> 1) & 1, (m >> 2) & 1);
          inside = region.depth(corner) >= -tol;
        }
        if (!inside) continue;
        sn += n_in[c];
        sc += c_in[c];
        cells += 1;
      }
      if (sn > 0) {
        zs.push_back(2.0 * sc / sn);
        cells_sum += cells;
        spheres_sum += sn;
      }
    }
    if (zs.empty()) break;  // no cube of this edge fits inside the region; larger ones won't either
    double mean = 0, var = 0;
    for (double z : zs) mean += z;
    mean /= double(zs.size());
    for (double z : zs) var += (z - mean) * (z - mean);
    const double sd = zs.size() > 1 ? std::sqrt(var / double(zs.size() - 1)) : 0.0;
    t.rows.push_back({l, mean, sd, cells_sum / double(zs.size()), spheres_sum / std::max(cells_sum, 1.0)});
  }
  return t;
}

const char* to_string(LStarStatus s) {
  switch (s) {
    case LStarStatus::Found: return "found";
    case LStarStatus::AtMinimum: return "at_or_below_l_min";
    case LStarStatus::NotReached: return "not_reached";
    case LStarStatus::Unavailable: return "unavailable";
  }
  return "?";
}

LStar critical_cluster_size(const Table& curve, double z_iso) {
  LStar out;
  out.value = std::numeric_limits<double>::quiet_NaN();
  if (curve.empty() || !std::isfinite(z_iso)) return out;
  const auto l = curve.column("l"), z = curve.column("z_internal");
  out.status = LStarStatus::NotReached;
  for (std::size_t k = 0; k < l.size(); ++k) {
    if (!(z[k] >= z_iso)) continue;
    if (k == 0) {
      out.value = l[0];
      out.status = LStarStatus::AtMinimum;
    } else {
      const double t = (z_iso - z[k - 1]) / (z[k] - z[k - 1]);
      out.value = l[k - 1] + t * (l[k] - l[k - 1]);
      out.status = LStarStatus::Found;
    }
    return out;
  }
  return out;
}

}  // namespace packrelax::analysis
