#include <CLI/CLI.hpp>

#include "commands.h"

namespace umf::cli {

void add_data_commands(CLI::App& app) {
  CLI::App* data = app.add_subcommand("data", "Data sets: generate the synthetic corpus, check physical validity, convert");
  data->require_subcommand(1);
  add_data_synth_command(*data);
  add_data_check_command(*data);
  add_data_bvh_command(*data);
}

}  // namespace umf::cli
