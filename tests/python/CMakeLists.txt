# The Python module's tests (pytest), with the interpreter the module is built for; registered
# when that interpreter has pytest (Debian: python3-pytest, installed by scripts/setup.sh).
if(NOT PACKRELAX_PYTHON_BUILT)
  message(STATUS "python tests not registered: the Python module is not built")
  return()
endif()
execute_process(COMMAND "${PACKRELAX_PYTHON_EXECUTABLE}" -c "import pytest"
                RESULT_VARIABLE _pytest_rc OUTPUT_QUIET ERROR_QUIET)
if(NOT _pytest_rc EQUAL 0)
  message(STATUS "python tests not registered: no pytest for ${PACKRELAX_PYTHON_EXECUTABLE} "
                 "(sudo apt-get install python3-pytest)")
  return()
endif()
# One ctest test per file (python_<stem>), so that `ctest -j` runs them side by side and
# `ctest -R python` selects them.
file(GLOB _py_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.py)
foreach(_t IN LISTS _py_tests)
  get_filename_component(_stem ${_t} NAME_WE)
  string(REGEX REPLACE "^test_" "python_" _name ${_stem})
  add_test(NAME ${_name}
           COMMAND "${PACKRELAX_PYTHON_EXECUTABLE}" -m pytest -q -p no:cacheprovider ${_t}
           WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  packrelax_timeout(_timeout 600)
  set_tests_properties(${_name} PROPERTIES TIMEOUT ${_timeout} LABELS "python"
    ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python;PACKRELAX_BINARY=$<TARGET_FILE:packrelax>;PACKRELAX_SOURCE_DIR=${PROJECT_SOURCE_DIR}")
endforeach()
