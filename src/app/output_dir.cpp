#include "output_dir.hpp"

#include <fstream>
#include <system_error>
#include <fcntl.h>
#include <unistd.h>

#include <cerrno>

#include "io/json_io.hpp"
#include "model/types.hpp"
#include "relax/run_dir.hpp"

namespace packrelax::cli {

namespace fs = std::filesystem;

namespace {

// Writes a few bytes into the directory: permissions alone do not tell (read-only mounts, ACLs,
// root). The probe is an anonymous file (O_TMPFILE), so that a process killed here leaves nothing;
// a named probe, removed at once, where the file system has no O_TMPFILE.
bool directory_is_writable(const fs::path& dir) {
  const int fd = ::open(dir.c_str(), O_TMPFILE | O_WRONLY | O_CLOEXEC, 0600);
  if (fd >= 0) {
    const bool ok = ::write(fd, "probe", 5) == 5;
    ::close(fd);
    return ok;
  }
  if (errno != EOPNOTSUPP && errno != EISDIR && errno != EINVAL) return false;
  const fs::path probe = dir / (".packrelax-write-test-" + std::to_string(::getpid()));
  bool ok = false;
  {
    std::ofstream os(probe);
    ok = os && (os << "probe") && os.flush();
  }
  std::error_code ec;
  fs::remove(probe, ec);
  return ok;
}

}  // namespace

void prepare_output_directory(const fs::path& dir, const std::string& option) {
  const std::string where = option + " " + dir.string();
  std::error_code ec;
  const fs::file_status st = fs::status(dir, ec);
  if (fs::exists(st) && !fs::is_directory(st))
    throw InputError(where + ": exists and is not a directory");
  if (!fs::exists(st)) {
    fs::create_directories(dir, ec);
    if (ec) throw InputError(where + ": cannot create the directory (" + ec.message() + ")");
  }
  if (!directory_is_writable(dir)) throw InputError(where + ": the directory is not writable");
}

void add_overwrite_option(CLI::App& cmd, bool& overwrite) {
  cmd.add_flag("--overwrite", overwrite,
               "Write into an output location that already holds files: the files packrelax writes there are "
               "removed first (other files stay); without it such a location is refused");
}

namespace {

bool is_empty_directory(const fs::path& dir) {
  std::error_code ec;
  return fs::directory_iterator(dir, ec) == fs::directory_iterator();
}

void refuse_non_empty(const fs::path& dir, const std::string& option) {
  throw InputError(option + " " + dir.string() +
                   ": the directory is not empty (an earlier run's files would stay beside this run's); give "
                   "--overwrite to replace the files packrelax writes there, or choose an empty directory");
}

void remove_path(const fs::path& p, const std::string& option) {
  std::error_code ec;
  fs::remove_all(p, ec);
  if (ec) throw InputError(option + ": cannot remove " + p.string() + " (" + ec.message() + ")");
}

// Whether `checkpoint` is DIR/checkpoint.bin (the same file by path, whatever the spelling).
bool resumes_into(const fs::path& dir, const fs::path& checkpoint) {
  if (checkpoint.empty() || checkpoint.filename() != "checkpoint.bin") return false;
  std::error_code ec;
  const fs::path parent = checkpoint.has_parent_path() ? checkpoint.parent_path() : fs::path(".");
  return fs::equivalent(parent, dir, ec);
}

}  // namespace

void prepare_run_directory(const fs::path& dir, bool overwrite, const fs::path& resume_checkpoint,
                           const std::string& option) {
  prepare_output_directory(dir, option);
  const bool resume_own = resumes_into(dir, resume_checkpoint);
  if (!overwrite && !resume_own && !is_empty_directory(dir)) refuse_non_empty(dir, option);
  try {
    if (overwrite) relax::remove_run_directory_files(dir, resume_own ? "checkpoint.bin" : "");
    remove_path(dir / "summary.json", option);
  } catch (const fs::filesystem_error& e) {
    throw InputError(option + " " + dir.string() + ": cannot remove an earlier run's files (" + e.what() + ")");
  }
}

namespace {

// The sample directories a `run` directory's run_info.json names (plain names only: never a path
// that leaves the directory).
std::vector<std::string> recorded_samples(const fs::path& dir) {
  std::vector<std::string> names;
  std::error_code ec;
  if (!fs::is_regular_file(dir / "run_info.json", ec)) return names;
  try {
    const nlohmann::json info = read_json(dir / "run_info.json");
    for (const auto& s : info.at("samples")) {
      const std::string n = s.at("name").get<std::string>();
      if (!n.empty() && n != "." && n != ".." && n.find('/') == std::string::npos) names.push_back(n);
    }
  } catch (const std::exception&) {
    // An unreadable run_info.json names no sample: only the known top-level files are removed.
  }
  return names;
}

}  // namespace

void prepare_batch_directory(const fs::path& dir, bool overwrite, const std::string& option) {
  prepare_output_directory(dir, option);
  if (is_empty_directory(dir)) return;
  if (!overwrite) refuse_non_empty(dir, option);
  const bool was_run = fs::exists(dir / "run_info.json");
  for (const auto& name : recorded_samples(dir)) remove_path(dir / name, option);
  if (was_run) remove_path(dir / "figures", option);
  for (const char* f : {"run_info.json", "config.ini", "tables.md", "tables.csv"}) remove_path(dir / f, option);
}

void prepare_output_files(const std::vector<fs::path>& files, bool overwrite, const std::string& option) {
  for (const auto& file : files) {
    const std::string where = option + " " + file.string();
    std::error_code ec;
    if (fs::is_directory(file, ec)) throw InputError(where + ": is a directory, not a file");
    prepare_output_directory(file.has_parent_path() ? file.parent_path() : fs::path("."), option);
    if (!fs::exists(file, ec)) continue;
    if (!overwrite)
      throw InputError(where + ": the file exists; give --overwrite to replace it, or choose another name");
    fs::remove(file, ec);
    if (ec) throw InputError(where + ": cannot remove the existing file (" + ec.message() + ")");
  }
}

}  // namespace packrelax::cli
