file(GLOB _srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(packrelax ${_srcs})
target_include_directories(packrelax PRIVATE ${PACKRELAX_INCLUDE_ROOTS})
target_link_libraries(packrelax PRIVATE packrelax_relax packrelax_generate packrelax_analysis packrelax_io packrelax_geometry
  CLI11::CLI11 nlohmann_json::nlohmann_json packrelax_warnings)
target_compile_definitions(packrelax PRIVATE PACKRELAX_VERSION="${PROJECT_VERSION}"
  PACKRELAX_SCRIPTS_DIR="${PROJECT_SOURCE_DIR}/scripts")
