#include "analysis/forces.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace packrelax::analysis {

BinStats bin_by(const std::vector<double>& key, const std::vector<double>& val, int bins) {
  BinStats b;
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (std::size_t k = 0; k < key.size(); ++k)
    if (std::isfinite(key[k]) && std::isfinite(val[k])) {
      lo = std::min(lo, key[k]);
      hi = std::max(hi, key[k]);
    }
  if (!(hi >= lo)) return b;
  const double w = hi > lo ? (hi - lo) / bins : 1.0;
  std::vector<double> sk(bins, 0), sv(bins, 0), sv2(bins, 0), n(bins, 0);
  for (std::size_t k = 0; k < key.size(); ++k) {
    if (!(std::isfinite(key[k]) && std::isfinite(val[k]))) continue;
    const int i = std::clamp(static_cast<int>((key[k] - lo) / w), 0, bins - 1);
    sk[i] += key[k];
    sv[i] += val[k];
    sv2[i] += val[k] * val[k];
    n[i] += 1;
  }
  for (int i = 0; i < bins; ++i) {
    if (n[i] == 0) continue;
    const double m = sv[i] / n[i];
    b.key_mean.push_back(sk[i] / n[i]);
    b.val_mean.push_back(m);
    b.val_std.push_back(n[i] > 1 ? std::sqrt(std::max(0.0, (sv2[i] - n[i] * m * m) / (n[i] - 1))) : 0.0);
    b.count.push_back(n[i]);
  }
  return b;
}

namespace {
struct MeanStd {
  double s = 0, s2 = 0, n = 0;
  void add(double v) {
    s += v;
    s2 += v * v;
    n += 1;
  }
  double mean() const { return n > 0 ? s / n : std::nan(""); }
  double std() const { return n > 1 ? std::sqrt(std::max(0.0, (s2 - n * mean() * mean()) / (n - 1))) : 0.0; }
};

// Two bin_by's on the same key, merged into one table (both share the binning of `key`).
void add_binned(Table& t, const std::vector<double>& key, const std::vector<double>& a, const std::vector<double>& b,
                int bins) {
  // Same key filter for both value columns: only entries where all three are finite.
  std::vector<double> k2, a2, b2;
  for (std::size_t i = 0; i < key.size(); ++i)
    if (std::isfinite(key[i]) && std::isfinite(a[i]) && std::isfinite(b[i])) {
      k2.push_back(key[i]);
      a2.push_back(a[i]);
      b2.push_back(b[i]);
    }
  const BinStats sa = bin_by(k2, a2, bins), sb = bin_by(k2, b2, bins);
  for (std::size_t i = 0; i < sa.count.size(); ++i)
    t.rows.push_back({sa.key_mean[i], sa.count[i], sa.val_mean[i], sa.val_std[i], sb.val_mean[i], sb.val_std[i]});
}
}  // namespace

