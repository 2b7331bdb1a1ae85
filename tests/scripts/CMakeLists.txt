# Tests of scripts/plot_figures.py (matplotlib figures from the analysis CSVs) and of
# scripts/paraview_figure1.py (the paper's Figure 1 in ParaView).
# plot_figures: registered only when a Python 3 interpreter with matplotlib + numpy is available
# (Debian: python3-matplotlib python3-numpy, installed by scripts/setup.sh).
find_package(Python3 COMPONENTS Interpreter)
include(PackrelaxPython)
packrelax_python_with(_plot_python "import matplotlib, numpy")

# Test names start with scripts_ so that `ctest -R scripts` selects them.
packrelax_timeout(_t300 300)
packrelax_timeout(_t600 600)
packrelax_timeout(_t900 900)
if(_plot_python)
  add_test(NAME scripts_plot_figures
           COMMAND "${_plot_python}" ${CMAKE_CURRENT_SOURCE_DIR}/test_plot_figures.py)
  set_tests_properties(scripts_plot_figures PROPERTIES TIMEOUT ${_t600} LABELS "scripts")
  add_test(NAME scripts_plot_routes
           COMMAND "${_plot_python}" ${CMAKE_CURRENT_SOURCE_DIR}/test_plot_routes.py)
  set_tests_properties(scripts_plot_routes PROPERTIES TIMEOUT ${_t300} LABELS "scripts")
else()
  message(STATUS "plot_figures test not registered: no Python 3 with matplotlib and numpy "
                 "(sudo apt-get install python3-matplotlib python3-numpy)")
endif()

# paraview_figure1: its input checks need only Python 3 (any); its rendering tests run when
# ParaView's pvpython and a display or xvfb-run are found at test time (Debian: paraview
# python3-paraview xvfb), on the output of a real `packrelax run` (PACKRELAX_BINARY).
set(_pv_python "")
if(Python3_Interpreter_FOUND)
  set(_pv_python "${Python3_EXECUTABLE}")
elseif(EXISTS /usr/bin/python3)
  set(_pv_python /usr/bin/python3)
endif()
if(_pv_python)
  add_test(NAME scripts_paraview_figure1
           COMMAND "${_pv_python}" ${CMAKE_CURRENT_SOURCE_DIR}/test_paraview_figure1.py)
  set_tests_properties(scripts_paraview_figure1 PROPERTIES TIMEOUT ${_t900} LABELS "scripts"
                       ENVIRONMENT "PACKRELAX_BINARY=$<TARGET_FILE:packrelax>")
endif()

# No commit hashes or development-history references in src/, solvers/, README.md, docs/
# (scripts/check_history.sh; needs only bash and GNU grep).
add_test(NAME docs_no_history
         COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/check_history.sh ${PROJECT_SOURCE_DIR})
set_tests_properties(docs_no_history PROPERTIES TIMEOUT 60 LABELS "scripts")
