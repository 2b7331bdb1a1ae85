packrelax_module(newton DEPS packrelax_contact packrelax_geometry packrelax_friction CHOLMOD::CHOLMOD nlohmann_json::nlohmann_json)
# UMFPACK (non-symmetric sparse LU) for the consistent Newton polish; Eigen::SparseLU when absent.
find_package(UMFPACK)
if(UMFPACK_FOUND)
  target_link_libraries(packrelax_newton PUBLIC UMFPACK::UMFPACK)
  target_compile_definitions(packrelax_newton PRIVATE PACKRELAX_HAVE_UMFPACK=1)
endif()
