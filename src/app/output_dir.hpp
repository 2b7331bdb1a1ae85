#pragma once
// The output directory of a command, checked before any work starts: a relaxation or a pour must
// not run for minutes and then fail on a path that could never be written.
#include <filesystem>
#include <string>

namespace packrelax::cli {

// Creates `dir` (and its parents) when missing and checks that a file can be created in it.
// Throws InputError naming `option` and the path when `dir` exists and is not a directory, cannot
// be created, or is not writable.
void prepare_output_directory(const std::filesystem::path& dir, const std::string& option = "-o");

}  // namespace packrelax::cli