ForceTables force_tables(const ForceInput& in, const ForceOptions& opt) {
  ForceTables out;
  const auto& x = *in.positions;
  const auto& contacts = *in.contacts;
  const auto& scope = *in.in_scope;
  const auto& list = *in.analysed_list;
  const double gnorm = in.gravity.norm();
  const Vec3 up = gnorm > 0 ? Vec3(-in.gravity / gnorm) : Vec3(0, 0, 1);

  double h_top = -std::numeric_limits<double>::infinity(), h_bot = -h_top;
  for (Index i : list) {
    h_top = std::max(h_top, x[i].dot(up));
    h_bot = std::min(h_bot, x[i].dot(up));
  }
  const int L = opt.depth_layers;
  const double thick = h_top > h_bot ? (h_top - h_bot) / L : 1.0;
  const auto layer_of = [&](double h) { return std::clamp(static_cast<int>((h_top - h) / thick), 0, L - 1); };

  std::vector<MeanStd> layer_f(L);
  MeanStd all_f;
  std::vector<double> ftot(x.size(), 0.0);
  for (std::size_t c = 0; c < contacts.size(); ++c) {
    if (!scope[c]) continue;
    const auto& k = contacts[c];
    all_f.add(k.normal_force);
    layer_f[layer_of(0.5 * (x[k.i] + x[k.j]).dot(up))].add(k.normal_force);
    ftot[k.i] += k.normal_force;
    ftot[k.j] += k.normal_force;
  }
  const double fmean = all_f.mean();
  out.mean_normal_force = fmean;
  std::vector<double> layer_mean(L);
  for (int l = 0; l < L; ++l) layer_mean[l] = layer_f[l].n > 0 ? layer_f[l].mean() : fmean;

  // F_n distributions.
  {
    Table& t = out.distribution;
    t.name = "force_distribution";
    t.description = "pdf of F_n/<F_n> (global) and of F_n/<F_n>_layer (layer), contacts in scope";
    t.columns = {"f", "pdf_global", "pdf_layer"};
    const double w = opt.force_max / opt.force_bins;
    std::vector<double> hg(opt.force_bins, 0), hl(opt.force_bins, 0);
    for (std::size_t c = 0; c < contacts.size(); ++c) {
      if (!scope[c]) continue;
      const auto& k = contacts[c];
      const double fg = k.normal_force / fmean;
      const double fl = k.normal_force / layer_mean[layer_of(0.5 * (x[k.i] + x[k.j]).dot(up))];
      if (fg >= 0 && fg < opt.force_max) hg[static_cast<int>(fg / w)] += 1;
      if (fl >= 0 && fl < opt.force_max) hl[static_cast<int>(fl / w)] += 1;
    }
    for (int b = 0; b < opt.force_bins; ++b)
      t.rows.push_back({(b + 0.5) * w, hg[b] / (all_f.n * w), hl[b] / (all_f.n * w)});
  }

  // Per analysed sphere: layer, totals.
  std::vector<double> fg(list.size()), fl(list.size()), pg(list.size()), pl(list.size()), zd(list.size());
  std::vector<MeanStd> layer_z(L);
  for (std::size_t a = 0; a < list.size(); ++a) {
    const Index i = list[a];
    const int l = layer_of(x[i].dot(up));
    layer_z[l].add((*in.z)[a]);
    zd[a] = (*in.z)[a];
    fg[a] = ftot[i] / fmean;
    fl[a] = ftot[i] / layer_mean[l];
    const double area = (*in.cell_area)[a];
    pg[a] = fg[a] / area;  // area in d²: × d² already applied
    pl[a] = fl[a] / area;
  }
  {
    Table& t = out.depth_profile;
    t.name = "depth_profile";
    t.description = "per depth layer (depth from the top analysed centre, in d): contacts per sphere and F_n/<F_n>";
    t.columns = {"layer", "depth", "spheres", "z_mean", "z_std", "contacts", "fn_mean", "fn_std"};
    for (int l = 0; l < L; ++l)
      t.rows.push_back({double(l), (l + 0.5) * thick, layer_z[l].n, layer_z[l].mean(), layer_z[l].std(), layer_f[l].n,
                        layer_f[l].mean() / fmean, layer_f[l].std() / fmean});
  }
  {
    Table& t = out.force_vs_z;
    t.name = "force_vs_z";
    t.description = "total normal force on a sphere against its contact number, rescaled by <F_n> (global, layer)";
    t.columns = {"z", "spheres", "ftot_global_mean", "ftot_global_std", "ftot_layer_mean", "ftot_layer_std"};
    int zmax = 0;
    for (double v : zd) zmax = std::max(zmax, static_cast<int>(v));
    std::vector<MeanStd> g(zmax + 1), l(zmax + 1);
    for (std::size_t a = 0; a < list.size(); ++a) {
      g[static_cast<int>(zd[a])].add(fg[a]);
      l[static_cast<int>(zd[a])].add(fl[a]);
    }
    for (int z = 0; z <= zmax; ++z)
      if (g[z].n > 0) t.rows.push_back({double(z), g[z].n, g[z].mean(), g[z].std(), l[z].mean(), l[z].std()});
  }
  out.force_vs_phi.name = "force_vs_phi";
  out.force_vs_phi.description = "total normal force on a sphere (rescaled) in bins of local phi = V_s/V";
  out.force_vs_phi.columns = {"phi_local", "spheres", "ftot_global_mean", "ftot_global_std", "ftot_layer_mean",
                              "ftot_layer_std"};
  add_binned(out.force_vs_phi, *in.local_phi, fg, fl, opt.volume_bins);
  out.pressure_vs_volume.name = "pressure_vs_volume";
  out.pressure_vs_volume.description = "pressure F_tot/A x d^2/<F_n> in bins of Voronoi volume (d^3)";
  out.pressure_vs_volume.columns = {"volume", "spheres", "p_global_mean", "p_global_std", "p_layer_mean",
                                    "p_layer_std"};
  add_binned(out.pressure_vs_volume, *in.cell_volume, pg, pl, opt.volume_bins);
  return out;
}

}  // namespace packrelax::analysis
