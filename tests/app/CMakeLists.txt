packrelax_test(app DEPS packrelax_io nlohmann_json::nlohmann_json)
