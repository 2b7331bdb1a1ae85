#pragma once
// The output location of a command, checked before any work starts: a relaxation or a pour must
// not run for minutes and then fail on a path that could never be written, nor leave the files of
// an earlier run beside its own.
#include <CLI/CLI.hpp>
#include <filesystem>
#include <string>
#include <vector>

namespace packrelax::cli {

// Creates `dir` (and its parents) when missing and checks that a file can be created in it.
// Throws InputError naming `option` and the path when `dir` exists and is not a directory, cannot
// be created, or is not writable.
void prepare_output_directory(const std::filesystem::path& dir, const std::string& option = "-o");

// The --overwrite flag of the commands that write a run directory or a packing file.
void add_overwrite_option(CLI::App& cmd, bool& overwrite);

// The run directory of `relax`, prepared as prepare_output_directory does. A directory that already
// holds something is refused (InputError naming it and --overwrite) unless `overwrite` is set or the
// run resumes from its own checkpoint (`resume_checkpoint` is DIR/checkpoint.bin). With `overwrite`
// the files packrelax writes there (relax::run_directory_files) are removed, the resumed checkpoint
// excepted; other files and directories stay. summary.json is removed in every case: the directory
// is complete again only when this run has written it.
void prepare_run_directory(const std::filesystem::path& dir, bool overwrite,
                           const std::filesystem::path& resume_checkpoint, const std::string& option = "-o");

// The output directory of `run`, prepared as prepare_output_directory does. A directory that already
// holds something is refused unless `overwrite` is set; then its run_info.json, config.ini,
// tables.md, tables.csv, figures/ and the sample directories its run_info.json names are removed.
void prepare_batch_directory(const std::filesystem::path& dir, bool overwrite, const std::string& option = "--out");

// Output files of one command (`generate`: the packing and its sidecar): their directory is
// prepared as prepare_output_directory does, a path naming a directory is refused, and an existing
// file is refused unless `overwrite` is set (then the files are removed before the work starts).
void prepare_output_files(const std::vector<std::filesystem::path>& files, bool overwrite,
                          const std::string& option = "-o");

}  // namespace packrelax::cli
