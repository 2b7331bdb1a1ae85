packrelax_module(util)
