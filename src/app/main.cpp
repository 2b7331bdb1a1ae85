// packrelax command-line interface.
#include <CLI/CLI.hpp>
#include <iostream>

int main(int argc, char** argv) {
  CLI::App app{"packrelax: virtual packings from tomography data"};
  app.set_version_flag("--version", std::string("packrelax ") + PACKRELAX_VERSION);
  app.require_subcommand(1);
  CLI11_PARSE(app, argc, argv);
  return 0;
}
