#pragma once
#include <limits>
#include <nlohmann/json.hpp>
// The analysis of a static state (paper §V–XI; DESIGN.md "Analysis"). One entry point:
//
//   AnalysisResult analyze(const StaticState&, const AnalysisOptions&);
//
// It reads only the StaticState (never which route produced it). Lengths are reported in units of
// the nominal diameter d, volumes in d³, areas in d², forces rescaled by the mean contact normal
// force ⟨F_n⟩ of the analysed contacts.
//
// Which spheres are analysed (SelectionRule::Auto):
//  * the state has fixed spheres → the mobile spheres (Mobile); with mobile_margin > 0 only those
//    whose centre is ≥ 1 + mobile_margin (in d) from every fixed centre, i.e. the mobile region
//    shrunk by mobile_margin (a mobile sphere touching the fixed shell sits at distance ≈ 1);
//  * no mobility information, or no fixed sphere (a raw packing) → the spheres whose centre lies
//    ≥ margin (default 4 d) inside the convex hull of all centres (HullMargin).
// Every neighbour count (z(r), g(r), contacts) still sees all spheres, analysed or not.
//
// Contacts (ContactSource::Auto): the recorded contacts of the state when it has any, else
// geometric ones, |x_i − x_j| < R_i + R_j + tol·d (tol = geometric_contact_tolerance, default 0:
// overlapping pairs). A contact counts for every analysed sphere it touches, whether the partner is
// fixed, mobile or not analysed (z_c "includes contacts with fixed spheres").
//
// Quantities that need forces (q, z_iso, l*, all force curves) are NaN/empty without has_forces and
// are listed in AnalysisResult::unavailable with the reason. z_DE is a property of the input
// geometry: it is fitted on the state's initial positions (the centres before relaxation; for a raw
// packing its positions), and is unavailable when a relaxed state does not carry them.
#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "analysis/contacts.hpp"
#include "analysis/fits.hpp"
#include "analysis/structure.hpp"
#include "analysis/table.hpp"
#include "analysis/voronoi.hpp"
#include "model/slip_threshold.hpp"
#include "model/static_state.hpp"

namespace packrelax::analysis {

enum class SelectionRule : std::uint8_t { Auto, Mobile, HullMargin };
enum class ContactSource : std::uint8_t { Auto, Recorded, Geometric };
const char* to_string(SelectionRule s);
const char* to_string(ContactSource s);

struct AnalysisOptions {
  // --- selection ---------------------------------------------------------------------------------
  SelectionRule selection = SelectionRule::Auto;
  double margin = 4.0;         // [d] HullMargin: minimum depth inside the hull of all centres
  double mobile_margin = 0.0;  // [d] Mobile: further shrink from the fixed spheres (0: all mobile)
  // --- cells and contacts ------------------------------------------------------------------------
  CellKind cell_kind = CellKind::Auto;  // power cells if radii differ, Voronoi otherwise
  ContactSource contact_source = ContactSource::Auto;
  double geometric_contact_tolerance = 0.0;  // [d]
  // --- q / isostaticity --------------------------------------------------------------------------
  // Relative tolerance of |F_t| ≥ μF_n(1 − ε): the definition of model/slip_threshold.hpp, which
  // the routes' `sliding` flag uses too. Another value gives another q than the flag.
  double q_epsilon = kSlipThresholdEpsilon;
  std::vector<double> q_epsilon_scan = default_q_epsilon_scan();  // q(ε) written as q_scan.csv
  // --- critical cluster size ---------------------------------------------------------------------
  ClusterOptions cluster;  // l ∈ [2, 20] d step 0.5 d, 8 grid offsets
  // --- radial structure --------------------------------------------------------------------------
  double gr_r_max = 5.0;   // [d]
  double gr_bin = 0.01;    // [d]
  GrNormalisation gr_normalisation = GrNormalisation::LargeR;
  double gr_norm_r_min = 3.0;  // [d] LargeR: g averaged over [gr_norm_r_min, gr_r_max] is set to 1
  double zr_r_max = 2.0;       // [d] z(r) is exact (sorted distances) below this
  double zr_step = 0.001;      // [d] step of the written z(r) curve
  double gz_x_probe = 0.004;   // [d] g_z reported at r − d/2 = 0.004 d (Song et al.)
  double gz_x_window = 0.02;   // [d] max g_z searched for r − d/2 ∈ [0, window] (paper: max at 0.0035–0.0065 d)
  double gz_curve_x_max = 0.5; // [d]
  double gz_curve_step = 1e-4; // [d]
  PowerLawOptions power_law;   // dz/dr ∝ (r − d)^{α−1} on r − d ∈ [0.01, 0.4] d, 16 log bins, 95 %
  ErfCentre erf_centre = ErfCentre::AtContact;  // see fits.hpp
  double erf_r_min = 0.9;    // [d] z_DE fitted on r ∈ [erf_r_min, 1) d …
  double erf_step = 0.001;   // [d] … sampled with this step
  // --- local packing fraction / forces -----------------------------------------------------------
  int volume_bins = 24;      // Voronoi-volume bins for ⟨z⟩(φ), force(φ), pressure(V)
  int depth_layers = 10;     // layers of equal thickness along gravity over the analysed spheres
  int force_bins = 60;       // histogram of F_n/⟨F_n⟩ over [0, force_max]
  double force_max = 6.0;

