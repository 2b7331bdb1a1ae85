include(PackrelaxModule)
add_subdirectory(newton)
add_subdirectory(friction)
