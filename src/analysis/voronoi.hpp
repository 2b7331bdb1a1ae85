#pragma once
// Voronoi / power (Laguerre) cells and the convex hull of a point set — a plain C++ interface.
// CGAL is confined to voronoi_cgal.cpp (it is slow to compile and needs -frounding-math); no CGAL
// type appears here.
//
// Cell of sphere i (centre x_i, radius R_i):
//   Voronoi (equal radii):  V_i = { x : |x − x_i| ≤ |x − x_j| ∀j }
//   power   (unequal radii): V_i = { x : |x − x_i|² − R_i² ≤ |x − x_j|² − R_j² ∀j }
// Volume and surface area are those of the convex polyhedron V_i. A cell of a point on (or near)
// the convex hull of the set is unbounded or spuriously huge: only cells of points well inside
// (e.g. surrounded by a shell of fixed spheres, or ≥ a few d from the hull) are meaningful, so the
// caller says which cells it wants and everything else is left untouched.
#include <cstdint>
#include <vector>

#include "model/types.hpp"

namespace packrelax::analysis {

enum class CellKind : std::uint8_t {
  Auto,     // power cells when the radii differ (relative spread > 1e-12), Voronoi otherwise
  Voronoi,  // Delaunay_triangulation_3 dual (radii ignored)
  Power,    // Regular_triangulation_3 dual, weights R_i²
};

enum class CellStatus : std::uint8_t {
  NotRequested,  // the caller did not ask for this cell
  Bounded,       // finite cell, volume and area valid
  Unbounded,     // the point is on the convex hull: infinite cell
  Hidden,        // power diagram only: the sphere has an empty cell (fully dominated)
};

struct VoronoiCells {
  CellKind kind_used = CellKind::Voronoi;
  std::vector<double> volume;        // per point; NaN unless status == Bounded
  std::vector<double> surface_area;  // per point; NaN unless status == Bounded
  std::vector<int> face_count;       // number of faces with non-zero area (0 unless Bounded)
  std::vector<CellStatus> status;    // per point
};

// Cells of points[k] for every k with wanted[k] != 0 (wanted.size() == points.size()). `radii` may be
// empty (all equal). Throws InputError on size mismatch, non-finite input or fewer than 5 points.
VoronoiCells compute_cells(const std::vector<Vec3>& points, const std::vector<double>& radii,
                           const std::vector<char>& wanted, CellKind kind = CellKind::Auto);

// Convex hull as a set of outward facet planes n·x ≤ offset (|n| = 1). Depth of a point inside the
// hull = min over facets of (offset − n·x) (≥ 0 inside, < 0 outside); exact for a convex body.
struct HullPlanes {
  std::vector<Vec3> normal;
  std::vector<double> offset;
  double depth(const Vec3& x) const;
};

// Throws InputError if the points are coplanar or fewer than 4.
HullPlanes convex_hull_planes(const std::vector<Vec3>& points);

}  // namespace packrelax::analysis
