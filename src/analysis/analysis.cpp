#include "analysis/analysis.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>

#include "analysis/forces.hpp"
#include "geometry/neighbors.hpp"

namespace packrelax::analysis {

const char* to_string(SelectionRule s) {
  switch (s) {
    case SelectionRule::Auto: return "auto";
    case SelectionRule::Mobile: return "mobile";
    case SelectionRule::HullMargin: return "hull_margin";
  }
  return "?";
}
const char* to_string(ContactSource s) {
  switch (s) {
    case ContactSource::Auto: return "auto";
    case ContactSource::Recorded: return "recorded";
    case ContactSource::Geometric: return "geometric";
  }
  return "?";
}

namespace {
void require(bool ok, const std::string& what) {
  if (!ok) throw InputError("analysis options: " + what);
}
bool finite_pos(double v) { return std::isfinite(v) && v > 0; }
}  // namespace

void AnalysisOptions::validate() const {
  require(std::isfinite(margin) && margin >= 0, "margin must be a finite length ≥ 0 (in d)");
  require(std::isfinite(mobile_margin) && mobile_margin >= 0, "mobile_margin must be ≥ 0 (in d)");
  require(std::isfinite(geometric_contact_tolerance) && geometric_contact_tolerance > -1.0,
          "geometric_contact_tolerance must be finite and > −1 (in d)");
  require(std::isfinite(q_epsilon) && q_epsilon >= 0 && q_epsilon < 1, "q_epsilon must lie in [0, 1)");
  for (double e : q_epsilon_scan) require(std::isfinite(e) && e >= 0 && e < 1, "q_epsilon_scan values must lie in [0, 1)");
  cluster.validate();
  require(finite_pos(gr_bin) && finite_pos(gr_r_max) && gr_r_max > 2 * gr_bin, "need 0 < 2 gr_bin < gr_r_max");
  require(gr_r_max / gr_bin <= 1e6, "g(r) has more than 1e6 bins");
  require(std::isfinite(gr_norm_r_min) && gr_norm_r_min >= 0 && gr_norm_r_min < gr_r_max,
          "gr_norm_r_min must lie in [0, gr_r_max)");
  require(finite_pos(zr_r_max) && zr_r_max >= 1.0 + power_law.x_max,
          "zr_r_max must cover the power-law range (≥ 1 + power_law.x_max)");
  require(zr_r_max >= 1.0 + gz_curve_x_max + 0.5 - 1e-12 || zr_r_max >= 1.5,
          "zr_r_max must be ≥ 1.5 d for g_z");
  require(finite_pos(zr_step) && zr_r_max / zr_step <= 1e7, "zr_step must be > 0 (≤ 1e7 points)");
  require(std::isfinite(gz_x_probe) && gz_x_probe >= 0 && gz_x_probe <= 0.5, "gz_x_probe must lie in [0, 0.5] d");
  require(std::isfinite(gz_x_window) && gz_x_window >= 0 && gz_x_window <= 0.5, "gz_x_window must lie in [0, 0.5] d");
  require(std::isfinite(gz_curve_x_max) && gz_curve_x_max >= 0 && 1.0 + gz_curve_x_max <= zr_r_max,
          "gz_curve_x_max must be ≥ 0 and 1 + gz_curve_x_max ≤ zr_r_max");
  require(finite_pos(gz_curve_step) && gz_curve_x_max / gz_curve_step <= 1e7, "gz_curve_step must be > 0");
  power_law.validate();
  require(std::isfinite(erf_r_min) && erf_r_min > 0 && erf_r_min < 1, "erf_r_min must lie in (0, 1) d");
  require(finite_pos(erf_step) && (1 - erf_r_min) / erf_step >= 5, "erf_step must give ≥ 5 points below d");
  require(volume_bins >= 1 && volume_bins <= 100000, "volume_bins must be in 1..100000");
  require(depth_layers >= 1 && depth_layers <= 100000, "depth_layers must be in 1..100000");
  require(force_bins >= 1 && force_bins <= 1000000, "force_bins must be in 1..1e6");
  require(finite_pos(force_max), "force_max must be > 0");
}

std::vector<const Table*> AnalysisResult::tables() const {
  std::vector<const Table*> out;
  for (const Table* t : {&gr_table, &zr, &gz.curve, &dzdr_table, &erf_curve, &pz_table, &z_vs_phi, &q_scan_table, &lstar_curve,
                         &force_distribution, &depth_profile, &force_vs_z, &force_vs_phi, &pressure_vs_volume})
    if (!t->empty()) out.push_back(t);
  return out;
}

namespace {

class Stopwatch {
 public:
  explicit Stopwatch(std::vector<StageTime>& sink) : sink_(sink), t0_(std::chrono::steady_clock::now()) {}
  void lap(const std::string& stage) {
    const auto t = std::chrono::steady_clock::now();
    sink_.push_back({stage, std::chrono::duration<double>(t - t0_).count()});
    t0_ = t;
  }

