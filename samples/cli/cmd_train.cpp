// `umf train`: trains the VAE, P-Flow and S-Flow stages on data sets in the
// HumanML3D / InterHuman formats, with checkpoints, exact resume and loss logs.
#include <atomic>
#include <csignal>
#include <fstream>
#include <iostream>
#include <sstream>

#include <CLI/CLI.hpp>

#include "commands.h"
#include "precision_option.h"
#include "progress_bar.h"
#include "umf/core/error.h"
#include "umf/model/trainer.h"
#include "number_checks.h"

namespace umf::cli {
namespace {

std::atomic<bool> g_stop{false};
void request_stop(int) { g_stop = true; }

struct TrainCliOptions {
  TrainOptions train;
  std::string stages = "all";
  std::string preset = "small";
  std::string config_json;
  bool quiet = false;
};

std::vector<std::string> parse_stages(const std::string& text) {
  if (text == "all") return {"vae", "pflow", "sflow"};
  std::vector<std::string> out;
  std::stringstream in(text);
  std::string s;
  while (std::getline(in, s, ','))
    if (!s.empty()) out.push_back(s);
  return out;
}

// bf16 matrix products are fast only with the CPU's own bf16 instructions;
// elsewhere oneDNN emulates them.
bool cpu_has_bf16_instructions() {
  std::ifstream in("/proc/cpuinfo");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("flags", 0) == 0)
      return line.find(" avx512_bf16") != std::string::npos || line.find(" amx_bf16") != std::string::npos;
  return false;
}

void run_train(TrainCliOptions& o) {
  o.train.stages = parse_stages(o.stages);
  if (o.train.precision == "bf16" && !o.train.resume && !cpu_has_bf16_instructions())
    std::cerr << "umf: note: this CPU has no bf16 instructions (avx512_bf16); --precision bf16 may be slower than fp32\n";
  if (o.preset == "small") o.train.config = UmfConfig::default_small();
  else if (o.preset == "paper") o.train.config = UmfConfig::paper();
  else throw InvalidArgument("--preset must be small or paper, got '" + o.preset + "'");
  if (!o.config_json.empty()) {
    std::ifstream in(o.config_json);
    if (!in) throw DataError(o.config_json, "cannot open configuration file");
    try {
      nlohmann::json j = nlohmann::json(o.train.config);
      const nlohmann::json given = nlohmann::json::parse(in);
      if (!given.is_object()) throw DataError(o.config_json, "a configuration file must hold a JSON object");
      for (const auto& [key, value] : given.items())
        if (!j.contains(key)) throw DataError(o.config_json, "unknown configuration field '" + key + "'");
      j.update(given);  // fields given override the preset
      o.train.config = j.get<UmfConfig>();
    } catch (const nlohmann::json::exception& e) {
      throw DataError(o.config_json, std::string("malformed configuration: ") + e.what());
    }
  }
  std::signal(SIGINT, request_stop);
  std::signal(SIGTERM, request_stop);
  o.train.stop = &g_stop;
  std::unique_ptr<ProgressBar> bar;
  std::string current;
  o.train.progress = [&](const TrainProgress& p) {
    if (o.quiet) return;
    if (p.stage != current) {
      if (bar) bar->finish();
      current = p.stage;
      bar = std::make_unique<ProgressBar>(p.stage);
    }
    std::ostringstream note;
    note << p.step << "/" << p.total;
    if (p.stage != "load" && p.stage != "latents") {
      note.precision(4);
      note << "  loss " << p.loss;
      for (const auto& [name, v] : p.terms) note << "  " << name << " " << v;
    }
    bar->update(p.total > 0 ? static_cast<double>(p.step) / p.total : 0.0, note.str());
  };
  TrainSummary s = train_model(o.train);
  if (bar) bar->finish();
  if (!s.finished) {
    std::cerr << "umf: training stopped; checkpoint written. Continue with the same command and --resume.\n";
    throw CLI::RuntimeError(kExitFailed);
  }
  std::cout << "wrote " << o.train.out << " after " << s.seconds << " s of training\n";
  for (const auto& [stage, loss] : s.final_losses) std::cout << "  " << stage << " final loss " << loss << "\n";
}

}  // namespace

