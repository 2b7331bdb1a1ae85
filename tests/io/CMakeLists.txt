packrelax_test(io DEPS packrelax_io)

# libFuzzer target for the readers: clang only, off by default (see fuzz/reader_fuzz.cpp).
# It instruments packrelax_io and packrelax_model, so use a build directory of its own.
option(PACKRELAX_FUZZ "Build the libFuzzer target fuzz_reader (needs clang)" OFF)
if(PACKRELAX_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "PACKRELAX_FUZZ needs clang (e.g. -DCMAKE_CXX_COMPILER=clang++-14)")
  endif()
  set(_fuzz_flags -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined)
  target_compile_options(packrelax_io PRIVATE ${_fuzz_flags})
  target_compile_options(packrelax_model PRIVATE ${_fuzz_flags})
  add_executable(fuzz_reader fuzz/reader_fuzz.cpp)
  target_link_libraries(fuzz_reader PRIVATE packrelax_io packrelax_warnings)
  target_compile_options(fuzz_reader PRIVATE -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined)
  target_link_options(fuzz_reader PRIVATE -fsanitize=fuzzer,address,undefined)
endif()
