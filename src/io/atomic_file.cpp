#include "io/atomic_file.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>

#include "model/types.hpp"

namespace packrelax {
namespace {

[[noreturn]] void fail(const std::filesystem::path& path, const std::string& what, int err) {
  throw InputError("cannot write '" + path.string() + "': " + what + ": " + std::strerror(err));
}

// The next temporary name beside `path`: ".NAME.tmp.PID.N", N counting per process.
std::filesystem::path next_temporary_name(const std::filesystem::path& dir, const std::filesystem::path& path) {
  static std::atomic<unsigned> counter{0};
  std::string name = path.filename().string();
  name.insert(0, 1, '.');
  name += ".tmp." + std::to_string(::getpid()) + "." + std::to_string(counter++);
  return dir / name;
}

// Creates a fresh temporary file beside `path` (O_EXCL, so concurrent writers never share one)
// and returns its name. Mode 0666 filtered by the umask, like an ordinary ofstream would create.
std::filesystem::path create_temporary(const std::filesystem::path& path) {
  const auto dir = path.has_parent_path() ? path.parent_path() : std::filesystem::path(".");
  for (int attempt = 0; attempt < 100; ++attempt) {
    const auto tmp = next_temporary_name(dir, path);
    int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    if (fd >= 0) {
      ::close(fd);
      return tmp;
    }
    if (errno != EEXIST) fail(path, "cannot create a temporary file in '" + dir.string() + "'", errno);
  }
  fail(path, "cannot create a unique temporary file", EEXIST);
}

void fsync_path(const std::filesystem::path& p, const std::filesystem::path& target, int flags) {
  int fd = ::open(p.c_str(), flags | O_CLOEXEC);
  if (fd < 0) fail(target, "cannot reopen '" + p.string() + "' to sync it", errno);
  int rc = ::fsync(fd);
  int err = errno;
  ::close(fd);
  // Some file systems cannot fsync a directory (EINVAL); the rename is still atomic there.
  if (rc != 0 && !(flags & O_DIRECTORY && err == EINVAL)) fail(target, "fsync failed", err);
}

// Writes the bytes to an anonymous file in the destination's directory (O_TMPFILE: it has no name
// until it is complete), gives it a temporary name and renames that over `path`. A process killed
// while writing leaves nothing behind; only between the link and the rename, a few system calls,
// does a temporary name exist. Returns false when the file system has no O_TMPFILE.
bool write_anonymous_then_rename(const std::filesystem::path& path, const std::string& bytes) {
  const auto dir = path.has_parent_path() ? path.parent_path() : std::filesystem::path(".");
  const int fd = ::open(dir.c_str(), O_TMPFILE | O_WRONLY | O_CLOEXEC, 0666);
  if (fd < 0) {
    if (errno == EOPNOTSUPP || errno == EISDIR || errno == EINVAL) return false;
    fail(path, "cannot create a file in '" + dir.string() + "'", errno);
  }
  auto close_and_fail = [&](const std::string& what) {
    const int err = errno;
    ::close(fd);
    fail(path, what, err);
  };
  for (std::size_t done = 0; done < bytes.size();) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) close_and_fail("write failed");
    done += static_cast<std::size_t>(n);
  }
  if (::fsync(fd) != 0) close_and_fail("fsync failed");
  std::filesystem::path tmp;
  for (int attempt = 0; attempt < 100 && tmp.empty(); ++attempt) {
    const auto name = next_temporary_name(dir, path);
    const std::string proc = "/proc/self/fd/" + std::to_string(fd);
    if (::linkat(AT_FDCWD, proc.c_str(), AT_FDCWD, name.c_str(), AT_SYMLINK_FOLLOW) == 0) tmp = name;
    else if (errno != EEXIST) close_and_fail("cannot link the written file into '" + dir.string() + "'");
  }
  ::close(fd);
  if (tmp.empty()) fail(path, "cannot create a unique temporary name", EEXIST);
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const int err = errno;
    std::error_code ec;
    std::filesystem::remove(tmp, ec);
    fail(path, "rename failed", err);
  }
  return true;
}

// The named-temporary path, for file systems without O_TMPFILE: a temporary file beside `path`,
// written, synced and renamed over it (removed again when the write fails).
void write_named_temporary(const std::filesystem::path& path, const std::function<void(std::ostream&)>& write) {
  const auto tmp = create_temporary(path);
  try {
    {
      std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
      if (!out) fail(path, "cannot open temporary file '" + tmp.string() + "'", errno);
      out.exceptions(std::ios::badbit);  // a failed write must not go unnoticed
      write(out);
      out.flush();
      if (!out) fail(path, "write failed", errno);
      out.close();
      if (out.fail()) fail(path, "close failed", errno);
    }
    fsync_path(tmp, path, O_RDONLY);
    if (std::rename(tmp.c_str(), path.c_str()) != 0) fail(path, "rename failed", errno);
  } catch (const std::ios_base::failure&) {
    int err = errno;
    std::error_code ec;
    std::filesystem::remove(tmp, ec);
    fail(path, "write failed", err);
  } catch (...) {
    std::error_code ec;
    std::filesystem::remove(tmp, ec);
    throw;
  }
  // Make the rename itself durable.
  fsync_path(path.has_parent_path() ? path.parent_path() : ".", path, O_RDONLY | O_DIRECTORY);
}

}  // namespace

void write_file_atomically(const std::filesystem::path& path,
                           const std::function<void(std::ostream&)>& write) {
  {
    std::ostringstream buffer;
    buffer.exceptions(std::ios::badbit);
    write(buffer);
    if (write_anonymous_then_rename(path, buffer.str())) {
      fsync_path(path.has_parent_path() ? path.parent_path() : ".", path, O_RDONLY | O_DIRECTORY);
      return;
    }
  }
  write_named_temporary(path, write);
}

}  // namespace packrelax
