// CGAL lives in its own translation unit (it forces -frounding-math); this one only proves the
// library is usable: a Delaunay triangulation of a unit cube's corners plus its centre.
#include <CGAL/Delaunay_triangulation_3.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>

#include <vector>

namespace packrelax::smoke {

int cgal_delaunay_cells_of_cube_with_centre() {
  using K = CGAL::Exact_predicates_inexact_constructions_kernel;
  using DT = CGAL::Delaunay_triangulation_3<K>;
  std::vector<K::Point_3> pts;
  for (int i = 0; i < 8; ++i) pts.emplace_back(i & 1, (i >> 1) & 1, (i >> 2) & 1);
  pts.emplace_back(0.5, 0.5, 0.5);
  DT dt(pts.begin(), pts.end());
  return dt.is_valid() ? static_cast<int>(dt.number_of_finite_cells()) : -1;
}

}  // namespace packrelax::smoke
