// Perfect lattices: packing fraction, Voronoi volume, contact number, g(r) shells.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "analysis/analysis.hpp"
#include "lattices.hpp"

namespace packrelax::analysis {
namespace {

using test::Lattice;

struct Case {
  Lattice kind;
  int cells;
  double phi, volume;  // expected Φ and Voronoi volume (d³)
  int z;
  std::vector<double> shells;  // first neighbour shells (d)
  std::vector<double> gaps;    // radii (d) with no neighbour
};

void check(const Case& c) {
  const double d = 2e-3;  // metres: checks that everything is reported in d
  const auto pts = test::lattice_points(c.kind, c.cells, d);
  StaticState s = test::make_state(pts, d, 3.0, true);
  AnalysisOptions o;
  o.gr_r_max = 2.5;
  o.gr_norm_r_min = 2.0;
  const AnalysisResult r = analyze(s, o);
  ASSERT_GT(r.n, 100u);
  EXPECT_EQ(r.selection_used, SelectionRule::Mobile);
  EXPECT_EQ(r.n_cells_bounded, r.n);
  EXPECT_NEAR(r.phi, c.phi, 5e-5);
  for (double v : r.cell_volume) ASSERT_NEAR(v, c.volume, 1e-9);
  EXPECT_DOUBLE_EQ(r.z_c, double(c.z));
  EXPECT_DOUBLE_EQ(r.z_c_std, 0.0);
  // z(r) jumps from 0 to z exactly at d.
  EXPECT_NEAR(r.gz.at_probe, c.z / std::pow(1 + 2 * 0.004, 2), 1e-9);  // no neighbour in (d, 1.004d]
  EXPECT_NEAR(r.gz.max, double(c.z), 1e-9);
  EXPECT_EQ(r.zr_n_ref, double(r.n));
  // g(r): peaks at the shells, zero in the gaps.
  const auto g_at = [&](double x) {
    double best = 0;
    for (std::size_t b = 0; b < r.gr.g.size(); ++b)
      if (r.gr.r_hi[b] >= x - 1e-6 && r.gr.r_lo[b] <= x + 1e-6) best = std::max(best, r.gr.g[b]);
    return best;
  };
  for (double sh : c.shells) EXPECT_GT(g_at(sh), 5.0) << "shell at " << sh;
  for (double gp : c.gaps) EXPECT_EQ(g_at(gp), 0.0) << "gap at " << gp;
  // Mobile spheres of a lattice: Z_int grows with l toward z.
  ASSERT_FALSE(r.lstar_curve.empty());
  const auto zi = r.lstar_curve.column("z_internal");
  EXPECT_LT(zi.front(), zi.back());
  EXPECT_LE(zi.back(), c.z + 1e-12);
}

TEST(LatticeAnalysis, FCC) {
  const double s2 = std::sqrt(2.0), s3 = std::sqrt(3.0);
  check({Lattice::FCC, 9, std::numbers::pi / (3 * s2), 1 / s2, 12, {1.0, s2, s3, 2.0}, {0.8, 1.2, 1.55, 1.85}});
}

TEST(LatticeAnalysis, BCC) {
  const double s3 = std::sqrt(3.0);
  // BCC: a = 2d/√3, Voronoi cell (truncated octahedron) a³/2 = 4/(3√3) d³, Φ = π√3/8.
  check({Lattice::BCC, 11, std::numbers::pi * s3 / 8, 4 / (3 * s3), 8, {1.0, 2 / s3, std::sqrt(8.0 / 3.0)},
         {0.8, 1.35, 1.8}});
}

TEST(LatticeAnalysis, SelectionRules) {
  const auto pts = test::lattice_points(Lattice::FCC, 9, 1.0);
  const StaticState s = test::make_state(pts, 1.0, 3.0, true);
  AnalysisOptions o;
  const AnalysisResult all = analyze(s, o);
  std::size_t mobile = 0;
  for (auto m : s.mobility) mobile += m == Mobility::Mobile;
  EXPECT_EQ(all.n, mobile);
  o.mobile_margin = 1.0;  // keep mobile spheres ≥ 2 d from every fixed centre
  const AnalysisResult shrunk = analyze(s, o);
  EXPECT_LT(shrunk.n, all.n);
  EXPECT_GT(shrunk.n, 0u);
  o = {};
  o.selection = SelectionRule::HullMargin;
  o.margin = 4.0;
  const AnalysisResult hull = analyze(s, o);
  for (Index i : hull.analysed) EXPECT_GE(hull.depth[i], 4.0);
  o.margin = 100.0;
  EXPECT_THROW(analyze(s, o), InputError);
}

TEST(LatticeAnalysis, PowerCellsOfEqualRadiiEqualVoronoi) {
  const auto pts = test::lattice_points(Lattice::FCC, 5, 1.0);
  std::vector<char> want(pts.size(), 0);
  for (std::size_t i = 0; i < pts.size(); ++i) want[i] = (pts[i] - Vec3::Constant(3.0)).norm() < 1.0;
  const auto v = compute_cells(pts, std::vector<double>(pts.size(), 0.5), want, CellKind::Power);
  const auto w = compute_cells(pts, {}, want, CellKind::Voronoi);
  EXPECT_EQ(v.kind_used, CellKind::Power);
  for (std::size_t i = 0; i < pts.size(); ++i) {
    if (!want[i]) {
      EXPECT_EQ(w.status[i], CellStatus::NotRequested);
      continue;
    }
    ASSERT_EQ(v.status[i], CellStatus::Bounded);
    EXPECT_NEAR(v.volume[i], 1 / std::sqrt(2.0), 1e-9);
    EXPECT_NEAR(w.volume[i], 1 / std::sqrt(2.0), 1e-9);
    // Rhombic dodecahedron of volume 1/√2: edge e with (16/(3√3))e³ = 1/√2, area 8√2 e² = 3√2.
    EXPECT_NEAR(w.surface_area[i], 3 * std::sqrt(2.0), 1e-9);
    EXPECT_NEAR(v.surface_area[i], w.surface_area[i], 1e-9);
    EXPECT_EQ(w.face_count[i], 12);
  }
}

TEST(LatticeAnalysis, PowerCellsShiftWithRadius) {
  // Checkerboard SC lattice of radii 0.55 / 0.45: the power plane between neighbours sits 0.55 from
  // the big centre (x² − 0.55² = (1 − x)² − 0.45²). A small sphere's cell is the cube of edge 0.9
  // (its corners stay inside the planes to its √2 neighbours); a big sphere's cube of edge 1.1 is
  // truncated by the planes at √2/2 toward its big √2 neighbours, and the pair tiles 2 d³.
  const auto pts = test::lattice_points(Lattice::SC, 8, 1.0);
  std::vector<double> rad(pts.size());
  std::vector<char> want(pts.size(), 0);
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const Vec3 p = pts[i];
    rad[i] = (int(p.x() + p.y() + p.z()) % 2 == 0) ? 0.55 : 0.45;
    want[i] = (p - Vec3::Constant(3.5)).cwiseAbs().maxCoeff() < 1.0;  // the central 2×2×2 block
  }
  const auto v = compute_cells(pts, rad, want, CellKind::Auto);
  EXPECT_EQ(v.kind_used, CellKind::Power);
  for (std::size_t i = 0; i < pts.size(); ++i)
    if (want[i]) {
      ASSERT_EQ(v.status[i], CellStatus::Bounded);
      if (rad[i] < 0.5) {
        EXPECT_NEAR(v.volume[i], 0.729, 1e-9);
        EXPECT_NEAR(v.surface_area[i], 6 * 0.81, 1e-9);
      } else {
        EXPECT_NEAR(v.volume[i], 2.0 - 0.729, 1e-9);
      }
    }
}

TEST(LatticeAnalysis, HullDepthOfACube) {
  const auto pts = test::lattice_points(Lattice::SC, 5, 1.0);  // cube [0, 4]³
  const HullPlanes h = convex_hull_planes(pts);
  EXPECT_EQ(h.normal.size(), 6u);
  EXPECT_NEAR(h.depth(Vec3(2, 2, 2)), 2.0, 1e-12);
  EXPECT_NEAR(h.depth(Vec3(1, 2, 3)), 1.0, 1e-12);
  EXPECT_LT(h.depth(Vec3(-1, 2, 2)), 0.0);
}

}  // namespace
}  // namespace packrelax::analysis
