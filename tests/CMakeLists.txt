include(PackrelaxModule)
# Shared test helpers (data paths, small packings) for every test binary.
file(GLOB _common CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/common/*.cpp)
add_library(packrelax_testing STATIC ${_common})
target_include_directories(packrelax_testing PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/common ${PACKRELAX_INCLUDE_ROOTS})
target_link_libraries(packrelax_testing PUBLIC packrelax_model GTest::gtest)
target_compile_definitions(packrelax_testing PUBLIC
  PACKRELAX_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  PACKRELAX_SHARED_DIR="${PROJECT_SOURCE_DIR}/../shared"
  PACKRELAX_BINARY="$<TARGET_FILE:packrelax>")

add_subdirectory(smoke)
add_subdirectory(model)
add_subdirectory(io)
add_subdirectory(geometry)
add_subdirectory(contact)
add_subdirectory(explicit)
add_subdirectory(generate)
add_subdirectory(relax)
add_subdirectory(analysis)
add_subdirectory(newton)
add_subdirectory(friction)
add_subdirectory(app)
add_subdirectory(scripts)
add_subdirectory(python)
add_subdirectory(benchmarks)
