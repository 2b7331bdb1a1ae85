# packrelax_module(NAME DEPS <targets...>)
# One library per source folder: every *.cpp in the folder is compiled into `packrelax_<NAME>`;
# a folder without sources becomes an INTERFACE (header-only) library. Headers are included as
# "<folder>/<file>.hpp" relative to src/ or solvers/.
function(packrelax_module NAME)
  cmake_parse_arguments(M "" "" "DEPS" ${ARGN})
  file(GLOB _srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
  set(_t packrelax_${NAME})
  if(_srcs)
    add_library(${_t} STATIC ${_srcs})
    target_include_directories(${_t} PUBLIC ${PACKRELAX_INCLUDE_ROOTS})
    target_link_libraries(${_t} PUBLIC ${M_DEPS} PRIVATE packrelax_warnings)
    set_target_properties(${_t} PROPERTIES POSITION_INDEPENDENT_CODE ON)
  else()
    add_library(${_t} INTERFACE)
    target_include_directories(${_t} INTERFACE ${PACKRELAX_INCLUDE_ROOTS})
    target_link_libraries(${_t} INTERFACE ${M_DEPS})
  endif()
endfunction()

# packrelax_test(NAME DEPS <targets...>): every *.cpp in the folder becomes one GoogleTest binary
# `test_<NAME>`, registered with ctest test by test.
function(packrelax_test NAME)
  cmake_parse_arguments(T "" "" "DEPS" ${ARGN})
  file(GLOB _srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
  if(NOT _srcs)
    return()
  endif()
  packrelax_test_binary(test_${NAME} SOURCES ${_srcs} DEPS ${T_DEPS})
endfunction()

# packrelax_test_binary(TARGET SOURCES <files...> DEPS <targets...> [LABELS <labels...>]): one
# GoogleTest binary from the given sources, registered with ctest test by test; every test gets the
# ctest LABELS (e.g. `long`: `ctest -LE long` leaves them out).
function(packrelax_test_binary TARGET)
  cmake_parse_arguments(T "" "" "SOURCES;DEPS;LABELS" ${ARGN})
  add_executable(${TARGET} ${T_SOURCES})
  target_link_libraries(${TARGET} PRIVATE ${T_DEPS} packrelax_testing GTest::gtest_main packrelax_warnings)
  packrelax_timeout(_timeout 600)
  if(T_LABELS)
    gtest_discover_tests(${TARGET} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT ${_timeout} LABELS "${T_LABELS}")
  else()
    gtest_discover_tests(${TARGET} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT ${_timeout})
  endif()
endfunction()