void add_train_command(CLI::App& app) {
  auto o = std::make_shared<TrainCliOptions>();
  CLI::App* cmd = app.add_subcommand("train", "Train the model (VAE, P-Flow, S-Flow) on HumanML3D/InterHuman-format data");
  auto& t = o->train;
  cmd->add_option("--data", t.data, "Data folders (a corpus folder or HumanML3D/InterHuman folders)")->required();
  cmd->add_option("--work", t.work_dir, "Folder for checkpoint.pt and loss_<stage>.csv")->required();
  cmd->add_option("--out", t.out, "The finished model file")->required();
  cmd->add_option("--stages", o->stages, "all, or a comma list of vae,pflow,sflow")->capture_default_str();
  cmd->add_option("--preset", o->preset, "Model size: small or paper")->capture_default_str();
  cmd->add_option("--config", o->config_json, "JSON file whose fields override the preset's configuration");
  cmd->add_option("--vae-steps", t.vae_steps, "VAE optimisation steps")->capture_default_str()->check(CLI::Range(0, 10000000));
  cmd->add_option("--pflow-steps", t.pflow_steps, "P-Flow optimisation steps")->capture_default_str()->check(CLI::Range(0, 10000000));
  cmd->add_option("--sflow-steps", t.sflow_steps, "S-Flow optimisation steps")->capture_default_str()->check(CLI::Range(0, 10000000));
  cmd->add_option("--sflow-group-share", t.sflow_group_share,
                  "Share of S-Flow batches taken from the corpus's group scenes (train split, 3+ people), which give "
                  "S-Flow several earlier people as context; 0 trains on pairs only")
      ->capture_default_str()->check(CLI::Range(0.0, 1.0));
  cmd->add_option("--vae-group-share", t.vae_group_share,
                  "Share of VAE training windows taken from the people of the corpus's group scenes (train split), "
                  "so that the VAE can place people as far out as groups do; 0 trains on singles and pairs only")
      ->capture_default_str()->check(CLI::Range(0.0, 1.0));
  cmd->add_option("--sflow-uniform-context", t.sflow_uniform_context,
                  "Share of S-Flow group batches whose context size is drawn uniformly over 1 to the largest "
                  "scene's people - 1, instead of from a scene picked at random (which makes small contexts the "
                  "most common)")
      ->capture_default_str()->check(CLI::Range(0.0, 1.0));
  cmd->add_option("--sflow-group-min-context", t.sflow_group_min_context,
                  "Fewest earlier people an S-Flow group batch gives as context; 2 leaves a context of one person "
                  "to the pairs alone")
      ->capture_default_str();
  cmd->add_option("--pflow-group-share", t.pflow_group_share,
                  "Share of P-Flow training rows taken from the first person of the corpus's group scenes, with the "
                  "scene's caption, so that P-Flow reads a group prompt's later clauses as someone else's; 0 trains "
                  "on singles and pairs only")
      ->capture_default_str()->check(CLI::Range(0.0, 1.0));
  add_precision_option(cmd, t.precision,
                       "fp32, or bf16: matrix products in bfloat16 under autocast, weights and losses in fp32 (about "
                       "2x faster with avx512_bf16); --resume keeps the run's own");
  cmd->add_option("--vae-batch", t.vae_batch, "VAE batch size")->capture_default_str()->check(CLI::Range(1, 4096));
  cmd->add_option("--flow-batch", t.flow_batch, "Flow batch size")->capture_default_str()->check(CLI::Range(1, 4096));
  cmd->add_option("--vae-lr", t.vae_lr, "VAE learning rate")->capture_default_str()->check(CLI::Range(1e-9, 1.0));
  cmd->add_option("--flow-lr", t.flow_lr, "Flow learning rate")->capture_default_str()->check(CLI::Range(1e-9, 1.0));
  cmd->add_option("--checkpoint-every", t.checkpoint_every, "Steps between checkpoints")->capture_default_str()->check(CLI::Range(1, 1000000000));
  cmd->add_option("--max-clips", t.max_clips, "Use at most this many clips per data set (-1: all)")->capture_default_str();
  cmd->add_option("--seed", t.seed, "Seed of every batch and noise draw")->capture_default_str()->check(unsigned_64());
  cmd->add_option("--threads", t.threads, "CPU threads")->capture_default_str()->check(CLI::Range(1, 256));
  cmd->add_option("--init-from", t.init_from,
                  "A finished model whose weights, normalisation and vocabulary seed the run; stages not in "
                  "--stages and before the last listed one are taken from it (later ones are left out); a run "
                  "that trains P-Flow without --warm-start builds its own vocabulary");
  cmd->add_flag("--warm-start", t.warm_start,
                "With --init-from: the stages in --stages start from its weights too (train further or "
                "fine-tune) instead of a random initialisation");
  cmd->add_flag("--resume", t.resume, "Continue the checkpoint in --work exactly where it stopped");
  cmd->add_flag("--quiet", o->quiet, "No progress output");
  cmd->callback([o]() { run_train(*o); });
}

}  // namespace umf::cli
