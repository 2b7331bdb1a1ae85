# Each benchmarks/*.cpp is a stand-alone benchmark program (Google Benchmark or a comparison driver).
file(GLOB _benches CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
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
