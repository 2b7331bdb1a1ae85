#pragma once
// Runs the packrelax CLI as a user would, capturing exit code and output.
#include <string>

namespace packrelax::testing {

struct CliResult {
  int exit_code = -1;
  std::string out;  // stdout
  std::string err;  // stderr
};

// `args` is appended to the binary path as given (shell words; quote paths yourself if needed).
// `launcher` goes before the binary (e.g. "timeout --preserve-status -s INT 4"); empty = none.
CliResult run_cli(const std::string& args, const std::string& launcher = "");

}  // namespace packrelax::testing
