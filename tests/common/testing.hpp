#pragma once
// Helpers shared by the test binaries: where the data lives, and where to write scratch files.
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

}  // namespace packrelax::testing
