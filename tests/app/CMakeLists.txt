packrelax_test(app DEPS packrelax_relax packrelax_io nlohmann_json::nlohmann_json)
# The tests run the CLI binary as a user would.
add_dependencies(test_app packrelax)
