# Tests of the benchmark programs' reports (plain Python 3, standard library only). Registered when
# the benchmarks are built; the binary is passed as BENCH_ROUTES.
include(PackrelaxPython)
packrelax_python_with(_bench_python "import csv, json")
if(PACKRELAX_BUILD_BENCHMARKS AND _bench_python)
  packrelax_timeout(_t300 300)
  add_test(NAME benchmarks_bench_routes_report
           COMMAND "${_bench_python}" ${CMAKE_CURRENT_SOURCE_DIR}/test_bench_routes.py)
  set_tests_properties(benchmarks_bench_routes_report PROPERTIES TIMEOUT ${_t300} LABELS "benchmarks"
                       ENVIRONMENT "BENCH_ROUTES=$<TARGET_FILE:bench_routes>;PACKRELAX_SOURCE_DIR=${PROJECT_SOURCE_DIR}")
endif()
