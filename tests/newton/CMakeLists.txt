packrelax_test(newton DEPS packrelax_newton packrelax_relax)
# The frictional-bed measurements run the relax suite's own case (one construction of it).
target_sources(test_newton PRIVATE ${PROJECT_SOURCE_DIR}/tests/relax/static_equilibrium_suite.cpp)
target_include_directories(test_newton PRIVATE ${PROJECT_SOURCE_DIR}/tests/relax)
