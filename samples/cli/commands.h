// Registration of the CLI's subcommands; one file per command group.
#pragma once

namespace CLI {
class App;
}

namespace umf::cli {

// Exit codes shared by all commands.
constexpr int kExitOk = 0;
constexpr int kExitUsage = 2;       // bad arguments
constexpr int kExitDataError = 3;   // a file that cannot be read or written, or is malformed
constexpr int kExitFailed = 4;      // the work itself failed (e.g. checks did not pass)

// `umf train ...` (cmd_train.cpp)
void add_train_command(CLI::App& app);
// `umf generate ...` (cmd_generate.cpp)
void add_generate_command(CLI::App& app);

// `umf export --scene S --out F ...` (cmd_export.cpp)
void add_export_command(CLI::App& app);

// `umf bench` (cmd_bench.cpp)
void add_bench_command(CLI::App& app);
// `umf bench-export` (cmd_bench_export.cpp)
void add_bench_export_command(CLI::App& app);
// `umf bench-apart` (cmd_bench_apart.cpp)
void add_bench_apart_command(CLI::App& app);
// `umf model info|compact|vae-check` (cmd_model.cpp)
void add_model_commands(CLI::App& app);

// `umf eval ...` (cmd_eval.cpp)
void add_eval_command(CLI::App& app);
// `umf evaluator train|check` (cmd_evaluator.cpp)
void add_evaluator_commands(CLI::App& app);

// `umf data ...`: creates the group and the commands below inside it.
void add_data_commands(CLI::App& app);
// `umf data synth --out DIR --seed S ...` (cmd_data_synth.cpp)
void add_data_synth_command(CLI::App& data);
// `umf data check DIR` (cmd_data_check.cpp)
void add_data_check_command(CLI::App& data);
// `umf data bvh ...`: clips to BVH files (cmd_data_bvh.cpp)
void add_data_bvh_command(CLI::App& data);

}  // namespace umf::cli
