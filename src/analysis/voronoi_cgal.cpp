// The only CGAL translation unit of the project (see voronoi.hpp for the interface).
//
// Cells are read off the dual of a 3-D triangulation: the face of cell i shared with neighbour j
// is the polygon of (weighted) circumcentres of the tetrahedra around the Delaunay/regular edge
// (i, j), in circulation order. With the polygon fanned into triangles (a, b, c) and oriented along
// the outward direction x_j − x_i,
//   area   = Σ |(b − a) × (c − a)| / 2,
//   volume = Σ (a − x_i) · ((b − a) × (c − a)) / 6   (signed pyramids; exact for a closed polyhedron
//            even when, in a power diagram, x_i lies outside its own cell).
// Kernel: exact predicates, inexact constructions — the triangulation is always valid (degenerate
// lattices included); circumcentres carry ordinary double round-off.
#include <CGAL/Delaunay_triangulation_3.h>
#include <CGAL/Delaunay_triangulation_cell_base_with_circumcenter_3.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Regular_triangulation_3.h>
#include <CGAL/Regular_triangulation_cell_base_with_weighted_circumcenter_3.h>
#include <CGAL/Regular_triangulation_vertex_base_3.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/Triangulation_vertex_base_with_info_3.h>
#include <CGAL/convex_hull_3.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <iterator>
#include <limits>
#include <string>
#include <utility>

#include "analysis/voronoi.hpp"

