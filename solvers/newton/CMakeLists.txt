packrelax_module(newton DEPS packrelax_contact packrelax_geometry CHOLMOD::CHOLMOD)
