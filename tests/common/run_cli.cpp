#include "run_cli.hpp"

#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <optional>
#include <sstream>
#include <thread>

#include "testing.hpp"

namespace packrelax::testing {

namespace {

std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

int exit_code_of(int status) {
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  if (WIFSIGNALED(status)) return 128 + WTERMSIG(status);
  return -1;
}

struct Paths {
  std::filesystem::path out, err;
};

Paths next_paths() {
  static int counter = 0;
  const auto dir = scratch_dir("cli_" + std::to_string(counter++));
  return {dir / "stdout", dir / "stderr"};
}

std::string command(const std::string& args, const std::string& launcher, const Paths& p) {
  return (launcher.empty() ? "" : launcher + " ") + cli_binary().string() + " " + args + " >" + p.out.string() + " 2>" +
         p.err.string();
}

}  // namespace

CliResult run_cli(const std::string& args, const std::string& launcher) {
  const Paths p = next_paths();
  const int status = std::system(command(args, launcher, p).c_str());
  CliResult r;
  r.exit_code = exit_code_of(status);
  r.out = slurp(p.out);
  r.err = slurp(p.err);
  return r;
}

CliResult run_cli_interrupted(const std::string& args, const std::string& marker, int signal, double marker_wait_seconds,
                              double exit_wait_seconds) {
  return run_cli_interrupted_when(
      args, [&](const std::string& err) { return err.find(marker) != std::string::npos; }, signal, marker_wait_seconds,
      exit_wait_seconds);
}

CliResult run_cli_interrupted_when(const std::string& args, const std::function<bool(const std::string& err)>& ready,
                                   int signal, double marker_wait_seconds, double exit_wait_seconds) {
  const Paths p = next_paths();
  const std::string cmd = "exec " + command(args, "", p);  // the shell becomes the CLI: the signal reaches it
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::execl("/bin/sh", "sh", "-c", cmd.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  CliResult r;
  if (pid < 0) return r;
  using clock = std::chrono::steady_clock;
  auto wait_until = [&](clock::time_point deadline, auto&& done) {
    int status = 0;
    while (true) {
      const pid_t w = ::waitpid(pid, &status, WNOHANG);
      if (w == pid) return std::optional<int>(status);
      if (done() || clock::now() >= deadline) return std::optional<int>();
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  };
  const auto seen = [&] { return ready(slurp(p.err)); };
  std::optional<int> status =
      wait_until(clock::now() + std::chrono::duration_cast<clock::duration>(std::chrono::duration<double>(marker_wait_seconds)), seen);
  if (!status) {
    r.marker_seen = seen();
    ::kill(pid, r.marker_seen ? signal : SIGKILL);
    status = wait_until(clock::now() + std::chrono::duration_cast<clock::duration>(std::chrono::duration<double>(exit_wait_seconds)),
                        [] { return false; });
    if (!status) {
      ::kill(pid, SIGKILL);
      int st = 0;
      ::waitpid(pid, &st, 0);
      status = st;
    }
  }
  r.exit_code = exit_code_of(*status);
  r.out = slurp(p.out);
  r.err = slurp(p.err);
  return r;
}

}  // namespace packrelax::testing
