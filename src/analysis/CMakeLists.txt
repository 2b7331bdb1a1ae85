# CGAL (and its -frounding-math) is confined to voronoi_cgal.cpp, compiled as its own object library.
add_library(packrelax_analysis_cgal OBJECT voronoi_cgal.cpp)
target_include_directories(packrelax_analysis_cgal PRIVATE ${PACKRELAX_INCLUDE_ROOTS})
target_link_libraries(packrelax_analysis_cgal PRIVATE CGAL::CGAL packrelax_model)
set_target_properties(packrelax_analysis_cgal PROPERTIES POSITION_INDEPENDENT_CODE ON)

file(GLOB _srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(REMOVE_ITEM _srcs ${CMAKE_CURRENT_SOURCE_DIR}/voronoi_cgal.cpp)
add_library(packrelax_analysis STATIC ${_srcs} $<TARGET_OBJECTS:packrelax_analysis_cgal>)
target_include_directories(packrelax_analysis PUBLIC ${PACKRELAX_INCLUDE_ROOTS})
target_link_libraries(packrelax_analysis PUBLIC packrelax_model packrelax_geometry packrelax_io
  PRIVATE CGAL::CGAL packrelax_warnings)
# Position-independent like every module: the Python module links it into a shared object.
set_target_properties(packrelax_analysis PROPERTIES POSITION_INDEPENDENT_CODE ON)
