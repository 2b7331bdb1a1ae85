packrelax_module(io DEPS packrelax_model nlohmann_json::nlohmann_json)
