# The Python module `packrelax` (pybind11) over the same libraries as the CLI, built for the first
# interpreter that has numpy, tried in the order the scripts' tests try theirs
# (cmake/PackrelaxPython.cmake); built into build/python (PYTHONPATH=build/python) and installed
# into that interpreter's site directory (PACKRELAX_PYTHON_INSTALL_DIR).
include(PackrelaxPython)
packrelax_python_with(_py "import numpy")
if(NOT _py)
  message(STATUS "Python module not built: no Python 3 interpreter with numpy "
                 "(sudo apt-get install python3-numpy pybind11-dev python3-pybind11)")
  set(PACKRELAX_PYTHON_BUILT OFF PARENT_SCOPE)
  return()
endif()

# pybind11 finds the interpreter's headers and extension suffix through FindPython.
set(Python_EXECUTABLE "${_py}")
set(PYBIND11_FINDPYTHON ON)
find_package(Python COMPONENTS Interpreter Development.Module QUIET)
find_package(pybind11 2.6 CONFIG QUIET)
if(NOT Python_FOUND OR NOT pybind11_FOUND)
  message(STATUS "Python module not built: pybind11 or the Python headers of ${_py} not found "
                 "(sudo apt-get install pybind11-dev python3-pybind11 python3-dev)")
  set(PACKRELAX_PYTHON_BUILT OFF PARENT_SCOPE)
  return()
endif()

file(GLOB _srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
pybind11_add_module(packrelax_python MODULE NO_EXTRAS ${_srcs})
set_target_properties(packrelax_python PROPERTIES OUTPUT_NAME packrelax
                      LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/python)
target_link_libraries(packrelax_python PRIVATE packrelax_cli packrelax_warnings)
target_compile_definitions(packrelax_python PRIVATE PACKRELAX_VERSION="${PROJECT_VERSION}")

execute_process(COMMAND "${_py}" -c "import sysconfig; print(sysconfig.get_path('platlib'))"
                OUTPUT_VARIABLE _site OUTPUT_STRIP_TRAILING_WHITESPACE)
set(PACKRELAX_PYTHON_INSTALL_DIR "${_site}" CACHE PATH "Where cmake --install puts the Python module")
install(TARGETS packrelax_python LIBRARY DESTINATION "${PACKRELAX_PYTHON_INSTALL_DIR}" COMPONENT python)

set(PACKRELAX_PYTHON_EXECUTABLE "${_py}" PARENT_SCOPE)
set(PACKRELAX_PYTHON_BUILT ON PARENT_SCOPE)
message(STATUS "Python module for ${_py} (Python ${Python_VERSION}), installed into ${PACKRELAX_PYTHON_INSTALL_DIR}")
