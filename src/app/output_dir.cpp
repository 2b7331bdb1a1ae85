#include "output_dir.hpp"

#include <fstream>
#include <system_error>
#include <unistd.h>

#include "model/types.hpp"

namespace packrelax::cli {

void prepare_output_directory(const std::filesystem::path& dir, const std::string& option) {
  namespace fs = std::filesystem;
  const std::string where = option + " " + dir.string();
  std::error_code ec;
  const fs::file_status st = fs::status(dir, ec);
  if (fs::exists(st) && !fs::is_directory(st))
    throw InputError(where + ": exists and is not a directory");
  if (!fs::exists(st)) {
    fs::create_directories(dir, ec);
    if (ec) throw InputError(where + ": cannot create the directory (" + ec.message() + ")");
  }
  // A probe file, removed at once: permissions alone do not tell (read-only mounts, ACLs, root).
  const fs::path probe = dir / (".packrelax-write-test-" + std::to_string(::getpid()));
  {
    std::ofstream os(probe);
    if (!os || !(os << "probe") || !os.flush())
      throw InputError(where + ": the directory is not writable");
  }
  fs::remove(probe, ec);
}

}  // namespace packrelax::cli
