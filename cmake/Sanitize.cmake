# PACKRELAX_SANITIZE: a comma list of sanitizers (e.g. "address,undefined") passed to -fsanitize=
# for every target this project defines (the libraries, the CLI, the tests, the benchmarks); the
# prebuilt dependencies (CHOLMOD, Ipopt, MUMPS, OpenBLAS, libgomp, GoogleTest) are not
# instrumented. Empty (the default): no sanitizer.
#
# -fno-omit-frame-pointer keeps the reports' stacks complete. -fno-sanitize-recover=all makes the
# first report of any recoverable sanitizer (UBSan above all) end the process with a non-zero exit,
# so that a test or a CLI run under scripts/sanitize.sh fails instead of printing and going on.
# PACKRELAX_TEST_TIMEOUT_SCALE multiplies every ctest timeout: an instrumented build runs 3-10x
# slower (the CLI generate test takes ~500 s of its 600 s under ASan), so it defaults to 4 there.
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

if(PACKRELAX_SANITIZE)
  set(_scale_default 4)
else()
  set(_scale_default 1)
endif()
set(PACKRELAX_TEST_TIMEOUT_SCALE ${_scale_default} CACHE STRING
    "Factor on every ctest timeout (4 under sanitizers, else 1)")
if(NOT PACKRELAX_TEST_TIMEOUT_SCALE MATCHES "^[1-9][0-9]*$")
  message(FATAL_ERROR "PACKRELAX_TEST_TIMEOUT_SCALE='${PACKRELAX_TEST_TIMEOUT_SCALE}': expected a positive integer")
endif()

# packrelax_timeout(VAR SECONDS): VAR = SECONDS x PACKRELAX_TEST_TIMEOUT_SCALE.
function(packrelax_timeout VAR SECONDS)
  math(EXPR _t "${SECONDS} * ${PACKRELAX_TEST_TIMEOUT_SCALE}")
  set(${VAR} ${_t} PARENT_SCOPE)
endfunction()