namespace packrelax::analysis {
namespace {

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = K::Point_3;
using WPoint = K::Weighted_point_3;

using DVb = CGAL::Triangulation_vertex_base_with_info_3<int, K>;
using DCb = CGAL::Delaunay_triangulation_cell_base_with_circumcenter_3<K>;
using DTds = CGAL::Triangulation_data_structure_3<DVb, DCb>;
using DT = CGAL::Delaunay_triangulation_3<K, DTds>;

using RVb = CGAL::Triangulation_vertex_base_with_info_3<int, K, CGAL::Regular_triangulation_vertex_base_3<K>>;
using RCb = CGAL::Regular_triangulation_cell_base_with_weighted_circumcenter_3<K>;
using RTds = CGAL::Triangulation_data_structure_3<RVb, RCb>;
using RT = CGAL::Regular_triangulation_3<K, RTds>;

Vec3 to_vec(const Point& p) { return Vec3(p.x(), p.y(), p.z()); }
Vec3 to_vec(const WPoint& p) { return to_vec(p.point()); }

template <class Tr>
void read_cells(const Tr& tr, const std::vector<typename Tr::Vertex_handle>& vh,
                const std::vector<char>& wanted, VoronoiCells& out) {
  std::vector<typename Tr::Cell_handle> cells;
  std::vector<typename Tr::Edge> edges;
  std::vector<Vec3> poly;
  for (std::size_t k = 0; k < vh.size(); ++k) {
    if (!wanted[k]) continue;
    const auto v = vh[k];
    if (v == typename Tr::Vertex_handle()) {
      out.status[k] = CellStatus::Hidden;
      continue;
    }
    cells.clear();
    tr.incident_cells(v, std::back_inserter(cells));
    const bool unbounded =
        std::any_of(cells.begin(), cells.end(), [&](const auto& c) { return tr.is_infinite(c); });
    if (unbounded) {
      out.status[k] = CellStatus::Unbounded;
      continue;
    }
    const Vec3 p = to_vec(v->point());
    edges.clear();
    tr.finite_incident_edges(v, std::back_inserter(edges));
    double volume = 0, area = 0;
    int faces = 0;
    for (const auto& e : edges) {
      const auto a = e.first->vertex(e.second), b = e.first->vertex(e.third);
      const auto w = (a == v) ? b : a;
      const Vec3 dir = to_vec(w->point()) - p;
      poly.clear();
      auto cc = tr.incident_cells(e);
      const auto start = cc;
      do {
        poly.push_back(to_vec(tr.dual(cc)));
      } while (++cc != start);
      double face_area = 0;
      for (std::size_t m = 1; m + 1 < poly.size(); ++m) {
        Vec3 cr = (poly[m] - poly[0]).cross(poly[m + 1] - poly[0]);
        if (cr.dot(dir) < 0) cr = -cr;
        face_area += 0.5 * cr.norm();
        volume += (poly[0] - p).dot(cr) / 6.0;
      }
      area += face_area;
      // Faces below round-off (degenerate lattices: cospherical tetrahedra) are not real faces.
      if (face_area > 1e-12 * dir.squaredNorm()) ++faces;
    }
    out.status[k] = CellStatus::Bounded;
    out.volume[k] = volume;
    out.surface_area[k] = area;
    out.face_count[k] = faces;
  }
}

}  // namespace

VoronoiCells compute_cells(const std::vector<Vec3>& points, const std::vector<double>& radii,
                           const std::vector<char>& wanted, CellKind kind) {
  const std::size_t n = points.size();
  if (wanted.size() != n) throw InputError("voronoi: 'wanted' must have one entry per point");
  if (!radii.empty() && radii.size() != n) throw InputError("voronoi: radii must be empty or one per point");
  if (n < 5) throw InputError("voronoi: at least 5 points are needed, got " + std::to_string(n));
  for (std::size_t k = 0; k < n; ++k) {
    if (!points[k].allFinite()) throw InputError("voronoi: point " + std::to_string(k) + " is not finite");
    if (!radii.empty() && !(std::isfinite(radii[k]) && radii[k] >= 0))
      throw InputError("voronoi: radius " + std::to_string(k) + " is not a finite non-negative number");
  }
  if (kind == CellKind::Auto) {
    kind = CellKind::Voronoi;
    if (!radii.empty()) {
      const auto [lo, hi] = std::minmax_element(radii.begin(), radii.end());
      if (*hi - *lo > 1e-12 * std::max(std::abs(*hi), 1e-300)) kind = CellKind::Power;
    }
  }
  if (kind == CellKind::Power && radii.empty()) kind = CellKind::Voronoi;

  VoronoiCells out;
  out.kind_used = kind;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  out.volume.assign(n, nan);
  out.surface_area.assign(n, nan);
  out.face_count.assign(n, 0);
  out.status.assign(n, CellStatus::NotRequested);

  if (kind == CellKind::Voronoi) {
    std::vector<std::pair<Point, int>> in(n);
    for (std::size_t k = 0; k < n; ++k) in[k] = {Point(points[k].x(), points[k].y(), points[k].z()), int(k)};
    DT tr(in.begin(), in.end());
    std::vector<DT::Vertex_handle> vh(n);  // duplicates keep a null handle → Hidden
    for (auto v = tr.finite_vertices_begin(); v != tr.finite_vertices_end(); ++v) vh[v->info()] = v;
    read_cells(tr, vh, wanted, out);
  } else {
    std::vector<std::pair<WPoint, int>> in(n);
    for (std::size_t k = 0; k < n; ++k)
      in[k] = {WPoint(Point(points[k].x(), points[k].y(), points[k].z()), radii[k] * radii[k]), int(k)};
    RT tr(in.begin(), in.end());
    std::vector<RT::Vertex_handle> vh(n);  // hidden spheres keep a null handle
    for (auto v = tr.finite_vertices_begin(); v != tr.finite_vertices_end(); ++v) vh[v->info()] = v;
    read_cells(tr, vh, wanted, out);
  }
  return out;
}

double HullPlanes::depth(const Vec3& x) const {
  double d = std::numeric_limits<double>::infinity();
  for (std::size_t f = 0; f < normal.size(); ++f) d = std::min(d, offset[f] - normal[f].dot(x));
  return d;
}

HullPlanes convex_hull_planes(const std::vector<Vec3>& points) {
  if (points.size() < 4) throw InputError("convex hull: at least 4 points are needed");
  std::vector<Point> pts;
  pts.reserve(points.size());
  Vec3 centroid = Vec3::Zero();
  for (const auto& p : points) {
    if (!p.allFinite()) throw InputError("convex hull: a point is not finite");
    pts.emplace_back(p.x(), p.y(), p.z());
    centroid += p;
  }
  centroid /= double(points.size());
  CGAL::Surface_mesh<Point> mesh;
  CGAL::convex_hull_3(pts.begin(), pts.end(), mesh);
  if (mesh.number_of_faces() < 4) throw InputError("convex hull: the points are coplanar");

  // Collect unit outward normals; merge facets lying in the same plane (lattices give many).
  std::vector<std::pair<Vec3, double>> planes;
  for (auto f : mesh.faces()) {
    std::vector<Vec3> v;
    for (auto vd : mesh.vertices_around_face(mesh.halfedge(f))) v.push_back(to_vec(mesh.point(vd)));
    if (v.size() < 3) continue;
    // The facet's cycle starts at its lexicographically smallest vertex (orientation kept): the
    // vertex CGAL hands out first follows the hull's construction order, which depends on where
    // the allocator put its records, and the normal's last bits would follow it.
    std::rotate(v.begin(), std::min_element(v.begin(), v.end(), [](const Vec3& a, const Vec3& b) {
                  return std::lexicographical_compare(a.data(), a.data() + 3, b.data(), b.data() + 3);
                }), v.end());
    Vec3 nrm = (v[1] - v[0]).cross(v[2] - v[0]);
    const double len = nrm.norm();
    if (!(len > 0)) continue;
    nrm /= len;
    double off = nrm.dot(v[0]);
    if (off - nrm.dot(centroid) < 0) {  // make it point outward
      nrm = -nrm;
      off = -off;
    }
    planes.emplace_back(nrm, off);
  }
  std::sort(planes.begin(), planes.end(), [](const auto& a, const auto& b) {
    for (int c = 0; c < 3; ++c)
      if (a.first[c] != b.first[c]) return a.first[c] < b.first[c];
    return a.second < b.second;
  });
  HullPlanes h;
  double scale = 0;
  for (const auto& p : points) scale = std::max(scale, (p - centroid).norm());
  for (const auto& [nrm, off] : planes) {
    if (!h.normal.empty() && (h.normal.back() - nrm).norm() < 1e-10 &&
        std::abs(h.offset.back() - off) < 1e-10 * std::max(scale, 1e-300))
      continue;
    h.normal.push_back(nrm);
    h.offset.push_back(off);
  }
  if (h.depth(centroid) <= 1e-12 * scale) throw InputError("convex hull: the points are (nearly) coplanar");
  return h;
}

}  // namespace packrelax::analysis
