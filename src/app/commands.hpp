#pragma once
// Subcommands of the packrelax CLI. Each `add_*` registers its options on `app` and returns a
// callback that runs the command and yields its exit code (0 success, 2 bad input, 3 a relaxation that ended
// without reaching its stop criteria: the run directory is written and says why).
#include <CLI/CLI.hpp>
#include <functional>

namespace packrelax::cli {

using Command = std::function<int()>;

Command add_info_command(CLI::App& app);
Command add_perturb_command(CLI::App& app);
Command add_analyze_command(CLI::App& app);
Command add_compare_command(CLI::App& app);
Command add_relax_command(CLI::App& app);
Command add_run_command(CLI::App& app);
Command add_report_command(CLI::App& app);
Command add_generate_command(CLI::App& app);

}  // namespace packrelax::cli
