packrelax_module(explicit DEPS packrelax_contact packrelax_geometry OpenMP::OpenMP_CXX)
