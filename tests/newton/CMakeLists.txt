packrelax_test(newton DEPS packrelax_newton)
