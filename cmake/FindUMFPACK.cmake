# FindUMFPACK
# -----------
# Debian 12 ships SuiteSparse 5.12 without a CMake config or pkg-config file for UMFPACK; look for
# the header and the library ourselves (SuiteSparse >= 7 installs a config file: tried first).
#
# Provides the imported target UMFPACK::UMFPACK (include dir is the one holding umfpack.h, because
# Eigen's UmfPackSupport does `#include <umfpack.h>`).

find_package(UMFPACK CONFIG QUIET)
if(TARGET SuiteSparse::UMFPACK)
  if(NOT TARGET UMFPACK::UMFPACK)
    add_library(UMFPACK::UMFPACK INTERFACE IMPORTED GLOBAL)
    target_link_libraries(UMFPACK::UMFPACK INTERFACE SuiteSparse::UMFPACK)
  endif()
  set(UMFPACK_FOUND TRUE)
  return()
endif()

find_path(UMFPACK_INCLUDE_DIR umfpack.h PATH_SUFFIXES suitesparse)
find_library(UMFPACK_LIBRARY umfpack)

include(FindPackageHandleStandardArgs)
find_package_handle_standard_args(UMFPACK REQUIRED_VARS UMFPACK_LIBRARY UMFPACK_INCLUDE_DIR)

if(UMFPACK_FOUND AND NOT TARGET UMFPACK::UMFPACK)
  add_library(UMFPACK::UMFPACK UNKNOWN IMPORTED GLOBAL)
  set_target_properties(UMFPACK::UMFPACK PROPERTIES
    IMPORTED_LOCATION "${UMFPACK_LIBRARY}"
    INTERFACE_INCLUDE_DIRECTORIES "${UMFPACK_INCLUDE_DIR}")
endif()
mark_as_advanced(UMFPACK_INCLUDE_DIR UMFPACK_LIBRARY)
