packrelax_module(newton DEPS packrelax_model CHOLMOD::CHOLMOD)
# UMFPACK (non-symmetric sparse LU, newton/sparse_lu.cpp); Eigen::SparseLU when it is absent.
if(UMFPACK_FOUND)
  target_link_libraries(packrelax_newton PUBLIC UMFPACK::UMFPACK)
  target_compile_definitions(packrelax_newton PRIVATE PACKRELAX_HAVE_UMFPACK=1)
endif()
