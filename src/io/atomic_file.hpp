#pragma once
// Atomic file output: every file packrelax writes goes through write_file_atomically.
//
// The content is written to a temporary file in the destination's directory (same file system,
// so the final rename is atomic), flushed and fsync'ed, then renamed over the destination. If the
// writer callback throws, or any I/O step fails, the temporary file is removed and the previous
// destination file (if any) is left untouched: a failed run never leaves a half-written file
// where a good one was.
#include <filesystem>
#include <functional>
#include <ostream>

namespace packrelax {

// Calls `write` with a stream on a temporary file, then renames it to `path`. Exceptions thrown
// by `write` propagate unchanged (after clean-up); I/O failures (directory missing or not
// writable, disk full, rename failed) throw InputError naming `path` and the system's reason.
// The destination's parent directory must exist.
void write_file_atomically(const std::filesystem::path& path,
                           const std::function<void(std::ostream&)>& write);

}  // namespace packrelax
