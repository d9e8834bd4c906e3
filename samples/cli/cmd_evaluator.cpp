// `umf evaluator train|check`: the contrastive evaluator that `umf eval`
// grades motion with.
#include <atomic>
#include <csignal>
#include <iostream>
#include <memory>
#include <sstream>

#include <CLI/CLI.hpp>

#include "commands.h"
#include "progress_bar.h"
#include "umf/eval/evaluation.h"
#include "umf/eval/evaluator.h"
#include "number_checks.h"

namespace umf::cli {
namespace {

std::atomic<bool> g_stop{false};
void request_stop(int) { g_stop = true; }

struct EvaluatorTrainCli {
  EvaluatorTrainOptions train;
  bool quiet = false;
};

void run_evaluator_train(EvaluatorTrainCli& o) {
  std::signal(SIGINT, request_stop);
  std::signal(SIGTERM, request_stop);
  o.train.stop = &g_stop;
  std::unique_ptr<ProgressBar> bar;
  o.train.progress = [&](int step, int total, double loss, double) {
    if (o.quiet) return;
    const std::string label = total < 0 ? "load" : "evaluator";
    if (!bar || (total >= 0 && step == 1)) {
      if (bar) bar->finish();
      bar = std::make_unique<ProgressBar>(label);
    }
    std::ostringstream note;
    if (total < 0) note << step << " clips";
    else note << step << "/" << total << "  loss " << loss;
    bar->update(total > 0 ? static_cast<double>(step) / total : 0.0, note.str());
  };
  auto s = train_evaluator(o.train);
  if (bar) bar->finish();
  if (!s.finished) {
    std::cerr << "umf: evaluator training stopped; checkpoint written. Continue with the same command and --resume.\n";
    throw CLI::RuntimeError(kExitFailed);
  }
  std::cout << "wrote " << o.train.out << " after " << s.seconds << " s (" << s.single_clips << " single clips, "
            << s.pair_clips << " pair clips, final loss " << s.final_loss << ")\n";
}

struct EvaluatorCheckCli {
  std::string evaluator;
  std::vector<std::string> data;
  std::string split = "test";
  int max_clips = -1;
  uint64_t seed = 1;
  int replications = 20;
  int batch_singles = 32, batch_pairs = 96;
};

void run_evaluator_check(const EvaluatorCheckCli& o) {
  auto evaluator = MotionEvaluator::load(o.evaluator);
  auto report = check_evaluator(*evaluator, o.data, o.split, o.max_clips, o.replications, o.seed, o.batch_singles,
                                o.batch_pairs);
  std::cout << report.to_table();
}

}  // namespace

void add_evaluator_commands(CLI::App& app) {
  CLI::App* group = app.add_subcommand("evaluator", "Train or check the contrastive evaluator that `umf eval` uses");
  group->require_subcommand(1);

  auto t = std::make_shared<EvaluatorTrainCli>();
  CLI::App* train = group->add_subcommand("train", "Train the evaluator on the training split of a corpus");
  auto& o = t->train;
  train->add_option("--data", o.data, "Corpus folders (humanml3d/, interhuman/) or data-set folders")->required();
  train->add_option("--work", o.work_dir, "Folder for checkpoint.pt and loss_evaluator.csv")->required();
  train->add_option("--out", o.out, "The finished evaluator file")->required();
  train->add_option("--steps", o.steps, "Optimisation steps")->capture_default_str();
  train->add_option("--batch", o.batch, "Clips per step (also the number of negatives)")->capture_default_str();
  train->add_option("--lr", o.lr, "Learning rate")->capture_default_str();
  train->add_option("--temperature", o.temperature, "Softmax temperature of the contrastive loss")->capture_default_str();
  train->add_option("--checkpoint-every", o.checkpoint_every, "Steps between checkpoints")->capture_default_str();
  train->add_option("--max-clips", o.max_clips, "At most this many clips per data set (-1: all)")->capture_default_str();
  train->add_option("--seed", o.seed, "Seed of the weights and batches")->capture_default_str()->check(unsigned_64());
  train->add_option("--threads", o.threads, "CPU threads")->capture_default_str()->check(CLI::Range(1, 256));
  train->add_flag("--resume", o.resume, "Continue the checkpoint in --work");
  train->add_option("--init-from", o.init_from, "An evaluator file to start from (weights, sizes, vocabulary)");
  train->add_flag("--quiet", t->quiet, "No progress output");
  train->callback([t]() { run_evaluator_train(*t); });

  auto c = std::make_shared<EvaluatorCheckCli>();
  CLI::App* check = group->add_subcommand(
      "check", "Sanity of an evaluator on real motion: R-precision of ground truth, shuffled captions, FID of halves");
  check->add_option("evaluator", c->evaluator, "Evaluator file")->required();
  check->add_option("--data", c->data, "Corpus folders or data-set folders")->required();
  check->add_option("--split", c->split, "Split to check on")->capture_default_str();
  check->add_option("--max-clips", c->max_clips, "At most this many clips per data set (-1: all)")->capture_default_str();
  check->add_option("--replications", c->replications, "Replications for the 95% intervals")->capture_default_str();
  check->add_option("--batch-singles", c->batch_singles, "R-precision batch, one person")->capture_default_str();
  check->add_option("--batch-pairs", c->batch_pairs, "R-precision batch, two people")->capture_default_str();
  check->add_option("--seed", c->seed, "Seed of the batch shuffles")->capture_default_str()->check(unsigned_64());
  check->callback([c]() { run_evaluator_check(*c); });
}

}  // namespace umf::cli