  // Throws InputError naming the offending field.
  void validate() const;
};

struct StageTime {
  std::string stage;
  double seconds = 0;
};

struct AnalysisResult {
  // --- what was analysed -------------------------------------------------------------------------
  std::string route;
  bool has_forces = false;
  double diameter = 0;            // d [m] (all other lengths are in d)
  std::size_t n_total = 0, n_mobile = 0, n_fixed = 0;
  std::size_t n = 0;              // analysed spheres
  SelectionRule selection_used = SelectionRule::Auto;
  std::vector<Index> analysed;    // indices into the state
  std::vector<double> depth;      // per state sphere: depth inside the hull of all centres [d]

  // --- Voronoi -----------------------------------------------------------------------------------
  CellKind cell_kind_used = CellKind::Voronoi;
  std::size_t n_cells_bounded = 0;  // analysed spheres with a valid cell (others are excluded)
  double phi = 0;                   // Φ = Σ V_s / Σ V  (= V_s/⟨V⟩ for equal spheres)
  double mean_cell_volume = 0;      // ⟨V⟩ [d³]
  std::vector<double> cell_volume, cell_area, local_phi;  // per analysed sphere (NaN if no cell)

  // --- contacts ----------------------------------------------------------------------------------
  ContactSource contact_source_used = ContactSource::Recorded;
  std::vector<int> z;               // per analysed sphere
  double z_c = 0, z_c_std = 0;
  double rattler_fraction = 0;      // analysed spheres with z = 0
  std::vector<double> pz_counts;    // number of analysed spheres with z contacts, z = 0…
  Table pz_table;                   // z, count, p, both fits
  PzFit pz_grand_canonical, pz_lambda;
  std::size_t contacts_in_scope = 0;

  // --- isostaticity (forces) ---------------------------------------------------------------------
  double q = 0;                  // at options.q_epsilon; NaN without forces
  double q_sliding_flag = 0;     // fraction flagged `sliding` by the route (a cross-check of q)
  std::vector<std::pair<double, double>> q_scan;  // (ε, q(ε)) over options.q_epsilon_scan
  Table q_scan_table;            // the same with the counts: q_scan.csv
  double z_iso = 0;
  Table lstar_curve;
  LStar l_star;

  // --- radial structure --------------------------------------------------------------------------
  PairCorrelation gr;
  Table gr_table;
  double zr_n_ref = 0;
  Table zr;                      // r, z(r)
  GzResult gz;
  PowerLawFit alpha;
  Table dzdr_table;              // x = r − d, dz/dr, fit
  ErfFit erf;                    // z_DE = erf.amplitude, fitted on the input geometry
  double z_de_references = 0;    // analysed spheres whose input z(r) enters the fit
  Table erf_curve;               // r, z(r) of the input geometry, model
  Table z_vs_phi;

  // --- forces ------------------------------------------------------------------------------------
  double mean_normal_force = 0;  // ⟨F_n⟩ [N] over contacts in scope
  Table force_distribution, depth_profile, force_vs_z, force_vs_phi, pressure_vs_volume;

  // --- bookkeeping -------------------------------------------------------------------------------
  std::vector<std::pair<std::string, std::string>> unavailable;  // (quantity, reason)
  std::vector<std::string> warnings;
  std::vector<StageTime> timings;
  AnalysisOptions options;

  // z_DE only when its fit converged: an unconverged erf fit is no estimate at all. The fit uses
  // the input geometry of the state (its initial positions), never relaxed positions.
  double z_de() const {
    return erf.status == FitStatus::Converged ? erf.amplitude : std::numeric_limits<double>::quiet_NaN();
  }
  // Every curve, for output: one CSV each.
  std::vector<const Table*> tables() const;
};

AnalysisResult analyze(const StaticState& state, const AnalysisOptions& options = {});

// The content of analysis.json: every scalar of `result` (NaN as null), the fits, what is
// unavailable and why, the timings, and the list of curve files.
nlohmann::json analysis_json(const AnalysisResult& result);

// Writes into `dir` (created if needed): analysis.json, one CSV per curve (<table.name>.csv),
// tables.md and tables.csv in the paper's form. Every file is written to a temporary name in the
// same directory and renamed into place, so a reader never sees a half-written file.
void write_analysis(const std::string& dir, const AnalysisResult& result);

// Writes into `dir` (created if needed) the state's spheres and contact network for ParaView
// (paper Figure 1; io/vtk.hpp lists the fields, all files atomic):
//   spheres.vtp   the io/vtk.hpp sphere fields of every sphere of `state` (analysed or not, mobile
//                 or fixed), plus analysed (0/1), local_phi = V_s/V and cell_volume_d3 of the
//                 analysed spheres' Voronoi/power cells (NaN where there is none: a sphere that is
//                 not analysed or whose cell is unbounded; ParaView reads it and draws it in its
//                 NaN colour), depth_d (inside the hull of all centres) and, with forces,
//                 total_normal_force_rescaled = Σ F_n/⟨F_n⟩ (the analysis' force figures' quantity);
//   contacts.vtp  the io/vtk.hpp contact fields plus analysed_contact (touches an analysed sphere).
// `cut_centre` [m] is the centre of the quarter cut (the container axis); default: the middle of
// the bounding box of the centres. `result` must be analyze(state, ...) (std::invalid_argument if
// its sizes do not match the state).
void write_analysis_vtk(const std::string& dir, const StaticState& state, const AnalysisResult& result,
                        const std::optional<Vec3>& cut_centre = std::nullopt);

}  // namespace packrelax::analysis
