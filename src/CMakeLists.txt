include(PackrelaxModule)
set(PACKRELAX_INCLUDE_ROOTS ${PROJECT_SOURCE_DIR}/src ${PROJECT_SOURCE_DIR}/solvers CACHE INTERNAL "")

add_subdirectory(model)
add_subdirectory(io)
add_subdirectory(geometry)
add_subdirectory(contact)
add_subdirectory(explicit)
add_subdirectory(analysis)
