packrelax_module(explicit DEPS packrelax_contact packrelax_geometry packrelax_util OpenMP::OpenMP_CXX)
# The force loop calls std::sqrt only on non-negative arguments: skip the errno branch after every
# sqrtsd (results are unchanged).
target_compile_options(packrelax_explicit PRIVATE -fno-math-errno)
