#pragma once
// Runs the packrelax CLI as a user would, capturing exit code and output.
#include <csignal>
#include <functional>
#include <string>

namespace packrelax::testing {

struct CliResult {
  int exit_code = -1;  // the exit status; 128 + the signal for a process killed by one
  std::string out;     // stdout
  std::string err;     // stderr
  bool marker_seen = false;  // run_cli_interrupted: the marker appeared and the signal was sent
};

// `args` is appended to the binary path as given (shell words; quote paths yourself if needed).
// `launcher` goes before the binary (e.g. "valgrind -q"); empty = none.
CliResult run_cli(const std::string& args, const std::string& launcher = "");

// Runs the CLI and sends it `signal` as soon as its stderr contains `marker` (polled every 10 ms): a
// point of the run the test names, reached on any machine, instead of a delay that a fast machine
// outruns or a slow one does not reach. If the marker has not appeared after `marker_wait_seconds`,
// or the process has not exited `exit_wait_seconds` after the signal, it is killed (SIGKILL: exit
// code 137). A process that exits before the marker is reported as it exited, marker_seen false.
CliResult run_cli_interrupted(const std::string& args, const std::string& marker, int signal = SIGINT,
                              double marker_wait_seconds = 300, double exit_wait_seconds = 60);

// Like run_cli_interrupted, with the point of the run given by `ready` (called every 10 ms with the
// stderr so far; it may also look at files the run writes): `signal` is sent when it returns true.
CliResult run_cli_interrupted_when(const std::string& args, const std::function<bool(const std::string& err)>& ready,
                                   int signal = SIGINT, double ready_wait_seconds = 300, double exit_wait_seconds = 60);

}  // namespace packrelax::testing
