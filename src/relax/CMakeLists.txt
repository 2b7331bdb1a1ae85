# The route layer: every relaxation route (relax/explicit, relax/implicit, relax/hybrid) and what they
# share (the run directory), one library. The numerics they use live in solvers/.
file(GLOB_RECURSE _relax_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(packrelax_relax STATIC ${_relax_srcs})
target_include_directories(packrelax_relax PUBLIC ${PACKRELAX_INCLUDE_ROOTS})
target_link_libraries(packrelax_relax
  PUBLIC packrelax_explicit packrelax_newton packrelax_friction packrelax_io packrelax_geometry packrelax_contact
         nlohmann_json::nlohmann_json
  PRIVATE packrelax_warnings)
set_target_properties(packrelax_relax PROPERTIES POSITION_INDEPENDENT_CODE ON)
