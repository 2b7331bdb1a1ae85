# Each benchmarks/*.cpp is a stand-alone benchmark program (Google Benchmark or a comparison driver).
file(GLOB _benches CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
# bench_frictional_bed runs the relaxation tests' beds and balance oracle: it is built with the tests.
if(NOT TARGET packrelax_testing)
  list(FILTER _benches EXCLUDE REGEX "bench_frictional_bed\\.cpp$")
endif()
foreach(_b ${_benches})
  get_filename_component(_n ${_b} NAME_WE)
  add_executable(${_n} ${_b})
  target_include_directories(${_n} PRIVATE ${PACKRELAX_INCLUDE_ROOTS})
  target_link_libraries(${_n} PRIVATE packrelax_relax packrelax_analysis packrelax_io packrelax_geometry
    benchmark::benchmark packrelax_warnings)
endforeach()

# bench_routes reads its beds with the CLI's own packing/region options and loader
# (src/app/cli_common.cpp, compiled in: the app is an executable, not a library).
target_sources(bench_routes PRIVATE ${PROJECT_SOURCE_DIR}/src/app/cli_common.cpp)
target_link_libraries(bench_routes PRIVATE CLI11::CLI11 nlohmann_json::nlohmann_json)

# bench_frictional_bed: the beds of tests/relax (frictional_beds.cpp, compiled in) and the tests'
# balance oracle (packrelax_testing).
if(TARGET bench_frictional_bed)
  target_sources(bench_frictional_bed PRIVATE ${PROJECT_SOURCE_DIR}/tests/relax/frictional_beds.cpp)
  target_include_directories(bench_frictional_bed PRIVATE ${PROJECT_SOURCE_DIR}/tests/relax)
  target_link_libraries(bench_frictional_bed PRIVATE packrelax_testing CLI11::CLI11)
endif()
