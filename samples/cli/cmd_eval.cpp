// `umf eval`: the paper's Table 1 protocol on a corpus split (text-motion
// metrics with 95% intervals, physical metrics, per-agent figures on the
// group scenes), printed as tables and written as JSON and CSV.
#include <filesystem>
#include <iostream>
#include <memory>
#include <sstream>

#include <CLI/CLI.hpp>

#include "commands.h"
#include "precision_option.h"
#include "progress_bar.h"
#include "umf/atomic_file.h"
#include "umf/core/error.h"
#include "umf/eval/evaluation.h"
#include "number_checks.h"

namespace umf::cli {
namespace {

struct EvalCli {
  EvalOptions eval;
  std::string json_out, csv_out;
  std::string pflow_steps = "45,5";
  std::string precision = "fp32";
  bool quiet = false;
};

void run_eval(EvalCli& o) {
  std::tie(o.eval.pflow_low_steps, o.eval.pflow_high_steps) = parse_step_pair("--pflow-steps", o.pflow_steps);
  o.eval.bf16 = o.precision == "bf16";
  if (o.eval.evaluator.empty()) o.eval.evaluator = default_evaluator_path();
  // Outputs are checked before the long run, so a bad path fails at once.
  for (const auto& path : {o.json_out, o.csv_out}) {
    if (path.empty()) continue;
    auto parent = std::filesystem::path(path).parent_path();
    if (!parent.empty() && !std::filesystem::is_directory(parent))
      throw DataError(path, "the output folder does not exist");
  }
  std::unique_ptr<ProgressBar> bar;
  std::string current;
  o.eval.progress = [&](const std::string& stage, int done, int total) {
    if (o.quiet) return;
    if (stage != current) {
      if (bar) bar->finish();
      current = stage;
      bar = std::make_unique<ProgressBar>(stage);
    }
    bar->update(total > 0 ? static_cast<double>(done) / total : 0.0, std::to_string(done) + "/" + std::to_string(total));
  };
  EvalReport report = evaluate_model(o.eval);
  if (bar) bar->finish();
  std::cout << report.to_table();
  if (!o.json_out.empty()) write_file_atomic(o.json_out, report.to_json());
  if (!o.csv_out.empty()) write_file_atomic(o.csv_out, report.to_csv());
}

}  // namespace

void add_eval_command(CLI::App& app) {
  auto o = std::make_shared<EvalCli>();
  auto& e = o->eval;
  CLI::App* cmd = app.add_subcommand("eval", "Evaluate a model on a corpus split (InterGen protocol, Table 1)");
  cmd->add_option("--model", e.model, "Model file")->required();
  cmd->add_option("--data", e.data, "Corpus folder (humanml3d/, interhuman/, groups/)")->required();
  cmd->add_option("--split", e.split, "Split to evaluate on")->capture_default_str();
  cmd->add_option("--evaluator", e.evaluator, "Evaluator file (default: the embedded one)");
  cmd->add_option("--label", e.label, "Row label of the model (default: its file name)");
  cmd->add_option("--sets", e.sets, "Parts to run: single, pair, groups")->delimiter(',')->capture_default_str();
  cmd->add_option("--replications", e.replications, "Replications for the 95% intervals")->capture_default_str();
  cmd->add_option("--max-singles", e.max_singles, "Single-person test clips per replication (-1: all)")->capture_default_str();
  cmd->add_option("--max-pairs", e.max_pairs, "Two-person test clips per replication (-1: all)")->capture_default_str();
  cmd->add_option("--max-groups", e.max_groups, "Group scenes (-1: all, 0: none)")->capture_default_str();
  cmd->add_option("--group-replications", e.group_replications, "Replications of the group table")->capture_default_str();
  cmd->add_option("--mm-prompts", e.mm_prompts, "MultiModality prompts (0: skip)")->capture_default_str();
  cmd->add_option("--mm-samples", e.mm_samples, "MultiModality samples per prompt")->capture_default_str();
  cmd->add_option("--batch-singles", e.batch_singles, "R-precision batch, one person")->capture_default_str();
  cmd->add_option("--batch-pairs", e.batch_pairs, "R-precision batch, two people")->capture_default_str();
  cmd->add_option("--diversity-pairs", e.diversity_pairs, "Pairs for Diversity")->capture_default_str();
  cmd->add_option("--pflow-steps", o->pflow_steps, "P-Flow steps LOW,HIGH")->capture_default_str();
  cmd->add_option("--sflow-steps", e.sflow_steps, "S-Flow steps per further agent")->capture_default_str();
  cmd->add_option("--guidance", e.guidance, "Classifier-free guidance scale of P-Flow (the first person)")->capture_default_str();
  cmd->add_option("--sflow-guidance", e.sflow_guidance, "Classifier-free guidance scale of S-Flow (every further person)")
      ->capture_default_str();
  cmd->add_option("--sflow-guided-until", e.sflow_guided_until,
                  "S-Flow evaluates both guidance branches before this time of its path, in (0, 1], and reuses their "
                  "last difference after it (1: at every step)")->capture_default_str();
  add_precision_option(cmd, o->precision, "fp32, or bf16: the generator's matrix products in bfloat16");
  cmd->add_flag("!--no-keep-apart", e.keep_apart, "Measure the model's own placement, without the generator's separation");
  cmd->add_flag("!--no-solve", e.solve_skeleton,
                "Measure the decoder's own joints, without the generator's bone-length-true solve and planted feet");
  cmd->add_option("--generation-batch", e.generation_batch, "Scenes per pass of the networks")->capture_default_str();
  cmd->add_option("--seed", e.seed, "Seed of captions, batches and noise")->capture_default_str()->check(unsigned_64());
  cmd->add_option("--threads", e.threads, "CPU threads (0: torch's default)")->capture_default_str()->check(CLI::Range(0, 256));
  cmd->add_option("--json", o->json_out, "Also write the report as JSON");
  cmd->add_option("--csv", o->csv_out, "Also write the report as CSV");
  cmd->add_flag("--quiet", o->quiet, "No progress output");
  cmd->callback([o]() { run_eval(*o); });
}

}  // namespace umf::cli
