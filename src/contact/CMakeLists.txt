packrelax_module(contact DEPS packrelax_model)
