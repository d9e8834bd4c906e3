// `umf model info|compact`: what a model file holds, and a half-precision copy
// for shipping (the embedded default is stored that way).
#include <iostream>

#include <CLI/CLI.hpp>

#include "commands.h"
#include "umf/model/model_file.h"

namespace umf::cli {

void add_model_commands(CLI::App& app) {
  CLI::App* model = app.add_subcommand("model", "Inspect or convert model files");
  model->require_subcommand(1);

  auto info_path = std::make_shared<std::string>();
  CLI::App* info = model->add_subcommand("info", "Print a model file's configuration and training record");
  info->add_option("model", *info_path, "Model file")->required();
  info->callback([info_path]() {
    LoadedModel m = load_model(*info_path);
    int64_t params = 0;
    for (const auto& p : m.model->parameters()) params += p.numel();
    nlohmann::json out = {{"file", *info_path},
                          {"parameters", params},
                          {"trained", m.metadata.trained},
                          {"vocabulary_ids", m.metadata.vocabulary.size()},
                          {"config", m.metadata.config},
                          {"training", m.metadata.training}};
    out["training"].erase("latents");
    std::cout << out.dump(2) << "\n";
  });

  auto in = std::make_shared<std::string>(), out = std::make_shared<std::string>();
  CLI::App* compact = model->add_subcommand("compact", "Write a copy with half-precision weights");
  compact->add_option("--in", *in, "Model file to read")->required();
  compact->add_option("--out", *out, "Model file to write")->required();
  compact->callback([in, out]() {
    LoadedModel m = load_model(*in);
    save_model(*out, m.model, m.metadata, WeightPrecision::kFloat16);
    std::cout << "wrote " << *out << "\n";
  });
}

}  // namespace umf::cli