 private:
  std::vector<StageTime>& sink_;
  std::chrono::steady_clock::time_point t0_;
};

void check_state(const StaticState& s) {
  const std::size_t n = s.size();
  if (n < 5) throw InputError("analysis: the state has " + std::to_string(n) + " spheres (need ≥ 5)");
  if (!(std::isfinite(s.diameter) && s.diameter > 0)) throw InputError("analysis: state diameter must be > 0");
  if (!s.radii.empty() && s.radii.size() != n) throw InputError("analysis: radii must be empty or one per sphere");
  if (!s.mobility.empty() && s.mobility.size() != n)
    throw InputError("analysis: mobility must be empty or one per sphere");
  for (const auto& c : s.contacts)
    if (c.i < 0 || c.j < 0 || std::size_t(c.i) >= n || std::size_t(c.j) >= n || c.i == c.j)
      throw InputError("analysis: contact (" + std::to_string(c.i) + ", " + std::to_string(c.j) +
                       ") does not name two distinct spheres of the state");
}

// The working data of one analysis, shared by its stages: positions and radii in units of d, the
// selection, and the contacts of the state (recorded or geometric) with their scope.
struct Scene {
  const StaticState& state;
  const AnalysisOptions& options;
  std::vector<Vec3> x;
  std::vector<double> rad;
  std::vector<char> is_an;                      // analysed sphere
  double sum_vs = 0;                            // total volume of the analysed spheres with a bounded cell
  ContactSource src = ContactSource::Auto;      // the contact source used
  std::vector<std::pair<Index, Index>> pairs;   // all contacts of the state (recorded or geometric)
  std::vector<char> contact_in_scope;           // a contact touching an analysed sphere
  bool forces = false;                          // recorded contacts with forces: q, z_iso, force tables
};

// Positions and radii in units of d; counts of the state.
Scene make_scene(const StaticState& state, const AnalysisOptions& options, AnalysisResult& R) {
  Scene S{state, options, {}, {}, {}, 0.0, ContactSource::Auto, {}, {}, false};
  const std::size_t n = state.size();
  const double d = state.diameter;
  R.route = state.route;
  R.has_forces = state.has_forces;
  R.diameter = d;
  R.n_total = n;
  for (auto m : state.mobility) (m == Mobility::Fixed ? R.n_fixed : R.n_mobile) += 1;
  if (state.mobility.empty()) R.n_mobile = n;
  S.x.resize(n);
  S.rad.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    if (!state.positions[i].allFinite()) throw InputError("analysis: position " + std::to_string(i) + " is not finite");
    S.x[i] = state.positions[i] / d;
    S.rad[i] = state.radii.empty() ? 0.5 : state.radii[i] / d;
  }
  return S;
}

// --- hull depth and selection ----------------------------------------------------------------
void compute_depth(Scene& S, AnalysisResult& R) {
  const HullPlanes hull = convex_hull_planes(S.x);
  R.depth.resize(S.x.size());
  for (std::size_t i = 0; i < S.x.size(); ++i) R.depth[i] = hull.depth(S.x[i]);
}

void select_spheres(Scene& S, AnalysisResult& R) {
  const StaticState& state = S.state;
  const AnalysisOptions& options = S.options;
  const std::size_t n = S.x.size();
  SelectionRule rule = options.selection;
  if (rule == SelectionRule::Auto) rule = R.n_fixed > 0 ? SelectionRule::Mobile : SelectionRule::HullMargin;
  if (rule == SelectionRule::Mobile && R.n_fixed == 0 && !state.mobility.empty() && options.mobile_margin > 0)
    R.warnings.push_back("mobile_margin ignored: the state has no fixed sphere");
  R.selection_used = rule;
  S.is_an.assign(n, 0);
  if (rule == SelectionRule::Mobile) {
    std::vector<double> dist_fixed(n, std::numeric_limits<double>::infinity());
    if (options.mobile_margin > 0 && R.n_fixed > 0) {
      const double cut = 1.0 + options.mobile_margin;
      for (const auto& p : find_pairs_within(S.x, cut)) {
        const bool fi = state.mobility[p.i] == Mobility::Fixed, fj = state.mobility[p.j] == Mobility::Fixed;
        if (fj) dist_fixed[p.i] = std::min(dist_fixed[p.i], p.distance);
        if (fi) dist_fixed[p.j] = std::min(dist_fixed[p.j], p.distance);
      }
    }
    for (std::size_t i = 0; i < n; ++i) {
      const bool mobile = state.mobility.empty() || state.mobility[i] == Mobility::Mobile;
      S.is_an[i] = mobile && (options.mobile_margin <= 0 || dist_fixed[i] >= 1.0 + options.mobile_margin);
    }
  } else {
    for (std::size_t i = 0; i < n; ++i) S.is_an[i] = R.depth[i] >= options.margin;
  }
  for (std::size_t i = 0; i < n; ++i)
    if (S.is_an[i]) R.analysed.push_back(static_cast<Index>(i));
  R.n = R.analysed.size();
  if (R.n == 0)
    throw InputError(std::string("analysis: no sphere selected (rule ") + to_string(rule) + ", margin " +
                     std::to_string(options.margin) + " d): the packing is too small for the margin");
}

// --- Voronoi ---------------------------------------------------------------------------------
void voronoi_volumes(Scene& S, AnalysisResult& R) {
  const VoronoiCells cells =
      compute_cells(S.x, S.state.radii.empty() ? std::vector<double>{} : S.rad, S.is_an, S.options.cell_kind);
  R.cell_kind_used = cells.kind_used;
  double sum_v = 0;
  std::size_t unbounded = 0;
  for (Index i : R.analysed) {
    const double vs = 4.0 / 3.0 * std::numbers::pi * S.rad[i] * S.rad[i] * S.rad[i];
    if (cells.status[i] == CellStatus::Bounded) {
      R.cell_volume.push_back(cells.volume[i]);
      R.cell_area.push_back(cells.surface_area[i]);
      R.local_phi.push_back(vs / cells.volume[i]);
      S.sum_vs += vs;
      sum_v += cells.volume[i];
      ++R.n_cells_bounded;
    } else {
      ++unbounded;
      R.cell_volume.push_back(std::nan(""));
      R.cell_area.push_back(std::nan(""));
      R.local_phi.push_back(std::nan(""));
    }
  }
  if (unbounded)
    R.warnings.push_back(std::to_string(unbounded) + " analysed spheres have no bounded cell (on the hull or hidden); "
                         "they are left out of phi");
  R.phi = sum_v > 0 ? S.sum_vs / sum_v : std::nan("");
  R.mean_cell_volume = R.n_cells_bounded ? sum_v / double(R.n_cells_bounded) : std::nan("");
}

// --- contacts --------------------------------------------------------------------------------
void find_contacts(Scene& S, AnalysisResult& R) {
  const AnalysisOptions& options = S.options;
  S.src = options.contact_source;
  if (S.src == ContactSource::Auto) S.src = S.state.contacts.empty() ? ContactSource::Geometric : ContactSource::Recorded;
  R.contact_source_used = S.src;
  if (S.src == ContactSource::Recorded) {
    for (const auto& c : S.state.contacts) S.pairs.emplace_back(c.i, c.j);
  } else {
    double rmax = 0;
    for (double r : S.rad) rmax = std::max(rmax, r);
    const double tol = options.geometric_contact_tolerance;
    for (const auto& p : find_pairs_within(S.x, std::max(2 * rmax + tol, 1e-9)))
      if (p.distance < S.rad[p.i] + S.rad[p.j] + tol) S.pairs.emplace_back(p.i, p.j);
  }
  S.contact_in_scope.assign(S.pairs.size(), 0);
  for (std::size_t c = 0; c < S.pairs.size(); ++c) {
    S.contact_in_scope[c] = S.is_an[S.pairs[c].first] || S.is_an[S.pairs[c].second];
    R.contacts_in_scope += S.contact_in_scope[c];
  }
}

// Contact numbers of the analysed spheres, their distribution P(z) and its two fitted forms.
void contact_numbers(const Scene& S, AnalysisResult& R) {
  std::vector<int> z_all(S.x.size(), 0);
  for (const auto& [i, j] : S.pairs) {
    ++z_all[i];
    ++z_all[j];
  }
  double s = 0, s2 = 0;
  int zmax = 0, rattlers = 0;
  for (Index i : R.analysed) {
    R.z.push_back(z_all[i]);
    s += z_all[i];
    s2 += double(z_all[i]) * z_all[i];
    zmax = std::max(zmax, z_all[i]);
    rattlers += z_all[i] == 0;
  }
  const double nn = double(R.n);
  R.z_c = s / nn;
  R.z_c_std = R.n > 1 ? std::sqrt(std::max(0.0, (s2 - nn * R.z_c * R.z_c) / (nn - 1))) : 0.0;
  R.rattler_fraction = rattlers / nn;
  R.pz_counts.assign(zmax + 1, 0.0);
  for (int zi : R.z) R.pz_counts[zi] += 1;
  R.pz_grand_canonical = fit_pz_grand_canonical(R.pz_counts);
  R.pz_lambda = fit_pz_lambda(R.pz_counts);
  R.pz_table.name = "pz";
  R.pz_table.description = "distribution of the contact number z of analysed spheres, with both fitted forms";
  R.pz_table.columns = {"z", "count", "p", "p_grand_canonical", "p_lambda"};
  for (std::size_t zi = 0; zi < R.pz_counts.size(); ++zi) {
    const auto fit = [&](const PzFit& f) { return zi < f.model.size() ? f.model[zi] : std::nan(""); };
    R.pz_table.rows.push_back({double(zi), R.pz_counts[zi], R.pz_counts[zi] / double(R.n), fit(R.pz_grand_canonical),
                               fit(R.pz_lambda)});
  }
  if (S.src == ContactSource::Geometric)
    R.warnings.push_back("contacts are geometric (centre distance < R_i + R_j + " +
                         std::to_string(S.options.geometric_contact_tolerance) +
                         " d): z_c of a raw packing depends on this tolerance");
}

// --- q, z_iso, l* ----------------------------------------------------------------------------
// Fraction of the contacts in scope with F_n > 0 that the route flagged `sliding`.
double sliding_flag_fraction(const Scene& S) {
  std::size_t flagged = 0, total = 0;
  for (std::size_t c = 0; c < S.state.contacts.size(); ++c)
    if (S.contact_in_scope[c] && S.state.contacts[c].normal_force > 0) {
      ++total;
      flagged += S.state.contacts[c].sliding;
    }
  return total ? double(flagged) / double(total) : std::numeric_limits<double>::quiet_NaN();
}

void isostaticity(Scene& S, AnalysisResult& R) {
  const StaticState& state = S.state;
  const AnalysisOptions& options = S.options;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  S.forces = state.has_forces && S.src == ContactSource::Recorded;
  if (S.forces) {
    const double mu = state.material.friction;
    R.q = slip_fraction(state.contacts, S.contact_in_scope, mu, options.q_epsilon).q;
    R.q_scan_table = slip_fraction_scan(state.contacts, S.contact_in_scope, mu, options.q_epsilon_scan);
    for (const auto& row : R.q_scan_table.rows) R.q_scan.emplace_back(row[0], row[1]);
    R.q_sliding_flag = sliding_flag_fraction(S);
    if (options.q_epsilon == kSlipThresholdEpsilon && R.q_sliding_flag != R.q)
      R.warnings.push_back("the route's sliding flags give q = " + std::to_string(R.q_sliding_flag) + ", the forces " +
                           std::to_string(R.q) +
                           ": the state's flags follow another definition (q is computed from the forces)");
    R.z_iso = isostatic_z(R.q);
  } else {
    R.q = R.q_sliding_flag = R.z_iso = nan;
    const std::string why = state.has_forces ? "contacts are not the recorded ones" : "the state has no forces (raw packing)";
    R.unavailable.push_back({"q", why});
    R.unavailable.push_back({"z_iso", why});
    R.unavailable.push_back({"l_star", "needs z_iso; " + why + " (the Z_int(l) curve is still written)"});
  }
  std::vector<std::pair<Index, Index>> internal;
  for (const auto& [i, j] : S.pairs)
    if (S.is_an[i] && S.is_an[j]) internal.emplace_back(i, j);
  R.lstar_curve = internal_contact_curve(S.x, S.is_an, internal, options.cluster);
  R.l_star = critical_cluster_size(R.lstar_curve, R.z_iso);
  if (S.forces && R.l_star.status == LStarStatus::NotReached)
    R.warnings.push_back("Z_int(l) stays below z_iso over the l grid: l* not reached (region too small?)");
}

// --- radial structure ------------------------------------------------------------------------
void radial_distribution(const Scene& S, AnalysisResult& R) {
  const AnalysisOptions& options = S.options;
  const double density = R.n_cells_bounded ? 1.0 / R.mean_cell_volume : std::numeric_limits<double>::quiet_NaN();
  if (!std::isfinite(density)) return;
  R.gr = pair_correlation(S.x, S.is_an, R.depth, options.gr_r_max, options.gr_bin, density, options.gr_normalisation,
                          options.gr_norm_r_min);
  R.gr_table.name = "gr";
  R.gr_table.description = "pair correlation g(r), edge-corrected (minus sampling), r in d";
  R.gr_table.columns = {"r", "r_lo", "r_hi", "g", "n_ref"};
  for (std::size_t b = 0; b < R.gr.g.size(); ++b)
    R.gr_table.rows.push_back({0.5 * (R.gr.r_lo[b] + R.gr.r_hi[b]), R.gr.r_lo[b], R.gr.r_hi[b], R.gr.g[b], R.gr.n_ref[b]});
}

// The centres z_DE is fitted on, in d: the input geometry of the state (initial_positions, the
// centres before relaxation), never relaxed positions — a relaxed state has almost no centre pair
// closer than d, and z_DE measures how the input's contacts are smeared by its errors. Empty, with
// the reason in `why`, when the state does not carry its input geometry.
std::vector<Vec3> input_geometry(const StaticState& state, std::string& why) {
  const std::size_t n = state.size();
  if (state.initial_positions.size() != n) {
    why = state.has_forces ? "the relaxed state does not carry its input geometry (initial positions); z_DE is a "
                             "property of the input and is never fitted on relaxed positions"
                           : "the state has no initial positions";
    return {};
  }
  std::vector<Vec3> x0(n);
  for (std::size_t i = 0; i < n; ++i) {
    if (!state.initial_positions[i].allFinite()) {
      why = "initial position " + std::to_string(i) + " is not finite";
      return {};
    }
    x0[i] = state.initial_positions[i] / state.diameter;
  }
  return x0;
}

// z(r) below contact of the input geometry with its error-function (deconvolution) fit: z_DE.
// `state_nd` are the neighbour distances of the state's positions, reused when they are the input's.
void erf_fit(const Scene& S, const NeighbourDistances& state_nd, AnalysisResult& R) {
  const AnalysisOptions& options = S.options;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::string why;
  const std::vector<Vec3> x0 = input_geometry(S.state, why);
  if (x0.empty()) {
    R.erf = ErfFit{};
    R.erf.message = why;
    R.unavailable.push_back({"z_de", why});
    return;
  }
  NeighbourDistances nd;
  if (x0 == S.x) {
    nd = state_nd;
  } else {
    const HullPlanes hull = convex_hull_planes(x0);
    std::vector<double> depth0(x0.size());
    for (std::size_t i = 0; i < x0.size(); ++i) depth0[i] = hull.depth(x0[i]);
    nd = neighbour_distances(x0, S.is_an, depth0, options.zr_r_max);
  }
  R.z_de_references = nd.n_ref;
  std::vector<double> er, ez;
  for (double r = options.erf_r_min; r < 1.0 - 1e-12; r += options.erf_step) {
    er.push_back(r);
    ez.push_back(nd.n_ref > 0 ? nd.z_at(r) : nan);
  }
  if (nd.n_ref > 0) {
    R.erf = fit_erf_step(er, ez, options.erf_centre);
  } else {
    R.erf = ErfFit{};
    R.erf.message = "no analysed sphere is zr_r_max inside the hull of the input geometry";
  }
  if (R.erf.status != FitStatus::Converged)
    R.warnings.push_back(std::string("z_DE unavailable: the error-function fit of the input geometry's z(r < d) did "
                                     "not converge (") +
                         to_string(R.erf.status) + ")");
  R.erf_curve.name = "zr_erf";
  R.erf_curve.description = "z(r) below contact of the input geometry with the error-function (deconvolution) fit";
  R.erf_curve.columns = {"r", "z", "erf_model"};
  for (std::size_t k = 0; k < er.size(); ++k) {
    const double model = R.erf.status == FitStatus::Converged || R.erf.status == FitStatus::NotConverged
                             ? 0.5 * R.erf.amplitude *
                                   (1 + std::erf((er[k] - R.erf.centre) / (std::numbers::sqrt2 * R.erf.width)))
                             : nan;
    R.erf_curve.rows.push_back({er[k], ez[k], model});
  }
}

// z(r), g_z, the power law of dz/dr near contact, of the state's positions; returns their
// neighbour distances.
NeighbourDistances neighbour_distance_fits(const Scene& S, AnalysisResult& R) {
  const AnalysisOptions& options = S.options;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  NeighbourDistances nd = neighbour_distances(S.x, S.is_an, R.depth, options.zr_r_max);
  R.zr_n_ref = nd.n_ref;
  if (nd.n_ref < R.n)
    R.warnings.push_back(std::to_string(std::size_t(R.n - nd.n_ref)) + " analysed spheres are closer than zr_r_max = " +
                         std::to_string(options.zr_r_max) + " d to the hull and are left out of z(r)");
  if (nd.n_ref == 0) {
    R.warnings.push_back("no analysed sphere is zr_r_max inside the hull: z(r), g_z and alpha unavailable");
    return nd;
  }
  R.zr.name = "zr";
  R.zr.description = "z(r): mean number of centres within distance r (r in d)";
  R.zr.columns = {"r", "z"};
  const int m = static_cast<int>(std::floor(options.zr_r_max / options.zr_step + 1e-9));
  for (int k = 0; k <= m; ++k) R.zr.rows.push_back({k * options.zr_step, nd.z_at(k * options.zr_step)});
  R.gz = gz_analysis(nd, options.gz_x_probe, options.gz_x_window, options.gz_curve_x_max, options.gz_curve_step);
  // Raw data: centre errors smear the contacts over r − d = ±(a few 0.1 % d), so z(r) keeps rising
  // faster than r² through the window. A relaxed state has its contacts at the overlaps of the
  // static law (≈ 1e-3 d for acrylic beads), and the max of g_z is what the state gives.
  if (!S.state.has_forces && R.gz.x_at_max > 0.95 * options.gz_x_window)
    R.warnings.push_back("max g_z sits at the edge of its search window (r - d/2 = " + std::to_string(R.gz.x_at_max) +
                         " d): z(r) keeps rising faster than r^2 there (typical of raw, unrelaxed data)");
  R.alpha = fit_dzdr_power_law(nd.sorted, nd.n_ref, options.power_law);
  R.dzdr_table.name = "dzdr";
  R.dzdr_table.description = "dz/dr in log bins of x = r - d, with the power-law fit z1*alpha*x^(alpha-1)";
  R.dzdr_table.columns = {"x", "dzdr", "fit"};
  for (std::size_t b = 0; b < R.alpha.x.size(); ++b) {
    const double fit = R.alpha.status == FitStatus::Converged
                           ? R.alpha.z1 * R.alpha.alpha * std::pow(R.alpha.x[b], R.alpha.alpha - 1.0)
                           : nan;
    R.dzdr_table.rows.push_back({R.alpha.x[b], R.alpha.dzdr[b], fit});
  }
  return nd;
}

// --- ⟨z⟩ against local φ ---------------------------------------------------------------------
void z_against_phi(const Scene& S, AnalysisResult& R) {
  const std::vector<double> zd(R.z.begin(), R.z.end());
  const BinStats b = bin_by(R.cell_volume, zd, S.options.volume_bins);
  R.z_vs_phi.name = "z_vs_phi";
  R.z_vs_phi.description = "mean contact number in Voronoi-volume bins against local phi, with Song's 2sqrt3 phi/(1-phi)";
  R.z_vs_phi.columns = {"volume", "phi_local", "z_mean", "z_std", "count", "song"};
  const double vs_mean = R.n_cells_bounded ? S.sum_vs / double(R.n_cells_bounded) : std::numeric_limits<double>::quiet_NaN();
  for (std::size_t k = 0; k < b.count.size(); ++k) {
    const double phi = vs_mean / b.key_mean[k];
    R.z_vs_phi.rows.push_back({b.key_mean[k], phi, b.val_mean[k], b.val_std[k], b.count[k],
                               2.0 * std::sqrt(3.0) * phi / (1.0 - phi)});
  }
}

// --- forces ----------------------------------------------------------------------------------
void force_statistics(const Scene& S, AnalysisResult& R) {
  if (!S.forces) {
    R.mean_normal_force = std::numeric_limits<double>::quiet_NaN();
    const std::string why = "needs contact forces (has_forces = false)";
    for (const char* q : {"force_distribution", "depth_profile", "force_vs_z", "force_vs_phi", "pressure_vs_volume"})
      R.unavailable.push_back({q, why});
    return;
  }
  ForceInput fi;
  fi.positions = &S.x;
  fi.analysed = &S.is_an;
  fi.analysed_list = &R.analysed;
  fi.contacts = &S.state.contacts;
  fi.in_scope = &S.contact_in_scope;
  fi.gravity = S.state.gravity;
  fi.cell_volume = &R.cell_volume;
  fi.cell_area = &R.cell_area;
  fi.local_phi = &R.local_phi;
  fi.z = &R.z;
  ForceOptions fo;
  fo.depth_layers = S.options.depth_layers;
  fo.force_bins = S.options.force_bins;
  fo.force_max = S.options.force_max;
  fo.volume_bins = S.options.volume_bins;
  ForceTables ft = force_tables(fi, fo);
  R.mean_normal_force = ft.mean_normal_force;
  R.force_distribution = std::move(ft.distribution);
  R.depth_profile = std::move(ft.depth_profile);
  R.force_vs_z = std::move(ft.force_vs_z);
  R.force_vs_phi = std::move(ft.force_vs_phi);
  R.pressure_vs_volume = std::move(ft.pressure_vs_volume);
}

}  // namespace

AnalysisResult analyze(const StaticState& state, const AnalysisOptions& options) {
  options.validate();
  check_state(state);
  AnalysisResult R;
  R.options = options;
  Stopwatch sw(R.timings);
  Scene S = make_scene(state, options, R);  // everything below works in units of d
  compute_depth(S, R);
  sw.lap("hull");
  select_spheres(S, R);
  sw.lap("selection");
  voronoi_volumes(S, R);
  sw.lap("voronoi");
  find_contacts(S, R);
  contact_numbers(S, R);
  sw.lap("contacts");
  isostaticity(S, R);
  sw.lap("isostaticity_lstar");
  radial_distribution(S, R);
  sw.lap("gr");
  const NeighbourDistances nd = neighbour_distance_fits(S, R);
  sw.lap("zr_fits");
  erf_fit(S, nd, R);
  sw.lap("z_de");
  z_against_phi(S, R);
  sw.lap("z_vs_phi");
  force_statistics(S, R);
  sw.lap("forces");
  return R;
}

}  // namespace packrelax::analysis
