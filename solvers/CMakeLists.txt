include(PackrelaxModule)
add_subdirectory(newton)
add_subdirectory(friction)
# relax dispatches between the explicit route (src/explicit) and these solvers, so it comes last.
add_subdirectory(${PROJECT_SOURCE_DIR}/src/relax ${CMAKE_BINARY_DIR}/src/relax)
