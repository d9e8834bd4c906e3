// umf: text-to-motion for N people. Each subcommand is a thin shell over the
// core and retarget libraries; see `umf --help`.
#include <iostream>

#include <CLI/CLI.hpp>

#include "commands.h"
#include "umf/core/error.h"

int main(int argc, char** argv) {
  CLI::App app{"umf - Unified Motion Flow: text to motion for N people"};
  app.require_subcommand(1);
  // CLI11's own errors in the form of every other error.
  app.failure_message([](const CLI::App*, const CLI::Error& e) {
    return "umf: error: " + std::string(e.what()) + "\nRun with --help for more information.\n";
  });
  umf::cli::add_generate_command(app);
  umf::cli::add_export_command(app);
  umf::cli::add_train_command(app);
  umf::cli::add_data_commands(app);
  umf::cli::add_model_commands(app);
  umf::cli::add_eval_command(app);
  umf::cli::add_evaluator_commands(app);
  umf::cli::add_bench_command(app);
  umf::cli::add_bench_export_command(app);
  umf::cli::add_bench_apart_command(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // CLI11 checks for missing options before it looks at unknown ones, so
    // a misspelt option ("--agnets") would be reported as some other option
    // missing: the misspelling is named instead.
    const auto unknown = app.remaining(true);
    if (e.get_name() == "RequiredError" && !unknown.empty()) {
      std::cerr << "umf: error: unknown argument '" << unknown.front() << "'\nRun with --help for more information.\n";
      return umf::cli::kExitUsage;
    }
    // Also carries the exit codes commands return through CLI::RuntimeError.
    // CLI11's own codes (100 and up: a value out of range, a missing option)
    // are bad arguments, exit code 2 as documented.
    const int code = app.exit(e);
    return code >= 100 ? umf::cli::kExitUsage : code;
  } catch (const umf::DataError& e) {
    std::cerr << "umf: error: " << e.what() << "\n";
    return umf::cli::kExitDataError;
  } catch (const umf::InvalidArgument& e) {
    std::cerr << "umf: error: " << e.what() << "\n";
    return umf::cli::kExitUsage;
  } catch (const std::exception& e) {
    std::cerr << "umf: error: " << e.what() << "\n";
    return umf::cli::kExitFailed;
  }
  return umf::cli::kExitOk;
}
