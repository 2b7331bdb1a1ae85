# The command-line interface: every command and its option mapping in one library (packrelax_cli:
# the Python module parses its keyword arguments through the same options), and the executable.
file(GLOB _srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(REMOVE_ITEM _srcs ${CMAKE_CURRENT_SOURCE_DIR}/main.cpp)
add_library(packrelax_cli STATIC ${_srcs})
target_include_directories(packrelax_cli PUBLIC ${PACKRELAX_INCLUDE_ROOTS} ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(packrelax_cli
  PUBLIC packrelax_relax packrelax_generate packrelax_analysis packrelax_io packrelax_geometry CLI11::CLI11
         nlohmann_json::nlohmann_json
  PRIVATE packrelax_warnings)
target_compile_definitions(packrelax_cli PRIVATE PACKRELAX_VERSION="${PROJECT_VERSION}"
  PACKRELAX_SCRIPTS_DIR="${PROJECT_SOURCE_DIR}/scripts")
set_target_properties(packrelax_cli PROPERTIES POSITION_INDEPENDENT_CODE ON)

add_executable(packrelax main.cpp)
target_link_libraries(packrelax PRIVATE packrelax_cli packrelax_warnings)
target_compile_definitions(packrelax PRIVATE PACKRELAX_VERSION="${PROJECT_VERSION}")
