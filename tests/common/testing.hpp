#pragma once
// Helpers shared by the test binaries: where the data lives, and where to write scratch files.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

namespace packrelax::testing {

// The repository root (data/, scripts/ ...).
inline std::filesystem::path source_dir() { return PACKRELAX_SOURCE_DIR; }
// ../shared beside the repository (external data sets that may not be copied into data/).
inline std::filesystem::path shared_dir() { return PACKRELAX_SHARED_DIR; }
// The packrelax CLI binary, for end-to-end tests.
inline std::filesystem::path cli_binary() { return PACKRELAX_BINARY; }

// A fresh, empty scratch directory for one test, under the system temp dir.
std::filesystem::path scratch_dir(const std::string& name);

// True when the environment variable CI is "true" (as CI services set it).
bool on_ci();

}  // namespace packrelax::testing

// For a test whose oracle needs something the machine may lack (the Finney data in ../shared,
// matplotlib): skips the test with `message` on a developer's machine, and fails it on CI, where a
// silent skip would leave a literature oracle unchecked. Use in a test body (it returns).
#define PACKRELAX_SKIP_OR_FAIL_ON_CI(message)                                                   \
  do {                                                                                         \
    if (::packrelax::testing::on_ci()) {                                                       \
      FAIL() << message << " (CI=true: a missing oracle input is a failure, not a skip)";      \
    } else {                                                                                   \
      GTEST_SKIP() << message;                                                                 \
    }                                                                                          \
  } while (false)
