# CGAL smoke check in its own object library (it needs -frounding-math).
add_library(packrelax_smoke_cgal STATIC cgal_delaunay.cxx)
target_link_libraries(packrelax_smoke_cgal PRIVATE CGAL::CGAL)

packrelax_test(smoke DEPS Eigen3::Eigen CHOLMOD::CHOLMOD PkgConfig::IPOPT packrelax_smoke_cgal nlohmann_json::nlohmann_json CLI11::CLI11 OpenMP::OpenMP_CXX)
