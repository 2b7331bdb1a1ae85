packrelax_module(geometry DEPS packrelax_model)
