cmake_minimum_required(VERSION 3.25)
project(packrelax VERSION 0.1.0 LANGUAGES CXX)

# Release by default: the solvers are unusable at -O0 and every timing in the README assumes it.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)

option(PACKRELAX_BUILD_TESTS "Build the GoogleTest suite" ON)
option(PACKRELAX_BUILD_BENCHMARKS "Build the benchmarks" ON)
# The Python module (python/): built when pybind11, the Python headers and numpy are found; a
# message says what is missing otherwise.
option(PACKRELAX_PYTHON "Build the Python module packrelax (pybind11)" ON)
# -DPACKRELAX_SANITIZE=address,undefined: the sanitizer test build (scripts/sanitize.sh).
include(Sanitize)

# --- the whole dependency stack, found once, here -------------------------------------------------
find_package(Eigen3 3.4 REQUIRED CONFIG)
find_package(CHOLMOD REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(IPOPT REQUIRED IMPORTED_TARGET ipopt)
find_package(CGAL 5.5 REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(nlohmann_json 3.10 CONFIG REQUIRED)
find_package(OpenMP REQUIRED COMPONENTS CXX)
# UMFPACK (non-symmetric sparse LU) for the implicit stages; Eigen::SparseLU is used when it is absent.
find_package(UMFPACK)

# Warnings for our own targets only (never for dependency headers: they are SYSTEM includes).
add_library(packrelax_warnings INTERFACE)
target_compile_options(packrelax_warnings INTERFACE -Wall -Wextra -Wpedantic -Wno-unused-parameter)

# Every module is its own library, so that one module's build failure does not hide another's
# and so that CGAL's -frounding-math stays inside the analysis Voronoi translation unit.
# src/relax (the route layer) links the solvers/ numerics, which are defined after it.
add_subdirectory(src)
add_subdirectory(solvers)
add_subdirectory(src/app)
set(PACKRELAX_PYTHON_BUILT OFF)
if(PACKRELAX_PYTHON)
  add_subdirectory(python)
else()
  message(STATUS "Python module not built: PACKRELAX_PYTHON is OFF")
endif()

if(PACKRELAX_BUILD_TESTS)
  find_package(GTest CONFIG REQUIRED)
  enable_testing()
  include(GoogleTest)
  add_subdirectory(tests)
endif()

if(PACKRELAX_BUILD_BENCHMARKS)
  find_package(benchmark CONFIG REQUIRED)
  add_subdirectory(benchmarks)
endif()
