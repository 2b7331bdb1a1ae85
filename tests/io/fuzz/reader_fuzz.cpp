// libFuzzer target for the packing and CSV readers (built with -DPACKRELAX_FUZZ=ON and clang):
// every input is written to a scratch file and read as a packing (format detected) and as a
// run-directory table. InputError is the expected answer to bad input; any other exception
// escapes and aborts, and the sanitizers catch memory errors and undefined behaviour.
//
//   cmake -S . -B build-fuzz -G Ninja -DCMAKE_CXX_COMPILER=clang++-14 -DPACKRELAX_FUZZ=ON
//   ninja -C build-fuzz fuzz_reader
//   ./build-fuzz/tests/io/fuzz_reader -max_total_time=60 -max_len=4096 data/
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>

#include "io/csv.hpp"
#include "io/reader.hpp"

namespace {

const std::filesystem::path& scratch_file() {
  static const std::filesystem::path p =
      std::filesystem::temp_directory_path() / ("packrelax_fuzz_reader_" + std::to_string(::getpid()) + ".txt");
  return p;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto& path = scratch_file();
  // A new file each time: truncating one in place makes ext4 flush it at every close.
  std::filesystem::remove(path);
  {
    std::ofstream out(path, std::ios::binary);
    out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  }
  try {
    (void)packrelax::read_packing(path);
  } catch (const packrelax::InputError&) {
  }
  try {
    packrelax::CsvReader csv(path);
    while (csv.next()) {
      for (std::size_t c = 0; c < csv.columns().size(); ++c) {
        try {
          (void)csv.number(c);
        } catch (const packrelax::InputError&) {
        }
      }
    }
  } catch (const packrelax::InputError&) {
  }
  return 0;
}
