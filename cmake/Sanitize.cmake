# PACKRELAX_SANITIZE: a comma list of sanitizers (e.g. "address,undefined") passed to -fsanitize=
# for every target this project defines (the libraries, the CLI, the tests, the benchmarks); the
# prebuilt dependencies (CHOLMOD, Ipopt, MUMPS, OpenBLAS, libgomp, GoogleTest) are not
# instrumented. Empty (the default): no sanitizer.
#
# -fno-omit-frame-pointer keeps the reports' stacks complete. -fno-sanitize-recover=all makes the
# first report of any recoverable sanitizer (UBSan above all) end the process with a non-zero exit,
# so that a test or a CLI run under scripts/sanitize.sh fails instead of printing and going on.
set(PACKRELAX_SANITIZE "" CACHE STRING
    "Comma list of sanitizers for -fsanitize= (e.g. address,undefined); empty: none")

if(PACKRELAX_SANITIZE)
  if(NOT PACKRELAX_SANITIZE MATCHES "^[a-z_-]+(,[a-z_-]+)*$")
    message(FATAL_ERROR "PACKRELAX_SANITIZE='${PACKRELAX_SANITIZE}': expected a comma list such as address,undefined")
  endif()
  set(_flags -fsanitize=${PACKRELAX_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=all)
  include(CheckCXXSourceCompiles)
  set(CMAKE_REQUIRED_FLAGS "-fsanitize=${PACKRELAX_SANITIZE}")
  set(CMAKE_REQUIRED_LINK_OPTIONS "-fsanitize=${PACKRELAX_SANITIZE}")
  check_cxx_source_compiles("int main() { return 0; }" PACKRELAX_SANITIZE_WORKS)
  unset(CMAKE_REQUIRED_FLAGS)
  unset(CMAKE_REQUIRED_LINK_OPTIONS)
  if(NOT PACKRELAX_SANITIZE_WORKS)
    message(FATAL_ERROR "PACKRELAX_SANITIZE='${PACKRELAX_SANITIZE}': the compiler cannot build and link with these sanitizers")
  endif()
  add_compile_options(${_flags})
  add_link_options(-fsanitize=${PACKRELAX_SANITIZE})
  message(STATUS "packrelax: sanitizers ${PACKRELAX_SANITIZE} (${_flags})")
endif()
