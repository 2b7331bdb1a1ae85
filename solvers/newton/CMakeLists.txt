packrelax_module(newton DEPS packrelax_model CHOLMOD::CHOLMOD)
