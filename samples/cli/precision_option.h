// The --precision option of generate, eval, bench and train: fp32 or bf16.
#pragma once

#include <string>

#include <CLI/CLI.hpp>

namespace umf::cli {

inline CLI::Option* add_precision_option(CLI::App* cmd, std::string& precision, const std::string& description) {
  return cmd->add_option("--precision", precision, description)
      ->capture_default_str()
      ->check(CLI::IsMember({"fp32", "bf16"}));
}

}  // namespace umf::cli
