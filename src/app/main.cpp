// packrelax command-line interface. Exit codes: 0 success, 2 bad input or bad usage (with a
// message naming what is wrong), 3 a relaxation that did not converge (its run directory says
// why), 1 an internal failure (a bug: please report it).
#include <CLI/CLI.hpp>
#include <iostream>
#include <map>
#include <string>

#include "cli_common.hpp"
#include "commands.hpp"
#include "model/types.hpp"

int main(int argc, char** argv) {
  CLI::App app{"packrelax: virtual packings from tomography data (Delaney, Di Matteo, Aste protocol)"};
  app.set_version_flag("--version", std::string("packrelax ") + PACKRELAX_VERSION);
  app.require_subcommand(1);
  std::map<std::string, packrelax::cli::Command> commands;
  commands["info"] = packrelax::cli::add_info_command(app);
  commands["perturb"] = packrelax::cli::add_perturb_command(app);
  commands["analyze"] = packrelax::cli::add_analyze_command(app);
  commands["compare"] = packrelax::cli::add_compare_command(app);
  commands["relax"] = packrelax::cli::add_relax_command(app);
  commands["run"] = packrelax::cli::add_run_command(app);
  commands["report"] = packrelax::cli::add_report_command(app);
  commands["generate"] = packrelax::cli::add_generate_command(app);
  // Any command's options can come from a file: packrelax run --config run.ini ...
  app.set_config("--config", "", "Read options from an INI/TOML file (as written to DIR/config.ini by run)");
  packrelax::cli::require_finite_numbers(app);

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);  // prints CLI11's message and usage
    return 2;
  }
  try {
    for (const auto* sub : app.get_subcommands()) return commands.at(sub->get_name())();
  } catch (const packrelax::InputError& e) {
    std::cerr << "packrelax: error: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "packrelax: internal error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
