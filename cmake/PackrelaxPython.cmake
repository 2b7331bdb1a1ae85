# packrelax_python_with(VAR CODE): VAR is the first Python 3 interpreter that runs CODE (e.g.
# "import numpy"), or empty. Candidates in order: the one find_package(Python3) finds first on
# PATH, then Debian's /usr/bin/python3 (a pyenv or venv interpreter found first may lack the
# Debian packages).
function(packrelax_python_with VAR CODE)
  find_package(Python3 COMPONENTS Interpreter QUIET)
  set(_candidates "")
  if(Python3_Interpreter_FOUND)
    list(APPEND _candidates "${Python3_EXECUTABLE}")
  endif()
  if(EXISTS /usr/bin/python3)
    list(APPEND _candidates /usr/bin/python3)
  endif()
  set(_found "")
  foreach(_py IN LISTS _candidates)
    execute_process(COMMAND "${_py}" -c "${CODE}" RESULT_VARIABLE _rc OUTPUT_QUIET ERROR_QUIET)
    if(_rc EQUAL 0)
      set(_found "${_py}")
      break()
    endif()
  endforeach()
  set(${VAR} "${_found}" PARENT_SCOPE)
endfunction()
