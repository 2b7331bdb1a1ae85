packrelax_test(relax DEPS packrelax_relax packrelax_io packrelax_geometry)
# The robustness sweep of the frictional implicit route (minutes): its own binary, label `long`.
packrelax_test_binary(test_relax_long
  SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/long/test_suite_robustness.cpp ${CMAKE_CURRENT_SOURCE_DIR}/frictional_beds.cpp
  DEPS packrelax_relax packrelax_geometry
  LABELS long)
target_include_directories(test_relax_long PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
