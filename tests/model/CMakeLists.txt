packrelax_test(model DEPS packrelax_model)
