packrelax_test(io DEPS packrelax_io)
